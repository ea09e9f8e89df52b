/*
 * Writing a simulated capture (see sim/export.h).
 */
#include "sim/export.h"
#include "sim/rng.h"
#include "sim/util.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "hal/capture.h"

static double cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void sim_export_defaults(sim_export_opts *o)
{
    memset(o, 0, sizeof *o);
    o->seed = 1;
    o->frame_period_us = 16667;
    o->exposure_us = 4000;
    o->truth_resolution = SIM_TRUTH_RES_DEFAULT;
    o->margin_vertices = 360;
    o->outline_vertices = 120;
    o->photo = true;
}

static int make_dir(const char *dir, char *err, size_t errlen)
{
    struct stat st;
    if (stat(dir, &st) == 0) {
        return S_ISDIR(st.st_mode) ? 0 : sim_fail(err, errlen, "%s: exists and is not a directory", dir);
    }
    if (mkdir(dir, 0777) != 0) {
        return sim_fail(err, errlen, "%s: cannot create the directory (%s)", dir, strerror(errno));
    }
    return 0;
}

static int path_in(char *out, size_t len, const char *dir, const char *name)
{
    int n = snprintf(out, len, "%s/%s", dir, name);
    return n > 0 && (size_t)n < len ? 0 : -1;
}

static cJSON *optics_json(const sim_optics *o)
{
    cJSON *j = cJSON_CreateObject();
    cJSON_AddNumberToObject(j, "level", o->level);
    cJSON_AddBoolToObject(j, "point_sample", o->point_sample);
    cJSON_AddNumberToObject(j, "read_noise_dn_at_10_bits", o->read_noise_dn);
    cJSON_AddNumberToObject(j, "electrons_per_dn_at_10_bits", o->e_per_dn);
    cJSON_AddNumberToObject(j, "ambient", o->ambient);
    cJSON_AddNumberToObject(j, "defocus_px", o->defocus_px);
    cJSON_AddNumberToObject(j, "subsurface_mm", o->subsurface_mm);
    cJSON_AddNumberToObject(j, "camera_blur_px", o->camera_blur_px);
    cJSON_AddNumberToObject(j, "specular", o->specular);
    cJSON_AddNumberToObject(j, "shininess", o->shininess);
    cJSON_AddBoolToObject(j, "texture", o->texture);
    cJSON_AddNumberToObject(j, "skin_albedo", o->skin_albedo);
    cJSON_AddNumberToObject(j, "bed_albedo", o->bed_albedo);
    cJSON_AddNumberToObject(j, "projector_gamma", o->gamma);
    cJSON_AddNumberToObject(j, "exposure", o->exposure);
    cJSON_AddNumberToObject(j, "tremor_mm", o->tremor_mm);
    cJSON_AddNumberToObject(j, "tremor_deg", o->tremor_deg);
    /* the real level's knobs, only when on (so that level 0-3 files stay as they were) */
    const struct {
        const char *key;
        double v;
    } real[] = {{"background", o->background},
                {"background_albedo", o->background_albedo},
                {"focus_mm", o->focus_mm},
                {"defocus_gain_px", o->defocus_gain_px},
                {"camera_defocus_gain_px", o->camera_defocus_gain_px},
                {"interreflect", o->interreflect},
                {"tremor_rms_mm", o->tremor_rms_mm},
                {"drift_mm_s", o->drift_mm_s}};
    for (size_t i = 0; i < sizeof real / sizeof real[0]; i++) {
        if (real[i].v != 0) {
            cJSON_AddNumberToObject(j, real[i].key, real[i].v);
        }
    }
    return j;
}

