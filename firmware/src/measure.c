/*
 * Scan -> filled surface -> margin -> lid -> metrics -> model -> record -> report.
 */
#include "fw/clock.h"
#include "fw/measure.h"
#include "fw/status.h"
#include "pdecore/lid.h"
#include "pdecore/model.h"
#include "pdecore/record.h"
#include "pdecore/wound.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

fw_measure_opts fw_measure_defaults(void)
{
    fw_measure_opts o;
    memset(&o, 0, sizeof o);
    o.margin_sd_mm = -1;
    return o;
}

void fw_measurement_free(fw_measurement *m)
{
    if (!m->borrowed) {
        free(m->lid_X);
        free(m->lid_Y);
        free(m->lid_Z);
        free(m->mask);
        free(m->margin);
        free(m->proposed);
    }
    m->borrowed = false;
    m->lid_X = m->lid_Y = m->lid_Z = NULL;
    m->mask = NULL;
    m->margin = NULL;
    m->proposed = NULL;
    m->proposed_n = 0;
    m->report.margin.proposed = NULL;
    m->report.margin.proposed_n = 0;
}

/* pde_lid_fill_holes in the context's solver slot, grown once to what the scan needs
 * (the call says how much when it is short). */
static int fill_holes(fw_ctx *c, pde_lid_scan *ls, int max_px, const uint8_t *within, int *filled)
{
    size_t need = pde_lid_fill_workspace_size(ls->width, ls->height);
    pde_lid_fill_info info;
    int rc = PDE_ENOSPC;
    for (int tries = 0; tries < 2 && rc == PDE_ENOSPC; tries++) {
        void *ws = fw_ctx_scratch(c, FW_STAGE_FILL, FW_CTX_SOLVER, need);
        if (ws == NULL) {
            rc = FW_ENOMEM;
            break;
        }
        rc = pde_lid_fill_holes(ls, max_px, within, ws, fw_ctx_bytes(c, FW_CTX_SOLVER), &info);
        need = info.work_needed;
    }
    fw_ctx_end(c, FW_STAGE_FILL);
    *filled = rc == 0 ? info.filled : 0;
    return rc;
}

static int margin_error(int rc, int where, const char *what, char *err, size_t errlen)
{
    switch (rc) {
    case PDE_EDEGEN:
        snprintf(err, errlen, "the %s crosses or touches itself (edge %d): trace it again", what, where);
        break;
    case PDE_ERANGE:
        snprintf(err, errlen, "the %s leaves the image (vertex %d)", what, where);
        break;
    case PDE_EDOM:
        snprintf(err, errlen, "the %s has a coordinate that is not a number (vertex %d)", what, where);
        break;
    default:
        snprintf(err, errlen, "the %s needs at least 3 distinct points", what);
        break;
    }
    return rc;
}

/* The edge the scan shows round image point (ax, ay): pde_wound_auto_margin's proposal
 * over a 720 px window. *xy points into the FW_CTX_MARGIN_XY slot (free again: copy it
 * before that slot is taken). Returns 0, FW_ENOMEM, or pdecore's refusal (info->reason). */
static int auto_edge(fw_ctx *c, const fw_scan *s, const hal_capture *meta, double ax, double ay,
                     pde_real **out, int *nv, pde_wound_auto_info *info)
{
    pde_wound_surface surf = {s->X, s->Y, s->Z, s->width, s->height, s->width, 1};
    pde_wound_auto_params p;
    memset(&p, 0, sizeof p);
    memset(info, 0, sizeof *info);
    p.aim_x = (pde_real)ax;
    p.aim_y = (pde_real)ay;
    p.window_half_px = 360;
    /* the 720 px window spans a strongly curved limb or heel: a quadric skin leaves the
     * dome's flanks "below the skin" and the region leaks (heel-ulcer: +97% area) */
    p.skin_degree = 4;
    size_t bytes = pde_wound_auto_workspace_size(&p);
    if (bytes == 0) {
        return PDE_EINVAL;
    }
    void *ws = fw_ctx_scratch(c, FW_STAGE_MARGIN, FW_CTX_SOLVER, bytes);
    pde_real *white = NULL;
    size_t n = (size_t)s->width * (size_t)s->height;
    if (s->white != NULL) {
        white = fw_ctx_scratch(c, FW_STAGE_MARGIN, FW_CTX_WINDOW, n * sizeof *white);
    }
    const int cap = 8192;
    pde_real *xy = fw_ctx_scratch(c, FW_STAGE_MARGIN, FW_CTX_MARGIN_XY, 2 * (size_t)cap * sizeof *xy);
    if (ws == NULL || xy == NULL || (s->white != NULL && white == NULL)) {
        fw_ctx_end(c, FW_STAGE_MARGIN);
        return FW_ENOMEM;
    }
    pde_cview wv = {NULL, 0, 0, 0};
    if (white != NULL) {
        int black = meta != NULL ? meta->black_level : 0;
        for (size_t k = 0; k < n; k++) {
            white[k] = (pde_real)((int)s->white[k] - black);
        }
        wv.data = white;
        wv.width = s->width;
        wv.height = s->height;
        wv.stride = s->width;
    }
    int rc = pde_wound_auto_margin(&surf, &wv, &p, xy, cap, nv, info, ws, bytes);
    fw_ctx_end(c, FW_STAGE_MARGIN); /* the polygon stays in its slot until copied */
    *out = xy;
    return rc;
}

