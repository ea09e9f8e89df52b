/*
 * The simulator as a named HAL backend (hal/backend.h): "sim:SCENE[,KEY=VALUE...]",
 * so that woundscan measures a simulated wound through the same HAL as the device.
 *   SCENE        a built-in scene name or a scene file (*.json)
 *   seed=S       noise, tremor and fault seed (default 1)
 *   noise=L      realism level 0..4 or real (default 2)
 *   patterns=SET a named pattern set or a pattern list file (sim_patterns_resolve); the
 *                device's set, which the scan then uses
 *   rig=NAME     default, opencv46, real-gray or scene (default: sim_rig_for)
 *   tremor_rms=MM, drift_speed=MM_S, fps=F   motion per unit time and the frame rate
 *   latency=N    projector latency in frames (sync off by N)
 *   pgamma=G     the projector emits v^G (gamma error at the source)
 *   expo=F       exposure multiplier (saturation)
 *   drift=X/Y/Z  scene drift, mm/s
 *   jitter=MM    the outline is the true margin perturbed like a clinician's trace
 *   and any fault of sim_fault_parse (drop=0.1, dup=@3, sync=1, ...), which wraps the
 *   simulated camera in the fault injector.
 */
#include "hal/backend.h"
#include "hal/text.h"
#include "sim/export.h"
#include "sim/fault.h"
#include "sim/scene.h"
#include "sim/simhal.h"
#include "sim/util.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct sim_backend_state {
    sim_scene scene;
    sim_device dev;
    sim_fault fault;
    bool faulty;
    hal_capture cap;    /* the device's description: sensor, calibration, outline, truth */
    pde_pattern patterns[SIM_MAX_PATTERNS]; /* patterns=: the device's set */
    int npatterns;
} sim_backend_state;

/* strict numbers (hal/text.h): decimal, finite, the whole value; integer keys integral */
static int parse_num(const char *key, const char *v, double lo, double hi, double *out, char *err,
                     size_t errlen)
{
    if (!hal_parse_number(v, lo, hi, out)) {
        return sim_fail(err, errlen, "sim: %s=%s: expected a number in [%g, %g]", key, v, lo, hi);
    }
    return 0;
}

static int parse_count(const char *key, const char *v, long long hi, long long *out, char *err,
                       size_t errlen)
{
    if (!hal_parse_int(v, 0, hi, out)) {
        return sim_fail(err, errlen, "sim: %s=%s: expected an integer in [0, %lld]", key, v, hi);
    }
    return 0;
}

/* X/Y/Z, three strict numbers */
static int parse_triple(const char *key, const char *v, double out[3], char *err, size_t errlen)
{
    const char *p = v;
    for (int i = 0; i < 3; i++) {
        size_t n = hal_scan_number(p, &out[i]);
        if (n == 0 || p[n] != (i < 2 ? '/' : '\0') || fabs(out[i]) > 1e3) {
            return sim_fail(err, errlen, "sim: %s=%s: expected X/Y/Z in mm/s (each within 1000)",
                            key, v);
        }
        p += n + 1;
    }
    return 0;
}

