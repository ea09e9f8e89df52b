/*
 * pdecore/lid: the lid (pde_lid_build): the skin annulus' robust fit, the ring clamp
 * (or local planes), the coarse-then-fine biharmonic solve and the rays.
 */
#include "lid_internal.h"
#include "pdecore/fit.h"
#include "pdecore/linalg.h"

enum { SKIN_DEG = 4, SKIN_NT = 15, SKIN_SECTORS = 8, SKIN_SOLVES = 4, SKIN_ROW_STEP = 2 };

static size_t box_area(const pde_lid_box *b)
{
    if (b->x1 < b->x0 || b->y1 < b->y0) {
        return 0;
    }
    return (size_t)(b->x1 - b->x0 + 1) * (size_t)(b->y1 - b->y0 + 1);
}

/* the sizes the build carves: every part is a bound for these masks */
typedef struct lid_plan {
    pde_lid_params q;
    pde_lid_box ann;       /* the annulus' window (empty without a fit) */
    size_t nlab;           /* box pixels */
    size_t nann, nsamp;    /* annulus window pixels, fit samples at most */
    int cw, ch;            /* the coarse grid at most (0: no coarse solve) */
    size_t solve_ws;       /* the grid's workspace bound */
    int plane_cap;         /* samples of a local plane */
    size_t bytes;
} lid_plan;

static int plan_of(const pde_lid_masks *m, const pde_lid_params *p, lid_plan *pl)
{
    pde_memset(pl, 0, sizeof(*pl));
    if (m == NULL || m->mask == NULL || m->gap == NULL || pde_lid__resolve(p, &pl->q) != 0 ||
        m->width < 2 || m->height < 2 || m->gap_px != pl->q.gap_px ||
        m->ring_px != pl->q.ring_px) {
        return PDE_EINVAL;
    }
    const pde_lid_params *q = &pl->q;
    pl->nlab = box_area(&m->box);
    int bw = m->box.x1 - m->box.x0 + 1, bh = m->box.y1 - m->box.y0 + 1;
    if (pl->nlab == 0) {
        bw = bh = 1;
    }
    pde_grid_inpaint_params gp;
    pde_grid_inpaint_defaults(&gp, PDE_GRID_BIHARMONIC);
    size_t fine = pde_grid_inpaint_workspace_bound(bw, bh, &gp);
    size_t coarse = 0;
    if (q->step > 1) {
        pl->cw = (bw - 1 + q->step - 1) / q->step + 1;
        pl->ch = (bh - 1 + q->step - 1) / q->step + 1;
        coarse = pde_grid_inpaint_workspace_bound(pl->cw, pl->ch, &gp);
    }
    pl->solve_ws = fine > coarse ? fine : coarse;
    size_t cn = (size_t)pl->cw * (size_t)pl->ch;
    size_t solve = pde_align_up(cn * sizeof(pde_real)) + pde_align_up(cn) + pde_align_up(pl->solve_ws);
    size_t fit = 0;
    if (q->skin_px > 0) {
        pde_lid__window(&m->margin, q->gap_px + q->skin_px, m->width, m->height, &pl->ann);
        pl->nann = box_area(&pl->ann);
        if (pl->nann > 0) {
            size_t aw = (size_t)(pl->ann.x1 - pl->ann.x0 + 1);
            size_t ah = (size_t)(pl->ann.y1 - pl->ann.y0 + 1);
            pl->nsamp = (ah + 1) / 2 * aw;
            fit = pde_align_up(pl->nann) + 3u * pde_align_up(pl->nsamp * sizeof(pde_real)) +
                  pde_fit_workspace_size((int)pl->nsamp);
        }
    }
    pl->plane_cap = (2 * q->ring_px + 1) * (2 * q->ring_px + 1);
    size_t plane = 4u * pde_align_up((size_t)pl->plane_cap * sizeof(pde_real));
    size_t region = solve > fit ? solve : fit;
    region = region > plane ? region : plane;
    pl->bytes = pde_align_up(pl->nlab) + region;
    return 0;
}

