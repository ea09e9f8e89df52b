/*
 * The shape forecast of a wound's history (fw/forecast.h).
 */
#include "fw/forecast.h"
#include "fw/history.h"
#include "fw/status.h"
#include "pdecore/bw.h"
#include "pdecore/linalg.h"
#include "pdecore/model.h"
#include "pdecore/record.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define RING 256 /* margin points taken from a record's bed patch */
#define M FW_FORECAST_SAMPLES

typedef struct frame {
    double c[3], e1[3], e2[3];
} frame;

static double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* the margin of a visit's record: its bed patch's u = 0 curve, in camera mm. Returns 0, or
 * the fw_forecast_left_out reason the visit cannot be used */
static int record_margin(const fw_visit *v, double *xyz)
{
    if (v->from_template) {
        return FW_FORECAST_MANUAL; /* a template's margin is no observation of the shape */
    }
    if (v->record_bytes == 0) {
        return FW_FORECAST_NO_RECORD;
    }
    pde_record rec;
    size_t need = 0;
    if (pde_record_decode(v->record, v->record_bytes, &rec, NULL, 0, &need) != PDE_ENOSPC ||
        need == 0) {
        return FW_FORECAST_NO_MARGIN;
    }
    pde_real *coef = malloc(need * sizeof *coef);
    pde_bw_patch *patch = malloc(sizeof *patch);
    int rc = FW_FORECAST_NO_MARGIN;
    if (coef != NULL && patch != NULL &&
        pde_record_decode(v->record, v->record_bytes, &rec, coef, need, NULL) == 0 &&
        rec.n_patches >= 1 && !rec.from_template && /* the record's own flag, as the store's */
        pde_model_patch_import(patch, rec.patch[0].a, rec.patch[0].n_modes, rec.patch[0].coef) == 0) {
        rc = 0;
        for (int j = 0; j < RING && rc == 0; j++) {
            pde_bw_point pt;
            int e = pde_bw_eval_grid(patch, 0, j, RING, &pt);
            if (e != 0 && e != PDE_EDEGEN) { /* EDEGEN: no normal there, X is valid */
                rc = FW_FORECAST_NO_MARGIN;
                break;
            }
            for (int k = 0; k < 3 && rc == 0; k++) {
                xyz[3 * j + k] = pt.X[k];
                rc = isfinite(pt.X[k]) ? 0 : FW_FORECAST_NO_MARGIN;
            }
        }
    }
    free(coef);
    free(patch);
    return rc;
}

/* the curve's plane: centroid, normal towards the camera (the origin), e1 the camera's x
 * in the plane; then the curve in it (xy, RING pairs) */
static int plane_of(const double *xyz, frame *f, pde_real *xy)
{
    double c[3] = {0, 0, 0}, cov[9] = {0};
    for (int j = 0; j < RING; j++) {
        for (int k = 0; k < 3; k++) {
            c[k] += xyz[3 * j + k] / RING;
        }
    }
    for (int j = 0; j < RING; j++) {
        double d[3] = {xyz[3 * j] - c[0], xyz[3 * j + 1] - c[1], xyz[3 * j + 2] - c[2]};
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) {
                cov[3 * a + b] += d[a] * d[b];
            }
        }
    }
    pde_real a[9], w[3], v[9];
    for (int k = 0; k < 9; k++) {
        a[k] = (pde_real)cov[k];
    }
    pde_linalg_sym3_eig(a, w, v);
    double n[3] = {v[0], v[3], v[6]}; /* the smallest eigenvalue's vector */
    if (dot3(n, c) > 0) {
        n[0] = -n[0], n[1] = -n[1], n[2] = -n[2];
    }
    double x[3] = {1, 0, 0}, xn = dot3(x, n);
    double e1[3] = {x[0] - xn * n[0], x[1] - xn * n[1], x[2] - xn * n[2]};
    double l = sqrt(dot3(e1, e1));
    if (!(l > 0.1)) {
        return -1; /* a margin seen edge-on */
    }
    for (int k = 0; k < 3; k++) {
        f->e1[k] = e1[k] / l;
        f->c[k] = c[k];
    }
    f->e2[0] = n[1] * f->e1[2] - n[2] * f->e1[1];
    f->e2[1] = n[2] * f->e1[0] - n[0] * f->e1[2];
    f->e2[2] = n[0] * f->e1[1] - n[1] * f->e1[0];
    for (int j = 0; j < RING; j++) {
        double d[3] = {xyz[3 * j] - c[0], xyz[3 * j + 1] - c[1], xyz[3 * j + 2] - c[2]};
        xy[2 * j] = (pde_real)dot3(d, f->e1);
        xy[2 * j + 1] = (pde_real)dot3(d, f->e2);
    }
    return 0;
}

