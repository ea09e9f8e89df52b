/*
 * The wound's measurements (docs/measurements.md) from the bed and lid grids and the
 * margin: one pass over the cell rows of the margin's bounding box with exact
 * coverage, cone-difference volumes along camera rays, then the lifted margin's
 * perimeter, plane, length and width. The model is stated in wound.h.
 */
#include "wound_internal.h"

/* A grid node (pixel centre) of the current pair of rows. */
typedef struct wnode {
    pde_real b[3], l[3];    /* bed and lid samples */
    pde_real n[3];          /* lid unit normal towards the camera (if nv) */
    pde_real q[2];          /* the pixel's ray (x / z, y / z) */
    pde_real zb, zl;        /* bed and lid depth along the ray */
    pde_real sig;           /* bed depth sigma, mm */
    pde_real gd, gr;        /* accumulated dV/dzb, deep and raised */
    unsigned char bv, lv, nv, in;
} wnode;

#define N_CAND 8

typedef struct wsum {
    pde_real area, bed_area, valid_area, cover;
    pde_real vdeep, vraised, adeep, araised;
    pde_real var_d, var_r;
} wsum;

/* ---- sizes ---------------------------------------------------------------------------- */

typedef struct wlayout {
    int m_cap, ncells, nrows, cx0, ry0, npts, nblk;
    int depth_r; /* max_depth_smooth_px */
} wlayout;

static int input_check(const pde_wound_input *in)
{
    if (in == NULL) {
        return PDE_EINVAL;
    }
    int err = pde_wound__surface_check(&in->bed);
    if (!err) {
        err = pde_wound__surface_check(&in->lid);
    }
    if (err) {
        return err;
    }
    if (in->bed.width != in->lid.width || in->bed.height != in->lid.height) {
        return PDE_EINVAL;
    }
    if (in->bed_sigma.data != NULL &&
        (in->bed_sigma.width != in->bed.width || in->bed_sigma.height != in->bed.height ||
         in->bed_sigma.stride < in->bed_sigma.width)) {
        return PDE_EINVAL;
    }
    if (in->max_depth_smooth_px < 0 || in->max_depth_smooth_px > 16) {
        return PDE_EINVAL;
    }
    return pde_wound_margin_check(in->margin_xy, in->margin_n, in->bed.width, in->bed.height,
                                  NULL);
}

static void layout_of(const pde_wound_input *in, wlayout *L)
{
    const pde_real *xy = in->margin_xy;
    pde_real x0 = xy[0], x1 = xy[0], y0 = xy[1], y1 = xy[1];
    for (int k = 1; k < in->margin_n; k++) {
        x0 = pde_fmin(x0, xy[2 * k]);
        x1 = pde_fmax(x1, xy[2 * k]);
        y0 = pde_fmin(y0, xy[2 * k + 1]);
        y1 = pde_fmax(y1, xy[2 * k + 1]);
    }
    L->cx0 = (int)pde_floor(x0);
    L->ry0 = (int)pde_floor(y0);
    int cx1 = (int)(-pde_floor(-x1)), ry1 = (int)(-pde_floor(-y1));
    L->ncells = pde_imax(1, cx1 - L->cx0);
    L->nrows = pde_imax(1, ry1 - L->ry0);
    if (L->cx0 + L->ncells > in->bed.width - 1) {
        L->cx0 = in->bed.width - 1 - L->ncells;
    }
    if (L->ry0 + L->nrows > in->bed.height - 1) {
        L->ry0 = in->bed.height - 1 - L->nrows;
    }
    L->m_cap = in->margin_n;
    L->npts = 0;
    (void)pde_wound__walk(xy, in->margin_n, NULL, NULL, &L->npts);
    L->nblk = (L->npts + 15) / 16;
    L->depth_r = in->max_depth_smooth_px;
}

/* Carves (or, with a->base NULL, counts) the workspace. */
typedef struct wspace {
    pde_real *poly, *areaA, *areaB, *scr;
    int *wind;
    wnode *rows;
    pde_real *pts, *gap, *blk;
    pde_real *dd, *dc, *dtmp; /* the averaged depth over the nodes' box, its weights */
} wspace;

static void carve(pde_wound__arena *a, const wlayout *L, wspace *w)
{
    size_t nc = (size_t)L->ncells, np = (size_t)L->npts;
    w->poly = pde_wound__take(a, sizeof(pde_real) * 2u * (size_t)L->m_cap);
    w->areaA = pde_wound__take(a, sizeof(pde_real) * nc);
    w->areaB = pde_wound__take(a, sizeof(pde_real) * nc);
    w->scr = pde_wound__take(a, sizeof(pde_real) * 2u * (nc + 1u));
    /* the rows' inside flags; also the averaged max depth's window row (4 r + 1) */
    size_t nwind = nc + 1u > (size_t)(4 * L->depth_r + 1) ? nc + 1u : (size_t)(4 * L->depth_r + 1);
    w->wind = pde_wound__take(a, sizeof(int) * nwind);
    w->rows = pde_wound__take(a, sizeof(wnode) * 2u * (nc + 1u));
    w->pts = pde_wound__take(a, sizeof(pde_real) * 3u * np);
    w->gap = pde_wound__take(a, sizeof(pde_real) * np);
    w->blk = pde_wound__take(a, sizeof(pde_real) * 4u * (size_t)L->nblk);
    w->dd = w->dc = w->dtmp = NULL;
    if (L->depth_r > 0) {
        size_t bw = nc + 1u, bh = (size_t)L->nrows + 1u;
        w->dd = pde_wound__take(a, sizeof(pde_real) * bw * bh);
        w->dc = pde_wound__take(a, sizeof(pde_real) * bw * bh);
        w->dtmp = pde_wound__take(a, sizeof(pde_real) * 2u * (bw > bh ? bw : bh));
    }
}

/* checks the input and sizes its workspace */
static int size_of(const pde_wound_input *in, wlayout *L, size_t *size)
{
    int err = input_check(in);
    if (err) {
        return err;
    }
    layout_of(in, L);
    pde_wound__arena a = {NULL, 0, 0};
    wspace w;
    carve(&a, L, &w);
    *size = a.used;
    return 0;
}

size_t pde_wound_workspace_size(const pde_wound_input *in)
{
    wlayout L;
    size_t size = 0;
    return size_of(in, &L, &size) == 0 ? size : 0;
}