/* the margin: the given or recorded outline, or a proposal from the aim point */
static int take_margin(fw_ctx *c, fw_scan *s, const hal_capture *meta, const fw_measure_opts *o,
                       fw_measurement *m, char *err, size_t errlen)
{
    if (meta != NULL && meta->has_aim) {
        m->has_aim = true;
        m->aim[0] = meta->aim[0];
        m->aim[1] = meta->aim[1];
    }
    if (o->auto_margin) {
        pde_real *xy = NULL;
        int nv = 0;
        pde_wound_auto_info info;
        double ax = m->has_aim ? m->aim[0] : (s->width - 1) / 2.0;
        double ay = m->has_aim ? m->aim[1] : (s->height - 1) / 2.0;
        int rc = auto_edge(c, s, meta, ax, ay, &xy, &nv, &info);
        if (rc == FW_ENOMEM || rc == PDE_EINVAL) {
            return fw_fail(err, errlen, rc, "the automatic margin");
        }
        if (rc) {
            snprintf(err, errlen, "no wound found at the aim point: %s",
                     pde_wound_auto_reason_str(info.reason));
            return rc;
        }
        m->margin = fw_ctx_scratch(c, FW_STAGE_MEASURE, FW_CTX_MARGIN, 2 * (size_t)nv * sizeof *m->margin);
        for (int i = 0; m->margin != NULL && i < 2 * nv; i++) {
            m->margin[i] = (double)xy[i];
        }
        m->margin_n = nv;
        m->report.margin.automatic = true;
    } else {
        const double *src = o->outline;
        int nv = o->outline_n;
        if (src == NULL && meta != NULL && meta->outline_n > 0) {
            src = &meta->outline[0][0];
            nv = meta->outline_n;
        }
        if (src == NULL || nv == 0) {
            return fw_fail(err, errlen, FW_ENOOUTLINE, "the capture has no outline");
        }
        m->margin = fw_ctx_scratch(c, FW_STAGE_MEASURE, FW_CTX_MARGIN, 2 * (size_t)nv * sizeof *m->margin);
        if (m->margin != NULL) {
            memcpy(m->margin, src, 2 * (size_t)nv * sizeof *m->margin);
        }
        m->margin_n = nv;
    }
    if (m->margin == NULL) {
        return fw_fail(err, errlen, FW_ENOMEM, "the margin");
    }
    m->report.margin.vertices = m->margin_n;
    return 0;
}

/* A model cloud over the inside pixels' box of a w-wide grid (the model's sampling runs
 * over the cloud's pixels: the box holds every inside pixel, in the same order). */
static pde_model_cloud inside_cloud(const pde_real *X, const pde_real *Y, const pde_real *Z,
                                    const pde_real *sigma, const uint8_t *mask, int w,
                                    const int box[4])
{
    size_t off = (size_t)box[1] * (size_t)w + (size_t)box[0];
    pde_model_cloud c = {X + off, Y + off, Z + off, box[2] - box[0] + 1, box[3] - box[1] + 1,
                         w, 1, mask + off, w, PDE_WOUND_INSIDE,
                         sigma != NULL ? sigma + off : NULL, sigma != NULL ? w : 0};
    return c;
}

/* The lifted margin (3D, on the lid) and the model fit over the inside pixels. */
static int fit_model(fw_ctx *c, const fw_scan *s, const fw_measurement *m, const pde_real *xy,
                     const fw_measure_opts *o, const int box[4], pde_model *model)
{
    int w = s->width, h = s->height;
    pde_wound_surface lid = {m->lid_X, m->lid_Y, m->lid_Z, w, h, w, 1};
    int count = 0;
    int rc = pde_wound_margin_lift_count(xy, m->margin_n, &count);
    pde_real *mxyz = rc == 0 ? fw_ctx_scratch(c, FW_STAGE_MODEL, FW_CTX_LIFT, 3 * (size_t)count * sizeof *mxyz) : NULL;
    if (rc == 0 && mxyz == NULL) {
        return FW_ENOMEM;
    }
    if (rc == 0) {
        rc = pde_wound_margin_lift(&lid, xy, m->margin_n, mxyz, NULL, count, &count);
    }
    pde_model_params p;
    pde_model_params_default(&p);
    p.density_g_cm3 = (pde_real)o->density_g_cm3;
    size_t bytes = pde_model_workspace_size(&p);
    void *work = rc == 0 ? fw_ctx_scratch(c, FW_STAGE_MODEL, FW_CTX_MODEL, bytes) : NULL;
    if (rc == 0 && work == NULL) {
        rc = FW_ENOMEM;
    }
    if (rc == 0) {
        pde_model_cloud bed = inside_cloud(s->X, s->Y, s->Z, s->sigma, m->mask, w, box);
        pde_model_cloud lc = inside_cloud(m->lid_X, m->lid_Y, m->lid_Z, NULL, m->mask, w, box);
        rc = pde_model_fit(mxyz, count, &bed, &lc, &p, work, bytes, model);
    }
    fw_ctx_end(c, FW_STAGE_MODEL);
    return rc;
}

/* How closely the bed rebuilt from the encoded record matches the measured bed: RMS
 * along the model's axis, mm (NaN when the record cannot be read back). */
static double record_rms(fw_ctx *c, const fw_scan *s, const fw_measurement *m, const uint8_t *buf,
                         size_t len, const int box[4])
{
    size_t bytes = pde_record_bed_rms_workspace_size(buf, len);
    void *work = bytes > 0 ? fw_ctx_scratch(c, FW_STAGE_RECORD, FW_CTX_SOLVER, bytes) : NULL;
    pde_model_cloud cloud = inside_cloud(s->X, s->Y, s->Z, NULL, m->mask, s->width, box);
    pde_model_rms_info info;
    if (work == NULL || pde_record_bed_rms(buf, len, &cloud, 4096, work, bytes, &info) != 0) {
        return NAN;
    }
    return info.rms_mm;
}

/* Fills the rows x0..x1 of rows y0..y1 of a w-wide array with NaN. */
static void nan_box(pde_real *a, int w, const int box[4])
{
    for (int j = box[1]; j <= box[3]; j++) {
        pde_real *row = a + (size_t)j * (size_t)w;
        for (int i = box[0]; i <= box[2]; i++) {
            row[i] = NAN;
        }
    }
}


/* Appends the decoder's own reason, when it has one, to a "...: scan again" refusal:
 * "...; too dark: 97% of the image saw too little projector light: scan again" (and
 * motion after it when the decoded image's signature is at least FW_MEASURE_MOTION_Q16:
 * both lost pixels); when it has none, motion: with the decoded image's signature (fw_scan.motion_q16) when at
 * least FW_MEASURE_MOTION_Q16, else with local_q16, the signature where the coverage
 * fell short, when at least a quarter. */