static int write_sidecar(const char *dir, const sim_scene *sc, const sim_optics *o,
                         const sim_export_opts *x, const sim_truth *t, char *err, size_t errlen)
{
    cJSON *r = cJSON_CreateObject();
    cJSON_AddStringToObject(r, "format", "woundsim-truth");
    cJSON_AddNumberToObject(r, "version", 1);
    char *sj = sim_scene_to_json(sc);
    cJSON *scene = sj != NULL ? cJSON_Parse(sj) : NULL;
    free(sj);
    if (scene != NULL) {
        cJSON_AddItemToObject(r, "scene", scene);
    }
    cJSON_AddItemToObject(r, "optics", optics_json(o));
    cJSON_AddNumberToObject(r, "seed", (double)x->seed);
    cJSON_AddNumberToObject(r, "trace_jitter_mm", x->trace_jitter_mm);
    cJSON_AddNumberToObject(r, "truth_resolution", t->resolution);
    cJSON *err_o = cJSON_AddObjectToObject(r, "metrics_error");
    cJSON *cl = cJSON_AddArrayToObject(r, "closed_form");
    for (int i = 0; i < SIM_NMETRICS; i++) {
        cJSON_AddNumberToObject(err_o, sim_metric_key(i), sim_metric_get(&t->err, i));
        if (t->closed & (1u << i)) {
            cJSON_AddItemToArray(cl, cJSON_CreateString(sim_metric_key(i)));
        }
    }
    cJSON_AddItemToObject(r, "deepest_point_skin_mm", cJSON_CreateDoubleArray(t->deepest, 3));
    cJSON_AddItemToObject(r, "margin_plane_normal_skin", cJSON_CreateDoubleArray(t->plane_normal, 3));
    double R[9], T[3];
    memcpy(R, sc->d.R, sizeof R);
    memcpy(T, sc->d.T, sizeof T);
    cJSON *pose = cJSON_AddObjectToObject(r, "camera_from_skin");
    cJSON_AddItemToObject(pose, "R", cJSON_CreateDoubleArray(R, 9));
    cJSON_AddItemToObject(pose, "t", cJSON_CreateDoubleArray(T, 3));
    char *text = cJSON_Print(r);
    cJSON_Delete(r);
    char path[4200];
    if (text == NULL || path_in(path, sizeof path, dir, "woundsim.json") != 0) {
        free(text);
        return sim_fail(err, errlen, "%s: path too long", dir);
    }
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        free(text);
        return sim_fail(err, errlen, "%s: cannot create", path);
    }
    bool ok = fputs(text, f) >= 0 && fputc('\n', f) != EOF;
    ok = (fclose(f) == 0) && ok;
    free(text);
    return ok ? 0 : sim_fail(err, errlen, "%s: write error", path);
}

/* What a capture of this scene says beyond its frames (see sim/export.h). */
int sim_export_describe(const sim_scene *sc, const sim_export_opts *x, const sim_truth *truth,
                        const pde_pattern *pats, int np, hal_capture *cap)
{
    hal_capture_init(cap);
    snprintf(cap->captured_at, sizeof cap->captured_at, "%s",
             x->captured_at != NULL ? x->captured_at : "2026-01-01T00:00:00Z");
    snprintf(cap->device_model, sizeof cap->device_model, "woundscan-sim");
    snprintf(cap->device_serial, sizeof cap->device_serial, "SIM-0001");
    snprintf(cap->device_firmware, sizeof cap->device_firmware, "0.1.0");
    cap->width = sc->rig.camera.width;
    cap->height = sc->rig.camera.height;
    cap->bit_depth = sc->sensor.bit_depth;
    cap->black_level = sc->sensor.black_level;
    cap->rig = sc->rig;
    snprintf(cap->calibration_id, sizeof cap->calibration_id, "SIM-0001-%s", sc->name);
    snprintf(cap->calibration_date, sizeof cap->calibration_date, "2026-01-01");
    cap->nframes = np;
    for (int k = 0; k < np; k++) {
        hal_capture_frame *fr = &cap->frames[k];
        snprintf(fr->file, sizeof fr->file, "frame_%03d.pgm", k);
        fr->pattern = pats[k];
        fr->exposure_us = x->exposure_us;
        fr->gain = 1.0;
        fr->t_us = (double)k * (double)x->frame_period_us;
    }
    double aim[2], axis[2];
    if (sim_aim_px(sc, aim, axis) == 0) {
        cap->has_aim = true;
        cap->aim[0] = aim[0];
        cap->aim[1] = aim[1];
        cap->has_body_axis = true;
        cap->body_axis[0] = axis[0];
        cap->body_axis[1] = axis[1];
    }
    if (sc->margin.kind != SIM_MARGIN_NONE) {
        int nm = x->margin_vertices > 2 ? x->margin_vertices : 360;
        int no = x->outline_vertices > 2 ? x->outline_vertices : 120;
        double (*margin)[2] = malloc(sizeof(double[2]) * (size_t)nm);
        double (*outline)[2] = malloc(sizeof(double[2]) * (size_t)no);
        if (margin == NULL || outline == NULL) {
            free(margin);
            free(outline);
            return -1;
        }
        sim_margin_px(sc, nm, margin);
        sim_outline_px(sc, x->trace_jitter_mm, sim_rng_derive(x->seed, 11), no, outline);
        bool finite = true;
        for (int i = 0; i < nm; i++) {
            finite = finite && isfinite(margin[i][0]) && isfinite(margin[i][1]);
        }
        for (int i = 0; i < no; i++) {
            finite = finite && isfinite(outline[i][0]) && isfinite(outline[i][1]);
        }
        if (finite) {
            cap->truth_margin = margin;
            cap->truth_margin_n = nm;
            cap->outline = outline;
            cap->outline_n = no;
        } else {
            free(margin);
            free(outline);
        }
    }
    if (truth != NULL) {
        cap->has_truth_metrics = true;
        /* the same struct (pde_metrics): the figures a surface defines; no ruler ones */
        pde_metrics_clear(&cap->truth);
        for (int i = 0; i < SIM_NMETRICS; i++) {
            *pde_metric_at(&cap->truth, i) = sim_metric_get(&truth->m, i);
        }
    }
    return 0;
}

