/* pdecore/record: the stored visit's round trip, its size, and refusal of every
 * corruption. Coefficient sets are generated like a wound's: positions near 150 mm in
 * mode 0, mode amplitudes falling off with the mode number. */
#include "testkit.h"
#include <stdlib.h>
#include <string.h>
#include <float.h>
#include <stdbool.h>
#include "pdecore/record.h"

#define MAXC (PDE_RECORD_MAX_PATCHES * PDE_RECORD_PATCH_COEFS(PDE_RECORD_MAX_MODES))

static uint64_t rng_state;

static double uniform(void)
{
    rng_state = rng_state * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(rng_state >> 11) / 9007199254740992.0 * 2.0 - 1.0; /* [-1, 1) */
}

/* a patch of n modes whose mode k has amplitude amp / k^decay (decay 0: full range) */
static void make_patch(pde_record_patch *p, pde_real *c, int n, double amp, double decay)
{
    p->n_modes = n;
    p->conditions = 1;
    p->origin_mask = 1u; /* c_0 is the position */
    p->a = (pde_real)1.0;
    p->s = (pde_real)(1.0 / 3.0);
    p->t = (pde_real)(2.0 / 3.0);
    const double pos[3] = {3.5, -2.25, 151.0};
    for (int i = 0; i < PDE_RECORD_PATCH_COEFS(n); i++) {
        int mode = i < 12 ? 0 : 1 + (i - 12) / 24;
        double a = mode == 0 ? amp : amp / pow((double)mode, decay);
        c[i] = (pde_real)(a * uniform());
    }
    for (int d = 0; d < 3; d++) {
        c[d] = (pde_real)(pos[d] + uniform());
    }
    p->coef = c;
}

static void make_record(pde_record *r, pde_real *store, int K, int n, double amp, double decay)
{
    memset(r, 0, sizeof(*r));
    r->captured_at = 1797238200; /* 2026-12-14T09:30:00Z */
    r->margin_source = 1;
    r->n_patches = K;
    for (int k = 0; k < K; k++) {
        make_patch(&r->patch[k], store + k * PDE_RECORD_PATCH_COEFS(n), n, amp, decay);
    }
    pde_wound_metrics m;
    memset(&m, 0, sizeof(m));
    m.value.area_mm2 = (pde_real)219.91;
    m.sd.area_mm2 = (pde_real)1.3;
    m.value.projected_area_mm2 = (pde_real)219.0;
    m.value.bed_area_mm2 = (pde_real)301.2;
    m.value.volume_mm3 = (pde_real)705.3;
    m.sd.volume_mm3 = (pde_real)4.1;
    m.value.max_depth_mm = (pde_real)4.9997;
    m.value.perimeter_mm = (pde_real)53.82;
    m.value.length_mm = (pde_real)20.0;
    m.value.width_mm = (pde_real)13.95;
    m.valid_fraction = (pde_real)0.998;
    pde_record_set_metrics(r, &m);
    r->value[PDE_REC_MODEL_RMS] = (pde_real)0.07;
    r->value[PDE_REC_MODEL_VOLUME] = (pde_real)703.9;
    r->value[PDE_REC_MODEL_AREA] = (pde_real)220.4;
    r->value[PDE_REC_DENSITY] = (pde_real)1.05;
    r->value[PDE_REC_MASS] = (pde_real)0.7406;
    r->value[PDE_REC_SOLID_MASS] = (pde_real)0.7391;
    r->present |= (1u << PDE_REC_MODEL_RMS) | (1u << PDE_REC_MODEL_VOLUME) | (1u << PDE_REC_MODEL_AREA) |
                  (1u << PDE_REC_DENSITY) | (1u << PDE_REC_MASS) | (1u << PDE_REC_SOLID_MASS);
}

static size_t encode(const pde_record *r, uint8_t *buf, size_t cap)
{
    size_t len = 0;
    assert_ok(pde_record_encode(r, NULL, 0, &len));
    assert_true(len <= cap);
    size_t len2 = 0;
    assert_ok(pde_record_encode(r, buf, cap, &len2));
    assert_int_equal(len2, len);
    return len;
}