/* ---- the figures and their keys ----------------------------------------------------------- */

const char *const pde_metric_keys[PDE_METRIC_COUNT] = {
    "area_mm2", "projected_area_mm2", "bed_area_mm2", "volume_mm3", "raised_volume_mm3",
    "max_depth_mm", "mean_depth_mm", "perimeter_mm", "length_mm", "width_mm",
    "lxw_mm2", "ellipse_area_mm2", "kundin_volume_mm3"};

const char *const pde_metric_units[PDE_METRIC_COUNT] = {
    "mm2", "mm2", "mm2", "mm3", "mm3", "mm", "mm", "mm", "mm", "mm", "mm2", "mm2", "mm3"};

static const size_t metric_offset[PDE_METRIC_COUNT] = {
    offsetof(pde_metrics, area_mm2),          offsetof(pde_metrics, projected_area_mm2),
    offsetof(pde_metrics, bed_area_mm2),      offsetof(pde_metrics, volume_mm3),
    offsetof(pde_metrics, raised_volume_mm3), offsetof(pde_metrics, max_depth_mm),
    offsetof(pde_metrics, mean_depth_mm),     offsetof(pde_metrics, perimeter_mm),
    offsetof(pde_metrics, length_mm),         offsetof(pde_metrics, width_mm),
    offsetof(pde_metrics, lxw_mm2),           offsetof(pde_metrics, ellipse_area_mm2),
    offsetof(pde_metrics, kundin_volume_mm3)};

pde_real *pde_metric_at(pde_metrics *m, int i)
{
    if (m == NULL || i < 0 || i >= PDE_METRIC_COUNT) {
        return NULL;
    }
    return (pde_real *)(void *)((unsigned char *)m + metric_offset[i]);
}

pde_real pde_metric_get(const pde_metrics *m, int i)
{
    pde_real *p = pde_metric_at((pde_metrics *)(uintptr_t)m, i);
    return p != NULL ? *p : pde_nan();
}

void pde_metrics_clear(pde_metrics *m)
{
    for (int i = 0; i < PDE_METRIC_COUNT; i++) {
        *pde_metric_at(m, i) = pde_nan();
    }
}

void pde_metrics_derive(pde_metrics *m)
{
    m->mean_depth_mm = m->area_mm2 > PDE_R(0) ? m->volume_mm3 / m->area_mm2 : PDE_R(0);
    pde_real ruler[3];
    pde_wound_ruler(m->length_mm, m->width_mm, m->max_depth_mm, ruler);
    m->lxw_mm2 = ruler[0];
    m->ellipse_area_mm2 = ruler[1];
    m->kundin_volume_mm3 = ruler[2];
}

void pde_wound_ruler(pde_real length_mm, pde_real width_mm, pde_real max_depth_mm,
                     pde_real out[3])
{
    out[0] = length_mm * width_mm;
    out[1] = PDE_PI * PDE_R(0.25) * length_mm * width_mm;
    out[2] = PDE_R(0.327) * length_mm * width_mm * max_depth_mm;
}

/* ---- nodes ------------------------------------------------------------------------------ */

/* lid derivative along one grid axis at (i, j): central where possible */
static bool lid_diff(const pde_wound_surface *s, int i, int j, int di, int dj, const pde_real c[3],
                     pde_real d[3])
{
    pde_real p[3], m[3];
    bool hp = i + di < s->width && j + dj < s->height && pde_wound__get(s, i + di, j + dj, p);
    bool hm = i - di >= 0 && j - dj >= 0 && pde_wound__get(s, i - di, j - dj, m);
    for (int k = 0; k < 3; k++) {
        if (hp && hm) {
            d[k] = PDE_R(0.5) * (p[k] - m[k]);
        } else if (hp) {
            d[k] = p[k] - c[k];
        } else if (hm) {
            d[k] = c[k] - m[k];
        } else {
            return false;
        }
    }
    return true;
}

static void load_node(const pde_wound_input *in, int i, int j, int inside, wnode *nd)
{
    nd->bv = pde_wound__get(&in->bed, i, j, nd->b) ? 1u : 0u;
    nd->lv = pde_wound__get(&in->lid, i, j, nd->l) ? 1u : 0u;
    nd->nv = 0;
    nd->in = inside ? 1u : 0u;
    nd->gd = nd->gr = PDE_R(0);
    nd->sig = PDE_R(0);
    if (in->bed_sigma.data != NULL) {
        pde_real s = in->bed_sigma.data[(size_t)j * (size_t)in->bed_sigma.stride + (size_t)i];
        if (pde_isfinite(s) && s > PDE_R(0)) {
            nd->sig = s;
        }
    }
    const pde_real *ray = nd->bv ? nd->b : (nd->lv ? nd->l : NULL);
    if (ray == NULL) {
        nd->q[0] = nd->q[1] = PDE_R(0);
        nd->zb = nd->zl = PDE_R(0);
        return;
    }
    nd->q[0] = ray[0] / ray[2];
    nd->q[1] = ray[1] / ray[2];
    nd->zb = nd->b[2];
    nd->zl = nd->l[2];
    if (!nd->lv) {
        return;
    }
    pde_real du[3], dv[3];
    if (lid_diff(&in->lid, i, j, 1, 0, nd->l, du) && lid_diff(&in->lid, i, j, 0, 1, nd->l, dv)) {
        pde_wound__cross3(du, dv, nd->n);
        pde_real len = pde_wound__norm3(nd->n);
        if (len > PDE_R(0)) {
            pde_real sg = pde_wound__dot3(nd->n, nd->l) > PDE_R(0) ? -PDE_R(1) : PDE_R(1);
            for (int k = 0; k < 3; k++) {
                nd->n[k] *= sg / len;
            }
            nd->nv = 1;
            /* the lid's depth on this pixel's ray, from its tangent plane */
            pde_real den = nd->n[0] * nd->q[0] + nd->n[1] * nd->q[1] + nd->n[2];
            if (pde_fabs(den) > PDE_R(1e-3)) {
                nd->zl = pde_wound__dot3(nd->n, nd->l) / den;
            }
        }
    }
}

static void load_row(const pde_wound_input *in, const wlayout *L, const pde_real *poly, int m,
                     int j, int *wind, wnode *row)
{
    pde_wound__wind_row(poly, m, (pde_real)L->cx0, (pde_real)j, L->ncells + 1, wind);
    for (int c = 0; c <= L->ncells; c++) {
        load_node(in, L->cx0 + c, j, wind[c], &row[c]);
    }
}

