/*
 * pdecore/lid: hole filling (pde_lid_fill_holes). Pass 1 labels every invalid component
 * by a flood fill a row run at a time; pass 2 solves each patch to fill in a window of
 * its own. The patches' pixels stay listed in the queue, one component after another,
 * the first pixel of each stored as -(index + 1).
 */
#include "pdecore/lid.h"
#include "pdecore/grid.h"
#include "pdecore/pdmath.h"
#include "pdecore/sl.h"

enum { FILL_PAD = 3 };       /* the 13-point stencil reaches 2 samples */
enum { FILL_PENDING = 255 }; /* an invalid pixel not yet labelled */

size_t pde_lid_fill_workspace_size(int width, int height)
{
    if (width < 2 || height < 2 || width > 16384 || height > 16384) {
        return 0;
    }
    size_t n = (size_t)width * (size_t)height;
    return pde_align_up(n) + pde_align_up(n * sizeof(int32_t)) +
           pde_align_up(2u * n * sizeof(int32_t));
}

/* the window of patch c (its pixels' box padded by FILL_PAD, clipped) */
static void patch_window(const int32_t *queue, size_t start, size_t count, int w, int h,
                         pde_lid_box *b)
{
    int x0 = w, y0 = h, x1 = -1, y1 = -1;
    for (size_t i = start; i < start + count; i++) {
        int32_t q = queue[i] < 0 ? -queue[i] - 1 : queue[i];
        int x = q % w, y = q / w;
        x0 = x < x0 ? x : x0;
        x1 = x > x1 ? x : x1;
        y0 = y < y0 ? y : y0;
        y1 = y > y1 ? y : y1;
    }
    b->x0 = pde_imax(0, x0 - FILL_PAD);
    b->y0 = pde_imax(0, y0 - FILL_PAD);
    b->x1 = pde_imin(w - 1, x1 + FILL_PAD);
    b->y1 = pde_imin(h - 1, y1 + FILL_PAD);
}

/* the patch starting at queue[start]: its pixel count */
static size_t patch_count(const int32_t *queue, size_t start, size_t tail)
{
    size_t e = start + 1;
    while (e < tail && queue[e] >= 0) {
        e++;
    }
    return e - start;
}

static pde_grid patch_grid(const pde_lid_scan *s, const uint8_t *label, const pde_lid_box *b)
{
    size_t off = (size_t)b->y0 * (size_t)s->width + (size_t)b->x0;
    pde_grid g = {s->z + off, b->x1 - b->x0 + 1, b->y1 - b->y0 + 1, s->width, 1, label + off,
                  s->width};
    return g;
}

