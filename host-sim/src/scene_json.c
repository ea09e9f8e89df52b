/*
 * Scene files: a JSON object that names a built-in scene to start from and overrides
 * any of its fields. Unknown keys are refused, so that a misspelt parameter cannot
 * silently leave the default in place.
 */
#include "sim/util.h"
#include "sim/scene.h"
#include "hal/text.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define fail sim_fail

/* a key as a message shows it: printable ASCII, others as '?', at most 40 bytes */
static const char *shown(const char *key, char *buf, size_t len)
{
    size_t n = 0;
    for (; key != NULL && key[n] != '\0' && n + 1 < len && n < 40; n++) {
        unsigned char c = (unsigned char)key[n];
        buf[n] = c >= 0x20 && c < 0x7f ? (char)c : '?';
    }
    buf[n] = '\0';
    return buf;
}

/* every key of obj must be in the NULL-terminated list */
static int only_keys(const cJSON *obj, const char *path, const char *const *keys, char *err,
                     size_t errlen)
{
    for (const cJSON *it = obj->child; it != NULL; it = it->next) {
        for (const cJSON *before = obj->child; before != it; before = before->next) {
            if (it->string != NULL && before->string != NULL && strcmp(it->string, before->string) == 0) {
                char k[48];
                return fail(err, errlen, "%s%s%s: given twice", path, *path ? "." : "",
                            shown(it->string, k, sizeof k));
            }
        }
        bool known = false;
        for (int i = 0; keys[i] != NULL; i++) {
            if (it->string != NULL && strcmp(it->string, keys[i]) == 0) {
                known = true;
                break;
            }
        }
        if (!known) {
            char k[48];
            return fail(err, errlen, "%s%s%s: unknown key", path, *path ? "." : "",
                        shown(it->string, k, sizeof k));
        }
    }
    return 0;
}

static int get_num(const cJSON *obj, const char *key, const char *path, double *out, char *err,
                   size_t errlen)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(obj, key);
    if (it == NULL) {
        return 0;
    }
    if (!cJSON_IsNumber(it) || !isfinite(it->valuedouble)) {
        return fail(err, errlen, "%s.%s: must be a finite number", path, key);
    }
    *out = it->valuedouble;
    return 0;
}

/* margin.shape_cos and shape_sin: two arrays of the same length, 2..SIM_MAX_HARMONICS + 1 */
static int get_shape(const cJSON *obj, sim_margin *m, char *err, size_t errlen)
{
    const cJSON *c = cJSON_GetObjectItemCaseSensitive(obj, "shape_cos");
    const cJSON *s = cJSON_GetObjectItemCaseSensitive(obj, "shape_sin");
    if (c == NULL && s == NULL) {
        return 0;
    }
    int n = cJSON_IsArray(c) ? cJSON_GetArraySize(c) : -1;
    if (n < 2 || n > SIM_MAX_HARMONICS + 1 || !cJSON_IsArray(s) || cJSON_GetArraySize(s) != n) {
        return fail(err, errlen, "margin.shape_cos, shape_sin: two arrays of 2 to %d numbers",
                    SIM_MAX_HARMONICS + 1);
    }
    for (int k = 0; k < n; k++) {
        const cJSON *a = cJSON_GetArrayItem(c, k), *b = cJSON_GetArrayItem(s, k);
        if (!cJSON_IsNumber(a) || !cJSON_IsNumber(b) || !isfinite(a->valuedouble) ||
            !isfinite(b->valuedouble)) {
            return fail(err, errlen, "margin.shape_cos, shape_sin: item %d must be a finite number", k);
        }
        m->shape_cos[k] = a->valuedouble;
        m->shape_sin[k] = b->valuedouble;
    }
    m->shape_n = n - 1;
    return 0;
}

static int get_int(const cJSON *obj, const char *key, const char *path, int *out, char *err,
                   size_t errlen)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(obj, key);
    if (it == NULL) {
        return 0;
    }
    double v = it->valuedouble;
    if (!cJSON_IsNumber(it) || !isfinite(v) || v != floor(v) || fabs(v) > 1e9) {
        return fail(err, errlen, "%s.%s: must be an integer", path, key);
    }
    *out = (int)v;
    return 0;
}

static int get_kind(const cJSON *obj, const char *path, int (*parse)(const char *), int *out,
                    const char *choices, char *err, size_t errlen)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(obj, "kind");
    if (it == NULL) {
        return 0;
    }
    int k = cJSON_IsString(it) ? parse(it->valuestring) : -1;
    if (k < 0) {
        return fail(err, errlen, "%s.kind: must be one of %s", path, choices);
    }
    *out = k;
    return 0;
}