/* ---- volume of one triangle -------------------------------------------------------------- */

/* z-products' difference za0 za1 za2 - zb0 zb1 zb2, telescoped for accuracy */
static pde_real prod_diff(const pde_real za[3], const pde_real zb[3])
{
    return (za[0] - zb[0]) * za[1] * za[2] + zb[0] * (za[1] - zb[1]) * za[2] +
           zb[0] * zb[1] * (za[2] - zb[2]);
}

static pde_real cross2(const pde_real *o, const pde_real *a, const pde_real *b)
{
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

/* A clipped vertex: ray and both depths. */
typedef struct cvert {
    pde_real q[2], zb, zl;
} cvert;

/* Volume between the facets over a convex polygon of clipped vertices (fan), bed minus
 * lid cones, and its q-plane area. */
static void fan_volume(const cvert *v, int nv, pde_real *vol, pde_real *qarea)
{
    pde_real acc = PDE_R(0), ar = PDE_R(0);
    for (int k = 1; k + 1 < nv; k++) {
        pde_real d = cross2(v[0].q, v[k].q, v[k + 1].q);
        const pde_real za[3] = {v[0].zb, v[k].zb, v[k + 1].zb};
        const pde_real zl[3] = {v[0].zl, v[k].zl, v[k + 1].zl};
        acc += d * prod_diff(za, zl);
        ar += d;
    }
    *vol = acc / PDE_R(6);
    *qarea = PDE_R(0.5) * ar;
}

/* Splits the triangle where bed and lid cross (1/z is affine over a facet's image, so
 * the crossing is the zero line of g = 1/zl - 1/zb) and integrates each side. */
static void split_volume(const wnode *t[3], pde_real *vd, pde_real *vr, pde_real *fd)
{
    cvert pos[4], neg[4];
    int np = 0, nn = 0;
    pde_real g[3];
    for (int k = 0; k < 3; k++) {
        g[k] = PDE_R(1) / t[k]->zl - PDE_R(1) / t[k]->zb;
    }
    for (int k = 0; k < 3; k++) {
        int k1 = (k + 1) % 3;
        cvert a = {{t[k]->q[0], t[k]->q[1]}, t[k]->zb, t[k]->zl};
        if (g[k] > PDE_R(0)) {
            pos[np++] = a;
        } else if (g[k] < PDE_R(0)) {
            neg[nn++] = a;
        } else {
            pos[np++] = a;
            neg[nn++] = a;
        }
        if ((g[k] > PDE_R(0) && g[k1] < PDE_R(0)) || (g[k] < PDE_R(0) && g[k1] > PDE_R(0))) {
            pde_real tau = g[k] / (g[k] - g[k1]);
            pde_real wb0 = PDE_R(1) / t[k]->zb, wb1 = PDE_R(1) / t[k1]->zb;
            cvert c;
            c.q[0] = t[k]->q[0] + tau * (t[k1]->q[0] - t[k]->q[0]);
            c.q[1] = t[k]->q[1] + tau * (t[k1]->q[1] - t[k]->q[1]);
            c.zb = PDE_R(1) / (wb0 + tau * (wb1 - wb0));
            c.zl = c.zb;
            pos[np++] = c;
            neg[nn++] = c;
        }
    }
    pde_real qa_d = PDE_R(0), qa_r = PDE_R(0);
    *vd = *vr = PDE_R(0);
    if (np >= 3) {
        fan_volume(pos, np, vd, &qa_d);
    }
    if (nn >= 3) {
        fan_volume(neg, nn, vr, &qa_r);
        *vr = -*vr;
    }
    pde_real qt = qa_d + qa_r;
    *fd = qt > PDE_R(0) ? qa_d / qt : PDE_R(0.5);
}

static pde_real tri_area(const pde_real *a, const pde_real *b, const pde_real *c)
{
    pde_real e1[3], e2[3], x[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = b[k] - a[k];
        e2[k] = c[k] - a[k];
    }
    pde_wound__cross3(e1, e2, x);
    return PDE_R(0.5) * pde_wound__norm3(x);
}

/* One covered triangle (fraction f of its image area inside the margin). */
static int do_triangle(pde_real f, wnode *n0, wnode *n1, wnode *n2, wsum *S)
{
    if (!n0->lv || !n1->lv || !n2->lv) {
        return PDE_EEMPTY;
    }
    pde_real la = f * tri_area(n0->l, n1->l, n2->l);
    S->area += la;
    S->cover += PDE_R(0.5) * f;
    if (!n0->bv || !n1->bv || !n2->bv) {
        return 0;
    }
    S->valid_area += la;
    S->bed_area += f * tri_area(n0->b, n1->b, n2->b);
    wnode *t[3] = {n0, n1, n2};
    pde_real e[3], zb[3], zl[3];
    bool anyp = false, anyn = false;
    for (int k = 0; k < 3; k++) {
        zb[k] = t[k]->zb;
        zl[k] = t[k]->zl;
        e[k] = zb[k] - zl[k];
        anyp = anyp || e[k] > PDE_R(0);
        anyn = anyn || e[k] < PDE_R(0);
    }
    pde_real d6 = cross2(n0->q, n1->q, n2->q) / PDE_R(6);
    /* dV_bed/dzb_k = V_bed / zb_k = d6 x (product of the other two) */
    pde_real gk[3] = {d6 * zb[1] * zb[2], d6 * zb[0] * zb[2], d6 * zb[0] * zb[1]};
    pde_real vd, vr, fd;
    if (!anyn) {
        vd = d6 * prod_diff(zb, zl);
        vr = PDE_R(0);
        fd = PDE_R(1);
    } else if (!anyp) {
        vr = d6 * prod_diff(zl, zb);
        vd = PDE_R(0);
        fd = PDE_R(0);
    } else {
        const wnode *tc[3] = {n0, n1, n2};
        split_volume(tc, &vd, &vr, &fd);
    }
    S->vdeep += f * vd;
    S->vraised += f * vr;
    S->adeep += la * fd;
    S->araised += la * (PDE_R(1) - fd);
    pde_real sd = vd + vr > PDE_R(0) ? vd / (vd + vr) : fd;
    for (int k = 0; k < 3; k++) {
        t[k]->gd += f * gk[k] * sd;
        t[k]->gr += f * gk[k] * (PDE_R(1) - sd);
    }
    return 0;
}

/* ---- deepest point ------------------------------------------------------------------------ */

typedef struct cand {
    pde_real d;
    int i, j;
} cand;

static void cand_push(cand *c, int *nc, pde_real d, int i, int j)
{
    int k = *nc;
    if (k < N_CAND) {
        (*nc)++;
    } else if (d <= c[N_CAND - 1].d) {
        return;
    } else {
        k = N_CAND - 1;
    }
    while (k > 0 && c[k - 1].d < d) {
        c[k] = c[k - 1];
        k--;
    }
    c[k].d = d;
    c[k].i = i;
    c[k].j = j;
}

/* bilinear lid and its derivatives at image point (x, y); false when invalid */
static bool lid_bilinear(const pde_wound_surface *s, pde_real x, pde_real y, pde_real p[3],
                         pde_real pu[3], pde_real pv[3])
{
    int i = pde_imax(0, pde_imin((int)pde_floor(x), s->width - 2));
    int j = pde_imax(0, pde_imin((int)pde_floor(y), s->height - 2));
    pde_real u = x - (pde_real)i, v = y - (pde_real)j;
    pde_real a[3], b[3], c[3], d[3];
    if (!pde_wound__get(s, i, j, a) || !pde_wound__get(s, i + 1, j, b) ||
        !pde_wound__get(s, i, j + 1, c) || !pde_wound__get(s, i + 1, j + 1, d)) {
        return false;
    }
    for (int k = 0; k < 3; k++) {
        pde_real top = a[k] + u * (b[k] - a[k]), bot = c[k] + u * (d[k] - c[k]);
        p[k] = top + v * (bot - top);
        pu[k] = (PDE_R(1) - v) * (b[k] - a[k]) + v * (d[k] - c[k]);
        pv[k] = bot - top;
    }
    return true;
}

/* Distance from bed point B to the lid along the lid's normal (the foot point of B on
 * the bilinear lid, Gauss-Newton from pixel (i, j)); fallback: the plane distance. */
static pde_real normal_depth(const pde_wound_surface *lid, const pde_real B[3], int i, int j,
                             pde_real fallback)
{
    pde_real x = (pde_real)i, y = (pde_real)j;
    pde_real p[3], pu[3], pv[3], r[3];
    for (int it = 0; it < 12; it++) {
        if (!lid_bilinear(lid, x, y, p, pu, pv)) {
            return fallback;
        }
        for (int k = 0; k < 3; k++) {
            r[k] = p[k] - B[k];
        }
        pde_real a = pde_wound__dot3(pu, pu), b = pde_wound__dot3(pu, pv);
        pde_real c = pde_wound__dot3(pv, pv);
        pde_real g1 = pde_wound__dot3(pu, r), g2 = pde_wound__dot3(pv, r);
        pde_real det = a * c - b * b;
        if (!(det > PDE_R(0))) {
            return fallback;
        }
        pde_real dx = -(c * g1 - b * g2) / det, dy = -(a * g2 - b * g1) / det;
        pde_real st = pde_fmax(pde_fabs(dx), pde_fabs(dy));
        if (st > PDE_R(4)) {
            dx *= PDE_R(4) / st;
            dy *= PDE_R(4) / st;
        }
        x = pde_fmax(PDE_R(0), pde_fmin(x + dx, (pde_real)(lid->width - 1)));
        y = pde_fmax(PDE_R(0), pde_fmin(y + dy, (pde_real)(lid->height - 1)));
        if (st < PDE_R(1e-5)) {
            break;
        }
    }
    if (!lid_bilinear(lid, x, y, p, pu, pv)) {
        return fallback;
    }
    pde_real nrm[3];
    pde_wound__cross3(pu, pv, nrm);
    for (int k = 0; k < 3; k++) {
        r[k] = p[k] - B[k];
    }
    pde_real dist = pde_wound__norm3(r);
    /* the lid normal points towards the camera (n . p < 0); depth > 0 when r is along it */
    pde_real side = pde_wound__dot3(nrm, r) * (pde_wound__dot3(nrm, p) > PDE_R(0) ? -PDE_R(1) : PDE_R(1));
    pde_real d = side >= PDE_R(0) ? dist : -dist;
    /* a foot point that wandered away (not a local projection) is not trusted */
    if (pde_fabs(d - fallback) > PDE_R(0.5) * pde_fabs(fallback) + PDE_R(0.05)) {
        return fallback;
    }
    return d;
}

/* ---- the lifted margin ------------------------------------------------------------------ */

typedef struct mctx {
    const pde_wound_input *in;
    pde_real *pts, *gap;
    int k, cap;
} mctx;

static int margin_emit(void *vctx, pde_real x, pde_real y)
{
    mctx *c = vctx;
    if (c->k >= c->cap) {
        return PDE_ENOSPC;
    }
    pde_real *p = c->pts + 3 * c->k, nrm[3], b[3];
    if (!pde_wound__lift(&c->in->lid, x, y, p, nrm)) {
        return PDE_EEMPTY;
    }
    pde_real g = PDE_R(0);
    if (pde_wound__lift(&c->in->bed, x, y, b, NULL)) {
        g = (p[0] - b[0]) * nrm[0] + (p[1] - b[1]) * nrm[1] + (p[2] - b[2]) * nrm[2];
    }
    c->gap[c->k] = g;
    c->k++;
    return 0;
}

/* The diameter of a point set: blocks of 16 consecutive points with bounding spheres,
 * point pairs examined only in block pairs whose bound beats the best so far. */
static pde_real diameter(const pde_real *pts, int np, pde_real *blk, int *ia, int *ib)
{
    int nb = (np + 15) / 16;
    for (int b = 0; b < nb; b++) {
        int lo = 16 * b, hi = pde_imin(np, lo + 16);
        pde_real c[3] = {0, 0, 0};
        for (int k = lo; k < hi; k++) {
            for (int d = 0; d < 3; d++) {
                c[d] += pts[3 * k + d];
            }
        }
        pde_real r2 = PDE_R(0);
        for (int d = 0; d < 3; d++) {
            c[d] /= (pde_real)(hi - lo);
        }
        for (int k = lo; k < hi; k++) {
            pde_real e[3] = {pts[3 * k] - c[0], pts[3 * k + 1] - c[1], pts[3 * k + 2] - c[2]};
            r2 = pde_fmax(r2, pde_wound__dot3(e, e));
        }
        blk[4 * b] = c[0];
        blk[4 * b + 1] = c[1];
        blk[4 * b + 2] = c[2];
        blk[4 * b + 3] = pde_sqrt(r2) * (PDE_R(1) + PDE_R(8) * PDE_REAL_EPS);
    }
    pde_real best2 = PDE_R(0);
    *ia = *ib = 0;
    for (int pass = 0; pass < 2; pass++) {
        for (int a = 0; a < nb; a++) {
            for (int b = a; b < nb; b++) {
                pde_real e[3] = {blk[4 * a] - blk[4 * b], blk[4 * a + 1] - blk[4 * b + 1],
                                 blk[4 * a + 2] - blk[4 * b + 2]};
                if (pass == 0) {
                    /* a lower bound from the blocks' first points */
                    const pde_real *p = pts + 3 * (16 * a), *q = pts + 3 * (16 * b);
                    pde_real f[3] = {p[0] - q[0], p[1] - q[1], p[2] - q[2]};
                    pde_real d2 = pde_wound__dot3(f, f);
                    if (d2 > best2) {
                        best2 = d2;
                        *ia = 16 * a;
                        *ib = 16 * b;
                    }
                    continue;
                }
                pde_real ub = pde_wound__norm3(e) + blk[4 * a + 3] + blk[4 * b + 3];
                if (ub * ub <= best2) {
                    continue;
                }
                int ahi = pde_imin(np, 16 * a + 16), bhi = pde_imin(np, 16 * b + 16);
                for (int i = 16 * a; i < ahi; i++) {
                    for (int j = 16 * b; j < bhi; j++) {
                        pde_real f[3] = {pts[3 * i] - pts[3 * j], pts[3 * i + 1] - pts[3 * j + 1],
                                         pts[3 * i + 2] - pts[3 * j + 2]};
                        pde_real d2 = pde_wound__dot3(f, f);
                        if (d2 > best2) {
                            best2 = d2;
                            *ia = i;
                            *ib = j;
                        }
                    }
                }
            }
        }
    }
    return pde_sqrt(best2);
}

/* perimeter, plane, projected area, length, width and the margin's depth integrals */
static int margin_figures(const pde_real *pts, const pde_real *gap, int np, pde_real *blk,
                          pde_wound_metrics *m, pde_real *gap_pos, pde_real *gap_neg,
                          pde_real *proj_perim)
{
    const pde_real *o = pts;
    pde_real per = PDE_R(0), sw = PDE_R(0), gp = PDE_R(0), gn = PDE_R(0);
    pde_real s1[3] = {0, 0, 0}, s2[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (int k = 0; k < np; k++) {
        int k1 = k + 1 == np ? 0 : k + 1;
        pde_real a[3], b[3], d[3];
        for (int c = 0; c < 3; c++) {
            a[c] = pts[3 * k + c] - o[c];
            b[c] = pts[3 * k1 + c] - o[c];
            d[c] = b[c] - a[c];
        }
        pde_real len = pde_wound__norm3(d);
        per += len;
        gp += PDE_R(0.5) * len * (pde_fmax(gap[k], PDE_R(0)) + pde_fmax(gap[k1], PDE_R(0)));
        gn += PDE_R(0.5) * len * (pde_fmax(-gap[k], PDE_R(0)) + pde_fmax(-gap[k1], PDE_R(0)));
        /* exact moments of the segment, uniform in arc length */
        for (int r = 0; r < 3; r++) {
            s1[r] += len * PDE_R(0.5) * (a[r] + b[r]);
            for (int c = 0; c < 3; c++) {
                s2[3 * r + c] += len * ((a[r] * a[c] + b[r] * b[c]) / PDE_R(3) +
                                        (a[r] * b[c] + b[r] * a[c]) / PDE_R(6));
            }
        }
        sw += len;
    }
    if (!(per > PDE_R(0))) {
        return PDE_EDEGEN;
    }
    pde_real cen[3], cov[9], w[3], v[9];
    for (int r = 0; r < 3; r++) {
        cen[r] = s1[r] / sw;
    }
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) {
            cov[3 * r + c] = s2[3 * r + c] / sw - cen[r] * cen[c];
        }
    }
    pde_linalg_sym3_eig(cov, w, v);
    pde_real nrm[3] = {v[0], v[3], v[6]};
    pde_real cw[3];
    for (int r = 0; r < 3; r++) {
        cw[r] = cen[r] + o[r];
    }
    if (pde_wound__dot3(nrm, cw) > PDE_R(0)) {
        for (int r = 0; r < 3; r++) {
            nrm[r] = -nrm[r];
        }
    }
    /* projected area and perimeter in the plane */
    pde_real av[3] = {0, 0, 0}, pp = PDE_R(0);
    for (int k = 0; k < np; k++) {
        int k1 = k + 1 == np ? 0 : k + 1;
        pde_real a[3], b[3], x[3], d[3];
        for (int c = 0; c < 3; c++) {
            a[c] = pts[3 * k + c] - cw[c];
            b[c] = pts[3 * k1 + c] - cw[c];
        }
        pde_wound__cross3(a, b, x);
        for (int c = 0; c < 3; c++) {
            av[c] += PDE_R(0.5) * x[c];
            d[c] = b[c] - a[c];
        }
        pde_real dn = pde_wound__dot3(d, nrm);
        pp += pde_sqrt(pde_fmax(pde_wound__dot3(d, d) - dn * dn, PDE_R(0)));
    }
    int ia, ib;
    pde_real len = diameter(pts, np, blk, &ia, &ib);
    pde_real l[3];
    for (int c = 0; c < 3; c++) {
        l[c] = pts[3 * ib + c] - pts[3 * ia + c];
    }
    pde_real ln = pde_wound__dot3(l, nrm);
    for (int c = 0; c < 3; c++) {
        l[c] -= ln * nrm[c];
    }
    pde_real ll = pde_wound__norm3(l);
    pde_real width = PDE_R(0);
    if (ll > PDE_R(0)) {
        pde_real wd[3];
        pde_wound__cross3(nrm, l, wd);
        pde_real lo = PDE_R(0), hi = PDE_R(0);
        for (int k = 0; k < np; k++) {
            pde_real a[3] = {pts[3 * k] - cw[0], pts[3 * k + 1] - cw[1], pts[3 * k + 2] - cw[2]};
            pde_real s = pde_wound__dot3(a, wd) / ll;
            lo = k == 0 ? s : pde_fmin(lo, s);
            hi = k == 0 ? s : pde_fmax(hi, s);
        }
        width = hi - lo;
    }
    m->value.perimeter_mm = per;
    m->value.projected_area_mm2 = pde_fabs(pde_wound__dot3(av, nrm));
    m->value.length_mm = len;
    m->value.width_mm = width;
    for (int c = 0; c < 3; c++) {
        m->plane_point[c] = cw[c];
        m->plane_normal[c] = nrm[c];
        m->length_ends[c] = pts[3 * ia + c];
        m->length_ends[3 + c] = pts[3 * ib + c];
    }
    m->margin_points = np;
    m->margin_depth_mm = gp / per;
    *gap_pos = gp;
    *gap_neg = gn;
    *proj_perim = pp;
    return 0;
}

