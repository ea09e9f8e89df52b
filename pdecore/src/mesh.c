/*
 * Vertex graphs of triangle meshes, the umbrella Laplacian and its square, damped
 * averaging (smoothing), hole filling by preconditioned conjugate gradients, and the
 * 3D data paper's terrain example (pdecore/mesh.h).
 */
#include "pdecore/mesh.h"
#include "pdecore/pdmath.h"

/* Dot products accumulate in double where the FPU has it (hosts, aarch64), in pde_real
 * on single-precision-only FPUs (Cortex-M4F), where double would be software. */
#if !PDE_REAL_IS_FLOAT || defined(__x86_64__) || defined(__aarch64__) || \
    (defined(__ARM_FP) && (__ARM_FP & 8))
typedef double acc_t;
#else
typedef pde_real acc_t;
#endif

/* ---- graph ---------------------------------------------------------------------------- */

int pde_mesh_graph_capacity(int ntri)
{
    if (ntri < 0 || ntri > INT32_MAX / 6) {
        return 0;
    }
    return 6 * ntri;
}

static void sift_down(int32_t *a, int root, int n)
{
    for (;;) {
        int c = 2 * root + 1;
        if (c >= n) {
            return;
        }
        if (c + 1 < n && a[c + 1] > a[c]) {
            c++;
        }
        if (a[root] >= a[c]) {
            return;
        }
        int32_t t = a[root];
        a[root] = a[c];
        a[c] = t;
        root = c;
    }
}

/* ascending; insertion sort for the usual short rows, heapsort for the long rows of fans */
static void sort_row(int32_t *a, int n)
{
    if (n <= 24) {
        for (int i = 1; i < n; i++) {
            int32_t t = a[i];
            int j = i - 1;
            while (j >= 0 && a[j] > t) {
                a[j + 1] = a[j];
                j--;
            }
            a[j + 1] = t;
        }
        return;
    }
    for (int i = n / 2 - 1; i >= 0; i--) {
        sift_down(a, i, n);
    }
    for (int end = n - 1; end > 0; end--) {
        int32_t t = a[0];
        a[0] = a[end];
        a[end] = t;
        sift_down(a, 0, end);
    }
}

int pde_mesh_graph_build(const int32_t *tri, int ntri, int nverts,
                         int32_t *start, int32_t *nbr, int cap, pde_mesh_graph *g)
{
    if (tri == NULL || start == NULL || nbr == NULL || g == NULL || nverts < 1 ||
        ntri < 0 || (ntri > 0 && pde_mesh_graph_capacity(ntri) == 0)) {
        return PDE_EINVAL;
    }
    for (int t = 0; t < ntri; t++) {
        int32_t a = tri[3 * t], b = tri[3 * t + 1], c = tri[3 * t + 2];
        if (a < 0 || b < 0 || c < 0 || a >= nverts || b >= nverts || c >= nverts ||
            a == b || b == c || c == a) {
            return PDE_EINVAL;
        }
    }
    if (cap < pde_mesh_graph_capacity(ntri)) {
        return PDE_ENOSPC;
    }
    for (int i = 0; i <= nverts; i++) {
        start[i] = 0;
    }
    for (int t = 0; t < 3 * ntri; t++) {
        start[tri[t] + 1] += 2;
    }
    for (int i = 0; i < nverts; i++) {
        start[i + 1] += start[i];
    }
    /* fill with start[i] as the cursor of row i, which leaves start[i] = end of row i */
    for (int t = 0; t < ntri; t++) {
        const int32_t *v = tri + 3 * t;
        for (int k = 0; k < 3; k++) {
            int32_t a = v[k], b = v[k == 2 ? 0 : k + 1];
            nbr[start[a]++] = b;
            nbr[start[b]++] = a;
        }
    }
    /* sort and merge each row, compacting in place */
    int32_t w = 0, begin = 0;
    for (int i = 0; i < nverts; i++) {
        int32_t end = start[i];
        int len = (int)(end - begin);
        sort_row(nbr + begin, len);
        int32_t row = w;
        for (int32_t k = begin; k < end; k++) {
            if (k == begin || nbr[k] != nbr[k - 1]) {
                nbr[w++] = nbr[k];
            }
        }
        start[i] = row;
        begin = end;
    }
    start[nverts] = w;
    g->nverts = nverts;
    g->start = start;
    g->nbr = nbr;
    return 0;
}