static const cJSON *get_obj(const cJSON *root, const char *key, char *err, size_t errlen, int *rc)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(root, key);
    *rc = 0;
    if (it != NULL && !cJSON_IsObject(it)) {
        *rc = fail(err, errlen, "%s: must be an object", key);
        return NULL;
    }
    return it;
}

static int get_array(const cJSON *obj, const char *key, const char *path, double *out, int n,
                     char *err, size_t errlen)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(obj, key);
    if (it == NULL) {
        return 0;
    }
    if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) != n) {
        return fail(err, errlen, "%s.%s: must be an array of %d numbers", path, key, n);
    }
    for (int i = 0; i < n; i++) {
        const cJSON *e = cJSON_GetArrayItem(it, i);
        if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble)) {
            return fail(err, errlen, "%s.%s: must be an array of %d finite numbers", path, key, n);
        }
        out[i] = e->valuedouble;
    }
    return 0;
}

static int lens_from_json(const cJSON *o, const char *path, pde_lens *L, bool projector, char *err,
                          size_t errlen)
{
    static const char *const cam_keys[] = {"fx", "fy", "cx", "cy", "dist", "width", "height", NULL};
    int e = only_keys(o, path, cam_keys, err, errlen);
    if (e) {
        return e;
    }
    double v[5];
    (void)projector;
    if ((e = get_num(o, "fx", path, &L->fx, err, errlen)) || (e = get_num(o, "fy", path, &L->fy, err, errlen)) ||
        (e = get_num(o, "cx", path, &L->cx, err, errlen)) || (e = get_num(o, "cy", path, &L->cy, err, errlen)) ||
        (e = get_int(o, "width", path, &L->width, err, errlen)) ||
        (e = get_int(o, "height", path, &L->height, err, errlen))) {
        return e;
    }
    if (cJSON_GetObjectItemCaseSensitive(o, "dist") != NULL) {
        if ((e = get_array(o, "dist", path, v, 5, err, errlen))) {
            return e;
        }
        for (int i = 0; i < 5; i++) {
            L->dist[i] = v[i];
        }
    }
    return 0;
}

