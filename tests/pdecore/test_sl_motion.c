/* Hand motion around the structured-light decoder (pdecore/sl_motion.h) on synthetic
 * captures (slscene.h): the even-step residual's motion part compensated while a gamma
 * error and a repeated frame stay inconsistent, the hand-held Gray tolerance, and the
 * islands of another period rejected. Motion is rendered as a shift of the projector
 * column under every pixel, frame by frame (the pattern moves on the skin). */
#include "testkit.h"
#include "slscene.h"
#include "pdecore/sl_motion.h"

typedef struct mrun {
    int rc;                      /* the finish's verdict */
    int32_t *x;
    uint8_t *st;
    uint32_t counts[PDE_SL_NSTATUS];
    pde_sl_motion_stats ms;
    pde_sl_verdict v;            /* pde_sl_judge of the finish */
    double rms;                  /* valid pixels against the truth plus the mean shift */
    double valid;                /* valid / lit */
} mrun;

static scene motion_scene(void)
{
    scene s;
    scene_rig(&s, 96, 64, 8.0);
    s.continuous = 1;
    s.noise = 1;
    s.blur = 1.5;
    scene_plane(&s, 0.2, -0.3, 150);
    scene_truth(&s);
    return s;
}

/* A decoder initialised for cfg on s, with a frame's values and its packed buffer. */
typedef struct feeder {
    void *work;
    pde_sl_decoder *dec;
    uint16_t *val;
    uint8_t *buf;
    int stride;
    size_t n;
} feeder;

static void feeder_open(feeder *f, const scene *s, const pde_sl_config *cfg)
{
    f->n = (size_t)s->cw * (size_t)s->ch;
    size_t ws = pde_sl_workspace_size(cfg);
    assert_true(ws > 0);
    f->work = malloc(ws);
    f->dec = malloc(sizeof *f->dec);
    assert_int_equal(pde_sl_init(f->dec, cfg, f->work, ws), 0);
    f->val = malloc(f->n * sizeof *f->val);
    f->stride = (int)pde_sl_row_bytes(PDE_SL_Y16, s->cw);
    f->buf = malloc((size_t)s->ch * (size_t)f->stride);
}

static void feeder_close(feeder *f)
{
    free(f->buf);
    free(f->val);
    free(f->dec);
    free(f->work);
}

/* Renders pats on s with frame k's column shifted by shift[k] (NULL: none), frame k
 * showing shown[k] (NULL: pats[k]), albedo times gain[k] (NULL: 1); feeds, compensates
 * when comp, finishes. */
static void run(scene *s, const pde_sl_config *cfg, const double *shift, const pde_pattern *const *shown,
                const double *gain, bool comp, mrun *out)
{
    memset(out, 0, sizeof *out);
    feeder fd;
    feeder_open(&fd, s, cfg);
    const size_t n = fd.n;
    pde_sl_decoder *dec = fd.dec;
    uint16_t *val = fd.val;
    uint8_t *buf = fd.buf;
    const int stride = fd.stride;
    double mean = 0;
    int nphase = 0;
    const double albedo = s->albedo;
    for (int k = 0; k < cfg->count; k++) {
        double d = shift != NULL ? shift[k] : 0;
        if (cfg->patterns[k].kind == PDE_PATTERN_PHASE) {
            mean += d;
            nphase++;
        }
        for (size_t i = 0; i < n; i++) {
            s->u[i] += d;
        }
        s->albedo = albedo * (gain != NULL ? gain[k] : 1.0);
        scene_render(s, shown != NULL && shown[k] != NULL ? shown[k] : &cfg->patterns[k], val, 77u + (uint64_t)k);
        s->albedo = albedo;
        for (size_t i = 0; i < n; i++) {
            s->u[i] -= d;
        }
        pde_sl_frame f;
        scene_pack(s, val, PDE_SL_Y16, stride, buf, &f);
        assert_int_equal(pde_sl_feed(dec, &f, &cfg->patterns[k]), 0);
    }
    mean = nphase ? mean / nphase : 0;
    if (comp) {
        size_t mw = pde_sl_motion_workspace_size(dec, NULL);
        assert_true(mw > 0);
        void *mwork = malloc(mw);
        assert_int_equal(pde_sl_motion_compensate(dec, NULL, mwork, mw, &out->ms), 0);
        free(mwork);
    }
    out->x = malloc(n * sizeof *out->x);
    out->st = malloc(n);
    out->rc = pde_sl_fx_finish(dec, out->x, NULL, out->st);
    memcpy(out->counts, dec->counts, sizeof out->counts);
    assert_int_equal(pde_sl_judge(dec, 0, &out->v), 0);
    double se = 0;
    size_t lit = 0, valid = 0;
    for (size_t i = 0; i < n; i++) {
        if (!s->lit[i]) {
            continue;
        }
        lit++;
        if (out->x[i] != PDE_SL_X_INVALID) {
            double e = out->x[i] / 65536.0 - (s->u[i] + mean);
            se += e * e;
            valid++;
        }
    }
    out->valid = lit ? (double)valid / (double)lit : 0;
    out->rms = valid ? sqrt(se / (double)valid) : 0;
    feeder_close(&fd);
}

