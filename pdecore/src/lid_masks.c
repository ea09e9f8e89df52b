/*
 * pdecore/lid: what was decoded, the margin's masks, the coverage gate and the bed's
 * smoothing (pdecore/lid.h).
 */
#include "lid_internal.h"

void pde_lid_decoded(const pde_lid_scan *s, uint8_t *raw)
{
    size_t n = (size_t)s->width * (size_t)s->height;
    for (size_t k = 0; k < n; k++) {
        raw[k] = pde_isfinite(s->z[k]) ? 1u : 0u;
    }
}

int pde_lid__resolve(const pde_lid_params *p, pde_lid_params *out)
{
    pde_lid_params q;
    pde_memset(&q, 0, sizeof(q));
    if (p != NULL) {
        q = *p;
    }
    q.ring_px = q.ring_px == 0 ? 4 : q.ring_px;
    q.gap_px = q.gap_px == 0 ? 3 : q.gap_px < 0 ? 0 : q.gap_px;
    q.skin_px = q.skin_px == 0 ? 40 : q.skin_px < 0 ? 0 : q.skin_px;
    q.step = q.step == 0 ? 2 : q.step;
    q.tol = q.tol == PDE_R(0) ? PDE_R(1e-4) : q.tol;
    if (q.ring_px < 1 || q.ring_px > 32 || q.gap_px > 32 || q.skin_px > 256 || q.step < 1 ||
        q.step > 8 || !(q.tol > PDE_R(0)) || !(q.tol < PDE_R(1))) {
        return PDE_EINVAL;
    }
    *out = q;
    return 0;
}

/* floor / ceil of the vertices' box; false for no vertex or a non-finite one */
static bool vertex_box(const pde_real *xy, int n, pde_lid_box *b)
{
    if (xy == NULL || n < 1) {
        return false;
    }
    pde_real x0 = xy[0], y0 = xy[1], x1 = xy[0], y1 = xy[1];
    for (int i = 0; i < n; i++) {
        if (!pde_isfinite(xy[2 * i]) || !pde_isfinite(xy[2 * i + 1])) {
            return false;
        }
        x0 = pde_fmin(x0, xy[2 * i]);
        x1 = pde_fmax(x1, xy[2 * i]);
        y0 = pde_fmin(y0, xy[2 * i + 1]);
        y1 = pde_fmax(y1, xy[2 * i + 1]);
    }
    if (x0 < PDE_R(-1e6) || y0 < PDE_R(-1e6) || x1 > PDE_R(1e6) || y1 > PDE_R(1e6)) {
        return false;
    }
    b->x0 = (int)pde_floor(x0);
    b->y0 = (int)pde_floor(y0);
    b->x1 = -(int)pde_floor(-x1);
    b->y1 = -(int)pde_floor(-y1);
    return true;
}

void pde_lid__window(const pde_lid_box *margin, int pad, int w, int h, pde_lid_box *b)
{
    b->x0 = pde_imax(0, margin->x0 - pad - 1);
    b->y0 = pde_imax(0, margin->y0 - pad - 1);
    b->x1 = pde_imin(w - 1, margin->x1 + pad + 1);
    b->y1 = pde_imin(h - 1, margin->y1 + pad + 1);
}

size_t pde_lid_masks_workspace_size(const pde_real *xy, int n, int width, int height,
                                    const pde_lid_params *p)
{
    pde_lid_params q;
    pde_lid_box mb, b;
    if (pde_lid__resolve(p, &q) != 0 || width < 2 || height < 2 || !vertex_box(xy, n, &mb)) {
        return 0;
    }
    pde_lid__window(&mb, q.gap_px + q.ring_px, width, height, &b);
    int bw = pde_imax(1, b.x1 - b.x0 + 1);
    return pde_align_up(pde_wound_mask_workspace_size(bw)) +
           pde_align_up(2u * (size_t)n * sizeof(pde_real));
}

