/* The integer finish on every named pattern set (pattern.h): the vector kernels give the
 * scalar path's outputs bit for bit (x, modulation, status, counts, the verdict), by the
 * streaming feed, by the banded pde_sl_fx_decode and by the band API in 1, 2, 3 and 7
 * bands, with default and with non-default thresholds; and a frame the decoder passes over (the other axis) is never read: fed
 * without samples it gives the same outputs. Frames from slscene.h (a tilted plane,
 * skin-like blur, noise, a saturated disc), small enough for the emulated targets. */
#include "testkit.h"
#include "slscene.h"
#include "pdecore/sl_motion.h"

#define CW 136 /* two 64-pixel blocks and a tail of 8 */
#define CH 40
#define NPX ((size_t)CW * CH)
#define MAXF 64

typedef struct outputs {
    int32_t x[NPX];
    uint16_t mod[NPX];
    uint8_t st[NPX];
    uint8_t lv[NPX];              /* the Gray levels (sl.h), where has_lv */
    bool has_lv;
    uint32_t counts[PDE_SL_NSTATUS];
    pde_sl_tally tally;           /* every count and check sum behind the verdict */
    int rc;
    pde_sl_verdict v;
    pde_sl_motion_stats ms; /* the motion pass's, when asked for (g_motion) */
} outputs;

/* decode_bands runs the motion pass (pdecore/sl_motion.h) before the finish */
static bool g_motion;

typedef struct capture {
    scene s;
    pde_pattern pats[MAXF];
    int n;
    uint8_t *buf;                 /* n frames, Y16 */
    pde_sl_frame frames[MAXF];
} capture;

/* period > 0: every phase pattern's period replaced (a layout no named set has) */
static void render_period(capture *c, const char *name, double period)
{
    scene_rig(&c->s, CW, CH, 1280.0 / CW);
    scene_plane(&c->s, 0.25, -0.15, 150);
    c->s.continuous = 1;
    c->s.blur = 1.2;
    c->s.noise = 2;
    c->s.sat_x = CW * 0.7;
    c->s.sat_y = CH * 0.5;
    c->s.sat_r = 4;
    scene_truth(&c->s);
    assert_ok(pde_pattern_named_set(name, c->s.pw, c->s.ph, c->pats, MAXF, &c->n));
    for (int k = 0; k < c->n && period > 0; k++) {
        if (c->pats[k].kind == PDE_PATTERN_PHASE) {
            c->pats[k].period = (pde_real)period;
        }
    }
    const int stride = (int)pde_sl_row_bytes(PDE_SL_Y16, CW);
    c->buf = malloc((size_t)c->n * CH * (size_t)stride);
    uint16_t *val = malloc(NPX * sizeof *val);
    assert_non_null(c->buf);
    assert_non_null(val);
    for (int k = 0; k < c->n; k++) {
        scene_render(&c->s, &c->pats[k], val, 7u + (uint64_t)k);
        scene_pack(&c->s, val, PDE_SL_Y16, stride, c->buf + (size_t)k * CH * (size_t)stride,
                   &c->frames[k]);
    }
    free(val);
}

static void render(capture *c, const char *name)
{
    render_period(c, name, 0);
}

static void release(capture *c)
{
    free(c->buf);
    scene_free(&c->s);
}

#define MAXB 8

/* decodes c: vector kernels on or off, streaming or banded (pde_sl_fx_decode), the
 * passed-over frames given with their samples or without; nbands > 0: by the band API
 * instead, frame by frame over the bands (the bands in reverse order, as threads may
 * take them) */
