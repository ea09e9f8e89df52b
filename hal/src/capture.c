/*
 * The capture directory (docs/capture-format.md): the manifest reader with every check
 * of the spec's table, the checks of the files it lists, and the writer. JSON is
 * Debian's cJSON; numbers are written by us so that they read back bit for bit.
 *
 * Reading is three passes: the raw text (size, NUL bytes, UTF-8), the JSON tree into a
 * hal_capture (types, integers, required keys), then hal_capture_validate (ranges)
 * and the files. Every message starts with the file it is about and names the key.
 */
#include "hal/text.h"
#include "hal_priv.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define MANIFEST_MAX_BYTES (16u << 20)
#define SIDE_MAX 16384
#define ROT_TOL 1e-4
#define UNIT_TOL 1e-3

/* the truth's keys and figures: pdecore's key table (the first 10, what a surface
 * defines) */
#define metric_keys pde_metric_keys

static double *metric_slot(hal_truth_metrics *m, int i)
{
    return pde_metric_at(m, i);
}

/* ---- init, free, names --------------------------------------------------------------- */

void hal_capture_init(hal_capture *cap)
{
    memset(cap, 0, sizeof *cap);
    for (int i = 0; i < HAL_CAPTURE_MAX_FRAMES; i++) {
        cap->frames[i].exposure_us = -1.0;
        cap->frames[i].gain = -1.0;
        cap->frames[i].t_us = -1.0;
    }
    pde_metrics_clear(&cap->truth);
}

void hal_capture_free(hal_capture *cap)
{
    if (cap == NULL) {
        return;
    }
    free(cap->outline);
    free(cap->truth_margin);
    cap->outline = NULL;
    cap->truth_margin = NULL;
    cap->outline_n = 0;
    cap->truth_margin_n = 0;
}

const char *hal_pattern_kind_name(pde_pattern_kind kind)
{
    switch (kind) {
    case PDE_PATTERN_WHITE: return "white";
    case PDE_PATTERN_BLACK: return "black";
    case PDE_PATTERN_GRAY: return "gray";
    case PDE_PATTERN_PHASE: return "phase";
    default: return NULL;
    }
}

/* ---- messages -------------------------------------------------------------------------- */

/* "capture.json: KEY: message" where KEY is path.key (or path, or key). */
HAL_PRINTF(5, 6)
static int kfail(char *err, size_t errlen, const char *path, const char *key, const char *fmt, ...)
{
    char msg[320];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    const char *p = path != NULL ? path : "";
    const char *k = key != NULL ? key : "";
    const char *dot = (*p && *k) ? (key[0] == '[' ? "" : ".") : "";
    return hal_fail(err, errlen, HAL_EFORMAT, HAL_CAPTURE_MANIFEST ": %s%s%s: %s", p, dot, k, msg);
}

/* A file name made printable for a one-line message (control bytes become '?'). */
static const char *printable(const char *s, char *buf, size_t len)
{
    size_t i = 0;
    for (; s[i] != '\0' && i + 1 < len; i++) {
        unsigned char c = (unsigned char)s[i];
        buf[i] = (c < 0x20 || c == 0x7f) ? '?' : (char)c;
    }
    buf[i] = '\0';
    return buf;
}

static const char *jtype(const cJSON *v)
{
    if (cJSON_IsNull(v)) return "null";
    if (cJSON_IsBool(v)) return "a boolean";
    if (cJSON_IsNumber(v)) return "a number";
    if (cJSON_IsString(v)) return "a string";
    if (cJSON_IsArray(v)) return "an array";
    if (cJSON_IsObject(v)) return "an object";
    return "an unknown value";
}

/* ---- raw text checks ------------------------------------------------------------------- */

static bool utf8_valid(const char *s)
{
    size_t n = strlen(s);
    const unsigned char *u = (const unsigned char *)s;
    for (size_t i = 0; i < n;) {
        size_t l = hal_utf8_seq(u + i, n - i);
        if (l == 0) return false;
        i += l;
    }
    return true;
}

/* ---- typed access to the tree ---------------------------------------------------------- */

/* The member `key` of obj (NULL when absent); HAL_EFORMAT when it is given twice. */
static int member(const cJSON *obj, const char *path, const char *key, const cJSON **out,
                  char *err, size_t errlen)
{
    const cJSON *found = NULL;
    for (const cJSON *c = obj->child; c != NULL; c = c->next) {
        if (c->string != NULL && strcmp(c->string, key) == 0) {
            if (found != NULL) {
                return kfail(err, errlen, path, key, "given twice");
            }
            found = c;
        }
    }
    *out = found;
    return 0;
}

/* Looks up key; *out NULL when absent or null and not required. */
static int lookup(const cJSON *obj, const char *path, const char *key, bool required,
                  const cJSON **out, char *err, size_t errlen)
{
    const cJSON *v = NULL;
    int e = member(obj, path, key, &v, err, errlen);
    if (e) return e;
    if (v == NULL && required) {
        return kfail(err, errlen, path, key, "missing (required)");
    }
    if (v != NULL && cJSON_IsNull(v) && !required) {
        v = NULL;
    }
    *out = v;
    return 0;
}

static int get_object(const cJSON *obj, const char *path, const char *key, bool required,
                      const cJSON **out, char *err, size_t errlen)
{
    int e = lookup(obj, path, key, required, out, err, errlen);
    if (e) return e;
    if (*out != NULL && !cJSON_IsObject(*out)) {
        return kfail(err, errlen, path, key, "must be an object, got %s", jtype(*out));
    }
    return 0;
}

static int as_number(const cJSON *v, const char *path, const char *key, double *out,
                     char *err, size_t errlen)
{
    if (!cJSON_IsNumber(v)) {
        return kfail(err, errlen, path, key, "must be a number, got %s", jtype(v));
    }
    if (!hal_json_finite(v)) {
        return kfail(err, errlen, path, key, "must be a finite number (%g)", v->valuedouble);
    }
    *out = v->valuedouble;
    return 0;
}

/* JSON has one number type: an integer is a number with an integral value. */
static int as_int(const cJSON *v, const char *path, const char *key, int *out, char *err,
                  size_t errlen)
{
    double d = 0.0;
    int e = as_number(v, path, key, &d, err, errlen);
    if (e) return e;
    if (!(d == floor(d))) {
        return kfail(err, errlen, path, key, "must be an integer, got %.9g", d);
    }
    if (!(fabs(d) <= (double)INT_MAX)) {
        return kfail(err, errlen, path, key, "%.9g is outside the range of an integer", d);
    }
    *out = (int)d;
    return 0;
}

static int get_number(const cJSON *obj, const char *path, const char *key, bool required,
                      double *out, bool *present, char *err, size_t errlen)
{
    const cJSON *v;
    int e = lookup(obj, path, key, required, &v, err, errlen);
    if (e) return e;
    if (present != NULL) *present = v != NULL;
    return v == NULL ? 0 : as_number(v, path, key, out, err, errlen);
}

static int get_real(const cJSON *obj, const char *path, const char *key, bool required,
                    pde_real *out, char *err, size_t errlen)
{
    double d = 0.0;
    int e = get_number(obj, path, key, required, &d, NULL, err, errlen);
    if (e) return e;
    *out = (pde_real)d;
    return 0;
}

static int get_int(const cJSON *obj, const char *path, const char *key, bool required,
                   int *out, char *err, size_t errlen)
{
    const cJSON *v;
    int e = lookup(obj, path, key, required, &v, err, errlen);
    if (e) return e;
    return v == NULL ? 0 : as_int(v, path, key, out, err, errlen);
}

static int get_string(const cJSON *obj, const char *path, const char *key, bool required,
                      char *out, size_t outsz, char *err, size_t errlen)
{
    const cJSON *v;
    int e = lookup(obj, path, key, required, &v, err, errlen);
    if (e) return e;
    if (v == NULL) return 0;
    if (!cJSON_IsString(v) || v->valuestring == NULL) {
        return kfail(err, errlen, path, key, "must be a string, got %s", jtype(v));
    }
    size_t n = strlen(v->valuestring);
    if (n >= outsz) {
        return kfail(err, errlen, path, key, "%zu bytes long; this reader takes at most %zu",
                     n, outsz - 1);
    }
    memcpy(out, v->valuestring, n + 1);
    return 0;
}