static void test_crc32_gives_the_standard_check_value(void **state)
{
    const uint8_t s[] = "123456789";
    assert_int_equal(pde_record_crc32(0, s, 9), 0xCBF43926u);
    assert_int_equal(pde_record_crc32(0, s, 0), 0u);
    /* continued in pieces, the same */
    assert_int_equal(pde_record_crc32(pde_record_crc32(0, s, 4), s + 4, 5), 0xCBF43926u);
}

static void check_round_trip(const pde_record *r, const pde_record *d)
{
    assert_int_equal(d->n_patches, r->n_patches);
    assert_int_equal(d->captured_at, r->captured_at);
    assert_int_equal(d->margin_source, r->margin_source);
    assert_int_equal(d->from_template, r->from_template);
    assert_int_equal(d->present, r->present);
    double q = (double)d->quantum_mm;
    double slack = PDE_REAL_IS_FLOAT ? 2e-5 : 1e-9;  /* pde_real arithmetic on decode */
    for (int k = 0; k < r->n_patches; k++) {
        const pde_record_patch *a = &r->patch[k], *b = &d->patch[k];
        assert_int_equal(b->n_modes, a->n_modes);
        assert_int_equal(b->conditions, a->conditions);
        assert_int_equal(b->origin_mask, a->origin_mask);
        assert_true(b->a == (pde_real)(float)a->a && b->s == (pde_real)(float)a->s &&
                    b->t == (pde_real)(float)a->t);
        double worst = 0;
        for (int i = 0; i < PDE_RECORD_PATCH_COEFS(a->n_modes); i++) {
            double e = fabs((double)b->coef[i] - (double)a->coef[i]);
            worst = e > worst ? e : worst;
        }
        if (!(worst <= 0.5 * q + slack)) {
            fail_msg("patch %d: worst coefficient error %.6g mm, expected within half the step %.6g",
                     k, worst, 0.5 * q);
        }
    }
    for (int k = 0; k < PDE_REC_NKEYS; k++) {
        if ((r->present >> k) & 1u) {
            assert_true(d->value[k] == (pde_real)(float)r->value[k]);
        }
    }
}

static void test_round_trip_is_within_half_a_step(void **state)
{
    static pde_real store[MAXC], back[MAXC];
    static uint8_t buf[4096];
    rng_state = 1;
    for (int K = 1; K <= PDE_RECORD_MAX_PATCHES; K++) {
        for (int n = 0; n <= PDE_RECORD_MAX_MODES; n += 3) {
            pde_record r, d;
            make_record(&r, store, K, n, 8.0, 1.5);
            r.patch[K - 1].origin_mask = (unsigned)(n % 16); /* various position flags */
            size_t len = encode(&r, buf, sizeof(buf));
            size_t need = 0;
            assert_ok(pde_record_decode(buf, len, &d, back, MAXC, &need));
            assert_int_equal(need, (size_t)(K * PDE_RECORD_PATCH_COEFS(n)));
            assert_near(d.quantum_mm, PDE_RECORD_QUANTUM_MM, 1e-9);
            check_round_trip(&r, &d);
        }
    }
    /* coefficients too large for 16 bits at 0.01 mm: the step grows to fit them */
    pde_record r, d;
    make_record(&r, store, 1, 4, 8.0, 1.0);
    store[20] = (pde_real)-900.0;
    size_t len = encode(&r, buf, sizeof(buf));
    assert_ok(pde_record_decode(buf, len, &d, back, MAXC, NULL));
    assert_true(d.quantum_mm * 32767 >= 900.0 && d.quantum_mm < 900.0 / 32767 * 1.001);
    check_round_trip(&r, &d);
    /* a coarser requested step */
    make_record(&r, store, 2, 6, 8.0, 1.0);
    r.quantum_mm = (pde_real)0.05;
    len = encode(&r, buf, sizeof(buf));
    assert_ok(pde_record_decode(buf, len, &d, back, MAXC, NULL));
    assert_near(d.quantum_mm, 0.05, 1e-8);
    check_round_trip(&r, &d);
}

