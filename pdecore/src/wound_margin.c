/*
 * The margin polygon: checking it, lifting it onto a surface, and its exact coverage of
 * grid cells (Green's theorem per cell row, the exact-area idea of font rasterisers,
 * extended to the two triangles of each cell), plus the pixel labels for the lid.
 */
#include "wound_internal.h"

/* ---- surfaces and polygons -------------------------------------------------------------- */

int pde_wound__surface_check(const pde_wound_surface *s)
{
    if (s == NULL || s->x == NULL || s->y == NULL || s->z == NULL) {
        return PDE_EINVAL;
    }
    if (s->width < 2 || s->height < 2 || s->width > 16384 || s->height > 16384) {
        return PDE_EINVAL;
    }
    if (s->pixel_stride < 1 || s->row_stride < s->pixel_stride * (s->width - 1) + 1) {
        return PDE_EINVAL;
    }
    return 0;
}

static bool same_vertex(const pde_real *xy, int a, int b)
{
    return xy[2 * a] == xy[2 * b] && xy[2 * a + 1] == xy[2 * b + 1];
}

pde_real pde_wound__signed_area(const pde_real *xy, int n)
{
    /* about vertex 0, so that large image coordinates do not cancel */
    pde_real acc = PDE_R(0);
    pde_real ox = xy[0], oy = xy[1];
    for (int k = 1; k + 1 < n; k++) {
        pde_real ax = xy[2 * k] - ox, ay = xy[2 * k + 1] - oy;
        pde_real bx = xy[2 * k + 2] - ox, by = xy[2 * k + 3] - oy;
        acc += ax * by - ay * bx;
    }
    return PDE_R(0.5) * acc;
}

static int check_finite(const pde_real *xy, int n, int *where)
{
    for (int k = 0; k < n; k++) {
        if (!pde_isfinite(xy[2 * k]) || !pde_isfinite(xy[2 * k + 1])) {
            if (where != NULL) {
                *where = k;
            }
            return PDE_EDOM;
        }
    }
    return 0;
}

int pde_wound__prepare(const pde_real *xy, int n, pde_real *out, int *m, pde_real *area)
{
    if (xy == NULL || out == NULL || n < 3) {
        return PDE_EINVAL;
    }
    int err = check_finite(xy, n, NULL);
    if (err) {
        return err;
    }
    int k = 0;
    for (int i = 0; i < n; i++) {
        if (same_vertex(xy, i, (i + 1) % n)) {
            continue;
        }
        out[2 * k] = xy[2 * i];
        out[2 * k + 1] = xy[2 * i + 1];
        k++;
    }
    if (k < 3) {
        return PDE_EINVAL;
    }
    pde_real a = pde_wound__signed_area(out, k);
    if (a < PDE_R(0)) {
        for (int i = 0, j = k - 1; i < j; i++, j--) {
            pde_real tx = out[2 * i], ty = out[2 * i + 1];
            out[2 * i] = out[2 * j];
            out[2 * i + 1] = out[2 * j + 1];
            out[2 * j] = tx;
            out[2 * j + 1] = ty;
        }
        a = -a;
    }
    *m = k;
    *area = a;
    return 0;
}

/* ---- simplicity check ------------------------------------------------------------------ */