int pde_lid_fill_holes(pde_lid_scan *s, int max_px, const uint8_t *within, void *work,
                       size_t work_bytes, pde_lid_fill_info *info)
{
    pde_lid_fill_info local;
    if (info == NULL) {
        info = &local;
    }
    pde_memset(info, 0, sizeof(*info));
    if (s == NULL || s->x == NULL || s->y == NULL || s->z == NULL || s->camera == NULL ||
        (within == NULL && max_px < 1)) {
        return PDE_EINVAL;
    }
    const int w = s->width, h = s->height;
    size_t base = pde_lid_fill_workspace_size(w, h);
    if (base == 0) {
        return PDE_EINVAL;
    }
    info->work_needed = base;
    if (work == NULL || work_bytes < base) {
        return PDE_ENOSPC;
    }
    const size_t n = (size_t)w * (size_t)h;
    const size_t limit = within != NULL ? n : (size_t)max_px;
    uint8_t *label = (uint8_t *)work;
    int32_t *queue = (int32_t *)(label + pde_align_up(n));
    uint8_t *after = (uint8_t *)queue + pde_align_up(n * sizeof(int32_t));
    int32_t *seeds = (int32_t *)after; /* pass 1 only; the solves' workspace after it */
    for (size_t k = 0; k < n; k++) {
        label[k] = pde_isfinite(s->z[k]) ? (uint8_t)PDE_GRID_KNOWN
                   : within != NULL && within[k] == PDE_WOUND_OUTSIDE ? (uint8_t)PDE_GRID_OUTSIDE
                                                                      : (uint8_t)FILL_PENDING;
    }
    /* sigma of a filled pixel: twice the mean of the valid ones, sampled every 97th */
    pde_real sig = PDE_R(0.1);
    if (s->sigma != NULL) {
        pde_real acc = PDE_R(0);
        size_t cnt = 0;
        for (size_t k = 0; k < n; k += 97) {
            if (label[k] == PDE_GRID_KNOWN && pde_isfinite(s->sigma[k])) {
                acc += s->sigma[k];
                cnt++;
            }
        }
        sig = cnt ? PDE_R(2) * acc / (pde_real)cnt : PDE_R(0.1);
    }
    /* pass 1: label every invalid component, UNKNOWN when small (and inside the image
     * without a mask); the small ones' pixels stay listed in queue. Seeds: one per run
     * met in the rows above and below, at most two per pixel. */
    size_t tail = 0;
    int patches = 0;
    for (size_t k0 = 0; k0 < n; k0++) {
        if (label[k0] != FILL_PENDING) {
            continue;
        }
        size_t start = tail, top = 0;
        int x0 = w, y0 = h, x1 = -1, y1 = -1;
        seeds[top++] = (int32_t)k0;
        while (top > 0) {
            int32_t k = seeds[--top];
            if (label[k] != FILL_PENDING) {
                continue;
            }
            int y = k / w, xl = k % w, xr = xl;
            uint8_t *row = label + (size_t)y * (size_t)w;
            while (xl > 0 && row[xl - 1] == FILL_PENDING) {
                xl--;
            }
            while (xr < w - 1 && row[xr + 1] == FILL_PENDING) {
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
                    if (nrow[i] == FILL_PENDING && (i == xl || nrow[i - 1] != FILL_PENDING)) {
                        seeds[top++] = (int32_t)((size_t)yy * (size_t)w + (size_t)i);
                    }
                }
            }
        }
        bool border = within == NULL && (x0 == 0 || y0 == 0 || x1 == w - 1 || y1 == h - 1);
        if (border || tail - start > limit) {
            for (size_t i = start; i < tail; i++) {
                label[queue[i]] = PDE_GRID_OUTSIDE;
            }
            tail = start; /* forget its pixels */
            continue;
        }
        queue[start] = -queue[start] - 1;
        patches++;
    }
    /* the solves' need: each patch's own, on the labels as they are now (a patch solved
     * earlier only turns unknowns known, which needs less) */
    pde_grid_inpaint_params gp;
    pde_grid_inpaint_defaults(&gp, PDE_GRID_BIHARMONIC);
    size_t solve = 0;
    for (size_t st = 0; st < tail;) {
        size_t cnt = patch_count(queue, st, tail);
        pde_lid_box b;
        patch_window(queue, st, cnt, w, h, &b);
        pde_grid g = patch_grid(s, label, &b);
        /* 0: nothing to solve, or refused (the solve below then says why) */
        size_t bytes = pde_grid_inpaint_workspace_size(&g, &gp);
        solve = bytes > solve ? bytes : solve;
        st += cnt;
    }
    size_t seeds_bytes = pde_align_up(2u * n * sizeof(int32_t));
    size_t need = base - seeds_bytes + (solve > seeds_bytes ? pde_align_up(solve) : seeds_bytes);
    info->work_needed = need;
    if (work_bytes < need) {
        return PDE_ENOSPC;
    }
    void *ws = after;
    size_t work2_bytes = work_bytes - (size_t)(after - (uint8_t *)work);
    /* pass 2: each patch solved in its own window (a neighbour partly in the window is
     * solved again, properly, in its own) and then held as known */
    int rc = 0;
    for (size_t st = 0; st < tail && rc == 0;) {
        size_t cnt = patch_count(queue, st, tail);
        pde_lid_box b;
        patch_window(queue, st, cnt, w, h, &b);
        pde_grid g = patch_grid(s, label, &b);
        pde_grid_report rep;
        rc = pde_grid_inpaint(&g, &gp, ws, work2_bytes, &rep);
        rc = rc == PDE_ECONV ? 0 : rc; /* the last iterate is written; good enough to fill */
        for (size_t i = st; i < st + cnt && rc == 0; i++) {
            size_t k = (size_t)(queue[i] < 0 ? -queue[i] - 1 : queue[i]);
            pde_real xn, yn;
            label[k] = PDE_GRID_KNOWN;
            if (!pde_isfinite(s->z[k]) ||
                pde_lens_undistort(s->camera, (pde_real)(k % (size_t)w), (pde_real)(k / (size_t)w),
                                   &xn, &yn) != 0) {
                s->z[k] = pde_nan();
                label[k] = PDE_GRID_OUTSIDE;
                continue;
            }
            s->x[k] = xn * s->z[k];
            s->y[k] = yn * s->z[k];
            if (s->sigma != NULL) {
                s->sigma[k] = sig;
            }
        }
        if (rc == 0) {
            info->filled += (int)cnt;
            info->patches++;
        }
        st += cnt;
    }
    (void)patches;
    return rc;
}