static void test_a_visit_fits_one_kibibyte(void **state)
{
    static pde_real store[MAXC];
    static uint8_t buf[4096];
    rng_state = 2;
    pde_record r;
    /* worst case: one patch of 10 modes, every value using all 16 bits */
    make_record(&r, store, 1, 10, 320.0, 0.0);
    size_t worst = encode(&r, buf, sizeof(buf));
    /* a wound's bed and lid, 10 modes each, amplitudes falling as 1 / n^1.5 from 8 mm */
    make_record(&r, store, 2, 10, 8.0, 1.5);
    size_t two = encode(&r, buf, sizeof(buf));
    make_record(&r, store, 1, 10, 8.0, 1.5);
    size_t one = encode(&r, buf, sizeof(buf));
    print_message("  record sizes: 1 patch N = 10 at 16 bits %zu B, bed patch N = 10 %zu B, "
                  "bed + lid N = 10 %zu B\n", worst, one, two);
    assert_int_equal(worst, 40 + 16 + 11 + 2 * PDE_RECORD_PATCH_COEFS(10) + 4 * PDE_REC_NKEYS + 4);
    assert_true(worst <= 1024);
    assert_true(two <= 1024);
    assert_true(one < worst);
}

static void test_every_single_bit_flip_is_refused(void **state)
{
    static pde_real store[MAXC], back[MAXC];
    static uint8_t buf[4096];
    rng_state = 3;
    pde_record r, d;
    make_record(&r, store, 2, 10, 8.0, 1.5);
    size_t len = encode(&r, buf, sizeof(buf));
    int refused = 0, total = 0;
    for (size_t byte = 0; byte < len; byte++) {
        for (int bit = 0; bit < 8; bit++) {
            buf[byte] ^= (uint8_t)(1u << bit);
            int err = pde_record_decode(buf, len, &d, back, MAXC, NULL);
            buf[byte] ^= (uint8_t)(1u << bit);
            total++;
            if (err == PDE_ECORRUPT) {
                refused++;
            } else {
                fail_msg("flipping bit %d of byte %zu gave %d, expected PDE_ECORRUPT", bit, byte, err);
            }
        }
    }
    print_message("  %d of %d single-bit flips refused\n", refused, total);
    assert_ok(pde_record_decode(buf, len, &d, back, MAXC, NULL));
    /* truncated, or with a byte too many */
    assert_int_equal(pde_record_decode(buf, len - 1, &d, back, MAXC, NULL), PDE_ECORRUPT);
    buf[len] = 0;
    assert_int_equal(pde_record_decode(buf, len + 1, &d, back, MAXC, NULL), PDE_ECORRUPT);
    /* a two-byte burst */
    buf[len / 2] ^= 0xFF;
    buf[len / 2 + 1] ^= 0x0F;
    assert_int_equal(pde_record_decode(buf, len, &d, back, MAXC, NULL), PDE_ECORRUPT);
}

/* rewrites the CRC after an edit, so that only the structural checks can refuse it */
static void reseal(uint8_t *buf, size_t len)
{
    uint32_t c = pde_record_crc32(0, buf, len - 4);
    for (int k = 0; k < 4; k++) {
        buf[len - 4 + (size_t)k] = (uint8_t)(c >> (8 * k));
    }
}