/* pde_wound_margin_mask over the whole image, computed in box only */
static int window_mask(const pde_real *xy, int n, int ring, uint8_t *mask, int w, int h,
                       const pde_lid_box *box, void *work, size_t work_bytes)
{
    pde_memset(mask, PDE_WOUND_OUTSIDE, (size_t)w * (size_t)h);
    int bw = box->x1 - box->x0 + 1, bh = box->y1 - box->y0 + 1;
    if (bw < 1 || bh < 1) {
        return 0;
    }
    size_t mws = pde_align_up(pde_wound_mask_workspace_size(bw));
    pde_real *sxy = (pde_real *)((uint8_t *)work + mws);
    if (work_bytes < mws + 2u * (size_t)n * sizeof(pde_real)) {
        return PDE_ENOSPC;
    }
    for (int i = 0; i < n; i++) {
        sxy[2 * i] = xy[2 * i] - (pde_real)box->x0;
        sxy[2 * i + 1] = xy[2 * i + 1] - (pde_real)box->y0;
    }
    size_t off = (size_t)box->y0 * (size_t)w + (size_t)box->x0;
    return pde_wound_margin_mask(sxy, n, ring, mask + off, bw, bh, w, work, mws);
}

int pde_lid_masks_make(const pde_real *xy, int n, const pde_lid_params *p, pde_lid_masks *m,
                       void *work, size_t work_bytes)
{
    pde_lid_params q;
    if (m == NULL || m->mask == NULL || m->gap == NULL || pde_lid__resolve(p, &q) != 0 ||
        m->width < 2 || m->height < 2 || m->width > 16384 || m->height > 16384) {
        return PDE_EINVAL;
    }
    pde_lid_box mb;
    if (!vertex_box(xy, n, &mb)) {
        return PDE_EINVAL;
    }
    size_t need = pde_lid_masks_workspace_size(xy, n, m->width, m->height, &q);
    if (work == NULL || work_bytes < need) {
        return PDE_ENOSPC;
    }
    const int w = m->width, h = m->height;
    pde_lid_box box;
    pde_lid__window(&mb, q.gap_px + q.ring_px, w, h, &box);
    m->margin = mb;
    m->box = box;
    m->gap_px = q.gap_px;
    m->ring_px = q.ring_px;
    m->inside.x0 = m->inside.y0 = 0;
    m->inside.x1 = m->inside.y1 = -1;
    int rc = window_mask(xy, n, q.gap_px + q.ring_px, m->mask, w, h, &box, work, work_bytes);
    if (rc == 0 && q.gap_px > 0) {
        rc = window_mask(xy, n, q.gap_px, m->gap, w, h, &box, work, work_bytes);
    } else if (rc == 0) {
        pde_memset(m->gap, PDE_WOUND_OUTSIDE, (size_t)w * (size_t)h);
    }
    if (rc) {
        return rc;
    }
    pde_lid_box ib = {w, h, -1, -1};
    for (int j = box.y0; j <= box.y1; j++) {
        const uint8_t *row = m->mask + (size_t)j * (size_t)w;
        for (int i = box.x0; i <= box.x1; i++) {
            if (row[i] == PDE_WOUND_INSIDE) {
                ib.x0 = i < ib.x0 ? i : ib.x0;
                ib.x1 = i > ib.x1 ? i : ib.x1;
                ib.y0 = j < ib.y0 ? j : ib.y0;
                ib.y1 = j > ib.y1 ? j : ib.y1;
            }
        }
    }
    if (ib.x1 >= ib.x0) {
        m->inside = ib;
    }
    return 0;
}

int pde_lid_coverage(const uint8_t *raw, const pde_lid_masks *m, pde_lid_coverage_info *info)
{
    if (raw == NULL || m == NULL || m->mask == NULL || m->gap == NULL || info == NULL) {
        return PDE_EINVAL;
    }
    pde_memset(info, 0, sizeof(*info));
    const int w = m->width, h = m->height;
    const uint8_t *mask = m->mask, *gap = m->gap;
    for (int j = m->box.y0; j <= m->box.y1; j++) {
        for (int i = m->box.x0; i <= m->box.x1; i++) {
            size_t k = (size_t)j * (size_t)w + (size_t)i;
            if (mask[k] == PDE_WOUND_INSIDE) {
                info->inside++;
                info->inside_decoded += raw[k] != 0;
                bool border = i == 0 || j == 0 || i == w - 1 || j == h - 1 ||
                              mask[k - 1] != PDE_WOUND_INSIDE || mask[k + 1] != PDE_WOUND_INSIDE ||
                              mask[k - (size_t)w] != PDE_WOUND_INSIDE ||
                              mask[k + (size_t)w] != PDE_WOUND_INSIDE;
                if (border) {
                    info->edge++;
                    info->edge_decoded += raw[k] != 0;
                }
            } else if (mask[k] == PDE_WOUND_RING) {
                info->ring++;
                info->ring_decoded += raw[k] != 0;
                if (gap[k] == PDE_WOUND_RING) {
                    info->edge++;
                    info->edge_decoded += raw[k] != 0;
                }
            }
        }
    }
    if (2 * info->inside_decoded < info->inside) {
        info->shortfall = PDE_LID_SHORT_INSIDE;
    } else if (2 * info->ring_decoded < info->ring) {
        info->shortfall = PDE_LID_SHORT_RING;
    } else if (4 * info->edge_decoded < info->edge) {
        info->shortfall = PDE_LID_SHORT_EDGE;
    }
    return info->shortfall != PDE_LID_COVERED ? PDE_EEMPTY : 0;
}