static void mrun_free(mrun *r)
{
    free(r->x);
    free(r->st);
}

static double frac(const mrun *r, int status, const scene *s)
{
    size_t lit = 0, k = 0, n = (size_t)s->cw * (size_t)s->ch;
    for (size_t i = 0; i < n; i++) {
        lit += s->lit[i];
        k += s->lit[i] && r->st[i] == status;
    }
    return lit ? (double)k / (double)lit : 0;
}

/* the standard set's phase steps seen 0, +2.5, +0.5, -2.0 projector px off (a tremor of
 * about 0.25 mm between 60 fps frames, as the opposite steps differ by the same mean
 * that the phase does not see): inconsistent by the residual without the compensation,
 * valid with it, and x at the mean shift within the noise */
static void test_motion_residual_is_compensated(void **state)
{
    (void)state;
    scene s = motion_scene();
    pde_pattern p[32];
    int n = scene_sequence(p, s.pw, 4, 1, 32, 4);
    double shift[32] = {0};
    const double d[4] = {0, 2.5, 0.5, -2.0};
    for (int k = 0; k < 4; k++) {
        shift[n - 4 + k] = d[k];
    }
    pde_sl_config cfg = scene_config(&s, p, n);
    mrun a, b;
    run(&s, &cfg, shift, NULL, NULL, false, &a);
    run(&s, &cfg, shift, NULL, NULL, true, &b);
    print_message("  without: %.1f%% valid, %.1f%% inconsistent (rc %d); with: %.1f%% valid, "
                  "%.1f%% inconsistent, x rms %.3f px, %u/%u tiles, max coef %.3f\n",
                  100 * a.valid, 100 * frac(&a, PDE_SL_INCONSISTENT, &s), a.rc, 100 * b.valid,
                  100 * frac(&b, PDE_SL_INCONSISTENT, &s), b.rms, (unsigned)b.ms.corrected, (unsigned)b.ms.tiles,
                  b.ms.max_coef_q12 / 4096.0);
    assert_true(frac(&a, PDE_SL_INCONSISTENT, &s) > 0.3); /* the motion is seen */
    assert_int_equal(b.rc, 0);
    assert_true(b.ms.corrected > 0 && b.ms.refused == 0);
    assert_true(b.valid > 0.97);
    assert_true(b.rms < 0.3);
    mrun_free(&a);
    mrun_free(&b);
    /* still: nothing to correct, the same statuses */
    run(&s, &cfg, NULL, NULL, NULL, false, &a);
    run(&s, &cfg, NULL, NULL, NULL, true, &b);
    assert_true(b.ms.max_coef_q12 < 120); /* |a|, |b| < 0.03 */
    assert_memory_equal(a.counts, b.counts, sizeof a.counts);
    mrun_free(&a);
    mrun_free(&b);
    scene_free(&s);
}

/* what the residual is for stays seen: a repeated phase frame (step 2 shown as step 1)
 * and an uncorrected projector gamma of 2.2 refuse the capture with the compensation */
