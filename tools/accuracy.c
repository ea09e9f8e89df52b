/*
 * accuracy: WoundScan's accuracy over host-sim's validation suite (issue 5 "Accuracy and
 * speed", issue 6 "Accuracy, measured on host-sim's suite"). A report, not a test.
 *
 * Each capture of the suite (the items of `woundsim suite`, same scenes, levels, poses
 * and noise seeds) is rendered on the fly through the simulated HAL device, or replayed
 * from a directory `woundsim suite` wrote (--suite DIR). The firmware's own pipeline
 * measures it (fw_scan_run, then fw_measure) and the figures are compared with the
 * capture's truth:
 *   - per capture: area %, volume % (and |dV| / (0.05 mm x area) under 1 mm deep), max
 *     depth, perimeter %, length and width (mm), with the true outline, with the
 *     automatic margin, and with a clinician-like trace (jitter 0.2 mm); level-2 items
 *     carry the targets;
 *   - the ruler methods (L x W, ellipse, Kundin) from the true L, W and depth;
 *   - repeatability: CV of area and volume over N level-3 captures of one wound (same
 *     wound, different noise and tremor seeds);
 *   - depth: RMS error of the scan's camera Z against the true depth map over pixels
 *     valid in both, and the valid fraction of the lit, unoccluded surface.
 * Output: plain-text tables on stdout, and the same as markdown with --markdown FILE.
 *
 *   accuracy [--quick] [--suite DIR] [--markdown FILE] [--scene NAME]... [--repeat N]
 *            [--repeat-scene NAME] [--jitter MM] [--seed S] [--templates] [--template-test N]
 * The templates' table (issue 16): pdecore/template's figures from the true L, W, D of
 * host-sim's template library's test set (sim/library.h, never used in the fit) against
 * their truth, beside the ellipse formula, Kundin's and Kundin's form refitted on the
 * training set (tools/templatefit's 24 wounds per class).
 * Exit status: 0 the report was made (whatever it says), 1 failure, 2 usage error.
 */
#include "bench.h"
#include "fw/measure.h"
#include "fw/report.h"
#include "fw/scan.h"
#include "hal/backend.h"
#include "hal/capture.h"
#include "pdecore/wound.h"
#include "pdecore/template.h"
#include "sim/export.h"
#include "sim/library.h"
#include "sim/render.h"
#include "sim/rng.h"
#include "sim/scene.h"
#include "sim/simhal.h"
#include "sim/truth.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/wait.h>
#include <unistd.h>

static const char *const usage_text =
    "usage: accuracy [--quick] [--suite DIR] [--markdown FILE] [--scene NAME]...\n"
    "                [--repeat N] [--repeat-scene NAME] [--jitter MM] [--seed S] [--ring-px N]\n"
    "                [--jobs N] [--dump DIR]\n"
    "  --quick          the level-2 facing captures only, repeatability over 5 captures\n"
    "  --suite DIR      replay a suite written by `woundsim suite --out DIR` (index.json)\n"
    "                   instead of rendering through the simulated device\n"
    "  --markdown FILE  also write the tables as markdown (for docs/results.md)\n"
    "  --scene NAME     only captures of this scene (repeatable)\n"
    "  --repeat N       level-3 captures for repeatability (default 20, --quick 5; 0: none)\n"
    "  --repeat-scene S the wound of the repeatability run (default limb-ulcer)\n"
    "  --jitter MM      RMS of the clinician-like trace (default 0.2)\n"
    "  --seed S         the suite's seed (noise seeds 1000 S + i, as woundsim suite)\n"
    "  --ring-px N      the lid's skin ring width passed to fw_measure (0: its default)\n"
    "  --jobs N         captures measured in N processes at once (default 1)\n"
    "  --dump DIR       write each measurement's lid error map (PFM) and mask (PGM) to DIR\n"
    "  --templates      only the PDE templates' table (issue 16) on the template library's\n"
    "                   test set (no captures); the full run ends with it too\n"
    "  --template-test N  test wounds per template class (default 12)\n";

/* ---- small helpers ------------------------------------------------------------------------ */




/* ---- tables, printed as plain text and as markdown ------------------------------------------ */

enum { TAB_COLS = 16, CELL = 64 };

typedef struct table {
    char title[160];
    char note[1200];
    int ncols;
    char head[TAB_COLS][CELL];
    int nrows, cap;
    char (*cells)[TAB_COLS][CELL];
} table;

static void tab_init(table *t, const char *title, const char *const *heads)
{
    memset(t, 0, sizeof *t);
    snprintf(t->title, sizeof t->title, "%s", title);
    for (int i = 0; heads[i] != NULL && i < TAB_COLS; i++) {
        snprintf(t->head[i], CELL, "%s", heads[i]);
        t->ncols = i + 1;
    }
}

static void tab_note(table *t, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    size_t used = strlen(t->note);
    vsnprintf(t->note + used, sizeof t->note - used, fmt, ap);
    va_end(ap);
}

static char (*tab_row(table *t))[CELL]
{
    if (t->nrows == t->cap) {
        int cap = t->cap ? 2 * t->cap : 16;
        void *p = realloc(t->cells, (size_t)cap * sizeof *t->cells);
        if (p == NULL) {
            fprintf(stderr, "accuracy: out of memory\n");
            exit(1);
        }
        t->cells = p;
        t->cap = cap;
    }
    memset(t->cells[t->nrows], 0, sizeof t->cells[0]);
    return t->cells[t->nrows++];
}

static void cellf(char *cell, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(cell, CELL, fmt, ap);
    va_end(ap);
}

static void tab_print(const table *t, FILE *f)
{
    int wid[TAB_COLS];
    for (int c = 0; c < t->ncols; c++) {
        wid[c] = (int)strlen(t->head[c]);
        for (int r = 0; r < t->nrows; r++) {
            int l = (int)strlen(t->cells[r][c]);
            wid[c] = l > wid[c] ? l : wid[c];
        }
    }
    fprintf(f, "\n%s\n", t->title);
    for (int c = 0; c < t->ncols; c++) {
        fprintf(f, c == 0 ? "%-*s" : "  %*s", wid[c], t->head[c]);
    }
    fputc('\n', f);
    for (int r = 0; r < t->nrows; r++) {
        for (int c = 0; c < t->ncols; c++) {
            fprintf(f, c == 0 ? "%-*s" : "  %*s", wid[c], t->cells[r][c]);
        }
        fputc('\n', f);
    }
    if (t->note[0] != '\0') {
        fprintf(f, "%s\n", t->note);
    }
}

static void tab_markdown(const table *t, FILE *f)
{
    if (f == NULL) {
        return;
    }
    fprintf(f, "\n### %s\n\n|", t->title);
    for (int c = 0; c < t->ncols; c++) {
        fprintf(f, " %s |", t->head[c]);
    }
    fprintf(f, "\n|");
    for (int c = 0; c < t->ncols; c++) {
        fprintf(f, c == 0 ? "---|" : "---:|");
    }
    fputc('\n', f);
    for (int r = 0; r < t->nrows; r++) {
        fputc('|', f);
        for (int c = 0; c < t->ncols; c++) {
            fprintf(f, " %s |", t->cells[r][c]);
        }
        fputc('\n', f);
    }
    if (t->note[0] != '\0') {
        fprintf(f, "\n%s\n", t->note);
    }
}

static void tab_emit(table *t, FILE *md)
{
    tab_print(t, stdout);
    fflush(stdout);
    tab_markdown(t, md);
    free(t->cells);
    t->cells = NULL;
}

/* ---- the captures ----------------------------------------------------------------------------- */

typedef struct item {
    char name[128];        /* "00-bowl-plane-n2-a", as woundsim suite names them */
    char scene[64];
    int noise;
    char pose;             /* 'a' facing at 150 mm, 'b' tilted at 140 mm */
    uint64_t seed;         /* noise, tremor and trace seed */
    char dir[4300];        /* --suite: the capture directory */
} item;


/* The items of `woundsim suite` (quick: its --quick set), noise seeds seed * 1000 + i, in
 * cmd_suite's order (host-sim/src/cli.c). */
static int suite_items(bool quick, uint64_t seed, item *items)
{
    static const char *const wounds[] = {"bowl-plane",       "limb-ulcer",  "heel-ulcer",
                                         "shallow-abrasion", "deep-crater", "granulating"};
    struct {
        const char *scene;
        int noise;
        char pose;
    } l[64];
    int n = 0;
    if (quick) {
        for (int i = 0; i < 6; i++) {
            l[n].scene = wounds[i], l[n].noise = 2, l[n++].pose = 'a';
        }
        l[n].scene = "bowl-limb", l[n].noise = 2, l[n++].pose = 'a';
        l[n].scene = "plane", l[n].noise = 2, l[n++].pose = 'a';
    } else {
        for (int i = 0; i < 6; i++) {
            for (int lv = 2; lv <= 3; lv++) {
                for (int p = 0; p < 2; p++) {
                    l[n].scene = wounds[i], l[n].noise = lv, l[n++].pose = p ? 'b' : 'a';
                }
            }
        }
        l[n].scene = "bowl-limb", l[n].noise = 2, l[n++].pose = 'a';
        l[n].scene = "bowl-limb", l[n].noise = 2, l[n++].pose = 'b';
        l[n].scene = "plane", l[n].noise = 2, l[n++].pose = 'a';
        l[n].scene = "bowl-plane", l[n].noise = 0, l[n++].pose = 'a';
        l[n].scene = "bowl-plane", l[n].noise = 1, l[n++].pose = 'a';
    }
    for (int i = 0; i < n; i++) {
        memset(&items[i], 0, sizeof items[i]);
        snprintf(items[i].scene, sizeof items[i].scene, "%s", l[i].scene);
        items[i].noise = l[i].noise;
        items[i].pose = l[i].pose;
        items[i].seed = seed * 1000u + (uint64_t)i;
        snprintf(items[i].name, sizeof items[i].name, "%02d-%s-n%d-%c", i, l[i].scene, l[i].noise,
                 l[i].pose);
    }
    return n;
}