#define FW_MEASURE_MOTION_Q16 3277 /* 5% */
static void append_cause(const pde_sl_verdict *sv, uint32_t motion_q16, uint32_t local_q16, char *err,
                         size_t errlen)
{
    char why[400];
    why[0] = '\0';
    if (sv->cause != PDE_SL_CAUSE_NONE) {
        fw_scan_cause_text(sv, why, sizeof why);
        if (sv->cause != PDE_SL_CAUSE_MOVED && motion_q16 >= FW_MEASURE_MOTION_Q16) {
            /* blur or dim light, and motion too: both lost pixels */
            pde_sl_verdict mv = *sv;
            mv.cause = PDE_SL_CAUSE_MOVED;
            mv.fraction_q16 = motion_q16;
            size_t used = strlen(why);
            why[used++] = ';';
            why[used++] = ' ';
            fw_scan_cause_text(&mv, why + used, sizeof why - used);
        }
    } else if (motion_q16 >= FW_MEASURE_MOTION_Q16) {
        pde_sl_verdict mv = *sv;
        mv.cause = PDE_SL_CAUSE_MOVED;
        mv.fraction_q16 = motion_q16;
        fw_scan_cause_text(&mv, why, sizeof why);
    } else if (local_q16 >= 16384u) {
        snprintf(why, sizeof why, "the scanner or the patient moved during the scan (%.0f%% of the "
                 "well-lit pixels there disagree between frames)", 100.0 * local_q16 / 65536.0);
    }
    const char *tail = ": scan again";
    size_t len = strlen(err), tl = strlen(tail);
    if (why[0] != '\0' && len > tl && strcmp(err + len - tl, tail) == 0) {
        err[len - tl] = '\0';
        size_t used = strlen(err);
        snprintf(err + used, errlen - used, "; %s: scan again", why);
    }
}

/* Motion's signature where the coverage fell short (the region of shortfall: the
 * inside, the ring, or the outline's two sides as pde_lid_coverage counts them): the
 * inconsistent and mismatched pixels over the lit, unsaturated ones there, Q16. The
 * rim is where motion costs most (a steep wall turns a small shift into a large one),
 * so the whole image's signature can stay low while the outline's is high. */
static uint32_t shortfall_motion_q16(const fw_scan *s, const pde_lid_masks *lm, int shortfall)
{
    const int w = lm->width, h = lm->height;
    uint64_t lit = 0, bad = 0;
    for (int j = lm->box.y0; j <= lm->box.y1; j++) {
        for (int i = lm->box.x0; i <= lm->box.x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            bool in = lm->mask[k] == PDE_WOUND_INSIDE, ring = lm->mask[k] == PDE_WOUND_RING;
            bool member;
            if (shortfall == PDE_LID_SHORT_INSIDE) {
                member = in;
            } else if (shortfall == PDE_LID_SHORT_RING) {
                member = ring;
            } else {
                member = (ring && lm->gap[k] == PDE_WOUND_RING) ||
                         (in && (i == 0 || j == 0 || i == w - 1 || j == h - 1 ||
                                 lm->mask[k - 1] != PDE_WOUND_INSIDE || lm->mask[k + 1] != PDE_WOUND_INSIDE ||
                                 lm->mask[k - (size_t)w] != PDE_WOUND_INSIDE ||
                                 lm->mask[k + (size_t)w] != PDE_WOUND_INSIDE));
            }
            if (!member || s->status[k] == PDE_SL_SHADOW || s->status[k] == PDE_SL_SATURATED) {
                continue;
            }
            lit++;
            bad += s->status[k] == PDE_SL_INCONSISTENT || s->status[k] == PDE_SL_MISMATCH;
        }
    }
    return lit ? (uint32_t)((bad << 16) / lit) : 0u;
}

/* The masks, the fill within the margin, the bed's smoothing, the lid and the metrics
 * for the margin xy (nv vertices, checked): what a measurement is for one margin. The
 * bed (s's arrays) is filled and smoothed in place; m's lid and mask arrays are the
 * margin's. ibox: the inside's box. */
