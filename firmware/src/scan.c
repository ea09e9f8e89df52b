/*
 * Session -> streaming decoder -> triangulation.
 */
#include "fw/clock.h"
#include "fw/scan.h"
#include "fw/capture_sink.h"
#include "fw/status.h"
#include "fw/decode_sink.h"
#include "hal/capture.h"
#include "pdecore/sl_motion.h"
#include "pdecore/tri.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

fw_scan_opts fw_scan_defaults(void)
{
    fw_scan_opts o;
    memset(&o, 0, sizeof o);
    o.session = fw_session_defaults();
    o.keep_white = true;
    return o;
}

int fw_scan_alloc(fw_scan *s, int width, int height, bool keep_white)
{
    size_t n = (size_t)width * (size_t)height;
    memset(s, 0, sizeof *s); /* every field but the arrays: zero (a still, plain scan) */
    s->width = width;
    s->height = height;
    s->borrowed = false;
    s->X = malloc(n * sizeof *s->X);
    s->Y = malloc(n * sizeof *s->Y);
    s->Z = malloc(n * sizeof *s->Z);
    s->sigma = malloc(n * sizeof *s->sigma);
    s->x_q16 = malloc(n * sizeof *s->x_q16);
    s->modulation = malloc(n * sizeof *s->modulation);
    s->status = malloc(n);
    s->level = calloc(n, 1);
    s->white = keep_white ? calloc(n, sizeof *s->white) : NULL;
    if (!s->X || !s->Y || !s->Z || !s->sigma || !s->x_q16 || !s->modulation || !s->status ||
        !s->level || (keep_white && !s->white)) {
        fw_scan_free(s);
        return FW_ENOMEM;
    }
    return 0;
}

void fw_scan_free(fw_scan *s)
{
    if (s->borrowed) {
        s->X = s->Y = s->Z = s->sigma = NULL;
        s->x_q16 = NULL;
        s->modulation = NULL;
        s->status = NULL;
        s->level = NULL;
        s->white = NULL;
        s->borrowed = false;
        return;
    }
    free(s->X);
    free(s->Y);
    free(s->Z);
    free(s->sigma);
    free(s->x_q16);
    free(s->modulation);
    free(s->status);
    free(s->level);
    free(s->white);
    s->X = s->Y = s->Z = s->sigma = NULL;
    s->x_q16 = NULL;
    s->modulation = NULL;
    s->status = NULL;
    s->level = NULL;
    s->white = NULL;
}

int fw_scan_cause_code(int cause)
{
    switch (cause) {
    case PDE_SL_CAUSE_OUT_OF_SYNC: return FW_SCAN_ESYNC;
    case PDE_SL_CAUSE_MOVED: return FW_SCAN_EMOVED;
    case PDE_SL_CAUSE_DARK: return FW_SCAN_EDARK;
    case PDE_SL_CAUSE_BLURRED: return FW_SCAN_EBLURRED;
    case PDE_SL_CAUSE_SATURATED: return FW_SCAN_ESATURATED;
    default: return 0;
    }
}

char *fw_scan_cause_text(const pde_sl_verdict *v, char *out, size_t len)
{
    double f = 100.0 * v->fraction_q16 / 65536.0;
    switch (v->cause) {
    case PDE_SL_CAUSE_OUT_OF_SYNC:
        snprintf(out, len, "the projector and camera were out of step, or frames came in the wrong "
                           "order (%.0f%% of the well-lit image disagrees with the patterns)", f);
        break;
    case PDE_SL_CAUSE_MOVED:
        snprintf(out, len, "the scanner or the patient moved during the scan (%.0f%% of the "
                           "well-lit image disagrees between frames)", f);
        break;
    case PDE_SL_CAUSE_DARK:
        snprintf(out, len, "too dark: %.0f%% of the image saw too little projector light", f);
        break;
    case PDE_SL_CAUSE_BLURRED:
        snprintf(out, len, "out of focus or blurred: the finest patterns unreadable in %.0f%% of the "
                           "lit image", f);
        break;
    case PDE_SL_CAUSE_SATURATED:
        snprintf(out, len, "saturated: %.0f%% of the image too bright", f);
        break;
    default:
        if (len > 0) {
            out[0] = '\0';
        }
        break;
    }
    return out;
}