static void decode_bands(const capture *c, const pde_sl_config *cfg, bool vector, bool banded,
                         bool unread_skips, int nbands, outputs *o)
{
    size_t ws = pde_sl_workspace_size(cfg);
    assert_true(ws > 0);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_non_null(work);
    assert_non_null(dec);
    assert_ok(pde_sl_init(dec, cfg, work, ws));
    assert_ok(pde_sl_set_vector(dec, vector));
    pde_sl_frame fr[MAXF];
    int skipped = 0;
    for (int k = 0; k < c->n; k++) {
        fr[k] = c->frames[k];
        if (unread_skips && !pde_sl_reads(dec, k)) {
            fr[k].data = NULL; /* nothing to read: a read would crash */
            fr[k].size = 0;
            skipped++;
        }
        /* the passed-over frames are exactly the other axis's */
        assert_int_equal(pde_sl_reads(dec, k), c->pats[k].kind == PDE_PATTERN_WHITE ||
                                                   c->pats[k].kind == PDE_PATTERN_BLACK ||
                                                   c->pats[k].axis == PDE_AXIS_X);
    }
    assert_false(pde_sl_reads(dec, -1));
    assert_false(pde_sl_reads(dec, c->n));
    memset(o, 0, sizeof *o);
    if (nbands > 0) {
        pde_sl_band b[MAXB];
        for (int i = 0; i < nbands; i++) {
            assert_ok(pde_sl_band_init(dec, i, nbands, &b[i]));
        }
        for (int k = 0; k < c->n; k++) {
            for (int i = nbands - 1; i >= 0; i--) {
                assert_ok(pde_sl_band_feed(dec, &b[i], &fr[k], &c->pats[k]));
            }
        }
        if (g_motion) {
            size_t mw = pde_sl_motion_workspace_size(dec, NULL);
            void *m = malloc(mw);
            assert_non_null(m);
            assert_ok(pde_sl_band_motion_compensate(dec, b, nbands, NULL, m, mw, &o->ms));
            free(m);
        }
        for (int i = nbands - 1; i >= 0; i--) {
            assert_ok(pde_sl_band_fx_finish(dec, &b[i], o->x, o->mod, o->st, o->lv));
        }
        o->rc = pde_sl_band_merge(dec, b, nbands);
        o->has_lv = true;
    } else if (banded) {
        o->rc = pde_sl_fx_decode(dec, fr, c->pats, c->n, o->x, o->mod, o->st);
    } else {
        for (int k = 0; k < c->n; k++) {
            /* a passed-over frame may also come as no frame at all */
            assert_ok(pde_sl_feed(dec, fr[k].data == NULL && k % 2 ? NULL : &fr[k], &c->pats[k]));
        }
        if (g_motion) {
            size_t mw = pde_sl_motion_workspace_size(dec, NULL);
            void *m = malloc(mw);
            assert_non_null(m);
            assert_ok(pde_sl_motion_compensate(dec, NULL, m, mw, &o->ms));
            free(m);
        }
        o->rc = pde_sl_fx_finish_levels(dec, o->x, o->mod, o->st, o->lv);
        o->has_lv = true;
    }
    assert_true(o->rc == 0 || o->rc == PDE_ECORRUPT);
    memcpy(o->counts, dec->counts, sizeof o->counts);
    memcpy(o->tally.counts, dec->counts, sizeof o->tally.counts);
    o->tally.dir_in = dec->dir_in;
    o->tally.dir_cross = dec->dir_cross;
    o->tally.n_in = dec->n_in;
    o->tally.n_cross = dec->n_cross;
    o->tally.n_lowmod = dec->n_lowmod;
    o->tally.n_amb_lit = dec->n_amb_lit;
    o->tally.dir2 = dec->dir2;
    o->tally.n2 = dec->n2;
    memcpy(o->tally.n_jump, dec->n_jump, sizeof o->tally.n_jump);
    memcpy(o->tally.n_level, dec->n_level, sizeof o->tally.n_level);
    assert_ok(pde_sl_judge(dec, 0, &o->v));
    free(dec);
    free(work);
}

static void decode(const capture *c, const pde_sl_config *cfg, bool vector, bool banded,
                   bool unread_skips, outputs *o)
{
    decode_bands(c, cfg, vector, banded, unread_skips, 0, o);
}

static void assert_same(const outputs *a, const outputs *b, const char *name, const char *what)
{
    for (size_t i = 0; i < NPX; i++) {
        if (a->x[i] != b->x[i] || a->mod[i] != b->mod[i] || a->st[i] != b->st[i]) {
            fail_msg("%s, %s: pixel %zu differs: x %d / %d, modulation %u / %u, status %u / %u",
                     name, what, i, (int)a->x[i], (int)b->x[i], a->mod[i], b->mod[i], a->st[i], b->st[i]);
        }
        if (a->has_lv && b->has_lv && a->lv[i] != b->lv[i]) {
            fail_msg("%s, %s: pixel %zu's level differs: %u / %u", name, what, i, a->lv[i], b->lv[i]);
        }
    }
    assert_memory_equal(a->counts, b->counts, sizeof a->counts);
    const pde_sl_tally *p = &a->tally, *q = &b->tally;
    if (p->dir_in != q->dir_in || p->dir_cross != q->dir_cross || p->n_in != q->n_in ||
        p->n_cross != q->n_cross || p->n_lowmod != q->n_lowmod || p->n_amb_lit != q->n_amb_lit ||
        p->dir2 != q->dir2 || p->n2 != q->n2 || p->n_jump[0] != q->n_jump[0] ||
        p->n_jump[1] != q->n_jump[1] || memcmp(p->n_level, q->n_level, sizeof p->n_level) != 0) {
        fail_msg("%s, %s: the tallies differ: direction %lld/%lld %u/%u, order %lld/%lld %u/%u, "
                 "jumps %u,%u/%u,%u, lowmod %u/%u, amb %u/%u, level %u/%u",
                 name, what, (long long)p->dir_in, (long long)q->dir_in, (unsigned)p->n_in, (unsigned)q->n_in,
                 (long long)p->dir2, (long long)q->dir2, (unsigned)p->n2, (unsigned)q->n2, (unsigned)p->n_jump[0], (unsigned)p->n_jump[1],
                 (unsigned)q->n_jump[0], (unsigned)q->n_jump[1], (unsigned)p->n_lowmod, (unsigned)q->n_lowmod, (unsigned)p->n_amb_lit, (unsigned)q->n_amb_lit,
                 (unsigned)p->n_level[0], (unsigned)q->n_level[0]);
    }
    assert_int_equal(a->rc, b->rc);
    assert_memory_equal(&a->v, &b->v, sizeof a->v);
}

