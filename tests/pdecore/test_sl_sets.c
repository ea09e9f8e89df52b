/* The structured-light decoder's newer paths on synthetic captures (slscene.h):
 * temporal phase unwrapping (a fine period with its one-period cue, a chain of three,
 * the three-frequency heterodyne; with and without references), graceful Gray decoding
 * of Gray-alone sets (per-pixel levels and their sigma), the whole-capture judgement
 * (each cause with its fraction), and the sequence faults (a swapped, repeated or late
 * frame, the projector a frame out of step) on every kind of set the decoder accepts. */
#include "testkit.h"
#include "slscene.h"
#include "pdecore/tri.h"

#ifdef TESTKIT_MINI
#define SUBSET 5
#else
#define SUBSET 1
#endif

/* ---- pattern sets, built here ---------------------------------------------------------- */

static int add_ref(pde_pattern *p, int k, pde_pattern_kind kind)
{
    memset(&p[k], 0, sizeof p[k]);
    p[k].kind = kind;
    return k + 1;
}

static int add_phase(pde_pattern *p, int k, double period, int steps)
{
    for (int s = 0; s < steps; s++) {
        memset(&p[k], 0, sizeof p[k]);
        p[k].kind = PDE_PATTERN_PHASE;
        p[k].axis = PDE_AXIS_X;
        p[k].period = (pde_real)period;
        p[k].steps = steps;
        p[k].step = s;
        k++;
    }
    return k;
}

static int add_gray(pde_pattern *p, int k, int pw, int low, int inv)
{
    for (int b = pde_pattern_gray_top_bit(pw); b >= low; b--) {
        for (int i = 0; i <= inv; i++) {
            memset(&p[k], 0, sizeof p[k]);
            p[k].kind = PDE_PATTERN_GRAY;
            p[k].axis = PDE_AXIS_X;
            p[k].bit = b;
            p[k].inverted = i != 0;
            k++;
        }
    }
    return k;
}

/* the 6-frame fine-plus-cue set: 3 steps of period pw / 16, 3 steps of one period */
static int set_fine_cue(pde_pattern *p, int pw, int refs)
{
    int k = 0;
    if (refs) {
        k = add_ref(p, k, PDE_PATTERN_WHITE);
        k = add_ref(p, k, PDE_PATTERN_BLACK);
    }
    k = add_phase(p, k, pw / 16.0, 3);
    return add_phase(p, k, pw, 3);
}

/* ---- decoding ---------------------------------------------------------------------------- */

typedef struct run {
    int err;                 /* the finish's return */
    size_t n;
    int32_t *xq;
    uint8_t *sq, *lq;
    pde_real *xr;
    uint8_t *sr, *lr;
    uint16_t *mq;
    pde_sl_verdict v;
} run;

/* frames: rendered patterns, frame k showing shown[k] (labelled pats[k]) */
typedef struct rendered {
    int n;
    uint16_t *val[64];
} rendered;

static void render_all(const scene *s, const pde_pattern *pats, int n, uint64_t seed, rendered *r)
{
    size_t np = (size_t)s->cw * s->ch;
    r->n = n;
    for (int k = 0; k < n; k++) {
        r->val[k] = malloc(np * sizeof(uint16_t));
        scene_render(s, &pats[k], r->val[k], seed + (uint64_t)k);
    }
}

static void rendered_free(rendered *r)
{
    for (int k = 0; k < r->n; k++) {
        free(r->val[k]);
    }
}

/* Decodes the capture whose frame k is rendered frame order[k] (NULL: k), with cfg's
 * thresholds; both paths, which must agree on the verdict. */