static bool graph_ok(const pde_mesh_graph *g)
{
    return g != NULL && g->start != NULL && g->nbr != NULL && g->nverts >= 1 &&
           g->nverts <= PDE_MESH_MAX_POINTS;
}

/* ---- operators -------------------------------------------------------------------------- */

static inline pde_real umbrella_at(const pde_mesh_graph *g, const pde_real *u, int i)
{
    int32_t s = g->start[i], e = g->start[i + 1];
    if (e == s) {
        return PDE_R(0);
    }
    pde_real sum = PDE_R(0);
    for (int32_t k = s; k < e; k++) {
        sum += u[g->nbr[k]];
    }
    return sum / (pde_real)(e - s) - u[i];
}

static void umbrella(const pde_mesh_graph *g, const pde_real *u, pde_real *out)
{
    for (int i = 0; i < g->nverts; i++) {
        out[i] = umbrella_at(g, u, i);
    }
}

int pde_mesh_laplacian(const pde_mesh_graph *g, const pde_real *u, pde_real *out)
{
    if (!graph_ok(g) || u == NULL || out == NULL) {
        return PDE_EINVAL;
    }
    umbrella(g, u, out);
    return 0;
}

int pde_mesh_bilaplacian(const pde_mesh_graph *g, const pde_real *u, pde_real *out,
                         pde_real *tmp)
{
    if (!graph_ok(g) || u == NULL || out == NULL || tmp == NULL) {
        return PDE_EINVAL;
    }
    umbrella(g, u, tmp);
    umbrella(g, tmp, out);
    return 0;
}

/* (1/deg i) sum_{j in N(i)} 1/deg j, so that c_i = 1 + this */
static pde_real inv_deg_mean(const pde_mesh_graph *g, int i)
{
    int32_t s = g->start[i], e = g->start[i + 1];
    if (e == s) {
        return PDE_R(0);
    }
    pde_real sum = PDE_R(0);
    for (int32_t k = s; k < e; k++) {
        int32_t j = g->nbr[k];
        sum += PDE_R(1) / (pde_real)(g->start[j + 1] - g->start[j]);
    }
    return sum / (pde_real)(e - s);
}

/* ---- smoothing ---------------------------------------------------------------------------- */

/* The free vertices F, and (order 2) R = F with its one-ring, the vertices whose
 * umbrella the update of F reads; `flag` (nverts entries) is scratch. Work per step is
 * then proportional to the region, not to the mesh. */
static void region_lists(const pde_mesh_graph *g, const uint8_t *label, bool ring,
                         int32_t *f, int *nf, int32_t *r, int *nr, pde_real *flag)
{
    int n = g->nverts, cf = 0, cr = 0;
    for (int i = 0; i < n; i++) {
        if (label == NULL || label[i] == PDE_MESH_FREE) {
            f[cf++] = i;
        }
        flag[i] = PDE_R(0);
    }
    if (ring) {
        for (int k = 0; k < cf; k++) {
            int32_t i = f[k];
            if (flag[i] == PDE_R(0)) {
                flag[i] = PDE_R(1);
                r[cr++] = i;
            }
            for (int32_t e = g->start[i]; e < g->start[i + 1]; e++) {
                int32_t j = g->nbr[e];
                if (flag[j] == PDE_R(0)) {
                    flag[j] = PDE_R(1);
                    r[cr++] = j;
                }
            }
        }
    }
    *nf = cf;
    *nr = cr;
}

size_t pde_mesh_smooth_workspace_size(int nverts)
{
    if (nverts < 1 || nverts > PDE_MESH_MAX_POINTS) {
        return 0;
    }
    return 2u * pde_align_up((size_t)nverts * sizeof(pde_real)) +
           2u * pde_align_up((size_t)nverts * sizeof(int32_t));
}