/* the smoothing's window: the inside's box grown by 2, clipped (empty: none) */
static bool smooth_window(const pde_lid_masks *m, pde_lid_box *b)
{
    const pde_lid_box *ib = &m->inside;
    if (ib->x1 < ib->x0 || ib->y1 < ib->y0) {
        return false;
    }
    b->x0 = pde_imax(0, ib->x0 - 2);
    b->y0 = pde_imax(0, ib->y0 - 2);
    b->x1 = pde_imin(m->width - 1, ib->x1 + 2);
    b->y1 = pde_imin(m->height - 1, ib->y1 + 2);
    return b->x1 - b->x0 + 1 >= 5 && b->y1 - b->y0 + 1 >= 5;
}

size_t pde_lid_smooth_workspace_size(const pde_lid_masks *m)
{
    pde_lid_box b;
    if (m == NULL || !smooth_window(m, &b)) {
        return m == NULL ? 0 : PDE_ALIGN;
    }
    int ww = b.x1 - b.x0 + 1, wh = b.y1 - b.y0 + 1;
    size_t n = (size_t)ww * (size_t)wh;
    return pde_align_up(n) + pde_align_up(2u * n * sizeof(pde_real)) +
           pde_align_up(pde_grid_smooth_workspace_size(ww));
}

int pde_lid_smooth_bed(pde_lid_scan *s, const pde_lid_masks *m, int steps, void *work,
                       size_t work_bytes)
{
    if (s == NULL || m == NULL || m->mask == NULL || steps < 0 || s->width != m->width ||
        s->height != m->height) {
        return PDE_EINVAL;
    }
    pde_lid_box b;
    if (steps == 0 || !smooth_window(m, &b)) {
        return 0;
    }
    if (work == NULL || work_bytes < pde_lid_smooth_workspace_size(m)) {
        return PDE_ENOSPC;
    }
    const int w = s->width;
    int ww = b.x1 - b.x0 + 1, wh = b.y1 - b.y0 + 1;
    size_t n = (size_t)ww * (size_t)wh;
    uint8_t *label = (uint8_t *)work;
    pde_real *rx = (pde_real *)(label + pde_align_up(n));
    void *ws = (uint8_t *)rx + pde_align_up(2u * n * sizeof(pde_real));
    size_t wsb = pde_grid_smooth_workspace_size(ww);
    for (int j = 0; j < wh; j++) {
        for (int i = 0; i < ww; i++) {
            size_t k = (size_t)(b.y0 + j) * (size_t)w + (size_t)(b.x0 + i);
            size_t q = (size_t)j * (size_t)ww + (size_t)i;
            bool ok = pde_isfinite(s->z[k]) && s->z[k] > PDE_R(0);
            label[q] = !ok ? (uint8_t)PDE_GRID_OUTSIDE
                       : m->mask[k] == PDE_WOUND_INSIDE ? (uint8_t)PDE_GRID_UNKNOWN
                                                        : (uint8_t)PDE_GRID_KNOWN;
            rx[2 * q] = ok ? s->x[k] / s->z[k] : PDE_R(0);
            rx[2 * q + 1] = ok ? s->y[k] / s->z[k] : PDE_R(0);
        }
    }
    size_t off = (size_t)b.y0 * (size_t)w + (size_t)b.x0;
    pde_grid g = {s->z + off, ww, wh, w, 1, label, ww};
    int rc = pde_grid_smooth(&g, PDE_GRID_BIHARMONIC, PDE_R(0.5), steps, ws, wsb);
    for (int j = 0; rc == 0 && j < wh; j++) {
        for (int i = 0; i < ww; i++) {
            size_t k = off + (size_t)j * (size_t)w + (size_t)i;
            size_t q = (size_t)j * (size_t)ww + (size_t)i;
            if (label[q] == PDE_GRID_UNKNOWN) {
                s->x[k] = rx[2 * q] * s->z[k];
                s->y[k] = rx[2 * q + 1] * s->z[k];
            }
        }
    }
    return rc;
}