static int measure_with(fw_ctx *c, fw_scan *s, const fw_measure_opts *o, pde_lid_scan *ls,
                        const uint8_t *raw, const pde_real *xy, int nv, fw_measurement *m,
                        int ibox[4], pde_wound_metrics *wm, char *err, size_t errlen)
{
    int w = s->width, h = s->height;
    size_t n = (size_t)w * (size_t)h;
    /* the lid: Z of the skin ring, biharmonic across the inside */
    double t0 = fw_now_ms();
    pde_lid_params lp = {o->ring_px, o->gap_px, o->skin_px, o->lid_step, 0};
    bool fresh[3];
    m->mask = fw_ctx_scratch(c, FW_STAGE_MEASURE, FW_CTX_MASK, n);
    m->lid_X = fw_ctx_scratch_fresh(c, FW_STAGE_MEASURE, FW_CTX_LID_X, n * sizeof *m->lid_X, &fresh[0]);
    m->lid_Y = fw_ctx_scratch_fresh(c, FW_STAGE_MEASURE, FW_CTX_LID_Y, n * sizeof *m->lid_Y, &fresh[1]);
    m->lid_Z = fw_ctx_scratch_fresh(c, FW_STAGE_MEASURE, FW_CTX_LID_Z, n * sizeof *m->lid_Z, &fresh[2]);
    uint8_t *gap = fw_ctx_scratch(c, FW_STAGE_MEASURE, FW_CTX_GAP, n);
    pde_lid_masks lm = {m->mask, gap, w, h, {0, 0, -1, -1}, {0, 0, -1, -1}, {0, 0, -1, -1}, 0, 0};
    size_t mbytes = pde_lid_masks_workspace_size(xy, nv, w, h, &lp);
    void *mwork = fw_ctx_scratch(c, FW_STAGE_MASKS, FW_CTX_SOLVER2, mbytes);
    if (!m->mask || !m->lid_X || !m->lid_Y || !m->lid_Z || !gap || !mwork) {
        return fw_fail(err, errlen, FW_ENOMEM, "the lid");
    }
    /* the skin just outside the margin is skipped (gap_px): its decoding is disturbed
     * by the wound's wall (blur and shadow at the rim), and the lid, clamped to the
     * ring's slope, would carry that across the wound */
    int rc = pde_lid_masks_make(xy, nv, &lp, &lm, mwork, mbytes);
    fw_ctx_end(c, FW_STAGE_MASKS);
    if (rc) {
        fw_fail(err, errlen, rc, "the margin's masks could not be made");
        return rc;
    }
    /* everything below works in the masks' window: outside it the masks are OUTSIDE
     * and the lid NaN (kept NaN from the context's last measurement, or filled now) */
    const int box[4] = {lm.box.x0, lm.box.y0, lm.box.x1, lm.box.y1};
    {
        int all[4] = {0, 0, w - 1, h - 1};
        const int *dirty = c->lid_box_valid && !fresh[0] && !fresh[1] && !fresh[2] ? c->lid_box : all;
        nan_box(m->lid_X, w, dirty);
        nan_box(m->lid_Y, w, dirty);
        nan_box(m->lid_Z, w, dirty);
        memcpy(c->lid_box, box, sizeof box);
        c->lid_box_valid = true;
    }
    /* the inside's box: the bed's smoothing, the model */
    ibox[0] = lm.inside.x0;
    ibox[1] = lm.inside.y0;
    ibox[2] = lm.inside.x1;
    ibox[3] = lm.inside.y1;
    pde_lid_coverage_info cov;
    rc = pde_lid_coverage(raw, &lm, &cov);
    if (rc) {
        if (cov.shortfall == PDE_LID_SHORT_INSIDE) {
            snprintf(err, errlen, "too little of the wound decoded (%.0f%%, at least 50%% needed): scan again",
                     cov.inside ? 100.0 * (double)cov.inside_decoded / (double)cov.inside : 0.0);
        } else if (cov.shortfall == PDE_LID_SHORT_RING) {
            snprintf(err, errlen, "too little skin round the outline decoded (%.0f%%, at least 50%% needed): scan again",
                     cov.ring ? 100.0 * (double)cov.ring_decoded / (double)cov.ring : 0.0);
        } else {
            snprintf(err, errlen, "no valid data along the outline (%.0f%% of it decoded, at least 25%% needed): scan again",
                     cov.edge ? 100.0 * (double)cov.edge_decoded / (double)cov.edge : 0.0);
        }
        append_cause(&s->verdict, s->motion_q16, shortfall_motion_q16(s, &lm, cov.shortfall), err,
                     errlen);
        return FW_ECOVERAGE;
    }
    int more = 0;
    rc = fill_holes(c, ls, w * h, m->mask, &more);
    m->filled_px += more;
    if (rc) {
        fw_fail(err, errlen, rc, "hole filling failed");
    }
    if (rc == 0 && o->smooth_steps > 0) {
        size_t sbytes = pde_lid_smooth_workspace_size(&lm);
        void *swork = fw_ctx_scratch(c, FW_STAGE_SMOOTH, FW_CTX_SOLVER, sbytes);
        rc = swork == NULL ? FW_ENOMEM : pde_lid_smooth_bed(ls, &lm, o->smooth_steps, swork, sbytes);
        fw_ctx_end(c, FW_STAGE_SMOOTH);
        if (rc) {
            fw_fail(err, errlen, rc, "the bed could not be smoothed");
        }
    }
    if (rc == 0 && s->status != NULL && !s->faint_is_shadow) {
        /* the fill in a wall's shadow, moved behind the shadow line (fw/measure.h), after the
         * smoothing, which would lift it again; not for a temporal set, whose SHADOW also
         * marks lit pixels (fw_scan.faint_is_shadow) */
        pde_lid_shadow_info shi;
        rc = pde_lid_shadow_bound(ls, raw, s->status, m->mask, &s->rig, FW_MEASURE_SHADOW_REACH_PX, &shi);
        if (rc) {
            fw_fail(err, errlen, rc, "the shadow's bound failed");
        }
        m->shadow_px = shi.shadowed;
        m->shadow_deepened_px = shi.deepened;
        m->shadow_unseen_mm3 = (double)shi.unseen_mm3;
    }
    pde_lid_info li;
    memset(&li, 0, sizeof li);
    if (rc == 0) {
        size_t lbytes = pde_lid_workspace_size(&lm, &lp);
        void *lwork = fw_ctx_scratch(c, FW_STAGE_LID, FW_CTX_SOLVER, lbytes);
        rc = lwork == NULL ? FW_ENOMEM
                           : pde_lid_build(ls, raw, &lm, &lp, m->lid_X, m->lid_Y, m->lid_Z, &li,
                                           lwork, lbytes);
        fw_ctx_end(c, FW_STAGE_LID);
        if (rc == PDE_EEMPTY) {
            snprintf(err, errlen, "too little valid skin round the outline (%d of %d samples): scan again",
                     li.ring_valid, li.ring_total);
            return FW_ECOVERAGE;
        }
        if (rc) {
            fw_fail(err, errlen, rc, "the lid could not be built");
        }
    }
    m->t_lid = fw_now_ms() - t0;
    if (rc) {
        return rc;
    }

    /* metrics */
    t0 = fw_now_ms();
    pde_wound_input in;
    memset(&in, 0, sizeof in);
    pde_wound_surface bed = {s->X, s->Y, s->Z, w, h, w, 1};
    pde_wound_surface lid = {m->lid_X, m->lid_Y, m->lid_Z, w, h, w, 1};
    pde_cview sig = {s->sigma, w, h, w};
    in.bed = bed;
    in.bed_sigma = sig;
    in.lid = lid;
    in.margin_xy = xy;
    in.margin_n = nv;
    in.margin_sd_mm = (pde_real)o->margin_sd_mm;
    in.margin_corr_mm = (pde_real)(o->margin_corr_mm > 0 ? o->margin_corr_mm : 0);
    /* the lid's offset error: the ring's noise averaged over its samples */
    in.lid_sd_mm = li.lid_sd_mm;
    in.noise_corr_px = 1;
    /* the max depth averaged over about 0.4 mm (fw/measure.h) */
    in.max_depth_smooth_px = 4;
    size_t wbytes = pde_wound_workspace_size(&in); /* 0: refused, as the measurement says */
    void *work = fw_ctx_scratch(c, FW_STAGE_METRICS, FW_CTX_MODEL, wbytes);
    if (rc == 0 && work == NULL) {
        rc = FW_ENOMEM;
    }
    if (rc == 0) {
        rc = pde_wound_measure(&in, work, wbytes, wm);
    }
    if (rc == 0 && m->shadow_unseen_mm3 > 0) {
        /* the shadowed floor's range, a uniform spread (fw/measure.h, "Shadows") */
        wm->sd.volume_mm3 = (pde_real)hypot((double)wm->sd.volume_mm3, m->shadow_unseen_mm3 / sqrt(12.0));
    }
    fw_ctx_end(c, FW_STAGE_METRICS);
    m->t_metrics = fw_now_ms() - t0;
    if (rc) {
        if (rc == PDE_EEMPTY) {
            snprintf(err, errlen, "too few valid points inside or along the outline to measure: scan again");
            return FW_ECOVERAGE;
        }
        return fw_fail(err, errlen, rc, "the measurement failed");
    }
    return 0;
}