/* The items of a suite directory's index.json. */
static int read_index(const char *dir, item *items, int max, char *err, size_t errlen)
{
    char path[4400];
    snprintf(path, sizeof path, "%s/index.json", dir);
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err, errlen, "%s: cannot open", path);
        return -1;
    }
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = len > 0 && len < (16L << 20) ? malloc((size_t)len + 1) : NULL;
    size_t got = text != NULL ? fread(text, 1, (size_t)len, f) : 0;
    fclose(f);
    if (text == NULL || got != (size_t)len) {
        free(text);
        snprintf(err, errlen, "%s: cannot read", path);
        return -1;
    }
    text[len] = '\0';
    cJSON *root = cJSON_Parse(text);
    free(text);
    const cJSON *caps = cJSON_GetObjectItemCaseSensitive(root, "captures");
    int n = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, caps)
    {
        const cJSON *d = cJSON_GetObjectItemCaseSensitive(e, "dir");
        const cJSON *s = cJSON_GetObjectItemCaseSensitive(e, "scene");
        const cJSON *lv = cJSON_GetObjectItemCaseSensitive(e, "noise");
        const cJSON *p = cJSON_GetObjectItemCaseSensitive(e, "pose");
        const cJSON *sd = cJSON_GetObjectItemCaseSensitive(e, "seed");
        if (!cJSON_IsString(d) || !cJSON_IsString(s) || !cJSON_IsNumber(lv) || !cJSON_IsString(p) ||
            !cJSON_IsNumber(sd)) {
            cJSON_Delete(root);
            snprintf(err, errlen, "%s: captures[%d]: expected dir, scene, noise, pose, seed", path, n);
            return -1;
        }
        if (n == max) {
            break;
        }
        item *it = &items[n++];
        memset(it, 0, sizeof *it);
        snprintf(it->name, sizeof it->name, "%s", d->valuestring);
        snprintf(it->scene, sizeof it->scene, "%s", s->valuestring);
        it->noise = (int)lv->valuedouble;
        it->pose = strncmp(p->valuestring, "tilted", 6) == 0 ? 'b' : 'a';
        it->seed = (uint64_t)sd->valuedouble;
        snprintf(it->dir, sizeof it->dir, "%s/%s", dir, d->valuestring);
    }
    cJSON_Delete(root);
    if (n == 0) {
        snprintf(err, errlen, "%s: no captures listed", path);
        return -1;
    }
    return n;
}

/* ---- a capture opened as a HAL device, with what the accuracy needs to know ----------------- */

typedef struct capture {
    sim_scene sc;            /* the scene (prepared), for the lit mask and the jittered trace */
    bool have_scene;
    /* rendered on the fly: the simulated device, built here rather than through the
     * "sim:" spec because the spec's seed= also reseeds the scene's shape, and the
     * suite (and the repeatability run) keep one shape under many noise seeds */
    bool simulated;
    sim_device simdev;
    hal_capture *desc;       /* the device's description (sim) */
    /* replayed */
    const hal_backend *backend;
    hal_device dev;
    /* truth at the nominal pose */
    float *truth_z;          /* camera Z, NaN where nothing is hit */
    uint8_t *lit;            /* 1: hit, lit by the projector (the decodable surface) */
    uint8_t *wound;          /* 1: inside the true margin */
    float *lid_z;            /* camera Z of the skin with the wound taken away (the true lid) */
} capture;

static void capture_close(capture *c)
{
    if (c->simulated) {
        sim_device_free(&c->simdev);
        if (c->desc != NULL) {
            hal_capture_free(c->desc);
            free(c->desc);
        }
    } else if (c->backend != NULL) {
        c->backend->close(&c->dev);
    }
    free(c->truth_z);
    free(c->lit);
    free(c->wound);
    free(c->lid_z);
    memset(c, 0, sizeof *c);
}

/* The per-pixel truth (depth, lit, wound) from the scene's geometry at the nominal pose,
 * as host-sim's renderer computes it for truth_depth.pfm. */
