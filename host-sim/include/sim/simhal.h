/*
 * The simulated device as HAL backends: a projector that shows a pattern set on the
 * scene and a camera that renders, on the fly, the frame of whatever the projector
 * shows, with a simulated clock. Like littlefs's emulated block device, it emulates
 * hardware, faults included, rather than mocking callers.
 *
 * Timeline: the projector changes image at vertical blanks every frame_period_us; show(k)
 * takes effect at the next blank. The camera is triggered: each dequeue exposes the next
 * frame, which starts at the first blank not earlier than the clock and after the
 * previous frame, and is ready exposure_us later; dequeue advances the simulated clock
 * to then (or by the timeout, returning HAL_ETIMEDOUT / HAL_EAGAIN, when that is
 * sooner). Frames carry consecutive sequence numbers, timestamp_us = start of exposure,
 * and pattern_index = the image the projector was told to show (the sync's word).
 *
 * Native knobs (physical faults of the device, set in sim_device_knobs):
 *   latency_frames  the projector puts an image on the light path this many frames
 *                   after its blank (1: "sync off by one": frame k shows image k-1)
 *   gamma           the projector's light is v^gamma (1.1: a 10% gamma error)
 *   exposure_gain   signal multiplier (2: overexposed, saturating)
 *   drift_mm_s      scene drift, mm/s in camera x, y, z (scene motion)
 * plus the optics' tremor (sim_optics.tremor_mm), sampled at each frame's time, and the
 * optics' motion per unit time (tremor_rms_mm, drift_mm_s): its time runs from when
 * pattern 0 of the loaded set is first shown, and its mean over the set's frames at the
 * frame period (consecutive frames) is taken away, so that the truth, at the nominal
 * pose, is the sequence's mean pose.
 *
 * Formats: Y16 (the sensor's bit depth), Y8 (the top 8 bits), Y10P at 10 bits, Y12P at
 * 12 bits; a request the sensor cannot give gets Y16. The frame size is the sensor's.
 */
#ifndef WOUNDSIM_SIMHAL_H
#define WOUNDSIM_SIMHAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal/hal.h"
#include "sim/render.h"
#include "sim/scene.h"

#define SIM_MAX_PATTERNS 256
#define SIM_MAX_BUFFERS 32

typedef struct sim_device_knobs {
    int latency_frames;      /* 0.. (0: images appear at the blank show() waited for) */
    double gamma;            /* 0: the optics' gamma */
    double exposure_gain;    /* 0 or 1: nominal */
    double drift_mm_s[3];
} sim_device_knobs;

/* The device: shared by its camera, projector and clock. Fields are private; use the
 * functions. */
typedef struct sim_device {
    const sim_scene *sc;
    sim_optics optics;
    sim_renderer *rend;
    sim_motion motion;
    sim_hand hand;           /* motion per unit time (optics.tremor_rms_mm, drift_mm_s) */
    bool hand_on;
    int64_t hand_t0;         /* when pattern 0 of the loaded set was first shown (-1: not yet) */
    double hand_mean[3];     /* the hand's mean over the set's frames from hand_t0 */
    sim_device_knobs knobs;
    uint64_t seed;
    int64_t now_us;          /* the simulated clock */
    int64_t frame_period_us; /* 16667: 60 Hz */
    /* projector */
    pde_pattern patterns[SIM_MAX_PATTERNS];
    int npatterns;
    int commanded;           /* last show(k) (-1 blank, -2 never) */
    int64_t commanded_at;    /* the blank it takes effect at */
    int history_k[64];       /* ring of (blank time, image) changes, for latency */
    int64_t history_t[64];
    int nhistory;
    int64_t shown_at[SIM_MAX_PATTERNS];
    /* camera */
    bool cam_open, streaming;
    hal_camera_format fmt;
    uint32_t exposure_us;
    float gain;
    int nbuffers;
    uint8_t *buf[SIM_MAX_BUFFERS];
    bool lent[SIM_MAX_BUFFERS];
    size_t frame_bytes;
    uint16_t *scratch;
    uint32_t sequence;
    int64_t last_start;
    /* statistics */
    int frames_rendered;
} sim_device;

/* Creates the device for a prepared scene (which must outlive it) with the optics of
 * the render; seed drives noise and tremor. Returns 0 or -1 with the reason. */
int sim_device_init(sim_device *d, const sim_scene *sc, const sim_optics *optics, uint64_t seed,
                    char *err, size_t errlen);
void sim_device_free(sim_device *d);

/* Physical fault knobs (see above). */
void sim_device_set_knobs(sim_device *d, const sim_device_knobs *k);

/* The operation tables; ctx is the sim_device. */
extern const hal_camera_ops sim_camera_ops;
extern const hal_projector_ops sim_projector_ops;
extern const hal_clock_ops sim_clock_ops;

/* Convenience: the three HAL objects of a device. */
hal_camera sim_device_camera(sim_device *d);
hal_projector sim_device_projector(sim_device *d);
hal_clock sim_device_clock(sim_device *d);

/* Packs width x height values into data (stride = hal_row_bytes(format, width)), with
 * hal_pack_row. */
void sim_frame_pack(uint8_t *data, hal_pixfmt format, int width, int height, const uint16_t *px);

#endif
