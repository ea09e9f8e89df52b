/*
 * The system calls the Linux backends (V4L2, fbdev, DRM) make, as a table of operations:
 * the seam where a test or an emulated driver stands in for the kernel.
 *
 * Every call has the kernel's contract: it returns what the system call returns (a file
 * descriptor, 0, the number of ready descriptors, the mapping) and on failure -1 (mmap:
 * MAP_FAILED) with errno set. ioctl's third argument is the request's argument struct.
 * An emulation answers for the descriptors it opened; hal_sys_kernel() is the real
 * thing. The table and its context outlive every backend that uses them.
 */
#ifndef WOUNDSCAN_HAL_SYS_H
#define WOUNDSCAN_HAL_SYS_H

#include <poll.h>
#include <stddef.h>
#include <sys/stat.h>
#include <sys/types.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hal_sys_ops {
    int (*open)(void *ctx, const char *path, int flags);
    int (*close)(void *ctx, int fd);
    int (*fstat)(void *ctx, int fd, struct stat *st);
    int (*ioctl)(void *ctx, int fd, unsigned long request, void *arg);
    void *(*mmap)(void *ctx, void *addr, size_t length, int prot, int flags, int fd, off_t offset);
    int (*munmap)(void *ctx, void *addr, size_t length);
    int (*poll)(void *ctx, struct pollfd *fds, nfds_t nfds, int timeout_ms);
    ssize_t (*read)(void *ctx, int fd, void *buf, size_t count);  /* DRM events */
} hal_sys_ops;

typedef struct hal_sys {
    const hal_sys_ops *ops;
    void *ctx;
} hal_sys;

/* The kernel's calls (ctx unused). */
extern const hal_sys_ops hal_sys_kernel_ops;

/* {&hal_sys_kernel_ops, NULL} */
hal_sys hal_sys_kernel(void);

/* ioctl through the seam, repeated while it fails with EINTR. */
int hal_sys_xioctl(hal_sys sys, int fd, unsigned long request, void *arg);

#ifdef __cplusplus
}
#endif

#endif
