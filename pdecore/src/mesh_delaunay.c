/*
 * Delaunay triangulation of scattered points (pdecore/mesh.h): coordinates snapped to
 * a dyadic integer grid, exact integer predicates, biased randomized insertion order
 * along a Hilbert curve, visibility walk, Bowyer-Watson cavities with ghost triangles.
 */
#include "pdecore/mesh.h"

/* ---- exact predicates -------------------------------------------------------------- */

/* Snapped coordinates lie in [0, 2^30 + 1], so every difference fits an int32_t, the
 * orientation determinant an int64_t (< 2^62), the lifted terms of the in-circle
 * determinant (squared lengths and 2x2 minors) int64_t (< 2^62) and the in-circle
 * determinant itself 128 bits (< 2^126). */

static inline int64_t orient_det(int32_t ax, int32_t ay, int32_t bx, int32_t by,
                                 int32_t cx, int32_t cy)
{
    return (int64_t)(bx - ax) * (int64_t)(cy - ay) - (int64_t)(by - ay) * (int64_t)(cx - ax);
}

#if defined(__SIZEOF_INT128__)
typedef __int128 wide;
static inline wide wide_mul(int64_t a, int64_t b) { return (wide)a * (wide)b; }
static inline wide wide_add(wide a, wide b) { return a + b; }
static inline int wide_sign(wide a) { return (a > 0) - (a < 0); }
#else
/* Two's complement 128-bit integer from 64-bit halves, for 32-bit targets. */
typedef struct wide { uint64_t hi, lo; } wide;

static inline wide wide_mul(int64_t a, int64_t b)
{
    bool neg = (a < 0) != (b < 0);
    uint64_t ua = a < 0 ? (uint64_t)0 - (uint64_t)a : (uint64_t)a;
    uint64_t ub = b < 0 ? (uint64_t)0 - (uint64_t)b : (uint64_t)b;
    uint64_t a0 = ua & 0xffffffffu, a1 = ua >> 32;
    uint64_t b0 = ub & 0xffffffffu, b1 = ub >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
    wide r;
    r.lo = (p00 & 0xffffffffu) | (mid << 32);
    r.hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
    if (neg) {
        r.lo = ~r.lo + 1u;
        r.hi = ~r.hi + (r.lo == 0u ? 1u : 0u);
    }
    return r;
}

static inline wide wide_add(wide a, wide b)
{
    wide r;
    r.lo = a.lo + b.lo;
    r.hi = a.hi + b.hi + (r.lo < a.lo ? 1u : 0u);
    return r;
}

static inline int wide_sign(wide a)
{
    if ((a.hi >> 63) != 0u) {
        return -1;
    }
    return (a.hi | a.lo) != 0u ? 1 : 0;
}
#endif

static inline int incircle_sign(int32_t ax, int32_t ay, int32_t bx, int32_t by,
                                int32_t cx, int32_t cy, int32_t dx, int32_t dy)
{
    int32_t adx = ax - dx, ady = ay - dy;
    int32_t bdx = bx - dx, bdy = by - dy;
    int32_t cdx = cx - dx, cdy = cy - dy;
    int64_t alift = (int64_t)adx * adx + (int64_t)ady * ady;
    int64_t blift = (int64_t)bdx * bdx + (int64_t)bdy * bdy;
    int64_t clift = (int64_t)cdx * cdx + (int64_t)cdy * cdy;
    int64_t bc = (int64_t)bdx * cdy - (int64_t)cdx * bdy;
    int64_t ca = (int64_t)cdx * ady - (int64_t)adx * cdy;
    int64_t ab = (int64_t)adx * bdy - (int64_t)bdx * ady;
    wide det = wide_add(wide_add(wide_mul(alift, bc), wide_mul(blift, ca)),
                        wide_mul(clift, ab));
    return wide_sign(det);
}

int pde_mesh_orient(const int32_t a[2], const int32_t b[2], const int32_t c[2])
{
    int64_t d = orient_det(a[0], a[1], b[0], b[1], c[0], c[1]);
    return (d > 0) - (d < 0);
}