int fw_scan_x_direction(const pde_rig *rig)
{
    /* u = fx (R0 . X + t0) / (R2 . X + t2) + cx at X = (x, 0, z): du/dx at x = 0 has the
     * sign of R00 (R22 z + t2) - R20 (R02 z + t0) (fx > 0) */
    const double z = 150.0;
    const pde_real *R = rig->R, *t = rig->t;
    double num = (double)R[0] * ((double)R[8] * z + (double)t[2]) -
                 (double)R[6] * ((double)R[2] * z + (double)t[0]);
    return num > 0 ? 1 : num < 0 ? -1 : 0;
}

/* one band of rows of the triangulation, on the context's pool */
typedef struct tri_job {
    const pde_tri *t;
    fw_scan *s;
    pde_real k, floor_px;
    int n;
    int rc[FW_POOL_MAX_THREADS];
    size_t valid[FW_POOL_MAX_THREADS];
} tri_job;

static void tri_band(void *arg, int i)
{
    tri_job *j = arg;
    fw_scan *s = j->s;
    const int y0 = (int)((int64_t)i * s->height / j->n), y1 = (int)((int64_t)(i + 1) * s->height / j->n);
    j->rc[i] = pde_tri_points_fx_rows(j->t, y0, y1, s->x_q16, s->modulation, s->level, j->k,
                                      j->floor_px, s->X, s->Y, s->Z, s->sigma, &j->valid[i]);
}

/* The points from a ready triangulator, in bands on pool when it has threads (NULL:
 * none); t0 is when triangulation started. */
static int triangulate_with(fw_scan *s, const pde_tri *t, const pde_sl_decoder *dec,
                            double noise_dn, double t0, fw_pool *pool, char *err, size_t errlen)
{
    pde_real k = 0, floor_px = 0;
    if (noise_dn <= 0) {
        noise_dn = 3.0 * pow(2.0, s->bit_depth - 10);
    }
    pde_sl_sigma_model(dec, (pde_real)noise_dn, &k, &floor_px);
    int rc;
    if (pool != NULL && pool->nthreads > 1 && pool->nthreads <= s->height) {
        /* one band of rows per thread (pdecore/tri.h: the same bits as one call) */
        tri_job j = {t, s, k, floor_px, pool->nthreads, {0}, {0}};
        fw_pool_run(pool, tri_band, &j, j.n);
        rc = 0;
        s->valid = 0;
        for (int i = 0; i < j.n; i++) {
            rc = rc ? rc : j.rc[i];
            s->valid += j.valid[i];
        }
    } else {
        rc = pde_tri_points_fx_levels(t, s->x_q16, s->modulation, s->level, k, floor_px, s->X,
                                      s->Y, s->Z, s->sigma, &s->valid);
    }
    s->triangulate_ms = fw_now_ms() - t0;
    if (rc) {
        return fw_fail(err, errlen, rc, "triangulation failed");
    }
    size_t total = (size_t)s->width * (size_t)s->height;
    s->lit = total > s->counts[PDE_SL_SHADOW] ? total - s->counts[PDE_SL_SHADOW] : 0;
    s->valid_fraction = s->lit ? (double)s->valid / (double)s->lit : 0.0;
    return 0;
}

int fw_scan_triangulate_in(fw_ctx *c, fw_scan *s, const pde_sl_decoder *dec, double noise_dn,
                           char *err, size_t errlen)
{
    double t0 = fw_now_ms();
    const pde_tri *t = NULL;
    int rc = fw_ctx_tri(c, &s->rig, &t);
    if (rc) {
        s->triangulate_ms = fw_now_ms() - t0;
        return fw_fail(err, errlen, rc, rc == FW_ENOMEM ? "triangulation"
                                                        : "the calibration was refused by triangulation");
    }
    return triangulate_with(s, t, dec, noise_dn, t0, &c->pool, err, errlen);
}

