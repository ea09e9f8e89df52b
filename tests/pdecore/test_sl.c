/* The structured-light decoder on synthetic captures of a plane (tests/fixtures/slscene.h):
 * every supported set decodes to the exact column, both paths agree, bad sequences are
 * refused or detected, and the reasons for invalid pixels are the right ones. */
#include "testkit.h"
#include "slscene.h"

#ifdef TESTKIT_MINI
/* QEMU runs 10-50x slower and the scenes are rendered in soft double: small images and
 * every SUBSET-th case only */
#define CW 48
#define CH 30
#define SUBSET 4
#else
#define CW 160
#define CH 100
#define SUBSET 1
#endif

typedef struct decoded {
    int err;
    size_t n;
    int32_t *xq;
    uint16_t *mq;
    uint8_t *sq;
    pde_real *xr;
    pde_real *mr;
    uint8_t *sr;
} decoded;

static decoded decode(const scene *s, const pde_pattern *pats, int count,
                      const pde_pattern *const *shown, pde_sl_pixfmt fmt, uint64_t seed)
{
    decoded d;
    d.n = (size_t)s->cw * s->ch;
    d.xq = malloc(d.n * sizeof *d.xq);
    d.mq = malloc(d.n * sizeof *d.mq);
    d.sq = malloc(d.n);
    d.xr = malloc(d.n * sizeof *d.xr);
    d.mr = malloc(d.n * sizeof *d.mr);
    d.sr = malloc(d.n);
    pde_sl_config cfg = scene_config(s, pats, count);
    d.err = scene_decode(s, &cfg, shown, fmt, seed, d.xq, d.mq, d.sq, d.xr, d.mr, d.sr);
    return d;
}

static void decoded_free(decoded *d)
{
    free(d->xq);
    free(d->mq);
    free(d->sq);
    free(d->xr);
    free(d->mr);
    free(d->sr);
}

/* the x a perfect decoder gives: the lit column, or its Gray block's centre */
static double expected_x(const scene *s, size_t i, int gray_low, int gray_only)
{
    int c = scene_column(s->u[i]);
    if (gray_only) {
        int w = 1 << gray_low;
        return (c / w) * w + (w - 1) / 2.0;
    }
    return c;
}

/* Every lit pixel valid and within tol of its column in both paths, every unlit pixel
 * invalid, the two paths agreeing within agree px and on every status. */
static void check_exact(const scene *s, const pde_pattern *pats, int count, pde_sl_pixfmt fmt,
                        int gray_low, int gray_only, double tol, double agree, const char *what)
{
    decoded d = decode(s, pats, count, NULL, fmt, 1);
    if (d.err != 0) {
        fail_msg("%s: decode returned %d, expected 0", what, d.err);
    }
    double worst = 0, worst_agree = 0;
    for (size_t i = 0; i < d.n; i++) {
        if (!s->lit[i]) {
            if (d.sq[i] == PDE_SL_VALID || d.sr[i] == PDE_SL_VALID) {
                fail_msg("%s: unlit pixel %zu decoded valid", what, i);
            }
            continue;
        }
        if (d.sq[i] != PDE_SL_VALID || d.sr[i] != PDE_SL_VALID) {
            fail_msg("%s: lit pixel %zu (column %d) has status fx %s / real %s, expected valid",
                     what, i, scene_column(s->u[i]), pde_sl_status_name(d.sq[i]),
                     pde_sl_status_name(d.sr[i]));
        }
        double want = expected_x(s, i, gray_low, gray_only);
        double ef = fabs(d.xq[i] / 65536.0 - want), er = fabs((double)d.xr[i] - want);
        double da = fabs(d.xq[i] / 65536.0 - (double)d.xr[i]);
        worst = fmax(worst, fmax(ef, er));
        worst_agree = fmax(worst_agree, da);
        if (!(ef <= tol && er <= tol)) {
            fail_msg("%s: pixel %zu: x fx %.5f real %.5f, expected %.5f within %.3g", what, i,
                     d.xq[i] / 65536.0, (double)d.xr[i], want, tol);
        }
    }
    print_message("  %s: worst error %.2e px, fx vs real %.2e px\n", what, worst, worst_agree);
    if (!(worst_agree <= agree)) {
        fail_msg("%s: fx and real paths differ by %.3g px, allowed %.3g", what, worst_agree, agree);
    }
    decoded_free(&d);
}

static scene make_scene(double zoom, int bits)
{
    scene s;
    scene_rig(&s, CW, CH, zoom);
    s.bits = bits;
    double k = (double)(1 << bits) / 1024.0;
    s.black *= k;
    s.ambient *= k;
    s.albedo *= k;
    scene_truth(&s);
    return s;
}

static void test_standard_set_decodes_exact_columns_in_every_format(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    assert_int_equal(n, 18);
    static const struct { pde_sl_pixfmt fmt; int bits; const char *name; } cases[] = {
        {PDE_SL_Y16, 10, "Y16 10-bit"}, {PDE_SL_Y8, 8, "Y8"}, {PDE_SL_Y10P, 10, "RAW10"},
        {PDE_SL_Y12P, 12, "RAW12"}, {PDE_SL_Y16, 14, "Y16 14-bit"}, {PDE_SL_Y16, 16, "Y16 16-bit"}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        if (c % SUBSET != 0) {
            continue;
        }
        scene s = make_scene(1.0, cases[c].bits);
        /* point-sampled columns: the phase gives the column's centre; quantisation of an
         * amplitude of 350 DN at 8 bits (about 87 DN) costs up to ~0.03 px */
        check_exact(&s, pats, n, cases[c].fmt, 4, 0, 0.05, 2e-3, cases[c].name);
        scene_free(&s);
    }
}