/* the edge is traced where the bed lies this far under the skin fit at least (3 x the
 * skin's robust scale, pde_wound_auto_params.trace_mm): beyond it, not trusted to check
 * an outline by */
#define FW_EDGE_MAX_TRACE_DEPTH_MM 0.3

/* The detected edge round the aim point (the outline's centroid without one), copied
 * into m->proposed (doubles, the report's) and *edge (pde_real, room for the pulled
 * outline after it). 0 with *edge NULL when no edge is found, or when the skin is so
 * rough or noisy that the edge is traced deeper than FW_EDGE_MAX_TRACE_DEPTH_MM (*rough
 * set then); FW_ENOMEM. */
static int find_edge(fw_ctx *c, const fw_scan *s, const hal_capture *meta, fw_measurement *m,
                     pde_real **edge, int *ne, bool *rough)
{
    double ax = 0, ay = 0;
    if (m->has_aim) {
        ax = m->aim[0];
        ay = m->aim[1];
    } else {
        /* the area centroid of the outline */
        double a2 = 0;
        for (int k = 0; k < m->margin_n; k++) {
            const double *p = m->margin + 2 * k, *q = m->margin + 2 * ((k + 1) % m->margin_n);
            double cr = p[0] * q[1] - q[0] * p[1];
            a2 += cr;
            ax += (p[0] + q[0]) * cr;
            ay += (p[1] + q[1]) * cr;
        }
        if (!(fabs(a2) > 0)) {
            return 0;
        }
        ax /= 3 * a2;
        ay /= 3 * a2;
    }
    pde_real *xy = NULL;
    int nv = 0;
    pde_wound_auto_info info;
    int rc = auto_edge(c, s, meta, ax, ay, &xy, &nv, &info);
    if (rc) {
        return rc == FW_ENOMEM ? rc : 0;
    }
    if (info.trace_depth_mm > FW_EDGE_MAX_TRACE_DEPTH_MM) {
        /* a rough or noisy skin: the edge is traced where the bed is that deep already,
         * too far inside the wound's rim to judge an outline by */
        *rough = true;
        return 0;
    }
    /* the edge, the pulled outline, and inward_volume's offsets, fully pulled outline and
     * inward outline */
    size_t room = 2 * (size_t)nv + 7 * (size_t)m->margin_n;
    pde_real *e = fw_ctx_scratch(c, FW_STAGE_MEASURE, FW_CTX_PULLED, room * sizeof *e);
    m->proposed = fw_ctx_scratch(c, FW_STAGE_MEASURE, FW_CTX_EDGE, 2 * (size_t)nv * sizeof *m->proposed);
    if (e == NULL || m->proposed == NULL) {
        m->proposed = NULL;
        return FW_ENOMEM;
    }
    for (int i = 0; i < 2 * nv; i++) {
        e[i] = xy[i];
        m->proposed[i] = (double)xy[i];
    }
    m->proposed_n = nv;
    *edge = e;
    *ne = nv;
    return 0;
}

/* The outline's offsets from the edge (*ti), and where it strays beyond the edge's
 * tolerance the figures of the outline pulled onto the edge (*cwm; the edge itself when
 * the pulled outline is not simple). Returns 0 with both, 1 when nothing was compared
 * (the outline keeps to the edge, or the comparison could not be measured: ti->moved
 * says which), FW_ENOMEM. The bed is as it was on return. */
static int compare_trace(fw_ctx *c, fw_scan *s, const fw_measure_opts *o, pde_lid_scan *ls,
                         const uint8_t *raw, const pde_real *xy, pde_real *edge, int ne,
                         fw_measurement *m, pde_wound_trace_info *ti, pde_wound_metrics *cwm)
{
    int w = s->width, h = s->height, nv = m->margin_n;
    pde_wound_surface bed = {s->X, s->Y, s->Z, w, h, w, 1};
    pde_real *pulled = edge + 2 * (size_t)ne;
    if (pde_wound_trace_offsets(&bed, xy, nv, edge, ne, (pde_real)o->edge_tol_mm, NULL, pulled, ti) != 0) {
        memset(ti, 0, sizeof *ti);
        return 1;
    }
    m->report.margin.checked = true;
    m->report.margin.trace_mean_mm = ti->mean_mm;
    m->report.margin.trace_rms_mm = ti->rms_mm;
    m->report.margin.trace_max_mm = ti->max_mm;
    m->report.margin.off_fraction = ti->off_fraction;
    if (ti->moved == 0) {
        return 1;
    }
    const pde_real *cmp = pulled;
    int ncmp = nv;
    if (pde_wound_margin_check(pulled, nv, w, h, NULL) != 0) {
        cmp = edge;
        ncmp = ne;
    }
    /* the bed, kept while the other margin fills and smooths it */
    size_t n = (size_t)w * (size_t)h;
    int planes = s->sigma != NULL ? 4 : 3;
    pde_real *keep = fw_ctx_scratch(c, FW_STAGE_EDGE, FW_CTX_BED_SAVE, (size_t)planes * n * sizeof *keep);
    if (keep == NULL) {
        fw_ctx_end(c, FW_STAGE_EDGE);
        return FW_ENOMEM;
    }
    pde_real *plane[4] = {s->X, s->Y, s->Z, s->sigma};
    for (int p = 0; p < planes; p++) {
        memcpy(keep + (size_t)p * n, plane[p], n * sizeof *keep);
    }
    int filled = m->filled_px;
    int ibox[4];
    char err[256];
    int rc = measure_with(c, s, o, ls, raw, cmp, ncmp, m, ibox, cwm, err, sizeof err);
    for (int p = 0; p < planes; p++) {
        memcpy(plane[p], keep + (size_t)p * n, n * sizeof *keep);
    }
    m->filled_px = filled;
    fw_ctx_end(c, FW_STAGE_EDGE);
    return rc == FW_ENOMEM ? rc : rc != 0 ? 1 : 0;
}