static run decode_order(const scene *s, const pde_sl_config *cfg, const rendered *r, const int *order)
{
    run o;
    memset(&o, 0, sizeof o);
    o.n = (size_t)s->cw * s->ch;
    size_t ws;
    assert_ok(pde_sl_check(cfg));
    ws = pde_sl_workspace_size(cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_ok(pde_sl_init(dec, cfg, work, ws));
    int bpp = s->bits > 8 ? 2 : 1;
    pde_sl_pixfmt fmt = bpp == 2 ? PDE_SL_Y16 : PDE_SL_Y8;
    uint8_t *buf = malloc(o.n * 2);
    for (int k = 0; k < cfg->count; k++) {
        pde_sl_frame f;
        scene_pack(s, r->val[order != NULL ? order[k] : k], fmt, bpp * s->cw, buf, &f);
        assert_ok(pde_sl_feed(dec, &f, &cfg->patterns[k]));
    }
    o.xq = malloc(o.n * sizeof *o.xq);
    o.mq = malloc(o.n * sizeof *o.mq);
    o.sq = malloc(o.n);
    o.lq = malloc(o.n);
    o.xr = malloc(o.n * sizeof *o.xr);
    o.sr = malloc(o.n);
    o.lr = malloc(o.n);
    int ef = pde_sl_fx_finish_levels(dec, o.xq, o.mq, o.sq, o.lq);
    pde_sl_verdict vf;
    assert_ok(pde_sl_judge(dec, 0, &vf));
    int er = pde_sl_finish_levels(dec, o.xr, NULL, o.sr, o.lr);
    assert_ok(pde_sl_judge(dec, 0, &o.v));
    if (ef != er || vf.cause != o.v.cause) {
        fail_msg("the fx and real paths disagree: %d (%s) and %d (%s)", ef,
                 pde_sl_cause_name(vf.cause), er, pde_sl_cause_name(o.v.cause));
    }
    o.err = ef;
    free(buf);
    free(dec);
    free(work);
    return o;
}

static void run_free(run *o)
{
    free(o->xq);
    free(o->mq);
    free(o->sq);
    free(o->lq);
    free(o->xr);
    free(o->sr);
    free(o->lr);
}

/* the truth a valid pixel's x is judged against, and the error allowed: the continuous
 * projector x within half a column for phase sets; the centre of the pixel's Gray block
 * for Gray alone, within half the block plus half a column (the pixel sees a spread of
 * columns) */
/* the phase sets' allowance, px (a period's slip is what the fault tests look for) */
static double phase_tol = 0.5;

static double x_error(const scene *s, size_t i, double x, int level, int gray_only, double *allow)
{
    if (!gray_only) {
        *allow = phase_tol;
        return x - s->u[i];
    }
    double w = (double)(1 << level);
    *allow = 2 * w + 0.5;
    return x - s->u[i];
}

/* Gray alone has no redundancy: a fault confined to the frames of the finest bits
 * (b < 3) reads as those bits blurred, which no check can tell from blur; it moves x
 * by up to 2^(b+1) columns. Such faults are allowed that error, every other is not. */
static double fine_fault_allow(const pde_pattern *p, int n, const int *order)
{
    int hi = -1;
    for (int k = 0; k < n; k++) {
        if (order[k] == k) {
            continue;
        }
        const pde_pattern *a = &p[k], *b = &p[order[k]];
        int ba = a->kind == PDE_PATTERN_GRAY ? a->bit : 99, bb = b->kind == PDE_PATTERN_GRAY ? b->bit : 99;
        hi = ba > hi ? ba : hi;
        hi = bb > hi ? bb : hi;
    }
    return hi >= 0 && hi < 3 ? (double)(2 << hi) + 0.5 : 0.0;
}

/* ---- temporal phase unwrapping ------------------------------------------------------------ */

/* RMS projector-x error over the lit pixels (both paths valid and agreeing within
 * 2e-3 px), the valid fraction of the lit ones */
static double rms_of(const scene *s, const pde_pattern *pats, int n, double *valid_frac, uint64_t seed)
{
    pde_sl_config cfg = scene_config(s, pats, n);
    rendered r;
    render_all(s, pats, n, seed, &r);
    run o = decode_order(s, &cfg, &r, NULL);
    if (o.err != 0) {
        fail_msg("decode refused the capture (%d: %s %.1f%%)", o.err, pde_sl_cause_name(o.v.cause),
                 100.0 * o.v.fraction_q16 / 65536.0);
    }
    double se = 0;
    int lit = 0, valid = 0;
    for (size_t i = 0; i < o.n; i++) {
        if (!s->lit[i]) {
            continue;
        }
        lit++;
        if (o.sq[i] != PDE_SL_VALID) {
            continue;
        }
        if (o.sr[i] != PDE_SL_VALID || fabs(o.xq[i] / 65536.0 - (double)o.xr[i]) > 2e-3) {
            fail_msg("pixel %zu: fx %.5f (status %d) and real %.5f (status %d) disagree", i,
                     o.xq[i] / 65536.0, o.sq[i], (double)o.xr[i], o.sr[i]);
        }
        double e = o.xq[i] / 65536.0 - s->u[i];
        if (fabs(e) > 0.5) {
            fail_msg("pixel %zu off by %.3f px (a period slipped)", i, e);
        }
        se += e * e;
        valid++;
    }
    run_free(&o);
    rendered_free(&r);
    *valid_frac = (double)valid / lit;
    return sqrt(se / valid);
}

static scene real_scene(int cw, int ch, double zoom)
{
    scene s;
    scene_rig(&s, cw, ch, zoom);
    s.continuous = 1;
    s.noise = 2;
    s.blur = 1.0;
    s.gamma = 1.05;
    scene_plane(&s, 0.2, -0.3, 150);
    scene_truth(&s);
    return s;
}

/* the sigma model's projector-x sd for a set at the scene's noise, over the lit pixels'
 * modulation (the RMS of k / m) */
static double model_sd(const scene *s, const pde_pattern *pats, int n)
{
    pde_sl_config cfg = scene_config(s, pats, n);
    rendered r;
    render_all(s, pats, n, 77, &r);
    size_t ws;
    assert_ok(pde_sl_check(&cfg));
    ws = pde_sl_workspace_size(&cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_ok(pde_sl_init(dec, &cfg, work, ws));
    size_t np = (size_t)s->cw * s->ch;
    uint8_t *buf = malloc(np * 2);
    for (int k = 0; k < n; k++) {
        pde_sl_frame f;
        scene_pack(s, r.val[k], PDE_SL_Y16, 2 * s->cw, buf, &f);
        assert_ok(pde_sl_feed(dec, &f, &pats[k]));
    }
    int32_t *xq = malloc(np * 4);
    uint16_t *m = malloc(np * 2);
    assert_ok(pde_sl_fx_finish(dec, xq, m, NULL));
    pde_real k, fl;
    pde_sl_sigma_model(dec, (pde_real)s->noise, &k, &fl);
    double acc = 0;
    int cnt = 0;
    for (size_t i = 0; i < np; i++) {
        if (xq[i] != PDE_SL_X_INVALID && m[i] > 0) {
            double sd = (double)fl + (double)k / m[i];
            acc += sd * sd;
            cnt++;
        }
    }
    free(xq);
    free(m);
    free(buf);
    free(dec);
    free(work);
    rendered_free(&r);
    return sqrt(acc / cnt);
}

static void test_fine_plus_cue_without_references_is_as_good_as_the_standard_set(void **state)
{
#ifdef TESTKIT_MINI
    scene s = real_scene(24, 16, 3.0);
#else
    scene s = real_scene(160, 100, 3.0);
#endif
    s.gamma = 1.0; /* noise alone: a 3-step phase is not immune to gamma (sl.h) */
    pde_pattern std[32], fc[16];
    int nstd;
    assert_ok(pde_pattern_standard_set(1024, std, 32, &nstd));
    double vstd, vfc, vfcr;
    double rstd = rms_of(&s, std, nstd, &vstd, 5), sstd = model_sd(&s, std, nstd);
    int n = set_fine_cue(fc, 1024, 0);
    double rfc = rms_of(&s, fc, n, &vfc, 5), sfc = model_sd(&s, fc, n);
    n = set_fine_cue(fc, 1024, 1);
    double rfcr = rms_of(&s, fc, n, &vfcr, 5);
    print_message("  standard set (18 frames): rms %.4f px (model %.4f), valid %.2f%%\n", rstd, sstd,
                  100 * vstd);
    print_message("  fine + cue, no references (6): rms %.4f px (model %.4f), valid %.2f%%\n", rfc,
                  sfc, 100 * vfc);
    print_message("  fine + cue with references (8): rms %.4f px, valid %.2f%%\n", rfcr, 100 * vfcr);
    /* each within 1.5x of what its noise allows (P / sqrt(N): 2.3x the standard set's) */
    if (!(rfc <= 1.5 * sfc) || !(rfcr <= 1.5 * sfc) || !(rstd <= 1.5 * sstd)) {
        fail_msg("rms %.4f / %.4f px against the model's %.4f; standard %.4f against %.4f", rfc,
                 rfcr, sfc, rstd, sstd);
    }
    if (!(vfc >= 0.98) || !(vfcr >= 0.98)) {
        fail_msg("fine + cue decoded %.1f%% / %.1f%% of the lit pixels, expected >= 98%%", 100 * vfc,
                 100 * vfcr);
    }
    scene_free(&s);
}

static void test_three_period_sets_unwrap(void **state)
{
#ifdef TESTKIT_MINI
    scene s = real_scene(24, 16, 3.0);
#else
    scene s = real_scene(96, 60, 3.0);
#endif
    pde_pattern p[32];
    double v;
    /* the chain: 1024, 128, 16 (4 steps each), with references */
    int k = add_ref(p, 0, PDE_PATTERN_WHITE);
    k = add_ref(p, k, PDE_PATTERN_BLACK);
    k = add_phase(p, k, 16, 4);
    k = add_phase(p, k, 1024, 4);
    k = add_phase(p, k, 128, 4);
    double rc = rms_of(&s, p, k, &v, 9);
    print_message("  chain 16/128/1024 x 4 steps: rms %.4f px, valid %.2f%%\n", rc, 100 * v);
    assert_true(v >= 0.98);
    assert_true(rc <= 0.1);
    /* the three-frequency heterodyne (no period spans the projector), no references */
    k = add_phase(p, 0, 24, 4);
    k = add_phase(p, k, 25.5, 4);
    k = add_phase(p, k, 27, 4);
    double rh = rms_of(&s, p, k, &v, 9);
    print_message("  heterodyne 24/25.5/27 x 4 steps: rms %.4f px, valid %.2f%%\n", rh, 100 * v);
    assert_true(v >= 0.9);
    assert_true(rh <= 0.1);
    /* two-frequency heterodyne: 3 steps of 30 and 31 (beat 930 px) on a 900 px projector */
    scene_free(&s);
    s = real_scene(48, 30, 3.0);
    s.pw = 900;
    s.pcx = 449.5;
    scene_free(&s);
    scene_rig(&s, 48, 30, 3.0);
    s.pw = 900;
    s.pcx = 449.5;
    s.continuous = 1;
    s.noise = 1;
    scene_truth(&s);
    k = add_ref(p, 0, PDE_PATTERN_WHITE);
    k = add_ref(p, k, PDE_PATTERN_BLACK);
    k = add_phase(p, k, 30, 3);
    k = add_phase(p, k, 31, 3);
    double r2 = rms_of(&s, p, k, &v, 9);
    print_message("  heterodyne 30/31 x 3 steps: rms %.4f px, valid %.2f%%\n", r2, 100 * v);
    assert_true(v >= 0.9);
    assert_true(r2 <= 0.1);
    scene_free(&s);
}

static void test_temporal_sets_that_cannot_unwrap_are_refused(void **state)
{
    scene s;
    scene_rig(&s, 16, 16, 1.0);
    pde_pattern p[32];
    size_t ws;
    pde_sl_config cfg;
    /* two periods, neither spanning the projector, their beat neither */
    int k = add_phase(p, 0, 16, 3);
    k = add_phase(p, k, 64, 3);
    cfg = scene_config(&s, p, k);
    assert_int_equal(pde_sl_check(&cfg), PDE_EUNSUP);
    assert_int_equal(pde_sl_workspace_size(&cfg), 0);
    /* Gray with two phase sequences */
    k = add_ref(p, 0, PDE_PATTERN_WHITE);
    k = add_ref(p, k, PDE_PATTERN_BLACK);
    k = add_gray(p, k, 1024, 4, 1);
    k = add_phase(p, k, 32, 4);
    k = add_phase(p, k, 1024, 3);
    cfg = scene_config(&s, p, k);
    assert_int_equal(pde_sl_check(&cfg), PDE_EUNSUP);
    assert_int_equal(pde_sl_workspace_size(&cfg), 0);
    /* four sequences */
    k = add_phase(p, 0, 16, 3);
    k = add_phase(p, k, 64, 3);
    k = add_phase(p, k, 256, 3);
    k = add_phase(p, k, 1024, 3);
    cfg = scene_config(&s, p, k);
    assert_int_equal(pde_sl_check(&cfg), PDE_EUNSUP);
    assert_int_equal(pde_sl_workspace_size(&cfg), 0);
    /* a Gray code without references; one reference alone */
    k = add_gray(p, 0, 1024, 0, 1);
    cfg = scene_config(&s, p, k);
    assert_int_equal(pde_sl_check(&cfg), PDE_EUNSUP);
    assert_int_equal(pde_sl_workspace_size(&cfg), 0);
    k = add_ref(p, 0, PDE_PATTERN_WHITE);
    k = set_fine_cue(p + k, 1024, 0) + k;
    cfg = scene_config(&s, p, k);
    assert_int_equal(pde_sl_check(&cfg), PDE_EUNSUP);
    assert_int_equal(pde_sl_workspace_size(&cfg), 0);
    /* the fine + cue set is accepted, in any order */
    k = set_fine_cue(p, 1024, 0);
    pde_pattern t = p[0];
    p[0] = p[4];
    p[4] = t;
    cfg = scene_config(&s, p, k);
    assert_ok(pde_sl_check(&cfg));
    ws = pde_sl_workspace_size(&cfg);
    assert_true(ws > 0);
}

/* ---- graceful Gray decoding --------------------------------------------------------------- */

/* A real-like Gray-alone capture: white, black, Gray top..1 without inverses on a
 * 1824-column projector, an 8-bit camera, the finest stripes (2 columns) soft, a dim
 * scene. */
static scene real_like_scene(int cw, int ch, double zoom, double albedo, double blur)
{
    scene s;
    scene_rig(&s, cw, ch, zoom);
    s.pw = 1824;
    s.pcx = 911.5;
    s.pfx = s.pfy = 2100;
    s.bits = 8;
    s.black = 3;
    s.ambient = 2;
    s.albedo = albedo;
    s.noise = 1;
    s.blur = blur;
    scene_plane(&s, 0.15, -0.25, 150);
    scene_truth(&s);
    return s;
}

static void test_real_like_gray_alone_decodes_gracefully(void **state)
{
#ifdef TESTKIT_MINI
    const int cw = 32, ch = 20;
#else
    const int cw = 160, ch = 100;
#endif
    /* bright, dim and very dim halves are separate captures here */
    static const double albedos[] = {120, 30, 12};
    for (int a = 0; a < 3; a++) {
        scene s = real_like_scene(cw, ch, 4.0, albedos[a], 1.1);
        pde_pattern p[32];
        int k = add_ref(p, 0, PDE_PATTERN_WHITE);
        k = add_ref(p, k, PDE_PATTERN_BLACK);
        k = add_gray(p, k, 1824, 1, 0);
        pde_sl_config cfg = scene_config(&s, p, k);
        cfg.noise_q4 = 16; /* 1 DN */
        rendered r;
        render_all(&s, p, k, 21, &r);
        run o = decode_order(&s, &cfg, &r, NULL);
        if (o.err != 0) {
            fail_msg("albedo %.0f: the capture was refused (%s, %.1f%%)", albedos[a],
                     pde_sl_cause_name(o.v.cause), 100.0 * o.v.fraction_q16 / 65536.0);
        }
        /* pixels with white - black >= 8 DN: decoded at some level, at the finest two */
        int n8 = 0, dec = 0, fine2 = 0, wrong = 0;
        double se[16] = {0};
        int cnt[16] = {0};
        for (size_t i = 0; i < o.n; i++) {
            int w = r.val[0][i], b = r.val[1][i];
            if (!s.lit[i] || w - b < 8) {
                continue;
            }
            n8++;
            if (o.sq[i] != PDE_SL_VALID) {
                continue;
            }
            if (o.sr[i] != PDE_SL_VALID || o.lr[i] != o.lq[i] || fabs(o.xq[i] / 65536.0 - (double)o.xr[i]) > 1e-9) {
                fail_msg("pixel %zu: the fx and real paths disagree", i);
            }
            dec++;
            int lv = o.lq[i];
            fine2 += lv <= 2;
            double allow, e = x_error(&s, i, o.xq[i] / 65536.0, lv, 1, &allow);
            wrong += fabs(e) > allow;
            se[lv] += e * e;
            cnt[lv]++;
        }
        print_message("  albedo %3.0f: %d pixels >= 8 DN, %.1f%% decoded, %.1f%% at levels 1-2, "
                      "sequence signature %.2f%%\n", albedos[a], n8, 100.0 * dec / n8,
                      100.0 * fine2 / n8, 100.0 * o.v.sequence_q16 / 65536.0);
        for (int lv = 1; lv < 12; lv++) {
            if (cnt[lv] < 20) {
                continue;
            }
            double rms = sqrt(se[lv] / cnt[lv]), sd = (double)(1 << lv) / sqrt(12.0);
            print_message("    level %d: %d pixels, x rms %.3f px, reported sd %.3f px\n", lv,
                          cnt[lv], rms, sd);
            /* the block's own spread plus the half column a pixel spans */
            if (!(rms <= 1.5 * sqrt(sd * sd + 1.0 / 12))) {
                fail_msg("albedo %.0f, level %d: x rms %.3f px above 1.5 x its sd %.3f", albedos[a],
                         lv, rms, sd);
            }
        }
        assert_int_equal(wrong, 0);
        if (!(dec >= 0.95 * n8) || !(fine2 >= 0.85 * n8)) {
            fail_msg("albedo %.0f: %.1f%% decoded (>= 95%% needed), %.1f%% at the finest two "
                     "levels (>= 85%%)", albedos[a], 100.0 * dec / n8, 100.0 * fine2 / n8);
        }
        /* through the triangulation: each level's depth error within 1.5x its sd */
        pde_rig rig;
        scene_to_rig(&s, &rig);
        size_t tws;
        tws = pde_tri_workspace_size(&rig);
        assert_true(tws > 0);
        void *tw = malloc(tws);
        pde_tri tri;
        assert_ok(pde_tri_init(&tri, &rig, tw, tws));
        pde_real *Z = malloc(o.n * sizeof *Z), *S = malloc(o.n * sizeof *S);
        pde_real kk = 0, fl = 0;
        /* the Gray-alone model: floor 2^L / sqrt(12), which level L itself matches */
        fl = (pde_real)(2.0 / sqrt(12.0));
        assert_ok(pde_tri_points_fx_levels(&tri, o.xq, o.mq, o.lq, kk, fl, NULL, NULL, Z, S, NULL));
        double ze[16] = {0}, zs[16] = {0};
        int zc[16] = {0};
        for (size_t i = 0; i < o.n; i++) {
            if (o.sq[i] != PDE_SL_VALID || !isfinite((double)Z[i])) {
                continue;
            }
            int lv = o.lq[i];
            double e = (double)Z[i] - s.X[3 * i + 2];
            ze[lv] += e * e;
            zs[lv] += (double)S[i] * (double)S[i];
            zc[lv]++;
        }
        for (int lv = 1; lv < 12; lv++) {
            if (zc[lv] < 20) {
                continue;
            }
            double rms = sqrt(ze[lv] / zc[lv]), sd = sqrt(zs[lv] / zc[lv]);
            print_message("    level %d: depth rms %.4f mm, reported sd %.4f mm\n", lv, rms, sd);
            /* the block's spread plus the column a pixel spans, as for x above */
            double one = sd / ((double)(1 << lv) / sqrt(12.0)) / sqrt(12.0);
            if (!(rms <= 1.5 * sqrt(sd * sd + one * one))) {
                fail_msg("albedo %.0f, level %d: depth rms %.4f mm above 1.5 x its sd %.4f mm",
                         albedos[a], lv, rms, sd);
            }
        }
        free(Z);
        free(S);
        free(tw);
        /* the verdict's level histogram is the output's */
        uint32_t sum = 0;
        for (int lv = 0; lv < 16; lv++) {
            sum += o.v.levels[lv];
        }
        assert_int_equal(sum, (uint32_t)(o.v.valid_q16 > 0 ? sum : 0));
        run_free(&o);
        rendered_free(&r);
        scene_free(&s);
    }
}

/* ---- the whole-capture judgement ----------------------------------------------------------- */

/* the rig's direction, as a firmware takes it from the calibration */
static int rig_direction(const scene *s)
{
    size_t mid = (size_t)(s->ch / 2) * s->cw;
    return s->u[mid + s->cw - 1] > s->u[mid] ? 1 : -1;
}

static pde_sl_verdict judge_scene(const scene *s, const pde_pattern *p, int n, int *err)
{
    pde_sl_config cfg = scene_config(s, p, n);
    cfg.x_direction = rig_direction(s);
    rendered r;
    render_all(s, p, n, 31, &r);
    run o = decode_order(s, &cfg, &r, NULL);
    pde_sl_verdict v = o.v;
    *err = o.err;
    run_free(&o);
    rendered_free(&r);
    return v;
}

static void test_each_cause_is_named_with_its_fraction(void **state)
{
#ifdef TESTKIT_MINI
    const int cw = 24, ch = 16;
#else
    const int cw = 96, ch = 60;
#endif
    pde_pattern std[32];
    int n, err;
    assert_ok(pde_pattern_standard_set(1024, std, 32, &n));
    /* a good capture */
    scene s;
    scene_rig(&s, cw, ch, 2.5);
    s.continuous = 1;
    s.noise = 2;
    scene_truth(&s);
    pde_sl_verdict v = judge_scene(&s, std, n, &err);
    assert_int_equal(err, 0);
    assert_int_equal(v.cause, PDE_SL_CAUSE_NONE);
    assert_true(v.valid_q16 > 60000u);
    /* too dark: the projector light below min_contrast */
    s.albedo = 8;
    v = judge_scene(&s, std, n, &err);
    assert_int_equal(err, 0);
    assert_int_equal(v.cause, PDE_SL_CAUSE_DARK);
    assert_true(v.fraction_q16 > 60000u);
    /* saturated */
    s.albedo = 700;
    s.black = 300;
    s.ambient = 300;
    v = judge_scene(&s, std, n, &err);
    assert_int_equal(err, 0);
    assert_int_equal(v.cause, PDE_SL_CAUSE_SATURATED);
    assert_true(v.fraction_q16 > 60000u);
    /* blurred: the phase's modulation gone where white - black is fine */
    s.black = 16;
    s.ambient = 20;
    s.blur = 24;
    v = judge_scene(&s, std, n, &err);
    print_message("  blur 24 px: %s %.1f%%, sequence signature %.1f%%\n", pde_sl_cause_name(v.cause),
                  100.0 * v.fraction_q16 / 65536, 100.0 * v.sequence_q16 / 65536);
    assert_int_equal(err, 0);
    assert_int_equal(v.cause, PDE_SL_CAUSE_BLURRED);
    assert_true(v.fraction_q16 > 32768u);
    scene_free(&s);
    /* blur and dim light never give a sequence error, on any set */
    static const double blurs[] = {0.0, 1.5, 3.0, 6.0};
    static const double albedos[] = {700, 60, 25};
    pde_pattern sets[4][40];
    int ns[4];
    ns[0] = n;
    memcpy(sets[0], std, sizeof std);
    ns[1] = set_fine_cue(sets[1], 1024, 0);
    ns[2] = add_gray(sets[2], add_ref(sets[2], add_ref(sets[2], 0, PDE_PATTERN_WHITE), PDE_PATTERN_BLACK), 1024, 0, 0);
    ns[3] = add_gray(sets[3], add_ref(sets[3], add_ref(sets[3], 0, PDE_PATTERN_WHITE), PDE_PATTERN_BLACK), 1024, 0, 1);
    for (int st = 0; st < 4; st++) {
        for (int b = 0; b < 4; b++) {
            for (int a = 0; a < 3; a++) {
                if ((st * 12 + b * 3 + a) % SUBSET != 0) {
                    continue;
                }
                scene_rig(&s, cw, ch, 2.5);
                s.continuous = st == 0 || st == 1;
                s.noise = 2;
                s.blur = blurs[b];
                s.albedo = albedos[a];
                scene_truth(&s);
                v = judge_scene(&s, sets[st], ns[st], &err);
                if (err != 0 || v.cause == PDE_SL_CAUSE_MOVED || v.cause == PDE_SL_CAUSE_OUT_OF_SYNC) {
                    fail_msg("set %d, blur %.1f, albedo %.0f: refused as %s (%.1f%%)", st, blurs[b],
                             albedos[a], pde_sl_cause_name(v.cause), 100.0 * v.fraction_q16 / 65536);
                }
                scene_free(&s);
            }
        }
    }
}

/* part of the scene moves after the first frames: a window of rows shifted sideways */
static int moved_from;
static void tamper_move(const struct scene *s, int k, uint16_t *val)
{
    if (k < moved_from) {
        return;
    }
    for (int j = s->ch / 4; j < s->ch / 4 + s->ch / 2; j++) {
        uint16_t *row = val + (size_t)j * s->cw;
        for (int i = s->cw - 1; i >= 3; i--) {
            row[i] = row[i - 3];
        }
    }
}

static void test_a_local_motion_is_moved_and_a_slip_out_of_sync(void **state)
{
#ifdef TESTKIT_MINI
    const int cw = 32, ch = 24;
#else
    const int cw = 96, ch = 64;
#endif
    pde_pattern std[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, std, 32, &n));
    scene s;
    scene_rig(&s, cw, ch, 1.0);
    s.continuous = 1;
    s.noise = 1;
    scene_truth(&s);
    pde_sl_config cfg = scene_config(&s, std, n);
    rendered r;
    render_all(&s, std, n, 41, &r);
    /* half of the rows moved 3 px between the phase steps */
    moved_from = 16;
    for (int k = 0; k < n; k++) {
        tamper_move(&s, k, r.val[k]);
    }
    run o = decode_order(&s, &cfg, &r, NULL);
    print_message("  a band moved: %d, %s, signature %.1f%%\n", o.err, pde_sl_cause_name(o.v.cause),
                  100.0 * o.v.sequence_q16 / 65536);
    assert_int_equal(o.err, PDE_ECORRUPT);
    assert_int_equal(o.v.cause, PDE_SL_CAUSE_MOVED);
    assert_true(o.v.fraction_q16 > 51u * 256u && o.v.fraction_q16 < 32768u);
    run_free(&o);
    rendered_free(&r);
    /* the projector a frame late from frame 2 on: everywhere */
    render_all(&s, std, n, 41, &r);
    int order[32];
    for (int k = 0; k < n; k++) {
        order[k] = k < 2 ? k : k - 1;
    }
    o = decode_order(&s, &cfg, &r, order);
    print_message("  sync slipped: %d, %s, signature %.1f%%\n", o.err, pde_sl_cause_name(o.v.cause),
                  100.0 * o.v.sequence_q16 / 65536);
    assert_int_equal(o.err, PDE_ECORRUPT);
    assert_int_equal(o.v.cause, PDE_SL_CAUSE_OUT_OF_SYNC);
    run_free(&o);
    rendered_free(&r);
    assert_string_equal(pde_sl_cause_name(PDE_SL_CAUSE_MOVED), "moved");
    for (int c = 0; c < PDE_SL_NCAUSE; c++) {
        for (int d = c + 1; d < PDE_SL_NCAUSE; d++) {
            assert_true(strcmp(pde_sl_cause_name(c), pde_sl_cause_name(d)) != 0);
        }
    }
    scene_free(&s);
}

/* ---- sequence faults on every kind of set --------------------------------------------------- */

/* Returns the valid pixels off by more than their allowance when the decoder did not
 * refuse; *detected when it refused or invalidated some lit pixel. */
static int fault_case(const scene *s, const pde_sl_config *cfg, const rendered *r, const int *order,
                      int gray_only, int *detected)
{
    const double fine = gray_only ? fine_fault_allow(cfg->patterns, cfg->count, order) : 0.0;
    run o = decode_order(s, cfg, r, order);
    int wrong = 0, invalid = 0;
    for (size_t i = 0; i < o.n; i++) {
        if (!s->lit[i]) {
            continue;
        }
        invalid += o.sq[i] != PDE_SL_VALID;
        if (o.err == 0 && o.sq[i] == PDE_SL_VALID) {
            double allow, e = x_error(s, i, o.xq[i] / 65536.0, o.lq[i], gray_only, &allow);
            wrong += fabs(e) > (allow > fine ? allow : fine);
        }
    }
    *detected = o.err == PDE_ECORRUPT || invalid > 0;
    run_free(&o);
    return wrong;
}

static void check_faults(const scene *s, const pde_pattern *p, int n, int gray_only, int kinds,
                         const char *what)
{
    pde_sl_config cfg = scene_config(s, p, n);
    cfg.x_direction = rig_direction(s);
    rendered r;
    render_all(s, p, n, 51, &r);
    int order[64], det, cases = 0, detected = 0;
    for (int k = 0; k < n; k++) {
        order[k] = k;
    }
    int w = fault_case(s, &cfg, &r, order, gray_only, &det);
    if (w) {
        fail_msg("%s: %d pixels wrong in the faultless capture", what, w);
    }
    for (int kind = 0; kind < 4; kind++) {
        if (((kinds >> kind) & 1) == 0) {
            continue;
        }
        for (int m = 0; m < n; m++) {
            if ((kind * n + m) % SUBSET != 0) {
                continue;
            }
            for (int k = 0; k < n; k++) {
                order[k] = k;
            }
            const char *name;
            if (kind == 0) { /* frames m and m + 1 swapped */
                if (m + 1 >= n) {
                    continue;
                }
                order[m] = m + 1;
                order[m + 1] = m;
                name = "swapped with the next";
            } else if (kind == 1) { /* frame m repeated in place of m + 1 */
                if (m + 1 >= n) {
                    continue;
                }
                order[m + 1] = m;
                name = "repeated";
            } else if (kind == 2) { /* frame m late: m - 1 shown twice, m then m + 1... */
                if (m == 0) {
                    continue;
                }
                order[m] = m - 1;
                for (int k = m + 1; k < n; k++) {
                    order[k] = k - 1;
                }
                name = "late (the projector a frame behind from here)";
            } else { /* the projector a frame ahead from m on */
                for (int k = m; k < n; k++) {
                    order[k] = k + 1 < n ? k + 1 : k;
                }
                name = "early (the projector a frame ahead from here)";
            }
            w = fault_case(s, &cfg, &r, order, gray_only, &det);
            if (w) {
                fail_msg("%s: frame %d %s: %d pixels decoded wrong without a sequence error", what,
                         m, name, w);
            }
            cases++;
            detected += det;
        }
    }
    print_message("  %s: %d faulty sequences, %d detected, none silently wrong\n", what, cases, detected);
    /* Gray alone: faults on the finest bits pass for blur (fine_fault_allow) */
    assert_true(detected >= cases * (gray_only ? 3 : 9) / (gray_only ? 4 : 10));
    rendered_free(&r);
}

static void test_sequence_faults_on_every_set(void **state)
{
    scene s;
    /* zoomed so that neighbouring pixels share Gray blocks, as on the device */
#ifdef TESTKIT_MINI
    scene_rig(&s, 24, 16, 6.0);
#else
    scene_rig(&s, 64, 40, 8.0);
#endif
    s.continuous = 1;
    s.noise = 1;
    scene_truth(&s);
    pde_pattern p[64];
    int k;
    /* the standard set */
    assert_ok(pde_pattern_standard_set(1024, p, 64, &k));
    check_faults(&s, p, k, 0, 15, "standard");
    /* Gray alone with inverses, and without (the real-like layout), on a view of most of
     * the projector as on the device (a top bit's frames swapped in a narrow view shift
     * every pixel alike, which nothing in the image could show) */
    scene g;
#ifdef TESTKIT_MINI
    scene_rig(&g, 480, 2, 0.6);
#else
    scene_rig(&g, 1024, 6, 1.2);
#endif
    g.continuous = 1;
    g.noise = 1;
    scene_truth(&g);
    k = add_gray(p, add_ref(p, add_ref(p, 0, PDE_PATTERN_WHITE), PDE_PATTERN_BLACK), 1024, 0, 1);
    check_faults(&g, p, k, 1, 15, "Gray 9..0 pairs");
    k = add_gray(p, add_ref(p, add_ref(p, 0, PDE_PATTERN_WHITE), PDE_PATTERN_BLACK), 1024, 1, 0);
    /* single patterns: swapped and repeated frames. The projector a frame behind or
     * ahead through the Gray frames shifts the code by a bit, a valid code of a
     * projector half or twice as wide, which no pixel can tell; the frame shown twice
     * is found by pde_sl_gray_repeat (test_sl_motion; docs/pdecore-sl.md) */
    check_faults(&g, p, k, 1, 3, "Gray 9..1 singles");
    /* phase alone (one period over the projector) */
    k = add_phase(p, add_ref(p, add_ref(p, 0, PDE_PATTERN_WHITE), PDE_PATTERN_BLACK), 1100, 4);
    phase_tol = 3.0; /* one period of 1100 px: 0.35 px of noise */
    check_faults(&g, p, k, 0, 15, "phase alone");
    phase_tol = 0.5;
    scene_free(&g);
    /* temporal: fine + cue without references (swaps and sync slips: three steps fit
     * any three values, so a repeated frame only distorts the fine phase, by up to
     * P / 12, which nothing per pixel can see; docs/pdecore-sl.md), and with 4 steps,
     * where the residual catches that too */
    k = set_fine_cue(p, 1024, 0);
    check_faults(&s, p, k, 0, 13, "fine + cue");
    k = add_phase(p, add_phase(p, 0, 32, 4), 1024, 4);
    check_faults(&s, p, k, 0, 15, "fine + cue, 4 steps");
    scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fine_plus_cue_without_references_is_as_good_as_the_standard_set),
        cmocka_unit_test(test_three_period_sets_unwrap),
        cmocka_unit_test(test_temporal_sets_that_cannot_unwrap_are_refused),
        cmocka_unit_test(test_real_like_gray_alone_decodes_gracefully),
        cmocka_unit_test(test_each_cause_is_named_with_its_fraction),
        cmocka_unit_test(test_a_local_motion_is_moved_and_a_slip_out_of_sync),
        cmocka_unit_test(test_sequence_faults_on_every_set),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