/* An array of exactly n numbers into out (doubles). */
static int as_numbers(const cJSON *v, const char *path, const char *key, int n, double *out,
                      char *err, size_t errlen)
{
    if (!cJSON_IsArray(v)) {
        return kfail(err, errlen, path, key, "must be an array of %d numbers, got %s", n, jtype(v));
    }
    int count = cJSON_GetArraySize(v);
    if (count != n) {
        return kfail(err, errlen, path, key, "must be an array of %d numbers, got %d entries",
                     n, count);
    }
    int i = 0;
    for (const cJSON *c = v->child; c != NULL; c = c->next, i++) {
        if (!cJSON_IsNumber(c)) {
            char k[160];
            snprintf(k, sizeof k, "%s[%d]", key, i);
            return kfail(err, errlen, path, k, "must be a number, got %s", jtype(c));
        }
        out[i] = c->valuedouble;
    }
    return 0;
}

static int get_numbers(const cJSON *obj, const char *path, const char *key, bool required,
                       int n, double *out, bool *present, char *err, size_t errlen)
{
    const cJSON *v;
    int e = lookup(obj, path, key, required, &v, err, errlen);
    if (e) return e;
    if (present != NULL) *present = v != NULL;
    return v == NULL ? 0 : as_numbers(v, path, key, n, out, err, errlen);
}

static int get_reals(const cJSON *obj, const char *path, const char *key, bool required,
                     int n, pde_real *out, char *err, size_t errlen)
{
    double d[9] = {0};
    bool present = false;
    int e = get_numbers(obj, path, key, required, n, d, &present, err, errlen);
    if (e) return e;
    if (present) {
        for (int i = 0; i < n; i++) {
            out[i] = (pde_real)d[i];
        }
    }
    return 0;
}

/* A polygon: an array of [x, y] arrays, at most HAL_CAPTURE_MAX_POLYGON; malloc'ed. */
static int get_polygon(const cJSON *obj, const char *path, const char *key, double (**out)[2],
                       int *count, char *err, size_t errlen)
{
    const cJSON *v;
    int e = lookup(obj, path, key, false, &v, err, errlen);
    if (e || v == NULL) return e;
    if (!cJSON_IsArray(v)) {
        return kfail(err, errlen, path, key, "must be an array of [x, y] points, got %s", jtype(v));
    }
    int n = cJSON_GetArraySize(v);
    if (n < 3) {
        return kfail(err, errlen, path, key, "%d vertices; a polygon needs at least 3", n);
    }
    if (n > HAL_CAPTURE_MAX_POLYGON) {
        return kfail(err, errlen, path, key, "%d vertices; this reader takes at most %d", n,
                     HAL_CAPTURE_MAX_POLYGON);
    }
    double(*pts)[2] = calloc((size_t)n, sizeof *pts);
    if (pts == NULL) {
        return hal_fail(err, errlen, HAL_ENOMEM, HAL_CAPTURE_MANIFEST ": out of memory");
    }
    int i = 0;
    for (const cJSON *c = v->child; c != NULL; c = c->next, i++) {
        char k[160];
        snprintf(k, sizeof k, "%s[%d]", key, i);
        e = as_numbers(c, path, k, 2, pts[i], err, errlen);
        if (e) {
            free(pts);
            return e;
        }
    }
    *out = pts;
    *count = n;
    return 0;
}

/* ---- the tree into a hal_capture ---------------------------------------------------------- */

static int parse_lens(const cJSON *calib, const char *key, bool projector, pde_lens *lens,
                      char *err, size_t errlen)
{
    const cJSON *o;
    char path[64];
    snprintf(path, sizeof path, "calibration.%s", key);
    int e = get_object(calib, "calibration", key, true, &o, err, errlen);
    if (e) return e;
    if (projector) {
        if ((e = get_int(o, path, "width", true, &lens->width, err, errlen)) ||
            (e = get_int(o, path, "height", true, &lens->height, err, errlen))) {
            return e;
        }
    }
    if ((e = get_real(o, path, "fx", true, &lens->fx, err, errlen)) ||
        (e = get_real(o, path, "fy", true, &lens->fy, err, errlen)) ||
        (e = get_real(o, path, "cx", true, &lens->cx, err, errlen)) ||
        (e = get_real(o, path, "cy", true, &lens->cy, err, errlen)) ||
        (e = get_reals(o, path, "dist", false, 5, lens->dist, err, errlen))) {
        return e;
    }
    return 0;
}

static int parse_axis(const cJSON *p, const char *path, pde_axis *axis, char *err, size_t errlen)
{
    const cJSON *v;
    int e = lookup(p, path, "axis", true, &v, err, errlen);
    if (e) return e;
    if (!cJSON_IsString(v) || v->valuestring == NULL) {
        return kfail(err, errlen, path, "axis", "must be \"x\" or \"y\", got %s", jtype(v));
    }
    if (strcmp(v->valuestring, "x") == 0) {
        *axis = PDE_AXIS_X;
    } else if (strcmp(v->valuestring, "y") == 0) {
        *axis = PDE_AXIS_Y;
    } else {
        char buf[40];
        return kfail(err, errlen, path, "axis", "\"%s\" is not \"x\" or \"y\"",
                     printable(v->valuestring, buf, sizeof buf));
    }
    return 0;
}

static int parse_pattern(const cJSON *fr, const char *fpath, pde_pattern *pat, char *err,
                         size_t errlen)
{
    const cJSON *p, *kind;
    char path[64];
    snprintf(path, sizeof path, "%s.pattern", fpath);
    int e = get_object(fr, fpath, "pattern", true, &p, err, errlen);
    if (e) return e;
    if ((e = lookup(p, path, "kind", true, &kind, err, errlen))) return e;
    if (!cJSON_IsString(kind) || kind->valuestring == NULL) {
        return kfail(err, errlen, path, "kind", "must be a string, got %s", jtype(kind));
    }
    memset(pat, 0, sizeof *pat);
    const char *k = kind->valuestring;
    if (strcmp(k, "white") == 0) {
        pat->kind = PDE_PATTERN_WHITE;
    } else if (strcmp(k, "black") == 0) {
        pat->kind = PDE_PATTERN_BLACK;
    } else if (strcmp(k, "gray") == 0) {
        pat->kind = PDE_PATTERN_GRAY;
        const cJSON *inv;
        if ((e = parse_axis(p, path, &pat->axis, err, errlen)) ||
            (e = get_int(p, path, "bit", true, &pat->bit, err, errlen)) ||
            (e = lookup(p, path, "inverted", false, &inv, err, errlen))) {
            return e;
        }
        if (inv != NULL && !cJSON_IsBool(inv)) {
            return kfail(err, errlen, path, "inverted", "must be true or false, got %s", jtype(inv));
        }
        pat->inverted = inv != NULL && cJSON_IsTrue(inv);
    } else if (strcmp(k, "phase") == 0) {
        pat->kind = PDE_PATTERN_PHASE;
        if ((e = parse_axis(p, path, &pat->axis, err, errlen)) ||
            (e = get_real(p, path, "period", true, &pat->period, err, errlen)) ||
            (e = get_int(p, path, "steps", true, &pat->steps, err, errlen)) ||
            (e = get_int(p, path, "step", true, &pat->step, err, errlen))) {
            return e;
        }
    } else {
        char buf[40];
        return kfail(err, errlen, path, "kind",
                     "unknown pattern kind \"%s\" (white, black, gray or phase)",
                     printable(k, buf, sizeof buf));
    }
    return 0;
}

/* exposure_us, gain, t_us: absent is -1; present must be >= 0 (finite is checked later). */
static int get_nonneg(const cJSON *fr, const char *path, const char *key, double *out,
                      char *err, size_t errlen)
{
    bool present = false;
    double d = -1.0;
    int e = get_number(fr, path, key, false, &d, &present, err, errlen);
    if (e) return e;
    if (present && !(d >= 0.0)) {
        return kfail(err, errlen, path, key, "%.9g must be >= 0", d);
    }
    *out = present ? d : -1.0;
    return 0;
}

static int parse_frames(const cJSON *root, hal_capture *cap, char *err, size_t errlen)
{
    const cJSON *frames;
    int e = lookup(root, "", "frames", true, &frames, err, errlen);
    if (e) return e;
    if (!cJSON_IsArray(frames)) {
        return kfail(err, errlen, NULL, "frames", "must be an array, got %s", jtype(frames));
    }
    int n = cJSON_GetArraySize(frames);
    if (n < 1 || n > HAL_CAPTURE_MAX_FRAMES) {
        return kfail(err, errlen, NULL, "frames", "%d entries; needs 1 to %d", n,
                     HAL_CAPTURE_MAX_FRAMES);
    }
    int i = 0;
    for (const cJSON *fr = frames->child; fr != NULL; fr = fr->next, i++) {
        char path[48];
        snprintf(path, sizeof path, "frames[%d]", i);
        if (!cJSON_IsObject(fr)) {
            return kfail(err, errlen, path, NULL, "must be an object, got %s", jtype(fr));
        }
        hal_capture_frame *f = &cap->frames[i];
        if ((e = get_string(fr, path, "file", true, f->file, sizeof f->file, err, errlen)) ||
            (e = parse_pattern(fr, path, &f->pattern, err, errlen)) ||
            (e = get_nonneg(fr, path, "exposure_us", &f->exposure_us, err, errlen)) ||
            (e = get_nonneg(fr, path, "gain", &f->gain, err, errlen)) ||
            (e = get_nonneg(fr, path, "t_us", &f->t_us, err, errlen))) {
            return e;
        }
    }
    cap->nframes = n;
    return 0;
}