/* ---- the averaged max depth ---------------------------------------------------------------- */

/* Running mean over 2 r + 1 samples of v (weights c: 1 where valid, else 0), n samples
 * `step` apart, in place: v becomes sum(c v) / sum(c) over the window and c 1 where that
 * sum is positive. tmp holds 2 n. */
static void box_pass(pde_real *v, pde_real *c, int n, size_t step, int r, pde_real *tmp)
{
    pde_real *tv = tmp, *tc = tmp + n;
    for (int q = 0; q < n; q++) {
        tv[q] = v[(size_t)q * step] * c[(size_t)q * step];
        tc[q] = c[(size_t)q * step];
    }
    pde_real sv = PDE_R(0), sc = PDE_R(0);
    for (int q = 0; q < r && q < n; q++) {
        sv += tv[q];
        sc += tc[q];
    }
    for (int q = 0; q < n; q++) {
        if (q + r < n) {
            sv += tv[q + r];
            sc += tc[q + r];
        }
        if (q - r - 1 >= 0) {
            sv -= tv[q - r - 1];
            sc -= tc[q - r - 1];
        }
        v[(size_t)q * step] = sc > PDE_R(0.5) ? sv / sc : PDE_R(0);
        c[(size_t)q * step] = sc > PDE_R(0.5) ? PDE_R(1) : PDE_R(0);
    }
}