int sim_scene_from_json(sim_scene *sc, const char *text, char *err, size_t errlen)
{
    cJSON *root = NULL;
    if (text == NULL || hal_json_parse(text, strlen(text), "scene", &root, err, errlen) != 0) {
        return -1;
    }
    int e = 0, rc = 0;
    const cJSON *o;
    static const char *const top[] = {"builtin", "name", "seed", "surface", "margin", "profile",
                                      "pose", "sensor", "calibration", NULL};
    if (!cJSON_IsObject(root)) {
        e = fail(err, errlen, "scene: must be a JSON object");
        goto out;
    }
    /* a capture's woundsim.json: its scene */
    const cJSON *fmt = cJSON_GetObjectItemCaseSensitive(root, "format");
    if (cJSON_IsString(fmt) && strcmp(fmt->valuestring, "woundsim-truth") == 0) {
        const cJSON *inner = cJSON_GetObjectItemCaseSensitive(root, "scene");
        char *text2 = cJSON_IsObject(inner) ? cJSON_PrintUnformatted(inner) : NULL;
        e = text2 != NULL ? sim_scene_from_json(sc, text2, err, errlen)
                          : fail(err, errlen, "scene: woundsim.json without a scene object");
        free(text2);
        goto out;
    }
    if ((e = only_keys(root, "", top, err, errlen))) {
        goto out;
    }
    const cJSON *b = cJSON_GetObjectItemCaseSensitive(root, "builtin");
    if (b != NULL) {
        if (!cJSON_IsString(b) || sim_scene_builtin(b->valuestring, sc) != 0) {
            e = fail(err, errlen, "builtin: not a built-in scene (see woundsim scenes)");
            goto out;
        }
    }
    const cJSON *nm = cJSON_GetObjectItemCaseSensitive(root, "name");
    if (nm != NULL) {
        if (!cJSON_IsString(nm) || strlen(nm->valuestring) >= SIM_NAME_MAX) {
            e = fail(err, errlen, "name: must be a string of fewer than %d bytes", SIM_NAME_MAX);
            goto out;
        }
        snprintf(sc->name, sizeof sc->name, "%s", nm->valuestring);
    }
    const cJSON *sd = cJSON_GetObjectItemCaseSensitive(root, "seed");
    if (sd != NULL) {
        double v = sd->valuedouble;
        if (!cJSON_IsNumber(sd) || !(v >= 0) || v != floor(v) || v > 9007199254740992.0) {
            e = fail(err, errlen, "seed: must be an integer 0 to 2^53");
            goto out;
        }
        sc->seed = (uint64_t)v;
    }
    if ((o = get_obj(root, "surface", err, errlen, &rc)) != NULL) {
        static const char *const k[] = {"kind", "radius_mm", "across_mm", "along_mm", NULL};
        int kind = sc->surface.kind;
        if ((e = only_keys(o, "surface", k, err, errlen)) ||
            (e = get_kind(o, "surface", sim_surface_parse, &kind, "plane, cylinder, heel", err, errlen)) ||
            (e = get_num(o, "radius_mm", "surface", &sc->surface.radius_mm, err, errlen)) ||
            (e = get_num(o, "across_mm", "surface", &sc->surface.across_mm, err, errlen)) ||
            (e = get_num(o, "along_mm", "surface", &sc->surface.along_mm, err, errlen))) {
            goto out;
        }
        sc->surface.kind = (sim_surface_kind)kind;
    } else if ((e = rc)) {
        goto out;
    }
    if ((o = get_obj(root, "margin", err, errlen, &rc)) != NULL) {
        static const char *const k[] = {"kind", "a_mm", "b_mm", "angle_deg", "harmonics", "irregularity",
                                        "shape_cos", "shape_sin", NULL};
        int kind = sc->margin.kind;
        if ((e = only_keys(o, "margin", k, err, errlen)) ||
            (e = get_kind(o, "margin", sim_margin_parse, &kind, "none, ellipse, irregular", err, errlen)) ||
            (e = get_num(o, "a_mm", "margin", &sc->margin.a_mm, err, errlen)) ||
            (e = get_num(o, "b_mm", "margin", &sc->margin.b_mm, err, errlen)) ||
            (e = get_num(o, "angle_deg", "margin", &sc->margin.angle_deg, err, errlen)) ||
            (e = get_int(o, "harmonics", "margin", &sc->margin.harmonics, err, errlen)) ||
            (e = get_num(o, "irregularity", "margin", &sc->margin.irregularity, err, errlen))) {
            goto out;
        }
        sc->margin.kind = (sim_margin_kind)kind;
        if ((e = get_shape(o, &sc->margin, err, errlen))) {
            goto out;
        }
    } else if ((e = rc)) {
        goto out;
    }
    if ((o = get_obj(root, "profile", err, errlen, &rc)) != NULL) {
        static const char *const k[] = {"kind", "depth_mm", "floor", "slope", "slope_angle_deg",
                                        "granulation_mm", "granulation_cell_mm", NULL};
        int kind = sc->profile.kind;
        sim_profile *p = &sc->profile;
        if ((e = only_keys(o, "profile", k, err, errlen)) ||
            (e = get_kind(o, "profile", sim_profile_parse, &kind, "bowl, crater, slope", err, errlen)) ||
            (e = get_num(o, "depth_mm", "profile", &p->depth_mm, err, errlen)) ||
            (e = get_num(o, "floor", "profile", &p->floor, err, errlen)) ||
            (e = get_num(o, "slope", "profile", &p->slope, err, errlen)) ||
            (e = get_num(o, "slope_angle_deg", "profile", &p->slope_angle_deg, err, errlen)) ||
            (e = get_num(o, "granulation_mm", "profile", &p->granulation_mm, err, errlen)) ||
            (e = get_num(o, "granulation_cell_mm", "profile", &p->granulation_cell_mm, err, errlen))) {
            goto out;
        }
        p->kind = (sim_profile_kind)kind;
    } else if ((e = rc)) {
        goto out;
    }
    if ((o = get_obj(root, "pose", err, errlen, &rc)) != NULL) {
        static const char *const k[] = {"distance_mm", "offset_mm", "tilt_x_deg", "tilt_y_deg", "roll_deg", NULL};
        sim_pose *p = &sc->pose;
        if ((e = only_keys(o, "pose", k, err, errlen)) ||
            (e = get_num(o, "distance_mm", "pose", &p->distance_mm, err, errlen)) ||
            (e = get_array(o, "offset_mm", "pose", p->offset_mm, 2, err, errlen)) ||
            (e = get_num(o, "tilt_x_deg", "pose", &p->tilt_x_deg, err, errlen)) ||
            (e = get_num(o, "tilt_y_deg", "pose", &p->tilt_y_deg, err, errlen)) ||
            (e = get_num(o, "roll_deg", "pose", &p->roll_deg, err, errlen))) {
            goto out;
        }
    } else if ((e = rc)) {
        goto out;
    }
    if ((o = get_obj(root, "sensor", err, errlen, &rc)) != NULL) {
        static const char *const k[] = {"bit_depth", "black_level", NULL};
        if ((e = only_keys(o, "sensor", k, err, errlen)) ||
            (e = get_int(o, "bit_depth", "sensor", &sc->sensor.bit_depth, err, errlen)) ||
            (e = get_int(o, "black_level", "sensor", &sc->sensor.black_level, err, errlen))) {
            goto out;
        }
    } else if ((e = rc)) {
        goto out;
    }
    if ((o = get_obj(root, "calibration", err, errlen, &rc)) != NULL) {
        static const char *const k[] = {"camera", "projector", "projector_from_camera", NULL};
        if ((e = only_keys(o, "calibration", k, err, errlen))) {
            goto out;
        }
        const cJSON *c = cJSON_GetObjectItemCaseSensitive(o, "camera");
        if (c != NULL && (e = cJSON_IsObject(c) ? lens_from_json(c, "calibration.camera", &sc->rig.camera, false, err, errlen)
                                                 : fail(err, errlen, "calibration.camera: must be an object"))) {
            goto out;
        }
        c = cJSON_GetObjectItemCaseSensitive(o, "projector");
        if (c != NULL && (e = cJSON_IsObject(c) ? lens_from_json(c, "calibration.projector", &sc->rig.projector, true, err, errlen)
                                                 : fail(err, errlen, "calibration.projector: must be an object"))) {
            goto out;
        }
        c = cJSON_GetObjectItemCaseSensitive(o, "projector_from_camera");
        if (c != NULL) {
            static const char *const kk[] = {"R", "t", NULL};
            double R[9], t[3];
            if (!cJSON_IsObject(c)) {
                e = fail(err, errlen, "calibration.projector_from_camera: must be an object");
                goto out;
            }
            const char *p = "calibration.projector_from_camera";
            if ((e = only_keys(c, p, kk, err, errlen))) {
                goto out;
            }
            if (cJSON_GetObjectItemCaseSensitive(c, "R") != NULL) {
                if ((e = get_array(c, "R", p, R, 9, err, errlen))) {
                    goto out;
                }
                for (int i = 0; i < 9; i++) {
                    sc->rig.R[i] = R[i];
                }
            }
            if (cJSON_GetObjectItemCaseSensitive(c, "t") != NULL) {
                if ((e = get_array(c, "t", p, t, 3, err, errlen))) {
                    goto out;
                }
                for (int i = 0; i < 3; i++) {
                    sc->rig.t[i] = t[i];
                }
            }
        }
    } else if ((e = rc)) {
        goto out;
    }
out:
    cJSON_Delete(root);
    return e;
}