int sim_export_capture(const sim_scene *sc, const sim_optics *optics, const sim_export_opts *x,
                       const char *dir, sim_export_result *res, char *err, size_t errlen)
{
    double c0 = cpu_s(), w0 = wall_s();
    sim_export_result local;
    if (res == NULL) {
        res = &local;
    }
    memset(res, 0, sizeof *res);
    if (!sc->d.prepared) {
        return sim_fail(err, errlen, "scene not prepared");
    }
    if (strlen(dir) > 4000) {
        return sim_fail(err, errlen, "%s: path too long", dir);
    }
    pde_pattern stdset[64];
    const pde_pattern *pats = x->patterns;
    int np = x->npatterns;
    if (pats == NULL) {
        if (pde_pattern_standard_set(sc->rig.projector.width, stdset, 64, &np) != 0) {
            return sim_fail(err, errlen, "the projector is too narrow for the standard pattern set");
        }
        pats = stdset;
    }
    if (np < 1 || np > HAL_CAPTURE_MAX_FRAMES) {
        return sim_fail(err, errlen, "patterns: 1 to %d", HAL_CAPTURE_MAX_FRAMES);
    }
    if (make_dir(dir, err, errlen) != 0) {
        return -1;
    }
    /* truth from geometry */
    double t0 = cpu_s();
    if (sim_truth_compute(sc, x->truth_resolution, 0, &res->truth) != 0) {
        return sim_fail(err, errlen, "truth: integration failed");
    }
    res->truth_cpu_s = cpu_s() - t0;

    int W = sc->rig.camera.width, H = sc->rig.camera.height;
    size_t n = (size_t)W * H;
    hal_capture *cap = calloc(1, sizeof *cap);
    uint16_t *px = malloc(sizeof(uint16_t) * n);
    double *t_us = malloc(sizeof(double) * (size_t)np);
    sim_rigid *poses = malloc(sizeof(sim_rigid) * (size_t)np);
    float *depth = malloc(sizeof(float) * n);
    uint8_t *rgb = malloc(3 * n);
    sim_renderer *r = NULL;
    int rc = -1;
    if (cap == NULL || px == NULL || t_us == NULL || poses == NULL ||
        depth == NULL || rgb == NULL) {
        sim_fail(err, errlen, "out of memory");
        goto out;
    }
    r = sim_renderer_create(sc, optics, err, errlen);
    if (r == NULL) {
        goto out;
    }
    for (int k = 0; k < np; k++) {
        t_us[k] = (double)k * (double)x->frame_period_us;
        sim_rigid_identity(&poses[k]);
    }
    bool moving = optics->tremor_mm > 0 || optics->tremor_deg > 0;
    if (moving) {
        sim_motion m;
        sim_motion_init(&m, sim_rng_derive(x->seed, 7), optics->tremor_mm, optics->tremor_deg);
        sim_motion_sequence(&m, t_us, np, optics->tremor_mm, optics->tremor_deg, poses);
    }
    if (optics->tremor_rms_mm > 0 || optics->drift_mm_s > 0) {
        /* motion per unit time at the frames' times, about the sequence's mean */
        sim_hand h;
        double mean[3];
        sim_hand_init(&h, sim_rng_derive(x->seed, 8), optics->tremor_rms_mm, optics->drift_mm_s);
        sim_hand_mean(&h, 0.0, 1e-6 * (double)x->frame_period_us, np, mean);
        for (int k = 0; k < np; k++) {
            sim_hand_apply(&h, 1e-6 * t_us[k], mean, &poses[k]);
        }
        moving = true;
    }
    if (sim_export_describe(sc, x, &res->truth, pats, np, cap) != 0) {
        sim_fail(err, errlen, "out of memory");
        goto out;
    }
    snprintf(cap->dir, sizeof cap->dir, "%s", dir);
    const int maxval = (1 << sc->sensor.bit_depth) - 1;
    double write_cpu = 0;
    for (int k = 0; k < np; k++) {
        const hal_capture_frame *fr = &cap->frames[k];
        if (sim_renderer_set_pose(r, moving ? &poses[k] : NULL) != 0 ||
            sim_renderer_frame(r, &pats[k], (double)x->exposure_us / 4000.0, 0,
                               sim_rng_derive(x->seed, 1000u + (uint64_t)k), px) != 0) {
            sim_fail(err, errlen, "frame %d: rendering failed", k);
            goto out;
        }
        char path[4200];
        double tw = cpu_s();
        if (path_in(path, sizeof path, dir, fr->file) != 0 || hal_pgm_write(path, W, H, maxval, px) != 0) {
            sim_fail(err, errlen, "%s/%s: cannot write", dir, fr->file);
            goto out;
        }
        write_cpu += cpu_s() - tw;
    }
    /* truth maps and annotations at the nominal pose */
    if (sim_renderer_set_pose(r, NULL) != 0) {
        sim_fail(err, errlen, "geometry failed");
        goto out;
    }
    const sim_geom *g = sim_renderer_geom(r);
    for (size_t p = 0; p < n; p++) {
        depth[p] = g->z[p];
        px[p] = (g->flags[p] & SIM_PX_WOUND) ? 255 : 0;
    }
    char path[4200];
    double tw = cpu_s();
    if (path_in(path, sizeof path, dir, "truth_depth.pfm") != 0 || hal_pfm_write(path, W, H, depth) != 0) {
        sim_fail(err, errlen, "%s/truth_depth.pfm: cannot write", dir);
        goto out;
    }
    if (path_in(path, sizeof path, dir, "truth_mask.pgm") != 0 || hal_pgm_write(path, W, H, 255, px) != 0) {
        sim_fail(err, errlen, "%s/truth_mask.pgm: cannot write", dir);
        goto out;
    }
    snprintf(cap->truth_depth, sizeof cap->truth_depth, "truth_depth.pfm");
    snprintf(cap->truth_mask, sizeof cap->truth_mask, "truth_mask.pgm");
    if (x->photo) {
        if (sim_renderer_photo(r, rgb) != 0 || path_in(path, sizeof path, dir, "photo.ppm") != 0 ||
            hal_ppm_write(path, W, H, rgb) != 0) {
            sim_fail(err, errlen, "%s/photo.ppm: cannot write", dir);
            goto out;
        }
        snprintf(cap->photo, sizeof cap->photo, "photo.ppm");
    }
    write_cpu += cpu_s() - tw;
    char inner[512];
    if (hal_capture_write_manifest(dir, cap, inner, sizeof inner) != 0) {
        sim_fail(err, errlen, "%s", inner);
        goto out;
    }
    if (write_sidecar(dir, sc, optics, x, &res->truth, err, errlen) != 0) {
        goto out;
    }
    int frames;
    sim_renderer_timing(r, &res->geom_cpu_s, &res->frames_cpu_s, &res->poses, &frames);
    res->nframes = np;
    res->write_cpu_s = write_cpu;
    rc = 0;
out:
    sim_renderer_destroy(r);
    if (cap != NULL) {
        hal_capture_free(cap);
    }
    free(cap);
    free(px);
    free(t_us);
    free(poses);
    free(depth);
    free(rgb);
    res->total_cpu_s = cpu_s() - c0;
    res->total_wall_s = wall_s() - w0;
    return rc;
}