static int parse_truth(const cJSON *root, hal_capture *cap, char *err, size_t errlen)
{
    const cJSON *t, *m;
    int e = get_object(root, "", "truth", false, &t, err, errlen);
    if (e || t == NULL) return e;
    if ((e = get_string(t, "truth", "depth_map", false, cap->truth_depth,
                        sizeof cap->truth_depth, err, errlen)) ||
        (e = get_string(t, "truth", "wound_mask", false, cap->truth_mask,
                        sizeof cap->truth_mask, err, errlen)) ||
        (e = get_polygon(t, "truth", "margin_px", &cap->truth_margin, &cap->truth_margin_n,
                         err, errlen)) ||
        (e = get_object(t, "truth", "metrics", false, &m, err, errlen))) {
        return e;
    }
    if (m != NULL) {
        cap->has_truth_metrics = true;
        for (int i = 0; i < PDE_METRIC_GEOMETRIC; i++) {
            double d = NAN;
            e = get_number(m, "truth.metrics", metric_keys[i], false, &d, NULL, err, errlen);
            if (e) return e;
            *metric_slot(&cap->truth, i) = d;
        }
    }
    return 0;
}

/* The sensor and calibration blocks (a capture's, or a calibration file's). */
static int parse_rig_blocks(const cJSON *root, hal_capture *cap, char *err, size_t errlen)
{
    const cJSON *sensor, *calib, *pfc;
    int e;
    if ((e = get_object(root, "", "sensor", true, &sensor, err, errlen)) ||
        (e = get_int(sensor, "sensor", "width", true, &cap->width, err, errlen)) ||
        (e = get_int(sensor, "sensor", "height", true, &cap->height, err, errlen)) ||
        (e = get_int(sensor, "sensor", "bit_depth", true, &cap->bit_depth, err, errlen)) ||
        (e = get_int(sensor, "sensor", "black_level", false, &cap->black_level, err, errlen))) {
        return e;
    }
    if ((e = get_object(root, "", "calibration", true, &calib, err, errlen)) ||
        (e = parse_lens(calib, "camera", false, &cap->rig.camera, err, errlen)) ||
        (e = parse_lens(calib, "projector", true, &cap->rig.projector, err, errlen)) ||
        (e = get_object(calib, "calibration", "projector_from_camera", true, &pfc, err, errlen)) ||
        (e = get_reals(pfc, "calibration.projector_from_camera", "R", true, 9, cap->rig.R, err,
                       errlen)) ||
        (e = get_reals(pfc, "calibration.projector_from_camera", "t", true, 3, cap->rig.t, err,
                       errlen)) ||
        (e = get_string(calib, "calibration", "id", false, cap->calibration_id,
                        sizeof cap->calibration_id, err, errlen)) ||
        (e = get_string(calib, "calibration", "date", false, cap->calibration_date,
                        sizeof cap->calibration_date, err, errlen))) {
        return e;
    }
    cap->rig.camera.width = cap->width;
    cap->rig.camera.height = cap->height;
    return 0;
}

static int parse_root(const cJSON *root, hal_capture *cap, char *err, size_t errlen)
{
    char format[64] = "";
    int version = 0;
    int e;
    if ((e = get_string(root, "", "format", true, format, sizeof format, err, errlen))) return e;
    if (strcmp(format, "woundscan-capture") != 0) {
        char buf[40];
        return kfail(err, errlen, NULL, "format", "\"%s\" is not \"woundscan-capture\"",
                     printable(format, buf, sizeof buf));
    }
    if ((e = get_int(root, "", "version", true, &version, err, errlen))) return e;
    if (version != 1) {
        return kfail(err, errlen, NULL, "version", "%d is not supported (this reader reads version 1)",
                     version);
    }
    const cJSON *dev;
    if ((e = get_string(root, "", "captured_at", false, cap->captured_at,
                        sizeof cap->captured_at, err, errlen)) ||
        (e = get_object(root, "", "device", false, &dev, err, errlen))) {
        return e;
    }
    if (dev != NULL &&
        ((e = get_string(dev, "device", "model", false, cap->device_model,
                         sizeof cap->device_model, err, errlen)) ||
         (e = get_string(dev, "device", "serial", false, cap->device_serial,
                         sizeof cap->device_serial, err, errlen)) ||
         (e = get_string(dev, "device", "firmware", false, cap->device_firmware,
                         sizeof cap->device_firmware, err, errlen)))) {
        return e;
    }
    if ((e = parse_rig_blocks(root, cap, err, errlen))) return e;
    if ((e = parse_frames(root, cap, err, errlen))) return e;

    double v2[2];
    bool present = false;
    if ((e = get_string(root, "", "photo", false, cap->photo, sizeof cap->photo, err, errlen)) ||
        (e = get_numbers(root, "", "body_axis_px", false, 2, v2, &present, err, errlen))) {
        return e;
    }
    if (present) {
        cap->has_body_axis = true;
        cap->body_axis[0] = v2[0];
        cap->body_axis[1] = v2[1];
    }
    if ((e = get_numbers(root, "", "aim_px", false, 2, v2, &present, err, errlen))) return e;
    if (present) {
        cap->has_aim = true;
        cap->aim[0] = v2[0];
        cap->aim[1] = v2[1];
    }
    if ((e = get_polygon(root, "", "outline_px", &cap->outline, &cap->outline_n, err, errlen))) {
        return e;
    }
    return parse_truth(root, cap, err, errlen);
}

/* ---- validation of the struct (shared by reader and writer) -------------------------------- */

static int check_int_range(const char *path, const char *key, int v, int lo, int hi, char *err,
                           size_t errlen)
{
    if (v < lo || v > hi) {
        return kfail(err, errlen, path, key, "%d is outside %d..%d", v, lo, hi);
    }
    return 0;
}

static int check_finite(const char *path, const char *key, double v, char *err, size_t errlen)
{
    if (!isfinite(v)) {
        return kfail(err, errlen, path, key, "%g must be finite", v);
    }
    return 0;
}

static int check_lens(const char *path, const pde_lens *l, char *err, size_t errlen)
{
    const double f[2] = {(double)l->fx, (double)l->fy};
    const double c[2] = {(double)l->cx, (double)l->cy};
    static const char *const fk[2] = {"fx", "fy"}, *const ck[2] = {"cx", "cy"};
    for (int i = 0; i < 2; i++) {
        if (!(isfinite(f[i]) && f[i] > 0.0)) {
            return kfail(err, errlen, path, fk[i], "%.9g must be finite and > 0", f[i]);
        }
        int e = check_finite(path, ck[i], c[i], err, errlen);
        if (e) return e;
    }
    for (int i = 0; i < 5; i++) {
        double d = (double)l->dist[i];
        char k[24];
        snprintf(k, sizeof k, "dist[%d]", i);
        if (!(isfinite(d) && fabs(d) < 10.0)) {
            return kfail(err, errlen, path, k, "%.9g must be finite and of magnitude < 10", d);
        }
    }
    return 0;
}

static int check_rig(const pde_rig *rig, char *err, size_t errlen)
{
    const char *pfc = "calibration.projector_from_camera";
    int e;
    if ((e = check_lens("calibration.camera", &rig->camera, err, errlen)) ||
        (e = check_lens("calibration.projector", &rig->projector, err, errlen)) ||
        (e = check_int_range("calibration.projector", "width", rig->projector.width, 1, SIDE_MAX,
                             err, errlen)) ||
        (e = check_int_range("calibration.projector", "height", rig->projector.height, 1,
                             SIDE_MAX, err, errlen))) {
        return e;
    }
    double R[9];
    for (int i = 0; i < 9; i++) {
        R[i] = (double)rig->R[i];
        char k[24];
        snprintf(k, sizeof k, "R[%d]", i);
        if ((e = check_finite(pfc, k, R[i], err, errlen))) return e;
    }
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            double d = R[i] * R[j] + R[3 + i] * R[3 + j] + R[6 + i] * R[6 + j];
            double want = i == j ? 1.0 : 0.0;
            if (!(fabs(d - want) <= ROT_TOL)) {
                return kfail(err, errlen, pfc, "R",
                             "not a rotation: (R^T R)[%d][%d] = %.9g, needs %g within %g", i, j,
                             d, want, ROT_TOL);
            }
        }
    }
    double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                 R[2] * (R[3] * R[7] - R[4] * R[6]);
    if (!(det > 0.0)) {
        return kfail(err, errlen, pfc, "R", "det R = %.6g, a reflection; needs +1", det);
    }
    bool zero = true;
    for (int i = 0; i < 3; i++) {
        char k[24];
        snprintf(k, sizeof k, "t[%d]", i);
        if ((e = check_finite(pfc, k, (double)rig->t[i], err, errlen))) return e;
        zero = zero && rig->t[i] == 0;
    }
    if (zero) {
        return kfail(err, errlen, pfc, "t", "all zero (camera and projector cannot share a centre)");
    }
    return 0;
}

