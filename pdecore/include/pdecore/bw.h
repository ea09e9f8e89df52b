/*
 * Bloor-Wilson PDE surfaces: patches X(u, v) in R^3, u in [0, 1], v in [0, 2*pi)
 * periodic, solving (d^2/du^2 + a^2 d^2/dv^2)^2 X = 0 (the wound paper, sections 3-4,
 * with the corrections in docs/design.md, "Notes on the mathematics"); their evaluation,
 * tessellation, area, enclosed volume and centroid; and the solid mapping of a wound
 * (a 3D biharmonic map of the parameter solid) with its mass.
 *
 * Units: whatever the caller's curves are in (mm on the device); areas in units^2,
 * volumes in units^3, mass in rho's units times units^3.
 *
 * -------------------------------------------------------------------------------
 * The solution and its coefficients (public, stable: the record format stores them)
 *
 *   X(u, v) = sum_{n=0..N} sum_{i=1..4} phi_{n,i}(u) (a_ni cos nv + b_ni sin nv)
 *           + R(u, v)
 *
 * a_ni, b_ni are 3-vectors. pde_bw_patch.coef[n][r][c] holds them: coordinate c
 * (0 = x, 1 = y, 2 = z), row r = 0..3 for a_n1..a_n4 and r = 4..7 for b_n1..b_n4.
 * For n = 0 the rows 4..7 are zero.
 *
 * The basis functions of mode n depend on alpha = a*n only:
 *  - alpha >= PDE_BW_SMALL_AN (2): the scaled exponentials
 *        phi_1 = e^{alpha (u-1)}, phi_2 = u e^{alpha (u-1)}, phi_3 = e^{-alpha u},
 *        phi_4 = u e^{-alpha u},
 *    every value in [0, 1]. The wound paper's a_n1, a_n2 (of e^{anu}, u e^{anu}) are
 *    ours times e^{-an}; a_n3, a_n4 are the same.
 *  - alpha < PDE_BW_SMALL_AN, including mode 0 (alpha = 0): with y = u - 1/2,
 *        phi_1 = cosh(alpha y),            phi_2 = sinh(alpha y) / alpha,
 *        phi_3 = y sinh(alpha y) / alpha,
 *        phi_4 = 3 (y cosh(alpha y) - sinh(alpha y) / alpha) / alpha^2,
 *    the same solution space, evaluated by power series, tending to 1, y, y^2, y^3
 *    as alpha -> 0 (so mode 0 is the cubic a_01 + a_02 y + a_03 y^2 + a_04 y^3 in
 *    y = u - 1/2). The e^{+-alpha u} basis degenerates to (1, u, 1, u) there.
 * pde_bw_basis() evaluates these functions and their u-derivatives.
 *
 * The remainder R(u, v) = sum_i phi_{N+1,i}(u) r_i(v) uses the basis of rate
 * w = a (N + 1) (the next mode's, scaled the same way). The r_i are solved at each
 * sample v_j from what modes 0..N miss of the condition curves, and between samples
 * they are the trigonometric interpolant of those values, so the conditions hold
 * exactly at every sample and X, X_v, X_vv exist everywhere. Its coefficients live in
 * caller memory (pde_bw_patch.rem): for m = N+1 .. floor(M/2), index q = m - N - 1,
 *   rem[q*24 + i*6 + c]     cosine coefficient of r_{i+1}(v) for mode m, coordinate c
 *   rem[q*24 + i*6 + 3 + c] sine coefficient (zero for the Nyquist mode m = M/2).
 * R does not solve the PDE (all its modes decay at the rate w); switch it off with
 * PDE_BW_NO_REMAINDER to get a true solution through the Fourier truncation of the
 * curves.
 *
 * Condition sets (pde_bw_plan.conditions):
 *  - PDE_BW_POSITIONAL: X(0,v) = P_0, X(s,v) = P_1, X(t,v) = P_2, X(1,v) = P_3,
 *    0 < s < t < 1 (the wound paper's equation 7);
 *  - PDE_BW_TANGENT: X(0,v) = P_0, X_u(0,v) = P_1, X(1,v) = P_2, X_u(1,v) = P_3
 *    (the classic blend conditions; the paper's printed matrices M_0, M_n).
 * Curves: M samples, sample j at v_j = 2*pi*j/M, 2N+1 <= M <= PDE_BW_MAX_M, the same M
 * for every curve of a patch; a curve may be a single point (count 1: a collapsed
 * curve such as the deepest point of a wound). Every curve of a patch must be
 * parameterised the same way round (docs/design.md). A curve's mode-m coefficients are its
 * direct DFT, P(v_j) = c_0 + sum_m (c_m cos m v_j + d_m sin m v_j) with
 * c_m = (2/M) sum_j P_j cos m v_j, d_m = (2/M) sum_j P_j sin m v_j (1/M and no sine for
 * m = 0 and the Nyquist mode m = M/2); mode m of the surface is plan->inv[m] times the
 * four curves' c_m (and d_m): see pde_bw_cardinal.
 *
 * Conditioning: each mode's 4x4 system is built from the basis values at the
 * condition points, its rows equilibrated (scaled to a largest entry of 1), and
 * inverted once per plan; pde_bw_plan.cond[n] is its 1-norm condition number.
 * Measured (docs/pdecore-bw.md): s,t = 1/3,2/3: 79 at a*n = 0.1, 81 at 1, 18 at 5,
 * 12.7 at 10, 12 at 30; s,t = 0.2,0.4: 172, 182, 103, 171, 8.1e3; tangent set: 12, 14,
 * 25, 44, 124 (the e^{+-anu} basis alone: 1.9e5 at a*n = 0.1 for 1/3,2/3). Interior
 * curves force high modes through u = s and u = t, where they would otherwise decay:
 * keep a*N <= ~10 when the interior curves come from measurements.
 *
 * Errors: every function returns 0 or a negative PDE_E* code: PDE_EINVAL (an argument
 * out of its documented range, NULL, s >= t, N outside 1..16, too few or too many
 * samples), PDE_EDOM (NaN or Inf in the input), PDE_ENOSPC (a workspace or output
 * buffer too small), PDE_ESINGULAR (a mode's system too ill-conditioned), PDE_EDEGEN
 * (a degenerate patch: zero area; or no normal at a point), PDE_ECONV (the 3D solver
 * did not converge). On an error the outputs are untouched unless stated.
 *
 * Stack bound: 6400 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_BW_H
#define PDECORE_BW_H

#include "pdecore/pde.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PDE_BW_MAX_N 16          /* most Fourier modes (N >= 1) */
#define PDE_BW_MAX_M 1024        /* most samples per curve */
#define PDE_BW_SMALL_AN PDE_R(2) /* below this a*n the cosh/sinh basis is used */
#define PDE_BW_MAX_QUAD 64       /* most Gauss-Legendre points in u */

