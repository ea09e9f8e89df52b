/*
 * pdecore/mesh: Delaunay triangulation of scattered 2D points and the discrete
 * Laplace and biharmonic operators on triangle meshes (the 3D data paper, section 2.2
 * and its terrain example: scattered (x, y, z) triangulated in (x, y), z smoothed with
 * the biharmonic operator). docs/pdecore-mesh.md has examples and measured figures.
 *
 * Everything works on caller buffers. The Delaunay triangulation uses the output
 * arrays `tri` and `adj` as its working triangle store, so they must have
 * pde_mesh_delaunay_capacity(n) slots even though fewer triangles come out.
 *
 * Robustness. Coordinates are first rounded to a dyadic grid (see "Snapping" below)
 * and every orientation and in-circle decision is then made exactly in integer
 * arithmetic (64-bit, and 128-bit products assembled from 32-bit pieces where the
 * compiler has no __int128, as on Cortex-M and RV32). No floating-point rounding can make a decision wrong, in the double and
 * in the float build alike: duplicate, collinear and cocircular points are handled by
 * the exact signs, the triangulation is a true Delaunay triangulation of the snapped
 * points (no point strictly inside any triangle's circumcircle; among cocircular
 * points one valid choice is made, deterministically).
 *
 * Snapping. Let span be the larger side of the points' bounding box and amax the
 * largest |coordinate|. The snap exponent e is the largest integer with
 * span * 2^e <= 2^30 and amax * 2^e < 2^62. Each coordinate c becomes the integer
 * round(c * 2^e) - o (round half away from zero), o = round(cmin * 2^e) per axis, so
 * snapped coordinates lie in [0, 2^30 + 1]. When the first condition decides e (always,
 * unless amax / span > 2^32), the grid step 2^-e is at most span * 2^-29; otherwise it
 * is below amax * 2^-61, finer than pde_real's own resolution there. Points that land on the same grid node are duplicates (see vmap). Inputs that are
 * already multiples of 2^-e (for example integers, or k / 2^m, whenever the box allows
 * it) are used exactly, with no rounding at all. The info struct returns e and o, so
 * that a caller can reproduce the snapped coordinates.
 *
 * Stack bound: 1280 bytes for any function declared here, on Cortex-M0+ and M4F: its
 * worst call chain with a margin (`make size` lists each chain; make test checks the
 * bound, scripts/stack.py).
 */
#ifndef PDECORE_MESH_H
#define PDECORE_MESH_H

#include "pdecore/pde.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- exact predicates on integer coordinates -------------------------------------- */

/* Sign of the orientation of (a, b, c): +1 when c lies to the left of the directed line
 * a -> b (a, b, c counter-clockwise), -1 to the right, 0 when collinear. Exact.
 * Coordinates are {x, y}; any two x (and any two y) may differ by at most 2^30 + 1
 * (for example, all coordinates within [0, 2^30]); outside that range the result is
 * undefined. */
int pde_mesh_orient(const int32_t a[2], const int32_t b[2], const int32_t c[2]);

/* Sign of the in-circle determinant: +1 when d lies strictly inside the circle through
 * a, b, c taken counter-clockwise, -1 strictly outside, 0 on the circle (or when a, b,
 * c are collinear and d on their line). For clockwise a, b, c the sign flips. Exact,
 * same coordinate range as pde_mesh_orient. */
int pde_mesh_incircle(const int32_t a[2], const int32_t b[2], const int32_t c[2],
                      const int32_t d[2]);

/* ---- Delaunay triangulation ------------------------------------------------------- */

/* The largest point count pde_mesh_delaunay takes (2^26). */
#define PDE_MESH_MAX_POINTS (1 << 26)

/* What pde_mesh_delaunay reports. On success every field is set; on PDE_EDEGEN only
 * dim, nverts (0, 1 or 2: see dim) and the snap fields; on other errors nothing. */