static void test_other_sets_decode_exact_columns(void **state)
{
    static const struct {
        int low, inv;
        double period;
        int steps, bits, gray_only;
        const char *name;
    } cases[] = {
        {0, 1, 16, 4, 10, 0, "full Gray + phase 16/4"},
        {4, 0, 32, 4, 10, 0, "Gray without inverses + phase 32/4"},
        {3, 1, 20, 4, 10, 0, "phase period 20 (not a power of two)"},
        {4, 1, 37.5, 5, 10, 0, "phase period 37.5, 5 steps"},
        {4, 1, 32, 3, 10, 0, "3 steps"},
        {3, 1, 24, 8, 12, 0, "period 24, 8 steps"},
        {4, 1, 32, 6, 16, 0, "6 steps at 16 bits"},
        {0, 1, 0, 0, 10, 1, "Gray alone to bit 0"},
        {3, 1, 0, 0, 10, 1, "Gray alone to bit 3 (blocks of 8)"},
        {2, 0, 0, 0, 10, 1, "Gray alone without inverses to bit 2"},
        {-1, 0, 1024, 8, 16, 0, "phase alone, one period over the projector"},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        if (c % SUBSET != 0) {
            continue;
        }
        pde_pattern pats[64];
        int n = scene_sequence(pats, 1024, cases[c].low, cases[c].inv, cases[c].period,
                               cases[c].steps);
        scene s = make_scene(1.0, cases[c].bits);
        double tol = cases[c].gray_only ? 0.0 : cases[c].period >= 1024 ? 0.05 : 0.02;
        double agree = cases[c].period > 0 ? 1e-4 * cases[c].period + 1e-4 : 0.0;
        check_exact(&s, pats, n, PDE_SL_Y16, cases[c].low < 0 ? 0 : cases[c].low,
                    cases[c].gray_only, tol, agree, cases[c].name);
        scene_free(&s);
    }
}

static void test_mixed_pairs_and_single_gray_bits_decode(void **state)
{
    pde_pattern pats[32];
    int n = scene_sequence(pats, 1024, 4, 1, 32, 4);
    /* drop the inverses of bits 9 and 7: those two are thresholded against the midpoint */
    pde_pattern m[32];
    int k = 0;
    for (int i = 0; i < n; i++) {
        if (pats[i].kind == PDE_PATTERN_GRAY && pats[i].inverted && (pats[i].bit == 9 || pats[i].bit == 7)) {
            continue;
        }
        m[k++] = pats[i];
    }
    scene s = make_scene(1.0, 10);
    check_exact(&s, m, k, PDE_SL_Y16, 4, 0, 0.02, 2e-3, "mixed pairs and singles");
    scene_free(&s);
}

static void test_row_patterns_are_passed_over(void **state)
{
    pde_pattern pats[32], m[48];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    /* axis-y Gray and phase frames sprinkled through the sequence, one between the two
     * frames of a Gray pair, with x-like fields that must not confuse the decoder */
    int k = 0;
    for (int i = 0; i < n; i++) {
        m[k++] = pats[i];
        if (i == 0 || i == 6 || i == 15) {
            pde_pattern y = pats[i == 15 ? 15 : 3];
            y.axis = PDE_AXIS_Y;
            if (y.kind == PDE_PATTERN_PHASE) {
                y.period = PDE_R(32); /* same period and step as an x frame */
            } else {
                y.bit = 8;
            }
            m[k++] = y;
        }
    }
    pde_pattern yp = pats[n - 1];
    yp.axis = PDE_AXIS_Y;
    yp.period = PDE_R(48);
    m[k++] = yp;
    scene s = make_scene(1.0, 10);
    check_exact(&s, m, k, PDE_SL_Y16, 4, 0, 0.05, 2e-3, "with row patterns");
    scene_free(&s);
}

static void test_non_power_of_two_projector_width_decodes(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(912, pats, 32, &n));
    scene s;
    scene_rig(&s, CW, CH, 1.0);
    s.pw = 912;
    s.pcx = 455.5;
    scene_truth(&s);
    check_exact(&s, pats, n, PDE_SL_Y16, 4, 0, 0.05, 2e-3, "912 columns");
    scene_free(&s);
}

static void test_state_bytes_per_pixel_are_as_documented(void **state)
{
    pde_pattern pats[64];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 64, &n));
    scene s;
    scene_rig(&s, CW, CH, 1.0);
    pde_sl_config cfg = scene_config(&s, pats, n);
    for (int bits = 8; bits <= 14; bits++) {
        cfg.bit_depth = bits;
        assert_int_equal(pde_sl_state_bytes(&cfg), 12);
    }
    cfg.bit_depth = 16; /* int32 phase sums */
    assert_int_equal(pde_sl_state_bytes(&cfg), 2 + 2 + 2 + 3 * 4);
    n = scene_sequence(pats, 1024, 0, 1, 0, 0); /* Gray 9..0 alone: a 32-bit word */
    cfg = scene_config(&s, pats, n);
    assert_int_equal(pde_sl_state_bytes(&cfg), 2 + 2 + 4);
    n = scene_sequence(pats, 1024, 4, 0, 32, 3); /* singles, 3 steps: int16 C', S' */
    cfg = scene_config(&s, pats, n);
    assert_int_equal(pde_sl_state_bytes(&cfg), 2 + 2 + 2 + 2 * 2);
    cfg.bit_depth = 15; /* 3 steps past 14 bits: int32 sums */
    assert_int_equal(pde_sl_state_bytes(&cfg), 2 + 2 + 2 + 2 * 4);
    /* fine + cue without references (two 3-step sequences, up to 14 bits): the peak and
     * two pairs of int16 sums, the header's figure of 10 bytes */
    n = scene_sequence(pats, 1024, -1, 0, 64, 3);
    n += scene_sequence(pats + n, 1024, -1, 0, 1024, 3);
    memmove(pats, pats + 2, 3 * sizeof pats[0]);
    memmove(pats + 3, pats + 7, 3 * sizeof pats[0]);
    cfg = scene_config(&s, pats, 6);
    for (int bits = 8; bits <= 14; bits++) {
        cfg.bit_depth = bits;
        assert_int_equal(pde_sl_state_bytes(&cfg), 2 + 4 * 2);
    }
    size_t ws;
    assert_ok(pde_sl_check(&cfg));
    ws = pde_sl_workspace_size(&cfg);
    assert_true(ws >= (size_t)CW * CH * 10);
}