size_t pde_lid_workspace_size(const pde_lid_masks *m, const pde_lid_params *p)
{
    lid_plan pl;
    return plan_of(m, p, &pl) == 0 ? pl.bytes : 0;
}

/* ---- the skin annulus and its fit -------------------------------------------------------- */

/* The skin annulus in out (the window ab's pixels, rows aw apart): PDE_WOUND_RING where a
 * pixel is not INSIDE in inmask but within r pixels of it (Chebyshev, as
 * pde_wound_margin_mask), INSIDE inside, OUTSIDE else. */
static void skin_annulus(const uint8_t *inmask, int w, int r, const pde_lid_box *ab, uint8_t *out)
{
    const int x0 = ab->x0, y0 = ab->y0, x1 = ab->x1, y1 = ab->y1, aw = x1 - x0 + 1;
    enum { SRC = 3 }; /* inside, or within r along its row: a source for the columns */
    for (int j = y0; j <= y1; j++) {
        const uint8_t *in = inmask + (size_t)j * (size_t)w;
        uint8_t *o = out + (size_t)(j - y0) * (size_t)aw;
        int d = r + 1;
        for (int i = x0; i <= x1; i++) {
            d = in[i] == PDE_WOUND_INSIDE ? 0 : d + 1;
            o[i - x0] = in[i] == PDE_WOUND_INSIDE ? (uint8_t)PDE_WOUND_INSIDE
                        : d <= r                  ? (uint8_t)SRC
                                                  : (uint8_t)PDE_WOUND_OUTSIDE;
        }
        d = r + 1;
        for (int i = x1; i >= x0; i--) {
            d = in[i] == PDE_WOUND_INSIDE ? 0 : d + 1;
            if (d <= r && o[i - x0] == PDE_WOUND_OUTSIDE) {
                o[i - x0] = SRC;
            }
        }
    }
    /* columns: down, then up (where the sources become ring pixels once read) */
    for (int i = 0; i < aw; i++) {
        int d = r + 1;
        for (int j = 0; j <= y1 - y0; j++) {
            uint8_t *v = out + (size_t)j * (size_t)aw + (size_t)i;
            d = *v == PDE_WOUND_INSIDE || *v == SRC ? 0 : d + 1;
            if (d <= r && *v == PDE_WOUND_OUTSIDE) {
                *v = PDE_WOUND_RING;
            }
        }
        d = r + 1;
        for (int j = y1 - y0; j >= 0; j--) {
            uint8_t *v = out + (size_t)j * (size_t)aw + (size_t)i;
            d = *v == PDE_WOUND_INSIDE || *v == SRC ? 0 : d + 1;
            if (*v == SRC || (d <= r && *v == PDE_WOUND_OUTSIDE)) {
                *v = PDE_WOUND_RING;
            }
        }
    }
}

typedef struct skin_fit {
    bool ok;
    pde_real ic, jc, scale; /* u, v = (i - ic, j - jc) / scale */
    pde_fit_poly f;
} skin_fit;

/* Fits camera Z over the annulus' decoded skin past the gap (every second row, every
 * column) by pdecore/fit; f->ok is false when a sector is under-decoded, the fit fails
 * or keeps too few samples. */