int pde_mesh_incircle(const int32_t a[2], const int32_t b[2], const int32_t c[2],
                      const int32_t d[2])
{
    return incircle_sign(a[0], a[1], b[0], b[1], c[0], c[1], d[0], d[1]);
}

/* ---- workspace ---------------------------------------------------------------------- */

#define SNAP_BITS 30
#define RADIX_BITS 9
#define INDEX_BITS 28
#define BRIO_ROUNDS 15          /* rounds take 4 key bits */
#define MARK ((int32_t)1 << 30) /* on v[3t]: slot t is in the current cavity */

typedef struct layout {
    size_t hist, xy, order;           /* whole call */
    size_t keys, tmp;                 /* sort phase */
    size_t cav, bnd, vstart;          /* insertion phase, over the sort's memory */
    size_t total;
} layout;

static int tri_capacity(int n)
{
    return n < 3 ? 4 : 2 * n - 2;
}

static bool make_layout(int n, layout *l)
{
    if (n < 1 || n > PDE_MESH_MAX_POINTS) {
        return false;
    }
    uint64_t un = (uint64_t)n, cap = (uint64_t)tri_capacity(n);
    uint64_t off = 0;
#define PUT(field, bytes) do { l->field = (size_t)off; \
        off += ((uint64_t)(bytes) + (PDE_ALIGN - 1u)) & ~(uint64_t)(PDE_ALIGN - 1u); } while (0)
    PUT(hist, (1u << RADIX_BITS) * sizeof(uint32_t));
    PUT(xy, 2u * un * sizeof(int32_t));
    PUT(order, un * sizeof(int32_t));
    uint64_t phase = off;
    PUT(keys, un * sizeof(uint64_t));
    PUT(tmp, un * sizeof(uint64_t));
    uint64_t sort_end = off;
    off = phase;
    PUT(cav, cap * sizeof(int32_t));
    PUT(bnd, (cap + 2u) * sizeof(int32_t));
    PUT(vstart, (un + 1u) * sizeof(int32_t));
#undef PUT
    if (sort_end > off) {
        off = sort_end;
    }
    if (off > (uint64_t)SIZE_MAX) {
        return false;
    }
    l->total = (size_t)off;
    return true;
}

size_t pde_mesh_delaunay_workspace_size(int n)
{
    layout l;
    return make_layout(n, &l) ? l.total : 0;
}