static pde_real orient(pde_real ax, pde_real ay, pde_real bx, pde_real by, pde_real cx,
                       pde_real cy)
{
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

/* c, known collinear with ab, lies within ab's bounding box */
static bool on_segment(pde_real ax, pde_real ay, pde_real bx, pde_real by, pde_real cx,
                       pde_real cy)
{
    return pde_fmin(ax, bx) <= cx && cx <= pde_fmax(ax, bx) && pde_fmin(ay, by) <= cy &&
           cy <= pde_fmax(ay, by);
}

static bool segments_meet(const pde_real *a, const pde_real *b, const pde_real *c,
                          const pde_real *d)
{
    if (pde_fmax(a[0], b[0]) < pde_fmin(c[0], d[0]) || pde_fmax(c[0], d[0]) < pde_fmin(a[0], b[0]) ||
        pde_fmax(a[1], b[1]) < pde_fmin(c[1], d[1]) || pde_fmax(c[1], d[1]) < pde_fmin(a[1], b[1])) {
        return false;
    }
    pde_real o1 = orient(a[0], a[1], b[0], b[1], c[0], c[1]);
    pde_real o2 = orient(a[0], a[1], b[0], b[1], d[0], d[1]);
    pde_real o3 = orient(c[0], c[1], d[0], d[1], a[0], a[1]);
    pde_real o4 = orient(c[0], c[1], d[0], d[1], b[0], b[1]);
    if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) {
        return true;
    }
    return (o1 == 0 && on_segment(a[0], a[1], b[0], b[1], c[0], c[1])) ||
           (o2 == 0 && on_segment(a[0], a[1], b[0], b[1], d[0], d[1])) ||
           (o3 == 0 && on_segment(c[0], c[1], d[0], d[1], a[0], a[1])) ||
           (o4 == 0 && on_segment(c[0], c[1], d[0], d[1], b[0], b[1]));
}

/* the next vertex after i (cyclically) that differs from vertex i */
static int next_distinct(const pde_real *xy, int n, int i)
{
    int k = (i + 1) % n;
    while (k != i && same_vertex(xy, i, k)) {
        k = (k + 1) % n;
    }
    return k;
}

int pde_wound_margin_check(const pde_real *xy, int n, int width, int height, int *where)
{
    if (where != NULL) {
        *where = -1;
    }
    if (xy == NULL || n < 3 || width < 2 || height < 2) {
        return PDE_EINVAL;
    }
    int err = check_finite(xy, n, where);
    if (err) {
        return err;
    }
    for (int k = 0; k < n; k++) {
        pde_real x = xy[2 * k], y = xy[2 * k + 1];
        if (!(x >= PDE_R(0) && x <= (pde_real)(width - 1) && y >= PDE_R(0) &&
              y <= (pde_real)(height - 1))) {
            if (where != NULL) {
                *where = k;
            }
            return PDE_ERANGE;
        }
    }
    /* edges: i -> next_distinct(i), for the first vertex of each run of repeats */
    int edges = 0;
    for (int i = 0; i < n; i++) {
        if (!same_vertex(xy, i, (i + 1) % n)) {
            edges++;
        }
    }
    if (edges < 3) {
        return PDE_EINVAL;
    }
    for (int i = 0; i < n; i++) {
        if (same_vertex(xy, i, (i + 1) % n)) {
            continue;
        }
        int i1 = (i + 1) % n;
        const pde_real *a = xy + 2 * i, *b = xy + 2 * i1;
        /* the successor edge starts at the last copy of vertex i1 */
        int s0 = i1;
        while (same_vertex(xy, s0, (s0 + 1) % n)) {
            s0 = (s0 + 1) % n;
        }
        int s1 = next_distinct(xy, n, s0);
        const pde_real *c = xy + 2 * s1;
        /* doubling back at the shared vertex b */
        if (orient(a[0], a[1], b[0], b[1], c[0], c[1]) == 0 &&
            (c[0] - b[0]) * (a[0] - b[0]) + (c[1] - b[1]) * (a[1] - b[1]) > 0) {
            if (where != NULL) {
                *where = i;
            }
            return PDE_EDEGEN;
        }
        /* the predecessor edge ends at the first copy of vertex i */
        int r = i;
        while (same_vertex(xy, (r + n - 1) % n, i) && (r + n - 1) % n != i) {
            r = (r + n - 1) % n;
        }
        int p = (r + n - 1) % n;
        for (int k = i + 1; k < n; k++) {
            if (k == s0 || k == p || same_vertex(xy, k, (k + 1) % n)) {
                continue; /* adjacent edges share a vertex; their fold-back is tested above */
            }
            if (segments_meet(a, b, xy + 2 * k, xy + 2 * ((k + 1) % n))) {
                if (where != NULL) {
                    *where = i;
                }
                return PDE_EDEGEN;
            }
        }
    }
    if (!(pde_fabs(pde_wound__signed_area(xy, n)) > PDE_R(0))) {
        return PDE_EDEGEN;
    }
    return 0;
}

