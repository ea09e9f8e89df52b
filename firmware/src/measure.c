/*
 * Scan -> filled surface -> margin -> lid -> metrics -> model -> record -> report.
 */
#include "fw/clock.h"
#include "fw/measure.h"
#include "pdecore/grid.h"
#include "pdecore/model.h"
#include "pdecore/record.h"
#include "pdecore/wound.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

fw_measure_opts fw_measure_defaults(void)
{
    fw_measure_opts o;
    memset(&o, 0, sizeof o);
    o.margin_sd_mm = -1;
    return o;
}

void fw_measurement_free(fw_measurement *m)
{
    if (!m->borrowed) {
        free(m->lid_X);
        free(m->lid_Y);
        free(m->lid_Z);
        free(m->mask);
    }
    m->borrowed = false;
    free(m->margin);
    m->lid_X = m->lid_Y = m->lid_Z = NULL;
    m->mask = NULL;
    m->margin = NULL;
}

static bool finite_px(const fw_scan *s, size_t i)
{
    return isfinite(s->Z[i]);
}

/* The normalised ray (x/z, y/z) of pixel (i, j): from the scan where it has a point,
 * else by undistorting the pixel centre. */
static int pixel_ray(const fw_scan *s, int i, int j, pde_real *xn, pde_real *yn)
{
    size_t k = (size_t)j * (size_t)s->width + (size_t)i;
    if (finite_px(s, k) && s->Z[k] > 0) {
        *xn = s->X[k] / s->Z[k];
        *yn = s->Y[k] / s->Z[k];
        return 0;
    }
    return pde_lens_undistort(&s->rig.camera, (pde_real)i, (pde_real)j, xn, yn);
}

/* pde_grid_inpaint of a view with parameters p (NULL: the defaults for op), the
 * workspace c's. */
static int inpaint_view_p(fw_ctx *c, pde_real *data, uint8_t *label, int w, int h, int stride,
                          int op, const pde_grid_inpaint_params *params, pde_grid_report *rep)
{
    pde_grid g = {data, w, h, stride, 1, label, stride};
    pde_grid_inpaint_params p;
    pde_grid_inpaint_defaults(&p, op);
    if (params != NULL) {
        p = *params;
    }
    size_t bytes = 0;
    int rc = pde_grid_inpaint_workspace_size(&g, &p, &bytes);
    if (rc || bytes == 0) {
        return rc;
    }
    void *ws = fw_ctx_buf(c, FW_CTX_SOLVER, bytes);
    if (ws == NULL) {
        return -12;
    }
    rc = pde_grid_inpaint(&g, &p, ws, bytes, rep);
    return rc == PDE_ECONV ? 0 : rc; /* the last iterate is written; good enough to fill */
}

static int inpaint_view(fw_ctx *c, pde_real *data, uint8_t *label, int w, int h, int stride,
                        int op, pde_grid_report *rep)
{
    return inpaint_view_p(c, data, label, w, h, stride, op, NULL, rep);
}

/* The lid's biharmonic interpolation (the UNKNOWN samples of Z, and its non-finite
 * KNOWN ones, as inpaint_view fills them) solved on every step-th pixel of the labels'
 * window (within win: OUTSIDE beyond it) and interpolated back bilinearly. The lid is smooth (a clamped plate across
 * the wound), so the coarse solve loses nothing measurable (docs/results.md "Speed")
 * while the multigrid's setup and cycles, which follow the unknowns, cost step^2 times
 * less. The coarse grid keeps the clamping: a ring of `ring` pixels holds ring/step
 * coarse samples, two of them at step 2. Falls back to the fine solve when the coarse
 * one is refused (a coarse region without known neighbours) or leaves a pixel without
 * coarse values round it. */