/* condition sets */
enum pde_bw_conditions {
    PDE_BW_POSITIONAL = 0, /* X at u = 0, s, t, 1 */
    PDE_BW_TANGENT = 1     /* X and X_u at u = 0 and u = 1 */
};

/* flags of pde_bw_solve */
#define PDE_BW_NO_REMAINDER 1u

/* patch flags (pde_bw_patch.flags, set by the library) */
#define PDE_BW_COLLAPSED_U0 1u /* the curve at u = 0 is a point */
#define PDE_BW_COLLAPSED_U1 2u /* the curve at u = 1 is a point */

/* ---- plans: the per-(a, n, s, t) inverses, computed once --------------------------- */

/* A plan: the equilibrated inverse of every mode's 4x4 system, for modes 0..N and the
 * remainder's rate a(N+1). Caller memory; filled by pde_bw_plan_init, read-only after,
 * reusable by any number of solves (and threads). */
typedef struct pde_bw_plan {
    pde_real a;                /* smoothing parameter, > 0 */
    int N;                     /* modes 1..N, 1 <= N <= PDE_BW_MAX_N */
    int conditions;            /* PDE_BW_POSITIONAL or PDE_BW_TANGENT */
    pde_real s, t;             /* interior positions (positional set), else 0 and 1 */
    /* inv[n] (row-major 4x4) maps the four condition values of mode n (rows in the
     * order of the condition set) to its four coefficients: c = inv[n] * rhs. The row
     * scaling of the equilibration is folded in. n = N+1 is the remainder's. */
    pde_real inv[PDE_BW_MAX_N + 2][16];
    /* 1-norm condition number of each mode's row-equilibrated system */
    pde_real cond[PDE_BW_MAX_N + 2];
    pde_real cond_max;         /* the largest of cond[0..N+1] */
} pde_bw_plan;

/* Fills a plan. s and t are read for PDE_BW_POSITIONAL only (0 < s < t < 1).
 * Returns 0; PDE_EINVAL (NULL, N outside 1..16, a <= 0 or a*(N+1) > 1000, s, t out of
 * order, unknown conditions); PDE_EDOM (a, s or t not finite); PDE_ESINGULAR (a mode's
 * condition number above 0.01/eps: 8e4 in float, 4.5e13 in double). */