/* The camera-frame centre of the projector, O = -R^T t (X_p = R X_c + t). */
static void projector_centre(const pde_rig *rig, pde_real o[3])
{
    for (int a = 0; a < 3; a++) {
        o[a] = -(rig->R[a] * rig->t[0] + rig->R[3 + a] * rig->t[1] + rig->R[6 + a] * rig->t[2]);
    }
}

/* The depth along ray r (z = 1 on it) where the projector ray from o through q, beyond q,
 * crosses it (the closest approach of the two lines); 0 when it does not (parallel, or
 * only before q). */
static pde_real shadow_line_depth(const pde_real r[3], const pde_real o[3], const pde_real q[3])
{
    pde_real d[3] = {q[0] - o[0], q[1] - o[1], q[2] - o[2]};
    /* t r = o + l d in the least-squares sense */
    pde_real a11 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    pde_real a12 = -(r[0] * d[0] + r[1] * d[1] + r[2] * d[2]);
    pde_real a22 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    pde_real b1 = r[0] * o[0] + r[1] * o[1] + r[2] * o[2];
    pde_real b2 = -(d[0] * o[0] + d[1] * o[1] + d[2] * o[2]);
    pde_real det = a11 * a22 - a12 * a12;
    if (!(pde_fabs(det) > PDE_R(1e-12) * a11 * a22)) {
        return PDE_R(0);
    }
    pde_real t = (b1 * a22 - a12 * b2) / det, l = (a11 * b2 - a12 * b1) / det;
    return l > PDE_R(1) && t > PDE_R(0) ? t : PDE_R(0);
}


/* The lit surface beyond pixel (i, j)'s shadow, away from the projector (direction
 * -dx, -dy), continued back to it: the first PDE_LID_SHADOW_FAR consecutive decoded
 * pixels met within reach steps, their two halves' means giving the slope per step,
 * extrapolated to (i, j) and kept no deeper than the deepest of them. 0 when the walk
 * finds no such run. */
static pde_real far_side_depth(const pde_lid_scan *s, const uint8_t *raw, int i, int j, pde_real dx,
                               pde_real dy, int reach)
{
    const int w = s->width, h = s->height, half = PDE_LID_SHADOW_FAR / 2;
    pde_real sum[2] = {0, 0}, deepest = 0;
    int first = 0, got = 0;
    for (int st = 1; st <= reach && got < PDE_LID_SHADOW_FAR; st++) {
        int qi = (int)pde_floor((pde_real)i - dx * (pde_real)st + PDE_R(0.5));
        int qj = (int)pde_floor((pde_real)j - dy * (pde_real)st + PDE_R(0.5));
        if (qi < 0 || qj < 0 || qi >= w || qj >= h) {
            return 0;
        }
        size_t q = (size_t)qj * (size_t)w + (size_t)qi;
        bool ok = raw[q] && pde_isfinite(s->z[q]);
        if (first == 0 && !ok) {
            continue;
        }
        if (!ok) {
            return 0; /* the run is broken: no surface to continue */
        }
        first = first == 0 ? st : first;
        sum[got / half] += s->z[q];
        deepest = pde_fmax(deepest, s->z[q]);
        got++;
    }
    if (got < PDE_LID_SHADOW_FAR) {
        return 0;
    }
    pde_real m0 = sum[0] / (pde_real)half, m1 = sum[1] / (pde_real)half;
    pde_real slope = (m0 - m1) / (pde_real)half; /* per step towards (i, j) */
    pde_real z = m0 + slope * ((pde_real)first + (pde_real)(half - 1) / PDE_R(2));
    return pde_fmin(z, deepest);
}

