/*
 * The capture session's state machine (policy in fw/session.h).
 */
#include "fw/session.h"
#include "fw/status.h"

#include <stdbool.h>
#include <stdio.h>
#include <string.h>

fw_session_opts fw_session_defaults(void)
{
    fw_session_opts o;
    memset(&o, 0, sizeof o);
    o.nbuffers = 4;
    o.timeout_ms = 500;
    o.max_retries = 3;
    o.max_retakes_per_pattern = FW_SESSION_RETAKES_PER_PATTERN;
    o.max_retakes = FW_SESSION_RETAKES;
    return o;
}

enum outcome { GOT_FRAME, RETRY_PATTERN, LOST, FAIL, STEP };
enum lost_cause { LOST_DROPPED, LOST_EIO, LOST_LATE, LOST_NCAUSES };

/* Waits for the frame that shows pattern k. On GOT_FRAME *f is lent (caller requeues);
 * on LOST, *cause says how the frame was lost. */
static enum outcome take_frame(const hal_camera *cam, int k, const fw_session_opts *o,
                               uint32_t *last_seq, bool *have_seq, hal_frame *f,
                               fw_session_stats *st, int *rc, enum lost_cause *cause)
{
    int stale = 0;
    for (int spins = 0; spins < 64; spins++) {
        *rc = cam->ops->dequeue(cam->ctx, f, o->timeout_ms);
        if (*rc == HAL_EAGAIN || *rc == HAL_EINTR) {
            st->again++;
            continue;
        }
        if (*rc == HAL_ETIMEDOUT) {
            st->timeouts++;
            return RETRY_PATTERN;
        }
        if (*rc == HAL_EIO) {
            /* the frame is lost with the error: the next one's gap, or the driver's flag
             * that frames were lost before it, is this loss */
            *have_seq = false;
            *cause = LOST_EIO;
            return LOST;
        }
        if (*rc != 0) {
            return FAIL;
        }
        bool dup = *have_seq && f->sequence == *last_seq;
        bool gap = *have_seq && f->sequence != *last_seq + 1u && !dup;
        /* after an I/O error (or at the start) the loss a driver flags is the one
         * already counted (or none of this scan's) */
        bool dropped = *have_seq && (f->flags & HAL_FRAME_ERR_DROPPED);
        if (dup) {
            st->duplicates_skipped++;
            cam->ops->requeue(cam->ctx, f);
            continue;
        }
        *last_seq = f->sequence;
        *have_seq = true;
        if (f->flags & HAL_FRAME_ERR_CORRUPT) {
            st->corrupt_retried++;
            cam->ops->requeue(cam->ctx, f);
            return RETRY_PATTERN;
        }
        if (f->pattern_index != HAL_PATTERN_UNKNOWN && f->pattern_index != k) {
            /* a frame of an earlier pattern still in the queue (or one the light of
             * pattern k had not reached yet: hal/sync.h): take the next one. A pattern
             * not shown yet is a sync out of step (f is handed back; its pattern_index
             * stays readable), and so are earlier patterns frame after frame (below) */
            cam->ops->requeue(cam->ctx, f);
            if (f->pattern_index > k) {
                return STEP;
            }
            st->stale_skipped++;
            stale++;
            continue;
        }
        if (dropped || gap) {
            /* frames were lost before this one: pattern k is taken again, from a frame
             * the camera starts after it is shown again */
            cam->ops->requeue(cam->ctx, f);
            *cause = LOST_DROPPED;
            return LOST;
        }
        if (f->flags & HAL_FRAME_ERR_LATE) {
            cam->ops->requeue(cam->ctx, f);
            *cause = LOST_LATE;
            return LOST;
        }
        return GOT_FRAME;
    }
    if (stale > 32) {
        return STEP; /* f: the last of them */
    }
    *rc = HAL_ETIMEDOUT;
    return FAIL;
}

/* The refusal past the retake bounds: how many patterns lost frames, and how */
static int lost_fail(const fw_session_stats *st, int n, int k, const fw_session_opts *o, char *err,
                     size_t errlen)
{
    char how[128] = "";
    size_t used = 0;
    const int counts[LOST_NCAUSES] = {st->lost_dropped, st->lost_eio, st->lost_late};
    static const char *const words[LOST_NCAUSES] = {"dropped", "with a device I/O error", "late"};
    for (int c = 0; c < LOST_NCAUSES; c++) {
        if (counts[c] > 0 && used < sizeof how) {
            int m = snprintf(how + used, sizeof how - used, "%s%d %s", used > 0 ? ", " : "", counts[c],
                             words[c]);
            used += m > 0 ? (size_t)m : 0;
        }
    }
    bool scan = st->retakes >= o->max_retakes;
    return fw_fail(err, errlen, FW_ELOST, "frames were lost: %d of %d patterns' frames did not arrive "
                   "(%s), more than the %d retakes a %s allows (at pattern %d)", st->patterns_lost, n, how,
                   scan ? o->max_retakes : o->max_retakes_per_pattern, scan ? "scan" : "pattern", k);
}