static int lid_inpaint(fw_ctx *c, pde_real *Z, uint8_t *label, int w, int h, const int win[4],
                       int step, pde_grid_report *rep)
{
    if (step <= 1) {
        return inpaint_view(c, Z, label, w, h, w, PDE_GRID_BIHARMONIC, rep);
    }
    int x0 = w, y0 = h, x1 = -1, y1 = -1;
    for (int j = win[1]; j <= win[3]; j++) {
        const uint8_t *row = label + (size_t)j * (size_t)w;
        for (int i = win[0]; i <= win[2]; i++) {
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
    size_t cn = (size_t)cw * (size_t)ch;
    pde_real *cz = fw_ctx_buf(c, FW_CTX_WINDOW, cn * sizeof *cz);
    uint8_t *cl = fw_ctx_buf(c, FW_CTX_WINDOW2, cn);
    if (cz == NULL || cl == NULL) {
        return -12;
    }
    for (int J = 0; J < ch; J++) {
        for (int I = 0; I < cw; I++) {
            int x = x0 + step * I, y = y0 + step * J;
            size_t q = (size_t)J * (size_t)cw + (size_t)I;
            if (x >= w || y >= h) {
                cl[q] = PDE_GRID_OUTSIDE;
                cz[q] = NAN;
                continue;
            }
            size_t k = (size_t)y * (size_t)w + (size_t)x;
            cl[q] = label[k];
            cz[q] = label[k] == PDE_GRID_KNOWN ? Z[k] : NAN;
        }
    }
    /* to a relative residual of 1e-4, not 1e-6: 5 W-cycles instead of 8, and the
     * figures move by under 1e-4 relative (bowl-plane, limb-ulcer: 0.0004 and 0.06 mm^3) */
    pde_grid_inpaint_params lp;
    pde_grid_inpaint_defaults(&lp, PDE_GRID_BIHARMONIC);
    lp.tol = (pde_real)1e-4;
    int rc = inpaint_view_p(c, cz, cl, cw, ch, cw, PDE_GRID_BIHARMONIC, &lp, rep);
    if (rc == 0) {
        /* two passes: check that every pixel to fill has coarse values round it, then
         * write (a fallback then starts from the caller's data) */
        for (int pass = 0; pass < 2 && rc == 0; pass++) {
            for (int y = y0; y <= y1 && rc == 0; y++) {
                int J = (y - y0) / step;
                pde_real fy = (pde_real)((y - y0) - step * J) / (pde_real)step;
                int J1 = J + 1 < ch ? J + 1 : J;
                for (int x = x0; x <= x1; x++) {
                    size_t k = (size_t)y * (size_t)w + (size_t)x;
                    if (label[k] == PDE_GRID_OUTSIDE ||
                        (label[k] == PDE_GRID_KNOWN && isfinite(Z[k]))) {
                        continue;
                    }
                    int I = (x - x0) / step;
                    pde_real fx = (pde_real)((x - x0) - step * I) / (pde_real)step;
                    int I1 = I + 1 < cw ? I + 1 : I;
                    const size_t q[4] = {(size_t)J * (size_t)cw + (size_t)I,
                                         (size_t)J * (size_t)cw + (size_t)I1,
                                         (size_t)J1 * (size_t)cw + (size_t)I,
                                         (size_t)J1 * (size_t)cw + (size_t)I1};
                    const pde_real wt[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy,
                                            fx * fy};
                    pde_real sum = 0, sw = 0;
                    for (int t = 0; t < 4; t++) {
                        if (wt[t] > 0 && isfinite(cz[q[t]])) {
                            sum += wt[t] * cz[q[t]];
                            sw += wt[t];
                        }
                    }
                    if (!(sw > (pde_real)1e-6)) {
                        rc = 1; /* a pixel without coarse values: the fine solve */
                        break;
                    }
                    if (pass == 1) {
                        Z[k] = sum / sw;
                    }
                }
            }
        }
        if (rc == 0) {
            return 0;
        }
    }
    return inpaint_view(c, Z, label, w, h, w, PDE_GRID_BIHARMONIC, rep);
}

/* Fills invalid patches of the surface up to max_px pixels that do not touch the image
 * border (specular highlights, small shadows) by biharmonic inpainting of Z, each patch
 * in a window of its own (the solver's cost follows the unknowns' bounding box). With
 * `within` (a margin mask), the invalid pixels inside the margin and its ring are
 * filled, whatever their size (a wall's shadow inside a deep wound, bounded by the bed
 * and the skin at the rim); invalid pixels beyond are left as they are. */
static int fill_holes(fw_ctx *ctx, fw_scan *s, int max_px, const uint8_t *within, int *filled)
{
    const int pad = 3; /* the 13-point stencil reaches 2 samples */
    int w = s->width, h = s->height;
    size_t n = (size_t)w * (size_t)h;
    uint8_t *label = fw_ctx_buf(ctx, FW_CTX_FILL_LABEL, n);
    int32_t *queue = fw_ctx_buf(ctx, FW_CTX_FILL_QUEUE, n * sizeof *queue);
    if (!label || !queue) {
        return -12;
    }
    for (size_t k = 0; k < n; k++) {
        label[k] = finite_px(s, k) ? PDE_GRID_KNOWN
                   : within != NULL && within[k] == PDE_WOUND_OUTSIDE ? PDE_GRID_OUTSIDE : 255;
    }
    *filled = 0;
    int rc = 0;
    double sig = 0;
    size_t cnt = 0;
    for (size_t k = 0; k < n; k += 97) {
        if (label[k] == PDE_GRID_KNOWN && isfinite(s->sigma[k])) {
            sig += s->sigma[k];
            cnt++;
        }
    }
    /* sigma of a filled pixel: twice the mean of the valid ones (a fill is an
     * interpolation, not a measurement) */
    sig = cnt ? 2.0 * sig / (double)cnt : 0.1;
    /* pass 1: label every invalid component, UNKNOWN when small and inside the image;
     * the small ones' pixels stay listed in queue, one run each. The components are
     * flood-filled a row run at a time (seeds: one per run met in the rows above and
     * below, at most two per pixel), which visits the unlit background's large
     * components at a fraction of a pixel-by-pixel search's cost. */
    int32_t *seeds = fw_ctx_buf(ctx, FW_CTX_WINDOW, 2 * n * sizeof *seeds);
    if (seeds == NULL) {
        return -12;
    }
    typedef struct { int x0, y0, x1, y1; size_t start, count; } comp_t;
    size_t ncomp = 0, capcomp = 64, tail = 0;
    comp_t *comps = malloc(capcomp * sizeof *comps);
    for (size_t k0 = 0; k0 < n && comps != NULL; k0++) {
        if (label[k0] != 255) {
            continue;
        }
        size_t start = tail, top = 0;
        int x0 = w, y0 = h, x1 = -1, y1 = -1;
        seeds[top++] = (int32_t)k0;
        while (top > 0) {
            int32_t k = seeds[--top];
            if (label[k] != 255) {
                continue;
            }
            int y = k / w, xl = k % w, xr = xl;
            uint8_t *row = label + (size_t)y * (size_t)w;
            while (xl > 0 && row[xl - 1] == 255) {
                xl--;
            }
            while (xr < w - 1 && row[xr + 1] == 255) {
                xr++;
            }
            for (int i = xl; i <= xr; i++) {
                row[i] = PDE_GRID_UNKNOWN;
                queue[tail++] = (int32_t)((size_t)y * (size_t)w + (size_t)i);
            }
            x0 = xl < x0 ? xl : x0;
            x1 = xr > x1 ? xr : x1;
            y0 = y < y0 ? y : y0;
            y1 = y > y1 ? y : y1;
            for (int yy = y - 1; yy <= y + 1; yy += 2) {
                if (yy < 0 || yy >= h) {
                    continue;
                }
                const uint8_t *nrow = label + (size_t)yy * (size_t)w;
                for (int i = xl; i <= xr; i++) {
                    if (nrow[i] == 255 && (i == xl || nrow[i - 1] != 255)) {
                        seeds[top++] = (int32_t)((size_t)yy * (size_t)w + (size_t)i);
                    }
                }
            }
        }
        bool border = within == NULL && (x0 == 0 || y0 == 0 || x1 == w - 1 || y1 == h - 1);
        if (border || tail - start > (size_t)max_px) {
            for (size_t i = start; i < tail; i++) {
                label[queue[i]] = PDE_GRID_OUTSIDE;
            }
            tail = start; /* forget its pixels */
            continue;
        }
        if (ncomp == capcomp) {
            capcomp *= 2;
            comp_t *t = realloc(comps, capcomp * sizeof *comps);
            if (t == NULL) {
                free(comps);
                comps = NULL;
                break;
            }
            comps = t;
        }
        comp_t c = {x0, y0, x1, y1, start, tail - start};
        comps[ncomp++] = c;
    }
    if (comps == NULL) {
        return -12;
    }
    /* pass 2: each patch solved in its own window (a neighbour partly in the window is
     * solved again, properly, in its own) and then held as known */
    for (size_t c = 0; c < ncomp && rc == 0; c++) {
        const comp_t *cp = &comps[c];
        int wx0 = cp->x0 - pad > 0 ? cp->x0 - pad : 0, wy0 = cp->y0 - pad > 0 ? cp->y0 - pad : 0;
        int wx1 = cp->x1 + pad < w - 1 ? cp->x1 + pad : w - 1;
        int wy1 = cp->y1 + pad < h - 1 ? cp->y1 + pad : h - 1;
        size_t off = (size_t)wy0 * (size_t)w + (size_t)wx0;
        pde_grid_report rep;
        rc = inpaint_view(ctx, s->Z + off, label + off, wx1 - wx0 + 1, wy1 - wy0 + 1, w,
                          PDE_GRID_BIHARMONIC, &rep);
        for (size_t i = cp->start; i < cp->start + cp->count && rc == 0; i++) {
            size_t k = (size_t)queue[i];
            pde_real xn, yn;
            label[k] = PDE_GRID_KNOWN;
            if (!isfinite(s->Z[k]) ||
                pde_lens_undistort(&s->rig.camera, (pde_real)(k % (size_t)w),
                                   (pde_real)(k / (size_t)w), &xn, &yn) != 0) {
                s->Z[k] = NAN;
                label[k] = PDE_GRID_OUTSIDE;
                continue;
            }
            s->X[k] = xn * s->Z[k];
            s->Y[k] = yn * s->Z[k];
            s->sigma[k] = (pde_real)sig;
        }
        *filled += (int)cp->count;
    }
    free(comps);
    return rc;
}

/* z = a + b dx + c dy through the samples of one window, by the 3x3 normal equations;
 * false when they are singular (too few or collinear samples). */
static bool plane_fit(const double *dx, const double *dy, const double *z, const bool *use, int n,
                      double abc[3])
{
    double A[3][4] = {{0}};
    int used = 0;
    for (int q = 0; q < n; q++) {
        if (!use[q]) continue;
        double r[3] = {1, dx[q], dy[q]};
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) A[i][j] += r[i] * r[j];
            A[i][3] += r[i] * z[q];
        }
        used++;
    }
    if (used < 6) return false;
    for (int c = 0; c < 3; c++) {
        int piv = c;
        for (int rr = c + 1; rr < 3; rr++) if (fabs(A[rr][c]) > fabs(A[piv][c])) piv = rr;
        if (fabs(A[piv][c]) < 1e-9) return false;
        for (int cc = 0; cc < 4; cc++) { double t = A[c][cc]; A[c][cc] = A[piv][cc]; A[piv][cc] = t; }
        for (int rr = 0; rr < 3; rr++) {
            if (rr == c) continue;
            double f = A[rr][c] / A[c][c];
            for (int cc = c; cc < 4; cc++) A[rr][cc] -= f * A[c][cc];
        }
    }
    for (int i = 0; i < 3; i++) abc[i] = A[i][3] / A[i][i];
    return true;
}

/* The skin round the margin, denoised and cleaned: at every clamping-ring pixel, the
 * value at the pixel of a least-squares plane through the valid skin samples within
 * radius r, refitted once without the samples off it by more than max(0.25 mm, 3 x its
 * RMS). A plane keeps a tilted or gently curved skin unbiased where a mean would not
 * (the window is one-sided next to the wound); the rejection drops wall or floor pixels
 * that a trace or an oblique view puts in the ring, which would tilt the lid. */
static void smooth_ring(const fw_scan *s, const uint8_t *mask, const uint8_t *gap, int r,
                        pde_real *out)
{
    int w = s->width, h = s->height;
    int cap = (2 * r + 1) * (2 * r + 1);
    double *dx = malloc((size_t)cap * sizeof *dx), *dy = malloc((size_t)cap * sizeof *dy);
    double *z = malloc((size_t)cap * sizeof *z);
    bool *use = malloc((size_t)cap * sizeof *use);
    if (!dx || !dy || !z || !use) {
        free(dx); free(dy); free(z); free(use);
        return; /* the raw ring stays */
    }
    for (int j = 0; j < h; j++) {
        for (int i = 0; i < w; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (mask[k] != PDE_WOUND_RING || gap[k] != PDE_WOUND_OUTSIDE) {
                continue;
            }
            int n = 0;
            for (int ddy = -r; ddy <= r; ddy++) {
                int y = j + ddy;
                if (y < 0 || y >= h) continue;
                for (int ddx = -r; ddx <= r; ddx++) {
                    int x = i + ddx;
                    if (x < 0 || x >= w) continue;
                    size_t q = (size_t)y * (size_t)w + (size_t)x;
                    if (mask[q] == PDE_WOUND_INSIDE || gap[q] != PDE_WOUND_OUTSIDE || !isfinite(s->Z[q])) continue;
                    dx[n] = ddx;
                    dy[n] = ddy;
                    z[n] = s->Z[q];
                    use[n] = true;
                    n++;
                }
            }
            double abc[3];
            if (!plane_fit(dx, dy, z, use, n, abc)) {
                continue; /* out[k] keeps the raw sample */
            }
            double ss = 0;
            for (int q = 0; q < n; q++) {
                double e = z[q] - (abc[0] + abc[1] * dx[q] + abc[2] * dy[q]);
                ss += e * e;
            }
            double lim = fmax(0.25, 3.0 * sqrt(ss / n));
            int kept = 0;
            for (int q = 0; q < n; q++) {
                use[q] = fabs(z[q] - (abc[0] + abc[1] * dx[q] + abc[2] * dy[q])) <= lim;
                kept += use[q];
            }
            if (kept < n) {
                plane_fit(dx, dy, z, use, n, abc);
            }
            out[k] = (pde_real)abc[0];
        }
    }
    free(dx); free(dy); free(z); free(use);
}