int fw_scan_triangulate(fw_scan *s, const pde_sl_decoder *dec, double noise_dn, char *err,
                        size_t errlen)
{
    fw_ctx c;
    fw_ctx_init(&c);
    int rc = fw_scan_triangulate_in(&c, s, dec, noise_dn, err, errlen);
    fw_ctx_release(&c);
    return rc;
}

/* The per-pixel arrays of a width x height scan in c's slots. Returns 0 or FW_ENOMEM. */
static int scan_arrays_in(fw_ctx *c, fw_scan *s, int width, int height, bool keep_white,
                          bool depth_only)
{
    size_t n = (size_t)width * (size_t)height;
    s->width = width;
    s->height = height;
    s->borrowed = true;
    if (!depth_only) {
        s->X = fw_ctx_scratch(c, FW_STAGE_SCAN, FW_CTX_SCAN_X, n * sizeof *s->X);
        s->Y = fw_ctx_scratch(c, FW_STAGE_SCAN, FW_CTX_SCAN_Y, n * sizeof *s->Y);
        s->sigma = fw_ctx_scratch(c, FW_STAGE_SCAN, FW_CTX_SCAN_SIGMA, n * sizeof *s->sigma);
    }
    s->Z = fw_ctx_scratch(c, FW_STAGE_SCAN, FW_CTX_SCAN_Z, n * sizeof *s->Z);
    s->x_q16 = fw_ctx_scratch(c, FW_STAGE_SCAN, FW_CTX_SCAN_XQ16, n * sizeof *s->x_q16);
    s->modulation = fw_ctx_scratch(c, FW_STAGE_SCAN, FW_CTX_SCAN_MOD, n * sizeof *s->modulation);
    s->status = fw_ctx_scratch(c, FW_STAGE_SCAN, FW_CTX_SCAN_STATUS, n);
    s->level = fw_ctx_scratch(c, FW_STAGE_SCAN, FW_CTX_SCAN_LEVEL, n);
    s->white = keep_white ? fw_ctx_scratch(c, FW_STAGE_SCAN, FW_CTX_SCAN_WHITE, n * sizeof *s->white) : NULL;
    if ((!depth_only && (!s->X || !s->Y || !s->sigma)) || !s->Z || !s->x_q16 || !s->modulation ||
        !s->status || !s->level || (keep_white && !s->white)) {
        fw_scan_free(s);
        return FW_ENOMEM;
    }
    if (keep_white) {
        memset(s->white, 0, n * sizeof *s->white); /* a capture without a white frame */
    }
    return 0;
}

/* Hand motion (pdecore/sl_motion.h), before the finish: the even-step residual's motion
 * part taken out. s->X, written only by the triangulation, is the scratch. */
static void motion_compensate(fw_scan *s, fw_decode_sink *ds)
{
    size_t bytes = (size_t)s->width * (size_t)s->height * sizeof *s->X;
    size_t need = pde_sl_motion_workspace_size(&ds->dec, NULL);
    if (need > 0 && need <= bytes) {
        if (ds->nbands > 0) { /* fed in bands on the pool's threads: the same result */
            (void)pde_sl_band_motion_compensate(&ds->dec, ds->bands, ds->nbands, NULL, s->X, bytes, NULL);
        } else {
            (void)pde_sl_motion_compensate(&ds->dec, NULL, s->X, bytes, NULL);
        }
    }
}

/* After the finish (phase sets): the islands of another period rejected, a neighbour's
 * jump of 4 projector px (or a quarter of the finest period when smaller) breaking a
 * region (a wrong period jumps by a whole one; a surface's neighbours differ by about
 * 1 px; a steep wall's strips stay joined down the columns), regions below
 * FW_SCAN_ISLAND_PX pixels dropped. moved: the pixels motion_dc rejected before, which
 * count with the islands. Adds to s->motion_q16, fills the counts; returns
 * FW_SCAN_EMOVED with the reason when more than an eighth of the decoded pixels were
 * rejected so and the decoder named no other cause, else 0. */