static void test_vector_finish_equals_scalar_on_every_named_set(void **state)
{
    (void)state;
    static outputs ref, got;
    int with_valid = 0, corrupt = 0, jumps = 0, with_motion = 0;
    /* and periods that are not a power of two (Gray blocks of 16, 32 and 1 px) */
    static const char *const odd[3] = {"standard", "short-gray", "opencv46"};
    static const double odd_period[3] = {48, 96, 24};
    const int nsets = pde_pattern_named_set_count();
    for (int i = 0; i < nsets + 3; i++) {
        const char *set = i < nsets ? pde_pattern_named_set_name(i) : odd[i - nsets];
        char name[64];
        snprintf(name, sizeof name, i < nsets ? "%s" : "%s, period %g", set,
                 i < nsets ? 0.0 : odd_period[i - nsets]);
        capture c;
        render_period(&c, set, i < nsets ? 0 : odd_period[i - nsets]);
        for (int variant = 0; variant < 3; variant++) {
            pde_sl_config cfg = scene_config(&c.s, c.pats, c.n);
            if (variant == 2) {
                /* a sequence error: frames 2, 3 and 4, 5 swapped (with refs, the top Gray
                 * bit and the next: the verdicts and the order check's jumps) */
                pde_sl_frame t2 = c.frames[2], t3 = c.frames[3];
                c.frames[2] = c.frames[4];
                c.frames[3] = c.frames[5];
                c.frames[4] = t2;
                c.frames[5] = t3;
            }
            if (variant == 1) {
                /* thresholds that take the kernels' general arithmetic (a residual
                 * bound that is no power of two, a window and a strong window) */
                cfg.residual_q8 = 77;
                cfg.window_q4 = 12; /* 3/4 px */
                cfg.strong_window_q4 = 4;
                cfg.min_contrast = 40;
            }
            assert_ok(pde_sl_check(&cfg));
            decode(&c, &cfg, false, false, false, &ref);
            decode(&c, &cfg, true, false, false, &got);
            assert_same(&ref, &got, name, "vector streaming");
            decode(&c, &cfg, true, true, false, &got);
            assert_same(&ref, &got, name, "vector banded");
            decode(&c, &cfg, false, true, false, &got);
            assert_same(&ref, &got, name, "scalar banded");
            decode(&c, &cfg, true, false, true, &got);
            assert_same(&ref, &got, name, "other axis unread, streaming");
            decode(&c, &cfg, true, true, true, &got);
            assert_same(&ref, &got, name, "other axis unread, banded");
            static const int nb[4] = {1, 2, 3, 7};
            for (int j = 0; j < 4; j++) {
                char what[64];
                snprintf(what, sizeof what, "%d bands", nb[j]);
                decode_bands(&c, &cfg, true, false, j % 2 == 1, nb[j], &got);
                assert_same(&ref, &got, name, what);
            }
            with_valid += variant < 2 && ref.counts[PDE_SL_VALID] > NPX / 2;
            if (variant == 2) {
                corrupt += ref.rc == PDE_ECORRUPT;
                jumps += ref.tally.n_jump[0] + ref.tally.n_jump[1] > 0;
            }
            if (variant < 2) {
                /* the motion pass over bands is the one decoder's, bit for bit */
                g_motion = true;
                decode(&c, &cfg, true, false, false, &ref);
                decode_bands(&c, &cfg, true, false, false, 3, &got);
                g_motion = false;
                assert_same(&ref, &got, name, "motion pass, 3 bands");
                assert_memory_equal(&ref.ms, &got.ms, sizeof ref.ms);
                with_motion += ref.ms.tiles > 0;
            }
        }
        release(&c);
    }
    /* the comparison means something: most sets decode most of the view */
    assert_true(with_valid >= 2 * (nsets + 3) - 4);
    /* the sequence errors reach the checks that judge them */
    assert_true(corrupt >= 4);
    assert_true(jumps >= 1);
    /* and the motion pass had tiles to fit on the even-step sets */
    assert_true(with_motion >= 2);
}