static void fit_skin(const pde_lid_scan *s, const uint8_t *raw, const pde_lid_masks *m,
                     const lid_plan *pl, uint8_t *ann, pde_real *su, pde_real *sv, pde_real *sz,
                     void *fitw, skin_fit *f)
{
    const pde_lid_box *ab = &pl->ann;
    const int w = s->width, aw = ab->x1 - ab->x0 + 1;
    pde_memset(f, 0, sizeof(*f));
    skin_annulus(m->mask, w, pl->q.gap_px + pl->q.skin_px, ab, ann);
    f->ic = PDE_R(0.5) * (pde_real)(ab->x0 + ab->x1);
    f->jc = PDE_R(0.5) * (pde_real)(ab->y0 + ab->y1);
    f->scale = PDE_R(0.5) * (pde_real)pde_imax(ab->x1 - ab->x0, ab->y1 - ab->y0) + PDE_R(1);
    size_t sec_all[SKIN_SECTORS] = {0}, sec_ok[SKIN_SECTORS] = {0};
    for (int j = ab->y0; j <= ab->y1; j++) {
        const uint8_t *arow = ann + (size_t)(j - ab->y0) * (size_t)aw;
        for (int i = ab->x0; i <= ab->x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (arow[i - ab->x0] != PDE_WOUND_RING || m->gap[k] != PDE_WOUND_OUTSIDE) {
                continue;
            }
            pde_real a = pde_atan2((pde_real)j - f->jc, (pde_real)i - f->ic) + PDE_PI;
            int sc = (int)(a * ((pde_real)SKIN_SECTORS / PDE_TWO_PI));
            sc = sc < 0 ? 0 : sc >= SKIN_SECTORS ? SKIN_SECTORS - 1 : sc;
            sec_all[sc]++;
            sec_ok[sc] += raw[k] && pde_isfinite(s->z[k]);
        }
    }
    for (int sc = 0; sc < SKIN_SECTORS; sc++) {
        if (sec_all[sc] < 4 * SKIN_NT || 4 * sec_ok[sc] < sec_all[sc]) {
            return;
        }
    }
    int ns = 0;
    for (int j = ab->y0; j <= ab->y1; j += SKIN_ROW_STEP) {
        const uint8_t *arow = ann + (size_t)(j - ab->y0) * (size_t)aw;
        pde_real v = ((pde_real)j - f->jc) / f->scale;
        for (int i = ab->x0; i <= ab->x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (arow[i - ab->x0] != PDE_WOUND_RING || m->gap[k] != PDE_WOUND_OUTSIDE || !raw[k] ||
                !pde_isfinite(s->z[k])) {
                continue;
            }
            su[ns] = ((pde_real)i - f->ic) / f->scale;
            sv[ns] = v;
            sz[ns] = s->z[k];
            ns++;
        }
    }
    pde_fit_params fp = {SKIN_DEG, SKIN_SOLVES, PDE_R(0.02), PDE_R(0)};
    if (ns >= 16 * SKIN_NT &&
        pde_fit_robust(su, sv, sz, ns, &fp, &f->f, fitw, pde_fit_workspace_size(ns)) == 0 &&
        f->f.used >= 16 * SKIN_NT) {
        f->ok = true;
    }
}

/* The lid's clamping values: the skin surface at every clamping-ring pixel of the box. */
static void clamp_on_skin(const skin_fit *f, const pde_lid_masks *m, pde_real *out)
{
    const int w = m->width;
    for (int j = m->box.y0; j <= m->box.y1; j++) {
        pde_real pa[PDE_FIT_MAX_DEGREE + 1];
        bool have = false;
        for (int i = m->box.x0; i <= m->box.x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (m->mask[k] == PDE_WOUND_RING && m->gap[k] == PDE_WOUND_OUTSIDE) {
                if (!have) {
                    pde_fit_row(&f->f, ((pde_real)j - f->jc) / f->scale, pa);
                    have = true;
                }
                out[k] = pde_fit_eval_row(&f->f, pa, ((pde_real)i - f->ic) / f->scale);
            }
        }
    }
}

/* ---- local planes (no skin fit) ----------------------------------------------------------- */

/* z = a + b dx + c dy through the used samples, by the 3 x 3 normal equations
 * (pde_linalg_lu); false when they are singular or under 6 samples are used. */