typedef struct pde_mesh_delaunay_info {
    /* triangles written to tri/adj: 2 * nverts - nhull - 2 */
    int ntri;
    /* edges (= vertices) on the convex hull, points lying on a hull edge included */
    int nhull;
    /* distinct points after snapping = vertices used by the triangles */
    int nverts;
    /* dimension of the snapped points' affine hull: 0 all coincide, 1 all collinear
     * (both refused with PDE_EDEGEN), 2 triangulated */
    int dim;
    /* the snap (see the top of this header): snapped x = round(x * 2^snap_exp) - snap_ox */
    int snap_exp;
    int64_t snap_ox;
    int64_t snap_oy;
} pde_mesh_delaunay_info;

/* Bytes of workspace pde_mesh_delaunay needs for n points: about 32 n + 2 KiB
 * (docs/pdecore-mesh.md gives the formula). 0 when n is outside [1, PDE_MESH_MAX_POINTS]
 * or the size does not fit a size_t. */
size_t pde_mesh_delaunay_workspace_size(int n);

/* The largest point count whose workspace fits in `bytes` (0 when not even 1 point
 * fits); pde_mesh_delaunay_workspace_size(result) <= bytes. */
int pde_mesh_delaunay_max_points(size_t bytes);

/* Triangle slots tri and adj must have for n points (3 int32_t per slot):
 * max(2 n - 2, 4); the triangulation itself has at most 2 n - 5 triangles. 0 when n is
 * outside [1, PDE_MESH_MAX_POINTS]. */
int pde_mesh_delaunay_capacity(int n);

/* Delaunay triangulation of the n points (x[i * stride], y[i * stride]), i < n.
 *
 *  x, y     coordinates (any unit), read only; stride >= 1 in elements, so separate
 *           arrays (stride 1) and interleaved {x, y, z} records (x = p, y = p + 1,
 *           stride 3) both work. Every coordinate must be finite.
 *  tri      out: triangle t has vertices tri[3t], tri[3t+1], tri[3t+2], indices into
 *           the input points, counter-clockwise (positive orientation, exact, on the
 *           snapped coordinates). Edge k of triangle t runs from tri[3t+k] to
 *           tri[3t+(k+1)%3].
 *  adj      out: adj[3t+k] = 3u+j when edge j of triangle u is edge k of t (traversed
 *           the other way), or -1 when edge k of t lies on the convex hull.
 *  cap      slots in tri and adj (each holds 3 * cap int32_t); at least
 *           pde_mesh_delaunay_capacity(n). All cap slots are used as working storage;
 *           slots from info->ntri on hold no meaning afterwards.
 *  vmap     optional out (NULL to skip), n entries: vmap[i] = i when point i is a
 *           vertex of the triangulation, otherwise the index of the point it coincides
 *           with after snapping that was kept as the vertex there (vmap[vmap[i]] ==
 *           vmap[i]; which of the coinciding points is kept follows the insertion order).
 *  work       workspace of work_bytes >= pde_mesh_delaunay_workspace_size(n) bytes,
 *           aligned to PDE_ALIGN; its contents afterwards are unspecified.
 *  info     optional out (NULL to skip).
 *
 * Method: a biased randomized insertion order (rounds of geometrically growing size,
 * each sorted along a Hilbert curve, by a linear-time radix sort; a fixed seed, so the
 * output is deterministic), vertices renumbered internally in that order for memory
 * locality, each point located by a visibility walk from the last new triangle (about
 * 3.3 steps on average) and inserted by Bowyer-Watson cavity retriangulation (about 4
 * triangles per cavity) with ghost triangles for the hull. Measured about 0.3-0.5 us
 * per point for 1e3-1e6 uniform random points on one host core (docs/pdecore-mesh.md).
 * Total memory: this workspace plus 24 (2 n - 2) bytes of tri/adj plus 4 n of vmap,
 * about 84 bytes per point.
 *
 * Returns 0; PDE_EINVAL for a NULL pointer (other than vmap/info), stride < 1, n
 * outside [1, PDE_MESH_MAX_POINTS]; PDE_ENOSPC when cap or work_bytes is too small;
 * PDE_EDOM when a coordinate is NaN or infinite; PDE_ERANGE when the bounding box is
 * wider than the largest finite pde_real; PDE_EDEGEN when fewer than 3 distinct points
 * remain or all are collinear (info->dim says which). On these errors tri, adj and
 * vmap are left untouched. PDE_EUNSUP reports a failed internal consistency check of a
 * cavity (a disk of k triangles must have k + 2 boundary edges), which exact
 * predicates rule out and which has never been observed; the outputs then hold partial
 * work. */