/* ---- the skin round the wound as one smooth surface ------------------------------------
 * Hand motion during the frames and a projector gamma error leave the decoded skin with
 * an error that is periodic across the projector's stripes (0.1-0.2 mm at level 3, a
 * period of some 15 pixels). A narrow ring samples it at a few phases only, and the lid,
 * clamped to the ring's values and slope, carries that across the wound as a bowl (level
 * 3: the volume's CV over 20 captures was 5%). One surface fitted to a wide annulus of
 * skin averages over many periods; evaluated on the ring it gives the lid values and
 * slopes with that error averaged out, and undecoded ring pixels need no filling. */

enum { SKIN_DEG = 4, SKIN_NT = (SKIN_DEG + 1) * (SKIN_DEG + 2) / 2, SKIN_SECTORS = 8,
       SKIN_ITER = 4, SKIN_ROW_STEP = 2 };

typedef struct skin_fit {
    bool ok;
    double ic, jc, scale;    /* u, v = (i - ic, j - jc) / scale, pixel coordinates */
    double c[SKIN_NT];       /* camera Z = sum of c[q] u^a v^b over a + b <= SKIN_DEG, in
                                the order of skin_term */
    double sigma;            /* robust scale (MAD) of the decoded skin about it, mm */
    size_t used;             /* samples of the last pass with a non-zero weight */
} skin_fit;

/* The exponents of term q: degree by degree, u's power first (1, u, v, u^2, uv, v^2...). */
static void skin_term(int q, int *a, int *b)
{
    int d = 0;
    while (q > d) {
        q -= d + 1;
        d++;
    }
    *a = d - q;
    *b = q;
}

/* The fit along row j as a polynomial in u: pa[a] = sum over b of c(a, b) v^b. */
static void skin_row(const skin_fit *f, int j, double pa[SKIN_DEG + 1])
{
    double v = ((double)j - f->jc) / f->scale, vp[SKIN_DEG + 1];
    vp[0] = 1;
    for (int b = 1; b <= SKIN_DEG; b++) vp[b] = vp[b - 1] * v;
    for (int a = 0; a <= SKIN_DEG; a++) pa[a] = 0;
    for (int q = 0; q < SKIN_NT; q++) {
        int a, b;
        skin_term(q, &a, &b);
        pa[a] += f->c[q] * vp[b];
    }
}

static double skin_row_eval(const skin_fit *f, const double pa[SKIN_DEG + 1], int i)
{
    double u = ((double)i - f->ic) / f->scale, z = pa[SKIN_DEG];
    for (int a = SKIN_DEG - 1; a >= 0; a--) z = z * u + pa[a];
    return z;
}

/* Solves the n x n system A x = b in place (Gaussian elimination, partial pivoting);
 * false when it is singular. */
static bool solve_dense(double *A, double *b, int n)
{
    double big = 0;
    for (int k = 0; k < n * n; k++) big = fmax(big, fabs(A[k]));
    for (int c = 0; c < n; c++) {
        int piv = c;
        for (int r = c + 1; r < n; r++) {
            if (fabs(A[r * n + c]) > fabs(A[piv * n + c])) piv = r;
        }
        if (!(fabs(A[piv * n + c]) > 1e-13 * big)) return false;
        if (piv != c) {
            for (int k = 0; k < n; k++) {
                double t = A[c * n + k];
                A[c * n + k] = A[piv * n + k];
                A[piv * n + k] = t;
            }
            double t = b[c];
            b[c] = b[piv];
            b[piv] = t;
        }
        for (int r = c + 1; r < n; r++) {
            double g = A[r * n + c] / A[c * n + c];
            for (int k = c; k < n; k++) A[r * n + k] -= g * A[c * n + k];
            b[r] -= g * b[c];
        }
    }
    for (int c = n - 1; c >= 0; c--) {
        double t = b[c];
        for (int k = c + 1; k < n; k++) t -= A[c * n + k] * b[k];
        b[c] = t / A[c * n + c];
    }
    return true;
}

/* The window of the margin's masks: the margin's vertices' box widened by `pad` pixels,
 * clipped to the image (x0, y0, x1, y1). Every pixel a mask of ring <= pad labels
 * INSIDE or RING lies in it. */
static void margin_window(const pde_real *xy, int n, int pad, int w, int h, int box[4])
{
    double x0 = xy[0], y0 = xy[1], x1 = xy[0], y1 = xy[1];
    for (int i = 1; i < n; i++) {
        x0 = fmin(x0, (double)xy[2 * i]);
        x1 = fmax(x1, (double)xy[2 * i]);
        y0 = fmin(y0, (double)xy[2 * i + 1]);
        y1 = fmax(y1, (double)xy[2 * i + 1]);
    }
    box[0] = (int)fmax(0.0, floor(x0) - pad - 1);
    box[1] = (int)fmax(0.0, floor(y0) - pad - 1);
    box[2] = (int)fmin(w - 1.0, ceil(x1) + pad + 1);
    box[3] = (int)fmin(h - 1.0, ceil(y1) + pad + 1);
}

/* The skin annulus in out: PDE_WOUND_RING where a pixel is not inside the margin (the
 * INSIDE of inmask) but within r pixels of it (Chebyshev, as pde_wound_margin_mask),
 * INSIDE inside, OUTSIDE else; written only within box = x0, y0, x1, y1 (the margin's
 * bounding box, from its nv vertices xy, grown by r), which is all the fit reads. False
 * when that box is empty. */
static bool skin_annulus(const uint8_t *inmask, int w, int h, int r, const pde_real *xy, int nv,
                         uint8_t *out, int box[4])
{
    if (nv < 1) return false;
    int wb[4];
    margin_window(xy, nv, r, w, h, wb);
    const int x0 = wb[0], y0 = wb[1], x1 = wb[2], y1 = wb[3];
    if (x1 < x0 || y1 < y0) return false;
    enum { SRC = 3 }; /* inside, or within r along its row: a source for the columns */
    for (int j = y0; j <= y1; j++) {
        const uint8_t *in = inmask + (size_t)j * (size_t)w;
        uint8_t *o = out + (size_t)j * (size_t)w;
        int d = r + 1;
        for (int i = x0; i <= x1; i++) {
            d = in[i] == PDE_WOUND_INSIDE ? 0 : d + 1;
            o[i] = in[i] == PDE_WOUND_INSIDE ? PDE_WOUND_INSIDE : d <= r ? SRC : PDE_WOUND_OUTSIDE;
        }
        d = r + 1;
        for (int i = x1; i >= x0; i--) {
            d = in[i] == PDE_WOUND_INSIDE ? 0 : d + 1;
            if (d <= r && o[i] == PDE_WOUND_OUTSIDE) o[i] = SRC;
        }
    }
    /* columns: down, then up (where the sources become ring pixels once read) */
    for (int i = x0; i <= x1; i++) {
        int d = r + 1;
        for (int j = y0; j <= y1; j++) {
            uint8_t *v = out + (size_t)j * (size_t)w + (size_t)i;
            d = *v == PDE_WOUND_INSIDE || *v == SRC ? 0 : d + 1;
            if (d <= r && *v == PDE_WOUND_OUTSIDE) *v = PDE_WOUND_RING;
        }
        d = r + 1;
        for (int j = y1; j >= y0; j--) {
            uint8_t *v = out + (size_t)j * (size_t)w + (size_t)i;
            d = *v == PDE_WOUND_INSIDE || *v == SRC ? 0 : d + 1;
            if (*v == SRC || (d <= r && *v == PDE_WOUND_OUTSIDE)) *v = PDE_WOUND_RING;
        }
    }
    box[0] = x0;
    box[1] = y0;
    box[2] = x1;
    box[3] = y1;
    return true;
}

/* A skin sample of the fit: in the annulus, past the gap, decoded (not filled). */
static bool skin_sample(const fw_scan *s, const uint8_t *raw, const uint8_t *annulus,
                        const uint8_t *gap, size_t k)
{
    return annulus[k] == PDE_WOUND_RING && gap[k] == PDE_WOUND_OUTSIDE && raw[k] &&
           isfinite(s->Z[k]);
}

/* Fits camera Z over the skin annulus (from skin_annulus, within box; gap: the band next
 * to the margin that is left out) by a polynomial of degree SKIN_DEG in the pixel
 * coordinates (a limb's cylinder or a heel's ellipsoid to a few micrometres over a
 * wound's surroundings), by iteratively reweighted least squares with Tukey's biweight
 * (c = 4.685 x the residuals' MAD scale, at least 0.02 mm), so that wall or floor pixels
 * a trace leaves outside the margin, and decoding outliers, do not pull it. The normal
 * equations are summed row by row (moments of u per row), a few operations a sample,
 * over every second row (the stripes run down the columns: every column is kept).
 * f->ok is false when the annulus is not decoded all round (one of SKIN_SECTORS sectors
 * by angle under a quarter decoded: the surface would be extrapolated there) or the
 * system is singular. */