static int check_pattern(const char *path, const pde_pattern *p, const pde_lens *proj,
                         char *err, size_t errlen)
{
    switch (p->kind) {
    case PDE_PATTERN_WHITE:
    case PDE_PATTERN_BLACK:
        return 0;
    case PDE_PATTERN_GRAY: {
        if (p->axis != PDE_AXIS_X && p->axis != PDE_AXIS_Y) {
            return kfail(err, errlen, path, "axis", "must be x or y");
        }
        if (p->bit < 0 || p->bit >= 16) {
            return kfail(err, errlen, path, "bit", "%d is outside 0..15", p->bit);
        }
        bool x = p->axis == PDE_AXIS_X;
        int n = x ? proj->width : proj->height;
        if ((1L << p->bit) >= (long)n) {
            return kfail(err, errlen, path, "bit", "%d is not below log2 of projector %s %d",
                         p->bit, x ? "width" : "height", n);
        }
        return 0;
    }
    case PDE_PATTERN_PHASE: {
        if (p->axis != PDE_AXIS_X && p->axis != PDE_AXIS_Y) {
            return kfail(err, errlen, path, "axis", "must be x or y");
        }
        double P = (double)p->period;
        if (!(isfinite(P) && P > 0.0)) {
            return kfail(err, errlen, path, "period", "%.9g must be finite and > 0", P);
        }
        int e = check_int_range(path, "steps", p->steps, 3, 64, err, errlen);
        if (e) return e;
        if (p->step < 0 || p->step >= p->steps) {
            return kfail(err, errlen, path, "step", "%d is outside 0..%d (steps - 1)", p->step,
                         p->steps - 1);
        }
        return 0;
    }
    default:
        return kfail(err, errlen, path, "kind", "unknown pattern kind %d", (int)p->kind);
    }
}

/* Lexical path check: not empty, not absolute, no ".." above the directory. */
static int check_path_syntax(const char *key, const char *name, char *err, size_t errlen)
{
    char buf[80];
    if (memchr(name, '\0', HAL_CAPTURE_PATH_MAX) == NULL) {
        return kfail(err, errlen, key, NULL, "not NUL-terminated within %d bytes",
                     HAL_CAPTURE_PATH_MAX);
    }
    if (name[0] == '\0') {
        return kfail(err, errlen, key, NULL, "an empty file name");
    }
    if (!utf8_valid(name)) {
        return kfail(err, errlen, key, NULL, "not valid UTF-8");
    }
    if (name[0] == '/') {
        return kfail(err, errlen, key, NULL, "\"%s\" is an absolute path; files must be inside "
                     "the capture directory", printable(name, buf, sizeof buf));
    }
    int depth = 0;
    for (const char *s = name; *s != '\0';) {
        const char *end = strchr(s, '/');
        size_t len = end != NULL ? (size_t)(end - s) : strlen(s);
        if (len == 2 && s[0] == '.' && s[1] == '.') {
            if (--depth < 0) {
                return kfail(err, errlen, key, NULL, "\"%s\" leaves the capture directory (\"..\")",
                             printable(name, buf, sizeof buf));
            }
        } else if (len > 0 && !(len == 1 && s[0] == '.')) {
            depth++;
        }
        s += len;
        if (*s == '/') s++;
    }
    return 0;
}

static int check_string(const char *key, const char *s, size_t size, char *err, size_t errlen)
{
    if (memchr(s, '\0', size) == NULL) {
        return kfail(err, errlen, key, NULL, "not NUL-terminated within %zu bytes", size);
    }
    if (!utf8_valid(s)) {
        return kfail(err, errlen, key, NULL, "not valid UTF-8");
    }
    return 0;
}

static int check_point(const char *key, const double p[2], char *err, size_t errlen)
{
    for (int i = 0; i < 2; i++) {
        if (!isfinite(p[i])) {
            char k[24];
            snprintf(k, sizeof k, "[%d]", i);
            return kfail(err, errlen, key, k, "%g must be finite", p[i]);
        }
    }
    return 0;
}

static int check_polygon(const char *key, int n, const double (*pts)[2], char *err, size_t errlen)
{
    if (n == 0) return 0;
    if (n < 0 || n > HAL_CAPTURE_MAX_POLYGON || pts == NULL) {
        return kfail(err, errlen, key, NULL, "%d vertices (or no array)", n);
    }
    if (n < 3) {
        return kfail(err, errlen, key, NULL, "%d vertices; a polygon needs at least 3", n);
    }
    for (int i = 0; i < n; i++) {
        char k[96];
        snprintf(k, sizeof k, "%s[%d]", key, i);
        int e = check_point(k, pts[i], err, errlen);
        if (e) return e;
    }
    if (pts[n - 1][0] == pts[0][0] && pts[n - 1][1] == pts[0][1]) {
        return kfail(err, errlen, key, NULL,
                     "the last vertex repeats the first (the polygon closes by itself)");
    }
    return 0;
}

/* The sensor block and the rig. */
static int validate_sensor_rig(const hal_capture *cap, char *err, size_t errlen)
{
    int e;
    if ((e = check_int_range("sensor", "width", cap->width, 1, SIDE_MAX, err, errlen)) ||
        (e = check_int_range("sensor", "height", cap->height, 1, SIDE_MAX, err, errlen)) ||
        (e = check_int_range("sensor", "bit_depth", cap->bit_depth, 8, 16, err, errlen))) {
        return e;
    }
    long levels = 1L << cap->bit_depth;
    if (cap->black_level < 0 || cap->black_level >= levels) {
        return kfail(err, errlen, "sensor", "black_level", "%d is outside 0..%ld (2^bit_depth - 1)",
                     cap->black_level, levels - 1);
    }
    pde_rig rig = cap->rig;
    rig.camera.width = cap->width;
    rig.camera.height = cap->height;
    if ((e = check_rig(&rig, err, errlen))) return e;
    if (pde_rig_check(&rig)) {
        return kfail(err, errlen, "calibration", NULL, "refused by pde_rig_check");
    }
    return 0;
}

