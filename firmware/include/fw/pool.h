/*
 * A persistent pool of worker threads for the device's cores: started once (the
 * context keeps it, fw/ctx.h), then each fw_pool_run hands ntasks tasks to the workers
 * and the calling thread and returns when all are done. Running allocates nothing and
 * creates no thread, so a device's steady state stays allocation-free. The tasks of one
 * run must be independent (the decoder's bands, pdecore/sl.h); which thread runs which
 * task is not fixed, what a task computes must not depend on it.
 */
#ifndef WOUNDSCAN_FW_POOL_H
#define WOUNDSCAN_FW_POOL_H

#include <pthread.h>
#include <stdbool.h>

#define FW_POOL_MAX_THREADS 16

typedef void (*fw_pool_fn)(void *arg, int task);

typedef struct fw_pool {
    int nthreads;                 /* the caller and nthreads - 1 workers; 0: not started */
    pthread_t worker[FW_POOL_MAX_THREADS];
    pthread_mutex_t mu;
    pthread_cond_t go, done;
    unsigned generation;          /* one per run */
    int ntasks, next_task, active;
    fw_pool_fn fn;
    void *arg;
    bool quit;
} fw_pool;

/* Starts nthreads - 1 workers (1 <= nthreads <= FW_POOL_MAX_THREADS; 1 starts none).
 * Returns 0, FW_EINVAL for a count out of range or a pool already started, FW_ENOMEM
 * when a thread cannot be created (none is left running). */
int fw_pool_start(fw_pool *p, int nthreads);

/* Runs fn(arg, task) for task = 0 .. ntasks - 1 on the pool's threads (the caller's
 * included) and returns when every task has returned. A pool that was not started runs
 * them on the caller. One run at a time per pool. */
void fw_pool_run(fw_pool *p, fw_pool_fn fn, void *arg, int ntasks);

/* Stops and joins the workers (a pool not started: nothing). */
void fw_pool_stop(fw_pool *p);

#endif