static void fit_skin(const fw_scan *s, const uint8_t *raw, const uint8_t *annulus,
                     const int box[4], const uint8_t *gap, skin_fit *f)
{
    int w = s->width;
    int x0 = box[0], y0 = box[1], x1 = box[2], y1 = box[3];
    memset(f, 0, sizeof *f);
    f->ic = 0.5 * (x0 + x1);
    f->jc = 0.5 * (y0 + y1);
    f->scale = 0.5 * (double)(x1 - x0 > y1 - y0 ? x1 - x0 : y1 - y0) + 1.0;
    size_t sec_all[SKIN_SECTORS] = {0}, sec_ok[SKIN_SECTORS] = {0};
    for (int j = y0; j <= y1; j++) {
        for (int i = x0; i <= x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (annulus[k] != PDE_WOUND_RING || gap[k] != PDE_WOUND_OUTSIDE) continue;
            double a = atan2((double)j - f->jc, (double)i - f->ic) + M_PI;
            int sc = (int)(a * (SKIN_SECTORS / (2.0 * M_PI)));
            sc = sc < 0 ? 0 : sc >= SKIN_SECTORS ? SKIN_SECTORS - 1 : sc;
            sec_all[sc]++;
            sec_ok[sc] += skin_sample(s, raw, annulus, gap, k);
        }
    }
    for (int sc = 0; sc < SKIN_SECTORS; sc++) {
        if (sec_all[sc] < 4 * SKIN_NT || 4 * sec_ok[sc] < sec_all[sc]) return;
    }
    enum { NBIN = 1024 };
    const double bin = 0.005; /* mm: the |residual| histogram the MAD is read from */
    double cut = 0;           /* Tukey's c; 0: plain least squares (the first pass) */
    for (int it = 0; it < SKIN_ITER; it++) {
        if (it > 0) {
            uint32_t hist[NBIN] = {0};
            size_t nres = 0;
            for (int j = y0; j <= y1; j += SKIN_ROW_STEP) {
                double pa[SKIN_DEG + 1];
                skin_row(f, j, pa);
                for (int i = x0; i <= x1; i++) {
                    size_t k = (size_t)j * (size_t)w + (size_t)i;
                    if (!skin_sample(s, raw, annulus, gap, k)) continue;
                    double r = fabs(s->Z[k] - skin_row_eval(f, pa, i)) / bin;
                    hist[r < NBIN - 1 ? (size_t)r : NBIN - 1]++;
                    nres++;
                }
            }
            size_t acc = 0, q = 0;
            while (q < NBIN - 1 && 2 * (acc + hist[q]) < nres) acc += hist[q++];
            f->sigma = 1.4826 * ((double)q + 0.5) * bin;
            cut = 4.685 * fmax(f->sigma, 0.02);
        }
        double A[SKIN_NT * SKIN_NT] = {0}, b[SKIN_NT] = {0};
        size_t used = 0;
        for (int j = y0; j <= y1; j += SKIN_ROW_STEP) {
            /* this row's moments: M[p] = sum w u^p (p <= 2 SKIN_DEG), N[p] = sum w z u^p */
            double M[2 * SKIN_DEG + 1] = {0}, N[SKIN_DEG + 1] = {0}, pa[SKIN_DEG + 1];
            if (cut > 0) skin_row(f, j, pa);
            for (int i = x0; i <= x1; i++) {
                size_t k = (size_t)j * (size_t)w + (size_t)i;
                if (!skin_sample(s, raw, annulus, gap, k)) continue;
                double wt = 1;
                if (cut > 0) {
                    double r = (s->Z[k] - skin_row_eval(f, pa, i)) / cut;
                    if (!(fabs(r) < 1)) continue;
                    wt = (1 - r * r) * (1 - r * r);
                }
                double u = ((double)i - f->ic) / f->scale, up = wt;
                for (int p = 0; p <= 2 * SKIN_DEG; p++) {
                    M[p] += up;
                    if (p <= SKIN_DEG) N[p] += up * s->Z[k];
                    up *= u;
                }
                used++;
            }
            if (M[0] == 0) continue;
            double v = ((double)j - f->jc) / f->scale, vp[2 * SKIN_DEG + 1];
            vp[0] = 1;
            for (int p = 1; p <= 2 * SKIN_DEG; p++) vp[p] = vp[p - 1] * v;
            for (int q = 0; q < SKIN_NT; q++) {
                int a, bb;
                skin_term(q, &a, &bb);
                b[q] += vp[bb] * N[a];
                for (int r = q; r < SKIN_NT; r++) {
                    int a2, b2;
                    skin_term(r, &a2, &b2);
                    A[q * SKIN_NT + r] += vp[bb + b2] * M[a + a2];
                }
            }
        }
        if (used < 16 * SKIN_NT) {
            f->ok = false;
            return;
        }
        for (int q = 0; q < SKIN_NT; q++) {
            for (int r = 0; r < q; r++) A[q * SKIN_NT + r] = A[r * SKIN_NT + q];
        }
        if (!solve_dense(A, b, SKIN_NT)) {
            f->ok = false;
            return;
        }
        memcpy(f->c, b, sizeof f->c);
        f->used = used;
        f->ok = true;
    }
}

/* The lid's clamping values: the skin surface at every ring pixel, decoded or not (all of
 * them lie in box, the masks' window). */
static void clamp_on_skin(const skin_fit *f, const uint8_t *mask, const uint8_t *gap, int w,
                          const int box[4], pde_real *out)
{
    for (int j = box[1]; j <= box[3]; j++) {
        double pa[SKIN_DEG + 1];
        bool have = false;
        for (int i = box[0]; i <= box[2]; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (mask[k] == PDE_WOUND_RING && gap[k] == PDE_WOUND_OUTSIDE) {
                if (!have) {
                    skin_row(f, j, pa);
                    have = true;
                }
                out[k] = (pde_real)skin_row_eval(f, pa, i);
            }
        }
    }
}

/* Smooths the bed inside the margin: `steps` damped biharmonic averaging steps
 * (pdecore/grid, the 3D data paper's mask) on the valid INSIDE samples, the skin round
 * them held fixed. The update reproduces cubic surfaces exactly, so the wound's shape
 * is kept while pixel noise (which would inflate the bed's area) is damped; the skin
 * ring, whose slope the lid is clamped to, is not touched. */
static int smooth_bed(fw_ctx *c, fw_scan *s, const uint8_t *mask, const int ibox[4], int steps)
{
    int w = s->width, h = s->height;
    int x0 = ibox[0], y0 = ibox[1], x1 = ibox[2], y1 = ibox[3]; /* the inside's box */
    if (x1 < x0) {
        return 0;
    }
    x0 = x0 - 2 > 0 ? x0 - 2 : 0;
    y0 = y0 - 2 > 0 ? y0 - 2 : 0;
    x1 = x1 + 2 < w - 1 ? x1 + 2 : w - 1;
    y1 = y1 + 2 < h - 1 ? y1 + 2 : h - 1;
    int ww = x1 - x0 + 1, wh = y1 - y0 + 1;
    if (ww < 5 || wh < 5) {
        return 0;
    }
    size_t n = (size_t)ww * (size_t)wh;
    uint8_t *label = fw_ctx_buf(c, FW_CTX_WINDOW, n);
    pde_real *rx = fw_ctx_buf(c, FW_CTX_WINDOW2, 2 * n * sizeof *rx);
    size_t wsb = pde_grid_smooth_workspace_size(ww);
    void *ws = fw_ctx_buf(c, FW_CTX_SOLVER, wsb);
    if (!label || !rx || !ws) {
        return -12;
    }
    for (int j = 0; j < wh; j++) {
        for (int i = 0; i < ww; i++) {
            size_t k = (size_t)(y0 + j) * (size_t)w + (size_t)(x0 + i), q = (size_t)j * (size_t)ww + (size_t)i;
            bool ok = isfinite(s->Z[k]) && s->Z[k] > 0;
            label[q] = !ok ? PDE_GRID_OUTSIDE
                           : mask[k] == PDE_WOUND_INSIDE ? PDE_GRID_UNKNOWN : PDE_GRID_KNOWN;
            rx[2 * q] = ok ? s->X[k] / s->Z[k] : 0;
            rx[2 * q + 1] = ok ? s->Y[k] / s->Z[k] : 0;
        }
    }
    size_t off = (size_t)y0 * (size_t)w + (size_t)x0;
    pde_grid g = {s->Z + off, ww, wh, w, 1, label, ww};
    int rc = pde_grid_smooth(&g, PDE_GRID_BIHARMONIC, (pde_real)0.5, steps, ws, wsb);
    for (int j = 0; rc == 0 && j < wh; j++) {
        for (int i = 0; i < ww; i++) {
            size_t k = off + (size_t)j * (size_t)w + (size_t)i, q = (size_t)j * (size_t)ww + (size_t)i;
            if (label[q] == PDE_GRID_UNKNOWN) {
                s->X[k] = rx[2 * q] * s->Z[k];
                s->Y[k] = rx[2 * q + 1] * s->Z[k];
            }
        }
    }
    return rc;
}

/* Refuses a scan whose decoded data (before any filling) do not support a measurement:
 * under half of the inside or of the skin ring valid, or under a quarter of the pixels
 * along the outline.
 * A device would ask the nurse to scan again; filling would give plausible numbers. */