int hal_capture_validate(const hal_capture *cap, char *err, size_t errlen)
{
    if (cap == NULL) {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_capture_validate: NULL capture");
    }
    int e;
    if ((e = validate_sensor_rig(cap, err, errlen))) return e;

    if (cap->nframes < 1 || cap->nframes > HAL_CAPTURE_MAX_FRAMES) {
        return kfail(err, errlen, NULL, "frames", "%d entries; needs 1 to %d", cap->nframes,
                     HAL_CAPTURE_MAX_FRAMES);
    }
    for (int i = 0; i < cap->nframes; i++) {
        const hal_capture_frame *f = &cap->frames[i];
        char path[48], key[64];
        snprintf(path, sizeof path, "frames[%d]", i);
        snprintf(key, sizeof key, "%s.file", path);
        if ((e = check_path_syntax(key, f->file, err, errlen))) return e;
        for (int j = 0; j < i; j++) {
            if (strcmp(cap->frames[j].file, f->file) == 0) {
                char buf[80];
                return kfail(err, errlen, key, NULL, "\"%s\" is listed twice (also frames[%d].file)",
                             printable(f->file, buf, sizeof buf), j);
            }
        }
        const double v[3] = {f->exposure_us, f->gain, f->t_us};
        static const char *const vk[3] = {"exposure_us", "gain", "t_us"};
        for (int k = 0; k < 3; k++) {
            /* negative means absent; NaN and infinities are neither */
            if (!(v[k] < 0.0) && !isfinite(v[k])) {
                return kfail(err, errlen, path, vk[k], "%g must be finite and >= 0", v[k]);
            }
        }
        snprintf(key, sizeof key, "%s.pattern", path);
        if ((e = check_pattern(key, &f->pattern, &cap->rig.projector, err, errlen))) return e;
        if (pde_pattern_check(&f->pattern, cap->rig.projector.width, cap->rig.projector.height)) {
            return kfail(err, errlen, key, NULL, "refused by pde_pattern_check");
        }
    }
    if ((e = check_string("captured_at", cap->captured_at, sizeof cap->captured_at, err, errlen)) ||
        (e = check_string("device.model", cap->device_model, sizeof cap->device_model, err, errlen)) ||
        (e = check_string("device.serial", cap->device_serial, sizeof cap->device_serial, err,
                          errlen)) ||
        (e = check_string("device.firmware", cap->device_firmware, sizeof cap->device_firmware,
                          err, errlen)) ||
        (e = check_string("calibration.id", cap->calibration_id, sizeof cap->calibration_id, err,
                          errlen)) ||
        (e = check_string("calibration.date", cap->calibration_date, sizeof cap->calibration_date,
                          err, errlen))) {
        return e;
    }
    const char *const opt_files[3] = {cap->photo, cap->truth_depth, cap->truth_mask};
    static const char *const opt_keys[3] = {"photo", "truth.depth_map", "truth.wound_mask"};
    for (int i = 0; i < 3; i++) {
        if (memchr(opt_files[i], '\0', HAL_CAPTURE_PATH_MAX) == NULL || opt_files[i][0] != '\0') {
            if ((e = check_path_syntax(opt_keys[i], opt_files[i], err, errlen))) return e;
        }
    }
    if (cap->has_body_axis) {
        if ((e = check_point("body_axis_px", cap->body_axis, err, errlen))) return e;
        double len = hypot(cap->body_axis[0], cap->body_axis[1]);
        if (!(fabs(len - 1.0) <= UNIT_TOL)) {
            return kfail(err, errlen, "body_axis_px", NULL, "length %.6g; must be a unit vector",
                         len);
        }
    }
    if (cap->has_aim && (e = check_point("aim_px", cap->aim, err, errlen))) return e;
    if ((e = check_polygon("outline_px", cap->outline_n, (const double(*)[2])cap->outline, err,
                           errlen)) ||
        (e = check_polygon("truth.margin_px", cap->truth_margin_n,
                           (const double(*)[2])cap->truth_margin, err, errlen))) {
        return e;
    }
    for (int i = 0; i < PDE_METRIC_GEOMETRIC; i++) {
        double m = *metric_slot((hal_truth_metrics *)&cap->truth, i);
        if (!isnan(m) && !isfinite(m)) {
            return kfail(err, errlen, "truth.metrics", metric_keys[i], "%g must be finite", m);
        }
    }
    return 0;
}

/* ---- the files the manifest lists ---------------------------------------------------------- */

/* The real path of the capture directory (malloc'ed), against which listed files are
 * checked. */
static int real_dir(const char *dir, char **rdir, char *err, size_t errlen)
{
    *rdir = realpath(dir, NULL);
    if (*rdir == NULL) {
        int en = errno;
        return hal_fail(err, errlen, HAL_EIO, "%s: cannot open the capture directory: %s", dir,
                        strerror(en));
    }
    return 0;
}

/* dir/name after the lexical check, resolved (*real malloc'ed) and inside rdir, the
 * directory's real path. */
static int resolve_listed(const char *dir, const char *rdir, const char *key, const char *name,
                          char *joined, size_t joinedlen, char **real, char *err, size_t errlen)
{
    char buf[80];
    int e = check_path_syntax(key, name, err, errlen);
    if (e) return e;
    if ((size_t)snprintf(joined, joinedlen, "%s/%s", dir, name) >= joinedlen) {
        return kfail(err, errlen, key, NULL, "the path is too long");
    }
    char *r = realpath(joined, NULL);
    if (r == NULL) {
        int en = errno;
        if (en == ENOENT || en == ENOTDIR) {
            return hal_fail(err, errlen, HAL_EIO, HAL_CAPTURE_MANIFEST ": %s: \"%s\" does not exist",
                            key, printable(name, buf, sizeof buf));
        }
        return hal_fail(err, errlen, HAL_EIO, HAL_CAPTURE_MANIFEST ": %s: \"%s\": %s", key,
                        printable(name, buf, sizeof buf), strerror(en));
    }
    size_t n = strlen(rdir);
    bool inside = strcmp(rdir, "/") == 0 || (strncmp(r, rdir, n) == 0 && r[n] == '/');
    if (!inside) {
        char rb[120];
        e = kfail(err, errlen, key, NULL, "\"%s\" leads outside the capture directory (to %s)",
                  printable(name, buf, sizeof buf), printable(r, rb, sizeof rb));
        free(r);
        return e;
    }
    *real = r;
    return 0;
}

int hal_capture_resolve(const hal_capture *cap, const char *name, char *out, size_t outlen,
                        char *err, size_t errlen)
{
    if (cap == NULL || name == NULL || out == NULL) {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_capture_resolve: NULL argument");
    }
    char joined[4096 + HAL_CAPTURE_PATH_MAX + 2];
    char *real = NULL, *rdir = NULL;
    int e = real_dir(cap->dir, &rdir, err, errlen);
    if (e) return e;
    e = resolve_listed(cap->dir, rdir, name, name, joined, sizeof joined, &real, err, errlen);
    free(rdir);
    if (e) return e;
    size_t n = strlen(real);
    free(real);
    if (strlen(joined) >= outlen || n == 0) {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_capture_resolve: output buffer too small");
    }
    memcpy(out, joined, strlen(joined) + 1);
    return 0;
}

/* What a listed file must be. */
typedef enum file_role { ROLE_FRAME, ROLE_PHOTO, ROLE_DEPTH, ROLE_MASK } file_role;

/* Opens a listed file and checks its header for its role; *fp at the raster. `disp`
 * receives the display name "NAME (KEY)". */
static int open_listed(const hal_capture *cap, const char *rdir, const char *key,
                       const char *name, file_role role, hal_pnm_info *info, FILE **fp,
                       struct stat *st, char *disp, size_t displen, char *err, size_t errlen)
{
    char joined[4096 + HAL_CAPTURE_PATH_MAX + 2];
    char *real = NULL;
    char buf[80];
    int e = resolve_listed(cap->dir, rdir, key, name, joined, sizeof joined, &real, err, errlen);
    if (e) return e;
    snprintf(disp, displen, "%s (%s)", printable(name, buf, sizeof buf), key);
    e = hal_pnm_open(real, disp, info, fp, err, errlen);
    if (e == 0 && st != NULL && fstat(fileno(*fp), st) != 0) {
        e = hal_fail(err, errlen, HAL_EIO, "%s: cannot stat", disp);
        fclose(*fp);
    }
    free(real);
    if (e) return e;
    static const char want_type[4] = {'5', '6', 'f', '5'};
    static const char *const want_name[4] = {"a P5 PGM", "a P6 PPM", "a Pf PFM (one channel)",
                                             "a P5 PGM"};
    const char *got = info->type == '5' ? "P5" : info->type == '6' ? "P6" : "Pf";
    if (info->type != want_type[role]) {
        e = hal_fail(err, errlen, HAL_EFORMAT, "%s: a %s file; must be %s", disp, got,
                     want_name[role]);
    } else if (role != ROLE_PHOTO && (info->width != cap->width || info->height != cap->height)) {
        e = hal_fail(err, errlen, HAL_EFORMAT, "%s: %dx%d, but sensor is %dx%d", disp,
                     info->width, info->height, cap->width, cap->height);
    } else if (role == ROLE_FRAME) {
        int want = cap->bit_depth == 8 ? 255 : (1 << cap->bit_depth) - 1;
        if (info->maxval != want) {
            e = hal_fail(err, errlen, HAL_EFORMAT,
                         "%s: maxval %d does not match sensor.bit_depth %d (needs %d)", disp,
                         info->maxval, cap->bit_depth, want);
        }
    } else if (role == ROLE_MASK && info->maxval != 255) {
        e = hal_fail(err, errlen, HAL_EFORMAT, "%s: maxval %d; a wound mask is 8-bit (255)", disp,
                     info->maxval);
    }
    if (e) fclose(*fp);
    return e;
}

/* open_listed for one file. */
static int open_one(const hal_capture *cap, const char *key, const char *name, file_role role,
                    hal_pnm_info *info, FILE **fp, char *disp, size_t displen, char *err,
                    size_t errlen)
{
    char *rdir = NULL;
    int e = real_dir(cap->dir, &rdir, err, errlen);
    if (e) return e;
    e = open_listed(cap, rdir, key, name, role, info, fp, NULL, disp, displen, err, errlen);
    free(rdir);
    return e;
}