static int run_once(const hal_camera *cam, const hal_projector *proj, const pde_pattern *patterns,
                    int n, const fw_session_opts *o, const fw_sink *sink, fw_session_stats *st,
                    char *err, size_t errlen)
{
    int rc = sink->begin(sink->ctx, patterns, n);
    if (rc) {
        if (rc == PDE_EUNSUP) {
            snprintf(err, errlen, "the decoder does not decode this set of patterns (it needs white "
                                  "and black with a complete Gray code, or phase sequences whose "
                                  "longest period or beat spans the projector)");
        } else if (rc == PDE_EORDER) {
            snprintf(err, errlen, "the patterns come in an order the decoder cannot stream (white "
                                  "and black before the Gray code, each Gray pattern next to its "
                                  "inverse)");
        } else {
            return fw_fail(err, errlen, rc, "the decoder refused the pattern sequence");
        }
        return rc;
    }
    uint32_t last_seq = 0;
    bool have_seq = false;
    for (int k = 0; k < n; k++) {
        int tries = 0, lost = 0;
        bool damaged = false, noise = false; /* the last try's frame: flagged, or noise */
        if (cam->ops->set_unread != NULL && sink->reads != NULL) {
            cam->ops->set_unread(cam->ctx, !sink->reads(sink->ctx, k));
        }
        for (;;) {
            rc = proj->ops->show(proj->ctx, k);
            if (rc) {
                return fw_fail(err, errlen, rc, "the projector failed to show pattern %d", k);
            }
            hal_frame f;
            int flagged = st->corrupt_retried;
            enum lost_cause cause = LOST_DROPPED;
            enum outcome out = take_frame(cam, k, o, &last_seq, &have_seq, &f, st, &rc, &cause);
            if (out == RETRY_PATTERN || out == GOT_FRAME) {
                damaged = st->corrupt_retried > flagged; /* this try: a frame flagged corrupt */
                noise = false;
            }
            if (out == GOT_FRAME) {
                int frc = sink->feed(sink->ctx, &f, k);
                cam->ops->requeue(cam->ctx, &f);
                if (frc == FW_EDAMAGED) {
                    /* the sink found the frame's data damaged: show the pattern again */
                    st->damaged_retried++;
                    damaged = noise = true;
                    out = RETRY_PATTERN;
                    rc = 0;
                } else if (frc) {
                    return fw_fail(err, errlen, frc, "frame %d was refused by the decoder", k);
                } else {
                    st->frames_fed++;
                    break;
                }
            }
            if (out == STEP && damaged) {
                /* the camera went on to the next pattern (a recording): it has no other */
                return fw_fail(err, errlen, FW_EDAMAGED, "the frame of pattern %d came %s, and the "
                               "camera has no other", k, noise ? "damaged (a band of rows reads as noise)"
                                                                : "flagged corrupt");
            }
            if (out == STEP && f.pattern_index < 0) {
                return fw_fail(err, errlen, FW_ESTEP, "the projector's sync names no pattern shown "
                               "while pattern %d is shown, frame after frame", k);
            }
            if (out == STEP) {
                return fw_fail(err, errlen, FW_ESTEP, "the projector's sync names pattern %d while "
                               "pattern %d is shown (out of step by %+d frames)", f.pattern_index, k,
                               f.pattern_index - k);
            }
            if (out == LOST) {
                int *count[LOST_NCAUSES] = {&st->lost_dropped, &st->lost_eio, &st->lost_late};
                (*count[cause])++;
                st->patterns_lost += lost == 0;
                if (lost >= o->max_retakes_per_pattern || st->retakes >= o->max_retakes) {
                    return lost_fail(st, n, k, o, err, errlen);
                }
                lost++;
                st->retakes++;
                rc = 0;
                continue; /* pattern k shown again */
            }
            if (out == FAIL) {
                const char *why = cam->ops->why != NULL ? cam->ops->why(cam->ctx) : NULL;
                if (why != NULL && why[0] != '\0') {
                    snprintf(err, errlen, "camera error at pattern %d: %s", k, why);
                    return rc;
                }
                return fw_fail(err, errlen, rc, "camera error at pattern %d", k);
            }
            if (++tries > o->max_retries) {
                if (rc == 0 && damaged) {
                    return fw_fail(err, errlen, FW_EDAMAGED, "the frames of pattern %d came %s %d "
                                   "times", k, noise ? "damaged (a band of rows reads as noise)"
                                                     : "flagged corrupt", tries);
                }
                snprintf(err, errlen, "the camera stopped delivering frames at pattern %d (%s): scan again",
                         k, fw_status_message(rc ? rc : HAL_ETIMEDOUT));
                return rc ? rc : HAL_ETIMEDOUT;
            }
        }
    }
    return 0;
}

int fw_session_run(const hal_camera *cam, const hal_projector *proj, const pde_pattern *patterns,
                   int n, const fw_session_opts *opts, const fw_sink *sink,
                   fw_session_stats *stats, char *err, size_t errlen)
{
    fw_session_opts o = opts != NULL ? *opts : fw_session_defaults();
    fw_session_stats local;
    fw_session_stats *st = stats != NULL ? stats : &local;
    memset(st, 0, sizeof *st);
    if (n < 1) {
        return fw_fail(err, errlen, HAL_EINVAL, "no patterns to capture");
    }
    int rc = proj->ops->load(proj->ctx, patterns, n);
    if (rc) {
        return fw_fail(err, errlen, rc, "the projector refused the pattern set");
    }
    if (o.exposure_us > 0) {
        rc = cam->ops->set_exposure(cam->ctx, o.exposure_us, o.gain > 0 ? o.gain : 1.0f);
        if (rc) {
            return fw_fail(err, errlen, rc, "the camera refused the exposure");
        }
    }
    rc = cam->ops->start(cam->ctx, o.nbuffers);
    if (rc) {
        return fw_fail(err, errlen, rc, "the camera did not start");
    }
    rc = run_once(cam, proj, patterns, n, &o, sink, st, err, errlen);
    cam->ops->stop(cam->ctx);
    proj->ops->blank(proj->ctx);
    return rc;
}