/* The wall the trace cuts off (fw/measure.h, "The trace's inward excursions"): the
 * outline with every vertex that lies inside the detected edge moved onto it, measured
 * over the same bed and lid; returns its volume less wm's, each net of its raised volume
 * (0 when it cannot be measured or is not larger). The edge's buffer has room after the pulled outline (find_edge). */
static double inward_volume(fw_ctx *c, const fw_scan *s, const fw_measurement *m, const pde_real *xy,
                            pde_real *edge, int ne, const pde_wound_metrics *wm)
{
    int w = s->width, h = s->height, nv = m->margin_n;
    pde_real *off = edge + 2 * (size_t)ne + 2 * (size_t)nv;
    pde_real *onto = off + nv, *in = onto + 2 * (size_t)nv;
    pde_wound_surface bed = {s->X, s->Y, s->Z, w, h, w, 1};
    pde_wound_trace_info ti;
    if (pde_wound_trace_offsets(&bed, xy, nv, edge, ne, 0, off, onto, &ti) != 0) {
        return 0;
    }
    int moved = 0;
    for (int i = 0; i < nv; i++) {
        bool inside = off[i] < 0;
        moved += inside;
        in[2 * i] = inside ? onto[2 * i] : xy[2 * i];
        in[2 * i + 1] = inside ? onto[2 * i + 1] : xy[2 * i + 1];
    }
    if (moved == 0 || pde_wound_margin_check(in, nv, w, h, NULL) != 0) {
        return 0;
    }
    pde_wound_input wi;
    memset(&wi, 0, sizeof wi);
    pde_wound_surface lid = {m->lid_X, m->lid_Y, m->lid_Z, w, h, w, 1};
    wi.bed = bed;
    wi.lid = lid;
    wi.margin_xy = in;
    wi.margin_n = nv;
    size_t bytes = pde_wound_workspace_size(&wi);
    void *work = bytes > 0 ? fw_ctx_scratch(c, FW_STAGE_METRICS, FW_CTX_MODEL, bytes) : NULL;
    pde_wound_metrics im;
    int rc = work != NULL ? pde_wound_measure(&wi, work, bytes, &im) : PDE_ENOSPC;
    fw_ctx_end(c, FW_STAGE_METRICS);
    /* net of the raised volume: over skin the bed's noise lies as much in front of the lid
     * as behind it, and the volume alone (behind) would count half of it */
    double dv = rc == 0 ? ((double)im.value.volume_mm3 - (double)im.value.raised_volume_mm3) -
                              ((double)wm->value.volume_mm3 - (double)wm->value.raised_volume_mm3)
                        : 0;
    return dv > 0 && isfinite(dv) ? dv : 0;
}

/* The outline's sensitivity: every figure's sd gets, in quadrature, how much it changes
 * when the outline follows the edge; a change over 5% of the area or the volume refuses
 * the measurement (FW_EOFFEDGE); one over 1%, or a trace more than 2 mm off the edge
 * anywhere, is a warning (*off_edge). */
static int weigh_trace(const pde_wound_metrics *wm, const pde_wound_metrics *cwm,
                       const pde_wound_trace_info *ti, fw_report *r, bool *off_edge, char *err,
                       size_t errlen)
{
    pde_metrics sd = wm->sd;
    for (int i = 0; i < PDE_METRIC_GEOMETRIC; i++) {
        double d = (double)pde_metric_get(&wm->value, i) - (double)pde_metric_get(&cwm->value, i);
        pde_real *v = pde_metric_at(&sd, i);
        if (isfinite(d)) {
            *v = (pde_real)hypot((double)*v, d);
        }
    }
    double a = wm->value.area_mm2, v = wm->value.volume_mm3;
    double da = (a - cwm->value.area_mm2) / a, dv = (v - cwm->value.volume_mm3) / (v > 0 ? v : 1);
    r->sd = sd;
    if (fabs(da) > 0.05 || fabs(dv) > 0.05) {
        return fw_fail(err, errlen, FW_EOFFEDGE,
                       "the outline lies up to %.1f mm off the wound's edge in the scan (RMS %.1f mm): "
                       "along the edge the area would be %+.0f%% and the volume %+.0f%% different",
                       (double)ti->max_mm, (double)ti->rms_mm, -100 * da, -100 * dv);
    }
    *off_edge = fabs(da) > 0.01 || fabs(dv) > 0.01 || ti->max_mm > 2.0;
    return 0;
}