#define FW_SCAN_ISLAND_PX 64
static int motion_islands(fw_scan *s, const pde_sl_decoder *dec, uint32_t moved, char *err,
                          size_t errlen)
{
    uint32_t rejected = 0, regions = 0;
    size_t bytes = (size_t)s->width * (size_t)s->height * sizeof *s->X;
    size_t need = pde_sl_islands_workspace_size(s->width, s->height);
    if (!dec->has_phase || need == 0 || need > bytes) {
        return 0;
    }
    int32_t jump = dec->period_q16 / 4 < 4 * 65536 ? dec->period_q16 / 4 : 4 * 65536;
    (void)pde_sl_islands(s->width, s->height, s->x_q16, s->status, jump, FW_SCAN_ISLAND_PX, s->X,
                         bytes, &rejected, &regions);
    rejected = rejected < s->counts[PDE_SL_VALID] ? rejected : s->counts[PDE_SL_VALID];
    uint32_t decoded = s->counts[PDE_SL_VALID] + moved;
    s->counts[PDE_SL_VALID] -= rejected;
    s->counts[PDE_SL_MISMATCH] += rejected;
    rejected += moved;
    uint32_t isl_q16 = decoded ? (uint32_t)(((uint64_t)rejected << 16) / decoded) : 0;
    s->motion_q16 += isl_q16;
    /* a dark or blurred capture falls apart into islands of noise: its own cause stands */
    if (s->verdict.cause == PDE_SL_CAUSE_NONE && rejected > 0 && (uint64_t)rejected * 8u > decoded) {
        pde_sl_verdict v = s->verdict;
        v.cause = PDE_SL_CAUSE_MOVED;
        v.fraction_q16 = s->motion_q16;
        char why[200];
        snprintf(err, errlen, "%s: scan again", fw_scan_cause_text(&v, why, sizeof why));
        return FW_SCAN_EMOVED;
    }
    return 0;
}

/* After the finish (temporal sets): the valid pixels whose fine and cue sequences saw
 * different light (the texture moved under them, fw_framecheck_dc_reject) made
 * inconsistent; returns how many (they join the islands in the motion signature). */
static uint32_t motion_dc(fw_scan *s, const fw_framecheck *fc, double noise_dn)
{
    if (noise_dn <= 0) {
        noise_dn = 3.0 * pow(2.0, (s->bit_depth > 10 ? s->bit_depth : 10) - 10);
    }
    uint32_t rejected = 0;
    if (fw_framecheck_dc_reject(fc, noise_dn, s->x_q16, s->status, &rejected, NULL) != 0) {
        return 0;
    }
    rejected = rejected < s->counts[PDE_SL_VALID] ? rejected : s->counts[PDE_SL_VALID];
    s->counts[PDE_SL_VALID] -= rejected;
    s->counts[PDE_SL_INCONSISTENT] += rejected;
    return rejected;
}

/* The capture's own checks after a complete sequence (fw/framecheck.h): a lag between
 * projector and camera, image motion beyond o->max_motion_px; records the gamma and the
 * motion in s. Returns 0 or the cause's code with its line in err. */
static int check_sequence(const fw_framecheck *fc, const fw_scan_opts *o, fw_scan *s, char *err,
                          size_t errlen)
{
    int lag = fw_framecheck_step(fc);
    if (lag != 0) {
        return fw_fail(err, errlen, FW_ESTEP, "projector out of step by %d frame%s (its image "
                       "comes %s; woundscan calibrate-latency measures a latency)", lag,
                       lag == 1 || lag == -1 ? "" : "s", lag > 0 ? "late" : "early");
    }
    double g = 0;
    s->gamma = fw_framecheck_gamma(fc, &g) == 0 ? g : 0;
    double dx = 0, dy = 0;
    s->motion_px = -1;
    if (fw_framecheck_motion(fc, &dx, &dy) == 0) {
        s->motion_px = sqrt(dx * dx + dy * dy);
        double lim = o->max_motion_px > 0 ? o->max_motion_px : FW_SCAN_MAX_MOTION_PX;
        if (s->motion_px > lim) {
            return fw_fail(err, errlen, FW_EMOVED, "the image moved by %.1f px (%+.1f, %+.1f) "
                           "between the first and the last patterns, at most %.1f px can be "
                           "measured", s->motion_px, dx, dy, lim);
        }
    }
    return 0;
}

