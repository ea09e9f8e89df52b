/*
 * The lid's skin ring under level-3-like decoding errors, on a synthetic scan (no
 * rendering, so it runs in a second or two): a bowl-shaped wound on a 45 mm limb seen
 * facing at 150 mm, the decoded Z carrying what hand motion and a gamma error leave at
 * level 3 (a periodic error across the projector's stripes, 0.15 mm, period 15 px; white
 * noise 0.15 mm; a global offset from the motion) and a third of the skin next to the
 * margin undecoded in short vertical runs. The lid must follow the skin (plus the
 * offset, which moves the bed as well) as closely as on the noise-free scan, and the
 * volume must match the noise-free scan's.
 * Before the ring's values came from one robust surface over a wide annulus of skin, the
 * lid turned the stripes on a 4-pixel ring into a bowl: about 0.1 mm of mean error and
 * +-10% of volume (the level-3 repeatability run's CV was 5%).
 */
#include "testkit.h"
#include "fw/measure.h"
#include "fw/scan.h"
#include "hal/capture.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

enum { W = 480, H = 400, NV = 160 };
static const double F = 1000, Z0 = 150, RC = 45;       /* px; mm; limb radius, mm */
static const double CU = 240, CV = 200, AU = 80, AV = 120; /* the wound's ellipse, px */
static const double DEPTH = 3;                          /* mm, along the camera axis */

typedef struct noise {
    double stripe_mm, period_px, white_mm, offset_mm, missing; /* missing: share of the
                                                                    band next to the margin */
    uint64_t seed;
} noise;

static uint64_t g_rng;

static double uniform(void)
{
    g_rng = g_rng * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(g_rng >> 11) / 9007199254740992.0;
}

static double gauss(void)
{
    double u = uniform(), v = uniform();
    return sqrt(-2.0 * log(u + 1e-300)) * cos(2.0 * M_PI * v);
}

/* camera Z of the limb's skin along the ray of pixel (i, j): a cylinder along the image's
 * y axis, nearest the camera at Z0 */
static double skin_z(int i)
{
    double xn = (i - CU) / F, c = Z0 + RC;
    double a = 1 + xn * xn, disc = c * c - a * (c * c - RC * RC);
    return (c - sqrt(disc)) / a;
}

static double rho2(int i, int j)
{
    double du = (i - CU) / AU, dv = (j - CV) / AV;
    return du * du + dv * dv;
}

static void make_rig(pde_rig *rig)
{
    memset(rig, 0, sizeof *rig);
    pde_lens l = {W, H, (pde_real)F, (pde_real)F, (pde_real)CU, (pde_real)CV, {0, 0, 0, 0, 0}};
    rig->camera = l;
    rig->projector = l;
    rig->R[0] = rig->R[4] = rig->R[8] = 1;
    rig->t[0] = 60;
}

/* The synthetic scan: the bed inside the ellipse, the skin outside, with the errors of nz. */
static void make_scan(fw_scan *s, const noise *nz)
{
    assert_int_equal(fw_scan_alloc(s, W, H, false), 0);
    make_rig(&s->rig);
    g_rng = nz->seed * 2654435761ULL + 1;
    double phase = 2.0 * M_PI * uniform();
    size_t valid = 0;
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            size_t k = (size_t)j * W + (size_t)i;
            double r2 = rho2(i, j), z = skin_z(i);
            if (r2 < 1) {
                z += DEPTH * (1 - r2);
            }
            z += nz->offset_mm + nz->white_mm * gauss() +
                 nz->stripe_mm * sin(2.0 * M_PI * i / nz->period_px + phase);
            s->Z[k] = (pde_real)z;
            s->X[k] = (pde_real)((i - CU) / F * z);
            s->Y[k] = (pde_real)((j - CV) / F * z);
            s->sigma[k] = (pde_real)(nz->white_mm > 0 ? nz->white_mm : 0.02);
        }
    }
    /* undecoded runs of 6 pixels down a column, in the band from the margin to about
     * 12 pixels beyond it (where hand motion and the wall's blur cost most) */
    for (int j = 0; j < H; j++) {
        for (int i = 0; i < W; i++) {
            double r = sqrt(rho2(i, j));
            if (r >= 1 && r < 1 + 12.0 / AU && uniform() < nz->missing / 6.0) {
                for (int t = 0; t < 6 && j + t < H; t++) {
                    size_t k = (size_t)(j + t) * W + (size_t)i;
                    s->X[k] = s->Y[k] = s->Z[k] = s->sigma[k] = (pde_real)NAN;
                }
            }
        }
    }
    for (size_t k = 0; k < (size_t)W * H; k++) {
        valid += isfinite(s->Z[k]);
    }
    s->valid = s->lit = valid;
    s->valid_fraction = 1.0; /* everything is lit; the gate counts the image */
}

static void make_meta(hal_capture *cap, double outline[NV][2])
{
    hal_capture_init(cap);
    cap->width = W;
    cap->height = H;
    make_rig(&cap->rig);
    for (int v = 0; v < NV; v++) {
        double a = 2.0 * M_PI * v / NV;
        outline[v][0] = CU + AU * cos(a);
        outline[v][1] = CV + AV * sin(a);
    }
    cap->outline = outline;
    cap->outline_n = NV;
}

typedef struct lid_result {
    int rc;
    char err[256];
    double volume, max_depth;
    double lid_mean, lid_rms;         /* lid - (true skin + offset) over the inside, mm */
} lid_result;