int pde_bw_plan_init(pde_bw_plan *plan, pde_real a, int N, int conditions, pde_real s,
                     pde_real t);

/* The cardinal functions of mode n (0 <= n <= N+1) of a plan at u: g[k] is the deriv-th
 * (0..4) u-derivative of the mode-n profile whose condition k has a unit coefficient
 * and the other three zero, g[k] = sum_i phi_{n,i}^(deriv)(u) plan->inv[n][4i + k].
 * So the cosine part of mode n of a solved surface is sum_k g[k] c_n(curve k) (the sine
 * part likewise with d_n): linear in the curves' coefficients, which is what a
 * least-squares fit of condition curves to measured points needs. g[k](u_j) = delta_jk
 * at the condition points. Returns 0, PDE_EINVAL (bad plan, n or deriv out of range,
 * NULL, u outside [0, 1]) or PDE_EDOM (u not finite). */
int pde_bw_cardinal(const pde_bw_plan *plan, int n, pde_real u, int deriv, pde_real g[4]);

/* The 1-norm condition number of the row-equilibrated 4x4 system at rate
 * alpha = a*n (0 <= alpha <= 1000; 0 is mode 0) for a condition set, as
 * pde_bw_plan_init computes it for each mode. Returns 0; PDE_EINVAL, PDE_EDOM as
 * pde_bw_plan_init; PDE_ESINGULAR (*cond = +inf) when the system is singular. */
int pde_bw_condition(pde_real alpha, int conditions, pde_real s, pde_real t,
                     pde_real *cond);

/* ---- patches ----------------------------------------------------------------------- */

/* A solved (or given) patch. Caller memory; the remainder coefficients it points to
 * are also the caller's and must outlive it. Read-only after solve: any number of
 * evaluations may share it. */
typedef struct pde_bw_patch {
    pde_real a;                /* smoothing parameter */
    int N;                     /* modes 1..N */
    int M;                     /* samples per curve (0 when built from coefficients) */
    int rem_modes;             /* remainder modes N+1..N+rem_modes; 0 when off */
    unsigned flags;            /* PDE_BW_COLLAPSED_* */
    pde_real coef[PDE_BW_MAX_N + 1][8][3]; /* see "The solution" above */
    const pde_real *rem;       /* remainder coefficients (24 * rem_modes) or NULL */
    pde_real end[2][3];        /* the point of a collapsed curve at u = 0 / u = 1 */
    pde_real scale;            /* size of the data (bounding-box diagonal), > 0 */
    pde_real cond;             /* the plan's cond_max (0 when built from coefficients) */
} pde_bw_patch;

/* One condition curve: count samples of (x, y, z), sample j at v_j = 2*pi*j/count,
 * stored xyz[3j], xyz[3j+1], xyz[3j+2]; count = 1 for a point. A curve whose samples
 * are all identical is also treated as a point. */
typedef struct pde_bw_curve {
    const pde_real *xyz;
    int count;
} pde_bw_curve;

/* Bytes of workspace pde_bw_solve needs for M samples per curve (two twiddle tables
 * of M reals); 0 when M is out of range (1..PDE_BW_MAX_M). */
size_t pde_bw_solve_workspace_size(int M);

/* Bytes of remainder storage a patch with N modes from M samples needs:
 * 24 * (floor(M/2) - N) reals; 0 when that is not positive or the sizes are invalid. */
size_t pde_bw_remainder_size(int M, int N);

/* Solves a patch through four condition curves (in the order of plan->conditions).
 * The DFT of every curve is direct (exact for sampled trigonometric polynomials); mode
 * n <= N's coefficients are plan->inv[n] times the curves' mode-n coefficients, and
 * modes above N go to the remainder unless flags has PDE_BW_NO_REMAINDER. rem, of
 * rem_bytes >= pde_bw_remainder_size(M, N), receives the remainder (may be NULL when
 * the remainder is off or M < 2N+2, where there is nothing above N).
 * Returns 0; PDE_EINVAL (NULL, counts not all M or 1, M outside 2N+1..1024, unknown
 * flags, bad plan); PDE_EDOM (a sample not finite); PDE_ENOSPC
 * (work or rem too small); PDE_EDEGEN (the patch has zero area: all data at one point,
 * or on a line; four point curves). On PDE_EDEGEN the patch is cleared (N = 0, so using
 * it fails with PDE_EINVAL) and rem may have been written; on the other errors neither
 * is touched. */