/* ---- walking the polygon over the cell mesh ------------------------------------------ */

/* The integers strictly between g0 and g1, as a sequence in the direction of travel. */
typedef struct crossing_seq {
    pde_real k, step, g0, inv;  /* next integer, +-1, start value, 1 / (g1 - g0) */
    long left;                  /* integers still to come */
} crossing_seq;

static void seq_init(crossing_seq *q, pde_real g0, pde_real g1)
{
    q->g0 = g0;
    if (g1 > g0) {
        q->k = pde_floor(g0) + PDE_R(1);
        q->step = PDE_R(1);
        q->left = (long)(-pde_floor(-g1)) - (long)pde_floor(g0) - 1;
        q->inv = PDE_R(1) / (g1 - g0);
    } else if (g1 < g0) {
        q->k = -pde_floor(-g0) - PDE_R(1);
        q->step = PDE_R(-1);
        q->left = (long)(-pde_floor(-g0)) - (long)pde_floor(g1) - 1;
        q->inv = PDE_R(1) / (g1 - g0);
    } else {
        q->left = 0;
        q->k = q->step = q->inv = PDE_R(0);
    }
    if (q->left < 0) {
        q->left = 0;
    }
}

static pde_real seq_tau(const crossing_seq *q)
{
    return q->left > 0 ? (q->k - q->g0) * q->inv : PDE_R(2);
}

int pde_wound__walk(const pde_real *xy, int n, pde_wound__emit_fn emit, void *ctx, int *count)
{
    int total = 0;
    for (int i = 0; i < n; i++) {
        int i1 = (i + 1) % n;
        if (same_vertex(xy, i, i1)) {
            continue;
        }
        /* the sequences use the endpoints' own values, so that an edge walked either
         * way crosses the same lines */
        pde_real x0 = xy[2 * i], y0 = xy[2 * i + 1], x1 = xy[2 * i1], y1 = xy[2 * i1 + 1];
        pde_real dx = x1 - x0, dy = y1 - y0;
        if (emit != NULL) {
            int err = emit(ctx, x0, y0);
            if (err) {
                return err;
            }
        }
        total++;
        crossing_seq q[3];
        seq_init(&q[0], x0, x1);
        seq_init(&q[1], y0, y1);
        seq_init(&q[2], x0 - y0, x1 - y1);
        for (;;) {
            int f = 0;
            pde_real tau = seq_tau(&q[0]);
            for (int g = 1; g < 3; g++) {
                pde_real tg = seq_tau(&q[g]);
                if (tg < tau) {
                    tau = tg;
                    f = g;
                }
            }
            if (q[f].left == 0) {
                break;
            }
            q[f].k += q[f].step;
            q[f].left--;
            if (emit != NULL) {
                int err = emit(ctx, x0 + tau * dx, y0 + tau * dy);
                if (err) {
                    return err;
                }
            }
            total++;
        }
    }
    *count = total;
    return 0;
}

int pde_wound_margin_lift_count(const pde_real *xy, int n, int *count)
{
    if (xy == NULL || count == NULL || n < 3) {
        return PDE_EINVAL;
    }
    int err = check_finite(xy, n, NULL);
    if (err) {
        return err;
    }
    return pde_wound__walk(xy, n, NULL, NULL, count);
}

