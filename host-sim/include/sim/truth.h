/*
 * Ground truth from a scene's geometry, never from rendered frames: every metric of
 * docs/measurements.md, the margin in 3D and in the image, and a clinician-like
 * jittered trace of it.
 *
 * Closed forms where they exist (elliptic bowl or crater in a plane: area pi A B,
 * volume 2 pi A B C / 3 for the bowl; half-ellipsoid bed area by Legendre's formula
 * with Carlson's integrals; perimeter 4 a E(e); on a limb, area pi A B and volume
 * 2 pi A B C / 3 - pi A B C^2 / (4 R) for the bowl). Elsewhere the metrics are
 * integrated in the wound's polar coordinates (rho, phi), rho = r / r_m(phi):
 * composite 8-point Gauss-Legendre in rho, with the substitution
 * rho = 1 - (1 - w)^2 that removes the square-root singularity of the walls, and the
 * trapezoid rule in phi (spectrally accurate for the periodic integrands). The
 * volume uses the exact normal-offset volume element (1 - 2 H h + K h^2) dh dA, so
 * it is the volume between lid and bed, not depth x area.
 *
 * Resolution n (default SIM_TRUTH_RES_DEFAULT): 256 n angles, 8 n panels of 8 nodes
 * per radial piece, 1024 n margin samples, 256 n points for the length search.
 * Doubling n halves every step. The stated error of each metric (sim_truth.err) is
 * the bound that tests/sim/test_truth.c checks: halving the step changes no metric
 * by more than it, for every built-in scene.
 */
#ifndef WOUNDSIM_TRUTH_H
#define WOUNDSIM_TRUTH_H

#include <stdbool.h>
#include <stddef.h>

#include "pdecore/wound.h"
#include "sim/scene.h"

#define SIM_TRUTH_RES_DEFAULT 4

/* The metrics of docs/measurements.md that come from geometry (mm, mm^2, mm^3): pdecore's
 * metrics struct (pdecore/wound.h), of which the truth fills the SIM_NMETRICS figures a
 * surface defines (the ruler figures derive from them). */
typedef pde_metrics sim_metrics;

#define SIM_NMETRICS PDE_METRIC_GEOMETRIC
/* Metric i of m (the key table's order) and its key (pde_metric_keys). */
double *sim_metric_ptr(sim_metrics *m, int i);
double sim_metric_get(const sim_metrics *m, int i);
const char *sim_metric_key(int i);

/* bits of sim_truth.closed */
#define SIM_CLOSED_AREA (1u << 0)
#define SIM_CLOSED_PROJECTED (1u << 1)
#define SIM_CLOSED_BED (1u << 2)
#define SIM_CLOSED_VOLUME (1u << 3)
#define SIM_CLOSED_RAISED (1u << 4)
#define SIM_CLOSED_MAXDEPTH (1u << 5)
#define SIM_CLOSED_MEANDEPTH (1u << 6)
#define SIM_CLOSED_PERIMETER (1u << 7)
#define SIM_CLOSED_LENGTH (1u << 8)
#define SIM_CLOSED_WIDTH (1u << 9)

/* flags of sim_truth_compute */
#define SIM_TRUTH_NUMERIC 1u   /* integrate even where a closed form exists */

typedef struct sim_truth {
    sim_metrics m;           /* the values */
    sim_metrics err;         /* stated numerical error of each (absolute, same units) */
    unsigned closed;         /* SIM_CLOSED_* of the values taken from closed forms */
    int resolution;
    /* the margin's least-squares plane (skin frame) and the length's end points */
    double plane_point[3], plane_normal[3];
    double length_end[2][3];
    double deepest[3];       /* skin-frame point of the bed at max depth */
} sim_truth;

/* Computes the truth of a prepared scene. A scene without a wound gives zeros.
 * Returns 0, or -1 (scene not prepared, resolution < 1 or > 64). */
int sim_truth_compute(const sim_scene *sc, int resolution, unsigned flags, sim_truth *out);

/* The closed forms that exist for this scene; returns the SIM_CLOSED_* mask of the
 * fields written (0 when none). */
unsigned sim_truth_closed_form(const sim_scene *sc, sim_metrics *m);

/* Complete elliptic integral of the second kind E(k) = int_0^{pi/2} sqrt(1 - k^2 sin^2)
 * and the surface area of an ellipsoid with semi-axes a, b, c (Carlson's R_F, R_D). */
double sim_ellip_e(double k);
double sim_ellipsoid_area(double a, double b, double c);

/* The margin at polar angle phi: skin-frame point and its derivative d/dphi. */
void sim_margin_point(const sim_scene *sc, double phi, double X[3], double dX[3]);

/* The margin projected into the camera image at the scene's pose: n points (phi
 * evenly spaced) into px[n][2]. Points behind the camera come out NaN. */
void sim_margin_px(const sim_scene *sc, int n, double (*px)[2]);

/* A clinician-like trace of the margin: each point displaced within the skin along
 * the margin's outward normal by a smooth random offset (Fourier harmonics 1..12,
 * amplitudes falling as 1/k, plus a small uncorrelated hand jitter of 0.2 sigma),
 * scaled so that the RMS displacement is sigma_mm; projected into the image.
 * sigma_mm = 0 gives the true margin. */
void sim_outline_px(const sim_scene *sc, double sigma_mm, uint64_t seed, int n, double (*px)[2]);

/* The wound centre (skin-frame origin) and the body axis (+t, towards the head) in
 * the image: aim[2], axis[2] (unit). Returns -1 when the centre is behind the camera. */
int sim_aim_px(const sim_scene *sc, double aim[2], double axis[2]);

#endif