static bool plane_fit(const pde_real *dx, const pde_real *dy, const pde_real *z,
                      const pde_real *use, int n, pde_real abc[3])
{
    pde_real A[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, b[3] = {0, 0, 0};
    int used = 0, piv[3];
    for (int q = 0; q < n; q++) {
        if (use[q] == PDE_R(0)) {
            continue;
        }
        pde_real r[3] = {PDE_R(1), dx[q], dy[q]};
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) {
                A[3 * i + j] += r[i] * r[j];
            }
            b[i] += r[i] * z[q];
        }
        used++;
    }
    if (used < 6 || pde_linalg_lu(3, A, 3, piv) != 0 ||
        pde_linalg_lu_solve(3, A, 3, piv, b, 1, 1) != 0) {
        return false;
    }
    abc[0] = b[0];
    abc[1] = b[1];
    abc[2] = b[2];
    return true;
}

/* At every clamping-ring pixel, the value at the pixel of a least-squares plane through
 * the valid skin samples within r, refitted once without those off it by more than
 * max(0.25 mm, 3 x its RMS); the raw sample stays where no plane can be fitted. */
static void ring_planes(const pde_lid_scan *s, const pde_lid_masks *m, int r, pde_real *dx,
                        pde_real *dy, pde_real *z, pde_real *use, pde_real *out)
{
    const int w = s->width, h = s->height;
    for (int j = m->box.y0; j <= m->box.y1; j++) {
        for (int i = m->box.x0; i <= m->box.x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (m->mask[k] != PDE_WOUND_RING || m->gap[k] != PDE_WOUND_OUTSIDE) {
                continue;
            }
            int n = 0;
            for (int ddy = -r; ddy <= r; ddy++) {
                int y = j + ddy;
                if (y < 0 || y >= h) {
                    continue;
                }
                for (int ddx = -r; ddx <= r; ddx++) {
                    int x = i + ddx;
                    if (x < 0 || x >= w) {
                        continue;
                    }
                    size_t q = (size_t)y * (size_t)w + (size_t)x;
                    if (m->mask[q] == PDE_WOUND_INSIDE || m->gap[q] != PDE_WOUND_OUTSIDE ||
                        !pde_isfinite(s->z[q])) {
                        continue;
                    }
                    dx[n] = (pde_real)ddx;
                    dy[n] = (pde_real)ddy;
                    z[n] = s->z[q];
                    use[n] = PDE_R(1);
                    n++;
                }
            }
            pde_real abc[3];
            if (!plane_fit(dx, dy, z, use, n, abc)) {
                continue;
            }
            pde_real ss = PDE_R(0);
            for (int q = 0; q < n; q++) {
                pde_real e = z[q] - (abc[0] + abc[1] * dx[q] + abc[2] * dy[q]);
                ss += e * e;
            }
            pde_real lim = pde_fmax(PDE_R(0.25), PDE_R(3) * pde_sqrt(ss / (pde_real)n));
            int kept = 0;
            for (int q = 0; q < n; q++) {
                bool in = pde_fabs(z[q] - (abc[0] + abc[1] * dx[q] + abc[2] * dy[q])) <= lim;
                use[q] = in ? PDE_R(1) : PDE_R(0);
                kept += in;
            }
            if (kept < n) {
                (void)plane_fit(dx, dy, z, use, n, abc);
            }
            out[k] = abc[0];
        }
    }
}

/* ---- the solve ----------------------------------------------------------------------------- */

static int inpaint(pde_real *data, int w, int h, int stride, uint8_t *label, int label_stride,
                   const pde_grid_inpaint_params *p, void *work, size_t work_bytes, pde_lid_info *info)
{
    pde_grid g = {data, w, h, stride, 1, label, label_stride};
    pde_grid_report rep;
    int rc = pde_grid_inpaint(&g, p, work, work_bytes, &rep);
    info->cycles = rep.cycles;
    info->rel_residual = rep.rel_residual;
    return rc == PDE_ECONV ? 0 : rc; /* the last iterate is written; a plate that close is the lid */
}

/* The biharmonic across the labels (lab: the box's, rows bw apart) on every step-th pixel
 * of the labels' box, interpolated back bilinearly; the fine solve when step is 1, the
 * coarse problem is refused or a pixel has no coarse values round it. */