/* a visit's radii about its margin's area centroid; the frame moved to that centroid.
 * Returns 0 or a fw_forecast_left_out reason */
static int visit_radii(const fw_visit *v, pde_real *r, frame *f)
{
    double xyz[3 * RING];
    pde_real xy[2 * RING], cx, cy, area;
    int why = record_margin(v, xyz);
    if (why != 0) {
        return why;
    }
    if (plane_of(xyz, f, xy) != 0 ||
        pde_forecast_polygon_centroid(xy, RING, &cx, &cy, &area) != 0 ||
        pde_forecast_polar_from_polygon(xy, RING, cx, cy, M, r) != 0) {
        return FW_FORECAST_NO_MARGIN;
    }
    for (int k = 0; k < 3; k++) {
        f->c[k] += cx * f->e1[k] + cy * f->e2[k];
    }
    return 0;
}

static pde_real val(double x)
{
    return isfinite(x) && x > 0 ? (pde_real)x : (pde_real)NAN;
}

int fw_forecast_compute(const fw_history *h, int64_t date, fw_forecast *out, char *err,
                        size_t errlen)
{
    memset(out, 0, sizeof *out);
    if (h->n < 1) {
        return fw_fail(err, errlen, FW_ENOFORECAST, "wound '%s': no visits to forecast from", h->wound.wound);
    }
    int64_t last = fw_history_visit_day(&h->visits[h->n - 1]);
    char d[11];
    fw_date_format(last, d);
    if (date < last) {
        return fw_fail(err, errlen, FW_EUSAGE, "wound '%s': the forecast date is before the latest visit (%s)",
                       h->wound.wound, d);
    }
    if (date - last > FW_FORECAST_MAX_DAYS) {
        return fw_fail(err, errlen, FW_EUSAGE,
                       "wound '%s': the forecast date is more than %d days after the latest visit (%s)",
                       h->wound.wound, FW_FORECAST_MAX_DAYS, d);
    }
    int n = h->n > PDE_FORECAST_MAX_VISITS ? PDE_FORECAST_MAX_VISITS : h->n, first = h->n - n;
    pde_real *r = malloc((size_t)n * M * sizeof *r);
    pde_real *buf = malloc((size_t)n * 6 * sizeof *buf);
    if (r == NULL || buf == NULL) {
        free(r);
        free(buf);
        return fw_fail(err, errlen, FW_ENOMEM, "out of memory");
    }
    pde_real *day = buf, *area = buf + n, *asd = buf + 2 * n, *depth = buf + 3 * n, *vol = buf + 4 * n;
    int used = 0, days = 0;
    frame fr = {{0}, {0}, {0}};
    for (int i = first; i < h->n; i++) {
        frame f;
        const fw_visit *v = &h->visits[i];
        int why = visit_radii(v, r + (size_t)used * M, &f);
        if (why != 0) {
            out->left_out[out->n_left_out].visit = i;
            out->left_out[out->n_left_out++].why = why;
            continue;
        }
        day[used] = (pde_real)h->points[i].day;
        days += used == 0 || day[used] > day[used - 1];
        area[used] = val(v->area_mm2);
        asd[used] = val(v->area_sd);
        depth[used] = val(v->max_depth_mm);
        vol[used] = val(v->volume_mm3);
        fr = f;
        used++;
    }
    out->visits_used = used;
    int rc = 0;
    if (days < FW_FORECAST_MIN_VISITS) {
        rc = fw_fail(err, errlen, FW_ENOFORECAST,
                     "wound '%s': a forecast needs %d visits on different days with a stored margin; "
                     "it has %d",
                     h->wound.wound, FW_FORECAST_MIN_VISITS, days);
    }
    /* the exponential's own area at the date, to compare */
    out->date = date;
    out->day = (double)(date - h->first_day);
    out->horizon_days = (double)(date - last);
    const fw_heal_fit *ef = &h->heal.area_fit;
    out->exp_area_mm2 = ef->ok ? exp(ef->ln_mid - ef->k * (out->day - ef->t_mid)) : NAN;
    pde_forecast_series s = {used, M, day, r, area, asd, depth, vol};
    size_t wb = rc == 0 ? pde_forecast_workspace_size(used, M, NULL) : 0;
    void *work = wb > 0 ? malloc(wb) : NULL;
    if (rc == 0 && work == NULL) {
        rc = fw_fail(err, errlen, FW_ENOMEM, "out of memory");
    }
    if (rc == 0) {
        pde_real ro[M], lo[M], hi[M];
        pde_forecast_out o;
        memset(&o, 0, sizeof o);
        o.r = ro;
        o.r_lo = lo;
        o.r_hi = hi;
        int e = pde_forecast_fit_series(&s, NULL, work, wb, &out->fit);
        if (e == 0) {
            e = pde_forecast_predict(&s, &out->fit, (pde_real)out->day, work, wb, &o);
        }
        if (e != 0) {
            rc = fw_fail(err, errlen, FW_ENOFORECAST, "wound '%s': the margins' model failed (%s)",
                         h->wound.wound, pde_strerror(e));
        } else {
            for (int j = 0; j < M; j++) {
                out->r[j] = ro[j];
                out->r_lo[j] = lo[j];
                out->r_hi[j] = hi[j];
            }
            out->area_mm2 = o.area_mm2;
            out->area_lo = o.area_lo;
            out->area_hi = o.area_hi;
            out->volume_mm3 = o.volume_mm3;
            out->volume_lo = o.volume_lo;
            out->volume_hi = o.volume_hi;
            out->depth_mm = o.depth_mm;
            out->depth_lo = o.depth_lo;
            out->depth_hi = o.depth_hi;
            memcpy(out->centre, fr.c, sizeof fr.c);
            memcpy(out->e1, fr.e1, sizeof fr.e1);
            memcpy(out->e2, fr.e2, sizeof fr.e2);
        }
    }
    free(work);
    free(r);
    free(buf);
    return rc;
}