static void test_repeated_frame_and_gamma_stay_inconsistent(void **state)
{
    (void)state;
    scene s = motion_scene();
    pde_pattern p[32];
    int n = scene_sequence(p, s.pw, 4, 1, 32, 4);
    pde_sl_config cfg = scene_config(&s, p, n);
    const pde_pattern *shown[32] = {0};
    shown[n - 2] = &p[n - 3]; /* step 2 is a repeat of step 1 */
    mrun r;
    run(&s, &cfg, NULL, shown, NULL, true, &r);
    print_message("  repeated step: rc %d, %.1f%% inconsistent, %u refused of %u tiles\n", r.rc,
                  100 * frac(&r, PDE_SL_INCONSISTENT, &s), (unsigned)r.ms.refused, (unsigned)r.ms.tiles);
    assert_int_equal(r.rc, PDE_ECORRUPT);
    assert_true(r.ms.refused > 0);
    mrun_free(&r);
    s.gamma = 2.2;
    run(&s, &cfg, NULL, NULL, NULL, true, &r);
    print_message("  gamma 2.2: rc %d, %.1f%% inconsistent\n", r.rc, 100 * frac(&r, PDE_SL_INCONSISTENT, &s));
    assert_int_equal(r.rc, PDE_ECORRUPT);
    mrun_free(&r);
    scene_free(&s);
}

/* hand_held: the Gray frames 40% brighter than the references (the skin's texture moved
 * under the pixels) are inconsistent on a fixed rig and decode when hand-held; twice as
 * bright stays inconsistent either way */
static void test_hand_held_gray_tolerance(void **state)
{
    (void)state;
    scene s = motion_scene();
    s.albedo = 400; /* twice as bright still below saturation */
    pde_pattern p[32];
    int n = scene_sequence(p, s.pw, 4, 1, 32, 4);
    double gain[32];
    for (int k = 0; k < n; k++) {
        gain[k] = p[k].kind == PDE_PATTERN_GRAY ? 1.4 : 1.0;
    }
    pde_sl_config cfg = scene_config(&s, p, n);
    mrun a, b;
    run(&s, &cfg, NULL, NULL, gain, false, &a);
    cfg.hand_held = 1;
    run(&s, &cfg, NULL, NULL, gain, false, &b);
    print_message("  Gray x1.4: fixed %.1f%% inconsistent, hand-held %.1f%% valid\n",
                  100 * frac(&a, PDE_SL_INCONSISTENT, &s), 100 * b.valid);
    assert_true(frac(&a, PDE_SL_INCONSISTENT, &s) > 0.5);
    assert_true(b.valid > 0.97);
    mrun_free(&a);
    mrun_free(&b);
    for (int k = 0; k < n; k++) {
        gain[k] = p[k].kind == PDE_PATTERN_GRAY ? 2.0 : 1.0;
    }
    run(&s, &cfg, NULL, NULL, gain, false, &b);
    assert_true(frac(&b, PDE_SL_INCONSISTENT, &s) > 0.5);
    mrun_free(&b);
    cfg.hand_held = 2;
    assert_int_equal(pde_sl_check(&cfg), PDE_EINVAL);
    scene_free(&s);
}

/* a plane's columns with a 5 x 5 patch one period (32 px) off, a single pixel two
 * periods off and a 3-pixel line 8 px off: exactly those 25 + 1 + 3 pixels go; a 5 x 5
 * patch off by a period but ringed by shadow stays, a single pixel so ringed goes */