int sim_scene_load(const char *path, sim_scene *sc, char *err, size_t errlen)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return fail(err, errlen, "%s: cannot open", path);
    }
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap + 1);
    if (buf == NULL) {
        fclose(f);
        return fail(err, errlen, "%s: out of memory", path);
    }
    size_t got;
    while ((got = fread(buf + n, 1, cap - n, f)) > 0) {
        n += got;
        if (n == cap) {
            if (cap >= (1u << 24)) {
                free(buf);
                fclose(f);
                return fail(err, errlen, "%s: larger than 16 MiB", path);
            }
            cap *= 2;
            char *nb = realloc(buf, cap + 1);
            if (nb == NULL) {
                free(buf);
                fclose(f);
                return fail(err, errlen, "%s: out of memory", path);
            }
            buf = nb;
        }
    }
    bool bad = ferror(f) != 0;
    fclose(f);
    if (bad) {
        free(buf);
        return fail(err, errlen, "%s: read error", path);
    }
    buf[n] = '\0';
    const char *nul = memchr(buf, 0, n);
    if (nul != NULL) {
        size_t line = 1;
        for (const char *p = buf; p < nul; p++) {
            line += *p == '\n';
        }
        free(buf);
        return fail(err, errlen, "%s: line %zu: a NUL byte (not JSON text)", path, line);
    }
    char inner[256];
    int e = sim_scene_from_json(sc, buf, inner, sizeof inner);
    free(buf);
    if (e) {
        return fail(err, errlen, "%s: %s", path, inner);
    }
    return 0;
}