static void test_undecodable_sets_are_refused(void **state)
{
    scene s;
    scene_rig(&s, CW, CH, 1.0);
    pde_pattern pats[64], m[64];
    int n = scene_sequence(pats, 1024, 4, 1, 32, 4);
    size_t ws;
    pde_sl_config cfg;
#define REFUSE(code, edit)                                  \
    do {                                                    \
        memcpy(m, pats, sizeof pats);                       \
        int k = n;                                          \
        edit;                                               \
        cfg = scene_config(&s, m, k);                       \
        assert_int_equal(pde_sl_check(&cfg), code); \
        assert_int_equal(pde_sl_workspace_size(&cfg), 0); \
    } while (0)
    /* no references */
    REFUSE(PDE_EUNSUP, { memmove(m, m + 2, (size_t)(k - 2) * sizeof m[0]); k -= 2; });
    /* the top Gray bit missing */
    REFUSE(PDE_EUNSUP, { memmove(m + 2, m + 4, (size_t)(k - 4) * sizeof m[0]); k -= 2; });
    /* a gap (bit 7 missing) */
    REFUSE(PDE_EUNSUP, { memmove(m + 6, m + 8, (size_t)(k - 8) * sizeof m[0]); k -= 2; });
    /* a phase step missing */
    REFUSE(PDE_EUNSUP, { k -= 1; });
    /* a repeated pattern */
    REFUSE(PDE_EUNSUP, { m[k] = m[k - 1]; k++; });
    REFUSE(PDE_EUNSUP, { m[k] = m[0]; k++; });
    /* a second x phase sequence */
    REFUSE(PDE_EUNSUP, { m[k] = m[k - 1]; m[k].period = PDE_R(48); m[k].step = 0; k++; });
    /* Gray too coarse for the period: 2^4 > 24 / 2 */
    REFUSE(PDE_EUNSUP, { for (int i = 0; i < k; i++) if (m[i].kind == PDE_PATTERN_PHASE) m[i].period = PDE_R(24); });
    /* phase alone with several periods over the projector */
    REFUSE(PDE_EUNSUP, { memmove(m + 2, m + 14, 4 * sizeof m[0]); k = 6; });
    /* nothing on axis x */
    REFUSE(PDE_EUNSUP, { k = 2; });
    /* invalid patterns */
    REFUSE(PDE_EINVAL, { m[3].bit = 10; });
    REFUSE(PDE_EINVAL, { m[15].steps = 2; });
    REFUSE(PDE_EDOM, { m[15].period = pde_nan(); });
    /* orders it cannot stream */
    REFUSE(PDE_EORDER, { pde_pattern b = m[1]; memmove(m + 1, m + 2, 12 * sizeof m[0]); m[13] = b; });
    REFUSE(PDE_EORDER, { pde_pattern t = m[3]; m[3] = m[4]; m[4] = t; }); /* pair split */
    REFUSE(PDE_EORDER, { pde_pattern t = m[3]; m[3] = m[14]; m[14] = t; });
#undef REFUSE
    cfg = scene_config(&s, pats, n);
    assert_ok(pde_sl_check(&cfg));
    ws = pde_sl_workspace_size(&cfg);
    assert_true(ws > 0);
    cfg.bit_depth = 17;
    assert_int_equal(pde_sl_check(&cfg), PDE_EINVAL);
    assert_int_equal(pde_sl_workspace_size(&cfg), 0);
    cfg = scene_config(&s, pats, n);
    cfg.weak_shift = 9;
    assert_int_equal(pde_sl_check(&cfg), PDE_EINVAL);
    assert_int_equal(pde_sl_workspace_size(&cfg), 0);
}