static int check_coverage(const uint8_t *raw, const uint8_t *mask, const uint8_t *gap, int w,
                          int h, char *err, size_t errlen)
{
    size_t in = 0, in_ok = 0, ring = 0, ring_ok = 0, edge = 0, edge_ok = 0;
    for (int j = 0; j < h; j++) {
        for (int i = 0; i < w; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (mask[k] == PDE_WOUND_INSIDE) {
                in++;
                in_ok += raw[k];
                bool border = i == 0 || j == 0 || i == w - 1 || j == h - 1 ||
                              mask[k - 1] != PDE_WOUND_INSIDE || mask[k + 1] != PDE_WOUND_INSIDE ||
                              mask[k - (size_t)w] != PDE_WOUND_INSIDE || mask[k + (size_t)w] != PDE_WOUND_INSIDE;
                if (border) {
                    edge++;
                    edge_ok += raw[k];
                }
            } else if (mask[k] == PDE_WOUND_RING) {
                ring++;
                ring_ok += raw[k];
                if (gap[k] == PDE_WOUND_RING) {
                    edge++;
                    edge_ok += raw[k];
                }
            }
        }
    }
    if (2 * in_ok < in) {
        snprintf(err, errlen, "too little of the wound decoded (%.0f%%, at least 50%% needed): scan again",
                 in ? 100.0 * (double)in_ok / (double)in : 0.0);
        return PDE_EEMPTY;
    }
    if (2 * ring_ok < ring) {
        snprintf(err, errlen, "too little skin round the outline decoded (%.0f%%, at least 50%% needed): scan again",
                 ring ? 100.0 * (double)ring_ok / (double)ring : 0.0);
        return PDE_EEMPTY;
    }
    /* the rim is where hand motion and the wall's blur cost most pixels, so a quarter
     * decoded along it is enough when the inside and the skin ring hold up */
    if (4 * edge_ok < edge) {
        snprintf(err, errlen, "no valid data along the outline (%.0f%% of it decoded, at least 25%% needed): scan again",
                 edge ? 100.0 * (double)edge_ok / (double)edge : 0.0);
        return PDE_EEMPTY;
    }
    return 0;
}

static int margin_error(int rc, int where, const char *what, char *err, size_t errlen)
{
    switch (rc) {
    case PDE_EDEGEN:
        snprintf(err, errlen, "the %s crosses or touches itself (edge %d): trace it again", what, where);
        break;
    case PDE_ERANGE:
        snprintf(err, errlen, "the %s leaves the image (vertex %d)", what, where);
        break;
    case PDE_EDOM:
        snprintf(err, errlen, "the %s has a coordinate that is not a number (vertex %d)", what, where);
        break;
    default:
        snprintf(err, errlen, "the %s needs at least 3 distinct points", what);
        break;
    }
    return rc;
}

/* the margin: the given or recorded outline, or a proposal from the aim point */
static int take_margin(fw_ctx *c, fw_scan *s, const hal_capture *meta, const fw_measure_opts *o,
                       fw_measurement *m, char *err, size_t errlen)
{
    if (meta != NULL && meta->has_aim) {
        m->has_aim = true;
        m->aim[0] = meta->aim[0];
        m->aim[1] = meta->aim[1];
    }
    if (o->auto_margin) {
        pde_wound_surface surf = {s->X, s->Y, s->Z, s->width, s->height, s->width, 1};
        pde_wound_auto_params p;
        memset(&p, 0, sizeof p);
        p.aim_x = (pde_real)(m->has_aim ? m->aim[0] : (s->width - 1) / 2.0);
        p.aim_y = (pde_real)(m->has_aim ? m->aim[1] : (s->height - 1) / 2.0);
        p.window_half_px = 360;
        /* the 720 px window spans a strongly curved limb or heel: a quadric skin leaves the
         * dome's flanks "below the skin" and the region leaks (heel-ulcer: +97% area) */
        p.skin_degree = 4;
        size_t bytes = 0;
        int rc = pde_wound_auto_workspace_size(&p, &bytes);
        if (rc) {
            snprintf(err, errlen, "automatic margin: %s", pde_strerror(rc));
            return rc;
        }
        void *ws = fw_ctx_buf(c, FW_CTX_SOLVER, bytes);
        pde_real *white = NULL;
        size_t n = (size_t)s->width * (size_t)s->height;
        if (s->white != NULL) {
            white = fw_ctx_buf(c, FW_CTX_WINDOW, n * sizeof *white);
        }
        const int cap = 8192;
        pde_real *xy = malloc(2 * (size_t)cap * sizeof *xy);
        if (ws == NULL || xy == NULL || (s->white != NULL && white == NULL)) {
            free(xy);
            snprintf(err, errlen, "out of memory for the automatic margin");
            return -12;
        }
        pde_cview wv = {NULL, 0, 0, 0};
        if (white != NULL) {
            int black = meta != NULL ? meta->black_level : 0;
            for (size_t k = 0; k < n; k++) {
                white[k] = (pde_real)((int)s->white[k] - black);
            }
            wv.data = white;
            wv.width = s->width;
            wv.height = s->height;
            wv.stride = s->width;
        }
        pde_wound_auto_info info;
        int nv = 0;
        rc = pde_wound_auto_margin(&surf, &wv, &p, xy, cap, &nv, &info, ws, bytes);
        if (rc) {
            free(xy);
            snprintf(err, errlen, "no wound found at the aim point: %s",
                     pde_wound_auto_reason_str(info.reason));
            return rc;
        }
        m->margin = malloc(2 * (size_t)nv * sizeof *m->margin);
        for (int i = 0; m->margin != NULL && i < 2 * nv; i++) {
            m->margin[i] = (double)xy[i];
        }
        free(xy);
        m->margin_n = nv;
        m->report.margin.automatic = true;
    } else {
        const double *src = o->outline;
        int nv = o->outline_n;
        if (src == NULL && meta != NULL && meta->outline_n > 0) {
            src = &meta->outline[0][0];
            nv = meta->outline_n;
        }
        if (src == NULL || nv == 0) {
            snprintf(err, errlen, "the capture has no outline: trace the wound (--outline FILE) or use --auto-margin");
            return PDE_EINVAL;
        }
        m->margin = malloc(2 * (size_t)nv * sizeof *m->margin);
        if (m->margin != NULL) {
            memcpy(m->margin, src, 2 * (size_t)nv * sizeof *m->margin);
        }
        m->margin_n = nv;
    }
    if (m->margin == NULL) {
        snprintf(err, errlen, "out of memory for the margin");
        return -12;
    }
    m->report.margin.vertices = m->margin_n;
    return 0;
}

/* The bounding box of the pixels labelled `what` in a w x h mask of rows `stride` apart:
 * box = x0, y0, x1, y1 (x1 < x0 when there is none). */
static void label_box_in(const uint8_t *mask, int w, int h, int stride, uint8_t what, int box[4])
{
    box[0] = w;
    box[1] = h;
    box[2] = box[3] = -1;
    for (int j = 0; j < h; j++) {
        const uint8_t *row = mask + (size_t)j * (size_t)stride;
        for (int i = 0; i < w; i++) {
            if (row[i] == what) {
                box[0] = i < box[0] ? i : box[0];
                box[2] = i > box[2] ? i : box[2];
                box[1] = j < box[1] ? j : box[1];
                box[3] = j > box[3] ? j : box[3];
            }
        }
    }
}

/* A model cloud over the inside pixels' box of a w-wide grid (the model's sampling runs
 * over the cloud's pixels: the box holds every inside pixel, in the same order). */
static pde_model_cloud inside_cloud(const pde_real *X, const pde_real *Y, const pde_real *Z,
                                    const pde_real *sigma, const uint8_t *mask, int w,
                                    const int box[4])
{
    size_t off = (size_t)box[1] * (size_t)w + (size_t)box[0];
    pde_model_cloud c = {X + off, Y + off, Z + off, box[2] - box[0] + 1, box[3] - box[1] + 1,
                         w, 1, mask + off, w, PDE_WOUND_INSIDE,
                         sigma != NULL ? sigma + off : NULL, sigma != NULL ? w : 0};
    return c;
}

/* The lifted margin (3D, on the lid) and the model fit over the inside pixels. */
static int fit_model(fw_ctx *c, const fw_scan *s, const fw_measurement *m, const pde_real *xy,
                     const fw_measure_opts *o, const int box[4], pde_model *model)
{
    int w = s->width, h = s->height;
    pde_wound_surface lid = {m->lid_X, m->lid_Y, m->lid_Z, w, h, w, 1};
    int count = 0;
    int rc = pde_wound_margin_lift_count(xy, m->margin_n, &count);
    pde_real *mxyz = rc == 0 ? malloc(3 * (size_t)count * sizeof *mxyz) : NULL;
    if (rc == 0 && mxyz == NULL) {
        return -12;
    }
    if (rc == 0) {
        rc = pde_wound_margin_lift(&lid, xy, m->margin_n, mxyz, NULL, count, &count);
    }
    pde_model_params p;
    pde_model_params_default(&p);
    p.density_g_cm3 = (pde_real)o->density_g_cm3;
    size_t bytes = pde_model_workspace_size(&p);
    void *work = rc == 0 ? fw_ctx_buf(c, FW_CTX_MODEL, bytes) : NULL;
    if (rc == 0 && work == NULL) {
        rc = -12;
    }
    if (rc == 0) {
        pde_model_cloud bed = inside_cloud(s->X, s->Y, s->Z, s->sigma, m->mask, w, box);
        pde_model_cloud lc = inside_cloud(m->lid_X, m->lid_Y, m->lid_Z, NULL, m->mask, w, box);
        rc = pde_model_fit(mxyz, count, &bed, &lc, &p, work, bytes, model);
    }
    free(mxyz);
    return rc;
}