int pde_mesh_delaunay(const pde_real *x, const pde_real *y, int stride, int n,
                      int32_t *tri, int32_t *adj, int cap, int32_t *vmap,
                      void *work, size_t work_bytes, pde_mesh_delaunay_info *info);

/* ---- vertex adjacency of a triangle mesh --------------------------------------------- */

/* The one-ring of every vertex, in compressed rows: the neighbours of vertex i are
 * nbr[start[i]] .. nbr[start[i+1] - 1], ascending, each once. A vertex used by no
 * triangle has no neighbours. Built by pde_mesh_graph_build; the arrays are the
 * caller's. */
typedef struct pde_mesh_graph {
    int nverts;
    const int32_t *start;   /* nverts + 1 entries */
    const int32_t *nbr;     /* start[nverts] entries */
} pde_mesh_graph;

/* Entries `nbr` must have for a mesh of ntri triangles: 6 * ntri (each triangle's three
 * edges in both directions, before duplicates are merged). 0 when ntri < 0 or too big. */
int pde_mesh_graph_capacity(int ntri);

/* Builds the graph of a triangle mesh: tri holds 3 * ntri vertex indices in
 * [0, nverts) (any orientation; pde_mesh_delaunay's output is fine), start has
 * nverts + 1 entries, nbr has cap >= pde_mesh_graph_capacity(ntri) entries. g is set
 * to point at start and nbr. Returns 0; PDE_EINVAL for NULL, nverts < 1, ntri < 0,
 * a vertex index out of range or a triangle that repeats a vertex; PDE_ENOSPC when
 * cap is too small. */
int pde_mesh_graph_build(const int32_t *tri, int ntri, int nverts,
                         int32_t *start, int32_t *nbr, int cap, pde_mesh_graph *g);

/* ---- the umbrella operators ------------------------------------------------------------ */

/* The uniform ("umbrella") Laplacian: out[i] = (1/deg i) sum_{j in N(i)} u[j] - u[i],
 * 0 for a vertex without neighbours. It is the mesh form of the paper's harmonic mask
 * (on the 4-neighbour graph of a square grid it is exactly that mask minus the centre).
 * On the interior of an equilateral lattice of spacing h it is (h^2/4) Lap u +
 * (h^4/64) Lap^2 u + O(h^6): harmonic polynomials up to degree 5 are exactly
 * discrete-harmonic there and L^2 vanishes on every cubic (the tests check both).
 * Uniform weights ignore edge lengths: a linear function is harmonic only where each
 * one-ring is centred on its vertex (a regular lattice; not an irregular mesh, where
 * smoothing has a small bias, see docs/pdecore-mesh.md). On a hull vertex the one-ring
 * is one-sided and used as it is. u and out have g->nverts entries and must not
 * overlap. Returns 0 or PDE_EINVAL. */
int pde_mesh_laplacian(const pde_mesh_graph *g, const pde_real *u, pde_real *out);

/* Its square, out = L(L u), the mesh form of the biharmonic mask: tmp (nverts
 * entries) receives L u. u, out and tmp must not overlap. Returns 0 or PDE_EINVAL. */