int pde_mesh_delaunay_max_points(size_t bytes)
{
    int lo = 0, hi = PDE_MESH_MAX_POINTS;
    while (lo < hi) {   /* the size grows with n: bisect for the last n that fits */
        int mid = lo + (hi - lo + 1) / 2;
        size_t need = pde_mesh_delaunay_workspace_size(mid);
        if (need != 0 && need <= bytes) {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    return lo;
}

int pde_mesh_delaunay_capacity(int n)
{
    if (n < 1 || n > PDE_MESH_MAX_POINTS) {
        return 0;
    }
    return tri_capacity(n);
}

/* ---- snapping ------------------------------------------------------------------------ */

/* 2^e as nbig factors `big` and one `rem`, each within [2^-60, 2^60] and all on the
 * same side of 1, so that x * 2^e is exact whenever |x * 2^e| < 2^62 (the magnitude
 * moves monotonically towards the result: no intermediate overflow, and underflow only
 * where the result rounds to 0 anyway). */
typedef struct pow2 {
    int nbig;
    pde_real big, rem;
} pow2;

static pow2 make_pow2(int e)
{
    pow2 f;
    f.nbig = 0;
    f.big = e > 0 ? PDE_R(1152921504606846976.0) : PDE_R(8.67361737988403547206e-19);
    while (e > 60 || e < -60) {
        f.nbig++;
        e += e > 0 ? -60 : 60;
    }
    f.rem = PDE_R(1);
    for (; e > 0; e--) {
        f.rem *= PDE_R(2);
    }
    for (; e < 0; e++) {
        f.rem *= PDE_R(0.5);
    }
    return f;
}

static inline pde_real apply_pow2(pde_real x, const pow2 *f)
{
    for (int i = 0; i < f->nbig; i++) {
        x *= f->big;
    }
    return x * f->rem;
}

/* Round half away from zero of |x| < 2^63 (exact: the fraction x - trunc(x) is exact). */
static inline int64_t round_i64(pde_real x)
{
    int64_t t = (int64_t)x;
    pde_real frac = x - (pde_real)t;
    if (frac >= PDE_R(0.5)) {
        t++;
    } else if (frac <= PDE_R(-0.5)) {
        t--;
    }
    return t;
}

typedef struct snap {
    int e;
    int64_t ox, oy;
    pow2 f;
} snap;

/* bounding box, finiteness, and the snap exponent and origin */
static int snap_plan(const pde_real *x, const pde_real *y, int stride, int n, snap *s)
{
    pde_real xmin = x[0], xmax = x[0], ymin = y[0], ymax = y[0];
    for (int i = 0; i < n; i++) {
        pde_real xi = x[(size_t)i * (size_t)stride], yi = y[(size_t)i * (size_t)stride];
        if (!pde_isfinite(xi) || !pde_isfinite(yi)) {
            return PDE_EDOM;
        }
        xmin = pde_fmin(xmin, xi);
        xmax = pde_fmax(xmax, xi);
        ymin = pde_fmin(ymin, yi);
        ymax = pde_fmax(ymax, yi);
    }
    pde_real span = pde_fmax(xmax - xmin, ymax - ymin);
    pde_real amax = pde_fmax(pde_fmax(pde_fabs(xmin), pde_fabs(xmax)),
                             pde_fmax(pde_fabs(ymin), pde_fabs(ymax)));
    if (!pde_isfinite(span)) {
        return PDE_ERANGE;
    }
    const pde_real top = PDE_R(1073741824.0);              /* 2^30 */
    const pde_real amax_lim = PDE_R(4611686018427387904.0); /* 2^62 */
    int e = 0;
    if (span > PDE_R(0)) {
        pde_real t = span;
        while (t > top) {
            t *= PDE_R(0.5);
            e--;
        }
        while (t * PDE_R(2) <= top) {
            t *= PDE_R(2);
            e++;
        }
    }
    for (;;) {
        s->f = make_pow2(e);
        if (apply_pow2(amax, &s->f) < amax_lim) {
            break;
        }
        e--;
    }
    s->e = e;
    s->ox = round_i64(apply_pow2(xmin, &s->f));
    s->oy = round_i64(apply_pow2(ymin, &s->f));
    return 0;
}

static inline void snap_point(const snap *s, pde_real x, pde_real y, int32_t *out)
{
    out[0] = (int32_t)(round_i64(apply_pow2(x, &s->f)) - s->ox);
    out[1] = (int32_t)(round_i64(apply_pow2(y, &s->f)) - s->oy);
}

/* ---- insertion order: BRIO rounds, Hilbert order within a round ------------------------- */

static inline uint32_t xorshift(uint32_t *s)
{
    uint32_t v = *s;
    v ^= v << 13;
    v ^= v >> 17;
    v ^= v << 5;
    *s = v;
    return v;
}

/* Position of (x, y), `levels` bits each, along the Hilbert curve of their square. */
static uint32_t hilbert(uint32_t x, uint32_t y, int levels)
{
    uint32_t d = 0;
    for (uint32_t s = 1u << (levels - 1); s > 0u; s >>= 1) {
        uint32_t rx = (x & s) ? 1u : 0u;
        uint32_t ry = (y & s) ? 1u : 0u;
        d += s * s * ((3u * rx) ^ ry);
        /* rotate the lower bits into the sub-square's frame (branch-free) */
        uint32_t flip = (0u - (rx & (ry ^ 1u))) & (s - 1u);
        x ^= flip;
        y ^= flip;
        uint32_t swap = (0u - (ry ^ 1u)) & (x ^ y);
        x ^= swap;
        y ^= swap;
    }
    return d;
}

static void brio_order(const int32_t *xy, int n, uint64_t *keys, uint64_t *tmp,
                       uint32_t *hist, int32_t *order)
{
    /* enough Hilbert cells for about 4 points per cell at most */
    int levels = 1;
    while (levels < 16 && ((uint64_t)1 << (2 * levels)) < 4u * (uint64_t)n) {
        levels++;
    }
    uint32_t cmax = (1u << levels) - 1u;
    uint32_t rng = 0x9e3779b9u;
    for (int i = 0; i < n; i++) {
        /* round BRIO_ROUNDS takes about half the points, the one before a quarter... */
        uint32_t r = xorshift(&rng);
        uint32_t k = 0;
        while ((r & 1u) && k < BRIO_ROUNDS) {
            r >>= 1;
            k++;
        }
        uint32_t hx = (uint32_t)xy[2 * i] >> (SNAP_BITS - levels);
        uint32_t hy = (uint32_t)xy[2 * i + 1] >> (SNAP_BITS - levels);
        hx = hx > cmax ? cmax : hx;
        hy = hy > cmax ? cmax : hy;
        uint64_t key = ((uint64_t)(BRIO_ROUNDS - k) << (2 * levels)) | hilbert(hx, hy, levels);
        keys[i] = (key << INDEX_BITS) | (uint64_t)i;
    }
    /* LSD radix sort on the key bits (stable, so equal keys keep index order) */
    int key_bits = 4 + 2 * levels;
    uint64_t *src = keys, *dst = tmp;
    for (int shift = INDEX_BITS; shift < INDEX_BITS + key_bits; shift += RADIX_BITS) {
        uint32_t mask = (1u << RADIX_BITS) - 1u;
        for (uint32_t b = 0; b <= mask; b++) {
            hist[b] = 0;
        }
        for (int i = 0; i < n; i++) {
            hist[(uint32_t)(src[i] >> shift) & mask]++;
        }
        uint32_t sum = 0;
        for (uint32_t b = 0; b <= mask; b++) {
            uint32_t c = hist[b];
            hist[b] = sum;
            sum += c;
        }
        for (int i = 0; i < n; i++) {
            dst[hist[(uint32_t)(src[i] >> shift) & mask]++] = src[i];
        }
        uint64_t *t = src;
        src = dst;
        dst = t;
    }
    for (int i = 0; i < n; i++) {
        order[i] = (int32_t)(src[i] & (((uint64_t)1 << INDEX_BITS) - 1u));
    }
}

/* ---- the triangulation ------------------------------------------------------------------ */

/* Vertices are numbered in insertion order inside (k for the k-th point of `order`), so
 * that points near each other in space are near each other in memory; the vertex at
 * infinity of the ghost triangles is number n. */
typedef struct dt {
    int32_t *v;          /* 3 vertices per slot; MARK set on v[3t] while t is in the cavity */
    int32_t *adj;        /* 3 twin half-edges per slot */
    const int32_t *xy;   /* snapped coordinates, interleaved, in internal numbering */
    int32_t *cav;        /* cavity triangles of the current insertion */
    int32_t *bnd;        /* outer half-edges of the cavity's boundary */
    int32_t *vstart;     /* per vertex: new triangle whose edge 0 starts there */
    int n, ntri, cap;
    int ghost;           /* = n */
    int last;            /* a real triangle next to the last inserted point */
    uint32_t rng;
} dt;

static const int8_t next3[3] = { 1, 2, 0 };

static inline int hnext(int h)
{
    return h - h % 3 + next3[h % 3];
}

static inline bool is_ghost(const dt *d, int t)
{
    const int32_t *v = d->v + 3 * t;
    return v[0] == d->ghost || v[1] == d->ghost || v[2] == d->ghost;
}

static inline int64_t orient_v(const dt *d, int a, int b, int c)
{
    const int32_t *xy = d->xy;
    return orient_det(xy[2 * a], xy[2 * a + 1], xy[2 * b], xy[2 * b + 1], xy[2 * c],
                      xy[2 * c + 1]);
}

static inline bool same_point(const dt *d, int a, int b)
{
    return d->xy[2 * a] == d->xy[2 * b] && d->xy[2 * a + 1] == d->xy[2 * b + 1];
}

/* p conflicts with the ghost triangle over hull edge a -> b (outside on its left): p is
 * strictly outside that edge, or on the open segment ab. */
static bool ghost_conflict(const dt *d, int a, int b, int p)
{
    int64_t o = orient_v(d, a, b, p);
    if (o != 0) {
        return o > 0;
    }
    const int32_t *xy = d->xy;
    int64_t pax = xy[2 * p] - xy[2 * a], pay = xy[2 * p + 1] - xy[2 * a + 1];
    int64_t pbx = xy[2 * p] - xy[2 * b], pby = xy[2 * p + 1] - xy[2 * b + 1];
    int64_t abx = xy[2 * b] - xy[2 * a], aby = xy[2 * b + 1] - xy[2 * a + 1];
    return pax * abx + pay * aby > 0 && -(pbx * abx + pby * aby) > 0;
}

static bool conflict(const dt *d, int t, int p)
{
    const int32_t *v = d->v + 3 * t;
    if (v[2] == d->ghost) {
        return ghost_conflict(d, v[0], v[1], p);
    }
    if (v[0] == d->ghost) {
        return ghost_conflict(d, v[1], v[2], p);
    }
    if (v[1] == d->ghost) {
        return ghost_conflict(d, v[2], v[0], p);
    }
    const int32_t *xy = d->xy;
    return incircle_sign(xy[2 * v[0]], xy[2 * v[0] + 1], xy[2 * v[1]], xy[2 * v[1] + 1],
                         xy[2 * v[2]], xy[2 * v[2] + 1], xy[2 * p], xy[2 * p + 1]) > 0;
}

/* A triangle in conflict with p found by a scan, for the (never observed) case of a
 * walk that does not end. Returns -1 - v when p duplicates vertex v. */
static int locate_scan(const dt *d, int p)
{
    for (int t = 0; t < d->ntri; t++) {
        if (is_ghost(d, t)) {
            continue;
        }
        const int32_t *v = d->v + 3 * t;
        if (orient_v(d, v[0], v[1], p) >= 0 && orient_v(d, v[1], v[2], p) >= 0 &&
            orient_v(d, v[2], v[0], p) >= 0) {
            for (int k = 0; k < 3; k++) {
                if (same_point(d, v[k], p)) {
                    return -1 - v[k];
                }
            }
            return t;
        }
    }
    for (int t = 0; t < d->ntri; t++) {
        if (is_ghost(d, t) && conflict(d, t, p)) {
            return t;
        }
    }
    return 0; /* unreachable for a valid triangulation */
}

/* Visibility walk from d->last: the real triangle whose closure holds p, or the ghost
 * triangle entered when p is outside the hull. Returns -1 - v when p duplicates v. */
static int locate(dt *d, int p)
{
    int t = d->last;
    int came = -1;
    long steps = 0, limit = 4L * d->ntri + 64;
    for (;;) {
        const int32_t *v = d->v + 3 * t;
        int k0 = (int)((xorshift(&d->rng) >> 8) % 3u);
        int moved = 0;
        for (int j = 0; j < 3; j++) {
            int k = k0 + j >= 3 ? k0 + j - 3 : k0 + j;
            int h = 3 * t + k;
            if (h == came) {
                continue;
            }
            if (orient_v(d, v[k], v[next3[k]], p) < 0) {
                came = d->adj[h];
                t = came / 3;
                moved = 1;
                break;
            }
        }
        if (!moved) {
            break;
        }
        if (is_ghost(d, t)) {
            return t;
        }
        if (++steps > limit) {
            return locate_scan(d, p);
        }
    }
    const int32_t *v = d->v + 3 * t;
    for (int k = 0; k < 3; k++) {
        if (same_point(d, v[k], p)) {
            return -1 - v[k];
        }
    }
    return t;
}

/* Bowyer-Watson: remove the triangles in conflict with p (a connected, star-shaped
 * cavity containing t0) and connect p to the cavity's boundary. */
static int insert(dt *d, int p, int t0)
{
    int ncav = 0, nb = 0;
    d->cav[ncav++] = t0;
    d->v[3 * t0] |= MARK;
    for (int q = 0; q < ncav; q++) {
        int t = d->cav[q];
        for (int k = 0; k < 3; k++) {
            int h2 = d->adj[3 * t + k];
            int t2 = h2 / 3;
            if (d->v[3 * t2] & MARK) {
                continue;
            }
            if (conflict(d, t2, p)) {
                d->v[3 * t2] |= MARK;
                d->cav[ncav++] = t2;
            } else {
                if (nb >= d->cap) {
                    return PDE_EUNSUP;
                }
                d->bnd[nb++] = h2;
            }
        }
    }
    /* a disk of ncav triangles has ncav + 2 boundary edges; anything else would be a
     * defect of the predicates (never observed: they are exact) */
    if (nb != ncav + 2 || d->ntri + 2 > d->cap) {
        return PDE_EUNSUP;
    }
    for (int i = 0; i < nb; i++) {
        int s = i < ncav ? d->cav[i] : d->ntri + (i - ncav);
        int ho = d->bnd[i];
        int32_t a = d->v[hnext(ho)], b = d->v[ho];   /* outer slots carry no MARK */
        d->v[3 * s] = a;
        d->v[3 * s + 1] = b;
        d->v[3 * s + 2] = p;
        d->adj[3 * s] = ho;
        d->adj[ho] = 3 * s;
        d->vstart[a] = s;
        if (a != d->ghost && b != d->ghost) {
            d->last = s;
        }
    }
    for (int i = 0; i < nb; i++) {
        int s = i < ncav ? d->cav[i] : d->ntri + (i - ncav);
        int s2 = d->vstart[d->v[3 * s + 1]];
        d->adj[3 * s + 1] = 3 * s2 + 2;
        d->adj[3 * s2 + 2] = 3 * s + 1;
    }
    d->ntri += 2;
    return 0;
}

static void start_triangle(dt *d, int p0, int p1, int p2)
{
    if (orient_v(d, p0, p1, p2) < 0) {
        int t = p1;
        p1 = p2;
        p2 = t;
    }
    static const int32_t adj0[12] = { 3, 6, 9, 0, 11, 7, 1, 5, 10, 2, 8, 4 };
    int32_t g = d->ghost;
    int32_t v0[12] = { p0, p1, p2, p1, p0, g, p2, p1, g, p0, p2, g };
    for (int i = 0; i < 12; i++) {
        d->v[i] = v0[i];
        d->adj[i] = adj0[i];
    }
    d->ntri = 4;
    d->last = 0;
}

int pde_mesh_delaunay(const pde_real *x, const pde_real *y, int stride, int n,
                      int32_t *tri, int32_t *adj, int cap, int32_t *vmap,
                      void *work, size_t work_bytes, pde_mesh_delaunay_info *info)
{
    if (x == NULL || y == NULL || tri == NULL || adj == NULL || work == NULL || stride < 1 ||
        n < 1 || n > PDE_MESH_MAX_POINTS) {
        return PDE_EINVAL;
    }
    layout l;
    if (!make_layout(n, &l)) {
        return PDE_EINVAL;
    }
    if (cap < tri_capacity(n) || work_bytes < l.total) {
        return PDE_ENOSPC;
    }
    uint8_t *base = (uint8_t *)work;
    int32_t *xy = (int32_t *)(void *)(base + l.xy);
    int32_t *order = (int32_t *)(void *)(base + l.order);
    snap s;
    int err = snap_plan(x, y, stride, n, &s);
    if (err) {
        return err;
    }
    for (int i = 0; i < n; i++) {
        size_t k = (size_t)i * (size_t)stride;
        snap_point(&s, x[k], y[k], xy + 2 * i);
    }
    dt d;
    d.xy = xy;
    d.n = n;
    d.ghost = n;
    /* the first triangle, found in input order before anything is written */
    int p0 = 0, p1 = -1, p2 = -1;
    for (int i = 1; i < n && p1 < 0; i++) {
        if (!same_point(&d, 0, i)) {
            p1 = i;
        }
    }
    for (int i = p1 + 1; p1 >= 0 && i < n && p2 < 0; i++) {
        if (orient_v(&d, p0, p1, i) != 0) {
            p2 = i;
        }
    }
    if (p2 < 0) {
        if (info != NULL) {
            pde_memset(info, 0, sizeof *info);
            info->dim = p1 < 0 ? 0 : 1;
            info->nverts = p1 < 0 ? 1 : 2;
            info->snap_exp = s.e;
            info->snap_ox = s.ox;
            info->snap_oy = s.oy;
        }
        return PDE_EDEGEN;
    }
    brio_order(xy, n, (uint64_t *)(void *)(base + l.keys), (uint64_t *)(void *)(base + l.tmp),
               (uint32_t *)(void *)(base + l.hist), order);
    /* renumber: coordinates in insertion order, and the first triangle's numbers */
    int q0 = -1, q1 = -1, q2 = -1;
    for (int k = 0; k < n; k++) {
        int i = order[k];
        size_t o = (size_t)i * (size_t)stride;
        snap_point(&s, x[o], y[o], xy + 2 * k);
        q0 = i == p0 ? k : q0;
        q1 = i == p1 ? k : q1;
        q2 = i == p2 ? k : q2;
    }

    d.v = tri;
    d.adj = adj;
    d.cav = (int32_t *)(void *)(base + l.cav);
    d.bnd = (int32_t *)(void *)(base + l.bnd);
    d.vstart = (int32_t *)(void *)(base + l.vstart);
    d.cap = tri_capacity(n);
    d.rng = 0x2545f491u;
    start_triangle(&d, q0, q1, q2);
    if (vmap != NULL) {
        vmap[p0] = p0;
        vmap[p1] = p1;
        vmap[p2] = p2;
    }
    int nverts = 3;
    for (int k = 0; k < n; k++) {
        if (k == q0 || k == q1 || k == q2) {
            continue;
        }
        int t = locate(&d, k);
        if (t < 0) {
            if (vmap != NULL) {
                vmap[order[k]] = order[-1 - t];
            }
            continue;
        }
        err = insert(&d, k, t);
        if (err) {
            return err;
        }
        if (vmap != NULL) {
            vmap[order[k]] = order[k];
        }
        nverts++;
    }

    /* drop the ghosts and return to input numbering, in place (a triangle only moves
     * down) */
    int32_t *newidx = d.cav;
    int nreal = 0;
    for (int t = 0; t < d.ntri; t++) {
        newidx[t] = is_ghost(&d, t) ? -1 : nreal++;
    }
    for (int t = 0; t < d.ntri; t++) {
        int nt = newidx[t];
        if (nt < 0) {
            continue;
        }
        int32_t vv[3], aa[3];
        for (int k = 0; k < 3; k++) {
            vv[k] = order[tri[3 * t + k]];
            int h2 = adj[3 * t + k];
            int t2 = newidx[h2 / 3];
            aa[k] = t2 < 0 ? -1 : 3 * t2 + h2 % 3;
        }
        for (int k = 0; k < 3; k++) {
            tri[3 * nt + k] = vv[k];
            adj[3 * nt + k] = aa[k];
        }
    }
    if (info != NULL) {
        info->ntri = nreal;
        info->nhull = d.ntri - nreal;
        info->nverts = nverts;
        info->dim = 2;
        info->snap_exp = s.e;
        info->snap_ox = s.ox;
        info->snap_oy = s.oy;
    }
    return 0;
}