int fw_scan_run_in(fw_ctx *c, hal_device *dev, const fw_scan_opts *opts, fw_scan *s,
                   char *err, size_t errlen)
{
    fw_scan_opts o = opts != NULL ? *opts : fw_scan_defaults();
    memset(s, 0, sizeof *s);
    s->motion_px = -1;
    const hal_capture *meta = dev->capture;
    if (meta == NULL) {
        return fw_fail(err, errlen, FW_EDEVICE, "the device gives no sensor size or calibration");
    }
    s->rig = dev->rig != NULL ? *dev->rig : meta->rig;
    s->bit_depth = meta->bit_depth;
    pde_pattern std[64];
    const pde_pattern *patterns = dev->patterns;
    int n = dev->npatterns;
    if (n == 0) {
        int rc = pde_pattern_standard_set(s->rig.projector.width, std, 64, &n);
        if (rc) {
            return fw_fail(err, errlen, rc, "no standard pattern set for a projector %d px wide",
                           s->rig.projector.width);
        }
        patterns = std;
    }
    hal_camera_format want = {meta->width, meta->height,
                              meta->bit_depth <= 8 ? HAL_PIX_Y8 : HAL_PIX_Y16, meta->bit_depth};
    int rc = dev->camera.ops->open(dev->camera.ctx, &want);
    if (rc) {
        return fw_fail(err, errlen, rc, "the camera did not open");
    }
    if (want.width != meta->width || want.height != meta->height) {
        return fw_fail(err, errlen, FW_EDEVICE, "the camera gives %dx%d frames, the calibration is for %dx%d",
                       want.width, want.height, meta->width, meta->height);
    }
    if (scan_arrays_in(c, s, meta->width, meta->height, o.keep_white, o.depth_only) != 0) {
        return fw_fail(err, errlen, FW_ENOMEM, "a %dx%d scan", meta->width, meta->height);
    }
    s->bit_depth = want.bit_depth;
    if (c->one_shot) {
        /* the decoder's workspace large enough to become the triangulator's (fw/ctx.h);
         * out of memory here only leaves it to the decoder's own size */
        (void)fw_ctx_buf(c, FW_CTX_DECODER, pde_tri_workspace_size(&s->rig));
    }
    if (o.threads > 0 && (rc = fw_ctx_threads(c, o.threads)) != 0) {
        return fw_fail(err, errlen, rc, "%d decoder threads", o.threads);
    }
    fw_decode_sink ds;
    fw_decode_sink_init(&ds, s->width, s->height, s->bit_depth, s->rig.projector.width,
                        s->rig.projector.height, s->white);
    ds.ctx = c;
    ds.cfg.x_direction = fw_scan_x_direction(&s->rig);
    ds.cfg.hand_held = 1; /* the device is held in a hand (pdecore/sl_motion.h) */
    if (o.noise_dn > 0) {
        ds.cfg.noise_q4 = (int)(o.noise_dn * 16.0 + 0.5) > 1 ? (int)(o.noise_dn * 16.0 + 0.5) : 1;
    }
    {
        fw_sink sink = fw_decode_sink_ops(&ds);
        fw_tee tee;
        if (o.tee != NULL) {
            sink = fw_sink_tee(&tee, sink, *o.tee);
        }
        double t0 = fw_now_ms();
        rc = fw_session_run(&dev->camera, &dev->projector, patterns, n, &o.session, &sink,
                            &s->session, err, errlen);
        if (rc == 0) {
            rc = check_sequence(&ds.check, &o, s, err, errlen);
        }
        pde_sl_repeat rp;
        if (rc == 0 && pde_sl_gray_repeat(&ds.dec, ds.nbands > 0 ? ds.bands : NULL, ds.nbands, &rp) == 0 &&
            rp.frame >= 0) {
            /* single Gray patterns: two frames show one pattern (pdecore/sl_motion.h) */
            rc = fw_fail(err, errlen, FW_ESTEP, "projector out of step from frame %d (it shows "
                         "frame %d's pattern again: the projector a frame behind or ahead)",
                         rp.frame, rp.frame - 1);
        }
        if (rc == 0) {
            motion_compensate(s, &ds);
            rc = fw_decode_sink_finish(&ds, s->x_q16, s->modulation, s->status, s->level);
            int jr = rc == 0 || rc == PDE_ECORRUPT ? pde_sl_judge(&ds.dec, 0, &s->verdict) : rc;
            if (rc == PDE_ECORRUPT && jr == 0 && s->gamma > 0 &&
                (s->gamma > FW_SCAN_GAMMA_OFF || s->gamma < 1.0 / FW_SCAN_GAMMA_OFF)) {
                /* the sequence error's cause: a projector gamma the phase cannot take */
                rc = fw_fail(err, errlen, FW_EGAMMA, "the phase frames show a projector gamma of "
                             "%.1f where 1 is needed (%.0f%% of the well-lit image disagrees with "
                             "the patterns)", s->gamma, 100.0 * s->verdict.fraction_q16 / 65536.0);
            } else if (rc == PDE_ECORRUPT && jr == 0) {
                char why[200];
                snprintf(err, errlen, "%s: scan again", fw_scan_cause_text(&s->verdict, why, sizeof why));
                rc = fw_scan_cause_code(s->verdict.cause);
                rc = rc != 0 ? rc : FW_SCAN_ESYNC;
            } else if (rc) {
                fw_fail(err, errlen, rc, "decoding failed");
            }
        }
        s->decode_ms = fw_now_ms() - t0;
        memcpy(s->counts, ds.dec.counts, sizeof s->counts);
        s->motion_q16 = s->verdict.sequence_q16;
        s->faint_is_shadow = ds.check.temporal;
        uint32_t moved = 0;
        if (rc == 0) {
            moved = s->moved_px = motion_dc(s, &ds.check, o.noise_dn);
            rc = motion_islands(s, &ds.dec, moved, err, errlen);
        }
        if (rc == 0) {
            rc = fw_scan_triangulate_in(c, s, &ds.dec, o.noise_dn, err, errlen);
        }
    }
    fw_decode_sink_free(&ds);
    if (rc) {
        fw_scan_free(s);
    }
    return rc;
}