int pde_mesh_smooth(const pde_mesh_graph *g, const uint8_t *label, pde_real *u,
                    int order, int steps, pde_real weight, void *work, size_t work_bytes)
{
    if (!graph_ok(g) || u == NULL || work == NULL || steps < 0 || (order != 1 && order != 2)) {
        return PDE_EINVAL;
    }
    pde_real wmax = order == 1 ? PDE_R(1) : PDE_R(0.5);
    if (!(weight > PDE_R(0) && weight <= wmax)) {
        return PDE_EINVAL;
    }
    int n = g->nverts;
    if (work_bytes < pde_mesh_smooth_workspace_size(n)) {
        return PDE_ENOSPC;
    }
    for (int i = 0; i < n; i++) {
        if (!pde_isfinite(u[i])) {
            return PDE_EDOM;
        }
    }
    size_t vb = pde_align_up((size_t)n * sizeof(pde_real));
    size_t ib = pde_align_up((size_t)n * sizeof(int32_t));
    uint8_t *base = (uint8_t *)work;
    pde_real *lu = (pde_real *)(void *)base;
    pde_real *wc = (pde_real *)(void *)(base + vb);     /* per entry of f */
    int32_t *f = (int32_t *)(void *)(base + 2u * vb);
    int32_t *r = (int32_t *)(void *)(base + 2u * vb + ib);
    int nf, nr;
    region_lists(g, label, order == 2, f, &nf, r, &nr, lu);
    if (order == 2) {
        for (int k = 0; k < nf; k++) {
            wc[k] = weight / (PDE_R(1) + inv_deg_mean(g, f[k]));
        }
    }
    for (int s = 0; s < steps; s++) {
        if (order == 1) {
            for (int k = 0; k < nf; k++) {
                lu[f[k]] = umbrella_at(g, u, f[k]);
            }
            for (int k = 0; k < nf; k++) {
                u[f[k]] += weight * lu[f[k]];
            }
        } else {
            for (int k = 0; k < nr; k++) {
                lu[r[k]] = umbrella_at(g, u, r[k]);
            }
            for (int k = 0; k < nf; k++) {
                u[f[k]] -= wc[k] * umbrella_at(g, lu, f[k]);
            }
        }
    }
    return 0;
}

/* ---- hole filling ------------------------------------------------------------------------- */

typedef struct fill_ws {
    pde_real *r, *p, *q, *t, *diag;
    int32_t *f;          /* the free vertices (first the breadth-first queue) */
    int32_t *ring;       /* order 2: the free vertices and their one-ring */
    int nf, nr;
} fill_ws;

size_t pde_mesh_fill_workspace_size(int nverts)
{
    if (nverts < 1 || nverts > PDE_MESH_MAX_POINTS) {
        return 0;
    }
    return 5u * pde_align_up((size_t)nverts * sizeof(pde_real)) +
           2u * pde_align_up((size_t)nverts * sizeof(int32_t));
}

static inline bool is_free(const uint8_t *label, int i)
{
    return label[i] == PDE_MESH_FREE;
}

/* (K x)_i = deg_i x_i - sum_j x_j, the symmetric form of -D L */
static inline pde_real graph_lap_at(const pde_mesh_graph *g, const pde_real *x, int i)
{
    int32_t s = g->start[i], e = g->start[i + 1];
    pde_real sum = PDE_R(0);
    for (int32_t k = s; k < e; k++) {
        sum += x[g->nbr[k]];
    }
    return (pde_real)(e - s) * x[i] - sum;
}

/* out_F = (A x)_F for A = K (order 1) or K D^-1 K (order 2), on the free rows only;
 * w->t receives D^-1 K x on the ring. */
static void apply_a(const pde_mesh_graph *g, const fill_ws *w, int order, const pde_real *x,
                    pde_real *out)
{
    if (order == 1) {
        for (int k = 0; k < w->nf; k++) {
            out[w->f[k]] = graph_lap_at(g, x, w->f[k]);
        }
        return;
    }
    for (int k = 0; k < w->nr; k++) {
        int32_t j = w->ring[k];
        int32_t d = g->start[j + 1] - g->start[j];
        w->t[j] = graph_lap_at(g, x, j) / (pde_real)d;   /* d >= 1: j touches a free vertex */
    }
    for (int k = 0; k < w->nf; k++) {
        out[w->f[k]] = graph_lap_at(g, w->t, w->f[k]);
    }
}