int pde_lid_shadow_bound(pde_lid_scan *s, const uint8_t *raw, const uint8_t *status,
                         const uint8_t *mask, const pde_rig *rig, int reach_px,
                         pde_lid_shadow_info *info)
{
    pde_lid_shadow_info local;
    if (info == NULL) {
        info = &local;
    }
    pde_memset(info, 0, sizeof(*info));
    if (s == NULL || s->x == NULL || s->y == NULL || s->z == NULL || raw == NULL ||
        status == NULL || mask == NULL || rig == NULL || s->width < 2 || s->height < 2 ||
        reach_px < 1 || reach_px > 16384) {
        return PDE_EINVAL;
    }
    const int w = s->width, h = s->height;
    pde_real o[3];
    projector_centre(rig, o);
    const pde_real fx = rig->camera.fx, fy = rig->camera.fy;
    for (int j = 0; j < h; j++) {
        for (int i = 0; i < w; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (mask[k] != PDE_WOUND_INSIDE || raw[k] || status[k] != PDE_SL_SHADOW ||
                !pde_isfinite(s->z[k]) || !(s->z[k] > 0)) {
                continue;
            }
            info->shadowed++;
            const pde_real r[3] = {s->x[k] / s->z[k], s->y[k] / s->z[k], PDE_R(1)};
            /* towards the projector in the image: the image motion of r's point moved
             * towards o (pinhole; each candidate's test below is exact in 3D) */
            pde_real dx = fx * (o[0] - r[0] * o[2]), dy = fy * (o[1] - r[1] * o[2]);
            pde_real dl = pde_sqrt(dx * dx + dy * dy);
            if (!(dl > 0)) {
                continue;
            }
            dx /= dl;
            dy /= dl;
            pde_real bound = PDE_R(0);
            int tested = 0;
            for (int st = 1; st <= reach_px && tested < PDE_LID_SHADOW_OCCLUDERS; st++) {
                int qi = (int)pde_floor((pde_real)i + dx * (pde_real)st + PDE_R(0.5));
                int qj = (int)pde_floor((pde_real)j + dy * (pde_real)st + PDE_R(0.5));
                if (qi < 0 || qj < 0 || qi >= w || qj >= h) {
                    break;
                }
                size_t q = (size_t)qj * (size_t)w + (size_t)qi;
                if (!raw[q] || !pde_isfinite(s->z[q])) {
                    continue;
                }
                tested++;
                const pde_real qp[3] = {s->x[q], s->y[q], s->z[q]};
                pde_real t = shadow_line_depth(r, o, qp);
                if (t > 0 && (bound == 0 || t < bound)) {
                    bound = t;
                }
            }
            pde_real z0 = s->z[k], z = z0;
            if (bound > z) {
                info->deepened++;
                z = bound;
            }
            /* the unseen part: between the grazing ray and the lit far side continued */
            pde_real far = far_side_depth(s, raw, i, j, dx, dy, reach_px);
            if (far > z) {
                pde_real c2 = PDE_R(1) / (r[0] * r[0] + r[1] * r[1] + PDE_R(1));
                pde_real sa = c2 * pde_sqrt(c2) / (fx * fy);
                info->continued++;
                info->unseen_mm3 += (far * far * far - z * z * z) / PDE_R(3) * sa;
                z += (far - z) / PDE_R(2);
            }
            if (z != z0) {
                info->added_mm += z - z0;
                s->x[k] = r[0] * z;
                s->y[k] = r[1] * z;
                s->z[k] = z;
            }
        }
    }
    return 0;
}