int pde_bw_solve(const pde_bw_plan *plan, const pde_bw_curve curves[4], unsigned flags,
                 pde_real *rem, size_t rem_bytes, void *work, size_t work_bytes,
                 pde_bw_patch *patch);

/* Builds a patch from given coefficients (the layout above: (N+1)*8*3 reals, mode by
 * mode), without remainder: what a decoder of stored coefficients calls. Collapsed ends
 * are detected from the coefficients (every mode n >= 1 vanishing there to 1e3*eps of
 * the size). Returns 0, PDE_EINVAL (NULL, N or a out of range), PDE_EDOM (not finite),
 * PDE_EDEGEN (every coefficient of modes >= 1 and the non-constant cubic terms zero). */
int pde_bw_patch_from_coef(pde_bw_patch *patch, pde_real a, int N, const pde_real *coef);

/* The four basis functions of mode n (n = 0 the cubic; the remainder's rate is mode
 * N+1) and their deriv-th u-derivative (0..4) at u, for smoothing a: phi[i] for
 * i = 0..3 (phi_1..phi_4 above). Returns 0, PDE_EINVAL (n < 0, n > PDE_BW_MAX_N + 1,
 * deriv outside 0..4, a <= 0, NULL) or PDE_EDOM (not finite). */
int pde_bw_basis(pde_real a, int n, pde_real u, int deriv, pde_real phi[4]);

/* The same for every derivative 0..dmax (0..4) at once, phi[d][i] the d-th
 * u-derivative of basis function i: one evaluation of the exponentials or the series
 * instead of dmax + 1 (what tabulations of a patch's mode profiles use). Returns as
 * pde_bw_basis. */
int pde_bw_basis_derivs(pde_real a, int n, pde_real u, int dmax, pde_real phi[][4]);

/* ---- evaluation -------------------------------------------------------------------- */

/* A point of a patch with its first and second derivatives and the unit normal
 * (X_u x X_v normalised; at a collapsed curve, where X_v = 0, its limit from inside
 * the patch, -+(X_u x X_uv) normalised). */
typedef struct pde_bw_point {
    pde_real X[3], Xu[3], Xv[3], Xuu[3], Xuv[3], Xvv[3];
    pde_real normal[3];
} pde_bw_point;

/* Evaluates the patch at (u, v), 0 <= u <= 1, any finite v (periodic). Returns 0,
 * PDE_EINVAL (NULL, u out of range), PDE_EDOM (not finite), or PDE_EDEGEN when the
 * normal is undefined there (every field but normal is then valid, normal = 0). */
int pde_bw_eval(const pde_bw_patch *patch, pde_real u, pde_real v, pde_bw_point *out);

/* The same at v = 2*pi*j/nv exactly (angles reduced in integers: no rounding of v);
 * what the tessellation and the quadratures use. j any int, nv >= 1. */
int pde_bw_eval_grid(const pde_bw_patch *patch, pde_real u, int j, int nv,
                     pde_bw_point *out);

/* The positions X(u, v_j) of a ring of nv points at v_j = 2*pi*j/nv (j = 0..nv-1, the
 * angles of pde_bw_eval_grid) into xyz[j * stride + 0..2] (stride >= 3 reals): the
 * u-dependent part is evaluated once, so a ring costs about one point's basis and nv
 * trigonometric sums (what the solid map's faces use). Returns 0, PDE_EINVAL (NULL, bad
 * patch, nv < 1, stride < 3, u out of range) or PDE_EDOM (u not finite). */
int pde_bw_eval_ring(const pde_bw_patch *patch, pde_real u, int nv, pde_real *xyz,
                     int stride);

/* Any derivative d^ku/du^ku d^kv/dv^kv X (0 <= ku, kv <= 4) at (u, v): for checks of
 * the PDE (X_uuuu + 2 a^2 X_uuvv + a^4 X_vvvv = 0 without remainder). Returns 0,
 * PDE_EINVAL or PDE_EDOM. */
int pde_bw_eval_deriv(const pde_bw_patch *patch, pde_real u, pde_real v, int ku, int kv,
                      pde_real out[3]);

/* ---- tessellation ------------------------------------------------------------------ */