void fw_forecast_point(const fw_forecast *f, const double *r, int j, double xyz[3])
{
    double th = 2 * M_PI * j / M, c = cos(th), s = sin(th);
    for (int k = 0; k < 3; k++) {
        xyz[k] = f->centre[k] + r[j] * (c * f->e1[k] + s * f->e2[k]);
    }
}

static void num(cJSON *o, const char *k, double v)
{
    if (isfinite(v)) {
        cJSON_AddNumberToObject(o, k, v);
    } else {
        cJSON_AddNullToObject(o, k);
    }
}

static void band(cJSON *o, const char *k, double lo, double hi)
{
    if (isfinite(lo) && isfinite(hi)) {
        double p[2] = {lo, hi};
        cJSON_AddItemToObject(o, k, cJSON_CreateDoubleArray(p, 2));
    } else {
        cJSON_AddNullToObject(o, k);
    }
}

const char *fw_forecast_left_out_reason(int why)
{
    switch (why) {
    case FW_FORECAST_MANUAL: return "manual";
    case FW_FORECAST_NO_RECORD: return "no record";
    default: return "no margin";
    }
}

cJSON *fw_forecast_json(const fw_history *h, const fw_forecast *f)
{
    cJSON *o = cJSON_CreateObject();
    char d[11];
    fw_date_format(f->date, d);
    cJSON_AddStringToObject(o, "date", d);
    cJSON_AddNumberToObject(o, "day", f->day);
    cJSON_AddNumberToObject(o, "horizon_days", f->horizon_days);
    cJSON_AddNumberToObject(o, "visits_used", f->visits_used);
    cJSON *lo = cJSON_AddArrayToObject(o, "visits_left_out");
    for (int i = 0; i < f->n_left_out; i++) {
        cJSON *e = cJSON_CreateObject();
        cJSON_AddStringToObject(e, "taken_at", h->visits[f->left_out[i].visit].taken_at);
        cJSON_AddStringToObject(e, "reason", fw_forecast_left_out_reason(f->left_out[i].why));
        cJSON_AddItemToArray(lo, e);
    }
    num(o, "area_mm2", f->area_mm2);
    band(o, "area_band_mm2", f->area_lo, f->area_hi);
    num(o, "volume_mm3", f->volume_mm3);
    band(o, "volume_band_mm3", f->volume_lo, f->volume_hi);
    num(o, "max_depth_mm", f->depth_mm);
    band(o, "max_depth_band_mm", f->depth_lo, f->depth_hi);
    num(o, "exponential_area_mm2", f->exp_area_mm2);
    cJSON *m = cJSON_AddObjectToObject(o, "model");
    const pde_forecast_fit *p = &f->fit;
    cJSON_AddNumberToObject(m, "contraction_per_day", p->p[0]);
    cJSON_AddNumberToObject(m, "curvature_mm2_per_day", p->p[1]);
    double w[PDE_FORECAST_MAX_PARAMS];
    for (int k = 2; k < p->n_params; k++) {
        w[k - 2] = p->p[k];
    }
    cJSON_AddItemToObject(m, "advance_mm_per_day", cJSON_CreateDoubleArray(w, p->n_params - 2));
    cJSON_AddNumberToObject(m, "one_visit_rms_mm", p->rms_mm);
    cJSON *mg = cJSON_AddObjectToObject(o, "margin");
    cJSON_AddItemToObject(mg, "centre_mm", cJSON_CreateDoubleArray(f->centre, 3));
    cJSON_AddItemToObject(mg, "e1", cJSON_CreateDoubleArray(f->e1, 3));
    cJSON_AddItemToObject(mg, "e2", cJSON_CreateDoubleArray(f->e2, 3));
    cJSON_AddItemToObject(mg, "radius_mm", cJSON_CreateDoubleArray(f->r, M));
    cJSON_AddItemToObject(mg, "radius_lo_mm", cJSON_CreateDoubleArray(f->r_lo, M));
    cJSON_AddItemToObject(mg, "radius_hi_mm", cJSON_CreateDoubleArray(f->r_hi, M));
    return o;
}