/* How closely the bed rebuilt from the encoded record matches the measured bed: RMS
 * along the model's axis, mm (NaN when the record cannot be read back). */
static double record_rms(fw_ctx *c, const fw_scan *s, const fw_measurement *m, const uint8_t *buf,
                         size_t len, const int box[4])
{
    pde_record rec;
    size_t need = 0;
    if (pde_record_decode(buf, len, &rec, NULL, 0, &need) != PDE_ENOSPC && need == 0) {
        return NAN;
    }
    pde_real *coef = malloc((need ? need : 1) * sizeof *coef);
    if (coef == NULL || pde_record_decode(buf, len, &rec, coef, need, &need) != 0 || rec.n_patches < 1) {
        free(coef);
        return NAN;
    }
    pde_bw_patch *bed = malloc(sizeof *bed);
    double out = NAN;
    if (bed != NULL && pde_model_patch_import(bed, rec.patch[0].a, rec.patch[0].n_modes, rec.patch[0].coef) == 0) {
        size_t bytes = pde_model_rms_workspace_size(rec.patch[0].n_modes);
        void *work = fw_ctx_buf(c, FW_CTX_MODEL, bytes);
        pde_model_cloud cloud = inside_cloud(s->X, s->Y, s->Z, NULL, m->mask, s->width, box);
        pde_model_rms_info info;
        if (work != NULL && pde_model_rms(bed, &cloud, 4096, work, bytes, &info) == 0) {
            out = info.rms_mm;
        }
    }
    free(bed);
    free(coef);
    return out;
}

/* pde_wound_margin_mask over the whole w x h image, computed in box only (OUTSIDE
 * beyond it): the same labels, at the cost of the window. The margin is shifted into
 * the window by whole pixels, which is exact. */
static int margin_mask(fw_ctx *c, const pde_real *xy, int n, int ring, uint8_t *mask, int w,
                       int h, const int box[4])
{
    memset(mask, PDE_WOUND_OUTSIDE, (size_t)w * (size_t)h);
    int bw = box[2] - box[0] + 1, bh = box[3] - box[1] + 1;
    size_t mws = pde_wound_mask_workspace_size(bw);
    void *mwork = fw_ctx_buf(c, FW_CTX_SOLVER2, mws);
    pde_real *sxy = malloc(2 * (size_t)n * sizeof *sxy);
    if (mwork == NULL || sxy == NULL) {
        free(sxy);
        return -12;
    }
    for (int i = 0; i < n; i++) {
        sxy[2 * i] = xy[2 * i] - (pde_real)box[0];
        sxy[2 * i + 1] = xy[2 * i + 1] - (pde_real)box[1];
    }
    size_t off = (size_t)box[1] * (size_t)w + (size_t)box[0];
    int rc = pde_wound_margin_mask(sxy, n, ring, mask + off, bw, bh, w, mwork, mws);
    free(sxy);
    return rc;
}

/* Fills the rows x0..x1 of rows y0..y1 of a w-wide array with NaN. */
static void nan_box(pde_real *a, int w, const int box[4])
{
    for (int j = box[1]; j <= box[3]; j++) {
        pde_real *row = a + (size_t)j * (size_t)w;
        for (int i = box[0]; i <= box[2]; i++) {
            row[i] = NAN;
        }
    }
}


/* Running mean over 2 r + 1 samples of v (weights c: 1 where valid, else 0), n samples
 * `step` apart, in place: v becomes sum(c v) and c sum(c) over the window. tmp holds 2 n. */
static void box_pass(float *v, float *c, int n, size_t step, int r, float *tmp)
{
    float *tv = tmp, *tc = tmp + n;
    for (int q = 0; q < n; q++) {
        tv[q] = v[(size_t)q * step] * c[(size_t)q * step];
        tc[q] = c[(size_t)q * step];
    }
    double sv = 0, sc = 0;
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
        v[(size_t)q * step] = sc > 0.5 ? (float)(sv / sc) : 0.0f;
        c[(size_t)q * step] = sc > 0.5 ? 1.0f : 0.0f;
    }
}

/* The maximum depth, robustly. The largest single-pixel distance from bed to lid is the
 * largest noise sample near the bottom as much as the bottom itself (level 3: +0.45 mm
 * on a 2.2 mm wound, over 20 captures). Here the depth along the lid's normal, n . (B - L)
 * per inside pixel (n from the lid's central differences), is averaged over its valid
 * inside neighbours by two passes of a 9-pixel running mean in rows and in columns (about
 * a Gaussian of 3.7 px, 0.4 mm at 150 mm: on a wound's rounded bottom it lowers the
 * maximum by well under 0.05 mm), and its largest value is the wound's maximum depth, at
 * *px. Returns false (nothing changed) when out of memory or no inside pixel has a depth. */
static bool robust_max_depth(fw_ctx *ctx, const fw_scan *s, const fw_measurement *m,
                             const int ibox[4], double *maxd, int px[2])
{
    int w = s->width, h = s->height;
    /* every inside pixel lies in the inside's box; outside it the sums would add zeros */
    int x0 = ibox[0], y0 = ibox[1], x1 = ibox[2], y1 = ibox[3];
    if (x1 < x0 || y1 < y0) return false;
    int bw = x1 - x0 + 1, bh = y1 - y0 + 1;
    size_t nb = (size_t)bw * (size_t)bh;
    /* the smoothing's and the lid's scratch slots, free once the lid is built */
    float *d = fw_ctx_buf(ctx, FW_CTX_WINDOW, nb * sizeof *d);
    float *c = fw_ctx_buf(ctx, FW_CTX_WINDOW2, nb * sizeof *c);
    float *tmp = fw_ctx_buf(ctx, FW_CTX_SOLVER, 2 * (size_t)(bw > bh ? bw : bh) * sizeof *tmp);
    if (!d || !c || !tmp) {
        return false;
    }
    const pde_real *LX = m->lid_X, *LY = m->lid_Y, *LZ = m->lid_Z;
    for (int j = y0; j <= y1; j++) {
        for (int i = x0; i <= x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i, q = (size_t)(j - y0) * (size_t)bw + (size_t)(i - x0);
            d[q] = 0;
            c[q] = 0;
            if (m->mask[k] != PDE_WOUND_INSIDE || i < 1 || j < 1 || i > w - 2 || j > h - 2) continue;
            size_t kl = k - 1, kr = k + 1, ku = k - (size_t)w, kd = k + (size_t)w;
            double pu[3] = {LX[kr] - LX[kl], LY[kr] - LY[kl], LZ[kr] - LZ[kl]};
            double pv[3] = {LX[kd] - LX[ku], LY[kd] - LY[ku], LZ[kd] - LZ[ku]};
            double n[3] = {pu[1] * pv[2] - pu[2] * pv[1], pu[2] * pv[0] - pu[0] * pv[2],
                           pu[0] * pv[1] - pu[1] * pv[0]};
            double b[3] = {s->X[k] - LX[k], s->Y[k] - LY[k], s->Z[k] - LZ[k]};
            double nn = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            double dd = (n[0] * b[0] + n[1] * b[1] + n[2] * b[2]) / nn;
            if (!isfinite(dd)) continue;
            /* n away from the camera, as the bed lies below the lid */
            d[q] = (float)(n[0] * LX[k] + n[1] * LY[k] + n[2] * LZ[k] < 0 ? -dd : dd);
            c[q] = 1;
        }
    }
    for (int pass = 0; pass < 2; pass++) {
        for (int j = 0; j < bh; j++) {
            box_pass(d + (size_t)j * (size_t)bw, c + (size_t)j * (size_t)bw, bw, 1, 4, tmp);
        }
        for (int i = 0; i < bw; i++) {
            box_pass(d + i, c + i, bh, (size_t)bw, 4, tmp);
        }
    }
    /* the maximum over the inside pixels that had a depth of their own */
    bool any = false;
    double best = 0;
    for (int j = y0; j <= y1; j++) {
        for (int i = x0; i <= x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i, q = (size_t)(j - y0) * (size_t)bw + (size_t)(i - x0);
            if (m->mask[k] != PDE_WOUND_INSIDE || !isfinite(s->Z[k]) || !(c[q] > 0)) continue;
            if (!any || d[q] > best) {
                best = d[q];
                px[0] = i;
                px[1] = j;
                any = true;
            }
        }
    }
    if (any) *maxd = best > 0 ? best : 0;
    return any;
}