static acc_t dot_f(const fill_ws *w, const pde_real *a, const pde_real *b)
{
    acc_t s = 0;
    for (int k = 0; k < w->nf; k++) {
        int32_t i = w->f[k];
        s += (acc_t)a[i] * (acc_t)b[i];
    }
    return s;
}

static pde_real acc_sqrt(acc_t x)
{
    return x > 0 ? pde_sqrt((pde_real)x) : PDE_R(0);
}

int pde_mesh_fill(const pde_mesh_graph *g, const uint8_t *label, pde_real *u, int order,
                  pde_real tol, int max_iter, void *work, size_t work_bytes,
                  pde_mesh_fill_info *info)
{
    if (!graph_ok(g) || label == NULL || u == NULL || work == NULL ||
        (order != 1 && order != 2) || !(tol > PDE_R(0)) || max_iter < 1) {
        return PDE_EINVAL;
    }
    int n = g->nverts;
    if (work_bytes < pde_mesh_fill_workspace_size(n)) {
        return PDE_ENOSPC;
    }
    size_t vb = pde_align_up((size_t)n * sizeof(pde_real));
    size_t ib = pde_align_up((size_t)n * sizeof(int32_t));
    uint8_t *base = (uint8_t *)work;
    fill_ws w;
    w.r = (pde_real *)(void *)base;
    w.p = (pde_real *)(void *)(base + vb);
    w.q = (pde_real *)(void *)(base + 2u * vb);
    w.t = (pde_real *)(void *)(base + 3u * vb);
    w.diag = (pde_real *)(void *)(base + 4u * vb);
    w.f = (int32_t *)(void *)(base + 5u * vb);
    w.ring = (int32_t *)(void *)(base + 5u * vb + ib);

    /* breadth first from the fixed vertices: connectivity, and the starting guess
     * (the value of the nearest fixed vertex) kept in r until it is known to be used */
    int nfree = 0, head = 0, tail = 0;
    int32_t *queue = w.f;
    for (int i = 0; i < n; i++) {
        if (is_free(label, i)) {
            nfree++;
            w.p[i] = PDE_R(0);      /* 0: not reached yet */
        } else {
            if (!pde_isfinite(u[i])) {
                return PDE_EDOM;
            }
            w.r[i] = u[i];
            w.p[i] = PDE_R(1);
            queue[tail++] = i;
        }
    }
    if (info != NULL) {
        info->nfree = nfree;
        info->iterations = 0;
        info->residual = PDE_R(0);
    }
    if (nfree == 0) {
        return 0;
    }
    while (head < tail) {
        int32_t a = queue[head++];
        for (int32_t k = g->start[a]; k < g->start[a + 1]; k++) {
            int32_t j = g->nbr[k];
            if (w.p[j] == PDE_R(0)) {
                w.p[j] = PDE_R(1);
                w.r[j] = w.r[a];
                queue[tail++] = j;
            }
        }
    }
    if (tail < n) {
        return PDE_ESINGULAR;
    }
    for (int i = 0; i < n; i++) {
        if (is_free(label, i)) {
            u[i] = w.r[i];
        }
    }
    region_lists(g, label, order == 2, w.f, &w.nf, w.ring, &w.nr, w.q);

    /* preconditioner: the diagonal of A on the free rows */
    for (int k = 0; k < w.nf; k++) {
        int32_t i = w.f[k];
        pde_real d = (pde_real)(g->start[i + 1] - g->start[i]);
        w.diag[i] = order == 1 ? d : d * (PDE_R(1) + inv_deg_mean(g, i));
    }
    /* ||b||, b = -(A u_C)_F: u with the free values zeroed */
    for (int i = 0; i < n; i++) {
        w.p[i] = is_free(label, i) ? PDE_R(0) : u[i];
    }
    apply_a(g, &w, order, w.p, w.q);
    pde_real bnorm = acc_sqrt(dot_f(&w, w.q, w.q));
    for (int i = 0; i < n; i++) {
        w.p[i] = PDE_R(0);    /* from here on p is 0 off the free vertices */
    }
    if (bnorm == PDE_R(0)) {
        for (int k = 0; k < w.nf; k++) {
            u[w.f[k]] = PDE_R(0);
        }
        return 0;
    }

    int it = 0;
    pde_real rel = PDE_R(0), prev_rel = pde_inf();
    int status = PDE_ECONV;
    while (it < max_iter) {
        /* (re)start from the true residual r = -(A u)_F */
        apply_a(g, &w, order, u, w.r);
        acc_t rz = 0, rr0 = 0;
        for (int k = 0; k < w.nf; k++) {
            int32_t i = w.f[k];
            w.r[i] = -w.r[i];
            w.p[i] = w.r[i] / w.diag[i];
            rr0 += (acc_t)w.r[i] * (acc_t)w.r[i];
            rz += (acc_t)w.r[i] * (acc_t)w.p[i];
        }
        rel = acc_sqrt(rr0) / bnorm;
        if (rel <= tol) {
            status = 0;
            break;
        }
        /* a restart that did not at least halve the true residual: the rounding floor
         * of the residual's evaluation (about 1e-7 relative in float) is reached */
        if (!(rel < PDE_R(0.5) * prev_rel)) {
            break;
        }
        prev_rel = rel;
        while (it < max_iter) {
            apply_a(g, &w, order, w.p, w.q);
            acc_t pq = dot_f(&w, w.p, w.q);
            it++;
            if (!(pq > 0)) {
                break;   /* lost positivity in rounding: restart from the true residual */
            }
            pde_real alpha = (pde_real)(rz / pq);
            acc_t rr = 0, rz_new = 0;
            for (int k = 0; k < w.nf; k++) {
                int32_t i = w.f[k];
                u[i] += alpha * w.p[i];
                w.r[i] -= alpha * w.q[i];
                rr += (acc_t)w.r[i] * (acc_t)w.r[i];
                rz_new += (acc_t)w.r[i] * (acc_t)(w.r[i] / w.diag[i]);
            }
            if (acc_sqrt(rr) <= tol * bnorm) {
                break;   /* confirmed against the true residual at the loop head */
            }
            pde_real beta = (pde_real)(rz_new / rz);
            rz = rz_new;
            for (int k = 0; k < w.nf; k++) {
                int32_t i = w.f[k];
                w.p[i] = w.r[i] / w.diag[i] + beta * w.p[i];
            }
        }
    }
    if (status != 0 && it >= max_iter) {
        apply_a(g, &w, order, u, w.r);
        rel = acc_sqrt(dot_f(&w, w.r, w.r)) / bnorm;
        status = rel <= tol ? 0 : PDE_ECONV;
    }
    if (info != NULL) {
        info->iterations = it;
        info->residual = rel;
    }
    return status;
}