static void test_unknown_versions_and_bad_layouts_are_refused_despite_a_good_crc(void **state)
{
    static pde_real store[MAXC], back[MAXC];
    static uint8_t buf[4096], orig[4096];
    rng_state = 4;
    pde_record r, d;
    make_record(&r, store, 1, 5, 8.0, 1.5);
    size_t len = encode(&r, orig, sizeof(orig));
    struct { size_t at; uint8_t value; const char *what; } edits[] = {
        {4, 3, "version 3"},
        {4, 0, "version 0"},
        {0, 'X', "magic"},
        {5, 0x02, "version 2's template flag in a version-1 record"},
        {5, 0x04, "unknown flag"},
        {10, 5, "five patches"},
        {10, 2, "a patch that is not there"},
        {11, 1, "reserved byte"},
        {40, 17, "17 modes"},
        {42, 16, "origin mask beyond mode 0"},
        {43, 1, "reserved patch byte"},
        {56, 17, "a 17-bit block"},
        {15, 0x80, "an unknown measurement key"},
    };
    for (size_t e = 0; e < sizeof(edits) / sizeof(edits[0]); e++) {
        memcpy(buf, orig, len);
        buf[edits[e].at] = edits[e].value;
        reseal(buf, len);
        int err = pde_record_decode(buf, len, &d, back, MAXC, NULL);
        if (err != PDE_ECORRUPT) {
            fail_msg("%s: decode gave %d, expected PDE_ECORRUPT", edits[e].what, err);
        }
    }
    /* a NaN measurement */
    memcpy(buf, orig, len);
    memset(buf + len - 8, 0xFF, 4);
    reseal(buf, len);
    assert_int_equal(pde_record_decode(buf, len, &d, back, MAXC, NULL), PDE_ECORRUPT);
    /* peek reads the length of a record kept in a larger slot */
    size_t L = 0;
    memcpy(buf, orig, len);
    memset(buf + len, 0xEE, 64);
    assert_ok(pde_record_peek(buf, len + 64, &L));
    assert_int_equal(L, len);
    assert_ok(pde_record_decode(buf, L, &d, back, MAXC, NULL));
    buf[7] ^= 1;
    assert_int_equal(pde_record_peek(buf, len + 64, &L), PDE_ECORRUPT);
}

static void test_encode_and_decode_refuse_what_they_cannot_hold(void **state)
{
    static pde_real store[MAXC], back[MAXC];
    static uint8_t buf[4096];
    rng_state = 5;
    pde_record r, d;
    size_t len = 0;
    make_record(&r, store, 2, 4, 8.0, 1.0);
    size_t need = 0;
    assert_ok(pde_record_encode(&r, NULL, 0, &need));
    assert_int_equal(pde_record_encode(&r, buf, need - 1, &len), PDE_ENOSPC);
    assert_int_equal(len, need);
    store[7] = (pde_real)NAN;
    assert_int_equal(pde_record_encode(&r, buf, sizeof(buf), &len), PDE_EDOM);
    store[7] = 0;
    r.value[PDE_REC_VOLUME] = (pde_real)INFINITY;
    assert_int_equal(pde_record_encode(&r, buf, sizeof(buf), &len), PDE_EDOM);
    r.value[PDE_REC_VOLUME] = 1;
    r.patch[1].n_modes = PDE_RECORD_MAX_MODES + 1;
    assert_int_equal(pde_record_encode(&r, buf, sizeof(buf), &len), PDE_EINVAL);
    r.patch[1].n_modes = 4;
    r.n_patches = PDE_RECORD_MAX_PATCHES + 1;
    assert_int_equal(pde_record_encode(&r, buf, sizeof(buf), &len), PDE_EINVAL);
    r.n_patches = 2;
    r.patch[0].conditions = 256;
    assert_int_equal(pde_record_encode(&r, buf, sizeof(buf), &len), PDE_EINVAL);
    r.patch[0].conditions = 0;
    r.present |= 1u << PDE_REC_NKEYS;
    assert_int_equal(pde_record_encode(&r, buf, sizeof(buf), &len), PDE_EINVAL);
    r.present &= ~(1u << PDE_REC_NKEYS);
    /* decode into too little room: the record is still checked, and says what it needs */
    len = encode(&r, buf, sizeof(buf));
    d.n_patches = -7;
    assert_int_equal(pde_record_decode(buf, len, &d, back, 10, &need), PDE_ENOSPC);
    assert_int_equal(need, (size_t)(2 * PDE_RECORD_PATCH_COEFS(4)));
    assert_int_equal(d.n_patches, -7); /* unchanged */
    /* a record without a model: metrics only */
    r.n_patches = 0;
    len = encode(&r, buf, sizeof(buf));
    assert_ok(pde_record_decode(buf, len, &d, NULL, 0, &need));
    assert_int_equal(need, 0);
    assert_near(d.value[PDE_REC_AREA], 219.91, 1e-4);
}

/* ---- crafted records: the bytes written here by hand, to the layout of record.h ---- */

static void put_le32(uint8_t *b, uint32_t v)
{
    for (int k = 0; k < 4; k++) {
        b[k] = (uint8_t)(v >> (8 * k));
    }
}

static void put_le_f32(uint8_t *b, float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof(u));
    put_le32(b, u);
}

