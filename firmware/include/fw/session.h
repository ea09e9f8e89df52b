/*
 * The capture session: shows each pattern, takes the camera frame that shows it, hands
 * the frame to a sink (the streaming decoder, a capture writer, or both) and gives the
 * buffer straight back to the camera. It is where field faults are caught: timeouts,
 * EAGAIN/EINTR, I/O errors, buffers flagged corrupt, dropped and duplicated frames, and a
 * projector sync that reports another pattern than the one asked for.
 *
 * Policy: a frame whose sync names another pattern, or that repeats the previous frame's
 * sequence number, is handed back and the next one taken; a corrupt frame or a timeout
 * re-shows the same pattern (up to max_retries times per pattern).
 *
 * Lost frames are retaken. A frame is lost when the driver dropped frames before it
 * (HAL_FRAME_ERR_DROPPED, or a gap in the sequence numbers), when its exposure started
 * late (HAL_FRAME_ERR_LATE), or when the dequeue fails with an I/O error (HAL_EIO, the
 * frame gone with it). The projector then shows pattern k again and the camera's next
 * frame of it is taken, up to max_retakes_per_pattern times a pattern (default 2) and
 * max_retakes times a scan (default 4); past either bound the session fails with
 * FW_ELOST: "frames were lost: N of M patterns' frames did not arrive (a dropped, b with
 * a device I/O error, c late), more than the R retakes a pattern (or scan) allows".
 * What a retake means for the sequence: the frames stay in pattern order, one frame a
 * pattern, but a retaken frame is later in time than its place in the sequence would
 * have it (by a frame period or more a retake), so the sequence spans more time. Nothing
 * compensates for that: the capture's motion checks (fw/framecheck.h: the image's
 * translation between the first and the last pattern-free images) see whatever moved
 * over the longer span, and a scan that moved is refused as moved (FW_EMOVED) whether
 * or not frames were retaken. A recording (a replayed capture) cannot show a pattern
 * again: its next frame is the next pattern's, which the sync check refuses (FW_ESTEP);
 * a capture directory that lacks a frame file is refused when it is opened, naming the
 * file (hal/capture.h).
 *
 * Anything beyond these bounds fails the session with a reason a nurse can act on
 * ("the camera stopped delivering frames: scan again").
 */
#ifndef WOUNDSCAN_FW_SESSION_H
#define WOUNDSCAN_FW_SESSION_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal/hal.h"
#include "pdecore/pattern.h"

typedef struct fw_sink {
    /* Starts the sequence of n patterns (once a session: lost frames are retaken within
     * it). Returns 0 or a negative code. */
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

#define FW_SESSION_RETAKES_PER_PATTERN 2
#define FW_SESSION_RETAKES 4

typedef struct fw_session_opts {
    int nbuffers;          /* camera buffers to stream with (default 4) */
    int timeout_ms;        /* per dequeue (default 500) */
    int max_retries;       /* per pattern, after a timeout or a corrupt frame (default 3) */
    int max_retakes_per_pattern; /* lost frames retaken, per pattern (default 2) */
    int max_retakes;       /* lost frames retaken, per scan (default 4) */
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
    int retakes;           /* lost frames retaken (the patterns shown again) */
    int lost_dropped;      /* frames lost: dropped by the driver (a flag or a sequence gap) */
    int lost_eio;          /*   with a device I/O error (HAL_EIO) */
    int lost_late;         /*   flagged late (HAL_FRAME_ERR_LATE) */
    int patterns_lost;     /* patterns that lost at least one frame */
    int damaged_retried;   /* the sink found the frame's data damaged (FW_EDAMAGED) */
} fw_session_stats;

/* Default options. */
fw_session_opts fw_session_defaults(void);

/* Runs one capture sequence. cam and proj must be opened (cam->ops->open done); the
 * session starts and stops streaming. Returns 0, or a negative HAL_E* code, FW_ESTEP,
 * FW_EDAMAGED or FW_ELOST (above), or the sink's code (PDE_E* or FW_ENOMEM for the decode sink),
 * with a one-line reason in err,
 * worded by fw_fail (fw/status.h). */
int fw_session_run(const hal_camera *cam, const hal_projector *proj, const pde_pattern *patterns,
                   int n, const fw_session_opts *opts, const fw_sink *sink,
                   fw_session_stats *stats, char *err, size_t errlen);

#endif