static int check_listed(const hal_capture *cap, const char *rdir, char *err, size_t errlen)
{
    dev_t dev[HAL_CAPTURE_MAX_FRAMES];
    ino_t ino[HAL_CAPTURE_MAX_FRAMES];
    char disp[HAL_CAPTURE_PATH_MAX + 64];
    for (int i = 0; i < cap->nframes; i++) {
        char key[48];
        snprintf(key, sizeof key, "frames[%d].file", i);
        hal_pnm_info info;
        FILE *fp = NULL;
        struct stat st;
        int e = open_listed(cap, rdir, key, cap->frames[i].file, ROLE_FRAME, &info, &fp, &st,
                            disp, sizeof disp, err, errlen);
        if (e) return e;
        fclose(fp);
        dev[i] = st.st_dev;
        ino[i] = st.st_ino;
        for (int j = 0; j < i; j++) {
            if (dev[j] == dev[i] && ino[j] == ino[i]) {
                char buf[80];
                return kfail(err, errlen, key, NULL, "\"%s\" is the same file as frames[%d].file",
                             printable(cap->frames[i].file, buf, sizeof buf), j);
            }
        }
    }
    const char *const names[3] = {cap->photo, cap->truth_depth, cap->truth_mask};
    static const char *const keys[3] = {"photo", "truth.depth_map", "truth.wound_mask"};
    static const file_role roles[3] = {ROLE_PHOTO, ROLE_DEPTH, ROLE_MASK};
    for (int i = 0; i < 3; i++) {
        if (names[i][0] == '\0') continue;
        hal_pnm_info info;
        FILE *fp = NULL;
        int e = open_listed(cap, rdir, keys[i], names[i], roles[i], &info, &fp, NULL, disp,
                            sizeof disp, err, errlen);
        if (e) return e;
        fclose(fp);
    }
    return 0;
}

static int check_files(const hal_capture *cap, char *err, size_t errlen)
{
    char *rdir = NULL;
    int e = real_dir(cap->dir, &rdir, err, errlen);
    if (e) return e;
    e = check_listed(cap, rdir, err, errlen);
    free(rdir);
    return e;
}

/* ---- the reader ----------------------------------------------------------------------------- */

static int read_json_text(const char *path, const char *name, char **text, size_t *len,
                          char *err, size_t errlen);

static int read_manifest_text(const char *dir, char **text, size_t *len, char *err, size_t errlen)
{
    char path[4096 + 32];
    if ((size_t)snprintf(path, sizeof path, "%s/" HAL_CAPTURE_MANIFEST, dir) >= sizeof path) {
        return hal_fail(err, errlen, HAL_EINVAL, "%s: directory name too long", dir);
    }
    if (access(path, F_OK) != 0) {
        int en = errno;
        return hal_fail(err, errlen, HAL_EIO, HAL_CAPTURE_MANIFEST ": cannot open in %s: %s", dir,
                        strerror(en));
    }
    return read_json_text(path, HAL_CAPTURE_MANIFEST, text, len, err, errlen);
}

/* A JSON file's text, at most MANIFEST_MAX_BYTES; messages start with name. */
static int read_json_text(const char *path, const char *name, char **text, size_t *len,
                          char *err, size_t errlen)
{
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) {
        int en = errno;
        return hal_fail(err, errlen, HAL_EIO, "%s: cannot open: %s", name, strerror(en));
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: not a regular file", name);
    }
    if ((uint64_t)st.st_size > MANIFEST_MAX_BYTES) {
        close(fd);
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: %lld bytes; this reader takes at most %u", name, (long long)st.st_size,
                        MANIFEST_MAX_BYTES);
    }
    size_t n = (size_t)st.st_size;
    char *buf = malloc(n + 1);
    if (buf == NULL) {
        close(fd);
        return hal_fail(err, errlen, HAL_ENOMEM, "%s: out of memory", name);
    }
    size_t got = 0;
    while (got < n) {
        ssize_t r = read(fd, buf + got, n - got);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) break;
        got += (size_t)r;
    }
    close(fd);
    if (got != n) {
        free(buf);
        return hal_fail(err, errlen, HAL_EIO, "%s: read error", name);
    }
    buf[n] = '\0';
    *text = buf;
    *len = n;
    return 0;
}

/* hal_json_parse: NUL bytes, invalid UTF-8, \u0000 escapes (which cJSON would silently
 * cut a string at), numbers outside JSON's grammar or not finite, and trailing text are
 * refused */
static int parse_json(const char *text, size_t n, cJSON **root, char *err, size_t errlen)
{
    cJSON *tree = NULL;
    int e = hal_json_parse(text, n, HAL_CAPTURE_MANIFEST, &tree, err, errlen);
    if (e) return e;
    if (!cJSON_IsObject(tree)) {
        cJSON_Delete(tree);
        return hal_fail(err, errlen, HAL_EFORMAT,
                        HAL_CAPTURE_MANIFEST ": the top level must be an object");
    }
    *root = tree;
    return 0;
}

int hal_capture_read(const char *dir, hal_capture *cap, char *err, size_t errlen)
{
    if (dir == NULL || cap == NULL) {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_capture_read: NULL argument");
    }
    hal_capture_init(cap);
    size_t dl = strlen(dir);
    if (dl == 0 || dl >= sizeof cap->dir) {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_capture_read: bad directory name");
    }
    memcpy(cap->dir, dir, dl + 1);
    char *text = NULL;
    size_t n = 0;
    int e = read_manifest_text(dir, &text, &n, err, errlen);
    if (e) return e;
    cJSON *root = NULL;
    e = parse_json(text, n, &root, err, errlen);
    free(text);
    if (e) return e;
    e = parse_root(root, cap, err, errlen);
    cJSON_Delete(root);
    if (e == 0) e = hal_capture_validate(cap, err, errlen);
    if (e == 0) e = check_files(cap, err, errlen);
    if (e) hal_capture_free(cap);
    return e;
}

/* ---- loading pixels ----------------------------------------------------------------------- */

int hal_capture_load_frame(const hal_capture *cap, int k, uint16_t *pixels, char *err, size_t errlen)
{
    if (cap == NULL || pixels == NULL || k < 0 || k >= cap->nframes) {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_capture_load_frame: bad argument (frame %d)", k);
    }
    char key[48], disp[HAL_CAPTURE_PATH_MAX + 64];
    snprintf(key, sizeof key, "frames[%d].file", k);
    hal_pnm_info info;
    FILE *fp = NULL;
    int e = open_one(cap, key, cap->frames[k].file, ROLE_FRAME, &info, &fp, disp, sizeof disp,
                     err, errlen);
    if (e) return e;
    e = hal_pnm_read_gray(fp, &info, disp, pixels, err, errlen);
    fclose(fp);
    return e;
}

int hal_capture_load_truth_depth(const hal_capture *cap, float *depth, char *err, size_t errlen)
{
    if (cap == NULL || depth == NULL || cap->truth_depth[0] == '\0') {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_capture_load_truth_depth: no depth map");
    }
    char disp[HAL_CAPTURE_PATH_MAX + 64];
    hal_pnm_info info;
    FILE *fp = NULL;
    int e = open_one(cap, "truth.depth_map", cap->truth_depth, ROLE_DEPTH, &info, &fp, disp,
                     sizeof disp, err, errlen);
    if (e) return e;
    e = hal_pnm_read_pfm(fp, &info, disp, depth, err, errlen);
    fclose(fp);
    if (e) return e;
    size_t n = (size_t)cap->width * (size_t)cap->height;
    for (size_t i = 0; i < n; i++) {
        if (!isnan(depth[i]) && !(isfinite(depth[i]) && depth[i] > 0.0f)) {
            return hal_fail(err, errlen, HAL_EFORMAT,
                            "%s: depth %g at (%zu, %zu) must be > 0 and finite (or NaN)", disp,
                            (double)depth[i], i % (size_t)cap->width, i / (size_t)cap->width);
        }
    }
    return 0;
}

int hal_capture_load_truth_mask(const hal_capture *cap, uint8_t *mask, char *err, size_t errlen)
{
    if (cap == NULL || mask == NULL || cap->truth_mask[0] == '\0') {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_capture_load_truth_mask: no wound mask");
    }
    char disp[HAL_CAPTURE_PATH_MAX + 64];
    hal_pnm_info info;
    FILE *fp = NULL;
    int e = open_one(cap, "truth.wound_mask", cap->truth_mask, ROLE_MASK, &info, &fp, disp,
                     sizeof disp, err, errlen);
    if (e) return e;
    size_t n = (size_t)cap->width * (size_t)cap->height;
    uint16_t *tmp = malloc(n * sizeof *tmp);
    if (tmp == NULL) {
        fclose(fp);
        return hal_fail(err, errlen, HAL_ENOMEM, "%s: out of memory", disp);
    }
    e = hal_pnm_read_gray(fp, &info, disp, tmp, err, errlen);
    fclose(fp);
    for (size_t i = 0; e == 0 && i < n; i++) {
        if (tmp[i] != 0 && tmp[i] != 255) {
            e = hal_fail(err, errlen, HAL_EFORMAT, "%s: value %u at (%zu, %zu); a mask holds 0 or 255",
                         disp, tmp[i], i % (size_t)cap->width, i / (size_t)cap->width);
        }
        mask[i] = (uint8_t)tmp[i];
    }
    free(tmp);
    return e;
}