static int solve_lid(const pde_lid_masks *m, const lid_plan *pl, pde_real *Z, uint8_t *lab,
                     uint8_t *region, pde_lid_info *info)
{
    const int w = m->width, step = pl->q.step;
    const pde_lid_box *b = &m->box;
    const int bw = b->x1 - b->x0 + 1, bh = b->y1 - b->y0 + 1;
    pde_real *Zb = Z + (size_t)b->y0 * (size_t)w + (size_t)b->x0;
    pde_grid_inpaint_params gp;
    pde_grid_inpaint_defaults(&gp, PDE_GRID_BIHARMONIC);
    size_t cn = (size_t)pl->cw * (size_t)pl->ch;
    pde_real *cz = (pde_real *)region;
    uint8_t *cl = region + pde_align_up(cn * sizeof(pde_real));
    void *ws = cl + pde_align_up(cn);
    if (step > 1) {
        int x0 = bw, y0 = bh, x1 = -1, y1 = -1;
        for (int j = 0; j < bh; j++) {
            const uint8_t *row = lab + (size_t)j * (size_t)bw;
            for (int i = 0; i < bw; i++) {
                if (row[i] != PDE_GRID_OUTSIDE) {
                    x0 = i < x0 ? i : x0;
                    x1 = i > x1 ? i : x1;
                    y0 = j < y0 ? j : y0;
                    y1 = j > y1 ? j : y1;
                }
            }
        }
        if (x1 < 0) {
            return 0;
        }
        int cw = (x1 - x0 + step - 1) / step + 1, ch = (y1 - y0 + step - 1) / step + 1;
        for (int J = 0; J < ch; J++) {
            for (int I = 0; I < cw; I++) {
                int x = x0 + step * I, y = y0 + step * J;
                size_t q = (size_t)J * (size_t)cw + (size_t)I;
                if (x >= bw || y >= bh) {
                    cl[q] = PDE_GRID_OUTSIDE;
                    cz[q] = pde_nan();
                    continue;
                }
                uint8_t l = lab[(size_t)y * (size_t)bw + (size_t)x];
                cl[q] = l;
                cz[q] = l == PDE_GRID_KNOWN ? Zb[(size_t)y * (size_t)w + (size_t)x] : pde_nan();
            }
        }
        pde_grid_inpaint_params lp = gp;
        lp.tol = pl->q.tol;
        int rc = inpaint(cz, cw, ch, cw, cl, cw, &lp, ws, pl->solve_ws, info);
        /* two passes: check that every pixel to fill has coarse values round it, then
         * write (the fine solve then starts from the caller's data) */
        for (int pass = 0; pass < 2 && rc == 0; pass++) {
            for (int y = y0; y <= y1 && rc == 0; y++) {
                int J = (y - y0) / step;
                pde_real fy = (pde_real)((y - y0) - step * J) / (pde_real)step;
                int J1 = J + 1 < ch ? J + 1 : J;
                for (int x = x0; x <= x1; x++) {
                    size_t k = (size_t)y * (size_t)w + (size_t)x;
                    uint8_t l = lab[(size_t)y * (size_t)bw + (size_t)x];
                    if (l == PDE_GRID_OUTSIDE || (l == PDE_GRID_KNOWN && pde_isfinite(Zb[k]))) {
                        continue;
                    }
                    int I = (x - x0) / step;
                    pde_real fx = (pde_real)((x - x0) - step * I) / (pde_real)step;
                    int I1 = I + 1 < cw ? I + 1 : I;
                    const size_t q[4] = {(size_t)J * (size_t)cw + (size_t)I,
                                         (size_t)J * (size_t)cw + (size_t)I1,
                                         (size_t)J1 * (size_t)cw + (size_t)I,
                                         (size_t)J1 * (size_t)cw + (size_t)I1};
                    const pde_real wt[4] = {(PDE_R(1) - fx) * (PDE_R(1) - fy),
                                            fx * (PDE_R(1) - fy), (PDE_R(1) - fx) * fy, fx * fy};
                    pde_real sum = PDE_R(0), sw = PDE_R(0);
                    for (int t = 0; t < 4; t++) {
                        if (wt[t] > PDE_R(0) && pde_isfinite(cz[q[t]])) {
                            sum += wt[t] * cz[q[t]];
                            sw += wt[t];
                        }
                    }
                    if (!(sw > PDE_R(1e-6))) {
                        rc = 1; /* a pixel without coarse values: the fine solve */
                        break;
                    }
                    if (pass == 1) {
                        Zb[k] = sum / sw;
                    }
                }
            }
        }
        if (rc == 0) {
            info->coarse = true;
            return 0;
        }
    }
    info->coarse = false;
    return inpaint(Zb, bw, bh, w, lab, bw, &gp, ws, pl->solve_ws, info);
}