bool pde_wound__lift(const pde_wound_surface *s, pde_real x, pde_real y, pde_real p[3],
                     pde_real nrm[3])
{
    int i = (int)pde_floor(x), j = (int)pde_floor(y);
    i = pde_imax(0, pde_imin(i, s->width - 2));
    j = pde_imax(0, pde_imin(j, s->height - 2));
    pde_real u = x - (pde_real)i, v = y - (pde_real)j;
    pde_real p00[3], p11[3], pc[3];
    bool ok = pde_wound__get(s, i, j, p00) && pde_wound__get(s, i + 1, j + 1, p11);
    /* A: (i,j) (i+1,j) (i+1,j+1) for u >= v; B: (i,j) (i+1,j+1) (i,j+1) */
    bool a = u >= v;
    ok = ok && (a ? pde_wound__get(s, i + 1, j, pc) : pde_wound__get(s, i, j + 1, pc));
    if (!ok) {
        return false;
    }
    pde_real e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
        if (a) {
            e1[k] = pc[k] - p00[k];   /* along u */
            e2[k] = p11[k] - pc[k];   /* along v */
            p[k] = p00[k] + u * e1[k] + v * e2[k];
        } else {
            e1[k] = p11[k] - pc[k];   /* along u */
            e2[k] = pc[k] - p00[k];   /* along v */
            p[k] = p00[k] + v * e2[k] + u * e1[k];
        }
    }
    if (nrm != NULL) {
        pde_wound__cross3(e1, e2, nrm);
        pde_real len = pde_wound__norm3(nrm);
        if (!(len > PDE_R(0))) {
            return false;
        }
        /* towards the camera: n . p < 0 */
        pde_real sg = pde_wound__dot3(nrm, p) > PDE_R(0) ? -PDE_R(1) : PDE_R(1);
        for (int k = 0; k < 3; k++) {
            nrm[k] *= sg / len;
        }
    }
    return true;
}

typedef struct lift_ctx {
    const pde_wound_surface *s;
    pde_real *xyz, *px;
    int k, cap;
} lift_ctx;

static int lift_emit(void *vctx, pde_real x, pde_real y)
{
    lift_ctx *c = vctx;
    if (c->k >= c->cap) {
        return PDE_ENOSPC;
    }
    if (!pde_wound__lift(c->s, x, y, c->xyz + 3 * c->k, NULL)) {
        return PDE_EEMPTY;
    }
    if (c->px != NULL) {
        c->px[2 * c->k] = x;
        c->px[2 * c->k + 1] = y;
    }
    c->k++;
    return 0;
}

int pde_wound_margin_lift(const pde_wound_surface *surf, const pde_real *xy, int n,
                          pde_real *xyz, pde_real *px, int cap, int *count)
{
    if (xyz == NULL || count == NULL || pde_wound__surface_check(surf) != 0) {
        return PDE_EINVAL;
    }
    int need = 0;
    int err = pde_wound_margin_lift_count(xy, n, &need);
    if (err) {
        return err;
    }
    for (int k = 0; k < n; k++) {
        pde_real x = xy[2 * k], y = xy[2 * k + 1];
        if (!(x >= PDE_R(0) && x <= (pde_real)(surf->width - 1) && y >= PDE_R(0) &&
              y <= (pde_real)(surf->height - 1))) {
            return PDE_ERANGE;
        }
    }
    if (cap < need) {
        *count = need;
        return PDE_ENOSPC;
    }
    lift_ctx c = {surf, xyz, px, 0, cap};
    int got = 0;
    err = pde_wound__walk(xy, n, lift_emit, &c, &got);
    if (err) {
        return err;
    }
    *count = got;
    return 0;
}

/* ---- exact coverage ------------------------------------------------------------------ */

/* Adds one straight piece inside column c (local s in [0, 1], t in [0, 1]) of a cell row:
 * -integral of h dt along the piece, for h_A = 1 - max(s, t), h_B = max(t - s, 0), and
 * its cover for the cells to the right: -integral of (1 - t) dt and -integral of t dt. */
