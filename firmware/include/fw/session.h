/*
 * The capture session: shows each pattern, takes the camera frame that shows it, hands
 * the frame to a sink (the streaming decoder, a capture writer, or both) and gives the
 * buffer straight back to the camera. It is where field faults are caught: timeouts,
 * EAGAIN/EINTR, I/O errors, buffers flagged corrupt, dropped and duplicated frames, and a
 * projector sync that reports another pattern than the one asked for.
 *
 * Policy: a frame whose sync names another pattern, or that repeats the previous frame's
 * sequence number, is handed back and the next one taken; a corrupt or late frame, or a
 * timeout, re-shows the same pattern (up to max_retries times per pattern); an I/O error
 * or a dropped-frame gap restarts the whole sequence (the sink is reset), up to
 * max_restarts times. Anything beyond that fails the session with a reason a nurse can
 * act on ("the camera stopped delivering frames: scan again").
 * A sink that returns FW_EDAMAGED from feed (the decode sink's damaged-band check,
 * fw/framecheck.h) has the pattern shown again like a corrupt frame; when every try
 * came damaged the session fails with FW_EDAMAGED. A frame whose sync names a pattern
 * not shown yet, or more than 32 frames of earlier patterns in 64 dequeues (where a
 * timeout was reported before), fails it with FW_ESTEP: the projector and camera out of
 * step, by how many frames.
 */
#ifndef WOUNDSCAN_FW_SESSION_H
#define WOUNDSCAN_FW_SESSION_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal/hal.h"
#include "pdecore/pattern.h"

typedef struct fw_sink {
    /* Starts (or restarts) a sequence of n patterns. Returns 0 or a negative code. */
    int (*begin)(void *ctx, const pde_pattern *patterns, int n);
    /* Takes frame k (showing patterns[k]); the frame's memory is valid only during the
     * call. Returns 0 or a negative code (which fails the session). */
    int (*feed)(void *ctx, const hal_frame *frame, int k);
    void *ctx;
    /* Optional (NULL: every frame is read): false when feed will not read frame k's
     * samples (the decoder passes over its pattern); the session then asks the camera
     * for it without samples (hal_camera_ops.set_unread), and feed may get data NULL. */
    bool (*reads)(void *ctx, int k);
} fw_sink;

typedef struct fw_session_opts {
    int nbuffers;          /* camera buffers to stream with (default 4) */
    int timeout_ms;        /* per dequeue (default 500) */
    int max_retries;       /* per pattern (default 3) */
    int max_restarts;      /* of the whole sequence (default 2) */
    uint32_t exposure_us;  /* 0: leave the camera's setting */
    float gain;
} fw_session_opts;

typedef struct fw_session_stats {
    int frames_fed;
    int stale_skipped;     /* sync named another pattern */
    int duplicates_skipped;
    int corrupt_retried;
    int timeouts;
    int again;             /* EAGAIN / EINTR */
    int restarts;
    int late_retried;
    int damaged_retried;   /* the sink found the frame's data damaged (FW_EDAMAGED) */
} fw_session_stats;

/* Default options. */
fw_session_opts fw_session_defaults(void);

/* Runs one capture sequence. cam and proj must be opened (cam->ops->open done); the
 * session starts and stops streaming. Returns 0, or a negative HAL_E* code, FW_ESTEP or
 * FW_EDAMAGED (above), or the sink's code (PDE_E* or FW_ENOMEM for the decode sink),
 * with a one-line reason in err,
 * worded by fw_fail (fw/status.h). */
int fw_session_run(const hal_camera *cam, const hal_projector *proj, const pde_pattern *patterns,
                   int n, const fw_session_opts *opts, const fw_sink *sink,
                   fw_session_stats *stats, char *err, size_t errlen);

#endif