/* ---- the terrain example ------------------------------------------------------------------- */

typedef struct terrain_layout {
    size_t vmap, label, zv, cnt, stage;   /* stage: the triangulation's, then graph + smoothing */
    size_t start, nbr, smooth;
    size_t total;
} terrain_layout;

static bool terrain_make_layout(int n, terrain_layout *l)
{
    size_t dws = pde_mesh_delaunay_workspace_size(n);
    if (dws == 0) {
        return false;
    }
    uint64_t un = (uint64_t)n;
    uint64_t cap = (uint64_t)pde_mesh_delaunay_capacity(n);
    uint64_t off = 0;
#define PUT(field, bytes) do { l->field = (size_t)off; \
        off += ((uint64_t)(bytes) + (PDE_ALIGN - 1u)) & ~(uint64_t)(PDE_ALIGN - 1u); } while (0)
    PUT(vmap, un * sizeof(int32_t));
    PUT(label, un);
    PUT(zv, un * sizeof(pde_real));
    PUT(cnt, un * sizeof(int32_t));
    uint64_t stage = off;
    l->stage = (size_t)stage;
    PUT(start, (un + 1u) * sizeof(int32_t));
    PUT(nbr, 6u * cap * sizeof(int32_t));
    PUT(smooth, pde_mesh_smooth_workspace_size(n));