static void add_piece(pde_real s1, pde_real t1, pde_real s2, pde_real t2, pde_real sgn,
                      pde_real *accA, pde_real *accB, pde_real *covA, pde_real *covB)
{
    pde_real dt = t2 - t1;
    if (dt == PDE_R(0)) {
        return;
    }
    pde_real w = -sgn * PDE_R(0.5) * dt;
    *covA += w * ((PDE_R(1) - t1) + (PDE_R(1) - t2));
    *covB += w * (t1 + t2);
    pde_real d1 = s1 - t1, d2 = s2 - t2;
    if ((d1 > PDE_R(0) && d2 < PDE_R(0)) || (d1 < PDE_R(0) && d2 > PDE_R(0))) {
        /* split where s = t so that each part's h is linear */
        pde_real tm = t1 + d1 / (d1 - d2) * dt; /* on the diagonal: h_A = 1 - tm, h_B = 0 */
        pde_real wa = -sgn * PDE_R(0.5) * (tm - t1), wb = -sgn * PDE_R(0.5) * (t2 - tm);
        *accA += wa * ((PDE_R(1) - pde_fmax(s1, t1)) + (PDE_R(1) - tm)) +
                 wb * ((PDE_R(1) - tm) + (PDE_R(1) - pde_fmax(s2, t2)));
        *accB += wa * pde_fmax(t1 - s1, PDE_R(0)) + wb * pde_fmax(t2 - s2, PDE_R(0));
        return;
    }
    *accA += w * ((PDE_R(1) - pde_fmax(s1, t1)) + (PDE_R(1) - pde_fmax(s2, t2)));
    *accB += w * (pde_fmax(t1 - s1, PDE_R(0)) + pde_fmax(t2 - s2, PDE_R(0)));
}

static pde_real clamp01(pde_real v)
{
    return v < PDE_R(0) ? PDE_R(0) : (v > PDE_R(1) ? PDE_R(1) : v);
}

void pde_wound__cover_row(const pde_real *xy, int m, pde_real sgn, pde_real X0, pde_real Y,
                          int ncells, pde_real *areaA, pde_real *areaB, pde_real *scratch)
{
    pde_real *covA = scratch, *covB = scratch + ncells + 1;
    for (int c = 0; c < ncells; c++) {
        areaA[c] = areaB[c] = PDE_R(0);
    }
    for (int c = 0; c <= ncells; c++) {
        covA[c] = covB[c] = PDE_R(0);
    }
    pde_real X1 = X0 + (pde_real)ncells;
    for (int e = 0; e < m; e++) {
        int e1 = e + 1 == m ? 0 : e + 1;
        pde_real xa = xy[2 * e], ya = xy[2 * e + 1];
        pde_real xb = xy[2 * e1], yb = xy[2 * e1 + 1];
        pde_real ta = ya - Y, tb = yb - Y;
        if ((ta <= PDE_R(0) && tb <= PDE_R(0)) || (ta >= PDE_R(1) && tb >= PDE_R(1)) || ta == tb) {
            continue;
        }
        /* clip to the strip 0 <= t <= 1, keeping the edge's direction */
        pde_real dtt = tb - ta, dx = xb - xa;
        pde_real f0 = clamp01((PDE_R(0) - ta) / dtt), f1 = clamp01((PDE_R(1) - ta) / dtt);
        pde_real fl = pde_fmin(f0, f1), fh = pde_fmax(f0, f1);
        pde_real x1 = xa + fl * dx, x2 = xa + fh * dx;
        pde_real t1 = clamp01(ta + fl * dtt), t2 = clamp01(ta + fh * dtt);
        if (fl == f0 && f0 > PDE_R(0)) {
            t1 = PDE_R(0);
        }
        if (fl == f1 && f1 > PDE_R(0)) {
            t1 = PDE_R(1);
        }
        if (fh == f0 && f0 < PDE_R(1)) {
            t2 = PDE_R(0);
        }
        if (fh == f1 && f1 < PDE_R(1)) {
            t2 = PDE_R(1);
        }
        /* walk the piece through the columns: col -1 is everything left of the row
         * (cover for every cell), col ncells everything right of it (no effect) */
        pde_real ddx = x2 - x1, ddt = t2 - t1;
        int dir = ddx > PDE_R(0) ? 1 : (ddx < PDE_R(0) ? -1 : 0);
        int col;
        if (x1 < X0 || (x1 == X0 && dir < 0)) {
            col = -1;
        } else if (x1 > X1 || (x1 == X1 && dir > 0)) {
            col = ncells;
        } else {
            pde_real rel = x1 - X0;
            pde_real fc = pde_floor(rel);
            if (dir < 0 && rel == fc) {
                fc -= PDE_R(1);
            }
            col = pde_imax(0, pde_imin((int)fc, ncells - 1));
        }
        pde_real sx = x1, st = t1;
        for (;;) {
            pde_real ex = x2;
            if (dir > 0 && col < ncells) {
                ex = pde_fmin(X0 + (pde_real)(col + 1), x2);
            } else if (dir < 0 && col >= 0) {
                ex = pde_fmax(X0 + (pde_real)col, x2);
            }
            pde_real et = ex == x2 ? t2 : t1 + (ex - x1) / ddx * ddt;
            if (col >= 0 && col < ncells) {
                pde_real lo = X0 + (pde_real)col;
                add_piece(clamp01(sx - lo), st, clamp01(ex - lo), et, sgn, &areaA[col],
                          &areaB[col], &covA[col + 1], &covB[col + 1]);
            } else if (col < 0) {
                pde_real dum1 = PDE_R(0), dum2 = PDE_R(0);
                add_piece(PDE_R(0), st, PDE_R(0), et, sgn, &dum1, &dum2, &covA[0], &covB[0]);
            }
            if (ex == x2) {
                break;
            }
            col += dir;
            sx = ex;
            st = et;
        }
    }
    pde_real ra = PDE_R(0), rb = PDE_R(0);
    for (int c = 0; c < ncells; c++) {
        ra += covA[c];
        rb += covB[c];
        areaA[c] += ra;
        areaB[c] += rb;
    }
}