/* A CRC-valid record of one patch of mode 0 only: step q, origin o, origin mask mask,
 * the 12 values k[] stored at 16 bits, no measurements. Returns its length. */
static size_t craft(uint8_t *buf, float q, float o, unsigned mask, const int32_t k[12])
{
    size_t L = 40 + 16 + 1 + 12 * 2 + 4;
    memset(buf, 0, L);
    memcpy(buf, "WSRC", 4);
    buf[4] = PDE_RECORD_VERSION;
    buf[6] = (uint8_t)L;
    buf[7] = (uint8_t)(L >> 8);
    buf[8] = (uint8_t)~L;
    buf[9] = (uint8_t)(~L >> 8);
    buf[10] = 1;
    put_le_f32(buf + 24, q);
    for (int d = 0; d < 3; d++) {
        put_le_f32(buf + 28 + 4 * d, o);
    }
    uint8_t *h = buf + 40;
    h[0] = 0;
    h[1] = 1;
    h[2] = (uint8_t)mask;
    put_le_f32(h + 4, 1.0f);
    put_le_f32(h + 8, 0.25f);
    put_le_f32(h + 12, 0.75f);
    h[16] = 16;
    for (int i = 0; i < 12; i++) {
        uint32_t u = (uint32_t)k[i] & 0xFFFFu;
        h[17 + 2 * i] = (uint8_t)u;
        h[18 + 2 * i] = (uint8_t)(u >> 8);
    }
    put_le32(buf + L - 4, pde_record_crc32(0, buf, L - 4));
    return L;
}

/* decode -> encode -> decode: the second decode gives every coefficient back within
 * half its step, the parameters exactly */
static void check_encodes_again(const pde_record *d, const char *what)
{
    static pde_real back[MAXC];
    static uint8_t buf[4096];
    size_t len = 0;
    int err = pde_record_encode(d, buf, sizeof(buf), &len);
    if (err != 0) {
        fail_msg("%s: decoded, but encoding it again gave %d", what, err);
    }
    pde_record e;
    err = pde_record_decode(buf, len, &e, back, MAXC, NULL);
    if (err != 0) {
        fail_msg("%s: its re-encoding does not decode (%d)", what, err);
    }
    assert_int_equal(e.n_patches, d->n_patches);
    for (int p = 0; p < d->n_patches; p++) {
        assert_int_equal(e.patch[p].n_modes, d->patch[p].n_modes);
        assert_true(e.patch[p].a == d->patch[p].a && e.patch[p].s == d->patch[p].s);
        for (int i = 0; i < PDE_RECORD_PATCH_COEFS(d->patch[p].n_modes); i++) {
            double x = (double)d->patch[p].coef[i], y = (double)e.patch[p].coef[i];
            double tol = 0.5 * (double)e.quantum_mm * (1.0 + 1e-6) + fabs(x) * 1e-6;
            if (!(fabs(x - y) <= tol)) {
                fail_msg("%s: coefficient %d %.9g came back as %.9g (step %.9g)", what, i, x, y,
                         (double)e.quantum_mm);
            }
        }
    }
}

