/*
 * An emulated V4L2 capture driver: the simulator's camera behind the V4L2 backend's
 * system-call seam (hal/sys.h), so that the production backend (hal/v4l2.h) runs its
 * real code path (open, QUERYCAP, formats, controls, REQBUFS, QUERYBUF, mmap, QBUF,
 * STREAMON, poll, DQBUF, STREAMOFF) against frames the simulator renders. Like vivid,
 * the kernel's virtual video driver, it has fault controls.
 *
 * The device is one node, SIM_V4L2EMU_PATH; every other path is ENOENT. Its contract,
 * as the V4L2 API documents a single-planar mmap capture driver:
 *   QUERYCAP     driver "v4l2emu", VIDEO_CAPTURE | STREAMING, DEVICE_CAPS
 *   ENUM_FMT     the offered fourccs (default: GREY, the sensor's Yn (Y10, Y12 or Y16),
 *                Y10P at a 10-bit sensor, Y12P at 12 bits, YUYV); or those of fmt=
 *   G/S/TRY_FMT  the sensor's size; an unoffered fourcc gets the first offered; rows of
 *                hal_row_bytes rounded up to 8 bytes (padded); S_FMT while buffers are
 *                allocated: EBUSY
 *   controls     EXPOSURE_AUTO (0..3), EXPOSURE_ABSOLUTE (1..10000 x 100 us),
 *                ANALOGUE_GAIN (16..1024, 16 = unity); passed on to the simulated
 *                sensor; out of range: ERANGE
 *   REQBUFS      grants max(count, grant_min) capped at grant_max (it may grant more or
 *                fewer than asked); 0 frees; while streaming: EBUSY
 *   QUERYBUF, mmap  buffer i at offset i * SIM_V4L2EMU_OFFSET_STEP, read-only mapping
 *                of the driver's own memory (the pointer the backend must lend)
 *   QBUF/DQBUF   a FIFO; DQBUF renders the next simulated frame into the oldest queued
 *                buffer (the emulated DMA), sequence numbers counting every frame the
 *                sensor produced, timestamp = start of exposure on the simulated clock
 *                (MONOTONIC, SOE); nothing queued: EAGAIN
 *   poll         POLLIN while streaming with a buffer queued
 *   STREAMON/OFF start and stop the simulated sensor (OFF dequeues everything)
 *
 * Faults (each fires at one frame or call index @K, or every N-th %N, joined by +):
 *   drop      the sensor produces a frame that no buffer receives: a sequence gap; a
 *             DQBUF that meets SIM_V4L2EMU_MAX_DROPS dropped frames in a row fails with
 *             EAGAIN (none is ready), so drop=%1 starves the caller instead of hanging it
 *   buferr    the buffer comes back with V4L2_BUF_FLAG_ERROR (its data damaged)
 *   short     bytesused is half the image
 *   eintr     DQBUF fails with EINTR (a signal), no frame taken
 *   eagain    DQBUF fails with EAGAIN although poll said ready
 *   pollerr   poll reports POLLERR without POLLIN
 *   eio       DQBUF fails with EIO and the frame is lost
 *   unplug    the device goes away at that frame: every later call ENODEV, poll POLLHUP
 * Frame faults (drop, buferr, short, unplug, eio) count frames the sensor produced; call
 * faults (eintr, eagain, pollerr) count DQBUF (poll) calls; both from 0.
 */
#ifndef WOUNDSIM_V4L2EMU_H
#define WOUNDSIM_V4L2EMU_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal/hal.h"
#include "hal/sys.h"

#define SIM_V4L2EMU_PATH "/dev/v4l2emu0"
#define SIM_V4L2EMU_FD 4242
#define SIM_V4L2EMU_MAX_BUFFERS 32
#define SIM_V4L2EMU_OFFSET_STEP 0x100000u
#define SIM_V4L2EMU_MAX_FORMATS 8
#define SIM_V4L2EMU_MAX_DROPS 16  /* dropped frames a DQBUF call goes through */