/* ---- the writer ----------------------------------------------------------------------------- */

/* Builds JSON; the first allocation failure sticks in *ok. */
typedef struct jw {
    bool ok;
} jw;

/* The shortest %.Ng (N = 15..17) that reads back as exactly v. */
static void format_number(double v, char *buf, size_t len)
{
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(buf, len, "%.*g", prec, v);
        if (strtod(buf, NULL) == v) {
            return;
        }
    }
}

static cJSON *jnum(jw *w, double v)
{
    char buf[40];
    format_number(v, buf, sizeof buf);
    cJSON *item = cJSON_CreateRaw(buf);
    if (item == NULL) w->ok = false;
    return item;
}

static void jadd(jw *w, cJSON *obj, const char *key, cJSON *item)
{
    if (item == NULL || obj == NULL) {
        w->ok = false;
        cJSON_Delete(item);
        return;
    }
    if (!cJSON_AddItemToObject(obj, key, item)) {
        w->ok = false;
        cJSON_Delete(item);
    }
}

static void jappend(jw *w, cJSON *arr, cJSON *item)
{
    if (item == NULL || arr == NULL || !cJSON_AddItemToArray(arr, item)) {
        w->ok = false;
        cJSON_Delete(item);
    }
}

static void jadd_num(jw *w, cJSON *obj, const char *key, double v)
{
    jadd(w, obj, key, jnum(w, v));
}

static void jadd_str(jw *w, cJSON *obj, const char *key, const char *s)
{
    jadd(w, obj, key, cJSON_CreateString(s));
}

static cJSON *jnums(jw *w, const double *v, int n)
{
    cJSON *a = cJSON_CreateArray();
    for (int i = 0; a != NULL && i < n; i++) {
        jappend(w, a, jnum(w, v[i]));
    }
    if (a == NULL) w->ok = false;
    return a;
}

static cJSON *jobj(jw *w, cJSON *parent, const char *key)
{
    cJSON *o = cJSON_CreateObject();
    jadd(w, parent, key, o);
    return w->ok ? o : NULL;
}

static void write_lens(jw *w, cJSON *calib, const char *key, const pde_lens *l, bool projector)
{
    cJSON *o = jobj(w, calib, key);
    if (projector) {
        jadd_num(w, o, "width", l->width);
        jadd_num(w, o, "height", l->height);
    }
    jadd_num(w, o, "fx", (double)l->fx);
    jadd_num(w, o, "fy", (double)l->fy);
    jadd_num(w, o, "cx", (double)l->cx);
    jadd_num(w, o, "cy", (double)l->cy);
    double d[5];
    for (int i = 0; i < 5; i++) d[i] = (double)l->dist[i];
    jadd(w, o, "dist", jnums(w, d, 5));
}

static cJSON *jpolygon(jw *w, int n, const double (*pts)[2])
{
    cJSON *a = cJSON_CreateArray();
    for (int i = 0; a != NULL && i < n; i++) {
        jappend(w, a, jnums(w, pts[i], 2));
    }
    if (a == NULL) w->ok = false;
    return a;
}

static void write_frame(jw *w, cJSON *arr, const hal_capture_frame *f)
{
    cJSON *o = cJSON_CreateObject();
    jappend(w, arr, o);
    if (!w->ok) return;
    jadd_str(w, o, "file", f->file);
    cJSON *p = jobj(w, o, "pattern");
    const pde_pattern *pt = &f->pattern;
    jadd_str(w, p, "kind", hal_pattern_kind_name(pt->kind));
    if (pt->kind == PDE_PATTERN_GRAY || pt->kind == PDE_PATTERN_PHASE) {
        jadd_str(w, p, "axis", pt->axis == PDE_AXIS_Y ? "y" : "x");
    }
    if (pt->kind == PDE_PATTERN_GRAY) {
        jadd_num(w, p, "bit", pt->bit);
        jadd(w, p, "inverted", cJSON_CreateBool(pt->inverted));
    } else if (pt->kind == PDE_PATTERN_PHASE) {
        jadd_num(w, p, "period", (double)pt->period);
        jadd_num(w, p, "steps", pt->steps);
        jadd_num(w, p, "step", pt->step);
    }
    if (f->exposure_us >= 0) jadd_num(w, o, "exposure_us", f->exposure_us);
    if (f->gain >= 0) jadd_num(w, o, "gain", f->gain);
    if (f->t_us >= 0) jadd_num(w, o, "t_us", f->t_us);
}

static cJSON *build_manifest(const hal_capture *cap, jw *w)
{
    cJSON *root = cJSON_CreateObject();
    if (root == NULL) {
        w->ok = false;
        return NULL;
    }
    jadd_str(w, root, "format", "woundscan-capture");
    jadd_num(w, root, "version", 1);
    if (cap->captured_at[0]) jadd_str(w, root, "captured_at", cap->captured_at);
    if (cap->device_model[0] || cap->device_serial[0] || cap->device_firmware[0]) {
        cJSON *d = jobj(w, root, "device");
        if (cap->device_model[0]) jadd_str(w, d, "model", cap->device_model);
        if (cap->device_serial[0]) jadd_str(w, d, "serial", cap->device_serial);
        if (cap->device_firmware[0]) jadd_str(w, d, "firmware", cap->device_firmware);
    }
    cJSON *s = jobj(w, root, "sensor");
    jadd_num(w, s, "width", cap->width);
    jadd_num(w, s, "height", cap->height);
    jadd_num(w, s, "bit_depth", cap->bit_depth);
    jadd_num(w, s, "black_level", cap->black_level);

    cJSON *c = jobj(w, root, "calibration");
    write_lens(w, c, "camera", &cap->rig.camera, false);
    write_lens(w, c, "projector", &cap->rig.projector, true);
    cJSON *pfc = jobj(w, c, "projector_from_camera");
    double R[9], t[3];
    for (int i = 0; i < 9; i++) R[i] = (double)cap->rig.R[i];
    for (int i = 0; i < 3; i++) t[i] = (double)cap->rig.t[i];
    jadd(w, pfc, "R", jnums(w, R, 9));
    jadd(w, pfc, "t", jnums(w, t, 3));
    if (cap->calibration_id[0]) jadd_str(w, c, "id", cap->calibration_id);
    if (cap->calibration_date[0]) jadd_str(w, c, "date", cap->calibration_date);

    cJSON *frames = cJSON_CreateArray();
    jadd(w, root, "frames", frames);
    for (int i = 0; w->ok && i < cap->nframes; i++) {
        write_frame(w, frames, &cap->frames[i]);
    }
    if (cap->photo[0]) jadd_str(w, root, "photo", cap->photo);
    if (cap->has_body_axis) jadd(w, root, "body_axis_px", jnums(w, cap->body_axis, 2));
    if (cap->has_aim) jadd(w, root, "aim_px", jnums(w, cap->aim, 2));
    if (cap->outline_n > 0) {
        jadd(w, root, "outline_px", jpolygon(w, cap->outline_n, (const double(*)[2])cap->outline));
    }
    bool any_metric = false;
    for (int i = 0; i < PDE_METRIC_GEOMETRIC; i++) {
        any_metric = any_metric || !isnan(*metric_slot((hal_truth_metrics *)&cap->truth, i));
    }
    if (cap->truth_depth[0] || cap->truth_mask[0] || cap->truth_margin_n > 0 ||
        cap->has_truth_metrics || any_metric) {
        cJSON *t2 = jobj(w, root, "truth");
        if (cap->truth_depth[0]) jadd_str(w, t2, "depth_map", cap->truth_depth);
        if (cap->truth_mask[0]) jadd_str(w, t2, "wound_mask", cap->truth_mask);
        if (cap->truth_margin_n > 0) {
            jadd(w, t2, "margin_px",
                 jpolygon(w, cap->truth_margin_n, (const double(*)[2])cap->truth_margin));
        }
        if (cap->has_truth_metrics || any_metric) {
            cJSON *m = jobj(w, t2, "metrics");
            for (int i = 0; i < PDE_METRIC_GEOMETRIC; i++) {
                double v = *metric_slot((hal_truth_metrics *)&cap->truth, i);
                if (!isnan(v)) jadd_num(w, m, metric_keys[i], v);
            }
        }
    }
    return root;
}