int fw_measure_in(fw_ctx *c, fw_scan *s, const hal_capture *meta, const fw_measure_opts *opts,
                  fw_measurement *m, char *err, size_t errlen)
{
    fw_measure_opts o = opts != NULL ? *opts : fw_measure_defaults();
    if (o.ring_px <= 0) o.ring_px = 4;
    if (o.gap_px < 0) o.gap_px = 0;
    else if (o.gap_px == 0) o.gap_px = 3;
    if (o.skin_px == 0) o.skin_px = 40;
    if (o.max_hole_px <= 0) o.max_hole_px = 2500;
    if (o.lid_step <= 0) o.lid_step = 2;
    if (o.smooth_steps < 0) o.smooth_steps = 0;
    else if (o.smooth_steps == 0) o.smooth_steps = 8;
    if (o.margin_sd_mm < 0) o.margin_sd_mm = 0.2;
    if (o.margin_corr_mm == 0) o.margin_corr_mm = 0.5;
    if (!(o.edge_tol_mm > 0)) o.edge_tol_mm = 0.6;
    if (o.density_g_cm3 <= 0) o.density_g_cm3 = 1.05;
    memset(m, 0, sizeof *m);
    m->borrowed = true; /* the lid, mask and margin arrays are c's */
    /* the last measurement's outputs and any stage a failure left live are released */
    for (int st = FW_STAGE_MEASURE; st < FW_STAGE_COUNT; st++) {
        fw_ctx_end(c, st);
    }
    m->width = s->width;
    m->height = s->height;
    fw_report *r = &m->report;
    if (meta != NULL) {
        snprintf(r->capture, sizeof r->capture, "%s", meta->dir);
        snprintf(r->captured_at, sizeof r->captured_at, "%s", meta->captured_at);
    }
    r->quality.valid_fraction = s->valid_fraction;
    r->mass.density_g_cm3 = o.density_g_cm3;
    if (s->valid_fraction < 0.5) {
        snprintf(err, errlen, "only %.0f%% of the lit image could be decoded (at least 50%% needed): scan again",
                 100.0 * s->valid_fraction);
        append_cause(&s->verdict, s->motion_q16, 0, err, errlen);
        return FW_ECOVERAGE;
    }
    int w = s->width, h = s->height;
    size_t n = (size_t)w * (size_t)h;

    /* what was decoded, before anything is filled: the gates below judge it */
    pde_lid_scan ls = {s->X, s->Y, s->Z, s->sigma, w, h, &s->rig.camera};
    uint8_t *raw = fw_ctx_scratch(c, FW_STAGE_MEASURE, FW_CTX_RAW, n);
    if (raw == NULL) {
        return fw_fail(err, errlen, FW_ENOMEM, "the measurement");
    }
    pde_lid_decoded(&ls, raw);
    double t0 = fw_now_ms();
    int rc = fill_holes(c, &ls, o.max_hole_px, NULL, &m->filled_px);
    m->t_fill = fw_now_ms() - t0;
    if (rc) {
        fw_fail(err, errlen, rc, "hole filling failed");
        return rc;
    }

    t0 = fw_now_ms();
    rc = take_margin(c, s, meta, &o, m, err, errlen);
    m->t_margin = fw_now_ms() - t0;
    if (rc) {
        return rc;
    }
    /* the edge the scan shows, to check a clinician's outline against (before the margin's
     * own copy takes the slot the edge is traced in) */
    pde_real *edge = NULL;
    int ne = 0;
    bool rough = false;
    t0 = fw_now_ms(); /* the outline's check counts as the margin's time */
    if (!r->margin.automatic && !o.no_edge_check) {
        rc = find_edge(c, s, meta, m, &edge, &ne, &rough);
        if (rc == FW_ENOMEM) {
            return fw_fail(err, errlen, rc, "the outline's check");
        }
    }
    m->t_margin += fw_now_ms() - t0;
    pde_real *xy = fw_ctx_scratch(c, FW_STAGE_MEASURE, FW_CTX_MARGIN_XY, 2 * (size_t)m->margin_n * sizeof *xy);
    if (xy == NULL) {
        return fw_fail(err, errlen, FW_ENOMEM, "the measurement");
    }
    for (int i = 0; i < 2 * m->margin_n; i++) {
        xy[i] = (pde_real)m->margin[i];
    }
    int where = -1;
    rc = pde_wound_margin_check(xy, m->margin_n, w, h, &where);
    if (rc) {
        return margin_error(rc, where, m->report.margin.automatic ? "proposed margin" : "outline",
                            err, errlen);
    }
    /* the outline against that edge: where it strays beyond the edge's tolerance, the
     * outline pulled onto the edge is measured too (the bed kept and put back), and the
     * difference is the figures' sensitivity to the trace */
    pde_wound_trace_info ti;
    pde_wound_metrics cwm;
    int cmp_rc = 1;
    t0 = fw_now_ms();
    if (edge != NULL) {
        cmp_rc = compare_trace(c, s, &o, &ls, raw, xy, edge, ne, m, &ti, &cwm);
        if (cmp_rc == FW_ENOMEM) {
            return fw_fail(err, errlen, cmp_rc, "the outline's check");
        }
    }
    m->t_margin += fw_now_ms() - t0;
    if (edge == NULL && !r->margin.automatic && !o.no_edge_check) {
        fw_report_warn(r, rough ? "the skin round the wound is too uneven in the scan to check the "
                                  "outline against the wound's edge"
                                : "no wound edge was found in the scan round the aim point: the "
                                  "outline could not be checked against it");
    }

    int ibox[4];
    pde_wound_metrics wm;
    rc = measure_with(c, s, &o, &ls, raw, xy, m->margin_n, m, ibox, &wm, err, errlen);
    if (rc) {
        return rc;
    }
    raw = NULL;
    /* the wall the trace's inward excursions cut off, added back (fw/measure.h) */
    double inward_dv = edge != NULL && r->margin.checked ? inward_volume(c, s, m, xy, edge, ne, &wm) : 0;
    bool off_edge = false;
    if (cmp_rc == 0) {
        rc = weigh_trace(&wm, &cwm, &ti, r, &off_edge, err, errlen);
        if (rc) {
            return rc;
        }
    }
    m->inward_mm3 = inward_dv;
    wm.value.volume_mm3 = (pde_real)((double)wm.value.volume_mm3 + inward_dv);
    r->m = wm.value;
    if (cmp_rc != 0) {
        r->sd = wm.sd;
    }
    if (s->motion_px >= 0.2) { /* fw/measure.h, "Image motion" */
        r->sd.area_mm2 = (pde_real)hypot((double)r->sd.area_mm2,
                                         FW_MEASURE_MOTION_AREA * s->motion_px * (double)wm.value.area_mm2);
        r->sd.volume_mm3 = (pde_real)hypot((double)r->sd.volume_mm3,
                                           FW_MEASURE_MOTION_VOLUME * s->motion_px * (double)wm.value.volume_mm3);
    }
    if (off_edge) {
        fw_report_warn(r, "the outline strays from the wound's edge in the scan; the edge found is "
                          "proposed (margin.proposed_outline_px): check the outline");
    } else {
        m->proposed = NULL; /* kept only to be proposed */
        m->proposed_n = 0;
    }
    r->margin.proposed = m->proposed;
    r->margin.proposed_n = m->proposed_n;
    for (int i = PDE_METRIC_GEOMETRIC; i < PDE_METRIC_COUNT; i++) {
        *pde_metric_at(&r->sd, i) = NAN; /* the ruler figures: no sd */
    }
    r->quality.valid_fraction_in_margin = wm.valid_fraction;
    fw_report_derive(r);
    if (m->filled_px > 0) {
        fw_report_warn(r, "small gaps in the scan (highlights, shadows) were filled by interpolation");
    }
    if (wm.valid_fraction < 0.9) {
        fw_report_warn(r, "part of the wound bed was not seen; its depth was estimated");
    }
    if (wm.value.raised_volume_mm3 > 0.05 * (wm.value.volume_mm3 + 1.0)) {
        fw_report_warn(r, "tissue raised above the skin line (hypergranulation?)");
    }

    /* the PDE model: Bloor-Wilson bed and lid patches on the lifted margin */
    t0 = fw_now_ms();
    pde_model *model = fw_ctx_scratch(c, FW_STAGE_MEASURE, FW_CTX_MODEL_OBJ, sizeof *model);
    if (model != NULL) {
        memset(model, 0, sizeof *model);
    }
    rc = model == NULL ? FW_ENOMEM : ibox[2] < ibox[0] ? PDE_EEMPTY : fit_model(c, s, m, xy, &o, ibox, model);
    m->t_model = fw_now_ms() - t0;
    bool have_model = rc == 0;
    if (!have_model) {
        fw_report_warn(r, "the PDE model could not be fitted to this wound; metrics are from the grid");
    }

    /* the record: metrics and the model's coefficients */
    t0 = fw_now_ms();
    pde_record rec;
    memset(&rec, 0, sizeof rec);
    rec.margin_source = r->margin.automatic ? 1 : 0;
    pde_record_set_metrics(&rec, &wm);
    pde_real *coef = NULL;
    if (have_model) {
        int nc = PDE_MODEL_COEFS(model->N);
        coef = fw_ctx_scratch(c, FW_STAGE_RECORD, FW_CTX_COEF, 2 * (size_t)nc * sizeof *coef);
        const pde_bw_patch *pp[2] = {&model->bed, &model->lid};
        for (int k = 0; coef != NULL && k < 2; k++) {
            if (pde_model_patch_export(pp[k], coef + k * nc, nc) != 0) {
                coef = NULL;
                break;
            }
            pde_record_patch *rp = &rec.patch[k];
            rp->n_modes = model->N;
            rp->conditions = PDE_BW_POSITIONAL;
            rp->origin_mask = PDE_MODEL_ORIGIN_MASK;
            rp->a = model->a;
            rp->s = model->s;
            rp->t = model->t;
            rp->coef = coef + k * nc;
        }
        rec.n_patches = coef != NULL ? 2 : 0;
        const struct { int key; pde_real v; } vals[] = {
            {PDE_REC_MODEL_RMS, model->rms_mm}, {PDE_REC_MODEL_AREA, model->area_mm2},
            {PDE_REC_MODEL_VOLUME, model->volume_mm3},
            {PDE_REC_DENSITY, (pde_real)o.density_g_cm3},
            {PDE_REC_MASS, (pde_real)(o.density_g_cm3 * wm.value.volume_mm3 / 1000.0)},
            {PDE_REC_SOLID_MASS, model->solid_mass_g},
        };
        for (size_t i = 0; i < sizeof vals / sizeof vals[0]; i++) {
            rec.value[vals[i].key] = vals[i].v;
            rec.present |= 1u << vals[i].key;
        }
        r->model.modes = model->N;
        r->model.rms_mm = model->rms_mm;
        r->model.area_mm2 = model->area_mm2;
        r->model.volume_mm3 = model->volume_mm3;
        r->mass.solid_mass_g = model->solid_mass_g;
    } else {
        r->model.rms_mm = NAN;
        r->model.area_mm2 = NAN;
        r->model.volume_mm3 = NAN;
        r->mass.solid_mass_g = NAN;
    }
    rc = pde_record_encode(&rec, m->record, sizeof m->record, &m->record_bytes);
    if (rc == 0 && have_model) {
        r->model.record_rms_mm = record_rms(c, s, m, m->record, m->record_bytes, ibox);
        if (!(r->model.record_rms_mm <= 0.2)) {
            fw_report_warn(r, "the stored model rebuilds the bed less closely than 0.2 mm RMS");
        }
        double dm = fabs(r->mass.solid_mass_g - r->mass.mass_g);
        if (!(dm <= 0.005 * fabs(r->mass.mass_g) + 1e-4)) {
            fw_report_warn(r, "the PDE solid's mass and density x volume differ by more than 0.5%");
        }
    } else {
        r->model.record_rms_mm = NAN;
    }
    fw_ctx_end(c, FW_STAGE_RECORD);
    m->t_record = fw_now_ms() - t0;
    if (rc) {
        return fw_fail(err, errlen, rc, "the record could not be encoded");
    }
    r->model.record_bytes = (int)m->record_bytes;
    return 0;
}

int fw_measure(fw_scan *s, const hal_capture *meta, const fw_measure_opts *opts,
               fw_measurement *m, char *err, size_t errlen)
{
    fw_ctx c;
    fw_ctx_init(&c);
    int rc = fw_measure_in(&c, s, meta, opts, m, err, errlen);
    /* the outputs become the measurement's own (also on failure: whatever was built) */
    if (m->lid_X != NULL) m->lid_X = fw_ctx_take(&c, FW_CTX_LID_X);
    if (m->lid_Y != NULL) m->lid_Y = fw_ctx_take(&c, FW_CTX_LID_Y);
    if (m->lid_Z != NULL) m->lid_Z = fw_ctx_take(&c, FW_CTX_LID_Z);
    if (m->mask != NULL) m->mask = fw_ctx_take(&c, FW_CTX_MASK);
    if (m->margin != NULL) m->margin = fw_ctx_take(&c, FW_CTX_MARGIN);
    if (m->proposed != NULL) m->proposed = fw_ctx_take(&c, FW_CTX_EDGE);
    m->report.margin.proposed = m->proposed;
    m->borrowed = false;
    fw_ctx_release(&c);
    return rc;
}