/* The max depth averaged as pde_wound_input.max_depth_smooth_px says, over the nodes'
 * box of L (it holds every inside pixel; beyond it the sums would add zeros). false (and
 * nothing set) when no inside pixel has a depth. */
static bool averaged_depth(const pde_wound_input *in, const wlayout *L, const pde_real *poly,
                           int m, wspace *w, pde_real *maxd, pde_real *sd, int px[2])
{
    const pde_wound_surface *B = &in->bed, *Ls = &in->lid;
    const int W = B->width, H = B->height, r = L->depth_r;
    const int x0 = L->cx0, y0 = L->ry0, bw = L->ncells + 1, bh = L->nrows + 1;
    pde_real *d = w->dd, *c = w->dc;
    /* the depth along the lid's normal (central differences) at each inside pixel */
    for (int j = 0; j < bh; j++) {
        int y = y0 + j;
        pde_wound__wind_row(poly, m, (pde_real)x0, (pde_real)y, bw, w->wind);
        for (int i = 0; i < bw; i++) {
            int x = x0 + i;
            size_t q = (size_t)j * (size_t)bw + (size_t)i;
            d[q] = c[q] = PDE_R(0);
            if (w->wind[i] == 0 || x < 1 || y < 1 || x > W - 2 || y > H - 2) {
                continue;
            }
            size_t kl = pde_wound__off(Ls, x - 1, y), kr = pde_wound__off(Ls, x + 1, y);
            size_t ku = pde_wound__off(Ls, x, y - 1), kd = pde_wound__off(Ls, x, y + 1);
            size_t kc = pde_wound__off(Ls, x, y), kb = pde_wound__off(B, x, y);
            pde_real pu[3] = {Ls->x[kr] - Ls->x[kl], Ls->y[kr] - Ls->y[kl], Ls->z[kr] - Ls->z[kl]};
            pde_real pv[3] = {Ls->x[kd] - Ls->x[ku], Ls->y[kd] - Ls->y[ku], Ls->z[kd] - Ls->z[ku]};
            pde_real n[3];
            pde_wound__cross3(pu, pv, n);
            pde_real lc[3] = {Ls->x[kc], Ls->y[kc], Ls->z[kc]};
            pde_real b[3] = {B->x[kb] - lc[0], B->y[kb] - lc[1], B->z[kb] - lc[2]};
            pde_real dd = pde_wound__dot3(n, b) / pde_wound__norm3(n);
            if (!pde_isfinite(dd)) {
                continue;
            }
            /* n away from the camera, as the bed lies below the lid */
            d[q] = pde_wound__dot3(n, lc) < PDE_R(0) ? -dd : dd;
            c[q] = PDE_R(1);
        }
    }
    for (int pass = 0; pass < 2; pass++) {
        for (int j = 0; j < bh; j++) {
            box_pass(d + (size_t)j * (size_t)bw, c + (size_t)j * (size_t)bw, bw, 1, r, w->dtmp);
        }
        for (int i = 0; i < bw; i++) {
            box_pass(d + i, c + i, bh, (size_t)bw, r, w->dtmp);
        }
    }
    /* the maximum over the inside pixels with a valid bed */
    bool any = false;
    pde_real best = PDE_R(0);
    for (int j = 0; j < bh; j++) {
        int y = y0 + j;
        pde_wound__wind_row(poly, m, (pde_real)x0, (pde_real)y, bw, w->wind);
        for (int i = 0; i < bw; i++) {
            size_t q = (size_t)j * (size_t)bw + (size_t)i;
            if (w->wind[i] == 0 || !pde_isfinite(B->z[pde_wound__off(B, x0 + i, y)]) ||
                !(c[q] > PDE_R(0))) {
                continue;
            }
            if (!any || d[q] > best) {
                best = d[q];
                px[0] = x0 + i;
                px[1] = y;
                any = true;
            }
        }
    }
    if (!any) {
        return false;
    }
    *maxd = best > PDE_R(0) ? best : PDE_R(0);
    /* its noise: the window's weights (a triangle of 4 r + 1 taps each way, renormalised
     * over the pixels with a depth) on the pixels' sigma along the lid's normal */
    pde_real var = PDE_R(0);
    if (in->bed_sigma.data != NULL) {
        pde_real qn = PDE_R(1), p3[3], pu[3], pv[3], nl[3], Bp[3];
        if (lid_bilinear(Ls, (pde_real)px[0], (pde_real)px[1], p3, pu, pv) &&
            pde_wound__get(B, px[0], px[1], Bp)) {
            pde_wound__cross3(pu, pv, nl);
            pde_real ln = pde_wound__norm3(nl);
            pde_real ray[3] = {Bp[0] / Bp[2], Bp[1] / Bp[2], PDE_R(1)};
            qn = ln > PDE_R(0) ? pde_fabs(pde_wound__dot3(ray, nl)) / ln : PDE_R(1);
        }
        pde_real sw = PDE_R(0), sw2 = PDE_R(0);
        for (int dy = -2 * r; dy <= 2 * r; dy++) {
            int y = px[1] + dy;
            if (y < 0 || y >= H) {
                continue;
            }
            pde_wound__wind_row(poly, m, (pde_real)(px[0] - 2 * r), (pde_real)y, 4 * r + 1, w->wind);
            for (int dx = -2 * r; dx <= 2 * r; dx++) {
                int x = px[0] + dx;
                pde_real bp[3];
                if (x < 1 || x >= W - 1 || y < 1 || y >= H - 1 || w->wind[dx + 2 * r] == 0 ||
                    !pde_wound__get(B, x, y, bp) || !pde_wound__get(Ls, x, y, bp)) {
                    continue;
                }
                pde_real t = (pde_real)((2 * r + 1 - (dx < 0 ? -dx : dx)) *
                                        (2 * r + 1 - (dy < 0 ? -dy : dy)));
                pde_real s = in->bed_sigma.data[(size_t)y * (size_t)in->bed_sigma.stride + (size_t)x];
                s = pde_isfinite(s) && s > PDE_R(0) ? s : PDE_R(0);
                sw += t;
                sw2 += t * t * s * s;
            }
        }
        pde_real corr = in->noise_corr_px > PDE_R(1) ? in->noise_corr_px : PDE_R(1);
        var = sw > PDE_R(0) ? corr * qn * qn * sw2 / (sw * sw) : PDE_R(0);
    }
    pde_real lsd = in->lid_sd_mm > PDE_R(0) ? in->lid_sd_mm : PDE_R(0);
    *sd = pde_sqrt(var + lsd * lsd);
    return true;
}

