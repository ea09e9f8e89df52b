/*
 * PDE wound templates (pdecore/template.h): boundary conditions from L, W, D and a class,
 * two Bloor-Wilson patches, their figures.
 */
#include "pdecore/template.h"
#include "pdecore/pdmath.h"

#include "template_table.h"

#define TM PDE_TEMPLATE_M
#define PERIM_NV 256

/* the workspace: the plan, then five curves of TM samples (margin, two bed rings, two
 * lid rings), then pde_bw_solve's work */
typedef struct tmpl_work {
    pde_bw_plan plan;
    pde_real curve[5][3 * TM];
} tmpl_work;

const pde_template_table *pde_template_table_fitted(void)
{
    return &template_table_fitted;
}

size_t pde_template_workspace_size(void)
{
    return pde_align_up(sizeof(tmpl_work)) + pde_bw_solve_workspace_size(TM);
}

static int finite(pde_real x)
{
    return x - x == PDE_R(0);
}

int pde_template_check(const pde_template_input *in)
{
    if (in == NULL) {
        return PDE_EINVAL;
    }
    if (!finite(in->length_mm) || !finite(in->width_mm) || !finite(in->depth_mm) ||
        !finite(in->roughness) || !finite(in->limb_radius_mm) || !finite(in->ruler_sd_mm)) {
        return PDE_EDOM;
    }
    if (in->margin < 0 || in->margin >= PDE_TEMPLATE_MARGINS || in->bed < 0 ||
        in->bed >= PDE_TEMPLATE_BEDS) {
        return PDE_EINVAL;
    }
    if (!(in->width_mm >= PDE_R(1)) || !(in->length_mm <= PDE_R(300)) ||
        in->width_mm > in->length_mm) {
        return PDE_EINVAL;
    }
    if (!(in->depth_mm >= PDE_R(0.05)) || !(in->depth_mm <= PDE_R(100))) {
        return PDE_EINVAL;
    }
    if (!(in->roughness >= PDE_R(0)) || in->roughness > PDE_R(0.4) ||
        (in->margin == PDE_TEMPLATE_ELLIPSE && in->roughness > PDE_R(0))) {
        return PDE_EINVAL;
    }
    pde_real R = in->limb_radius_mm;
    if (R != PDE_R(0) &&
        (!(R >= PDE_R(10)) || R > PDE_R(1000) || in->depth_mm >= R || in->width_mm > PDE_R(2) * R)) {
        return PDE_EINVAL;
    }
    if (!(in->ruler_sd_mm >= PDE_R(0))) {
        return PDE_EINVAL;
    }
    return 0;
}

static pde_real sq(pde_real x)
{
    return x * x;
}

/* asin(x) for 0 <= x <= 1 by Newton on sin(y) = x from the series start (pdmath has no
 * asin); x = 1 gives pi/2 */
static pde_real pde_asin_small(pde_real x)
{
    if (x >= PDE_R(1)) {
        return PDE_R(0.5) * PDE_PI;
    }
    pde_real y = x + x * x * x / PDE_R(6);
    for (int i = 0; i < 6; i++) {
        pde_real s, c;
        pde_sincos(y, &s, &c);
        y -= (s - x) / c;
    }
    return y;
}

/* the fixed roughness pattern: harmonics 2..7, amplitude 1/j, phase 1.3 j, unit RMS */
static pde_real rough_pattern(pde_real v)
{
    pde_real g = 0, ss = 0;
    for (int j = 2; j <= 7; j++) {
        pde_real amp = PDE_R(1) / (pde_real)j;
        g += amp * pde_cos((pde_real)j * v + PDE_R(1.3) * (pde_real)j);
        ss += PDE_R(0.5) * amp * amp;
    }
    return g / pde_sqrt(ss);
}

/* a skin-frame point (x, y, depth h) onto the skin: plane z = -h, or the limb */
static void place(pde_real x, pde_real y, pde_real h, pde_real R, pde_real *out)
{
    if (R == PDE_R(0)) {
        out[0] = x;
        out[1] = y;
        out[2] = -h;
        return;
    }
    pde_real s, c;
    pde_sincos(y / R, &s, &c);
    out[0] = x;
    out[1] = (R - h) * s;
    out[2] = (R - h) * c - R;
}


/* length of the closed curve u = 0 of a patch, as a PERIM_NV-gon */
static int perimeter_of(const pde_bw_patch *p, pde_real *out)
{
    pde_bw_point a, b;
    int err = pde_bw_eval_grid(p, 0, 0, PERIM_NV, &a);
    pde_real first[3] = {a.X[0], a.X[1], a.X[2]}, len = 0;
    for (int j = 1; j <= PERIM_NV && (err == 0 || err == PDE_EDEGEN); j++) {
        err = pde_bw_eval_grid(p, 0, j % PERIM_NV, PERIM_NV, &b);
        const pde_real *q = j == PERIM_NV ? first : b.X;
        len += pde_sqrt(sq(q[0] - a.X[0]) + sq(q[1] - a.X[1]) + sq(q[2] - a.X[2]));
        a = b;
    }
    if (err != 0 && err != PDE_EDEGEN) {
        return err;
    }
    *out = len;
    return 0;
}

