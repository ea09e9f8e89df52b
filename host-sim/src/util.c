/*
 * Shared helpers (see sim/util.h).
 */
#include "sim/util.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>

int sim_fail(char *err, size_t errlen, const char *fmt, ...)
{
    if (err != NULL && errlen > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return -1;
}

void *sim_big_alloc(size_t bytes)
{
    const size_t huge = (size_t)2 << 20;
    size_t sz = (bytes + huge - 1) / huge * huge;
    void *p = NULL;
    if (sz == 0 || posix_memalign(&p, huge, sz) != 0) {
        return NULL;
    }
#ifdef MADV_HUGEPAGE
    madvise(p, sz, MADV_HUGEPAGE);
#endif
    return p;
}