int fw_scan_run(hal_device *dev, const fw_scan_opts *opts, fw_scan *s, char *err, size_t errlen)
{
    fw_ctx c;
    fw_ctx_init(&c);
    c.one_shot = true;
    int rc = fw_scan_run_in(&c, dev, opts, s, err, errlen);
    if (rc == 0) {
        /* the arrays become the scan's own; the rest of the context goes */
        s->X = fw_ctx_take(&c, FW_CTX_SCAN_X);
        s->Y = fw_ctx_take(&c, FW_CTX_SCAN_Y);
        s->Z = fw_ctx_take(&c, FW_CTX_SCAN_Z);
        s->sigma = fw_ctx_take(&c, FW_CTX_SCAN_SIGMA);
        s->x_q16 = fw_ctx_take(&c, FW_CTX_SCAN_XQ16);
        s->modulation = fw_ctx_take(&c, FW_CTX_SCAN_MOD);
        s->status = fw_ctx_take(&c, FW_CTX_SCAN_STATUS);
        s->level = fw_ctx_take(&c, FW_CTX_SCAN_LEVEL);
        s->white = s->white != NULL ? fw_ctx_take(&c, FW_CTX_SCAN_WHITE) : NULL;
        s->borrowed = false;
    }
    fw_ctx_release(&c);
    return rc;
}