#undef PUT
    if (stage + dws > off) {
        off = stage + dws;
    }
    if (off > (uint64_t)SIZE_MAX) {
        return false;
    }
    l->total = (size_t)off;
    return true;
}

size_t pde_mesh_terrain_workspace_size(int n)
{
    terrain_layout l;
    return terrain_make_layout(n, &l) ? l.total : 0;
}

int pde_mesh_terrain(const pde_real *x, const pde_real *y, const pde_real *z, int stride,
                     int n, const pde_mesh_terrain_params *params, pde_real *z_out,
                     int32_t *tri, int32_t *adj, int cap, pde_mesh_delaunay_info *info,
                     void *work, size_t work_bytes)
{
    pde_mesh_terrain_params pr = {0};
    if (params != NULL) {
        pr = *params;
    }
    if (pr.steps == 0) {
        pr.steps = 12;
    } else if (pr.steps < 0) {
        pr.steps = 0;
    }
    if (pr.weight == PDE_R(0)) {
        pr.weight = PDE_R(0.5);
    }
    params = &pr;
    if (x == NULL || y == NULL || z == NULL || z_out == NULL ||
        tri == NULL || adj == NULL || work == NULL || stride < 1 || n < 1 ||
        n > PDE_MESH_MAX_POINTS ||
        !(params->weight > PDE_R(0) && params->weight <= PDE_R(0.5))) {
        return PDE_EINVAL;
    }
    terrain_layout l;
    if (!terrain_make_layout(n, &l)) {
        return PDE_EINVAL;
    }
    if (work_bytes < l.total || cap < pde_mesh_delaunay_capacity(n)) {
        return PDE_ENOSPC;
    }
    for (int i = 0; i < n; i++) {
        if (!pde_isfinite(z[(size_t)i * (size_t)stride])) {
            return PDE_EDOM;
        }
    }
    uint8_t *base = (uint8_t *)work;
    int32_t *vmap = (int32_t *)(void *)(base + l.vmap);
    uint8_t *label = base + l.label;
    pde_real *zv = (pde_real *)(void *)(base + l.zv);
    int32_t *cnt = (int32_t *)(void *)(base + l.cnt);
    pde_mesh_delaunay_info di;
    int err = pde_mesh_delaunay(x, y, stride, n, tri, adj, cap, vmap, base + l.stage,
                                work_bytes - l.stage, &di);
    if (info != NULL && (err == 0 || err == PDE_EDEGEN)) {
        *info = di;
    }
    if (err) {
        return err;
    }
    pde_mesh_graph g;
    err = pde_mesh_graph_build(tri, di.ntri, n, (int32_t *)(void *)(base + l.start),
                               (int32_t *)(void *)(base + l.nbr),
                               6 * pde_mesh_delaunay_capacity(n), &g);
    if (err) {
        return err;
    }
    for (int i = 0; i < n; i++) {
        zv[i] = PDE_R(0);
        cnt[i] = 0;
        label[i] = PDE_MESH_FREE;
    }
    for (int i = 0; i < n; i++) {
        zv[vmap[i]] += z[(size_t)i * (size_t)stride];
        cnt[vmap[i]]++;
    }
    for (int i = 0; i < n; i++) {
        if (cnt[i] > 1) {
            zv[i] /= (pde_real)cnt[i];
        }
    }
    if (params->fix_hull) {
        for (int h = 0; h < 3 * di.ntri; h++) {
            if (adj[h] < 0) {
                label[tri[h]] = PDE_MESH_FIXED;
                label[tri[h - h % 3 + (h % 3 == 2 ? 0 : h % 3 + 1)]] = PDE_MESH_FIXED;
            }
        }
    }
    err = pde_mesh_smooth(&g, label, zv, 2, params->steps, params->weight,
                          base + l.smooth, pde_mesh_smooth_workspace_size(n));
    if (err) {
        return err;
    }
    for (int i = 0; i < n; i++) {
        z_out[i] = zv[vmap[i]];
    }
    return 0;
}