/* Vertex and triangle counts of an nu x nv tessellation (nu >= 2 rows at
 * u_i = i/(nu-1), nv >= 3 columns at v_j = 2*pi*j/nv; the seam v = 2*pi is welded to
 * v = 0, and a collapsed end row is one vertex). Returns 0 or PDE_EINVAL. */
int pde_bw_mesh_size(const pde_bw_patch *patch, int nu, int nv, int *nvert, int *ntri);

/* Tessellates into caller buffers: xyz (3 per vertex), normals (3 per vertex, may be
 * NULL), tri (3 vertex indices per triangle, counter-clockwise seen from the side
 * X_u x X_v points to). Vertices row by row from u = 0; a collapsed row's vertex is the
 * curve's point, its normal the mean of the limit normals. vert_cap and tri_cap are the
 * buffers' capacities in vertices and triangles. Returns 0, PDE_EINVAL, PDE_ENOSPC
 * (nothing written). A normal that is undefined (a degenerate point) is written as 0. */
int pde_bw_tessellate(const pde_bw_patch *patch, int nu, int nv, pde_real *xyz,
                      pde_real *normals, int vert_cap, int32_t *tri, int tri_cap,
                      int *nvert, int *ntri);

/* ---- properties -------------------------------------------------------------------- */

/* Surface area of one patch: Gauss-Legendre with nq points in u (1..64) times the
 * trapezoid rule with nvq points in v (spectrally accurate for the periodic
 * integrand); nq = 0 or nvq = 0 choose 32 and max(64, 4*(highest mode)). Returns 0,
 * PDE_EINVAL, PDE_EDEGEN (zero area). */
int pde_bw_area(const pde_bw_patch *patch, int nq, int nvq, pde_real *area);

/* Properties of a set of patches (count 1..64) forming a closed surface, each with
 * its orientation orient[i] = +1 when X_u x X_v points out of the enclosed solid,
 * -1 when in (NULL: all +1). */
typedef struct pde_bw_props {
    pde_real area;             /* total surface area */
    /* enclosed volume, (1/3) oint (X - c) . n dA (divergence theorem, c = patch 0's
     * mode-0 value at u = 1/2); positive when the orientations are right */
    pde_real volume;
    pde_real centroid[3];      /* of the enclosed solid (oint (x-c)_k^2/2 n_k dA / V) */
    pde_real area_centroid[3]; /* of the surface (area-weighted) */
    /* |oint n dA| / area: 0 for a closed, consistently oriented surface (to the
     * quadrature's accuracy); volume and centroid mean nothing when it is not small */
    pde_real closure;
} pde_bw_props;

/* Computes pde_bw_props with the quadrature of pde_bw_area (nq, nvq as there, per
 * patch). When |volume| is below 1000 eps area^(3/2) (an open surface, or a wrong
 * orientation cancelling) the centroid is undefined and set to the area centroid.
 * Returns 0, PDE_EINVAL (NULL, count out of range, orient not +-1, bad nq or nvq),
 * PDE_EDOM (non-finite result), PDE_EDEGEN (zero total area; nothing written). */
int pde_bw_properties(const pde_bw_patch *const *patches, const int *orient, int count,
                      int nq, int nvq, pde_bw_props *out);

/* ---- the solid mapping and mass (wound paper section 4.2) ------------------------- */

/*
 * The parameter solid is u in [0, 1] (margin to centre), v in [0, 2*pi) periodic,
 * w in [0, 1] (lid to bed), on a grid of nu+1 x nv x nw+1 nodes: node (i, j, k) at
 * u = i/nu, v = 2*pi*j/nv, w = k/nw, index (k*nv + j)*(nu+1) + i ("idx" below).
 * The map X(u, v, w) solves the 3D biharmonic equation (d_uu + d_vv + d_ww)^2 X = 0
 * with Navier conditions: X given on the faces (and periodic in v) and the Laplacian
 * given on the faces; the equation splits into two Poisson problems, Delta Y = 0
 * (Y = the face Laplacian) and Delta X = Y (X = the face positions), each solved by
 * multigrid (second-order 7-point stencil, red-black Gauss-Seidel V(2,2) cycles, full
 * weighting, trilinear prolongation), work linear in the number of nodes.
 * For a wound: face w = 0 is the lid, w = 1 the bed, u = 0 the margin (collapsed in w:
 * lid and bed meet there), u = 1 the centre (collapsed in v: the segment from the lid's
 * centre to the bed's deepest point, linear in w). With zero face Laplacians (what
 * pde_bw_solid_map uses) Y = 0 and X is the harmonic map.
 */