void pde_wound__wind_row(const pde_real *xy, int m, pde_real X0, pde_real Y, int nnodes,
                         int *wind)
{
    for (int c = 0; c < nnodes; c++) {
        wind[c] = 0;
    }
    for (int e = 0; e < m; e++) {
        int e1 = e + 1 == m ? 0 : e + 1;
        pde_real ya = xy[2 * e + 1], yb = xy[2 * e1 + 1];
        int d;
        if (ya <= Y && Y < yb) {
            d = 1;
        } else if (yb <= Y && Y < ya) {
            d = -1;
        } else {
            continue;
        }
        pde_real xa = xy[2 * e], xb = xy[2 * e1];
        pde_real xc = xa + (Y - ya) / (yb - ya) * (xb - xa);
        pde_real rel = xc - X0;
        int c = rel < PDE_R(0) ? 0 : (int)pde_floor(rel) + 1;
        if (c < nnodes) {
            wind[c] += d;
        }
    }
    int run = 0;
    for (int c = 0; c < nnodes; c++) {
        run += wind[c];
        wind[c] = run;
    }
}

size_t pde_wound_coverage_workspace_size(int window_width)
{
    if (window_width < 1) {
        return 0;
    }
    size_t w = (size_t)window_width;
    return pde_align_up(sizeof(pde_real) * (4 * w + 2));
}