static int scene_truth_maps(capture *c, int noise, char *err, size_t errlen)
{
    sim_optics o;
    sim_optics_level(noise, &o);
    sim_renderer *r = sim_renderer_create(&c->sc, &o, err, errlen);
    if (r == NULL) {
        return -1;
    }
    if (sim_renderer_set_pose(r, NULL) != 0) {
        sim_renderer_destroy(r);
        snprintf(err, errlen, "the truth geometry could not be computed");
        return -1;
    }
    const sim_geom *g = sim_renderer_geom(r);
    size_t n = (size_t)g->width * (size_t)g->height;
    if (c->truth_z == NULL) {
        c->truth_z = malloc(n * sizeof *c->truth_z);
        if (c->truth_z != NULL) {
            memcpy(c->truth_z, g->z, n * sizeof *c->truth_z);
        }
    }
    c->lit = malloc(n);
    c->wound = malloc(n);
    if (c->truth_z == NULL || c->lit == NULL || c->wound == NULL) {
        sim_renderer_destroy(r);
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    /* lit: hit, facing the projector, not in its shadow, and inside its image */
    const double pw = c->sc.rig.projector.width - 0.5, ph = c->sc.rig.projector.height - 0.5;
    for (size_t k = 0; k < n; k++) {
        c->lit[k] = (g->flags[k] & (SIM_PX_HIT | SIM_PX_LIT)) == (SIM_PX_HIT | SIM_PX_LIT) &&
                    isfinite(c->truth_z[k]) && g->u[k] >= -0.5f && g->u[k] < pw &&
                    g->v[k] >= -0.5f && g->v[k] < ph;
        c->wound[k] = (g->flags[k] & SIM_PX_WOUND) != 0;
    }
    sim_renderer_destroy(r);
    /* the true lid: the same skin and pose without the wound */
    sim_scene skin = c->sc;
    skin.margin.kind = SIM_MARGIN_NONE;
    skin.profile.granulation_mm = 0;
    char inner[256];
    if (sim_scene_prepare(&skin, inner, sizeof inner) != 0) {
        return 0; /* no lid diagnostics */
    }
    r = sim_renderer_create(&skin, &o, inner, sizeof inner);
    if (r != NULL && sim_renderer_set_pose(r, NULL) == 0) {
        g = sim_renderer_geom(r);
        c->lid_z = malloc(n * sizeof *c->lid_z);
        if (c->lid_z != NULL) {
            memcpy(c->lid_z, g->z, n * sizeof *c->lid_z);
        }
    }
    sim_renderer_destroy(r);
    return 0;
}

static int prepare_scene(capture *c, const item *it, char *err, size_t errlen)
{
    char inner[256];
    if (sim_scene_builtin(it->scene, &c->sc) != 0) {
        snprintf(err, errlen, "'%s' is not a built-in scene", it->scene);
        return -1;
    }
    sim_suite_pose(it->pose, &c->sc);
    if (sim_scene_prepare(&c->sc, inner, sizeof inner) != 0) {
        snprintf(err, errlen, "%s: %s", it->scene, inner);
        return -1;
    }
    c->have_scene = true;
    return 0;
}

/* Opens the capture of an item: rendered through the simulated device, or replayed. */
static int capture_open(capture *c, const item *it, char *err, size_t errlen)
{
    memset(c, 0, sizeof *c);
    char inner[512];
    if (it->dir[0] == '\0') {
        if (prepare_scene(c, it, err, errlen) != 0) {
            return -1;
        }
        sim_optics o;
        sim_optics_level(it->noise, &o);
        if (sim_device_init(&c->simdev, &c->sc, &o, it->seed, inner, sizeof inner) != 0) {
            snprintf(err, errlen, "%s: %s", it->name, inner);
            return -1;
        }
        c->simulated = true;
        c->desc = malloc(sizeof *c->desc);
        sim_export_opts xo;
        sim_export_defaults(&xo);
        xo.seed = it->seed;
        pde_pattern std[64];
        int np = 0;
        sim_truth truth;
        if (c->desc == NULL ||
            pde_pattern_standard_set(c->sc.rig.projector.width, std, 64, &np) != 0 ||
            sim_truth_compute(&c->sc, xo.truth_resolution, 0, &truth) != 0 ||
            sim_export_describe(&c->sc, &xo, &truth, std, np, c->desc) != 0) {
            snprintf(err, errlen, "%s: the scene could not be described", it->name);
            free(c->desc);
            c->desc = NULL;
            capture_close(c);
            return -1;
        }
        snprintf(c->desc->dir, sizeof c->desc->dir, "sim:%s,noise=%d,seed=%llu%s", it->scene,
                 it->noise, (unsigned long long)it->seed, it->pose == 'b' ? " (tilted pose)" : "");
        c->dev.camera = sim_device_camera(&c->simdev);
        c->dev.projector = sim_device_projector(&c->simdev);
        c->dev.clock = sim_device_clock(&c->simdev);
        c->dev.rig = &c->sc.rig;
        c->dev.black_level = c->sc.sensor.black_level;
        c->dev.capture = c->desc;
    } else {
        char spec[4400];
        snprintf(spec, sizeof spec, "replay:%s", it->dir);
        if (hal_device_open(spec, &c->dev, &c->backend, inner, sizeof inner) != 0) {
            snprintf(err, errlen, "%s", inner);
            return -1;
        }
        const hal_capture *cap = c->dev.capture;
        size_t n = (size_t)cap->width * (size_t)cap->height;
        if (cap->truth_depth[0] != '\0') {
            c->truth_z = malloc(n * sizeof *c->truth_z);
            if (c->truth_z == NULL ||
                hal_capture_load_truth_depth(cap, c->truth_z, inner, sizeof inner) != 0) {
                free(c->truth_z);
                c->truth_z = NULL;
            }
        }
        /* the scene, for the lit mask and the trace: the capture's woundsim.json */
        char path[4500];
        snprintf(path, sizeof path, "%s/woundsim.json", it->dir);
        sim_scene_default(&c->sc);
        if (sim_scene_load(path, &c->sc, inner, sizeof inner) == 0 &&
            sim_scene_prepare(&c->sc, inner, sizeof inner) == 0) {
            c->have_scene = true;
        }
    }
    if (c->have_scene && scene_truth_maps(c, it->noise, err, errlen) != 0) {
        capture_close(c);
        return -1;
    }
    return 0;
}

/* ---- measurements ------------------------------------------------------------------------------ */

enum { M_AREA, M_VOL, M_VOLA, M_DEPTH, M_PERIM, M_LEN, M_WID, NM };
static const char *const metric_name[NM] = {
    "area error %",          "volume error % (wounds >= 1 mm deep)",
    "volume, wounds < 1 mm: |dV| / (0.05 mm x area)", "max depth error mm",
    "perimeter error %",     "length error mm",
    "width error mm"};
/* targets on |error| (median, worst); NAN: none */
static const double target_med[NM] = {1, 3, NAN, NAN, NAN, NAN, NAN};
static const double target_max[NM] = {2, 5, 1, 0.2, 2, 0.5, 0.5};

typedef struct result {
    bool ran;                /* attempted */
    bool ok;                 /* measured */
    bool gate_bypassed;      /* refused by the 50% validity gate, measured with the
                                valid fraction of the lit surface instead */
    char err[256];
    fw_report rep;
    double e[NM];            /* signed errors; NAN where not applicable */
    double ms;               /* fw_measure wall time */
    /* the lid against the true lid (the skin without the wound), over the pixels inside
     * the margin used: dZ = measured - true camera Z (> 0: the lid sits too deep) */
    bool have_lid;
    double lid_mean, lid_rms, lid_max;
    double lid_dv_pct;       /* the volume error the lid alone causes, % of the true volume:
                                sum over inside pixels of (z_true^3 - z_meas^3) / 3 per
                                pixel solid angle (the integral along camera rays) */
    double ring_rms;         /* the decoded Z against truth on the lid's skin ring */
    size_t ring_bad;         /* decoded ring pixels more than 0.5 mm off */
    size_t ring_nan;         /* ring pixels not decoded (before the firmware's hole filling) */
    size_t ring_in_wound;    /* ring pixels whose true surface is > 0.1 mm below the lid
                                (the ring lies on the wound's wall, not on skin) */
    size_t ring_n;
} result;

enum { R_OUTLINE, R_AUTO, R_JITTER, NRUNS };

typedef struct depth_stats {
    bool have;
    size_t lit, truth_finite, valid_lit, valid_truth, both;
    double rms, rms_skin, rms_wound, rms_inlier, p99, med_abs;
    size_t outliers;         /* |error| > 1 mm */
} depth_stats;

typedef struct item_result {
    item it;
    bool opened;
    char err[300];
    hal_truth_metrics truth;
    bool has_wound;
    double valid_fraction;   /* of the whole image (the firmware's gate) */
    double lit_valid_fraction;
    depth_stats depth;
    result r[NRUNS];
    double scan_s, total_s;
} item_result;

/* the signed errors of a measurement's figures against the truth's (both pde_metrics) */
static void errors_of(const pde_metrics *t, const pde_metrics *m, double *e)
{
    e[M_AREA] = 100.0 * (m->area_mm2 - t->area_mm2) / t->area_mm2;
    bool shallow = t->max_depth_mm < 1.0;
    e[M_VOL] = 100.0 * (m->volume_mm3 - t->volume_mm3) / t->volume_mm3;
    e[M_VOLA] = shallow ? fabs(m->volume_mm3 - t->volume_mm3) / (0.05 * t->area_mm2) : NAN;
    e[M_DEPTH] = m->max_depth_mm - t->max_depth_mm;
    e[M_PERIM] = 100.0 * (m->perimeter_mm - t->perimeter_mm) / t->perimeter_mm;
    e[M_LEN] = m->length_mm - t->length_mm;
    e[M_WID] = m->width_mm - t->width_mm;
}

/* a scan's per-pixel arrays, kept to restore before each measurement (fw_measure fills
 * holes in place) */
typedef struct scan_copy {
    pde_real *X, *Y, *Z, *sigma;
} scan_copy;

static int scan_save(const fw_scan *s, scan_copy *c)
{
    size_t n = (size_t)s->width * (size_t)s->height * sizeof(pde_real);
    c->X = malloc(n);
    c->Y = malloc(n);
    c->Z = malloc(n);
    c->sigma = malloc(n);
    if (!c->X || !c->Y || !c->Z || !c->sigma) {
        return -1;
    }
    memcpy(c->X, s->X, n);
    memcpy(c->Y, s->Y, n);
    memcpy(c->Z, s->Z, n);
    memcpy(c->sigma, s->sigma, n);
    return 0;
}

static void scan_restore(fw_scan *s, const scan_copy *c)
{
    size_t n = (size_t)s->width * (size_t)s->height * sizeof(pde_real);
    memcpy(s->X, c->X, n);
    memcpy(s->Y, c->Y, n);
    memcpy(s->Z, c->Z, n);
    memcpy(s->sigma, c->sigma, n);
}

static void scan_copy_free(scan_copy *c)
{
    free(c->X);
    free(c->Y);
    free(c->Z);
    free(c->sigma);
}

static int g_ring_px;          /* --ring-px: fw_measure_opts.ring_px for every measurement */
static const char *g_dump_dir; /* --dump DIR: per-measurement maps for a closer look */

/* --dump: DIR/NAME-RUN-lid_dz.pfm (measured - true lid Z inside the margin, NaN elsewhere;
 * the ring carries decoded - true Z) and DIR/NAME-RUN-mask.pgm (the measurement's mask). */
static void dump_maps(const char *name, const char *run, const fw_scan *s, const scan_copy *saved,
                      const capture *c, const fw_measurement *m)
{
    if (g_dump_dir == NULL || c->lid_z == NULL || m->mask == NULL) {
        return;
    }
    size_t n = (size_t)s->width * (size_t)s->height;
    float *dz = malloc(n * sizeof *dz);
    uint16_t *mk = malloc(n * sizeof *mk);
    if (dz != NULL && mk != NULL) {
        for (size_t k = 0; k < n; k++) {
            dz[k] = NAN;
            if (m->mask[k] == PDE_WOUND_INSIDE && m->lid_Z != NULL) {
                dz[k] = (float)(m->lid_Z[k] - c->lid_z[k]);
            } else if (m->mask[k] == PDE_WOUND_RING && c->truth_z != NULL) {
                dz[k] = (float)(saved->Z[k] - c->truth_z[k]);
            }
            mk[k] = m->mask[k] == PDE_WOUND_INSIDE ? 255 : m->mask[k] == PDE_WOUND_RING ? 128 : 0;
        }
        char path[4400];
        snprintf(path, sizeof path, "%s/%s-%s-lid_dz.pfm", g_dump_dir, name, run);
        hal_pfm_write(path, s->width, s->height, dz);
        snprintf(path, sizeof path, "%s/%s-%s-mask.pgm", g_dump_dir, name, run);
        hal_pgm_write(path, s->width, s->height, 255, mk);
    }
    free(dz);
    free(mk);
}

/* The lid and ring diagnostics of a measurement (see result). */
static void lid_of(const fw_scan *s, const scan_copy *saved, const capture *c,
                   const fw_measurement *m, const hal_truth_metrics *t, result *r)
{
    if (c->lid_z == NULL || m->mask == NULL || m->lid_Z == NULL) {
        return;
    }
    const pde_lens *cam = &s->rig.camera;
    double sa = 1.0 / ((double)cam->fx * (double)cam->fy); /* solid angle of a pixel on the axis */
    double sum = 0, ss = 0, mx = 0, dv = 0, rs = 0;
    size_t n = 0, nr = 0;
    for (int j = 0; j < s->height; j++) {
        for (int i = 0; i < s->width; i++) {
            size_t k = (size_t)j * (size_t)s->width + (size_t)i;
            double zt = c->lid_z[k];
            if (m->mask[k] == PDE_WOUND_RING) {
                r->ring_n++;
                double zm = saved->Z[k], zb = c->truth_z != NULL ? c->truth_z[k] : NAN;
                if (isfinite(zm) && isfinite(zb)) {
                    rs += (zm - zb) * (zm - zb);
                    nr++;
                    r->ring_bad += fabs(zm - zb) > 0.5;
                } else if (!isfinite(zm)) {
                    r->ring_nan++;
                }
                if (isfinite(zb) && isfinite(zt) && zb - zt > 0.1) {
                    r->ring_in_wound++;
                }
            }
            if (m->mask[k] != PDE_WOUND_INSIDE || !isfinite(zt) || !isfinite(m->lid_Z[k])) {
                continue;
            }
            double zm = m->lid_Z[k], d = zm - zt;
            sum += d;
            ss += d * d;
            mx = fabs(d) > mx ? fabs(d) : mx;
            double xn = (i - (double)cam->cx) / (double)cam->fx, yn = (j - (double)cam->cy) / (double)cam->fy;
            double c2 = 1.0 / (1.0 + xn * xn + yn * yn);
            dv += (zt * zt * zt - zm * zm * zm) / 3.0 * sa * c2 * sqrt(c2);
            n++;
        }
    }
    if (n == 0) {
        return;
    }
    r->have_lid = true;
    r->lid_mean = sum / (double)n;
    r->lid_rms = sqrt(ss / (double)n);
    r->lid_max = mx;
    r->lid_dv_pct = t->volume_mm3 > 0 ? 100.0 * dv / t->volume_mm3 : NAN;
    r->ring_rms = nr ? sqrt(rs / (double)nr) : NAN;
}

static void measure_one(fw_scan *s, const scan_copy *saved, const capture *c,
                        const fw_measure_opts *mo, double lit_valid, const char *name,
                        const char *run, result *r)
{
    const hal_capture *meta = c->dev.capture;
    memset(r, 0, sizeof *r);
    r->ran = true;
    scan_restore(s, saved);
    double vf = s->valid_fraction;
    fw_measurement m;
    double t0 = bench_now_s();
    int rc = fw_measure(s, meta, mo, &m, r->err, sizeof r->err);
    if (rc != 0 && vf < 0.5 && isfinite(lit_valid) && lit_valid >= 0.5) {
        /* the gate counts the whole image; a limb or heel fills only part of it. Measure
         * the rest of the pipeline anyway, and say so. */
        fw_measurement_free(&m);
        scan_restore(s, saved);
        s->valid_fraction = lit_valid;
        r->gate_bypassed = true;
        t0 = bench_now_s();
        rc = fw_measure(s, meta, mo, &m, r->err, sizeof r->err);
        s->valid_fraction = vf;
    }
    r->ms = 1e3 * (bench_now_s() - t0);
    if (rc == 0) {
        r->ok = true;
        r->rep = m.report;
        lid_of(s, saved, c, &m, &meta->truth, r);
        dump_maps(name, run, s, saved, c, &m);
    }
    fw_measurement_free(&m);
}

static void depth_of(const fw_scan *s, const capture *c, depth_stats *d)
{
    memset(d, 0, sizeof *d);
    if (c->truth_z == NULL) {
        return;
    }
    size_t n = (size_t)s->width * (size_t)s->height;
    double ss = 0, ss_skin = 0, ss_wound = 0, ss_in = 0;
    size_t n_skin = 0, n_wound = 0, n_in = 0;
    /* the |error| quantiles from a histogram of 1 um bins up to 100 mm */
    enum { NB = 100000 };
    uint32_t *hist = calloc(NB + 1, sizeof *hist);
    for (size_t k = 0; k < n; k++) {
        bool tf = isfinite(c->truth_z[k]);
        bool lit = c->lit != NULL ? c->lit[k] != 0 : tf;
        bool valid = isfinite(s->Z[k]);
        d->truth_finite += tf;
        d->lit += lit;
        d->valid_lit += lit && valid;
        d->valid_truth += tf && valid;
        if (!(tf && valid)) {
            continue;
        }
        double e = (double)s->Z[k] - (double)c->truth_z[k];
        d->both++;
        ss += e * e;
        if (c->wound != NULL && c->wound[k]) {
            ss_wound += e * e;
            n_wound++;
        } else {
            ss_skin += e * e;
            n_skin++;
        }
        if (fabs(e) > 1.0) {
            d->outliers++;
        } else {
            ss_in += e * e;
            n_in++;
        }
        if (hist != NULL) {
            double b = fabs(e) * 1000.0;
            hist[b < NB ? (size_t)b : NB]++;
        }
    }
    d->have = d->both > 0;
    d->rms = d->both ? sqrt(ss / (double)d->both) : NAN;
    d->rms_skin = n_skin ? sqrt(ss_skin / (double)n_skin) : NAN;
    d->rms_wound = n_wound ? sqrt(ss_wound / (double)n_wound) : NAN;
    d->rms_inlier = n_in ? sqrt(ss_in / (double)n_in) : NAN;
    d->p99 = d->med_abs = NAN;
    if (hist != NULL && d->both > 0) {
        size_t acc = 0;
        bool half = false;
        for (size_t b = 0; b <= NB; b++) {
            acc += hist[b];
            if (!half && 2 * acc >= d->both) {
                d->med_abs = (double)(b + 0.5) / 1000.0;
                half = true;
            }
            if (100 * acc >= 99 * d->both) {
                d->p99 = (double)(b + 0.5) / 1000.0;
                break;
            }
        }
    }
    free(hist);
}

/* Renders (or replays), scans and measures one capture. level2_extras: also the automatic
 * margin and the jittered trace. */

static void run_item(const item *it, bool extras, double jitter_mm, item_result *ir)
{
    memset(ir, 0, sizeof *ir);
    ir->it = *it;
    double t0 = bench_now_s();
    capture c;
    if (capture_open(&c, it, ir->err, sizeof ir->err) != 0) {
        ir->total_s = bench_now_s() - t0;
        return;
    }
    ir->opened = true;
    const hal_capture *meta = c.dev.capture;
    ir->truth = meta->truth;
    ir->has_wound = meta->has_truth_metrics && meta->truth.area_mm2 > 0 && meta->outline_n > 0;
    fw_scan s;
    fw_scan_opts so = fw_scan_defaults();
    if (fw_scan_run(&c.dev, &so, &s, ir->err, sizeof ir->err) != 0) {
        /* a scan that fails counts against every measurement of the capture */
        for (int k = 0; ir->has_wound && k < (extras ? NRUNS : 1); k++) {
            ir->r[k].ran = true;
            snprintf(ir->r[k].err, sizeof ir->r[k].err, "scan: %s", ir->err);
        }
        capture_close(&c);
        ir->total_s = bench_now_s() - t0;
        return;
    }
    ir->scan_s = bench_now_s() - t0;
    ir->valid_fraction = s.valid_fraction;
    depth_of(&s, &c, &ir->depth);
    ir->lit_valid_fraction = ir->depth.lit ? (double)ir->depth.valid_lit / (double)ir->depth.lit : NAN;
    if (ir->has_wound) {
        scan_copy saved;
        memset(&saved, 0, sizeof saved);
        if (scan_save(&s, &saved) != 0) {
            snprintf(ir->err, sizeof ir->err, "out of memory");
        } else {
            fw_measure_opts mo = fw_measure_defaults();
            mo.ring_px = g_ring_px;
            measure_one(&s, &saved, &c, &mo, ir->lit_valid_fraction, it->name, "outline", &ir->r[R_OUTLINE]);
            if (extras) {
                mo.auto_margin = true;
                measure_one(&s, &saved, &c, &mo, ir->lit_valid_fraction, it->name, "auto", &ir->r[R_AUTO]);
                mo.auto_margin = false;
                if (c.have_scene) {
                    /* the trace `jitter=MM` gives: sim_export_describe's outline seed */
                    int no = meta->outline_n;
                    double(*px)[2] = malloc(sizeof(double[2]) * (size_t)no);
                    if (px != NULL) {
                        sim_outline_px(&c.sc, jitter_mm, sim_rng_derive(it->seed, 11), no, px);
                        mo.outline = &px[0][0];
                        mo.outline_n = no;
                        measure_one(&s, &saved, &c, &mo, ir->lit_valid_fraction, it->name, "trace",
                                    &ir->r[R_JITTER]);
                        free(px);
                    }
                }
            }
            for (int k = 0; k < NRUNS; k++) {
                if (ir->r[k].ok) {
                    errors_of(&ir->truth, &ir->r[k].rep.m, ir->r[k].e);
                }
            }
        }
        scan_copy_free(&saved);
    }
    fw_scan_free(&s);
    capture_close(&c);
    ir->total_s = bench_now_s() - t0;
}

/* ---- the report ---------------------------------------------------------------------------------- */

static const char *pose_name(char p)
{
    return p == 'b' ? "tilted" : "facing";
}

static void cell_num(char *cell, double v, int prec, bool sign)
{
    if (!isfinite(v)) {
        cellf(cell, "-");
    } else {
        cellf(cell, sign ? "%+.*f" : "%.*f", prec, v);
    }
}

static const int metric_prec[NM] = {2, 2, 2, 2, 2, 2, 2};

/* Marks an error beyond its worst-case target with '!'. */
static void cell_err(char *cell, int k, double v)
{
    cell_num(cell, v, metric_prec[k], k != M_VOLA);
    double lim = target_max[k];
    bool over = isfinite(v) && isfinite(lim) && fabs(v) > lim;
    if (k == M_VOL && isfinite(v)) {
        over = false; /* judged per wound depth below (shallow wounds use dV/(0.05A)) */
    }
    if (over) {
        size_t l = strlen(cell);
        if (l + 1 < CELL) {
            cell[l] = '!';
            cell[l + 1] = '\0';
        }
    }
}

static void error_table(const item_result *irs, int n, int run, const char *title, FILE *md,
                        const char *note)
{
    static const char *const heads[] = {"capture", "lvl", "pose", "area %",  "vol %",  "dV/(0.05A)",
                                        "maxd mm", "perim %", "len mm", "wid mm", "valid %", "status",
                                        NULL};
    table t;
    tab_init(&t, title, heads);
    for (int i = 0; i < n; i++) {
        const item_result *ir = &irs[i];
        const result *r = &ir->r[run];
        if (!ir->has_wound || !r->ran) {
            continue;
        }
        char(*row)[CELL] = tab_row(&t);
        cellf(row[0], "%s", ir->it.scene);
        cellf(row[1], "%d", ir->it.noise);
        cellf(row[2], "%s", pose_name(ir->it.pose));
        if (r->ok) {
            for (int k = 0; k < NM; k++) {
                cell_err(row[3 + k], k, r->e[k]);
            }
            bool shallow = ir->truth.max_depth_mm < 1.0;
            if (!shallow && fabs(r->e[M_VOL]) > target_max[M_VOL]) {
                size_t l = strlen(row[4]);
                row[4][l] = '!';
                row[4][l + 1] = '\0';
            }
            cellf(row[10], "%.1f", 100.0 * ir->valid_fraction);
            cellf(row[11], r->gate_bypassed ? "gate*" : "ok");
        } else {
            for (int k = 0; k < NM; k++) {
                cellf(row[3 + k], "-");
            }
            cellf(row[10], "%.1f", 100.0 * ir->valid_fraction);
            cellf(row[11], "refused");
            tab_note(&t, "%s (level %d, %s) refused: %s\n", ir->it.scene, ir->it.noise,
                     pose_name(ir->it.pose), r->err);
        }
    }
    tab_note(&t, "%s", note);
    tab_emit(&t, md);
}

/* The summary of one run kind over items of one noise level: median and worst |error|. */
static void summary_table(const item_result *irs, int n, int run, int level, const char *title,
                          FILE *md)
{
    static const char *const heads[] = {"metric", "n", "median |err|", "worst |err|", "worst at",
                                        "target", "meets", NULL};
    table t;
    tab_init(&t, title, heads);
    int refused = 0, bypassed = 0, total = 0;
    for (int k = 0; k < NM; k++) {
        double v[128];
        int m = 0;
        double worst = -1;
        const char *worst_at = "-";
        char worst_buf[96] = "-";
        for (int i = 0; i < n; i++) {
            const item_result *ir = &irs[i];
            const result *r = &ir->r[run];
            if (!ir->has_wound || !r->ran || ir->it.noise != level || m == 128) {
                continue;
            }
            if (k == 0) {
                total++;
                refused += !r->ok;
                bypassed += r->ok && r->gate_bypassed;
            }
            if (!r->ok) {
                continue;
            }
            bool shallow = ir->truth.max_depth_mm < 1.0;
            if (k == M_VOL && shallow) {
                continue;
            }
            double a = fabs(r->e[k]);
            if (!isfinite(a)) {
                continue;
            }
            v[m++] = a;
            if (a > worst) {
                worst = a;
                snprintf(worst_buf, sizeof worst_buf, "%s %s", ir->it.scene, pose_name(ir->it.pose));
                worst_at = worst_buf;
            }
        }
        char(*row)[CELL] = tab_row(&t);
        cellf(row[0], "%s", metric_name[k]);
        cellf(row[1], "%d", m);
        double med = bench_median(v, m);
        cell_num(row[2], med, metric_prec[k], false);
        cell_num(row[3], m ? worst : NAN, metric_prec[k], false);
        cellf(row[4], "%s", worst_at);
        bool hm = isfinite(target_med[k]), hx = isfinite(target_max[k]);
        if (hm && hx) {
            cellf(row[5], "<= %g median, <= %g worst", target_med[k], target_max[k]);
        } else if (hx) {
            cellf(row[5], "<= %g", target_max[k]);
        } else {
            cellf(row[5], "-");
        }
        bool meets = m > 0 && (!hm || med <= target_med[k]) && (!hx || worst <= target_max[k]);
        cellf(row[6], m == 0 ? "-" : meets ? "yes" : "NO");
    }
    tab_note(&t, "%d captures at level %d; %d refused by the pipeline (not in the figures)%s", total,
             level, refused, refused ? " - see the table above" : "");
    if (bypassed) {
        tab_note(&t, "; %d measured only with the 50%% validity gate bypassed (gate*)", bypassed);
    }
    tab_note(&t, ".");
    tab_emit(&t, md);
}

static void ruler_table(const item_result *irs, int n, FILE *md)
{
    static const char *const heads[] = {"scene", "pose", "area mm2", "LxW %", "ellipse %",
                                        "volume mm3", "Kundin %", "WoundScan area %",
                                        "WoundScan vol %", NULL};
    table t;
    tab_init(&t, "Ruler methods from the true length, width and depth, against the true area and volume",
             heads);
    double lxw[64], ell[64], kun[64];
    int m = 0;
    for (int i = 0; i < n; i++) {
        const item_result *ir = &irs[i];
        if (!ir->has_wound || ir->it.noise != 2 || m == 64) {
            continue;
        }
        const pde_metrics *tr = &ir->truth;
        pde_real ruler[3]; /* from the true length, width and depth: a perfect ruler */
        pde_wound_ruler(tr->length_mm, tr->width_mm, tr->max_depth_mm, ruler);
        lxw[m] = 100.0 * (ruler[0] - tr->area_mm2) / tr->area_mm2;
        ell[m] = 100.0 * (ruler[1] - tr->area_mm2) / tr->area_mm2;
        kun[m] = 100.0 * (ruler[2] - tr->volume_mm3) / tr->volume_mm3;
        char(*row)[CELL] = tab_row(&t);
        cellf(row[0], "%s", ir->it.scene);
        cellf(row[1], "%s", pose_name(ir->it.pose));
        cellf(row[2], "%.1f", tr->area_mm2);
        cellf(row[3], "%+.1f", lxw[m]);
        cellf(row[4], "%+.1f", ell[m]);
        cellf(row[5], "%.1f", tr->volume_mm3);
        cellf(row[6], "%+.1f", kun[m]);
        const result *r = &ir->r[R_OUTLINE];
        cell_num(row[7], r->ok ? r->e[M_AREA] : NAN, 2, true);
        cell_num(row[8], r->ok ? r->e[M_VOL] : NAN, 2, true);
        m++;
    }
    double a[64];
    char(*row)[CELL] = tab_row(&t);
    cellf(row[0], "median |err|");
    for (int k = 0; k < 3; k++) {
        double *src = k == 0 ? lxw : k == 1 ? ell : kun;
        for (int i = 0; i < m; i++) {
            a[i] = fabs(src[i]);
        }
        cell_num(row[k == 2 ? 6 : 3 + k], bench_median(a, m), 1, false);
    }
    row = tab_row(&t);
    cellf(row[0], "worst |err|");
    for (int k = 0; k < 3; k++) {
        double *src = k == 0 ? lxw : k == 1 ? ell : kun;
        double w = 0;
        for (int i = 0; i < m; i++) {
            w = fabs(src[i]) > w ? fabs(src[i]) : w;
        }
        cell_num(row[k == 2 ? 6 : 3 + k], m ? w : NAN, 1, false);
    }
    tab_note(&t, "Level-2 captures. LxW = length x width, ellipse = pi/4 LxW, Kundin = 0.327 LxW x max "
                 "depth, each from the true values (a perfect ruler); WoundScan columns: the true-outline "
                 "measurement of the same capture.");
    tab_emit(&t, md);
}

static void lid_table(const item_result *irs, int n, FILE *md)
{
    static const char *const heads[] = {"capture", "lvl", "pose", "margin", "vol %", "lid part %",
                                        "rest %", "lid dZ mean", "lid dZ RMS", "lid |dZ| max",
                                        "ring RMS", "ring off %", "ring NaN %", "ring in wound %", NULL};
    static const char *const runs[NRUNS] = {"outline", "auto", "trace"};
    table t;
    tab_init(&t, "Where the volume error comes from: the lid against the true lid", heads);
    for (int i = 0; i < n; i++) {
        const item_result *ir = &irs[i];
        for (int k = 0; k < NRUNS; k++) {
            const result *r = &ir->r[k];
            if (!ir->has_wound || !r->ok || !r->have_lid) {
                continue;
            }
            char(*row)[CELL] = tab_row(&t);
            cellf(row[0], "%s", ir->it.scene);
            cellf(row[1], "%d", ir->it.noise);
            cellf(row[2], "%s", pose_name(ir->it.pose));
            cellf(row[3], "%s", runs[k]);
            cell_num(row[4], r->e[M_VOL], 2, true);
            cell_num(row[5], r->lid_dv_pct, 2, true);
            cell_num(row[6], r->e[M_VOL] - r->lid_dv_pct, 2, true);
            cell_num(row[7], r->lid_mean, 3, true);
            cell_num(row[8], r->lid_rms, 3, false);
            cell_num(row[9], r->lid_max, 2, false);
            cell_num(row[10], r->ring_rms, 3, false);
            cell_num(row[11], r->ring_n ? 100.0 * (double)r->ring_bad / (double)r->ring_n : NAN, 1, false);
            cell_num(row[12], r->ring_n ? 100.0 * (double)r->ring_nan / (double)r->ring_n : NAN, 1, false);
            cell_num(row[13], r->ring_n ? 100.0 * (double)r->ring_in_wound / (double)r->ring_n : NAN, 1, false);
        }
    }
    tab_note(&t, "The true lid is host-sim's skin with the wound taken away (same surface and pose). "
                 "dZ = measured - true lid camera Z over the pixels inside the margin used (> 0: the lid "
                 "sits too deep, which removes volume). lid part = the volume error the lid alone makes "
                 "(integral along camera rays of the lid's displacement), in %% of the true volume; rest = "
                 "vol %% - lid part (the bed, the margin's pixels, the quadrature). ring = the skin ring the "
                 "lid is clamped on: RMS of the decoded Z against truth there, the share of its decoded pixels "
                 "more than 0.5 mm off, the share not decoded (before the firmware fills holes); ring in wound = the share of the ring whose true "
                 "surface lies more than 0.1 mm below the true lid (the ring is on the wound's wall).");
    tab_emit(&t, md);
}

static void depth_table(const item_result *irs, int n, FILE *md)
{
    static const char *const heads[] = {"capture", "lvl", "pose", "lit px", "valid % lit", "valid % truth",
                                        "RMS mm", "RMS skin", "RMS wound", "RMS |e|<1", "median |e|",
                                        "p99 |e|", ">1 mm px", NULL};
    table t;
    tab_init(&t, "Depth: the scan's camera Z against truth_depth over pixels valid in both", heads);
    for (int i = 0; i < n; i++) {
        const item_result *ir = &irs[i];
        if (!ir->opened || !ir->depth.have) {
            continue;
        }
        const depth_stats *d = &ir->depth;
        char(*row)[CELL] = tab_row(&t);
        cellf(row[0], "%s", ir->it.scene);
        cellf(row[1], "%d", ir->it.noise);
        cellf(row[2], "%s", pose_name(ir->it.pose));
        cellf(row[3], "%zu", d->lit);
        cellf(row[4], "%.2f%s", 100.0 * (double)d->valid_lit / (double)d->lit,
              (double)d->valid_lit < 0.98 * (double)d->lit ? "!" : "");
        cellf(row[5], "%.2f", 100.0 * (double)d->valid_truth / (double)d->truth_finite);
        cellf(row[6], "%.3f%s", d->rms,
              strcmp(ir->it.scene, "plane") == 0 && ir->it.noise == 2 && d->rms > 0.1 ? "!" : "");
        cell_num(row[7], d->rms_skin, 3, false);
        cell_num(row[8], d->rms_wound, 3, false);
        cell_num(row[9], d->rms_inlier, 3, false);
        cell_num(row[10], d->med_abs, 3, false);
        cell_num(row[11], d->p99, 3, false);
        cellf(row[12], "%zu", d->outliers);
    }
    tab_note(&t, "lit = the ray hits tissue that faces the projector, outside its shadow and inside its image (host-sim's geometry at the nominal "
                 "pose: the decodable surface); valid %% truth = of every pixel with a finite true depth. "
                 "Targets (issue 5): RMS <= 0.1 mm on plane at level 2, valid >= 98%% of the lit surface "
                 "('!' marks a miss). At level 3 the frames move about the nominal pose (0.3 mm RMS "
                 "tremor), so part of the error there is motion. Raw triangulation, before hole filling.");
    tab_emit(&t, md);
}

typedef struct repeat_stats {
    int n, ok;
    double area[64], vol[64], depth[64];
    char first_err[256];
    hal_truth_metrics truth;
    double seconds;
} repeat_stats;

static void mean_sd(const double *v, int n, double *mean, double *sd)
{
    double s = 0, ss = 0;
    for (int i = 0; i < n; i++) {
        s += v[i];
    }
    *mean = n ? s / n : NAN;
    for (int i = 0; i < n; i++) {
        ss += (v[i] - *mean) * (v[i] - *mean);
    }
    *sd = n > 1 ? sqrt(ss / (n - 1)) : NAN;
}

static void repeat_table(const repeat_stats *rs, const char *scene, FILE *md)
{
    static const char *const heads[] = {"quantity", "captures", "truth", "mean", "sd", "CV %",
                                        "mean err %", "target CV", "meets", NULL};
    table t;
    char title[160];
    snprintf(title, sizeof title, "Repeatability: %s, level 3 (tremor 0.3 mm, gamma error 10%%), facing, "
                                  "true outline, %d noise/tremor seeds", scene, rs->n);
    tab_init(&t, title, heads);
    for (int q = 0; q < 3; q++) {
        const double *v = q == 0 ? rs->area : q == 1 ? rs->vol : rs->depth;
        double tr = q == 0 ? rs->truth.area_mm2 : q == 1 ? rs->truth.volume_mm3 : rs->truth.max_depth_mm;
        double mean, sd;
        mean_sd(v, rs->ok, &mean, &sd);
        char(*row)[CELL] = tab_row(&t);
        cellf(row[0], q == 0 ? "area mm2" : q == 1 ? "volume mm3" : "max depth mm");
        cellf(row[1], "%d", rs->ok);
        cellf(row[2], q == 2 ? "%.2f" : "%.1f", tr);
        cellf(row[3], q == 2 ? "%.3f" : "%.2f", mean);
        cellf(row[4], q == 2 ? "%.3f" : "%.2f", sd);
        cell_num(row[5], 100.0 * sd / mean, 2, false);
        cell_num(row[6], 100.0 * (mean - tr) / tr, 2, true);
        double target = q == 0 ? 0.5 : q == 1 ? 2.0 : NAN;
        if (isfinite(target)) {
            cellf(row[7], "<= %g%%", target);
            cellf(row[8], rs->ok > 1 && 100.0 * sd / mean <= target ? "yes" : "NO");
        } else {
            cellf(row[7], "-");
            cellf(row[8], "-");
        }
    }
    if (rs->ok < rs->n) {
        tab_note(&t, "%d of %d captures refused: %s. ", rs->n - rs->ok, rs->n, rs->first_err);
    }
    tab_note(&t, "Different seeds give different sensor noise and hand tremor; the wound and its nominal "
                 "pose stay the same.");
    tab_emit(&t, md);
}

/* The repeatability run's captures: one wound, level 3, facing, its own noise seeds. */
static int repeat_items(const char *scene, int count, uint64_t seed, item *items)
{
    for (int k = 0; k < count; k++) {
        item *it = &items[k];
        memset(it, 0, sizeof *it);
        snprintf(it->scene, sizeof it->scene, "%s", scene);
        snprintf(it->name, sizeof it->name, "repeat-%s-%02d", scene, k);
        it->noise = 3;
        it->pose = 'a';
        it->seed = seed * 1000u + 500u + (uint64_t)k;
    }
    return count;
}

static void repeat_collect(const item_result *irs, int n, double seconds, repeat_stats *rs)
{
    memset(rs, 0, sizeof *rs);
    for (int k = 0; k < n && k < 64; k++) {
        const item_result *ir = &irs[k];
        const result *r = &ir->r[R_OUTLINE];
        rs->n++;
        rs->truth = ir->truth;
        if (ir->opened && r->ok) {
            rs->area[rs->ok] = r->rep.m.area_mm2;
            rs->vol[rs->ok] = r->rep.m.volume_mm3;
            rs->depth[rs->ok] = r->rep.m.max_depth_mm;
            rs->ok++;
        } else if (rs->first_err[0] == '\0') {
            snprintf(rs->first_err, sizeof rs->first_err, "%s", r->ran ? r->err : ir->err);
        }
    }
    rs->seconds = seconds;
}

/* Runs jobs[0..n) (level-2 items also with the automatic margin and the trace) on
 * `workers` processes, each taking every workers-th job; results come back through a
 * temporary file per worker. */
static int run_all(const item *jobs, int n, int workers, double jitter, item_result *out)
{
    if (workers <= 1 || n < 2) {
        for (int i = 0; i < n; i++) {
            run_item(&jobs[i], jobs[i].noise == 2, jitter, &out[i]);
            fprintf(stderr, "accuracy: %s: %s%.1f s\n", jobs[i].name, out[i].opened ? "" : out[i].err,
                    out[i].total_s);
        }
        return 0;
    }
    FILE *tmp[16];
    pid_t pid[16];
    for (int w = 0; w < workers; w++) {
        tmp[w] = tmpfile();
        if (tmp[w] == NULL) {
            fprintf(stderr, "accuracy: cannot make a temporary file\n");
            return -1;
        }
        fflush(stdout);
        fflush(stderr);
        pid[w] = fork();
        if (pid[w] < 0) {
            fprintf(stderr, "accuracy: fork failed\n");
            return -1;
        }
        if (pid[w] == 0) {
            item_result *ir = malloc(sizeof *ir);
            for (int i = w; ir != NULL && i < n; i += workers) {
                run_item(&jobs[i], jobs[i].noise == 2, jitter, ir);
                fprintf(stderr, "accuracy: %s: %s%.1f s\n", jobs[i].name, ir->opened ? "" : ir->err,
                        ir->total_s);
                if (fwrite(ir, sizeof *ir, 1, tmp[w]) != 1) {
                    _exit(1);
                }
            }
            _exit(ir != NULL && fflush(tmp[w]) == 0 ? 0 : 1);
        }
    }
    int rc = 0;
    for (int w = 0; w < workers; w++) {
        int st = 0;
        waitpid(pid[w], &st, 0);
        rewind(tmp[w]);
        for (int i = w; i < n; i += workers) {
            /* the results hold pointers only to string constants of this program (the
             * report's warnings), the same in parent and child */
            if (fread(&out[i], sizeof out[i], 1, tmp[w]) != 1) {
                fprintf(stderr, "accuracy: worker %d ended early (status %d)\n", w, st);
                rc = -1;
                break;
            }
        }
        fclose(tmp[w]);
    }
    return rc;
}

static void timing_table(const item_result *irs, int n, FILE *md)
{
    static const char *const heads[] = {"capture", "lvl", "pose", "render+scan s", "measure ms",
                                        "auto ms", "jitter ms", "total s", NULL};
    table t;
    tab_init(&t, "Run time per capture (wall clock, this machine; not the benchmark)", heads);
    for (int i = 0; i < n; i++) {
        const item_result *ir = &irs[i];
        char(*row)[CELL] = tab_row(&t);
        cellf(row[0], "%s", ir->it.scene);
        cellf(row[1], "%d", ir->it.noise);
        cellf(row[2], "%s", pose_name(ir->it.pose));
        cellf(row[3], "%.2f", ir->scan_s);
        for (int k = 0; k < NRUNS; k++) {
            cell_num(row[4 + k], ir->r[k].ran ? ir->r[k].ms : NAN, 0, false);
        }
        cellf(row[7], "%.2f", ir->total_s);
    }
    tab_emit(&t, md);
}

/* ---- main ------------------------------------------------------------------------------------------ */

static int usage_error(const char *what, const char *arg)
{
    fprintf(stderr, "accuracy: %s '%s' (accuracy --help)\n", what, arg);
    return 2;
}


/* ---- PDE templates (issue 16) on the template library's test set ---------------------- */

#define TM_FIG 6 /* template area, ellipse, template volume, Kundin, Kundin refit, perimeter */

static double worst_abs(const double *v, int n)
{
    double w = 0;
    for (int i = 0; i < n; i++) {
        w = fabs(v[i]) > w ? fabs(v[i]) : w;
    }
    return n ? w : NAN;
}

static double median_abs(const double *v, int n)
{
    double *a = malloc((size_t)(n > 0 ? n : 1) * sizeof *a);
    if (a == NULL) {
        return NAN;
    }
    for (int i = 0; i < n; i++) {
        a[i] = fabs(v[i]);
    }
    double m = bench_median(a, n);
    free(a);
    return m;
}

/* Kundin's constant refitted on the training set: the geometric mean of V / (L W D) */
static int kundin_refit(int ntrain, double *c)
{
    double s = 0;
    int m = 0;
    for (int mg = 0; mg < SIM_LIB_MARGINS; mg++) {
        for (int b = 0; b < SIM_LIB_BEDS; b++) {
            for (int i = 0; i < ntrain; i++) {
                sim_scene sc;
                sim_truth t;
                if (sim_lib_truth(SIM_LIB_TRAIN, mg, b, i, 2, &sc, NULL, &t) != 0) {
                    return -1;
                }
                s += log(t.m.volume_mm3 / (t.m.length_mm * t.m.width_mm * t.m.max_depth_mm));
                m++;
            }
        }
    }
    *c = exp(s / m);
    return 0;
}

/* the named scenes (the ruler table's), each as its template class */
static int template_named_rows(double kc, void *work, size_t bytes, FILE *md)
{
    static const char *const heads[] = {"scene", "class", "area mm2", "tmpl area %", "ellipse %",
                                        "volume mm3", "tmpl vol %", "Kundin %", "refit %", NULL};
    table t;
    tab_init(&t, "Templates (issue 16) on the named scenes, from their true L, W, D", heads);
    double e[5][16];
    int m = 0;
    for (int i = 0; i < sim_scene_builtin_count() && m < 16; i++) {
        sim_scene sc;
        sim_lib_wound w;
        sim_truth tr;
        char err[160];
        if (sim_scene_builtin(sim_scene_builtin_name(i), &sc) != 0 || sim_scene_prepare(&sc, err, sizeof err) != 0 ||
            sim_lib_classify(&sc, &w) != 0) {
            continue;
        }
        if (sim_truth_compute(&sc, SIM_TRUTH_RES_DEFAULT, 0, &tr) != 0) {
            return -1;
        }
        pde_template_input in;
        pde_template tp;
        sim_lib_template_input(&w, &tr, &in);
        int err2 = pde_template_build(&in, NULL, work, bytes, &tp);
        if (err2 != 0) {
            fprintf(stderr, "accuracy: template of %s: %s\n", sc.name, pde_strerror(err2));
            return -1;
        }
        const pde_metrics *q = &tr.m;
        double lwd = q->length_mm * q->width_mm * q->max_depth_mm;
        e[0][m] = 100 * (tp.area_mm2 - q->area_mm2) / q->area_mm2;
        e[1][m] = 100 * (0.25 * M_PI * q->length_mm * q->width_mm - q->area_mm2) / q->area_mm2;
        e[2][m] = 100 * (tp.volume_mm3 - q->volume_mm3) / q->volume_mm3;
        e[3][m] = 100 * (0.327 * lwd - q->volume_mm3) / q->volume_mm3;
        e[4][m] = 100 * (kc * lwd - q->volume_mm3) / q->volume_mm3;
        char(*row)[CELL] = tab_row(&t);
        cellf(row[0], "%s", sc.name);
        cellf(row[1], "%s %s%s", sim_lib_margin_name(w.margin), sim_lib_bed_name(w.bed),
              w.limb_radius_mm > 0 ? " limb" : "");
        cellf(row[2], "%.1f", q->area_mm2);
        cellf(row[3], "%+.1f", e[0][m]);
        cellf(row[4], "%+.1f", e[1][m]);
        cellf(row[5], "%.1f", q->volume_mm3);
        cellf(row[6], "%+.1f", e[2][m]);
        cellf(row[7], "%+.1f", e[3][m]);
        cellf(row[8], "%+.1f", e[4][m]);
        m++;
    }
    static const int at[5] = {3, 4, 6, 7, 8};
    for (int pass = 0; pass < 2; pass++) {
        char(*row)[CELL] = tab_row(&t);
        cellf(row[0], pass ? "worst |err|" : "median |err|");
        for (int f = 0; f < 5; f++) {
            cell_num(row[at[f]], pass ? worst_abs(e[f], m) : median_abs(e[f], m), 1, false);
        }
    }
    tab_note(&t, "The named scenes are not in the library (neither set); granulation and the heel's double "
                 "curvature are outside the template classes (granulating: an abrasion here; the heel: a "
                 "limb of its radius across). Truth at host-sim's default resolution.");
    tab_emit(&t, md);
    return 0;
}

static int template_rows(int ntest, FILE *md)
{
    static const char *const heads[] = {"class", "n", "tmpl area %", "worst", "ellipse %", "worst",
                                        "tmpl vol %", "worst", "Kundin %", "worst", "refit %",
                                        "worst", "tmpl perim %", "in 2 sd %", NULL};
    const int ntrain = 24; /* what tools/templatefit fits on (its default) */
    double kc;
    if (kundin_refit(ntrain, &kc) != 0) {
        fprintf(stderr, "accuracy: the template library's training set has no truth\n");
        return -1;
    }
    int nall = ntest * SIM_LIB_MARGINS * SIM_LIB_BEDS;
    double *e = malloc((size_t)nall * TM_FIG * sizeof *e);
    int *in2 = calloc((size_t)nall, sizeof *in2);
    size_t bytes = pde_template_workspace_size();
    void *work = malloc(bytes);
    if (e == NULL || in2 == NULL || work == NULL) {
        free(e);
        free(in2);
        free(work);
        return -1;
    }
    table t;
    tab_init(&t, "Templates (issue 16): figures from the true L, W, D on the template library's test set", heads);
    int k = 0, rc = 0;
    for (int mg = 0; mg < SIM_LIB_MARGINS && rc == 0; mg++) {
        for (int b = 0; b < SIM_LIB_BEDS && rc == 0; b++) {
            int k0 = k;
            for (int i = 0; i < ntest; i++) {
                sim_scene sc;
                sim_lib_wound w;
                sim_truth tr;
                pde_template_input in;
                pde_template tp;
                if (sim_lib_truth(SIM_LIB_TEST, mg, b, i, 2, &sc, &w, &tr) != 0) {
                    rc = -1;
                    break;
                }
                sim_lib_template_input(&w, &tr, &in);
                int err = pde_template_build(&in, NULL, work, bytes, &tp);
                if (err != 0) {
                    fprintf(stderr, "accuracy: template of %s: %s\n", sc.name, pde_strerror(err));
                    rc = -1;
                    break;
                }
                const pde_metrics *m = &tr.m;
                double lwd = m->length_mm * m->width_mm * m->max_depth_mm;
                double *r = e + (size_t)k * TM_FIG;
                r[0] = 100 * (tp.area_mm2 - m->area_mm2) / m->area_mm2;
                r[1] = 100 * (0.25 * M_PI * m->length_mm * m->width_mm - m->area_mm2) / m->area_mm2;
                r[2] = 100 * (tp.volume_mm3 - m->volume_mm3) / m->volume_mm3;
                r[3] = 100 * (0.327 * lwd - m->volume_mm3) / m->volume_mm3;
                r[4] = 100 * (kc * lwd - m->volume_mm3) / m->volume_mm3;
                r[5] = 100 * (tp.perimeter_mm - m->perimeter_mm) / m->perimeter_mm;
                in2[k] = fabs(tp.area_mm2 - m->area_mm2) <= 2 * tp.area_sd_mm2 &&
                         fabs(tp.volume_mm3 - m->volume_mm3) <= 2 * tp.volume_sd_mm3;
                k++;
            }
            if (rc != 0) {
                break;
            }
            for (int pass = 0; pass < 2; pass++) {
                int from = pass == 0 ? k0 : 0, cnt = pass == 0 ? k - k0 : k;
                if (pass == 1 && (mg != SIM_LIB_MARGINS - 1 || b != SIM_LIB_BEDS - 1)) {
                    continue;
                }
                double col[TM_FIG][512];
                int ok2 = 0;
                for (int i = 0; i < cnt && i < 512; i++) {
                    for (int f = 0; f < TM_FIG; f++) {
                        col[f][i] = e[(size_t)(from + i) * TM_FIG + f];
                    }
                    ok2 += in2[from + i];
                }
                cnt = cnt < 512 ? cnt : 512;
                char(*row)[CELL] = tab_row(&t);
                if (pass == 0) {
                    cellf(row[0], "%s %s", sim_lib_margin_name(mg), sim_lib_bed_name(b));
                } else {
                    cellf(row[0], "all");
                }
                cellf(row[1], "%d", cnt);
                static const int at[TM_FIG] = {2, 4, 6, 8, 10, 12};
                for (int f = 0; f < TM_FIG; f++) {
                    cell_num(row[at[f]], median_abs(col[f], cnt), 1, false);
                    if (f < 5) {
                        cell_num(row[at[f] + 1], worst_abs(col[f], cnt), 1, false);
                    }
                }
                cellf(row[13], "%.0f", 100.0 * ok2 / (cnt ? cnt : 1));
            }
        }
    }
    if (rc == 0) {
        tab_note(&t, "Median and worst |error| in %% against host-sim's truth. %d test wounds per class "
                     "(seeds apart from the %d training wounds per class tools/templatefit fits on). tmpl = "
                     "pdecore/template from the true length, width, max depth, class, roughness and limb "
                     "radius; ellipse = pi/4 L W; Kundin = 0.327 L W D; refit = Kundin's form with its "
                     "constant refitted on the training set (%.4f, the geometric mean of V / (L W D)); "
                     "in 2 sd = share of wounds whose true area and volume are both within 2 sd of the "
                     "template's.",
                 ntest, ntrain, kc);
        tab_emit(&t, md);
        rc = template_named_rows(kc, work, bytes, md);
    }
    free(e);
    free(in2);
    free(work);
    return rc;
}

int main(int argc, char **argv)
{
    bool quick = false;
    const char *suite = NULL, *mdpath = NULL, *repeat_scene = "limb-ulcer";
    const char *only[32];
    int nonly = 0, repeat = -1, jobs = 1;
    double jitter = 0.2;
    uint64_t seed = 1;
    bool templates_only = false;
    int template_test = 12;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        bool has = i + 1 < argc;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage_text, stdout);
            return 0;
        } else if (strcmp(a, "--quick") == 0) {
            quick = true;
        } else if (strcmp(a, "--suite") == 0 && has) {
            suite = argv[++i];
        } else if (strcmp(a, "--markdown") == 0 && has) {
            mdpath = argv[++i];
        } else if (strcmp(a, "--scene") == 0 && has) {
            if (nonly == 32) {
                return usage_error("too many --scene", argv[i + 1]);
            }
            only[nonly++] = argv[++i];
        } else if (strcmp(a, "--repeat-scene") == 0 && has) {
            repeat_scene = argv[++i];
        } else if (strcmp(a, "--repeat") == 0 && has) {
            char *end;
            long v = strtol(argv[++i], &end, 10);
            if (*end || v < 0 || v > 64) {
                return usage_error("--repeat: expected 0..64, got", argv[i]);
            }
            repeat = (int)v;
        } else if (strcmp(a, "--jitter") == 0 && has) {
            char *end;
            jitter = strtod(argv[++i], &end);
            if (*end || !(jitter >= 0 && jitter <= 10)) {
                return usage_error("--jitter: expected 0..10 mm, got", argv[i]);
            }
        } else if (strcmp(a, "--jobs") == 0 && has) {
            char *end;
            long v = strtol(argv[++i], &end, 10);
            if (*end || v < 1 || v > 16) {
                return usage_error("--jobs: expected 1..16, got", argv[i]);
            }
            jobs = (int)v;
        } else if (strcmp(a, "--dump") == 0 && has) {
            g_dump_dir = argv[++i];
        } else if (strcmp(a, "--ring-px") == 0 && has) {
            char *end;
            long v = strtol(argv[++i], &end, 10);
            if (*end || v < 0 || v > 100) {
                return usage_error("--ring-px: expected 0..100, got", argv[i]);
            }
            g_ring_px = (int)v;
        } else if (strcmp(a, "--templates") == 0) {
            templates_only = true;
        } else if (strcmp(a, "--template-test") == 0 && has) {
            char *end;
            long v = strtol(argv[++i], &end, 10);
            if (*end || end == argv[i] || v < 1 || v > 64) {
                return usage_error("--template-test: expected 1..64, got", argv[i]);
            }
            template_test = (int)v;
        } else if (strcmp(a, "--seed") == 0 && has) {
            char *end;
            unsigned long long v = strtoull(argv[++i], &end, 10);
            if (*end || argv[i][0] == '-') {
                return usage_error("--seed: expected an integer >= 0, got", argv[i]);
            }
            seed = v;
        } else {
            return usage_error("unexpected argument", a);
        }
    }
    if (repeat < 0) {
        repeat = quick ? 5 : 20;
    }
    if (templates_only) {
        FILE *tmd = mdpath != NULL ? fopen(mdpath, "w") : NULL;
        if (mdpath != NULL && tmd == NULL) {
            fprintf(stderr, "accuracy: %s: cannot create\n", mdpath);
            return 1;
        }
        if (tmd != NULL) {
            fprintf(tmd, "## Templates (issue 16)\n\nMade by `build/bin/accuracy --templates`.\n");
        }
        int trc = template_rows(template_test, tmd);
        if (tmd != NULL && fclose(tmd) != 0) {
            trc = -1;
        }
        return trc != 0;
    }
    item *all = calloc(256 + 64, sizeof *all);
    if (all == NULL) {
        return 1;
    }
    char err[512];
    int n = 0;
    if (suite != NULL) {
        n = read_index(suite, all, 256, err, sizeof err);
        if (n < 0) {
            fprintf(stderr, "accuracy: %s\n", err);
            free(all);
            return 1;
        }
    } else {
        n = suite_items(quick, seed, all);
    }
    if (nonly > 0) {
        int m = 0;
        for (int i = 0; i < n; i++) {
            for (int k = 0; k < nonly; k++) {
                if (strcmp(all[i].scene, only[k]) == 0) {
                    all[m++] = all[i];
                    break;
                }
            }
        }
        n = m;
    }
    FILE *md = NULL;
    if (mdpath != NULL) {
        md = fopen(mdpath, "w");
        if (md == NULL) {
            fprintf(stderr, "accuracy: %s: cannot create\n", mdpath);
            free(all);
            return 1;
        }
    }
    double t0 = bench_now_s();
    int nrep = repeat > 0 ? repeat_items(repeat_scene, repeat, seed, all + n) : 0;
    item_result *irs = calloc((size_t)(n + nrep) + 1, sizeof *irs);
    if (irs == NULL || run_all(all, n + nrep, jobs, jitter, irs) != 0) {
        free(irs);
        free(all);
        return 1;
    }
    repeat_stats rs;
    repeat_collect(irs + n, nrep, 0, &rs);
    double total = bench_now_s() - t0;

    printf("WoundScan accuracy over host-sim's suite (%s, %d captures%s)\n",
           suite != NULL ? suite : quick ? "rendered on the fly, --quick" : "rendered on the fly",
           n, nonly ? ", filtered by scene" : "");
    if (md != NULL) {
        fprintf(md, "## Accuracy over host-sim's suite\n\nMade by `build/bin/accuracy%s%s` "
                    "(`make accuracy`): %d captures %s; %.0f s.\n",
                quick ? " --quick" : "", suite != NULL ? " --suite DIR" : "", n,
                suite != NULL ? "replayed from a suite directory" : "rendered through the simulated device",
                total);
    }
    const char *mark = "Signed errors (measured - true). '!' marks an error beyond its worst-case target; "
                       "dV/(0.05A) is |volume error| / (0.05 mm x true area), given for wounds under 1 mm "
                       "deep (target <= 1), where the volume % does not apply. valid % = decoded fraction of "
                       "the whole image (the firmware refuses under 50%); gate* = refused by that gate, "
                       "measured here with the valid fraction of the lit surface instead.";
    error_table(irs, n, R_OUTLINE, "True outline (the capture's outline_px = the true margin)", md, mark);
    summary_table(irs, n, R_OUTLINE, 2, "Summary: level 2 (skin), true outline", md);
    summary_table(irs, n, R_OUTLINE, 3, "Summary: level 3 (hand-held), true outline", md);
    error_table(irs, n, R_AUTO, "Automatic margin (--auto-margin, from the aim point), level 2", md, "");
    summary_table(irs, n, R_AUTO, 2, "Summary: level 2, automatic margin", md);
    char title[160];
    snprintf(title, sizeof title, "Clinician-like trace (jitter %.2f mm RMS), level 2", jitter);
    error_table(irs, n, R_JITTER, title, md, "");
    snprintf(title, sizeof title, "Summary: level 2, trace jittered by %.2f mm", jitter);
    summary_table(irs, n, R_JITTER, 2, title, md);
    ruler_table(irs, n, md);
    if (repeat > 0) {
        repeat_table(&rs, repeat_scene, md);
    }
    lid_table(irs, n, md);
    depth_table(irs, n, md);
    timing_table(irs, n, md);
    int rc = template_rows(template_test, md) != 0;
    printf("\naccuracy: %d captures%s in %.0f s\n", n, repeat > 0 ? " and the repeatability run" : "", total);
    if (md != NULL && fclose(md) != 0) {
        fprintf(stderr, "accuracy: %s: write error\n", mdpath);
        rc = 1;
    }
    free(irs);
    free(all);
    return rc;
}