static void test_the_decoder_accepts_only_what_the_encoder_writes(void **state)
{
    static pde_real back[MAXC];
    static uint8_t buf[256];
    const int32_t big[12] = {32767, -32767, 100, 0, 0, 0, 0, 0, 0, 0, 0, 1};
    const int32_t low[12] = {5, -32768, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    const int32_t small[12] = {5, -3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 7};
    const int32_t km[12] = {1000, -1000, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    const int32_t over[12] = {1001, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    struct {
        float q, o;
        unsigned mask;
        const int32_t *k;
        bool valid;
        const char *what;
    } cases[] = {
        /* values of 32767 x 5.44e37 mm: infinite in float, beyond float32 in double */
        {5.44e37f, 0.0f, 0, big, false, "a step of 5.44e37 mm"},
        {5.44e37f, 0.0f, 0, small, false, "a step of 5.44e37 mm, small values"},
        {FLT_MAX, 0.0f, 0, small, false, "a step of FLT_MAX"},
        {1000.0f, 0.0f, 0, km, true, "values of +-1 km (the limit)"},
        {1000.0f, 0.0f, 0, over, false, "a value of 1.001 km"},
        {1000.0f, 5e5f, 1, km, false, "a position of 1.5 km"},
        {0.01f, 2e6f, 1, small, false, "an origin of 2 km"},
        {0.01f, 150.0f, 1, big, true, "the largest values at the default step"},
        {0.01f, 150.0f, 1, low, false, "a stored -32768"},
        {(float)PDE_RECORD_MIN_QUANTUM_MM, 0.0f, 0, big, true, "the smallest step"},
        {FLT_MIN, 0.0f, 0, small, false, "a step of FLT_MIN"},
        {FLT_TRUE_MIN, 0.0f, 0, small, false, "a subnormal step"},
        {FLT_TRUE_MIN, 0.0f, 0, low, false, "a subnormal step and a stored -32768"},
        {-0.01f, 0.0f, 0, small, false, "a negative step"},
    };
    for (size_t c = 0; c < sizeof(cases) / sizeof(cases[0]); c++) {
        size_t len = craft(buf, cases[c].q, cases[c].o, cases[c].mask, cases[c].k);
        pde_record d;
        int err = pde_record_decode(buf, len, &d, back, MAXC, NULL);
        if (cases[c].valid) {
            if (err != 0) {
                fail_msg("%s: decode gave %d, expected 0", cases[c].what, err);
            }
            check_encodes_again(&d, cases[c].what);
        } else if (err != PDE_ECORRUPT) {
            fail_msg("%s: decode gave %d, expected PDE_ECORRUPT", cases[c].what, err);
        }
    }
}

static void test_the_encoder_terminates_on_any_step_and_stays_in_range(void **state)
{
    static pde_real store[MAXC], back[MAXC];
    static uint8_t buf[4096];
    rng_state = 6;
    pde_record r, d;
    size_t len = 0;
    /* a subnormal requested step with a value just beyond 32767 of it: the step was
     * grown by 1 + 1e-6, which rounds back to the same subnormal float, for ever */
    make_record(&r, store, 1, 0, 8.0, 1.0);
    r.patch[0].origin_mask = 0;
    for (int i = 0; i < 12; i++) {
        store[i] = 0;
    }
    store[4] = (pde_real)(32768.0 * (double)FLT_TRUE_MIN);
    r.quantum_mm = (pde_real)FLT_TRUE_MIN;
    assert_ok(pde_record_encode(&r, buf, sizeof(buf), &len));
    assert_ok(pde_record_decode(buf, len, &d, back, MAXC, NULL));
    assert_true(d.quantum_mm >= (pde_real)(float)PDE_RECORD_MIN_QUANTUM_MM);
    check_round_trip(&r, &d);
    /* near the limit a value rounds inward, within one step */
    store[4] = (pde_real)PDE_RECORD_MAX_ABS_MM;
    store[7] = -(pde_real)PDE_RECORD_MAX_ABS_MM;
    r.quantum_mm = (pde_real)700.0;
    assert_ok(pde_record_encode(&r, buf, sizeof(buf), &len));
    assert_ok(pde_record_decode(buf, len, &d, back, MAXC, NULL));
    for (int i = 0; i < 12; i++) {
        double x = (double)store[i], y = (double)d.patch[0].coef[i];
        assert_true(fabs(y) <= PDE_RECORD_MAX_ABS_MM);
        assert_true(fabs(x - y) < (double)d.quantum_mm);
    }
    check_encodes_again(&d, "values at the limit");
    /* beyond the limit, or a step too large to ask for: refused */
    store[4] = (pde_real)(PDE_RECORD_MAX_ABS_MM * 1.001);
    assert_int_equal(pde_record_encode(&r, buf, sizeof(buf), &len), PDE_ERANGE);
    store[4] = 0;
    store[7] = 0;
    r.quantum_mm = (pde_real)(PDE_RECORD_MAX_QUANTUM_MM * 2);
    assert_int_equal(pde_record_encode(&r, buf, sizeof(buf), &len), PDE_EINVAL);
    /* the requested step anywhere from the smallest float up to the largest allowed:
     * encoding ends, and what it writes decodes */
    const double steps[] = {(double)FLT_TRUE_MIN, (double)FLT_MIN, 1e-9, 1e-6, 0.01, 3.7, 999.0};
    for (size_t k = 0; k < sizeof(steps) / sizeof(steps[0]); k++) {
        r.quantum_mm = (pde_real)steps[k];
        store[4] = (pde_real)fmin(32767.5 * steps[k], 0.9 * PDE_RECORD_MAX_ABS_MM);
        assert_ok(pde_record_encode(&r, buf, sizeof(buf), &len));
        assert_ok(pde_record_decode(buf, len, &d, back, MAXC, NULL));
        check_encodes_again(&d, "a requested step");
    }
}

/* Version 2: the template flag. A scanned record is still written as version 1 (what a
 * version-1 reader reads); a template is version 2; both round-trip; version 2 refuses
 * its own unknown bits; a version-1 record made byte by byte from its layout decodes. */
static void test_version_2_holds_the_template_flag_and_version_1_still_decodes(void **state)
{
    static pde_real store[MAXC], back[MAXC];
    static uint8_t buf[4096];
    rng_state = 9;
    pde_record r, d;
    make_record(&r, store, 2, 8, 8.0, 1.5);
    size_t len = encode(&r, buf, sizeof(buf));
    assert_int_equal(buf[4], PDE_RECORD_VERSION_1);
    assert_ok(pde_record_decode(buf, len, &d, back, MAXC, NULL));
    assert_int_equal(d.version, 1);
    assert_int_equal(d.from_template, 0);
    check_round_trip(&r, &d);

    r.from_template = 1;
    len = encode(&r, buf, sizeof(buf));
    assert_int_equal(buf[4], PDE_RECORD_VERSION);
    assert_int_equal(buf[5], 1u | PDE_RECORD_FLAG_TEMPLATE);
    assert_ok(pde_record_decode(buf, len, &d, back, MAXC, NULL));
    assert_int_equal(d.version, 2);
    assert_int_equal(d.from_template, 1);
    assert_int_equal(d.margin_source, 1);
    check_round_trip(&r, &d);
    size_t L = 0;
    assert_ok(pde_record_peek(buf, len, &L));
    assert_int_equal(L, len);
    /* version 2's unknown bits, and the flag read back as version 1: refused */
    buf[5] |= 0x04;
    reseal(buf, len);
    assert_int_equal(pde_record_decode(buf, len, &d, back, MAXC, NULL), PDE_ECORRUPT);
    buf[5] &= 0x03;
    buf[4] = PDE_RECORD_VERSION_1;
    reseal(buf, len);
    assert_int_equal(pde_record_decode(buf, len, &d, back, MAXC, NULL), PDE_ECORRUPT);
    r.from_template = 2;
    assert_int_equal(pde_record_encode(&r, buf, sizeof(buf), &len), PDE_EINVAL);

    /* a version-1 record as the version-1 layout spells it */
    const int32_t k[12] = {100, -200, 300, 0, 5, -5, 7, 0, 0, 1, 2, 3};
    len = craft(buf, 0.01f, 150.0f, 1u, k);
    buf[4] = PDE_RECORD_VERSION_1;
    reseal(buf, len);
    assert_ok(pde_record_decode(buf, len, &d, back, MAXC, NULL));
    assert_int_equal(d.version, 1);
    assert_int_equal(d.from_template, 0);
    assert_int_equal(d.n_patches, 1);
    assert_near(d.patch[0].coef[0], 150.0 + 100 * 0.01, 1e-4);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc32_gives_the_standard_check_value),
        cmocka_unit_test(test_round_trip_is_within_half_a_step),
        cmocka_unit_test(test_a_visit_fits_one_kibibyte),
        cmocka_unit_test(test_every_single_bit_flip_is_refused),
        cmocka_unit_test(test_unknown_versions_and_bad_layouts_are_refused_despite_a_good_crc),
        cmocka_unit_test(test_encode_and_decode_refuse_what_they_cannot_hold),
        cmocka_unit_test(test_the_decoder_accepts_only_what_the_encoder_writes),
        cmocka_unit_test(test_the_encoder_terminates_on_any_step_and_stays_in_range),
        cmocka_unit_test(test_version_2_holds_the_template_flag_and_version_1_still_decodes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