int pde_wound_coverage(const pde_real *xy, int n, int x0, int y0, pde_view *out,
                       void *work, size_t work_bytes)
{
    if (xy == NULL || n < 3 || out == NULL || out->data == NULL || out->width < 1 ||
        out->height < 1 || out->stride < out->width) {
        return PDE_EINVAL;
    }
    int err = check_finite(xy, n, NULL);
    if (err) {
        return err;
    }
    if (work == NULL || work_bytes < pde_wound_coverage_workspace_size(out->width)) {
        return PDE_ENOSPC;
    }
    pde_real a = pde_wound__signed_area(xy, n);
    pde_real sgn = a < PDE_R(0) ? -PDE_R(1) : PDE_R(1);
    int w = out->width;
    pde_real *areaA = work, *areaB = areaA + w, *scr = areaB + w;
    for (int j = 0; j < out->height; j++) {
        pde_real Y = (pde_real)(y0 + j) - PDE_R(0.5);
        pde_wound__cover_row(xy, n, sgn, (pde_real)x0 - PDE_R(0.5), Y, w, areaA, areaB, scr);
        pde_real *row = out->data + (size_t)j * (size_t)out->stride;
        for (int i = 0; i < w; i++) {
            pde_real v = areaA[i] + areaB[i];
            row[i] = v < PDE_R(0) ? PDE_R(0) : (v > PDE_R(1) ? PDE_R(1) : v);
        }
    }
    return 0;
}

/* ---- pixel labels -------------------------------------------------------------------------- */

size_t pde_wound_mask_workspace_size(int width)
{
    return width < 1 ? 0 : pde_align_up(sizeof(int) * (size_t)width);
}

int pde_wound_margin_mask(const pde_real *xy, int n, int ring, uint8_t *mask, int width,
                          int height, int stride, void *work, size_t work_bytes)
{
    if (xy == NULL || n < 3 || mask == NULL || width < 1 || height < 1 || stride < width ||
        ring < 0 || ring > 64) {
        return PDE_EINVAL;
    }
    int err = check_finite(xy, n, NULL);
    if (err) {
        return err;
    }
    if (work == NULL || work_bytes < pde_wound_mask_workspace_size(width)) {
        return PDE_ENOSPC;
    }
    int *wind = work;
    enum { HSRC = 3 };
    for (int j = 0; j < height; j++) {
        uint8_t *row = mask + (size_t)j * (size_t)stride;
        pde_wound__wind_row(xy, n, PDE_R(0), (pde_real)j, width, wind);
        for (int i = 0; i < width; i++) {
            row[i] = wind[i] != 0 ? PDE_WOUND_INSIDE : PDE_WOUND_OUTSIDE;
        }
        /* horizontal dilation (value HSRC, a source for the vertical pass) */
        int d = ring + 1;
        for (int i = 0; i < width; i++) {
            d = row[i] == PDE_WOUND_INSIDE ? 0 : d + 1;
            if (d <= ring && row[i] != PDE_WOUND_INSIDE) {
                row[i] = HSRC;
            }
        }
        d = ring + 1;
        for (int i = width - 1; i >= 0; i--) {
            d = row[i] == PDE_WOUND_INSIDE ? 0 : d + 1;
            if (d <= ring && row[i] != PDE_WOUND_INSIDE) {
                row[i] = HSRC;
            }
        }
    }
    /* vertical dilation of {inside, HSRC}; new ring pixels are not sources */
    for (int i = 0; i < width; i++) {
        int d = ring + 1;
        for (int j = 0; j < height; j++) {
            uint8_t *v = mask + (size_t)j * (size_t)stride + i;
            d = (*v == PDE_WOUND_INSIDE || *v == HSRC) ? 0 : d + 1;
            if (d <= ring && *v == PDE_WOUND_OUTSIDE) {
                *v = PDE_WOUND_RING;
            }
        }
        d = ring + 1;
        for (int j = height - 1; j >= 0; j--) {
            uint8_t *v = mask + (size_t)j * (size_t)stride + i;
            d = (*v == PDE_WOUND_INSIDE || *v == HSRC) ? 0 : d + 1;
            if (d <= ring && *v == PDE_WOUND_OUTSIDE) {
                *v = PDE_WOUND_RING;
            }
        }
        for (int j = 0; j < height; j++) {
            uint8_t *v = mask + (size_t)j * (size_t)stride + i;
            if (*v == HSRC) {
                *v = PDE_WOUND_RING;
            }
        }
    }
    return 0;
}