/* Grid sizes: nu, nw >= 2 and nv >= 4, all even (the mass rule works on 2x2x2 blocks);
 * multigrid coarsens while all three halve to nu, nw >= 2 and nv >= 4, so powers of two
 * (nv about 2*pi*nu, e.g. nv = 4*nu or 8*nu, keeps the cells near-isotropic) work best.
 * At most PDE_BW_SOLID_MAX_NODES nodes. */
#define PDE_BW_SOLID_MAX_NODES (1L << 24)

/* Statistics of a 3D solve. */
typedef struct pde_bw_solid_info {
    int cycles;                /* V-cycles, summed over the Poisson solves */
    int levels;                /* multigrid levels */
    pde_real rate;             /* worst mean reduction of the residual per cycle, over the
                                * cycles above round-off (16 eps of the terms;
                                * solves that start within 100x of it do not count) */
    pde_real change;           /* last relative residual (see tol) */
} pde_bw_solid_info;

/* Bytes of workspace for pde_bw_solid_solve / pde_bw_solid_map at these sizes; 0 when
 * the sizes are invalid. */
size_t pde_bw_solid_workspace_size(int nu, int nv, int nw);

/* Solves one scalar field of the biharmonic problem in place. x (nodes, idx layout)
 * holds the face values on entry (u = 0, u = 1, w = 0, w = 1 nodes; interior values are
 * ignored) and the solution on return. lap holds the Laplacian on the face nodes
 * (interior ignored), or NULL for zero. tol: the V-cycles stop when the residual's
 * max-norm is below tol times the size of the operator's terms (max|f| + max|x| *
 * 2(1/hu^2 + 1/hv^2 + 1/hw^2)), or when it stops falling (by 2x a cycle) within 256 eps
 * of that size, at round-off (0: 1e-13 double, 1e-7 float: to round-off). info may be
 * NULL.
 * Returns 0; PDE_EINVAL (sizes, NULL, tol < 0); PDE_ENOSPC; PDE_EDOM (non-finite face
 * data); PDE_ECONV (no convergence in 60 cycles per Poisson solve; x holds the last
 * iterate). */
int pde_bw_solid_solve(int nu, int nv, int nw, pde_real *x, const pde_real *lap,
                       pde_real tol, void *work, size_t work_bytes,
                       pde_bw_solid_info *info);

/* A chain of patches covering u in [0, 1]: patch p covers u in [p/count, (p+1)/count]
 * with its own u running 0..1, so patch p's u = 1 curve must be patch p+1's u = 0
 * curve (the wound paper's two-patch interior, Fig. 6). count 1..8. */
typedef struct pde_bw_chain {
    const pde_bw_patch *const *patches;
    int count;
} pde_bw_chain;

/* The solid map of a wound: samples the lid (w = 0) and the bed (w = 1) chains on the
 * grid's faces, sets the u = 0 face to (1-w) lid(0,v) + w bed(0,v) and the u = 1 face to
 * (1-w) lid(1) + w bed(1), and solves the three coordinates (zero face Laplacians).
 * xyz receives 3 reals per node (xyz[3*idx + c]). Returns the codes of
 * pde_bw_solid_solve, and PDE_EINVAL for a bad chain. */
int pde_bw_solid_map(const pde_bw_chain *lid, const pde_bw_chain *bed, int nu, int nv,
                     int nw, pde_real *xyz, void *work, size_t work_bytes,
                     pde_bw_solid_info *info);

/* Mass rho * triple integral of det J over the parameter solid, J = [X_u X_v X_w], for
 * a map on the grid (xyz as from pde_bw_solid_map): on each 2x2x2 block of cells the
 * map is the triquadratic interpolant of its 27 nodes and det J (a polynomial of
 * degree 5 in each variable) is integrated exactly by 3x3x3 Gauss points. So the
 * result is rho times the volume enclosed by the piecewise-biquadratic image of the
 * faces, whatever the interior nodes (collapsed faces contribute nothing).
 * *mass = rho * |sum|; *signed_volume (may be NULL) the signed sum; *fold (may be
 * NULL) the sum of |block volumes| / |sum| - 1 (0 for a map without folds).
 * Returns 0, PDE_EINVAL (sizes, NULL, rho < 0), PDE_EDOM (non-finite), PDE_EDEGEN
 * (zero volume). */
int pde_bw_solid_mass(const pde_real *xyz, int nu, int nv, int nw, pde_real rho,
                      pde_real *mass, pde_real *signed_volume, pde_real *fold);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_BW_H */