int fw_measure_in(fw_ctx *c, fw_scan *s, const hal_capture *meta, const fw_measure_opts *opts,
                  fw_measurement *m, char *err, size_t errlen)
{
    fw_measure_opts o = opts != NULL ? *opts : fw_measure_defaults();
    if (o.ring_px <= 0) o.ring_px = 4;
    if (o.gap_px < 0) o.gap_px = 0;
    else if (o.gap_px == 0) o.gap_px = 3;
    if (o.skin_px == 0) o.skin_px = 40;
    if (o.max_hole_px <= 0) o.max_hole_px = 2500;
    if (o.lid_step <= 0) o.lid_step = 2;
    if (o.smooth_steps < 0) o.smooth_steps = 0;
    else if (o.smooth_steps == 0) o.smooth_steps = 8;
    if (o.margin_sd_mm < 0) o.margin_sd_mm = 0.2;
    if (o.density_g_cm3 <= 0) o.density_g_cm3 = 1.05;
    memset(m, 0, sizeof *m);
    m->borrowed = true; /* the lid and mask arrays are c's */
    m->width = s->width;
    m->height = s->height;
    fw_report *r = &m->report;
    if (meta != NULL) {
        snprintf(r->capture, sizeof r->capture, "%s", meta->dir);
        snprintf(r->captured_at, sizeof r->captured_at, "%s", meta->captured_at);
    }
    r->quality.valid_fraction = s->valid_fraction;
    r->mass.density_g_cm3 = o.density_g_cm3;
    if (s->valid_fraction < 0.5) {
        char why[200];
        fw_scan_cause_text(&s->verdict, why, sizeof why);
        snprintf(err, errlen, "only %.0f%% of the lit image could be decoded (at least 50%% needed)%s%s: scan again",
                 100.0 * s->valid_fraction, why[0] ? "; " : "", why);
        return PDE_EEMPTY;
    }
    int w = s->width, h = s->height;
    size_t n = (size_t)w * (size_t)h;

    /* what was decoded, before anything is filled: the gates below judge it */
    uint8_t *raw = fw_ctx_buf(c, FW_CTX_RAW, n);
    if (raw == NULL) {
        snprintf(err, errlen, "out of memory");
        return -12;
    }
    for (size_t k = 0; k < n; k++) {
        raw[k] = finite_px(s, k);
    }
    double t0 = fw_now_ms();
    int rc = fill_holes(c, s, o.max_hole_px, NULL, &m->filled_px);
    m->t_fill = fw_now_ms() - t0;
    if (rc) {
        snprintf(err, errlen, "hole filling failed: %s", pde_strerror(rc));
        return rc;
    }

    t0 = fw_now_ms();
    rc = take_margin(c, s, meta, &o, m, err, errlen);
    m->t_margin = fw_now_ms() - t0;
    if (rc) {
        return rc;
    }
    pde_real *xy = malloc(2 * (size_t)m->margin_n * sizeof *xy);
    if (xy == NULL) {
        snprintf(err, errlen, "out of memory");
        return -12;
    }
    for (int i = 0; i < 2 * m->margin_n; i++) {
        xy[i] = (pde_real)m->margin[i];
    }
    int where = -1;
    rc = pde_wound_margin_check(xy, m->margin_n, w, h, &where);
    if (rc) {
        free(xy);
        return margin_error(rc, where, m->report.margin.automatic ? "proposed margin" : "outline",
                            err, errlen);
    }

    /* the lid: Z of the skin ring, biharmonic across the inside */
    t0 = fw_now_ms();
    bool fresh[3];
    m->mask = fw_ctx_buf(c, FW_CTX_MASK, n);
    m->lid_X = fw_ctx_buf_fresh(c, FW_CTX_LID_X, n * sizeof *m->lid_X, &fresh[0]);
    m->lid_Y = fw_ctx_buf_fresh(c, FW_CTX_LID_Y, n * sizeof *m->lid_Y, &fresh[1]);
    m->lid_Z = fw_ctx_buf_fresh(c, FW_CTX_LID_Z, n * sizeof *m->lid_Z, &fresh[2]);
    uint8_t *label = fw_ctx_buf(c, FW_CTX_LABEL, n);
    if (!m->mask || !m->lid_X || !m->lid_Y || !m->lid_Z || !label) {
        free(xy);
        snprintf(err, errlen, "out of memory for the lid");
        return -12;
    }
    /* everything below works in the masks' window: outside it the masks are OUTSIDE
     * and the lid NaN (kept NaN from the context's last measurement, or filled now) */
    int box[4];
    margin_window(xy, m->margin_n, o.gap_px + o.ring_px, w, h, box);
    {
        int all[4] = {0, 0, w - 1, h - 1};
        const int *dirty = c->lid_box_valid && !fresh[0] && !fresh[1] && !fresh[2] ? c->lid_box : all;
        nan_box(m->lid_X, w, dirty);
        nan_box(m->lid_Y, w, dirty);
        nan_box(m->lid_Z, w, dirty);
        memcpy(c->lid_box, box, sizeof box);
        c->lid_box_valid = true;
    }
    /* the skin just outside the margin is skipped (gap_px): its decoding is disturbed
     * by the wound's wall (blur and shadow at the rim), and the lid, clamped to the
     * ring's slope, would carry that across the wound */
    uint8_t *gap = fw_ctx_buf(c, FW_CTX_GAP, n);
    rc = gap == NULL ? -12 : margin_mask(c, xy, m->margin_n, o.gap_px + o.ring_px, m->mask, w, h, box);
    if (rc == 0 && o.gap_px > 0) {
        rc = margin_mask(c, xy, m->margin_n, o.gap_px, gap, w, h, box);
    } else if (rc == 0) {
        memset(gap, PDE_WOUND_OUTSIDE, n);
    }
    int ibox[4] = {0, 0, -1, -1}; /* the inside's box: the bed's smoothing, the model */
    if (rc == 0) {
        size_t off = (size_t)box[1] * (size_t)w + (size_t)box[0];
        label_box_in(m->mask + off, box[2] - box[0] + 1, box[3] - box[1] + 1, w, PDE_WOUND_INSIDE, ibox);
        ibox[0] += box[0];
        ibox[2] += box[0];
        ibox[1] += box[1];
        ibox[3] += box[1];
    }
    /* the skin surface the ring's values come from, fitted on what was decoded (label
     * holds the annulus' mask until the lid's labels are written) */
    skin_fit skin;
    memset(&skin, 0, sizeof skin);
    if (rc == 0 && o.skin_px > 0) {
        int sbox[4];
        if (skin_annulus(m->mask, w, h, o.gap_px + o.skin_px, xy, m->margin_n, label, sbox)) {
            fit_skin(s, raw, label, sbox, gap, &skin);
        }
    }
    if (rc == 0) {
        rc = check_coverage(raw, m->mask, gap, w, h, err, errlen);
        if (rc) {
            /* the decoder's own reason, when it has one: "...: too dark: 97% of ..." */
            char why[200];
            size_t len = strlen(err);
            const char *tail = ": scan again";
            if (fw_scan_cause_text(&s->verdict, why, sizeof why)[0] != '\0' && len > strlen(tail) &&
                strcmp(err + len - strlen(tail), tail) == 0) {
                err[len - strlen(tail)] = '\0';
                size_t used = strlen(err);
                snprintf(err + used, errlen - used, "; %s: scan again", why);
            }
            free(xy);
            return rc;
        }
    }
    raw = NULL;
    if (rc == 0) {
        int more = 0;
        rc = fill_holes(c, s, w * h, m->mask, &more);
        m->filled_px += more;
    }
    if (rc == 0 && o.smooth_steps > 0) {
        rc = smooth_bed(c, s, m->mask, ibox, o.smooth_steps);
    }
    size_t ring_valid = 0, ring_total = 0;
    double ring_sigma = 0;
    if (rc == 0) {
        memset(label, PDE_GRID_OUTSIDE, n);
    }
    for (int j = box[1]; rc == 0 && j <= box[3]; j++) {
    for (size_t k = (size_t)j * (size_t)w + (size_t)box[0]; k <= (size_t)j * (size_t)w + (size_t)box[2]; k++) {
        if (m->mask[k] == PDE_WOUND_INSIDE) {
            label[k] = PDE_GRID_UNKNOWN;
        } else if (m->mask[k] == PDE_WOUND_RING && gap[k] == PDE_WOUND_RING) {
            label[k] = PDE_GRID_UNKNOWN;
        } else if (m->mask[k] == PDE_WOUND_RING) {
            ring_total++;
            /* an invalid ring sample is filled with the inside (grid's default);
             * with the skin fit every ring sample gets the fit's value below */
            label[k] = PDE_GRID_KNOWN;
            m->lid_Z[k] = s->Z[k];
            if (isfinite(s->Z[k])) {
                ring_valid++;
                ring_sigma += isfinite(s->sigma[k]) ? s->sigma[k] : 0;
            }
        } else {
            label[k] = PDE_GRID_OUTSIDE;
        }
    }
    }
    if (rc == 0 && ring_valid < ring_total / 2) {
        free(xy);
        snprintf(err, errlen, "too little valid skin round the outline (%zu of %zu samples): scan again",
                 ring_valid, ring_total);
        return PDE_EEMPTY;
    }
    if (rc == 0) {
        pde_grid_report rep;
        if (skin.ok) {
            clamp_on_skin(&skin, m->mask, gap, w, box, m->lid_Z);
        } else {
            smooth_ring(s, m->mask, gap, o.ring_px, m->lid_Z);
        }
        rc = lid_inpaint(c, m->lid_Z, label, w, h, box, o.lid_step, &rep);
        if (rc) {
            snprintf(err, errlen, "the lid could not be built: %s", pde_strerror(rc));
        }
    }
    for (int j = box[1]; rc == 0 && j <= box[3]; j++) {
        for (int i = box[0]; i <= box[2]; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (m->mask[k] == PDE_WOUND_OUTSIDE || !isfinite(m->lid_Z[k])) {
                continue;
            }
            pde_real xn, yn;
            if (pixel_ray(s, i, j, &xn, &yn) != 0) {
                m->lid_Z[k] = NAN;
                continue;
            }
            m->lid_X[k] = xn * m->lid_Z[k];
            m->lid_Y[k] = yn * m->lid_Z[k];
        }
    }
    m->t_lid = fw_now_ms() - t0;
    if (rc) {
        free(xy);
        return rc;
    }

    /* metrics */
    t0 = fw_now_ms();
    pde_wound_input in;
    memset(&in, 0, sizeof in);
    pde_wound_surface bed = {s->X, s->Y, s->Z, w, h, w, 1};
    pde_wound_surface lid = {m->lid_X, m->lid_Y, m->lid_Z, w, h, w, 1};
    pde_cview sig = {s->sigma, w, h, w};
    in.bed = bed;
    in.bed_sigma = sig;
    in.lid = lid;
    in.margin_xy = xy;
    in.margin_n = m->margin_n;
    in.margin_sd_mm = (pde_real)o.margin_sd_mm;
    /* the lid's offset error: the ring's noise averaged over its samples */
    in.lid_sd_mm = ring_valid ? (pde_real)(ring_sigma / (double)ring_valid / sqrt((double)ring_valid / 9.0)) : 0;
    in.noise_corr_px = 1;
    size_t wbytes = 0;
    rc = pde_wound_workspace_size(&in, &wbytes);
    void *work = rc == 0 ? fw_ctx_buf(c, FW_CTX_MODEL, wbytes) : NULL;
    pde_wound_metrics wm;
    if (rc == 0 && work == NULL) {
        rc = -12;
    }
    if (rc == 0) {
        rc = pde_wound_measure(&in, work, wbytes, &wm);
    }
    m->t_metrics = fw_now_ms() - t0;
    if (rc) {
        free(xy);
        if (rc == PDE_EEMPTY) {
            snprintf(err, errlen, "too few valid points inside or along the outline to measure: scan again");
        } else {
            snprintf(err, errlen, "the measurement failed: %s", pde_strerror(rc));
        }
        return rc;
    }
    double rmax;
    int dpx[2] = {0, 0};
    if (robust_max_depth(c, s, m, ibox, &rmax, dpx)) {
        size_t kd = (size_t)dpx[1] * (size_t)w + (size_t)dpx[0];
        wm.max_depth_mm = (pde_real)rmax;
        wm.deepest_px[0] = (pde_real)dpx[0];
        wm.deepest_px[1] = (pde_real)dpx[1];
        wm.deepest_xyz[0] = s->X[kd];
        wm.deepest_xyz[1] = s->Y[kd];
        wm.deepest_xyz[2] = s->Z[kd];
    }
    m->t_metrics = fw_now_ms() - t0; /* with the robust maximum depth */
    fw_metrics *fm = &r->m;
    fm->area_mm2 = wm.area_mm2;
    fm->projected_area_mm2 = wm.projected_area_mm2;
    fm->bed_area_mm2 = wm.bed_area_mm2;
    fm->volume_mm3 = wm.volume_mm3;
    fm->raised_volume_mm3 = wm.raised_volume_mm3;
    fm->max_depth_mm = wm.max_depth_mm;
    fm->perimeter_mm = wm.perimeter_mm;
    fm->length_mm = wm.length_mm;
    fm->width_mm = wm.width_mm;
    r->sd.area_mm2 = wm.area_sd;
    r->sd.volume_mm3 = wm.volume_sd;
    r->sd.max_depth_mm = wm.max_depth_sd;
    r->sd.perimeter_mm = wm.perimeter_sd;
    r->sd.length_mm = wm.length_sd;
    r->sd.width_mm = wm.width_sd;
    r->quality.valid_fraction_in_margin = wm.valid_fraction;
    fw_report_derive(r);
    if (m->filled_px > 0) {
        fw_report_warn(r, "small gaps in the scan (highlights, shadows) were filled by interpolation");
    }
    if (wm.valid_fraction < 0.9) {
        fw_report_warn(r, "part of the wound bed was not seen; its depth was estimated");
    }
    if (wm.raised_volume_mm3 > 0.05 * (wm.volume_mm3 + 1.0)) {
        fw_report_warn(r, "tissue raised above the skin line (hypergranulation?)");
    }

    /* the PDE model: Bloor-Wilson bed and lid patches on the lifted margin */
    t0 = fw_now_ms();
    pde_model *model = calloc(1, sizeof *model);
    rc = model == NULL ? -12 : ibox[2] < ibox[0] ? PDE_EEMPTY : fit_model(c, s, m, xy, &o, ibox, model);
    free(xy);
    m->t_model = fw_now_ms() - t0;
    bool have_model = rc == 0;
    if (!have_model) {
        fw_report_warn(r, "the PDE model could not be fitted to this wound; metrics are from the grid");
    }

    /* the record: metrics and the model's coefficients */
    t0 = fw_now_ms();
    pde_record rec;
    memset(&rec, 0, sizeof rec);
    rec.margin_source = r->margin.automatic ? 1 : 0;
    pde_record_set_metrics(&rec, &wm);
    pde_real *coef = NULL;
    if (have_model) {
        int nc = PDE_MODEL_COEFS(model->N);
        coef = malloc(2 * (size_t)nc * sizeof *coef);
        const pde_bw_patch *pp[2] = {&model->bed, &model->lid};
        for (int k = 0; coef != NULL && k < 2; k++) {
            if (pde_model_patch_export(pp[k], coef + k * nc, nc) != 0) {
                free(coef);
                coef = NULL;
                break;
            }
            pde_record_patch *rp = &rec.patch[k];
            rp->n_modes = model->N;
            rp->conditions = PDE_BW_POSITIONAL;
            rp->origin_mask = PDE_MODEL_ORIGIN_MASK;
            rp->a = model->a;
            rp->s = model->s;
            rp->t = model->t;
            rp->coef = coef + k * nc;
        }
        rec.n_patches = coef != NULL ? 2 : 0;
        const struct { int key; pde_real v; } vals[] = {
            {PDE_REC_MODEL_RMS, model->rms_mm}, {PDE_REC_MODEL_AREA, model->area_mm2},
            {PDE_REC_MODEL_VOLUME, model->volume_mm3},
            {PDE_REC_DENSITY, (pde_real)o.density_g_cm3},
            {PDE_REC_MASS, (pde_real)(o.density_g_cm3 * wm.volume_mm3 / 1000.0)},
            {PDE_REC_SOLID_MASS, model->solid_mass_g},
        };
        for (size_t i = 0; i < sizeof vals / sizeof vals[0]; i++) {
            rec.value[vals[i].key] = vals[i].v;
            rec.present |= 1u << vals[i].key;
        }
        r->model.modes = model->N;
        r->model.rms_mm = model->rms_mm;
        r->model.area_mm2 = model->area_mm2;
        r->model.volume_mm3 = model->volume_mm3;
        r->mass.solid_mass_g = model->solid_mass_g;
    } else {
        r->model.rms_mm = NAN;
        r->model.area_mm2 = NAN;
        r->model.volume_mm3 = NAN;
        r->mass.solid_mass_g = NAN;
    }
    rc = pde_record_encode(&rec, m->record, sizeof m->record, &m->record_bytes);
    free(coef);
    if (rc == 0 && have_model) {
        r->model.record_rms_mm = record_rms(c, s, m, m->record, m->record_bytes, ibox);
        if (!(r->model.record_rms_mm <= 0.2)) {
            fw_report_warn(r, "the stored model rebuilds the bed less closely than 0.2 mm RMS");
        }
        double dm = fabs(r->mass.solid_mass_g - r->mass.mass_g);
        if (!(dm <= 0.005 * fabs(r->mass.mass_g) + 1e-4)) {
            fw_report_warn(r, "the PDE solid's mass and density x volume differ by more than 0.5%");
        }
    } else {
        r->model.record_rms_mm = NAN;
    }
    free(model);
    m->t_record = fw_now_ms() - t0;
    if (rc) {
        snprintf(err, errlen, "the record could not be encoded: %s", pde_strerror(rc));
        return rc;
    }
    r->model.record_bytes = (int)m->record_bytes;
    return 0;
}

int fw_measure(fw_scan *s, const hal_capture *meta, const fw_measure_opts *opts,
               fw_measurement *m, char *err, size_t errlen)
{
    fw_ctx c;
    fw_ctx_init(&c);
    int rc = fw_measure_in(&c, s, meta, opts, m, err, errlen);
    /* the outputs become the measurement's own (also on failure: whatever was built) */
    if (m->lid_X != NULL) m->lid_X = fw_ctx_take(&c, FW_CTX_LID_X);
    if (m->lid_Y != NULL) m->lid_Y = fw_ctx_take(&c, FW_CTX_LID_Y);
    if (m->lid_Z != NULL) m->lid_Z = fw_ctx_take(&c, FW_CTX_LID_Z);
    if (m->mask != NULL) m->mask = fw_ctx_take(&c, FW_CTX_MASK);
    m->borrowed = false;
    fw_ctx_release(&c);
    return rc;
}