typedef struct sim_v4l2emu_knob {
    int at;      /* fires at this index, -1 never */
    int every;   /* fires at every-1, 2*every-1, ...; 0 never */
} sim_v4l2emu_knob;

enum sim_v4l2emu_fault {
    SIM_V4L2EMU_DROP, SIM_V4L2EMU_BUFERR, SIM_V4L2EMU_SHORT, SIM_V4L2EMU_EINTR,
    SIM_V4L2EMU_EAGAIN, SIM_V4L2EMU_POLLERR, SIM_V4L2EMU_EIO, SIM_V4L2EMU_UNPLUG,
    SIM_V4L2EMU_NFAULTS
};

typedef struct sim_v4l2emu_config {
    uint32_t formats[SIM_V4L2EMU_MAX_FORMATS];  /* offered fourccs; nformats 0: default */
    int nformats;
    int grant_min, grant_max;                   /* REQBUFS; 0: 2 and SIM_V4L2EMU_MAX_BUFFERS */
    sim_v4l2emu_knob fault[SIM_V4L2EMU_NFAULTS];
} sim_v4l2emu_config;

typedef struct sim_v4l2emu {
    hal_camera sensor;        /* the frame source (the simulated camera), not yet opened */
    int width, height, bits;  /* the sensor's */
    sim_v4l2emu_config cfg;
    unsigned long fired[SIM_V4L2EMU_NFAULTS];   /* how often each fault fired */
    /* private: driver state */
    bool opened, unplugged, sensor_open, streaming;
    uint32_t fourcc, bpl, sizeimage;
    hal_pixfmt hf;
    int hbits;
    int32_t exposure, exposure_auto, gain;
    uint8_t *mem[SIM_V4L2EMU_MAX_BUFFERS];
    size_t len;
    int nbuf, fifo[SIM_V4L2EMU_MAX_BUFFERS], nq;
    uint32_t sequence;
    unsigned long frames, calls;
    int mapped;
} sim_v4l2emu;

/* The knob names, in enum order ("drop", "buferr", ...). */
extern const char *const sim_v4l2emu_fault_names[SIM_V4L2EMU_NFAULTS];

/* A configuration with the defaults and every fault off. */
void sim_v4l2emu_config_none(sim_v4l2emu_config *c);

/* Takes one KEY=VALUE option of the emulator onto c: a fault (above), fmt=FOURCC[+...]
 * (the offered formats: GREY, Y10, Y12, Y16, Y10P, Y12P, YUYV), grant=N (REQBUFS grants
 * exactly N), grant_min=N. Returns 1 when it was the emulator's, 0 when it is not (pass
 * it to the simulator), -1 with the reason in err for a bad value. */
int sim_v4l2emu_option(sim_v4l2emu_config *c, const char *tok, char *err, size_t errlen);

/* The driver over a sensor (the camera of a sim_device, possibly fault-wrapped) of the
 * given size and bit depth; the sensor must outlive the driver. */
void sim_v4l2emu_init(sim_v4l2emu *e, hal_camera sensor, int width, int height, int bits,
                      const sim_v4l2emu_config *cfg);
void sim_v4l2emu_free(sim_v4l2emu *e);

/* The driver as the system-call seam (ctx = the sim_v4l2emu). */
extern const hal_sys_ops sim_v4l2emu_sys_ops;
hal_sys sim_v4l2emu_sys(sim_v4l2emu *e);

/* The emulated driver of a device opened as "v4l2emu:..." (NULL for any other device):
 * for tests that count the faults that fired and check buffer addresses. */
struct hal_device;
struct hal_backend;
const sim_v4l2emu *sim_v4l2emu_of(const struct hal_backend *backend, const struct hal_device *dev);

/* Buffer i's memory (what mmap gives), NULL when not allocated: for zero-copy checks. */
const uint8_t *sim_v4l2emu_buffer(const sim_v4l2emu *e, int i);

#endif