static lid_result measure(const noise *nz, const fw_measure_opts *mo)
{
    fw_scan s;
    hal_capture cap;
    double outline[NV][2];
    make_scan(&s, nz);
    make_meta(&cap, outline);
    fw_measurement m;
    lid_result r;
    memset(&r, 0, sizeof r);
    r.rc = fw_measure(&s, &cap, mo, &m, r.err, sizeof r.err);
    if (r.rc == 0) {
        double sum = 0, ss = 0;
        size_t n = 0;
        for (int j = 0; j < H; j++) {
            for (int i = 0; i < W; i++) {
                size_t k = (size_t)j * W + (size_t)i;
                if (m.mask[k] != 2 /* PDE_WOUND_INSIDE */ || !isfinite(m.lid_Z[k])) continue;
                double d = m.lid_Z[k] - (skin_z(i) + nz->offset_mm);
                sum += d;
                ss += d * d;
                n++;
            }
        }
        r.volume = m.report.m.volume_mm3;
        r.max_depth = m.report.m.max_depth_mm;
        r.lid_mean = n ? sum / (double)n : NAN;
        r.lid_rms = n ? sqrt(ss / (double)n) : NAN;
    }
    fw_measurement_free(&m);
    fw_scan_free(&s);
    return r;
}

static const noise g_clean = {0, 15, 0, 0, 0, 1};

/* The level-3-like errors, three motion seeds (offset and stripe phase differ): the lid's
 * mean error within 0.02 mm of the noise-free scan's (RMS under 0.06 mm), the volume
 * within 2% of the noise-free scan's. */
static void test_lid_on_striped_skin_with_missing_ring_follows_the_skin(void **state)
{
    (void)state;
    fw_measure_opts mo = fw_measure_defaults();
    lid_result ref = measure(&g_clean, &mo);
    if (ref.rc != 0) {
        fail_msg("the noise-free scan was refused: %s", ref.err);
    }
    print_message("noise-free: lid - skin mean %+.4f mm, RMS %.4f mm; volume %.1f mm3\n", ref.lid_mean, ref.lid_rms, ref.volume);
    /* the biharmonic's own error on the cylinder (it does not reproduce a quartic) */
    assert_true(fabs(ref.lid_mean) < 0.04);
    for (uint64_t seed = 1; seed <= 3; seed++) {
        noise nz = {0.15, 15, 0.15, 0.1 * (double)seed - 0.2, 0.35, seed};
        lid_result r = measure(&nz, &mo);
        if (r.rc != 0) {
            fail_msg("seed %d: refused: %s", (int)seed, r.err);
        }
        print_message("seed %d: lid - skin mean %+.3f mm (noise-free %+.3f), RMS %.3f mm; volume "
                      "%.1f mm3, noise-free %.1f (%+.2f%%)\n",
                      (int)seed, r.lid_mean, ref.lid_mean, r.lid_rms, r.volume, ref.volume,
                      100.0 * (r.volume - ref.volume) / ref.volume);
        assert_near(r.lid_mean, ref.lid_mean, 0.02);
        assert_in_range((long)(1000 * r.lid_rms), 0, 60);
        assert_rel(r.volume, ref.volume, 0.02, 1.0);
    }
}

/* The maximum depth under the same errors: within 0.12 mm of the noise-free scan's. The
 * largest single-pixel depth is about 3.5 sigma of the noise deeper (+0.5 mm here); the
 * bed's depth averaged over a few pixels is not. */
static void test_max_depth_under_noise_is_not_the_largest_noise_sample(void **state)
{
    (void)state;
    fw_measure_opts mo = fw_measure_defaults();
    lid_result ref = measure(&g_clean, &mo);
    assert_int_equal(ref.rc, 0);
    print_message("noise-free: max depth %.3f mm (bowl %.1f mm along the axis)\n", ref.max_depth, DEPTH);
    assert_near(ref.max_depth, DEPTH, 0.1);
    for (uint64_t seed = 1; seed <= 3; seed++) {
        noise nz = {0.15, 15, 0.15, 0.1 * (double)seed - 0.2, 0.35, seed};
        lid_result r = measure(&nz, &mo);
        assert_int_equal(r.rc, 0);
        print_message("seed %d: max depth %.3f mm, noise-free %.3f\n", (int)seed, r.max_depth, ref.max_depth);
        assert_near(r.max_depth, ref.max_depth, 0.12);
    }
}

/* Without skin on one side (the limb's edge, or the image's, next to the wound) the
 * annulus is not decoded all round: the fit would be extrapolated, so the ring's own
 * samples are used instead, and the measurement still stands. */
static void test_lid_without_skin_on_one_side_still_measures(void **state)
{
    (void)state;
    fw_measure_opts mo = fw_measure_defaults();
    lid_result ref = measure(&g_clean, &mo);
    assert_int_equal(ref.rc, 0);
    /* a skin side lost beyond 8 pixels past the margin's right end */
    fw_scan s;
    hal_capture cap;
    double outline[NV][2];
    make_scan(&s, &g_clean);
    make_meta(&cap, outline);
    for (int j = 0; j < H; j++) {
        for (int i = (int)(CU + AU) + 8; i < W; i++) {
            size_t k = (size_t)j * W + (size_t)i;
            s.X[k] = s.Y[k] = s.Z[k] = s.sigma[k] = (pde_real)NAN;
        }
    }
    fw_measurement m;
    char err[256];
    int rc = fw_measure(&s, &cap, &mo, &m, err, sizeof err);
    if (rc != 0) {
        fail_msg("refused: %s", err);
    }
    print_message("one side lost: volume %.1f mm3, all round %.1f\n", m.report.m.volume_mm3, ref.volume);
    assert_rel(m.report.m.volume_mm3, ref.volume, 0.02, 1.0);
    fw_measurement_free(&m);
    fw_scan_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lid_on_striped_skin_with_missing_ring_follows_the_skin),
        cmocka_unit_test(test_lid_without_skin_on_one_side_still_measures),
        cmocka_unit_test(test_max_depth_under_noise_is_not_the_largest_noise_sample),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