static cJSON *lens_json(const pde_lens *L, bool size)
{
    cJSON *o = cJSON_CreateObject();
    if (size) {
        cJSON_AddNumberToObject(o, "width", L->width);
        cJSON_AddNumberToObject(o, "height", L->height);
    }
    cJSON_AddNumberToObject(o, "fx", L->fx);
    cJSON_AddNumberToObject(o, "fy", L->fy);
    cJSON_AddNumberToObject(o, "cx", L->cx);
    cJSON_AddNumberToObject(o, "cy", L->cy);
    double d[5];
    for (int i = 0; i < 5; i++) {
        d[i] = L->dist[i];
    }
    cJSON_AddItemToObject(o, "dist", cJSON_CreateDoubleArray(d, 5));
    return o;
}

char *sim_scene_to_json(const sim_scene *sc)
{
    cJSON *r = cJSON_CreateObject();
    cJSON_AddStringToObject(r, "name", sc->name);
    cJSON_AddNumberToObject(r, "seed", (double)sc->seed);
    cJSON *o = cJSON_AddObjectToObject(r, "surface");
    cJSON_AddStringToObject(o, "kind", sim_surface_name(sc->surface.kind));
    cJSON_AddNumberToObject(o, "radius_mm", sc->surface.radius_mm);
    cJSON_AddNumberToObject(o, "across_mm", sc->surface.across_mm);
    cJSON_AddNumberToObject(o, "along_mm", sc->surface.along_mm);
    o = cJSON_AddObjectToObject(r, "margin");
    cJSON_AddStringToObject(o, "kind", sim_margin_name(sc->margin.kind));
    cJSON_AddNumberToObject(o, "a_mm", sc->margin.a_mm);
    cJSON_AddNumberToObject(o, "b_mm", sc->margin.b_mm);
    cJSON_AddNumberToObject(o, "angle_deg", sc->margin.angle_deg);
    cJSON_AddNumberToObject(o, "harmonics", sc->margin.harmonics);
    cJSON_AddNumberToObject(o, "irregularity", sc->margin.irregularity);
    if (sc->margin.shape_n > 0) {
        cJSON_AddItemToObject(o, "shape_cos", cJSON_CreateDoubleArray(sc->margin.shape_cos, sc->margin.shape_n + 1));
        cJSON_AddItemToObject(o, "shape_sin", cJSON_CreateDoubleArray(sc->margin.shape_sin, sc->margin.shape_n + 1));
    }
    o = cJSON_AddObjectToObject(r, "profile");
    cJSON_AddStringToObject(o, "kind", sim_profile_name(sc->profile.kind));
    cJSON_AddNumberToObject(o, "depth_mm", sc->profile.depth_mm);
    cJSON_AddNumberToObject(o, "floor", sc->profile.floor);
    cJSON_AddNumberToObject(o, "slope", sc->profile.slope);
    cJSON_AddNumberToObject(o, "slope_angle_deg", sc->profile.slope_angle_deg);
    cJSON_AddNumberToObject(o, "granulation_mm", sc->profile.granulation_mm);
    cJSON_AddNumberToObject(o, "granulation_cell_mm", sc->profile.granulation_cell_mm);
    o = cJSON_AddObjectToObject(r, "pose");
    cJSON_AddNumberToObject(o, "distance_mm", sc->pose.distance_mm);
    cJSON_AddItemToObject(o, "offset_mm", cJSON_CreateDoubleArray(sc->pose.offset_mm, 2));
    cJSON_AddNumberToObject(o, "tilt_x_deg", sc->pose.tilt_x_deg);
    cJSON_AddNumberToObject(o, "tilt_y_deg", sc->pose.tilt_y_deg);
    cJSON_AddNumberToObject(o, "roll_deg", sc->pose.roll_deg);
    o = cJSON_AddObjectToObject(r, "sensor");
    cJSON_AddNumberToObject(o, "bit_depth", sc->sensor.bit_depth);
    cJSON_AddNumberToObject(o, "black_level", sc->sensor.black_level);
    o = cJSON_AddObjectToObject(r, "calibration");
    cJSON_AddItemToObject(o, "camera", lens_json(&sc->rig.camera, true));
    cJSON_AddItemToObject(o, "projector", lens_json(&sc->rig.projector, true));
    cJSON *pc = cJSON_AddObjectToObject(o, "projector_from_camera");
    double R[9], t[3];
    for (int i = 0; i < 9; i++) {
        R[i] = sc->rig.R[i];
    }
    for (int i = 0; i < 3; i++) {
        t[i] = sc->rig.t[i];
    }
    cJSON_AddItemToObject(pc, "R", cJSON_CreateDoubleArray(R, 9));
    cJSON_AddItemToObject(pc, "t", cJSON_CreateDoubleArray(t, 3));
    char *s = cJSON_Print(r);
    cJSON_Delete(r);
    return s;
}