int pde_mesh_bilaplacian(const pde_mesh_graph *g, const pde_real *u, pde_real *out,
                         pde_real *tmp);

/* ---- smoothing and hole filling ---------------------------------------------------------- */

/* Per-vertex labels for smoothing and filling: a FIXED vertex keeps its value (a known
 * sample, or a constraint), a FREE vertex is smoothed, or solved for. */
enum pde_mesh_label {
    PDE_MESH_FIXED = 0,
    PDE_MESH_FREE = 1
};

/* Bytes of workspace pde_mesh_smooth needs: two pde_real and two int32_t per vertex
 * (work per step is proportional to the free region and its one-ring). 0 when nverts
 * is outside [1, PDE_MESH_MAX_POINTS]. */
size_t pde_mesh_smooth_workspace_size(int nverts);

/* `steps` steps of the paper's averaging update with damping, on the FREE vertices
 * (label NULL: all vertices are free). Each step is simultaneous (Jacobi):
 *   order 1:  u_i <- u_i + w (L u)_i                    weight w in (0, 1]
 *   order 2:  u_i <- u_i - w (L^2 u)_i / c_i             weight w in (0, 0.5]
 * where c_i = 1 + (1/deg i) sum_{j in N(i)} 1/deg j is the coefficient of u_i in
 * (L^2 u)_i, so w = 1 would replace u_i by the value that makes (L^2 u)_i vanish (on
 * the 4-neighbour graph of a square grid, c_i = 20/16 and this is the paper's 13-point
 * update (8 sum neighbours - 2 sum diagonals - sum distance-2) / 20). The weight ranges
 * are where the iteration cannot diverge on any mesh: D^-1 K has eigenvalues in
 * [0, 2], and C^-1 L^2 (C = diag c_i) real eigenvalues in [0, 4] (Gershgorin on its
 * symmetric form C^-1 D^-1 K D^-1 K), so w <= 1 resp. w <= 0.5 keeps every 1 - w lambda
 * in [-1, 1]; the order-2 energy sum c_i deg_i u_i^2 never grows (tested). The
 * grid's limit 0.625 is the same bound on a graph with c_i = 1.25 everywhere.
 * Vertices without neighbours do not move. u has nverts
 * entries, updated in place; work has work_bytes >= pde_mesh_smooth_workspace_size(nverts)
 * bytes. Returns 0; PDE_EINVAL for NULL, order not 1 or 2, steps < 0 or a weight out
 * of its range; PDE_ENOSPC for a small work; PDE_EDOM (u unchanged) when a value is not
 * finite. */
int pde_mesh_smooth(const pde_mesh_graph *g, const uint8_t *label, pde_real *u,
                    int order, int steps, pde_real weight, void *work, size_t work_bytes);

/* What pde_mesh_fill reports. */
typedef struct pde_mesh_fill_info {
    int nfree;           /* free vertices solved for */
    int iterations;      /* conjugate-gradient iterations run */
    pde_real residual;   /* final ||b - A u_F|| / ||b|| (0 when b = 0) */
} pde_mesh_fill_info;

/* Bytes of workspace pde_mesh_fill needs: five pde_real and two int32_t per vertex.
 * 0 when nverts is outside [1, PDE_MESH_MAX_POINTS]. */
size_t pde_mesh_fill_workspace_size(int nverts);