/* ---- the measurement -------------------------------------------------------------------- */

static void finish_row(const wnode *row, int nn, wsum *S)
{
    for (int c = 0; c < nn; c++) {
        pde_real a = row[c].gd * row[c].sig, b = row[c].gr * row[c].sig;
        S->var_d += a * a;
        S->var_r += b * b;
    }
}

static pde_real hyp(pde_real a, pde_real b, pde_real c, pde_real d)
{
    return pde_sqrt(a * a + b * b + c * c + d * d);
}

int pde_wound_measure(const pde_wound_input *in, void *work, size_t work_bytes,
                      pde_wound_metrics *out)
{
    if (out == NULL) {
        return PDE_EINVAL;
    }
    wlayout L;
    size_t need = 0;
    int err = size_of(in, &L, &need);
    if (err) {
        return err;
    }
    if (work == NULL || work_bytes < need) {
        return PDE_ENOSPC;
    }
    pde_wound__arena a = {work, 0, work_bytes};
    wspace w;
    carve(&a, &L, &w);

    int m = 0;
    pde_real parea = PDE_R(0);
    err = pde_wound__prepare(in->margin_xy, in->margin_n, w.poly, &m, &parea);
    if (err) {
        return err;
    }
    pde_wound_metrics M;
    pde_memset(&M, 0, sizeof(M));
    wsum S;
    pde_memset(&S, 0, sizeof(S));
    cand cands[N_CAND];
    int ncand = 0;

    int nn = L.ncells + 1;
    wnode *top = w.rows, *bot = w.rows + nn;
    load_row(in, &L, w.poly, m, L.ry0, w.wind, top);
    const pde_real tiny = PDE_R(64) * PDE_REAL_EPS;
    for (int r = 0; r < L.nrows; r++) {
        int Y = L.ry0 + r;
        load_row(in, &L, w.poly, m, Y + 1, w.wind, bot);
        pde_wound__cover_row(w.poly, m, PDE_R(1), (pde_real)L.cx0, (pde_real)Y, L.ncells, w.areaA,
                             w.areaB, w.scr);
        wsum R;
        pde_memset(&R, 0, sizeof(R));
        for (int c = 0; c < L.ncells; c++) {
            pde_real fa = pde_fmin(PDE_R(2) * w.areaA[c], PDE_R(1));
            pde_real fb = pde_fmin(PDE_R(2) * w.areaB[c], PDE_R(1));
            if (fa > tiny) {
                err = do_triangle(fa, &top[c], &top[c + 1], &bot[c + 1], &R);
                if (err) {
                    return err;
                }
            }
            if (fb > tiny) {
                err = do_triangle(fb, &top[c], &bot[c + 1], &bot[c], &R);
                if (err) {
                    return err;
                }
            }
        }
        S.area += R.area;
        S.bed_area += R.bed_area;
        S.valid_area += R.valid_area;
        S.cover += R.cover;
        S.vdeep += R.vdeep;
        S.vraised += R.vraised;
        S.adeep += R.adeep;
        S.araised += R.araised;
        /* the top row is complete: its gradients and its deepest-point candidates */
        finish_row(top, nn, &S);
        for (int c = 0; c < nn; c++) {
            const wnode *nd = &top[c];
            if (nd->in && nd->bv && nd->lv && nd->nv) {
                pde_real d[3] = {nd->l[0] - nd->b[0], nd->l[1] - nd->b[1], nd->l[2] - nd->b[2]};
                cand_push(cands, &ncand, pde_wound__dot3(d, nd->n), L.cx0 + c, Y);
            }
        }
        wnode *t = top;
        top = bot;
        bot = t;
    }
    finish_row(top, nn, &S);
    for (int c = 0; c < nn; c++) {
        const wnode *nd = &top[c];
        if (nd->in && nd->bv && nd->lv && nd->nv) {
            pde_real d[3] = {nd->l[0] - nd->b[0], nd->l[1] - nd->b[1], nd->l[2] - nd->b[2]};
            cand_push(cands, &ncand, pde_wound__dot3(d, nd->n), L.cx0 + c, L.ry0 + L.nrows);
        }
    }
    if (!(S.area > PDE_R(0))) {
        return PDE_EDEGEN;
    }
    pde_real vf = S.valid_area / S.area;
    pde_real minv = in->min_valid_fraction > PDE_R(0) ? in->min_valid_fraction : PDE_R(0.5);
    if (!(vf >= minv) || !(S.valid_area > PDE_R(0))) {
        return PDE_EEMPTY;
    }

    /* the lifted margin */
    mctx mc = {in, w.pts, w.gap, 0, L.npts};
    int np = 0;
    err = pde_wound__walk(w.poly, m, margin_emit, &mc, &np);
    if (err) {
        return err;
    }
    pde_real gpos, gneg, pperim;
    err = margin_figures(w.pts, w.gap, np, w.blk, &M, &gpos, &gneg, &pperim);
    if (err) {
        return err;
    }

    /* the deepest point, along the lid's normal */
    pde_real maxd = PDE_R(0), maxd_sd = PDE_R(0);
    for (int k = 0; k < ncand; k++) {
        pde_real B[3];
        if (!pde_wound__get(&in->bed, cands[k].i, cands[k].j, B)) {
            continue;
        }
        pde_real d = normal_depth(&in->lid, B, cands[k].i, cands[k].j, cands[k].d);
        if (k == 0 || d > maxd) {
            maxd = d;
            M.deepest_px[0] = (pde_real)cands[k].i;
            M.deepest_px[1] = (pde_real)cands[k].j;
            for (int c = 0; c < 3; c++) {
                M.deepest_xyz[c] = B[c];
            }
            pde_real sig = PDE_R(0), qn = PDE_R(1);
            if (in->bed_sigma.data != NULL) {
                pde_real s = in->bed_sigma.data[(size_t)cands[k].j * (size_t)in->bed_sigma.stride +
                                                (size_t)cands[k].i];
                sig = pde_isfinite(s) && s > PDE_R(0) ? s : PDE_R(0);
            }
            pde_real nl[3], L3[3], pu[3], pv[3];
            if (lid_bilinear(&in->lid, (pde_real)cands[k].i, (pde_real)cands[k].j, L3, pu, pv)) {
                pde_wound__cross3(pu, pv, nl);
                pde_real ln = pde_wound__norm3(nl);
                pde_real ray[3] = {B[0] / B[2], B[1] / B[2], PDE_R(1)};
                qn = ln > PDE_R(0) ? pde_fabs(pde_wound__dot3(ray, nl)) / ln : PDE_R(1);
            }
            maxd_sd = pde_sqrt(sig * sig * qn * qn + in->lid_sd_mm * in->lid_sd_mm);
        }
    }
    maxd = pde_fmax(maxd, PDE_R(0));
    int apx[2];
    pde_real amax, asd;
    if (L.depth_r > 0 && averaged_depth(in, &L, w.poly, m, &w, &amax, &asd, apx)) {
        pde_real Bp[3];
        maxd = amax;
        maxd_sd = asd;
        M.deepest_px[0] = (pde_real)apx[0];
        M.deepest_px[1] = (pde_real)apx[1];
        size_t kb = pde_wound__off(&in->bed, apx[0], apx[1]);
        Bp[0] = in->bed.x[kb];
        Bp[1] = in->bed.y[kb];
        Bp[2] = in->bed.z[kb];
        for (int c = 0; c < 3; c++) {
            M.deepest_xyz[c] = Bp[c];
        }
    }

    /* missing bed: mean-depth fill, counted in full in the volume's sd */
    pde_real scale = S.area / S.valid_area;
    pde_real vd = S.vdeep * scale, vr = S.vraised * scale;
    pde_real fill_d = vd - S.vdeep, fill_r = vr - S.vraised;
    pde_real corr = in->noise_corr_px > PDE_R(1) ? in->noise_corr_px : PDE_R(1);
    pde_real msd = in->margin_sd_mm > PDE_R(0) ? in->margin_sd_mm : PDE_R(0);
    pde_real lsd = in->lid_sd_mm > PDE_R(0) ? in->lid_sd_mm : PDE_R(0);

    M.value.area_mm2 = S.area;
    M.value.bed_area_mm2 = S.bed_area * scale;
    M.value.volume_mm3 = vd;
    M.value.raised_volume_mm3 = vr;
    M.value.max_depth_mm = maxd;
    pde_metrics_derive(&M.value);

    /* the trace's errors correlated over margin_corr_mm: P / l independent stretches */
    pde_real fc = PDE_R(1);
    if (in->margin_corr_mm > PDE_R(0) && in->margin_corr_mm < M.value.perimeter_mm) {
        fc = pde_sqrt(in->margin_corr_mm / M.value.perimeter_mm);
    }
    pde_real lw = fc < PDE_R(1) ? PDE_R(1.41421356237309504880) : PDE_R(2);
    msd *= fc;
    M.sd.area_mm2 = msd * M.value.perimeter_mm;
    M.sd.projected_area_mm2 = msd * pperim;
    M.sd.bed_area_mm2 = msd * M.value.perimeter_mm;
    M.sd.volume_mm3 = hyp(pde_sqrt(corr * S.var_d), lsd * S.adeep, msd * gpos, fill_d);
    M.sd.raised_volume_mm3 = hyp(pde_sqrt(corr * S.var_r), lsd * S.araised, msd * gneg, fill_r);
    M.sd.max_depth_mm = maxd_sd;
    M.sd.mean_depth_mm = hyp(M.sd.volume_mm3 / S.area,
                             M.value.volume_mm3 * M.sd.area_mm2 / (S.area * S.area), PDE_R(0),
                             PDE_R(0));
    M.sd.perimeter_mm = PDE_TWO_PI * msd;
    M.sd.length_mm = lw * msd / fc;
    M.sd.width_mm = lw * msd / fc;
    M.valid_fraction = vf;
    M.coverage_px = S.cover;
    *out = M;
    return 0;
}