int pde_template_build(const pde_template_input *in, const pde_template_table *table,
                       void *work, size_t work_bytes, pde_template *out)
{
    int err = pde_template_check(in);
    if (err) {
        return err;
    }
    if (out == NULL || work == NULL) {
        return PDE_EINVAL;
    }
    if (work_bytes < pde_template_workspace_size()) {
        return PDE_ENOSPC;
    }
    if (table == NULL) {
        table = &template_table_fitted;
    }
    const pde_template_margin_consts *mc = &table->margin[in->margin];
    const pde_template_bed_consts *bc = &table->bed[in->bed];
    pde_real k2 = mc->k0 + mc->k1 * in->roughness;
    if (!(k2 > PDE_R(0.01)) || !(bc->ring_c[0] > 0) || !(bc->ring_c[1] > 0)) {
        return PDE_EINVAL;
    }
    tmpl_work *w = (tmpl_work *)work;
    void *solve_work = (unsigned char *)work + pde_align_up(sizeof(tmpl_work));
    size_t solve_bytes = work_bytes - pde_align_up(sizeof(tmpl_work));
    err = pde_bw_plan_init(&w->plan, PDE_TEMPLATE_A, PDE_TEMPLATE_N, PDE_BW_POSITIONAL,
                           PDE_R(1.0 / 3), PDE_R(2.0 / 3));
    if (err) {
        return err;
    }
    pde_real k = pde_sqrt(k2), R = in->limb_radius_mm, D = in->depth_mm;
    /* on a limb W is the chord (the truth's width: in the margin's plane); the skin
     * frame's y is the arc */
    pde_real hw0 = PDE_R(0.5) * in->width_mm;
    if (R > PDE_R(0)) {
        hw0 = R * pde_asin_small(hw0 / R);
    }
    pde_real hl = PDE_R(0.5) * in->length_mm * k, hw = hw0 * k;
    pde_real amp = mc->e * in->roughness;
    pde_real ox = bc->offset * PDE_R(0.5) * in->length_mm;
    for (int j = 0; j < TM; j++) {
        pde_real v = PDE_TWO_PI * (pde_real)j / (pde_real)TM, s, c;
        pde_sincos(v, &s, &c);
        pde_real f = amp > PDE_R(0) ? pde_exp(amp * rough_pattern(v)) : PDE_R(1);
        pde_real mx = hl * c * f, my = hw * s * f;
        place(mx, my, 0, R, &w->curve[0][3 * j]);
        for (int i = 0; i < 2; i++) {
            pde_real ci = bc->ring_c[i], li = PDE_R(2 - i) / PDE_R(3);
            place(ci * mx + (PDE_R(1) - ci) * ox, ci * my, bc->ring_d[i] * D, R,
                  &w->curve[1 + i][3 * j]);
            /* the lid: rings at 2/3, 1/3 of the margin, so it is the skin linear in u */
            place(li * mx + (PDE_R(1) - li) * ox, li * my, 0, R, &w->curve[3 + i][3 * j]);
        }
    }
    pde_real deepest[3], top[3];
    place(ox, 0, D, R, deepest);
    place(ox, 0, 0, R, top);
    const pde_bw_curve bed_c[4] = {{w->curve[0], TM}, {w->curve[1], TM}, {w->curve[2], TM},
                                   {deepest, 1}};
    const pde_bw_curve lid_c[4] = {{w->curve[0], TM}, {w->curve[3], TM}, {w->curve[4], TM},
                                   {top, 1}};
    pde_template t;
    err = pde_bw_solve(&w->plan, bed_c, PDE_BW_NO_REMAINDER, NULL, 0, solve_work, solve_bytes,
                       &t.bed);
    if (!err) {
        err = pde_bw_solve(&w->plan, lid_c, PDE_BW_NO_REMAINDER, NULL, 0, solve_work,
                           solve_bytes, &t.lid);
    }
    if (!err) {
        err = pde_bw_area(&t.lid, 16, 0, &t.area_mm2);
    }
    if (!err) {
        err = pde_bw_area(&t.bed, 16, 0, &t.bed_area_mm2);
    }
    pde_bw_props props;
    const pde_bw_patch *set[2] = {&t.lid, &t.bed};
    const int orient[2] = {-1, +1};
    if (!err) {
        err = pde_bw_properties(set, orient, 2, 16, 0, &props);
    }
    if (!err) {
        err = perimeter_of(&t.lid, &t.perimeter_mm);
    }
    if (err) {
        return err;
    }
    t.volume_mm3 = props.volume;
    t.closure = props.closure;
    pde_real rs = in->ruler_sd_mm;
    pde_real rl = sq(rs / in->length_mm) + sq(rs / in->width_mm), rd = sq(rs / D);
    pde_real sda = table->margin[in->margin].sd_area, sdp = table->margin[in->margin].sd_perimeter;
    pde_real sdv = table->sd_volume[in->margin][in->bed];
    t.area_sd_mm2 = t.area_mm2 * pde_sqrt(sq(sda) + rl);
    t.perimeter_sd_mm = t.perimeter_mm * pde_sqrt(sq(sdp) + PDE_R(0.5) * rl);
    t.volume_sd_mm3 = pde_fabs(t.volume_mm3) * pde_sqrt(sq(sdv) + rl + rd);
    *out = t;
    return 0;
}

const char *pde_template_margin_name(int margin)
{
    static const char *const n[PDE_TEMPLATE_MARGINS] = {"ellipse", "irregular"};
    return margin >= 0 && margin < PDE_TEMPLATE_MARGINS ? n[margin] : NULL;
}

const char *pde_template_bed_name(int bed)
{
    static const char *const n[PDE_TEMPLATE_BEDS] = {"bowl", "crater", "abrasion", "slope"};
    return bed >= 0 && bed < PDE_TEMPLATE_BEDS ? n[bed] : NULL;
}