static void test_islands_of_another_period_are_rejected(void **state)
{
    (void)state;
    const int w = 60, h = 40;
    size_t n = (size_t)w * h;
    int32_t *x = malloc(n * sizeof *x);
    uint8_t *st = malloc(n);
    for (int j = 0; j < h; j++) {
        for (int i = 0; i < w; i++) {
            size_t k = (size_t)j * w + i;
            x[k] = (int32_t)((200.0 + 0.9 * i + 0.1 * j) * 65536.0);
            st[k] = PDE_SL_VALID;
        }
    }
    for (int j = 10; j < 15; j++) {
        for (int i = 20; i < 25; i++) {
            x[(size_t)j * w + i] += 32 << 16;
        }
    }
    x[(size_t)30 * w + 40] += 64 << 16;
    for (int i = 50; i < 53; i++) {
        x[(size_t)5 * w + i] += 8 << 16;
    }
    /* a shadow hole: not valid, not counted, not touched */
    x[(size_t)35 * w + 5] = PDE_SL_X_INVALID;
    st[(size_t)35 * w + 5] = PDE_SL_SHADOW;
    /* a 5 x 5 patch 32 px off inside a ring of shadow: nothing says it is wrong, kept;
     * a single pixel 32 px off in its own ring: below a quarter of min_px, dropped */
    for (int j = 26; j < 35; j++) {
        for (int i = 6; i < 15; i++) {
            size_t k = (size_t)j * w + i;
            bool ring = j < 28 || j > 32 || i < 8 || i > 12;
            if (ring) {
                x[k] = PDE_SL_X_INVALID;
                st[k] = PDE_SL_SHADOW;
            } else {
                x[k] += 32 << 16;
            }
        }
    }
    for (int j = 20; j < 23; j++) {
        for (int i = 40; i < 43; i++) {
            size_t k = (size_t)j * w + i;
            if (j == 21 && i == 41) {
                x[k] += 32 << 16;
            } else {
                x[k] = PDE_SL_X_INVALID;
                st[k] = PDE_SL_SHADOW;
            }
        }
    }
    const size_t holes = 1 + (9 * 9 - 5 * 5) + 8;
    size_t need = pde_sl_islands_workspace_size(w, h);
    assert_true(need >= n * 4);
    void *work = malloc(need);
    uint32_t rej = 0, reg = 0;
    assert_int_equal(pde_sl_islands(w, h, x, st, 4 << 16, 64, work, need - 1, &rej, &reg), PDE_ENOSPC);
    assert_int_equal(pde_sl_islands(w, h, x, st, 0, 64, work, need, &rej, &reg), PDE_EINVAL);
    assert_int_equal(pde_sl_islands(w, h, x, st, 4 << 16, 64, work, need, &rej, &reg), 0);
    assert_int_equal(rej, 25 + 1 + 3 + 1);
    assert_int_equal(reg, 2);
    size_t bad = 0, valid = 0;
    for (size_t k = 0; k < n; k++) {
        assert_true(st[k] < 0x80);
        bad += st[k] == PDE_SL_MISMATCH;
        valid += st[k] == PDE_SL_VALID && x[k] != PDE_SL_X_INVALID;
    }
    assert_int_equal(bad, 30);
    assert_int_equal(valid, n - 30 - holes);
    assert_int_equal(st[(size_t)30 * w + 10], PDE_SL_VALID);
    assert_int_equal(st[(size_t)21 * w + 41], PDE_SL_MISMATCH);
    assert_int_equal(st[(size_t)12 * w + 22], PDE_SL_MISMATCH);
    assert_int_equal(x[(size_t)12 * w + 22], PDE_SL_X_INVALID);
    assert_int_equal(st[(size_t)35 * w + 5], PDE_SL_SHADOW);
    /* again: nothing more to reject */
    assert_int_equal(pde_sl_islands(w, h, x, st, 4 << 16, 64, work, need, &rej, &reg), 0);
    assert_int_equal(rej, 0);
    assert_int_equal(pde_sl_islands_workspace_size(0, 5), 0);
    free(work);
    free(x);
    free(st);
}

static int add_phase3(pde_pattern *p, int k, double period)
{
    for (int st = 0; st < 3; st++) {
        memset(&p[k], 0, sizeof p[k]);
        p[k].kind = PDE_PATTERN_PHASE;
        p[k].axis = PDE_AXIS_X;
        p[k].period = (pde_real)period;
        p[k].steps = 3;
        p[k].step = st;
        k++;
    }
    return k;
}

/* A repeated frame in a 3-step sequence: no pixel's three values show it (three steps
 * fit any three values), the image's sums on one line do (pde_sl__degenerate). On the
 * fine + cue set without references and the three-frequency heterodyne, each fine
 * sequence's step j shown again in place of step k: refused, out of sync; the clean
 * captures are not. */
static void test_a_repeated_frame_in_three_steps_is_out_of_sync(void **state)
{
    (void)state;
    scene s = motion_scene();
    pde_pattern p[16];
    const double sets[2][3] = {{64, 1024, 0}, {64, 80, 100}};
    for (int set = 0; set < 2; set++) {
        int n = 0;
        for (int q = 0; q < 3 && sets[set][q] > 0; q++) {
            n = add_phase3(p, n, sets[set][q]);
        }
        pde_sl_config cfg = scene_config(&s, p, n);
        mrun r;
        run(&s, &cfg, NULL, NULL, NULL, false, &r);
        assert_int_equal(r.rc, 0);
        assert_true(r.valid > 0.9);
        mrun_free(&r);
        int faults = 0;
        for (int q = 0; q * 3 < n; q++) {
            if (sets[set][q] >= 1024) {
                continue; /* the cue: its stage below says MISMATCH (test_sl_sets) */
            }
            for (int j = 0; j < 3; j++) {
                for (int k = 0; k < 3; k++) {
                    if (j == k) {
                        continue;
                    }
                    const pde_pattern *shown[16] = {0};
                    shown[3 * q + k] = &p[3 * q + j];
                    run(&s, &cfg, NULL, shown, NULL, false, &r);
                    if (r.rc != PDE_ECORRUPT || r.v.cause != PDE_SL_CAUSE_OUT_OF_SYNC) {
                        fail_msg("set %d, period %.0f: step %d shown for step %d: rc %d, cause %s, "
                                 "%.1f%% valid", set, sets[set][q], j, k, r.rc,
                                 pde_sl_cause_name(r.v.cause), 100 * r.valid);
                    }
                    mrun_free(&r);
                    faults++;
                }
            }
        }
        assert_true(faults >= 6);
    }
    scene_free(&s);
}

