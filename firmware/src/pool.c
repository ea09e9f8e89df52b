/*
 * The worker pool (fw/pool.h): a mutex, a condition to start a run and one to end it;
 * tasks are taken one by one under the mutex (a run has a handful of tasks, each
 * milliseconds long).
 */
#include "fw/pool.h"
#include "fw/status.h"

#include <string.h>

static bool take(fw_pool *p, unsigned gen, int *task)
{
    if (p->generation != gen || p->next_task >= p->ntasks) {
        return false;
    }
    *task = p->next_task++;
    return true;
}

static void *worker(void *arg)
{
    fw_pool *p = arg;
    unsigned seen = 0;
    pthread_mutex_lock(&p->mu);
    for (;;) {
        while (!p->quit && p->generation == seen) {
            pthread_cond_wait(&p->go, &p->mu);
        }
        if (p->quit) {
            break;
        }
        seen = p->generation;
        int task;
        while (take(p, seen, &task)) {
            pthread_mutex_unlock(&p->mu);
            p->fn(p->arg, task);
            pthread_mutex_lock(&p->mu);
            if (--p->active == 0) {
                pthread_cond_broadcast(&p->done);
            }
        }
    }
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

int fw_pool_start(fw_pool *p, int nthreads)
{
    if (p == NULL || nthreads < 1 || nthreads > FW_POOL_MAX_THREADS) {
        return FW_EINVAL;
    }
    memset(p, 0, sizeof *p);
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->go, NULL);
    pthread_cond_init(&p->done, NULL);
    p->nthreads = 1;
    for (int i = 0; i < nthreads - 1; i++) {
        if (pthread_create(&p->worker[i], NULL, worker, p) != 0) {
            fw_pool_stop(p);
            return FW_ENOMEM;
        }
        p->nthreads++;
    }
    return 0;
}

void fw_pool_run(fw_pool *p, fw_pool_fn fn, void *arg, int ntasks)
{
    if (p == NULL || p->nthreads <= 1) {
        for (int t = 0; t < ntasks; t++) {
            fn(arg, t);
        }
        return;
    }
    pthread_mutex_lock(&p->mu);
    p->fn = fn;
    p->arg = arg;
    p->ntasks = ntasks;
    p->next_task = 0;
    p->active = ntasks;
    unsigned gen = ++p->generation;
    pthread_cond_broadcast(&p->go);
    int task;
    while (take(p, gen, &task)) {
        pthread_mutex_unlock(&p->mu);
        fn(arg, task);
        pthread_mutex_lock(&p->mu);
        p->active--;
    }
    while (p->active > 0) {
        pthread_cond_wait(&p->done, &p->mu);
    }
    pthread_mutex_unlock(&p->mu);
}

void fw_pool_stop(fw_pool *p)
{
    if (p == NULL || p->nthreads == 0) {
        return;
    }
    pthread_mutex_lock(&p->mu);
    p->quit = true;
    pthread_cond_broadcast(&p->go);
    pthread_mutex_unlock(&p->mu);
    for (int i = 0; i < p->nthreads - 1; i++) {
        pthread_join(p->worker[i], NULL);
    }
    pthread_cond_destroy(&p->go);
    pthread_cond_destroy(&p->done);
    pthread_mutex_destroy(&p->mu);
    p->nthreads = 0;
}