static int sim_open(const char *arg, hal_device *dev, char *err, size_t errlen)
{
    char buf[1024];
    if (strlen(arg) >= sizeof buf || arg[0] == '\0') {
        sim_fail(err, errlen, "sim: expected sim:SCENE[,seed=S][,noise=L][,FAULT=...]");
        return HAL_EINVAL;
    }
    strcpy(buf, arg);
    sim_backend_state *st = calloc(1, sizeof *st);
    if (st == NULL) {
        return HAL_ENOMEM;
    }
    char *save = NULL, *tok = strtok_r(buf, ",", &save);
    char inner[256];
    if (strstr(tok, ".json") != NULL) {
        sim_scene_default(&st->scene);
        if (sim_scene_load(tok, &st->scene, inner, sizeof inner) != 0) {
            free(st);
            sim_fail(err, errlen, "sim: %s", inner);
            return HAL_EINVAL;
        }
    } else if (sim_scene_builtin(tok, &st->scene) != 0) {
        free(st);
        sim_fail(err, errlen, "sim: '%s' is not a built-in scene (woundsim scenes lists them)", tok);
        return HAL_EINVAL;
    }
    uint64_t seed = 1;
    int noise = 2;
    double jitter = 0, tremor_rms = -1, drift_speed = -1, fps = 0;
    const char *patset = NULL, *rig = NULL;
    char patbuf[1024], rigbuf[64];
    int64_t xo_period = 0;
    sim_device_knobs knobs;
    memset(&knobs, 0, sizeof knobs);
    sim_fault_config fc;
    sim_fault_config_none(&fc);
    char faults[1024] = "";
    for (tok = strtok_r(NULL, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(tok, '=');
        long long n = 0;
        int rc = 0;
        if (eq == NULL) {
            rc = sim_fail(err, errlen, "sim: '%s': expected KEY=VALUE", tok);
        } else if (strncmp(tok, "seed=", 5) == 0) {
            rc = parse_count("seed", eq + 1, 9007199254740992LL, &n, err, errlen);
            seed = (uint64_t)n;
        } else if (strncmp(tok, "noise=", 6) == 0) {
            noise = sim_level_parse(eq + 1);
            if (noise < 0) {
                rc = sim_fail(err, errlen, "sim: noise=%s: expected a level 0 to 4 or real", eq + 1);
            }
        } else if (strncmp(tok, "patterns=", 9) == 0) {
            snprintf(patbuf, sizeof patbuf, "%s", eq + 1);
            patset = patbuf;
        } else if (strncmp(tok, "rig=", 4) == 0) {
            sim_scene probe;
            snprintf(rigbuf, sizeof rigbuf, "%s", eq + 1);
            rig = rigbuf;
            if (strcmp(rig, "scene") != 0 && sim_rig_named(rig, &probe) != 0) {
                rc = sim_fail(err, errlen, "sim: rig=%s: expected default, opencv46, real-gray or scene", eq + 1);
            }
        } else if (strncmp(tok, "tremor_rms=", 11) == 0) {
            rc = parse_num("tremor_rms", eq + 1, 0, 10, &tremor_rms, err, errlen);
        } else if (strncmp(tok, "drift_speed=", 12) == 0) {
            rc = parse_num("drift_speed", eq + 1, 0, 100, &drift_speed, err, errlen);
        } else if (strncmp(tok, "fps=", 4) == 0) {
            rc = parse_num("fps", eq + 1, 1, 10000, &fps, err, errlen);
        } else if (strncmp(tok, "jitter=", 7) == 0) {
            rc = parse_num("jitter", eq + 1, 0, 10, &jitter, err, errlen);
        } else if (strncmp(tok, "latency=", 8) == 0) {
            rc = parse_count("latency", eq + 1, 8, &n, err, errlen);
            knobs.latency_frames = (int)n;
        } else if (strncmp(tok, "pgamma=", 7) == 0) {
            rc = parse_num("pgamma", eq + 1, 0.1, 10, &knobs.gamma, err, errlen);
        } else if (strncmp(tok, "expo=", 5) == 0) {
            rc = parse_num("expo", eq + 1, 0.01, 100, &knobs.exposure_gain, err, errlen);
        } else if (strncmp(tok, "drift=", 6) == 0) {
            rc = parse_triple("drift", eq + 1, knobs.drift_mm_s, err, errlen);
        } else {
            size_t used = strlen(faults);
            if (used + strlen(tok) + 2 >= sizeof faults) {
                rc = sim_fail(err, errlen, "sim: too many options");
            } else {
                snprintf(faults + used, sizeof faults - used, "%s%s", used ? "," : "", tok);
            }
        }
        if (rc) {
            free(st);
            return HAL_EINVAL;
        }
    }
    st->scene.seed = seed;
    if (rig == NULL) {
        rig = sim_rig_for(patset, noise);
    }
    if (rig != NULL && strcmp(rig, "scene") != 0) {
        sim_rig_named(rig, &st->scene);
    }
    if (sim_scene_prepare(&st->scene, inner, sizeof inner) != 0) {
        free(st);
        sim_fail(err, errlen, "sim: %s", inner);
        return HAL_EINVAL;
    }
    fc.seed = seed ^ 0x5eedull;
    if (faults[0] != '\0' && sim_fault_parse(&fc, faults, inner, sizeof inner) != 0) {
        free(st);
        sim_fail(err, errlen, "sim: %s", inner);
        return HAL_EINVAL;
    }
    sim_optics o;
    sim_optics_level(noise, &o);
    if (tremor_rms >= 0) {
        o.tremor_rms_mm = tremor_rms;
    }
    if (drift_speed >= 0) {
        o.drift_mm_s = drift_speed;
    }
    if (patset != NULL &&
        sim_patterns_resolve(patset, &st->scene.rig, st->patterns, SIM_MAX_PATTERNS, &st->npatterns, inner,
                             sizeof inner) != 0) {
        free(st);
        sim_fail(err, errlen, "sim: patterns=%s", inner);
        return HAL_EINVAL;
    }
    if (sim_device_init(&st->dev, &st->scene, &o, seed, inner, sizeof inner) != 0) {
        free(st);
        sim_fail(err, errlen, "sim: %s", inner);
        return HAL_ENOMEM;
    }
    sim_device_set_knobs(&st->dev, &knobs);
    if (fps > 0) {
        st->dev.frame_period_us = (int64_t)floor(1e6 / fps + 0.5);
        xo_period = st->dev.frame_period_us;
    }
    sim_export_opts xo;
    sim_export_defaults(&xo);
    xo.seed = seed;
    xo.trace_jitter_mm = jitter;
    if (xo_period > 0) {
        xo.frame_period_us = xo_period;
    }
    pde_pattern std[64];
    int np = 0;
    sim_truth truth;
    const pde_pattern *pats = std;
    if (st->npatterns > 0) {
        pats = st->patterns;
        np = st->npatterns;
    }
    if ((st->npatterns == 0 && pde_pattern_standard_set(st->scene.rig.projector.width, std, 64, &np) != 0) ||
        sim_truth_compute(&st->scene, xo.truth_resolution, 0, &truth) != 0 ||
        sim_export_describe(&st->scene, &xo, &truth, pats, np, &st->cap) != 0) {
        sim_device_free(&st->dev);
        free(st);
        sim_fail(err, errlen, "sim: the scene could not be described");
        return HAL_ENOMEM;
    }
    snprintf(st->cap.dir, sizeof st->cap.dir, "sim:%s", arg);
    dev->camera = sim_device_camera(&st->dev);
    if (faults[0] != '\0') {
        sim_fault_init(&st->fault, dev->camera, &fc);
        dev->camera = sim_fault_camera(&st->fault);
        st->faulty = true;
    }
    dev->projector = sim_device_projector(&st->dev);
    dev->clock = sim_device_clock(&st->dev);
    dev->patterns = st->npatterns > 0 ? st->patterns : NULL;
    dev->npatterns = st->npatterns;
    dev->rig = &st->scene.rig;
    dev->black_level = st->scene.sensor.black_level;
    dev->capture = &st->cap;
    dev->backend_state = st;
    return 0;
}

static void sim_close(hal_device *dev)
{
    sim_backend_state *st = dev->backend_state;
    if (st == NULL) {
        return;
    }
    if (st->faulty) {
        sim_fault_free(&st->fault);
    }
    sim_device_free(&st->dev);
    hal_capture_free(&st->cap);
    free(st);
    dev->backend_state = NULL;
}

static const hal_backend g_sim_backend = {
    "sim", "sim:SCENE[,seed=S][,noise=0..4|real][,patterns=SET][,rig=NAME][,tremor_rms=MM][,drift_speed=MM_S][,fps=F][,jitter=MM][,latency=N][,pgamma=G][,expo=F][,drift=X/Y/Z][,drop=P|@K|%N,...]",
    sim_open, sim_close};

__attribute__((constructor)) static void sim_backend_register(void)
{
    hal_backend_register(&g_sim_backend);
}