/* Heterodynes whose beat spans the projector exactly (in exact arithmetic): accepted in
 * double and in float, where the beats' rounding may land a hair below the width; a
 * beat a column short is refused. */
static void test_an_exact_beat_is_accepted_in_every_precision(void **state)
{
    (void)state;
    const double w = 1024;
    /* two frequencies: p0 p1 / (p1 - p0) = w */
    const double two[2] = {64, 64 * w / (w - 64)};
    /* three: beats 256 and w / 3, their beat w */
    const double three[3] = {64, 256.0 / 3.0, w / 9.0};
    const double *sets[2] = {two, three};
    const int counts[2] = {2, 3};
    for (int t = 0; t < 2; t++) {
        for (int scale = 0; scale < 2; scale++) {
            pde_pattern p[16];
            int n = 0;
            for (int q = 0; q < counts[t]; q++) {
                /* scale 1: every period 1/1024 smaller, so every beat is w (1 - 1/1024):
                 * a column short */
                n = add_phase3(p, n, sets[t][q] * (scale ? 1.0 - 1.0 / 1024.0 : 1.0));
            }
            pde_sl_config cfg;
            memset(&cfg, 0, sizeof cfg);
            cfg.width = 64;
            cfg.height = 32;
            cfg.bit_depth = 10;
            cfg.proj_width = (int)w;
            cfg.proj_height = 768;
            cfg.patterns = p;
            cfg.count = n;
            int rc = pde_sl_check(&cfg);
            if (rc != (scale ? PDE_EUNSUP : 0)) {
                fail_msg("%d frequencies, %s: pde_sl_check %d (pde_real of %d bytes)", counts[t],
                         scale ? "a column short" : "exact", rc, (int)sizeof(pde_real));
            }
        }
    }
}

/* the compensation's own refusals */
/* Feeds cfg's sequence with frame k showing pats[order[k]] (in nbands bands when > 0)
 * and asks for a repeated Gray frame. */
static int repeat_of(const scene *s, const pde_sl_config *cfg, const int *order, int nbands)
{
    feeder fd;
    feeder_open(&fd, s, cfg);
    pde_sl_decoder *dec = fd.dec;
    pde_sl_band bands[3];
    for (int b = 0; b < nbands; b++) {
        assert_int_equal(pde_sl_band_init(dec, b, nbands, &bands[b]), 0);
    }
    pde_sl_repeat r;
    for (int k = 0; k < cfg->count; k++) {
        if (k == cfg->count - 1) { /* not every frame fed yet */
            assert_int_equal(pde_sl_gray_repeat(dec, nbands ? bands : NULL, nbands, &r), PDE_EORDER);
        }
        scene_render(s, &cfg->patterns[order[k]], fd.val, 91u + (uint64_t)k);
        pde_sl_frame f;
        scene_pack(s, fd.val, PDE_SL_Y16, fd.stride, fd.buf, &f);
        if (nbands == 0) {
            assert_int_equal(pde_sl_feed(dec, &f, &cfg->patterns[k]), 0);
        }
        for (int b = 0; b < nbands; b++) {
            assert_int_equal(pde_sl_band_feed(dec, &bands[b], &f, &cfg->patterns[k]), 0);
        }
    }
    assert_int_equal(pde_sl_gray_repeat(dec, nbands ? bands : NULL, nbands, &r), 0);
    assert_true(r.frame < 0 || r.differ * 64u < r.pixels);
    feeder_close(&fd);
    return r.frame;
}

/* The real-like layout (white, black, Gray 9..1 single patterns) with the projector a
 * frame behind from frame m (m - 1 shown twice) or ahead from m (the last pattern shown
 * twice): the repeat is found at the frame that repeats, on one decoder and in bands;
 * in step, and on the sets with pairs or no Gray code, none is. */
