/*
 * Fault injection around any HAL camera (the simulated one, a replayed capture, V4L2),
 * in the style of littlefs's emulated block device: seeded, each fault counted, so a
 * test can say "drop 10% of frames" and check both what the consumer did and how many
 * faults it met.
 *
 * Each frame fault is a knob that fires with a probability per frame, at one given
 * frame, and/or every N-th frame. Frame knobs count the frames taken from the inner
 * camera (0-based); call knobs (EAGAIN, EINTR, timeout) count dequeue calls.
 *
 *   drop       the frame is taken from the inner camera and handed back unseen: the
 *              consumer sees a gap in sequence numbers and HAL_FRAME_ERR_DROPPED on
 *              the next frame
 *   duplicate  the frame is delivered twice (same sequence, timestamp, pattern)
 *   corrupt    a band of 8-64 rows is overwritten with random values, silently
 *   late       the exposure started late_us late: timestamp moved, HAL_FRAME_ERR_LATE
 *   eio        the dequeue fails with HAL_EIO and the frame is lost
 *   buf_error  the driver flags the buffer (HAL_FRAME_ERR_CORRUPT) and its data is
 *              damaged like `corrupt`
 *   eagain, eintr, timeout   the dequeue returns HAL_EAGAIN / HAL_EINTR / HAL_ETIMEDOUT
 *              without taking a frame
 * and settings that apply to every frame:
 *   sync_offset   added to pattern_index (projector sync off by one: +1 or -1)
 *   gamma         pixel' = black + range ((pixel - black)/range)^gamma (a wrong gamma)
 *   gain          pixel' = black + gain (pixel - black), clipped at the maximum (saturation)
 *   shift_px      scene motion: frame n is translated by n * shift_px (bilinear)
 * Frames that need changing are copied into the wrapper's own buffers (the inner buffer
 * is handed back at once); untouched frames pass through without a copy.
 */
#ifndef WOUNDSIM_FAULT_H
#define WOUNDSIM_FAULT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal/hal.h"
#include "sim/rng.h"

typedef struct sim_fault_knob {
    double prob;   /* 0..1 per frame (or call) */
    int at;        /* fires once at this index, -1 never */
    int every;     /* fires at indices every-1, 2*every-1, ... ; 0 never */
} sim_fault_knob;

typedef struct sim_fault_config {
    uint64_t seed;
    sim_fault_knob drop, duplicate, corrupt, late, eio, buf_error;   /* per frame */
    sim_fault_knob eagain, eintr, timeout;                           /* per call */
    int64_t late_us;          /* default 8000 */
    int sync_offset;
    double gamma;             /* 0 or 1: off */
    double gain;              /* 0 or 1: off */
    double shift_px[2];       /* per frame */
} sim_fault_config;

typedef struct sim_fault_counts {
    unsigned long calls, inner_frames, delivered;
    unsigned long dropped, duplicated, corrupted, late, eio, buf_error;
    unsigned long eagain, eintr, timeouts;
    unsigned long sync_shifted, gamma, saturated, shifted;
} sim_fault_counts;

#define SIM_FAULT_SLOTS 8

typedef struct sim_fault {
    hal_camera inner;
    sim_fault_config cfg;
    sim_fault_counts counts;
    sim_rng rng;
    /* private */
    uint8_t *slot[SIM_FAULT_SLOTS];
    bool slot_lent[SIM_FAULT_SLOTS];
    size_t slot_bytes;
    uint16_t *scratch, *scratch2;
    size_t scratch_n;
    bool dup_pending;
    hal_frame dup_frame;      /* a delivered frame to repeat (its data in slot dup_slot) */
    int dup_slot;
    bool gap_pending;
    unsigned long frame_no;   /* frames delivered from the inner camera (motion index) */
} sim_fault;

/* A configuration with every fault off (at = -1). */
void sim_fault_config_none(sim_fault_config *c);

/* Wraps inner (which must outlive the wrapper). The wrapper's open/start/stop/close
 * are the inner camera's. */
void sim_fault_init(sim_fault *f, hal_camera inner, const sim_fault_config *cfg);
void sim_fault_free(sim_fault *f);

extern const hal_camera_ops sim_fault_ops;

/* The wrapper as a camera. */
hal_camera sim_fault_camera(sim_fault *f);

/* Parses "drop=0.1,dup=@3,corrupt=%5,late=0.2,eio=@7,buferr=0.1,eagain=0.3,eintr=0.1,
 * timeout=@2,sync=1,gamma=1.3,gain=2,shift=0.5/0,late_us=8000,fseed=9" (a probability,
 * @index, %every, joined by +) onto c; keys absent keep their values.
 * Returns 0 or -1 with the reason. */
int sim_fault_parse(sim_fault_config *c, const char *spec, char *err, size_t errlen);

#endif