static void test_reordered_but_streamable_sequences_decode(void **state)
{
    pde_pattern pats[32], m[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    /* black first, inverses before their patterns, phase steps first and shuffled, Gray
     * bits in a scrambled order */
    int k = 0;
    static const int phase_order[4] = {2, 0, 3, 1};
    for (int i = 0; i < 4; i++) {
        m[k++] = pats[14 + phase_order[i]];
    }
    m[k++] = pats[1];
    m[k++] = pats[0];
    static const int bits_order[6] = {6, 9, 4, 8, 5, 7};
    for (int i = 0; i < 6; i++) {
        int at = 2 + 2 * (9 - bits_order[i]);
        m[k++] = pats[at + 1];
        m[k++] = pats[at];
    }
    assert_int_equal(k, n);
    scene s = make_scene(1.0, 10);
    check_exact(&s, m, k, PDE_SL_Y16, 4, 0, 0.05, 2e-3, "reordered");
    scene_free(&s);
}

static void test_feed_refuses_wrong_patterns_and_frames(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    scene s = make_scene(1.0, 10);
    pde_sl_config cfg = scene_config(&s, pats, n);
    size_t ws;
    assert_ok(pde_sl_check(&cfg));
    ws = pde_sl_workspace_size(&cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_int_equal(pde_sl_init(dec, &cfg, work, ws - 1), PDE_ENOSPC);
    assert_ok(pde_sl_init(dec, &cfg, work, ws));
    size_t np = (size_t)CW * CH;
    uint16_t *val = malloc(np * 2);
    int stride = 2 * CW;
    uint8_t *buf = malloc((size_t)CH * stride + 16);
    int32_t *xq = malloc(np * 4);
    pde_sl_frame f;
    assert_int_equal(pde_sl_fx_finish(dec, xq, NULL, NULL), PDE_EORDER); /* too early */
    for (int k = 0; k < n; k++) {
        scene_render(&s, &pats[k], val, (uint64_t)k);
        scene_pack(&s, val, PDE_SL_Y16, stride, buf, &f);
        /* the wrong pattern is refused and changes nothing */
        assert_int_equal(pde_sl_feed(dec, &f, &pats[(k + 1) % n]), PDE_EORDER);
        pde_pattern p = pats[k];
        if (p.kind == PDE_PATTERN_PHASE) {
            p.period = PDE_R(32.0001);
            assert_int_equal(pde_sl_feed(dec, &f, &p), PDE_EORDER);
        }
        pde_sl_frame b = f;
        b.width--;
        assert_int_equal(pde_sl_feed(dec, &b, &pats[k]), PDE_EINVAL);
        b = f;
        b.bit_depth = 12;
        assert_int_equal(pde_sl_feed(dec, &b, &pats[k]), PDE_EINVAL);
        b = f;
        b.stride = 2 * CW - 1;
        assert_int_equal(pde_sl_feed(dec, &b, &pats[k]), PDE_EINVAL);
        b = f;
        b.size--;
        assert_int_equal(pde_sl_feed(dec, &b, &pats[k]), PDE_EINVAL);
        b = f;
        b.format = PDE_SL_Y8;
        assert_int_equal(pde_sl_feed(dec, &b, &pats[k]), PDE_EINVAL);
        b = f;
        b.format = PDE_SL_Y12P;
        assert_int_equal(pde_sl_feed(dec, &b, &pats[k]), PDE_EINVAL);
        assert_ok(pde_sl_feed(dec, &f, k % 2 ? NULL : &pats[k]));
    }
    assert_true(pde_sl_complete(dec));
    assert_int_equal(pde_sl_feed(dec, &f, NULL), PDE_EORDER); /* past the end */
    assert_ok(pde_sl_fx_finish(dec, xq, NULL, NULL));
    for (size_t i = 0; i < np; i++) {
        if (s.lit[i]) {
            assert_int_equal(xq[i] == PDE_SL_X_INVALID, 0);
            assert_in_range(((int64_t)xq[i] + 32768) >> 16, scene_column(s.u[i]), scene_column(s.u[i]));
        }
    }
    free(xq);
    free(buf);
    free(val);
    free(dec);
    free(work);
    scene_free(&s);
}

/* streaming, feed_all and fx_decode give the same bits */
static void test_streaming_batch_and_banded_decoding_agree_bit_for_bit(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    scene s;
#ifdef TESTKIT_MINI
    scene_rig(&s, 72, 13, 1.0);
#else
    scene_rig(&s, 200, 37, 1.0); /* 200: not a multiple of the block, 37 rows: odd bands */
    s.blur = 1.5;
#endif
    s.noise = 3;
    scene_truth(&s);
    size_t np = (size_t)s.cw * s.ch;
    pde_sl_config cfg = scene_config(&s, pats, n);
    size_t ws;
    assert_ok(pde_sl_check(&cfg));
    ws = pde_sl_workspace_size(&cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    uint16_t *val = malloc(np * 2);
    int stride = 2 * s.cw + 6;
    uint8_t *bufs = malloc((size_t)n * s.ch * stride);
    pde_sl_frame fr[32];
    for (int k = 0; k < n; k++) {
        scene_render(&s, &pats[k], val, (uint64_t)k + 100);
        scene_pack(&s, val, PDE_SL_Y16, stride, bufs + (size_t)k * s.ch * stride, &fr[k]);
    }
    int32_t *x[3];
    uint16_t *m[3];
    uint8_t *st[3];
    uint32_t counts[3][PDE_SL_NSTATUS];
    for (int v = 0; v < 3; v++) {
        x[v] = malloc(np * 4);
        m[v] = malloc(np * 2);
        st[v] = malloc(np);
        assert_ok(pde_sl_init(dec, &cfg, work, ws));
        if (v == 0) {
            for (int k = 0; k < n; k++) {
                assert_ok(pde_sl_feed(dec, &fr[k], &pats[k]));
            }
            assert_ok(pde_sl_fx_finish(dec, x[v], m[v], st[v]));
        } else if (v == 1) {
            assert_ok(pde_sl_feed(dec, &fr[0], &pats[0]));
            assert_ok(pde_sl_feed_all(dec, fr + 1, pats + 1, n - 1));
            assert_ok(pde_sl_fx_finish(dec, x[v], m[v], st[v]));
        } else {
            assert_ok(pde_sl_fx_decode(dec, fr, pats, n, x[v], m[v], st[v]));
        }
        memcpy(counts[v], dec->counts, sizeof counts[v]);
    }
    for (int v = 1; v < 3; v++) {
        assert_memory_equal(x[0], x[v], np * 4);
        assert_memory_equal(m[0], m[v], np * 2);
        assert_memory_equal(st[0], st[v], np);
        assert_memory_equal(counts[0], counts[v], sizeof counts[0]);
    }
    /* a repeated decode after reset gives the same again */
    pde_sl_reset(dec);
    assert_ok(pde_sl_fx_decode(dec, fr, NULL, n, x[1], m[1], st[1]));
    assert_memory_equal(x[0], x[1], np * 4);
    /* a bad frame in the batch: nothing fed */
    pde_sl_reset(dec);
    fr[5].bit_depth = 11;
    assert_int_equal(pde_sl_feed_all(dec, fr, pats, n), PDE_EINVAL);
    assert_int_equal(dec->next, 0);
    for (int v = 0; v < 3; v++) {
        free(x[v]);
        free(m[v]);
        free(st[v]);
    }
    free(bufs);
    free(val);
    free(dec);
    free(work);
    scene_free(&s);
}

/* ---- sequence errors: swapped, moved and lagging frames are never silently wrong ---- */

/* every pattern rendered once, so that many orders can be decoded quickly */
typedef struct prerendered {
    int n;
    pde_pattern pats[32];
    pde_sl_frame frames[32];
    uint8_t *buf;
} prerendered;

static void prerender(const scene *s, prerendered *p)
{
    assert_ok(pde_pattern_standard_set(1024, p->pats, 32, &p->n));
    size_t np = (size_t)s->cw * s->ch, fb = 2 * np;
    uint16_t *val = malloc(np * 2);
    p->buf = malloc((size_t)p->n * fb);
    for (int k = 0; k < p->n; k++) {
        scene_render(s, &p->pats[k], val, 3 + (uint64_t)k);
        scene_pack(s, val, PDE_SL_Y16, 2 * s->cw, p->buf + (size_t)k * fb, &p->frames[k]);
    }
    free(val);
}

/* Decodes frames shown in the order given (frame k shows pattern order[k], labelled as
 * pats[k]); returns the number of valid pixels off by more than half a column when the
 * decoder did not report a sequence error, and sets *detected when it reported one or
 * invalidated some lit pixel. */
static int silently_wrong(const scene *s, const prerendered *p, const int *order, int *detected)
{
    pde_sl_config cfg = scene_config(s, p->pats, p->n);
    size_t ws, np = (size_t)s->cw * s->ch;
    assert_ok(pde_sl_check(&cfg));
    ws = pde_sl_workspace_size(&cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_ok(pde_sl_init(dec, &cfg, work, ws));
    for (int k = 0; k < p->n; k++) {
        assert_ok(pde_sl_feed(dec, &p->frames[order[k]], &p->pats[k]));
    }
    int32_t *xq = malloc(np * 4);
    pde_real *xr = malloc(np * sizeof *xr);
    uint8_t *sq = malloc(np), *sr = malloc(np);
    int ef = pde_sl_fx_finish(dec, xq, NULL, sq);
    int er = pde_sl_finish(dec, xr, NULL, sr);
    if (ef != er) {
        fail_msg("the fx and real paths gave different verdicts: %d and %d", ef, er);
    }
    int wrong = 0, invalid = 0;
    for (size_t i = 0; i < np; i++) {
        if (!s->lit[i]) {
            continue;
        }
        invalid += sq[i] != PDE_SL_VALID;
        if (ef == 0 && sq[i] == PDE_SL_VALID) {
            double want = s->continuous ? s->u[i] : scene_column(s->u[i]);
            wrong += fabs(xq[i] / 65536.0 - want) > 0.5;
            wrong += sr[i] == PDE_SL_VALID && fabs((double)xr[i] - want) > 0.5;
        }
    }
    *detected = ef == PDE_ECORRUPT || invalid > 0;
    free(xq);
    free(xr);
    free(sq);
    free(sr);
    free(dec);
    free(work);
    return wrong;
}

static void check_sequence_faults(scene *s, const char *what)
{
    prerendered p;
    prerender(s, &p);
    const int n = p.n;
    int order[32];
    int cases = 0, detected_cases = 0;
    /* the unchanged sequence: nothing detected, nothing wrong */
    for (int k = 0; k < n; k++) {
        order[k] = k;
    }
    int det0, w0 = silently_wrong(s, &p, order, &det0);
    assert_int_equal(w0, 0);
    /* every frame moved to every other position (the swaps of neighbours included) */
    for (int a = 0; a < n; a++) {
        for (int b = 0; b < n; b++) {
            if (a == b || (a * n + b) % SUBSET != 0) {
                continue;
            }
            int m = 0;
            for (int k = 0; k < n; k++) {
                if (k != a) {
                    order[m++] = k;
                }
            }
            for (int k = n - 1; k > b; k--) {
                order[k] = order[k - 1];
            }
            order[b] = a;
            int det, w = silently_wrong(s, &p, order, &det);
            if (w) {
                fail_msg("%s: frame %d moved to %d: %d pixels decoded wrong without a "
                         "sequence error", what, a, b, w);
            }
            cases++;
            detected_cases += det;
        }
    }
    /* every other pair swapped */
    for (int a = 0; a < n; a++) {
        for (int b = a + 2; b < n; b++) {
            if ((a * n + b) % SUBSET != 0 && !(a == 14 && b == 16)) {
                continue;
            }
            for (int k = 0; k < n; k++) {
                order[k] = k;
            }
            order[a] = b;
            order[b] = a;
            int det, w = silently_wrong(s, &p, order, &det);
            if (w) {
                fail_msg("%s: frames %d and %d swapped: %d pixels decoded wrong without a "
                         "sequence error", what, a, b, w);
            }
            cases++;
            detected_cases += det;
        }
    }
    /* the projector sync one frame late or early from frame m on */
    for (int lead = 0; lead < 2; lead++) {
        for (int m = 0; m < n; m++) {
            for (int k = 0; k < n; k++) {
                order[k] = k < m ? k : lead ? (k + 1) % n : (k + n - 1) % n;
            }
            int det, w = silently_wrong(s, &p, order, &det);
            if (w) {
                fail_msg("%s: sync %s from frame %d: %d pixels decoded wrong without a "
                         "sequence error", what, lead ? "early" : "late", m, w);
            }
            if (!det) {
                fail_msg("%s: sync %s from frame %d went unnoticed", what, lead ? "early" : "late", m);
            }
            cases++;
            detected_cases += det;
        }
    }
    print_message("  %s: %d faulty sequences, %d detected, none silently wrong\n", what, cases,
                  detected_cases);
    assert_true(detected_cases >= cases * 9 / 10);
    free(p.buf);
}

static void test_swapped_moved_or_lagging_frames_are_never_silently_wrong(void **state)
{
    scene s;
#ifdef TESTKIT_MINI
    /* zoomed so that neighbouring pixels share Gray blocks, as on the device (the
     * direction check needs that) */
    scene_rig(&s, 24, 16, 6.0);
#else
    scene_rig(&s, 96, 60, 1.0);
#endif
    scene_truth(&s);
    check_sequence_faults(&s, "ideal");
    scene_free(&s);
#ifndef TESTKIT_MINI
    scene_rig(&s, 96, 60, 2.5);
    s.blur = 2.4;
    s.noise = 2;
    s.continuous = 1;
    scene_truth(&s);
    check_sequence_faults(&s, "blur 2.4 px, noise 2 DN");
    scene_free(&s);
#endif
}

/* ---- realistic frames ------------------------------------------------------------------ */

static void test_blurred_noisy_frames_decode_to_the_right_period(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
#ifdef TESTKIT_MINI
    static const double blurs[] = {2.4};
    const int cw = 24, ch = 16;
#else
    static const double blurs[] = {1.0, 2.4, 4.0};
    const int cw = 2 * CW, ch = 2 * CH;
#endif
    for (size_t b = 0; b < sizeof blurs / sizeof blurs[0]; b++) {
        scene s;
        scene_rig(&s, cw, ch, 3.0); /* 0.27 projector px per camera pixel */
        s.blur = blurs[b];                  /* skin: sigma 0.3 mm = 2.4 projector px */
        s.noise = 2;                        /* realism level 1 (docs/design.md): read noise 2 DN */
        s.continuous = 1;
        s.gamma = 1.1;                      /* a 10% gamma error */
        scene_truth(&s);
        decoded d = decode(&s, pats, n, NULL, PDE_SL_Y16, 11 + b);
        assert_int_equal(d.err, 0);
        int lit = 0, valid = 0, wrong = 0, same = 0, both = 0;
        double se = 0, agree = 0;
        for (size_t i = 0; i < d.n; i++) {
            same += d.sq[i] == d.sr[i];
            if (!s.lit[i]) {
                continue;
            }
            lit++;
            if (d.sq[i] != PDE_SL_VALID) {
                continue;
            }
            valid++;
            double e = d.xq[i] / 65536.0 - s.u[i];
            se += e * e;
            wrong += fabs(e) > 0.5;
            if (d.sr[i] == PDE_SL_VALID) {
                both++;
                agree = fmax(agree, fabs(d.xq[i] / 65536.0 - (double)d.xr[i]));
            }
        }
        double rms = sqrt(se / valid);
        print_message("  blur %.1f px: valid %.2f%% of lit, rms %.4f px, fx vs real %.1e px, "
                      "statuses equal %.3f%%\n", blurs[b], 100.0 * valid / lit, rms, agree,
                      100.0 * same / d.n);
        if (wrong) {
            fail_msg("blur %.1f: %d valid pixels off by more than half a column", blurs[b], wrong);
        }
        if (!(valid >= 0.98 * lit)) {
            fail_msg("blur %.1f: %d of %d lit pixels valid, expected >= 98%%", blurs[b], valid, lit);
        }
        if (!(rms <= 0.06)) {
            fail_msg("blur %.1f: rms error %.4f px, expected <= 0.06", blurs[b], rms);
        }
        if (!(agree <= 2e-3)) {
            fail_msg("blur %.1f: fx and real paths differ by %.2e px, allowed 2e-3", blurs[b], agree);
        }
        if (!(same >= 0.999 * d.n)) {
            fail_msg("blur %.1f: statuses differ on %zu pixels", blurs[b], d.n - same);
        }
        decoded_free(&d);
        scene_free(&s);
    }
}

/* ---- reasons ---------------------------------------------------------------------------- */

static int count_status(const uint8_t *st, size_t n, int status)
{
    int c = 0;
    for (size_t i = 0; i < n; i++) {
        c += st[i] == status;
    }
    return c;
}

static void test_unlit_and_dark_pixels_are_shadow(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    scene s;
    scene_rig(&s, CW, CH, 0.6); /* wide: part of the view outside the projector */
    scene_truth(&s);
    decoded d = decode(&s, pats, n, NULL, PDE_SL_Y16, 5);
    int unlit = 0;
    for (size_t i = 0; i < d.n; i++) {
        if (!s.lit[i]) {
            unlit++;
            assert_int_equal(d.sq[i], PDE_SL_SHADOW);
            assert_int_equal(d.sr[i], PDE_SL_SHADOW);
        }
    }
    assert_true(unlit > 0);
    decoded_free(&d);
    s.albedo = 10; /* below min_contrast = 16 DN */
    d = decode(&s, pats, n, NULL, PDE_SL_Y16, 5);
    assert_int_equal(count_status(d.sq, d.n, PDE_SL_SHADOW), (int)d.n);
    decoded_free(&d);
    scene_free(&s);
}

static void test_low_modulation_is_shadow(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    scene s;
    scene_rig(&s, CW, CH, 1.0);
    s.continuous = 1;
    s.phase_gain = 0.023; /* as a blur of 14 px would leave of a period of 32 */
    s.albedo = 400;
    scene_truth(&s);
    decoded d = decode(&s, pats, n, NULL, PDE_SL_Y16, 5);
    int lit = 0, shadow = 0;
    for (size_t i = 0; i < d.n; i++) {
        lit += s.lit[i];
        shadow += s.lit[i] && d.sq[i] == PDE_SL_SHADOW && d.mq[i] < 8;
    }
    if (!(shadow >= lit * 9 / 10)) {
        fail_msg("%d of %d lit pixels low-modulation shadow, expected >= 90%%", shadow, lit);
    }
    decoded_free(&d);
    scene_free(&s);
}

static void test_saturated_white_is_saturated(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    scene s;
    scene_rig(&s, CW, CH, 1.0);
    s.sat_x = CW / 3.0;
    s.sat_y = CH / 2.0;
    s.sat_r = CH / 5.0;
    scene_truth(&s);
    decoded d = decode(&s, pats, n, NULL, PDE_SL_Y16, 5);
    int in = 0;
    for (int j = 0; j < CH; j++) {
        for (int i = 0; i < CW; i++) {
            size_t k = (size_t)j * CW + i;
            bool disc = hypot(i - s.sat_x, j - s.sat_y) < s.sat_r;
            if (disc) {
                in++;
                assert_int_equal(d.sq[k], PDE_SL_SATURATED);
                assert_int_equal(d.sr[k], PDE_SL_SATURATED);
            } else if (s.lit[k]) {
                assert_int_equal(d.sq[k], PDE_SL_VALID);
            }
        }
    }
    assert_true(in > 10);
    decoded_free(&d);
    scene_free(&s);
}

static int patch(const scene *s, size_t i)
{
    int x = (int)(i % (size_t)s->cw), y = (int)(i / (size_t)s->cw);
    return x >= s->cw / 4 && x < s->cw / 2 && y >= s->ch / 4 && y < s->ch / 2;
}

/* Gray bit 8's pair at the white/black midpoint in the patch: too weak to read, far from
 * any of its transitions */
static void tamper_weak(const struct scene *s, int k, uint16_t *val)
{
    if (k == 4 || k == 5) {
        for (size_t i = 0; i < (size_t)s->cw * s->ch; i++) {
            if (patch(s, i)) {
                val[i] = (uint16_t)(s->black + s->ambient + s->albedo / 2);
            }
        }
    }
}

/* Gray bit 8's pair exchanged in the patch: a confidently flipped bit */
static void tamper_flip(const struct scene *s, int k, uint16_t *val)
{
    if (k != 4 && k != 5) {
        return;
    }
    pde_pattern pats[32];
    int n;
    pde_pattern_standard_set(1024, pats, 32, &n);
    size_t np = (size_t)s->cw * s->ch;
    uint16_t *other = malloc(np * 2);
    scene_render(s, &pats[k == 4 ? 5 : 4], other, 0);
    for (size_t i = 0; i < np; i++) {
        if (patch(s, i)) {
            val[i] = other[i];
        }
    }
    free(other);
}

static void test_weak_and_wrong_gray_bits_have_their_reasons(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    scene s;
    scene_rig(&s, CW, CH, 1.0);
    scene_truth(&s);
    int in = 0;
    for (size_t i = 0; i < (size_t)CW * CH; i++) {
        in += patch(&s, i);
    }
    s.tamper = tamper_weak;
    decoded d = decode(&s, pats, n, NULL, PDE_SL_Y16, 5);
    for (size_t i = 0; i < d.n; i++) {
        if (patch(&s, i)) {
            /* a weak bit is accepted within the window (4 px) of its own transitions,
             * x = 255.5 + 512 m for bit 8 */
            double t = fmod(s.u[i] - 255.5 + 5120, 512.0);
            int near = fmin(t, 512 - t) <= 4.0;
            int want = near ? PDE_SL_VALID : PDE_SL_AMBIGUOUS;
            assert_int_equal(d.sq[i], want);
            assert_int_equal(d.sr[i], want);
        } else if (s.lit[i]) {
            assert_int_equal(d.sq[i], PDE_SL_VALID);
        }
    }
    decoded_free(&d);
    /* bit 8 flipped with full contrast: flipping any bit of the standard set reflects
     * the column about a multiple of 32 minus 1/2, which always lands the phase in the
     * neighbouring block: a confident bit the phase contradicts */
    s.tamper = tamper_flip;
    d = decode(&s, pats, n, NULL, PDE_SL_Y16, 5);
    int mism = 0;
    for (size_t i = 0; i < d.n; i++) {
        if (patch(&s, i)) {
            mism += d.sq[i] == PDE_SL_MISMATCH;
            assert_int_not_equal(d.sq[i], PDE_SL_VALID);
        }
    }
    print_message("  flipped bit 8 in a patch of %d pixels: %d mismatch\n", in, mism);
    assert_true(mism >= in * 3 / 4);
    decoded_free(&d);
    scene_free(&s);
}

static void test_uncorrected_gamma_is_inconsistent(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    scene s;
    scene_rig(&s, CW, CH, 1.0);
    s.continuous = 1;
    s.gamma = 2.2; /* a projector nobody linearised */
    scene_truth(&s);
    decoded d = decode(&s, pats, n, NULL, PDE_SL_Y16, 5);
    int lit = 0, inc = 0;
    for (size_t i = 0; i < d.n; i++) {
        lit += s.lit[i];
        inc += s.lit[i] && d.sq[i] == PDE_SL_INCONSISTENT;
    }
    print_message("  gamma 2.2: %d of %d lit pixels inconsistent, verdict %d\n", inc, lit, d.err);
    assert_int_equal(d.err, PDE_ECORRUPT);
    assert_true(inc >= lit / 2);
    decoded_free(&d);
    scene_free(&s);
}

/* A projector narrower than its Gray code: codes past the last column decode outside. */
static void tamper_outside(const struct scene *s, int k, uint16_t *val)
{
    if (k < 2 || k >= 14) {
        return;
    }
    pde_pattern pats[32];
    int n;
    pde_pattern_standard_set(1024, pats, 32, &n);
    for (size_t i = 0; i < (size_t)s->cw * s->ch; i++) {
        if (patch(s, i)) {
            /* the Gray code of a column the 912-wide projector does not have */
            double l = (double)pde_pattern_value(&pats[k], 1000);
            val[i] = (uint16_t)(s->black + s->ambient + s->albedo * l);
        }
    }
}

static void test_codes_past_the_projector_are_outside(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(912, pats, 32, &n));
    scene s;
    scene_rig(&s, CW, CH, 1.0);
    s.pw = 912;
    s.pcx = 455.5;
    s.tamper = tamper_outside;
    scene_truth(&s);
    decoded d = decode(&s, pats, n, NULL, PDE_SL_Y16, 5);
    int outside = 0, in = 0;
    for (size_t i = 0; i < d.n; i++) {
        if (patch(&s, i) && s.lit[i]) {
            in++;
            outside += d.sq[i] == PDE_SL_OUTSIDE;
            assert_true(d.sq[i] == PDE_SL_OUTSIDE || d.sq[i] == PDE_SL_MISMATCH);
        }
    }
    print_message("  %d of %d patch pixels outside\n", outside, in);
    assert_true(outside >= in / 4);
    decoded_free(&d);
    scene_free(&s);
}

static void test_status_names_are_distinct(void **state)
{
    for (int a = 0; a < PDE_SL_NSTATUS; a++) {
        assert_non_null(pde_sl_status_name(a));
        for (int b = a + 1; b < PDE_SL_NSTATUS; b++) {
            assert_true(strcmp(pde_sl_status_name(a), pde_sl_status_name(b)) != 0);
        }
    }
    assert_string_equal(pde_sl_status_name(99), "unknown");
    assert_int_equal((int)pde_sl_row_bytes(PDE_SL_Y10P, 1280), 1600);
    assert_int_equal((int)pde_sl_row_bytes(PDE_SL_Y12P, 1280), 1920);
}

static void test_sigma_model_follows_phase_noise_theory(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    scene s;
    scene_rig(&s, CW, CH, 1.0);
    pde_sl_config cfg = scene_config(&s, pats, n);
    size_t ws;
    assert_ok(pde_sl_check(&cfg));
    ws = pde_sl_workspace_size(&cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_ok(pde_sl_init(dec, &cfg, work, ws));
    pde_real k, fl;
    pde_sl_sigma_model(dec, PDE_R(2), &k, &fl);
    assert_near(k, 32.0 / (2 * M_PI) * sqrt(0.5) * 2, 1e-5);
    assert_near(fl, 0, 0);
    n = scene_sequence(pats, 1024, 3, 1, 0, 0);
    cfg = scene_config(&s, pats, n);
    assert_ok(pde_sl_init(dec, &cfg, work, ws));
    pde_sl_sigma_model(dec, PDE_R(2), &k, &fl);
    assert_near(k, 0, 0);
    assert_near(fl, 8 / sqrt(12.0), 1e-6);
    free(dec);
    free(work);
}

/* YUYV (a colour-only webcam): the luma, every second byte, decodes exactly as the same
 * values in Y8 do, whatever the chroma bytes hold; an odd width or a bit depth other
 * than 8 is refused. */
static void test_yuyv_luma_decodes_like_y8(void **state)
{
    pde_pattern pats[32];
    int n;
    assert_ok(pde_pattern_standard_set(1024, pats, 32, &n));
    scene s = make_scene(1.0, 8);
    check_exact(&s, pats, n, PDE_SL_YUYV, 4, 0, 0.05, 2e-3, "YUYV");
    decoded a = decode(&s, pats, n, NULL, PDE_SL_Y8, 1);
    decoded b = decode(&s, pats, n, NULL, PDE_SL_YUYV, 1);
    assert_ok(a.err);
    assert_ok(b.err);
    for (size_t i = 0; i < a.n; i++) {
        if (a.xq[i] != b.xq[i] || a.mq[i] != b.mq[i] || a.sq[i] != b.sq[i]) {
            fail_msg("pixel %zu: YUYV gives x %d mod %u status %u, Y8 x %d mod %u status %u", i,
                     (int)b.xq[i], b.mq[i], b.sq[i], (int)a.xq[i], a.mq[i], a.sq[i]);
        }
    }
    decoded_free(&a);
    decoded_free(&b);
    assert_int_equal((int)pde_sl_row_bytes(PDE_SL_YUYV, 640), 1280);
    pde_sl_config cfg = scene_config(&s, pats, n);
    size_t ws = 0;
    assert_ok(pde_sl_check(&cfg));
    ws = pde_sl_workspace_size(&cfg);
    void *work = malloc(ws);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    assert_ok(pde_sl_init(dec, &cfg, work, ws));
    size_t stride = pde_sl_row_bytes(PDE_SL_YUYV, s.cw);
    uint8_t *buf = malloc(stride * (size_t)s.ch);
    uint16_t *val = calloc((size_t)s.cw * (size_t)s.ch, sizeof *val);
    pde_sl_frame f;
    scene_pack(&s, val, PDE_SL_YUYV, (int)stride, buf, &f);
    f.bit_depth = 10;
    assert_int_equal(pde_sl_feed(dec, &f, &pats[0]), PDE_EINVAL);
    f.bit_depth = 8;
    f.size = stride * (size_t)s.ch - 1; /* one byte short of the last row */
    assert_int_equal(pde_sl_feed(dec, &f, &pats[0]), PDE_EINVAL);
    f.size = stride * (size_t)s.ch;
    assert_ok(pde_sl_feed(dec, &f, &pats[0]));
    free(val);
    free(buf);
    free(dec);
    free(work);
    scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_standard_set_decodes_exact_columns_in_every_format),
        cmocka_unit_test(test_other_sets_decode_exact_columns),
        cmocka_unit_test(test_mixed_pairs_and_single_gray_bits_decode),
        cmocka_unit_test(test_row_patterns_are_passed_over),
        cmocka_unit_test(test_non_power_of_two_projector_width_decodes),
        cmocka_unit_test(test_state_bytes_per_pixel_are_as_documented),
        cmocka_unit_test(test_undecodable_sets_are_refused),
        cmocka_unit_test(test_reordered_but_streamable_sequences_decode),
        cmocka_unit_test(test_feed_refuses_wrong_patterns_and_frames),
        cmocka_unit_test(test_streaming_batch_and_banded_decoding_agree_bit_for_bit),
        cmocka_unit_test(test_swapped_moved_or_lagging_frames_are_never_silently_wrong),
        cmocka_unit_test(test_blurred_noisy_frames_decode_to_the_right_period),
        cmocka_unit_test(test_unlit_and_dark_pixels_are_shadow),
        cmocka_unit_test(test_low_modulation_is_shadow),
        cmocka_unit_test(test_saturated_white_is_saturated),
        cmocka_unit_test(test_weak_and_wrong_gray_bits_have_their_reasons),
        cmocka_unit_test(test_uncorrected_gamma_is_inconsistent),
        cmocka_unit_test(test_codes_past_the_projector_are_outside),
        cmocka_unit_test(test_status_names_are_distinct),
        cmocka_unit_test(test_sigma_model_follows_phase_noise_theory),
        cmocka_unit_test(test_yuyv_luma_decodes_like_y8),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