static void test_a_repeated_gray_frame_is_found(void **state)
{
    (void)state;
    scene g;
#ifdef TESTKIT_MINI
    scene_rig(&g, 480, 4, 0.6);
#else
    scene_rig(&g, 1024, 6, 1.2);
#endif
    g.continuous = 1;
    g.noise = 1;
    g.blur = 1.0;
    scene_truth(&g);
    pde_pattern p[64];
    int n = scene_sequence(p, 1024, 1, 0, 0, 0), order[64];
    pde_sl_config cfg = scene_config(&g, p, n);
    for (int k = 0; k < n; k++) {
        order[k] = k;
    }
    assert_int_equal(repeat_of(&g, &cfg, order, 0), -1);
    int cases = 0, found = 0;
    for (int m = 3; m < n; m++) { /* behind from m, a Gray frame shown twice */
        for (int k = 0; k < n; k++) {
            order[k] = k < m ? k : k - 1;
        }
        int r = repeat_of(&g, &cfg, order, m % 2 ? 0 : 3);
        if (r != m) {
            fail_msg("the projector a frame behind from frame %d: repeat at %d", m, r);
        }
        cases++;
        found++;
    }
    for (int m = 2; m < n - 1; m++) { /* ahead from m: the last pattern shown twice */
        for (int k = 0; k < n; k++) {
            order[k] = k < m ? k : (k + 1 < n ? k + 1 : k);
        }
        int r = repeat_of(&g, &cfg, order, m % 2 ? 3 : 0);
        if (r != n - 1) {
            fail_msg("the projector a frame ahead from frame %d: repeat at %d", m, r);
        }
        cases++;
        found++;
    }
    print_message("  Gray 9..1 singles: %d of %d sync slips through the Gray frames found\n", found, cases);
    /* pairs: the decoder compares them, nothing to find here */
    n = scene_sequence(p, 1024, 0, 1, 0, 0);
    cfg = scene_config(&g, p, n);
    for (int k = 0; k < n; k++) {
        order[k] = k;
    }
    order[5] = 4; /* a pair's first frame shown twice: the pair's business */
    assert_int_equal(repeat_of(&g, &cfg, order, 0), -1);
    scene_free(&g);
}

static void test_motion_arguments(void **state)
{
    (void)state;
    scene s = motion_scene();
    pde_pattern p[32];
    int n = scene_sequence(p, s.pw, 4, 1, 32, 4);
    pde_sl_config cfg = scene_config(&s, p, n);
    size_t ws = pde_sl_workspace_size(&cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_int_equal(pde_sl_init(dec, &cfg, work, ws), 0);
    size_t mw = pde_sl_motion_workspace_size(dec, NULL);
    assert_true(mw > 0);
    void *m = malloc(mw);
    assert_int_equal(pde_sl_motion_compensate(dec, NULL, m, mw, NULL), PDE_EORDER);
    dec->next = dec->count; /* as if fed: the arguments are checked first */
    assert_int_equal(pde_sl_motion_compensate(dec, NULL, m, mw - 1, NULL), PDE_ENOSPC);
    assert_int_equal(pde_sl_motion_compensate(NULL, NULL, m, mw, NULL), PDE_EINVAL);
    assert_int_equal(pde_sl_motion_compensate(dec, NULL, NULL, mw, NULL), PDE_EINVAL);
    pde_sl_motion_config bad = {4, 0};
    assert_int_equal(pde_sl_motion_workspace_size(dec, &bad), 0);
    assert_int_equal(pde_sl_motion_compensate(dec, &bad, m, mw, NULL), PDE_EINVAL);
    pde_sl_motion_config big = {64, 0};
    assert_true(pde_sl_motion_workspace_size(dec, &big) < mw);
    free(m);
    free(dec);
    free(work);
    scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_motion_residual_is_compensated),
        cmocka_unit_test(test_repeated_frame_and_gamma_stay_inconsistent),
        cmocka_unit_test(test_hand_held_gray_tolerance),
        cmocka_unit_test(test_islands_of_another_period_are_rejected),
        cmocka_unit_test(test_a_repeated_gray_frame_is_found),
        cmocka_unit_test(test_motion_arguments),
        cmocka_unit_test(test_a_repeated_frame_in_three_steps_is_out_of_sync),
        cmocka_unit_test(test_an_exact_beat_is_accepted_in_every_precision),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
