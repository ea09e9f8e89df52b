/*
 * The kernel behind the system-call seam (hal/sys.h).
 */
#include "hal/sys.h"

#include <errno.h>
#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

static int k_open(void *ctx, const char *path, int flags)
{
    (void)ctx;
    return open(path, flags);
}

static int k_close(void *ctx, int fd)
{
    (void)ctx;
    return close(fd);
}

static int k_fstat(void *ctx, int fd, struct stat *st)
{
    (void)ctx;
    return fstat(fd, st);
}

static int k_ioctl(void *ctx, int fd, unsigned long request, void *arg)
{
    (void)ctx;
    return ioctl(fd, request, arg);
}

static void *k_mmap(void *ctx, void *addr, size_t length, int prot, int flags, int fd, off_t offset)
{
    (void)ctx;
    return mmap(addr, length, prot, flags, fd, offset);
}

static int k_munmap(void *ctx, void *addr, size_t length)
{
    (void)ctx;
    return munmap(addr, length);
}

static int k_poll(void *ctx, struct pollfd *fds, nfds_t nfds, int timeout_ms)
{
    (void)ctx;
    return poll(fds, nfds, timeout_ms);
}

static ssize_t k_read(void *ctx, int fd, void *buf, size_t count)
{
    (void)ctx;
    return read(fd, buf, count);
}

const hal_sys_ops hal_sys_kernel_ops = {k_open, k_close, k_fstat, k_ioctl, k_mmap, k_munmap, k_poll,
                                        k_read};

hal_sys hal_sys_kernel(void)
{
    hal_sys s = {&hal_sys_kernel_ops, NULL};
    return s;
}

int hal_sys_xioctl(hal_sys sys, int fd, unsigned long request, void *arg)
{
    int r;
    do {
        r = sys.ops->ioctl(sys.ctx, fd, request, arg);
    } while (r < 0 && errno == EINTR);
    return r;
}