static void test_a_passed_over_frame_without_samples_is_still_checked(void **state)
{
    (void)state;
    capture c;
    render(&c, "opencv46");
    pde_sl_config cfg = scene_config(&c.s, c.pats, c.n);
    size_t ws = pde_sl_workspace_size(&cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_ok(pde_sl_init(dec, &cfg, work, ws));
    int k = 0;
    for (; pde_sl_reads(dec, k); k++) {
        assert_ok(pde_sl_feed(dec, &c.frames[k], &c.pats[k]));
    }
    /* the first passed-over frame: its pattern is checked, its samples are not needed */
    assert_int_equal(pde_sl_feed(dec, NULL, &c.pats[k - 1]), PDE_EORDER);
    pde_sl_frame bad = c.frames[k];
    bad.width = CW + 1; /* a frame given with samples is checked as any other */
    assert_int_equal(pde_sl_feed(dec, &bad, &c.pats[k]), PDE_EINVAL);
    assert_ok(pde_sl_feed(dec, NULL, &c.pats[k]));
    /* a frame the decoder reads cannot come without samples */
    pde_sl_decoder *d2 = malloc(sizeof *d2);
    void *w2 = malloc(ws);
    assert_ok(pde_sl_init(d2, &cfg, w2, ws));
    assert_int_equal(pde_sl_feed(d2, NULL, &c.pats[0]), PDE_EINVAL);
    pde_sl_frame none = c.frames[0];
    none.data = NULL;
    assert_int_equal(pde_sl_feed(d2, &none, &c.pats[0]), PDE_EINVAL);
    free(w2);
    free(d2);
    free(dec);
    free(work);
    release(&c);
}

static void test_bands_are_checked(void **state)
{
    (void)state;
    capture c;
    render(&c, "standard");
    pde_sl_config cfg = scene_config(&c.s, c.pats, c.n);
    size_t ws = pde_sl_workspace_size(&cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_ok(pde_sl_init(dec, &cfg, work, ws));
    pde_sl_band b[3];
    assert_int_equal(pde_sl_band_init(dec, 0, 0, &b[0]), PDE_EINVAL);
    assert_int_equal(pde_sl_band_init(dec, 2, 2, &b[0]), PDE_EINVAL);
    assert_int_equal(pde_sl_band_init(dec, 0, CH + 1, &b[0]), PDE_EINVAL);
    static int32_t x[NPX];
    for (int i = 0; i < 2; i++) {
        assert_ok(pde_sl_band_init(dec, i, 2, &b[i]));
        assert_int_equal(pde_sl_band_feed(dec, &b[i], &c.frames[1], &c.pats[1]), PDE_EORDER);
    }
    assert_int_equal(b[0].y1, b[1].y0);
    assert_int_equal(b[1].y1, CH);
    for (int k = 0; k < c.n; k++) {
        assert_ok(pde_sl_band_feed(dec, &b[0], &c.frames[k], &c.pats[k]));
    }
    /* band 1 incomplete: its finish and the merge refuse */
    assert_int_equal(pde_sl_band_fx_finish(dec, &b[1], x, NULL, NULL, NULL), PDE_EORDER);
    assert_int_equal(pde_sl_band_feed(dec, &b[0], &c.frames[0], &c.pats[0]), PDE_EORDER);
    assert_ok(pde_sl_band_fx_finish(dec, &b[0], x, NULL, NULL, NULL));
    assert_int_equal(pde_sl_band_merge(dec, b, 2), PDE_EINVAL);
    assert_int_equal(pde_sl_band_merge(dec, b, 1), PDE_EINVAL); /* band 0 of 2 alone */
    for (int k = 0; k < c.n; k++) {
        assert_ok(pde_sl_band_feed(dec, &b[1], &c.frames[k], &c.pats[k]));
    }
    assert_ok(pde_sl_band_fx_finish(dec, &b[1], x, NULL, NULL, NULL));
    b[2] = b[0];
    b[0] = b[1];
    b[1] = b[2];
    assert_int_equal(pde_sl_band_merge(dec, b, 2), PDE_EINVAL); /* out of order */
    b[1] = b[0];
    b[0] = b[2];
    assert_ok(pde_sl_band_merge(dec, b, 2));
    assert_true(pde_sl_complete(dec));
    assert_true(dec->counts[PDE_SL_VALID] > NPX / 2);
    free(dec);
    free(work);
    release(&c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vector_finish_equals_scalar_on_every_named_set),
        cmocka_unit_test(test_a_passed_over_frame_without_samples_is_still_checked),
        cmocka_unit_test(test_bands_are_checked),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