int fw_forecast_write_text(const fw_history *h, const fw_forecast *f, FILE *out)
{
    char d[11];
    fw_date_format(f->date, d);
    fprintf(out, "  forecast %s  (%.0f days after the latest visit, from %d visits' margins", d,
            f->horizon_days, f->visits_used);
    for (int i = 0; i < f->n_left_out; i++) {
        fprintf(out, "%s %s (%s)", i == 0 ? "; left out:" : ",",
                h->visits[f->left_out[i].visit].taken_at, fw_forecast_left_out_reason(f->left_out[i].why));
    }
    fputs(")\n", out);
    fprintf(out, "    area         %.2f cm² (95%%: %.2f to %.2f)", f->area_mm2 / 100, f->area_lo / 100,
            f->area_hi / 100);
    if (isfinite(f->exp_area_mm2)) {
        fprintf(out, "; the exponential of the areas alone: %.2f cm²", f->exp_area_mm2 / 100);
    }
    fputc('\n', out);
    if (isfinite(f->volume_mm3)) {
        fprintf(out, "    volume       %.2f mL (95%%: %.2f to %.2f)\n", f->volume_mm3 / 1000,
                f->volume_lo / 1000, f->volume_hi / 1000);
    }
    if (isfinite(f->depth_mm)) {
        fprintf(out, "    max depth    %.2f cm (95%%: %.2f to %.2f)\n", f->depth_mm / 10, f->depth_lo / 10,
                f->depth_hi / 10);
    }
    const pde_forecast_fit *p = &f->fit;
    fprintf(out, "    margin model contraction %.4f /day, advance %.3f mm/day, curvature %.3f mm²/day; "
                 "one visit ahead in the series: %.2f mm RMS\n",
            p->p[0], p->p[2], p->p[1], p->rms_mm);
    return ferror(out) ? -1 : 0;
}