/* ---- the build ----------------------------------------------------------------------------- */

int pde_lid_build(const pde_lid_scan *s, const uint8_t *raw, const pde_lid_masks *m,
                  const pde_lid_params *p, pde_real *lid_x, pde_real *lid_y, pde_real *lid_z,
                  pde_lid_info *info, void *work, size_t work_bytes)
{
    pde_lid_info local;
    if (info == NULL) {
        info = &local;
    }
    pde_memset(info, 0, sizeof(*info));
    lid_plan pl;
    if (s == NULL || raw == NULL || lid_x == NULL || lid_y == NULL || lid_z == NULL ||
        s->camera == NULL || plan_of(m, p, &pl) != 0 || s->width != m->width ||
        s->height != m->height) {
        return PDE_EINVAL;
    }
    if (work == NULL || work_bytes < pl.bytes) {
        return PDE_ENOSPC;
    }
    if (pl.nlab == 0) {
        return PDE_EEMPTY;
    }
    const int w = s->width;
    const pde_lid_box *b = &m->box;
    const int bw = b->x1 - b->x0 + 1;
    uint8_t *lab = (uint8_t *)work;
    uint8_t *region = lab + pde_align_up(pl.nlab);

    /* the labels, the lid NaN in the box, the ring's raw values and their statistics */
    const pde_real nan = pde_nan();
    pde_real ring_sigma = PDE_R(0);
    for (int j = b->y0; j <= b->y1; j++) {
        uint8_t *lrow = lab + (size_t)(j - b->y0) * (size_t)bw;
        for (int i = b->x0; i <= b->x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            lid_x[k] = lid_y[k] = lid_z[k] = nan;
            if (m->mask[k] == PDE_WOUND_INSIDE) {
                lrow[i - b->x0] = PDE_GRID_UNKNOWN;
            } else if (m->mask[k] == PDE_WOUND_RING && m->gap[k] == PDE_WOUND_RING) {
                lrow[i - b->x0] = PDE_GRID_UNKNOWN;
            } else if (m->mask[k] == PDE_WOUND_RING) {
                /* an invalid ring sample is filled with the inside (the grid's default);
                 * with the skin fit every ring sample gets the fit's value below */
                info->ring_total++;
                lrow[i - b->x0] = PDE_GRID_KNOWN;
                lid_z[k] = s->z[k];
                if (pde_isfinite(s->z[k])) {
                    info->ring_valid++;
                    pde_real sg = s->sigma != NULL ? s->sigma[k] : PDE_R(0);
                    ring_sigma += pde_isfinite(sg) ? sg : PDE_R(0);
                }
            } else {
                lrow[i - b->x0] = PDE_GRID_OUTSIDE;
            }
        }
    }
    if (info->ring_valid > 0) {
        info->ring_sigma_mm = ring_sigma / (pde_real)info->ring_valid;
        info->lid_sd_mm = info->ring_sigma_mm / pde_sqrt((pde_real)info->ring_valid / PDE_R(9));
    }
    if (info->ring_valid < info->ring_total / 2 || info->ring_total == 0) {
        return PDE_EEMPTY;
    }

    /* the clamping values: the skin fit's, else local planes' */
    skin_fit skin;
    pde_memset(&skin, 0, sizeof(skin));
    if (pl.q.skin_px > 0 && pl.nann > 0) {
        uint8_t *ann = region;
        pde_real *su = (pde_real *)(ann + pde_align_up(pl.nann));
        pde_real *sv = su + pde_align_up(pl.nsamp * sizeof(pde_real)) / sizeof(pde_real);
        pde_real *sz = sv + pde_align_up(pl.nsamp * sizeof(pde_real)) / sizeof(pde_real);
        void *fitw = sz + pde_align_up(pl.nsamp * sizeof(pde_real)) / sizeof(pde_real);
        fit_skin(s, raw, m, &pl, ann, su, sv, sz, fitw, &skin);
    }
    if (skin.ok) {
        clamp_on_skin(&skin, m, lid_z);
        info->skin_fit = true;
        info->skin_scale_mm = skin.f.scale;
        info->skin_samples = skin.f.used;
        /* the skin fit's own offset error over the wound: its residual scale through its
         * terms, the samples' noise taken as correlated over 4 samples */
        if (skin.f.used > 0) {
            pde_real fsd = skin.f.scale * pde_sqrt(PDE_R(4) * (pde_real)skin.f.terms / (pde_real)skin.f.used);
            info->lid_sd_mm = pde_hypot(info->lid_sd_mm, fsd);
        }
    } else {
        size_t a = pde_align_up((size_t)pl.plane_cap * sizeof(pde_real)) / sizeof(pde_real);
        pde_real *dx = (pde_real *)region;
        ring_planes(s, m, pl.q.ring_px, dx, dx + a, dx + 2 * a, dx + 3 * a, lid_z);
    }

    int rc = solve_lid(m, &pl, lid_z, lab, region, info);
    if (rc) {
        return rc;
    }
    /* the lid's model uncertainty: the mean gap over the inside between the biharmonic lid
     * and the skin fit continued across the wound, two lids that fit the same skin */
    if (skin.ok) {
        pde_real sum = PDE_R(0);
        int cnt = 0;
        for (int j = m->inside.y0; j <= m->inside.y1; j++) {
            pde_real pa[PDE_FIT_MAX_DEGREE + 1];
            pde_fit_row(&skin.f, ((pde_real)j - skin.jc) / skin.scale, pa);
            for (int i = m->inside.x0; i <= m->inside.x1; i++) {
                size_t k = (size_t)j * (size_t)w + (size_t)i;
                if (m->mask[k] == PDE_WOUND_INSIDE && pde_isfinite(lid_z[k])) {
                    sum += lid_z[k] - pde_fit_eval_row(&skin.f, pa, ((pde_real)i - skin.ic) / skin.scale);
                    cnt++;
                }
            }
        }
        if (cnt > 0) {
            info->lid_model_mm = pde_fabs(sum / (pde_real)cnt);
            info->lid_sd_mm = pde_hypot(info->lid_sd_mm, info->lid_model_mm);
        }
    }
    /* X and Y along each pixel's ray */
    for (int j = b->y0; j <= b->y1; j++) {
        for (int i = b->x0; i <= b->x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (m->mask[k] == PDE_WOUND_OUTSIDE || !pde_isfinite(lid_z[k])) {
                continue;
            }
            pde_real xn, yn;
            if (pde_isfinite(s->z[k]) && s->z[k] > PDE_R(0)) {
                xn = s->x[k] / s->z[k];
                yn = s->y[k] / s->z[k];
            } else if (pde_lens_undistort(s->camera, (pde_real)i, (pde_real)j, &xn, &yn) != 0) {
                lid_z[k] = nan;
                continue;
            }
            lid_x[k] = xn * lid_z[k];
            lid_y[k] = yn * lid_z[k];
        }
    }
    return 0;
}