/* Hole filling: solves (L u)_i = 0 (order 1) or (L^2 u)_i = 0 (order 2) at every FREE
 * vertex, the FIXED vertices keeping their values as boundary data. For order 2 the
 * fixed vertices within two rings of the hole clamp both value and slope, as two rings
 * of known samples do on a grid.
 *
 * Method: the rows are scaled to the symmetric positive definite systems
 * K_FF u_F = -K_FC u_C (order 1) and (K D^-1 K)_FF u_F = -(K D^-1 K)_FC u_C (order 2),
 * with K = D - A the graph Laplacian and D the degrees, and solved by conjugate
 * gradients with the diagonal as preconditioner, starting from the value of the
 * nearest fixed vertex (breadth first). Iterations grow with the hole's diameter in
 * vertices, h: measured at tol = 1e-8 on disk-shaped holes, about 3 h for order 1
 * (45, 87, 151, 273 at h = 16, 32, 64, 128) and 0.5 h^2 for order 2 (135, 451, 1427,
 * 4374), since the condition numbers grow like h^2 and h^4; docs/pdecore-mesh.md has
 * times. For holes of more than a few thousand vertices use the grid module's
 * multigrid instead. The values given at free vertices are ignored (they may be NaN).
 *
 *  tol       relative residual to reach, > 0 (1e-8 in double, 1e-6 in float are
 *            sensible: the float build's residual evaluation has a rounding floor
 *            near 1e-7)
 *  max_iter  iteration limit, >= 1
 *  work        work_bytes >= pde_mesh_fill_workspace_size(g->nverts) bytes
 *  info      optional out
 *
 * Returns 0; PDE_EINVAL for NULL, order not 1 or 2, tol <= 0, max_iter < 1;
 * PDE_ENOSPC for a small work; PDE_EDOM when a fixed value is not finite; PDE_ESINGULAR
 * when some free vertex is not connected to any fixed vertex (its value would be
 * undetermined; u unchanged). PDE_ECONV when tol was not reached in max_iter
 * iterations, or earlier when a restart from the true residual failed to halve it (the
 * rounding floor): u then holds the last iterate and info its residual. With no free
 * vertex the call succeeds at once. */
int pde_mesh_fill(const pde_mesh_graph *g, const uint8_t *label, pde_real *u, int order,
                  pde_real tol, int max_iter, void *work, size_t work_bytes,
                  pde_mesh_fill_info *info);

/* ---- the paper's terrain example ----------------------------------------------------------- */

/* Parameters of pde_mesh_terrain. A zero field means its default; NULL means every
 * default. */
typedef struct pde_mesh_terrain_params {
    /* biharmonic smoothing steps (pde_mesh_smooth, order 2); 0: 12, < 0: none */
    int steps;
    /* their damping weight, in (0, 0.5]; 0: 0.5 */
    pde_real weight;
    /* true: convex-hull vertices keep their height (the one-sided umbrella at the hull
     * otherwise pulls the rim of the terrain in) */
    bool fix_hull;
} pde_mesh_terrain_params;

/* Workspace for pde_mesh_terrain with n points: a vertex map, labels and heights, then
 * the larger of the triangulation's and the graph's plus smoothing's needs; about 93 n
 * bytes in double, 81 n in float. 0 when n is outside [1, PDE_MESH_MAX_POINTS]. */
size_t pde_mesh_terrain_workspace_size(int n);

/* The terrain example end to end: the n scattered points (x, y, z)[i * stride] are
 * triangulated in (x, y) (pde_mesh_delaunay), the vertex graph is built, each vertex
 * takes the mean z of the points that snapped onto it, z is smoothed with `steps`
 * biharmonic steps, and z_out[i] (n entries) receives the smoothed height of point i's
 * vertex. tri, adj, cap and info are as for pde_mesh_delaunay (the mesh is returned
 * too). params NULL: the defaults. Returns what pde_mesh_delaunay returns, or
 * PDE_EINVAL for bad params, or
 * PDE_EDOM for a non-finite z; on error z_out is untouched. */
int pde_mesh_terrain(const pde_real *x, const pde_real *y, const pde_real *z, int stride,
                     int n, const pde_mesh_terrain_params *params, pde_real *z_out,
                     int32_t *tri, int32_t *adj, int cap, pde_mesh_delaunay_info *info,
                     void *work, size_t work_bytes);

#ifdef __cplusplus
}
#endif

#endif /* PDECORE_MESH_H */
