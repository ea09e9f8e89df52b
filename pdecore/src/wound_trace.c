/*
 * The trace against the detected edge: how far each vertex of a clinician's outline
 * lies from a second polygon (normally pde_wound_auto_margin's edge), in mm on the
 * surface, and the outline pulled onto that edge where it strays beyond a tolerance
 * (pdecore/wound.h, pde_wound_trace_offsets).
 */
#include "wound_internal.h"

/* Squared distance from (px, py) to segment a-b and the nearest point on it. */
static pde_real seg_dist2(pde_real px, pde_real py, const pde_real *a, const pde_real *b,
                          pde_real *cx, pde_real *cy)
{
    pde_real dx = b[0] - a[0], dy = b[1] - a[1];
    pde_real ll = dx * dx + dy * dy;
    pde_real t = ll > PDE_R(0) ? ((px - a[0]) * dx + (py - a[1]) * dy) / ll : PDE_R(0);
    t = pde_fmin(pde_fmax(t, PDE_R(0)), PDE_R(1));
    *cx = a[0] + t * dx;
    *cy = a[1] + t * dy;
    pde_real ex = px - *cx, ey = py - *cy;
    return ex * ex + ey * ey;
}

/* Even-odd rule: is (px, py) inside the polygon? */
static bool inside(const pde_real *xy, int n, pde_real px, pde_real py)
{
    bool in = false;
    for (int k = 0, l = n - 1; k < n; l = k++) {
        pde_real yk = xy[2 * k + 1], yl = xy[2 * l + 1];
        if ((yk > py) != (yl > py)) {
            pde_real x = xy[2 * l] + (py - yl) * (xy[2 * k] - xy[2 * l]) / (yk - yl);
            if (px < x) {
                in = !in;
            }
        }
    }
    return in;
}

/* mm per pixel at image point (x, y): the surface's length over 2 B pixels (B = 4, so
 * that the samples' noise hardly lengthens it) right and down of the nearest pixel whose
 * neighbours B away are valid, within 3 px, averaged (0 when none). */
static pde_real local_scale(const pde_wound_surface *s, pde_real x, pde_real y)
{
    const int B = 4;
    int ci = (int)pde_floor(x + PDE_R(0.5)), cj = (int)pde_floor(y + PDE_R(0.5));
    for (int r = 0; r <= 3; r++) {
        for (int j = cj - r; j <= cj + r; j++) {
            for (int i = ci - r; i <= ci + r; i++) {
                if (i < B || j < B || i + B >= s->width || j + B >= s->height) {
                    continue;
                }
                pde_real a[3], b[3], u[3], v[3];
                if (pde_wound__get(s, i - B, j, a) && pde_wound__get(s, i + B, j, b) &&
                    pde_wound__get(s, i, j - B, u) && pde_wound__get(s, i, j + B, v)) {
                    pde_real d1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
                    pde_real d2[3] = {v[0] - u[0], v[1] - u[1], v[2] - u[2]};
                    return (pde_wound__norm3(d1) + pde_wound__norm3(d2)) / (PDE_R(4) * (pde_real)B);
                }
            }
        }
    }
    return PDE_R(0);
}

int pde_wound_trace_offsets(const pde_wound_surface *surf, const pde_real *trace, int n,
                            const pde_real *edge, int ne, pde_real tol_mm, pde_real *offset_mm,
                            pde_real *pulled, pde_wound_trace_info *info)
{
    if (info == NULL || trace == NULL || edge == NULL || n < 3 || ne < 3 || !(tol_mm >= PDE_R(0)) ||
        pde_wound__surface_check(surf) != 0) {
        return PDE_EINVAL;
    }
    for (int k = 0; k < n; k++) {
        if (!pde_isfinite(trace[2 * k]) || !pde_isfinite(trace[2 * k + 1])) {
            return PDE_EDOM;
        }
    }
    for (int k = 0; k < ne; k++) {
        if (!pde_isfinite(edge[2 * k]) || !pde_isfinite(edge[2 * k + 1])) {
            return PDE_EDOM;
        }
    }
    /* the scale: per vertex, the mean of the vertices that have one where a vertex has none */
    pde_real ssum = PDE_R(0);
    int scount = 0;
    for (int k = 0; k < n; k++) {
        pde_real sc = local_scale(surf, trace[2 * k], trace[2 * k + 1]);
        if (sc > PDE_R(0)) {
            ssum += sc;
            scount++;
        }
    }
    if (scount == 0) {
        return PDE_EEMPTY;
    }
    pde_real smean = ssum / (pde_real)scount;
    pde_wound_trace_info I = {PDE_R(0), PDE_R(0), PDE_R(0), PDE_R(0), smean, 0};
    pde_real wsum = PDE_R(0), s1 = PDE_R(0), s2 = PDE_R(0), woff = PDE_R(0);
    for (int k = 0; k < n; k++) {
        pde_real x = trace[2 * k], y = trace[2 * k + 1];
        pde_real best = PDE_R(-1), bx = x, by = y;
        for (int e = 0; e < ne; e++) {
            int f = e + 1 == ne ? 0 : e + 1;
            pde_real cx, cy;
            pde_real d2 = seg_dist2(x, y, edge + 2 * e, edge + 2 * f, &cx, &cy);
            if (best < PDE_R(0) || d2 < best) {
                best = d2;
                bx = cx;
                by = cy;
            }
        }
        pde_real sc = local_scale(surf, x, y);
        sc = sc > PDE_R(0) ? sc : smean;
        pde_real dpx = pde_sqrt(best);
        pde_real dmm = dpx * sc * (inside(edge, ne, x, y) ? PDE_R(-1) : PDE_R(1));
        if (offset_mm != NULL) {
            offset_mm[k] = dmm;
        }
        if (pulled != NULL) {
            /* moved along the way to the nearest edge point by what exceeds the tolerance */
            pde_real excess = pde_fabs(dmm) > tol_mm ? (pde_fabs(dmm) - tol_mm) / pde_fabs(dmm) : PDE_R(0);
            pulled[2 * k] = x + excess * (bx - x);
            pulled[2 * k + 1] = y + excess * (by - y);
        }
        /* weight: half the image length of the two edges at the vertex */
        int kp = k == 0 ? n - 1 : k - 1, kn = k + 1 == n ? 0 : k + 1;
        pde_real w = PDE_R(0.5) * (pde_hypot(trace[2 * kn] - x, trace[2 * kn + 1] - y) +
                                   pde_hypot(x - trace[2 * kp], y - trace[2 * kp + 1]));
        wsum += w;
        s1 += w * dmm;
        s2 += w * dmm * dmm;
        if (pde_fabs(dmm) > tol_mm) {
            woff += w;
            I.moved++;
        }
        I.max_mm = pde_fmax(I.max_mm, pde_fabs(dmm));
    }
    if (!(wsum > PDE_R(0))) {
        return PDE_EDEGEN;
    }
    I.mean_mm = s1 / wsum;
    I.rms_mm = pde_sqrt(s2 / wsum);
    I.off_fraction = woff / wsum;
    *info = I;
    return 0;
}