/* Writes text and a newline to path through tmp (a mkstemp template beside it), renamed
 * over path once it is on disk. Returns 0, or HAL_EIO with strerror's reason in err. */
static int write_atomic(const char *path, char *tmp, const char *text, char *err, size_t errlen)
{
    int fd = mkstemp(tmp);
    if (fd < 0) {
        return hal_fail(err, errlen, HAL_EIO, "%s", strerror(errno));
    }
    size_t n = strlen(text), done = 0;
    bool ok = true;
    while (ok && done < n) {
        ssize_t r = write(fd, text + done, n - done);
        if (r < 0 && errno == EINTR) continue;
        ok = r > 0;
        if (ok) done += (size_t)r;
    }
    ok = ok && write(fd, "\n", 1) == 1;
    ok = ok && fchmod(fd, 0644) == 0 && fsync(fd) == 0;
    ok = close(fd) == 0 && ok;
    if (!ok || rename(tmp, path) != 0) {
        int en = errno;
        unlink(tmp);
        return hal_fail(err, errlen, HAL_EIO, "%s", strerror(en));
    }
    return 0;
}

int hal_capture_write_manifest(const char *dir, const hal_capture *cap, char *err, size_t errlen)
{
    if (dir == NULL || cap == NULL) {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_capture_write_manifest: NULL argument");
    }
    int e = hal_capture_validate(cap, err, errlen);
    if (e) return e;
    jw w = {true};
    cJSON *root = build_manifest(cap, &w);
    char *text = w.ok ? cJSON_Print(root) : NULL;
    cJSON_Delete(root);
    if (text == NULL) {
        return hal_fail(err, errlen, HAL_ENOMEM, HAL_CAPTURE_MANIFEST ": out of memory");
    }
    char path[4096 + 32], tmp[4096 + 32];
    if ((size_t)snprintf(path, sizeof path, "%s/" HAL_CAPTURE_MANIFEST, dir) >= sizeof path ||
        (size_t)snprintf(tmp, sizeof tmp, "%s/.capture.json.XXXXXX", dir) >= sizeof tmp) {
        free(text);
        return hal_fail(err, errlen, HAL_EINVAL, "%s: directory name too long", dir);
    }
    e = write_atomic(path, tmp, text, err, errlen);
    free(text);
    if (e) {
        return hal_fail(err, errlen, HAL_EIO, "%s: cannot write " HAL_CAPTURE_MANIFEST ": %s", dir, err);
    }
    return 0;
}

/* ---- calibration files ------------------------------------------------------------------- */

/* A message of the capture parser, re-addressed to the calibration file. */
static int cal_fail(const char *path, int code, char *err, size_t errlen)
{
    if (err != NULL && errlen > 0 && strncmp(err, HAL_CAPTURE_MANIFEST ": ", 14) == 0) {
        char msg[512];
        snprintf(msg, sizeof msg, "%s: %s", path, err + 14);
        snprintf(err, errlen, "%s", msg);
    }
    return code;
}

int hal_calibration_read(const char *path, hal_capture *cap, double *latency_us, char *err,
                         size_t errlen)
{
    if (path == NULL || cap == NULL) {
        return hal_fail(err, errlen, HAL_EINVAL, "hal_calibration_read: NULL argument");
    }
    hal_capture_init(cap);
    if (latency_us != NULL) {
        *latency_us = NAN;
    }
    char *text = NULL;
    size_t n = 0;
    int e = read_json_text(path, path, &text, &n, err, errlen);
    if (e) return e;
    cJSON *root = NULL;
    e = parse_json(text, n, &root, err, errlen);
    free(text);
    if (e) return cal_fail(path, e, err, errlen);
    e = parse_rig_blocks(root, cap, err, errlen);
    if (e == 0) e = validate_sensor_rig(cap, err, errlen);
    if (e == 0 && cap->calibration_id[0] == '\0') {
        e = kfail(err, errlen, "calibration", "id", "missing: a calibration file names itself (the "
                  "visit records store the id)");
    }
    double lat = NAN;
    if (e == 0) {
        e = get_nonneg(root, "", "projector_latency_us", &lat, err, errlen);
        if (e == 0 && lat >= 0 && latency_us != NULL) {
            *latency_us = lat;
        }
    }
    cJSON_Delete(root);
    return e ? cal_fail(path, e, err, errlen) : 0;
}

int hal_calibration_set_latency(const char *path, double latency_us, char *err, size_t errlen)
{
    hal_capture cap;
    int e = hal_calibration_read(path, &cap, NULL, err, errlen);
    if (e) return e;
    if (!(latency_us >= 0 && latency_us < 1e7)) {
        return hal_fail(err, errlen, HAL_EINVAL, "%s: latency %g us is not in 0..1e7", path, latency_us);
    }
    char *text = NULL;
    size_t n = 0;
    cJSON *root = NULL;
    if ((e = read_json_text(path, path, &text, &n, err, errlen)) ||
        (e = parse_json(text, n, &root, err, errlen))) {
        free(text);
        return cal_fail(path, e, err, errlen);
    }
    free(text);
    char num[40];
    format_number(latency_us, num, sizeof num);
    cJSON *v = cJSON_CreateRaw(num);
    if (v == NULL || (cJSON_HasObjectItem(root, "projector_latency_us")
                          ? !cJSON_ReplaceItemInObject(root, "projector_latency_us", v)
                          : !cJSON_AddItemToObject(root, "projector_latency_us", v))) {
        cJSON_Delete(root);
        return hal_fail(err, errlen, HAL_ENOMEM, "%s: out of memory", path);
    }
    char *out = cJSON_Print(root);
    cJSON_Delete(root);
    char tmp[4096 + 32];
    if (out == NULL || (size_t)snprintf(tmp, sizeof tmp, "%s.XXXXXX", path) >= sizeof tmp) {
        free(out);
        return hal_fail(err, errlen, HAL_ENOMEM, "%s: cannot write", path);
    }
    e = write_atomic(path, tmp, out, err, errlen);
    free(out);
    if (e) {
        char why[256];
        snprintf(why, sizeof why, "%s", err != NULL ? err : "");
        return hal_fail(err, errlen, HAL_EIO, "%s: cannot write: %s", path, why);
    }
    return 0;
}

/* ---- pattern list files ---------------------------------------------------------------- */

#define PATTERNS_MAX_BYTES (1u << 20)

int hal_patterns_read(const char *path, pde_pattern *out, int cap, int *count, char *err,
                      size_t errlen)
{
    *count = 0;
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        int en = errno;
        return hal_fail(err, errlen, HAL_EIO, "%s: cannot open: %s", path, strerror(en));
    }
    char *text = malloc(PATTERNS_MAX_BYTES + 1);
    size_t n = text != NULL ? fread(text, 1, PATTERNS_MAX_BYTES + 1, f) : 0;
    bool rd_err = ferror(f) != 0;
    fclose(f);
    if (text == NULL) {
        return hal_fail(err, errlen, HAL_ENOMEM, "%s: out of memory", path);
    }
    if (rd_err || n > PATTERNS_MAX_BYTES) {
        free(text);
        return hal_fail(err, errlen, rd_err ? HAL_EIO : HAL_EFORMAT, "%s: %s", path,
                        rd_err ? "read error" : "too large");
    }
    text[n] = '\0';
    cJSON *root = strlen(text) == n ? cJSON_Parse(text) : NULL;
    free(text);
    if (root == NULL || !cJSON_IsArray(root)) {
        cJSON_Delete(root);
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: expected a JSON array of pattern objects",
                        path);
    }
    int np = cJSON_GetArraySize(root);
    if (np < 1 || np > cap) {
        cJSON_Delete(root);
        return hal_fail(err, errlen, HAL_EFORMAT, "%s: %d patterns; expected 1 to %d", path, np,
                        cap);
    }
    int i = 0, e = 0;
    for (cJSON *it = root->child; it != NULL; it = it->next, i++) {
        char where[32];
        snprintf(where, sizeof where, "[%d]", i);
        cJSON *w = cJSON_CreateObject();
        if (w == NULL || !cJSON_AddItemReferenceToObject(w, "pattern", it)) {
            cJSON_Delete(w);
            e = hal_fail(err, errlen, HAL_ENOMEM, "%s: out of memory", path);
            break;
        }
        char inner[400];
        e = parse_pattern(w, where, &out[i], inner, sizeof inner);
        cJSON_Delete(w);
        if (e) {
            /* the reason names capture.json's frame path; name this file and entry instead */
            const char *why = strstr(inner, ": ");
            hal_fail(err, errlen, e, "%s: %s", path, why != NULL ? why + 2 : inner);
            break;
        }
    }
    cJSON_Delete(root);
    if (e == 0) {
        *count = np;
    }
    return e;
}
