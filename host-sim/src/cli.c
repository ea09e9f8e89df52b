/*
 * The woundsim command line (see sim/cli.h and docs/host-sim.md).
 */
#include "sim/cli.h"
#include "sim/export.h"
#include "sim/render.h"
#include "sim/scene.h"
#include "sim/series.h"
#include "sim/sheet.h"
#include "sim/truth.h"
#include "sim/util.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "hal/capture.h"
#include "hal/text.h"

#define EXIT_USAGE 2

static const char *const g_usage =
    "usage: woundsim COMMAND [OPTIONS]\n"
    "  render --scene NAME|FILE.json --out DIR [--seed S] [--noise 0..3] [--trace-jitter MM] [...]\n"
    "                      write a simulated capture with its ground truth\n"
    "  scenes [--json]     list the built-in scenes and their parameters\n"
    "  suite --out DIR [--seed S] [--quick]\n"
    "                      write the validation suite (scenes x noise levels x poses) and index.json\n"
    "  sheet CAPTURE --png OUT.png [--cols N] [--shrink N]\n"
    "                      draw a contact sheet of a capture's frames and truth\n"
    "  series --scene NAME --visits N --interval-days D --k K --seed S --out DIR\n"
    "                      write a healing series: one capture per visit and series.json\n"
    "Every command takes --help. Exit status: 0 success, 1 failure, 2 usage error.\n";

static const char *const g_render_help =
    "usage: woundsim render --scene NAME|FILE.json --out DIR [OPTIONS]\n"
    "Renders a pattern set (the standard one by default) on a scene and writes a capture directory:\n"
    "frames, capture.json with the true metrics, truth_depth.pfm, truth_mask.pgm,\n"
    "photo.ppm and woundsim.json (scene, optics, stated error of each true metric).\n"
    "  --scene NAME|FILE   a built-in scene (woundsim scenes) or a scene file (JSON)\n"
    "  --out DIR           the capture directory (created if missing)\n"
    "  --seed S            seed of noise, tremor and trace jitter (default 1), and of the\n"
    "                      scene's shape unless --scene-seed is given\n"
    "  --scene-seed S      seed of the irregular margin, granulation and albedo texture\n"
    "  --noise L           realism level (docs/design.md): 0 ideal, 1 bench, 2 skin (default), 3 hand-held,\n"
    "                      4 or real (a real camera in a hand: dim wall, depth defocus, moist\n"
    "                      bed, gamma error, interreflection, motion per unit time; rig opencv46)\n"
    "  --trace-jitter MM   jitter the clinician's outline by MM (RMS); default 0 = true margin\n"
    "  --patterns SET|FILE a named set (standard, the default; gray-full; real-gray; opencv46;\n"
    "                      fine-cue; fine-cue4; wb-fine-cue; wb-fine-cue4; tri-freq; short-gray:\n"
    "                      docs/host-sim.md) or a JSON file listing the capture format's\n"
    "                      pattern objects in capture order\n"
    "  --rig NAME          default, opencv46 (lens distortion on both) or real-gray (1688x1352\n"
    "                      8-bit camera, 1824-column projector); scene: keep the scene's. Default:\n"
    "                      the pattern set's rig (real-gray, opencv46), else opencv46 at level 4\n"
    "  --fps F             frame rate (default 60): frame times and motion per unit time\n"
    "scene (override the scene's values):\n"
    "  --surface plane|cylinder|heel  --radius MM  --across MM  --along MM\n"
    "  --margin none|ellipse|irregular  --a MM  --b MM  --angle DEG  --harmonics N\n"
    "  --irregularity F  --profile bowl|crater|slope  --depth MM  --floor F  --slope G\n"
    "  --slope-angle DEG  --granulation MM  --granulation-cell MM\n"
    "  --distance MM  --offset X,Y  --tilt-x DEG  --tilt-y DEG  --roll DEG\n"
    "  --bits N  --black N\n"
    "optics (override the level's values):\n"
    "  --read-noise DN  --shot E_PER_DN  --ambient F  --defocus PX  --subsurface MM\n"
    "  --specular F  --texture on|off  --point-sample on|off  --camera-blur PX\n"
    "  --tremor MM  --tremor-deg DEG  --gamma G (projector light = v^G)  --exposure F\n"
    "  --tremor-rms MM  --drift MM_PER_S (motion per unit time: 8-12 Hz tremor, drift)\n"
    "  --background F (a sheet at F x the distance; 0 none)  --background-albedo A\n"
    "  --focus MM  --defocus-gain PX  --camera-defocus-gain PX (sigma per |1 - focus/z|)\n"
    "  --interreflect F (light re-reflected inside the bed)\n"
    "other:\n"
    "  --camera-scale F    scale the camera's size and focal length (fast previews, tests)\n"
    "  --no-photo  --truth-res N (1..16, default 4)  --captured-at TEXT  --quiet\n";

static const char *const g_scenes_help =
    "usage: woundsim scenes [--json]\n"
    "Lists the built-in scenes with their surface, margin, profile and true metrics.\n";

static const char *const g_suite_help =
    "usage: woundsim suite --out DIR [--seed S] [--quick] [--camera-scale F]\n"
    "Writes the validation suite: every wound scene at noise levels 2 and 3 in two poses\n"
    "(facing at 150 mm; tilted and rolled at 140 mm), bowl-limb and plane at level 2,\n"
    "bowl-plane at levels 0 and 1: 29 captures, and DIR/index.json listing each with its\n"
    "scene, level, pose, seed and true metrics. --quick: level 2, facing pose only (8).\n"
    "--camera-scale F scales the camera (0.25: 320x200) for smoke tests.\n";

static const char *const g_sheet_help =
    "usage: woundsim sheet CAPTURE --png OUT.png [--cols N] [--shrink N]\n"
    "Draws a contact sheet (PNG): every frame of a capture shrunk (default 4x) with its pattern, then the truth\n"
    "depth map and the photo, the true margin (green) and the outline (red) drawn over the\n"
    "first frame and the depth map.\n";

/* ---- small parsing helpers ------------------------------------------------------------- */

/* strict: decimal, finite, the whole argument (hal/text.h) */
static bool parse_double(const char *s, double lo, double hi, double *out)
{
    return hal_parse_number(s, lo, hi, out);
}

static bool parse_int(const char *s, long lo, long hi, long *out)
{
    long long v;
    if (!hal_parse_int(s, lo, hi, &v)) {
        return false;
    }
    *out = (long)v;
    return true;
}

static bool parse_u64(const char *s, uint64_t *out)
{
    return hal_parse_u64(s, UINT64_MAX, out);
}

static bool parse_onoff(const char *s, bool *out)
{
    if (strcmp(s, "on") == 0 || strcmp(s, "1") == 0 || strcmp(s, "yes") == 0) {
        *out = true;
        return true;
    }
    if (strcmp(s, "off") == 0 || strcmp(s, "0") == 0 || strcmp(s, "no") == 0) {
        *out = false;
        return true;
    }
    return false;
}

static int usage_err(FILE *errs, const char *cmd, const char *fmt, const char *a, const char *b)
{
    fprintf(errs, "woundsim %s: ", cmd);
    fprintf(errs, fmt, a, b);
    fprintf(errs, " (woundsim %s --help)\n", cmd);
    return EXIT_USAGE;
}

static bool is_help(const char *s)
{
    return strcmp(s, "--help") == 0 || strcmp(s, "-h") == 0;
}

/* ---- render ------------------------------------------------------------------------------------ */

typedef enum {
    K_NUM, K_INT, K_ONOFF, K_STR
} kind;

typedef struct optdef {
    const char *name;
    kind k;
    double lo, hi;
} optdef;

/* options that change the scene or the optics, applied in the order given */
static const optdef g_overrides[] = {
    {"--surface", K_STR, 0, 0},       {"--radius", K_NUM, 20, 200},      {"--across", K_NUM, 15, 100},
    {"--along", K_NUM, 15, 300},      {"--margin", K_STR, 0, 0},         {"--a", K_NUM, 1, 60},
    {"--b", K_NUM, 1, 60},            {"--angle", K_NUM, -360, 360},     {"--harmonics", K_INT, 2, 16},
    {"--irregularity", K_NUM, 0, 0.4}, {"--profile", K_STR, 0, 0},       {"--depth", K_NUM, 0.05, 40},
    {"--floor", K_NUM, 0, 0.95},      {"--slope", K_NUM, -0.95, 0.95},   {"--slope-angle", K_NUM, -360, 360},
    {"--granulation", K_NUM, 0, 5},   {"--granulation-cell", K_NUM, 0.5, 10},
    {"--distance", K_NUM, 60, 400},   {"--offset", K_STR, 0, 0},         {"--tilt-x", K_NUM, -70, 70},
    {"--tilt-y", K_NUM, -70, 70},     {"--roll", K_NUM, -360, 360},      {"--bits", K_INT, 8, 16},
    {"--black", K_INT, 0, 65535},
    {"--read-noise", K_NUM, 0, 1000}, {"--shot", K_NUM, 0, 1e6},         {"--ambient", K_NUM, 0, 10},
    {"--defocus", K_NUM, 0, 10},      {"--subsurface", K_NUM, 0, 3},     {"--specular", K_NUM, 0, 10},
    {"--texture", K_ONOFF, 0, 0},     {"--point-sample", K_ONOFF, 0, 0}, {"--camera-blur", K_NUM, 0, 10},
    {"--tremor", K_NUM, 0, 10},       {"--tremor-deg", K_NUM, 0, 10},    {"--gamma", K_NUM, 0.2, 5},
    {"--exposure", K_NUM, 0.01, 100},
    {"--tremor-rms", K_NUM, 0, 10},   {"--drift", K_NUM, 0, 100},        {"--background", K_NUM, 0, 20},
    {"--background-albedo", K_NUM, 0, 1}, {"--focus", K_NUM, 0, 1000},   {"--defocus-gain", K_NUM, 0, 50},
    {"--camera-defocus-gain", K_NUM, 0, 50}, {"--interreflect", K_NUM, 0, 2},
};
#define NOVERRIDES ((int)(sizeof g_overrides / sizeof g_overrides[0]))

static const optdef *find_override(const char *name)
{
    for (int i = 0; i < NOVERRIDES; i++) {
        if (strcmp(g_overrides[i].name, name) == 0) {
            return &g_overrides[i];
        }
    }
    return NULL;
}

/* applies one checked override; returns false (with a message) for a bad value */
static bool apply_override(const optdef *d, const char *v, sim_scene *sc, sim_optics *o, FILE *errs)
{
    double x = 0;
    long n = 0;
    bool b = false;
    bool ok = true;
    switch (d->k) {
    case K_NUM:
        ok = parse_double(v, d->lo, d->hi, &x);
        if (!ok) {
            fprintf(errs, "woundsim render: %s %s: expected a number in [%g, %g] (woundsim render --help)\n",
                    d->name, v, d->lo, d->hi);
            return false;
        }
        break;
    case K_INT:
        ok = parse_int(v, (long)d->lo, (long)d->hi, &n);
        if (!ok) {
            fprintf(errs, "woundsim render: %s %s: expected an integer %ld to %ld (woundsim render --help)\n",
                    d->name, v, (long)d->lo, (long)d->hi);
            return false;
        }
        break;
    case K_ONOFF:
        if (!parse_onoff(v, &b)) {
            fprintf(errs, "woundsim render: %s %s: expected on or off (woundsim render --help)\n", d->name, v);
            return false;
        }
        break;
    case K_STR:
        break;
    }
    const char *nm = d->name + 2;
    if (strcmp(nm, "surface") == 0 || strcmp(nm, "margin") == 0 || strcmp(nm, "profile") == 0) {
        int k = nm[0] == 's' ? sim_surface_parse(v) : (nm[0] == 'm' ? sim_margin_parse(v) : sim_profile_parse(v));
        if (k < 0) {
            fprintf(errs, "woundsim render: %s %s: expected %s (woundsim render --help)\n", d->name, v,
                    nm[0] == 's' ? "plane, cylinder or heel" : (nm[0] == 'm' ? "none, ellipse or irregular" : "bowl, crater or slope"));
            return false;
        }
        if (nm[0] == 's') {
            sc->surface.kind = (sim_surface_kind)k;
        } else if (nm[0] == 'm') {
            sc->margin.kind = (sim_margin_kind)k;
        } else {
            sc->profile.kind = (sim_profile_kind)k;
        }
    } else if (strcmp(nm, "offset") == 0) {
        char *comma = strchr(v, ',');
        char a[64];
        if (comma == NULL || (size_t)(comma - v) >= sizeof a) {
            fprintf(errs, "woundsim render: --offset %s: expected X,Y in mm (woundsim render --help)\n", v);
            return false;
        }
        memcpy(a, v, (size_t)(comma - v));
        a[comma - v] = '\0';
        double ox, oy;
        if (!parse_double(a, -100, 100, &ox) || !parse_double(comma + 1, -100, 100, &oy)) {
            fprintf(errs, "woundsim render: --offset %s: expected X,Y in mm, each in [-100, 100] (woundsim render --help)\n", v);
            return false;
        }
        sc->pose.offset_mm[0] = ox;
        sc->pose.offset_mm[1] = oy;
    } else if (strcmp(nm, "radius") == 0) {
        sc->surface.radius_mm = x;
    } else if (strcmp(nm, "across") == 0) {
        sc->surface.across_mm = x;
    } else if (strcmp(nm, "along") == 0) {
        sc->surface.along_mm = x;
    } else if (strcmp(nm, "a") == 0) {
        sc->margin.a_mm = x;
    } else if (strcmp(nm, "b") == 0) {
        sc->margin.b_mm = x;
    } else if (strcmp(nm, "angle") == 0) {
        sc->margin.angle_deg = x;
    } else if (strcmp(nm, "harmonics") == 0) {
        sc->margin.harmonics = (int)n;
    } else if (strcmp(nm, "irregularity") == 0) {
        sc->margin.irregularity = x;
    } else if (strcmp(nm, "depth") == 0) {
        sc->profile.depth_mm = x;
    } else if (strcmp(nm, "floor") == 0) {
        sc->profile.floor = x;
    } else if (strcmp(nm, "slope") == 0) {
        sc->profile.slope = x;
    } else if (strcmp(nm, "slope-angle") == 0) {
        sc->profile.slope_angle_deg = x;
    } else if (strcmp(nm, "granulation") == 0) {
        sc->profile.granulation_mm = x;
    } else if (strcmp(nm, "granulation-cell") == 0) {
        sc->profile.granulation_cell_mm = x;
    } else if (strcmp(nm, "distance") == 0) {
        sc->pose.distance_mm = x;
    } else if (strcmp(nm, "tilt-x") == 0) {
        sc->pose.tilt_x_deg = x;
    } else if (strcmp(nm, "tilt-y") == 0) {
        sc->pose.tilt_y_deg = x;
    } else if (strcmp(nm, "roll") == 0) {
        sc->pose.roll_deg = x;
    } else if (strcmp(nm, "bits") == 0) {
        sc->sensor.bit_depth = (int)n;
    } else if (strcmp(nm, "black") == 0) {
        sc->sensor.black_level = (int)n;
    } else if (strcmp(nm, "read-noise") == 0) {
        o->read_noise_dn = x;
    } else if (strcmp(nm, "shot") == 0) {
        o->e_per_dn = x;
    } else if (strcmp(nm, "ambient") == 0) {
        o->ambient = x;
    } else if (strcmp(nm, "defocus") == 0) {
        o->defocus_px = x;
    } else if (strcmp(nm, "subsurface") == 0) {
        o->subsurface_mm = x;
    } else if (strcmp(nm, "specular") == 0) {
        o->specular = x;
    } else if (strcmp(nm, "texture") == 0) {
        o->texture = b;
    } else if (strcmp(nm, "point-sample") == 0) {
        o->point_sample = b;
    } else if (strcmp(nm, "camera-blur") == 0) {
        o->camera_blur_px = x;
    } else if (strcmp(nm, "tremor") == 0) {
        o->tremor_mm = x;
    } else if (strcmp(nm, "tremor-deg") == 0) {
        o->tremor_deg = x;
    } else if (strcmp(nm, "gamma") == 0) {
        o->gamma = x;
    } else if (strcmp(nm, "exposure") == 0) {
        o->exposure = x;
    } else if (strcmp(nm, "tremor-rms") == 0) {
        o->tremor_rms_mm = x;
    } else if (strcmp(nm, "drift") == 0) {
        o->drift_mm_s = x;
    } else if (strcmp(nm, "background") == 0) {
        o->background = x;
    } else if (strcmp(nm, "background-albedo") == 0) {
        o->background_albedo = x;
    } else if (strcmp(nm, "focus") == 0) {
        o->focus_mm = x;
    } else if (strcmp(nm, "defocus-gain") == 0) {
        o->defocus_gain_px = x;
    } else if (strcmp(nm, "camera-defocus-gain") == 0) {
        o->camera_defocus_gain_px = x;
    } else if (strcmp(nm, "interreflect") == 0) {
        o->interreflect = x;
    }
    return true;
}

/* shrinks (or enlarges) the camera: size, focal lengths and principal point */
static int load_scene_arg(const char *arg, sim_scene *sc, const char *cmd, FILE *errs, int *status)
{
    if (sim_scene_builtin(arg, sc) == 0) {
        return 0;
    }
    size_t len = strlen(arg);
    if (len > 5 && strcmp(arg + len - 5, ".json") == 0) {
        char err[512];
        sim_scene_default(sc);
        snprintf(sc->name, sizeof sc->name, "file");
        if (sim_scene_load(arg, sc, err, sizeof err) != 0) {
            fprintf(errs, "woundsim %s: %s\n", cmd, err);
            *status = 1;
            return -1;
        }
        return 0;
    }
    *status = usage_err(errs, cmd, "--scene %s: not a built-in scene%s", arg,
                        " or a .json scene file (woundsim scenes lists them)");
    return -1;
}

static int cmd_render(int argc, char **argv, FILE *out, FILE *errs)
{
    const char *scene_arg = NULL, *dir = NULL, *captured_at = NULL, *patset = "standard", *rig = NULL;
    uint64_t seed = 1, scene_seed = 0;
    bool have_scene_seed = false, have_seed = false, quiet = false, photo = true;
    long noise = 2, truth_res = SIM_TRUTH_RES_DEFAULT;
    double jitter = 0, cam_scale = 1.0, fps = 60.0;
    /* overrides, kept in order */
    const optdef *ov[128];
    const char *ovv[128];
    int nov = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (is_help(a)) {
            fputs(g_render_help, out);
            return 0;
        }
        bool takes = strcmp(a, "--no-photo") != 0 && strcmp(a, "--quiet") != 0;
        if (strncmp(a, "--", 2) != 0) {
            return usage_err(errs, "render", "unexpected argument '%s'%s", a, "");
        }
        if (takes && i + 1 >= argc) {
            return usage_err(errs, "render", "%s: missing value%s", a, "");
        }
        const char *v = takes ? argv[i + 1] : NULL;
        if (strcmp(a, "--scene") == 0) {
            scene_arg = v;
        } else if (strcmp(a, "--out") == 0) {
            dir = v;
        } else if (strcmp(a, "--seed") == 0) {
            if (!parse_u64(v, &seed)) {
                return usage_err(errs, "render", "--seed %s: expected an integer >= 0%s", v, "");
            }
            have_seed = true;
        } else if (strcmp(a, "--scene-seed") == 0) {
            if (!parse_u64(v, &scene_seed)) {
                return usage_err(errs, "render", "--scene-seed %s: expected an integer >= 0%s", v, "");
            }
            have_scene_seed = true;
        } else if (strcmp(a, "--noise") == 0) {
            noise = sim_level_parse(v);
            if (noise < 0) {
                return usage_err(errs, "render", "--noise %s: expected a level 0 to 4 or real%s", v, "");
            }
        } else if (strcmp(a, "--trace-jitter") == 0) {
            if (!parse_double(v, 0, 20, &jitter)) {
                return usage_err(errs, "render", "--trace-jitter %s: expected millimetres in [0, 20]%s", v, "");
            }
        } else if (strcmp(a, "--patterns") == 0) {
            patset = v;
        } else if (strcmp(a, "--rig") == 0) {
            sim_scene probe;
            if (strcmp(v, "scene") != 0 && sim_rig_named(v, &probe) != 0) {
                return usage_err(errs, "render", "--rig %s: expected default, opencv46, real-gray or scene%s", v, "");
            }
            rig = v;
        } else if (strcmp(a, "--fps") == 0) {
            if (!parse_double(v, 1, 10000, &fps)) {
                return usage_err(errs, "render", "--fps %s: expected frames per second in [1, 10000]%s", v, "");
            }
        } else if (strcmp(a, "--camera-scale") == 0) {
            if (!parse_double(v, 0.05, 4, &cam_scale)) {
                return usage_err(errs, "render", "--camera-scale %s: expected a factor in [0.05, 4]%s", v, "");
            }
        } else if (strcmp(a, "--truth-res") == 0) {
            if (!parse_int(v, 1, 16, &truth_res)) {
                return usage_err(errs, "render", "--truth-res %s: expected 1 to 16%s", v, "");
            }
        } else if (strcmp(a, "--captured-at") == 0) {
            if (strlen(v) >= 60) {
                return usage_err(errs, "render", "--captured-at %s: too long%s", v, "");
            }
            captured_at = v;
        } else if (strcmp(a, "--no-photo") == 0) {
            photo = false;
        } else if (strcmp(a, "--quiet") == 0) {
            quiet = true;
        } else {
            const optdef *d = find_override(a);
            if (d == NULL) {
                return usage_err(errs, "render", "unknown option '%s'%s", a, "");
            }
            if (nov >= 128) {
                return usage_err(errs, "render", "too many options%s%s", "", "");
            }
            ov[nov] = d;
            ovv[nov++] = v;
        }
        if (takes) {
            i++;
        }
    }
    if (scene_arg == NULL || dir == NULL) {
        return usage_err(errs, "render", "%s is required%s", scene_arg == NULL ? "--scene" : "--out", "");
    }
    sim_scene sc;
    int status = 0;
    if (load_scene_arg(scene_arg, &sc, "render", errs, &status) != 0) {
        return status;
    }
    /* the scene's shape: --scene-seed, else --seed, else the scene's (file) own */
    if (have_scene_seed) {
        sc.seed = scene_seed;
    } else if (have_seed) {
        sc.seed = seed;
    }
    if (rig == NULL) {
        rig = sim_rig_for(patset, (int)noise);
    }
    if (rig != NULL && strcmp(rig, "scene") != 0) {
        sim_rig_named(rig, &sc);
    }
    if (cam_scale != 1.0) {
        sim_scene_scale_camera(&sc, cam_scale);
    }
    sim_optics o;
    sim_optics_level((int)noise, &o);
    for (int i = 0; i < nov; i++) {
        if (!apply_override(ov[i], ovv[i], &sc, &o, errs)) {
            return EXIT_USAGE;
        }
    }
    char err[512];
    if (sim_scene_prepare(&sc, err, sizeof err) != 0) {
        fprintf(errs, "woundsim render: scene %s: %s\n", sc.name, err);
        return nov > 0 ? EXIT_USAGE : 1;
    }
    sim_export_opts x;
    sim_export_defaults(&x);
    x.seed = seed;
    x.trace_jitter_mm = jitter;
    x.truth_resolution = (int)truth_res;
    x.photo = photo;
    x.captured_at = captured_at;
    x.frame_period_us = (int64_t)floor(1e6 / fps + 0.5);
    static pde_pattern pats[HAL_CAPTURE_MAX_FRAMES];
    int np = 0;
    if (sim_patterns_resolve(patset, &sc.rig, pats, HAL_CAPTURE_MAX_FRAMES, &np, err, sizeof err) != 0) {
        fprintf(errs, "woundsim render: --patterns %s\n", err);
        return strchr(patset, '.') != NULL || strchr(patset, '/') != NULL ? 1 : EXIT_USAGE;
    }
    x.patterns = pats;
    x.npatterns = np;
    sim_export_result res;
    if (sim_export_capture(&sc, &o, &x, dir, &res, err, sizeof err) != 0) {
        fprintf(errs, "woundsim render: %s\n", err);
        return 1;
    }
    if (!quiet) {
        fprintf(out,
                "woundsim: wrote %s: %s, noise %ld, %d frames %dx%d at %d bits; %.2f s CPU "
                "(truth %.2f, geometry %.2f in %d pose%s, frames %.2f, files %.2f), %.2f s wall\n",
                dir, sc.name, noise, res.nframes, sc.rig.camera.width, sc.rig.camera.height,
                sc.sensor.bit_depth, res.total_cpu_s, res.truth_cpu_s, res.geom_cpu_s, res.poses,
                res.poses == 1 ? "" : "s", res.frames_cpu_s, res.write_cpu_s, res.total_wall_s);
    }
    return 0;
}

/* ---- scenes -------------------------------------------------------------------------------- */

static void describe_scene(const sim_scene *sc, char *buf, size_t len)
{
    char surf[64], marg[96], prof[128];
    switch (sc->surface.kind) {
    case SIM_SURFACE_CYLINDER:
        snprintf(surf, sizeof surf, "cylinder R %g", sc->surface.radius_mm);
        break;
    case SIM_SURFACE_HEEL:
        snprintf(surf, sizeof surf, "heel %g/%g", sc->surface.across_mm, sc->surface.along_mm);
        break;
    default:
        snprintf(surf, sizeof surf, "plane");
        break;
    }
    if (sc->margin.kind == SIM_MARGIN_NONE) {
        snprintf(buf, len, "%s, no wound", surf);
        return;
    }
    if (sc->margin.kind == SIM_MARGIN_IRREGULAR) {
        snprintf(marg, sizeof marg, "irregular %gx%g (%d harmonics, %g)", 2 * sc->margin.a_mm,
                 2 * sc->margin.b_mm, sc->margin.harmonics, sc->margin.irregularity);
    } else {
        snprintf(marg, sizeof marg, "ellipse %gx%g", 2 * sc->margin.a_mm, 2 * sc->margin.b_mm);
    }
    snprintf(prof, sizeof prof, "%s %g mm%s", sim_profile_name(sc->profile.kind), sc->profile.depth_mm,
             sc->profile.granulation_mm > 0 ? " + granulation" : "");
    snprintf(buf, len, "%s, %s, %s", surf, marg, prof);
}

static int cmd_scenes(int argc, char **argv, FILE *out, FILE *errs)
{
    bool json = false;
    for (int i = 1; i < argc; i++) {
        if (is_help(argv[i])) {
            fputs(g_scenes_help, out);
            return 0;
        } else if (strcmp(argv[i], "--json") == 0) {
            json = true;
        } else {
            return usage_err(errs, "scenes", "unknown option '%s'%s", argv[i], "");
        }
    }
    cJSON *arr = json ? cJSON_CreateArray() : NULL;
    for (int i = 0; i < sim_scene_builtin_count(); i++) {
        sim_scene sc;
        char err[256], desc[512];
        sim_scene_builtin(sim_scene_builtin_name(i), &sc);
        if (sim_scene_prepare(&sc, err, sizeof err) != 0) {
            fprintf(errs, "woundsim scenes: %s: %s\n", sc.name, err);
            cJSON_Delete(arr);
            return 1;
        }
        sim_truth t;
        sim_truth_compute(&sc, 2, 0, &t);
        describe_scene(&sc, desc, sizeof desc);
        if (json) {
            char *sj = sim_scene_to_json(&sc);
            cJSON *o = sj != NULL ? cJSON_Parse(sj) : cJSON_CreateObject();
            free(sj);
            cJSON_AddStringToObject(o, "summary", sim_scene_builtin_summary(i));
            cJSON *m = cJSON_AddObjectToObject(o, "truth");
            for (int k = 0; k < SIM_NMETRICS; k++) {
                cJSON_AddNumberToObject(m, sim_metric_key(k), sim_metric_get(&t.m, k));
            }
            cJSON_AddItemToArray(arr, o);
        } else {
            fprintf(out, "%-17s %s\n%17s %s\n%17s area %.1f mm2, volume %.1f mm3, max depth %.2f mm, "
                         "%.1f x %.1f mm\n",
                    sc.name, sim_scene_builtin_summary(i), "", desc, "", t.m.area_mm2, t.m.volume_mm3,
                    t.m.max_depth_mm, t.m.length_mm, t.m.width_mm);
        }
    }
    if (json) {
        char *s = cJSON_Print(arr);
        fprintf(out, "%s\n", s != NULL ? s : "[]");
        free(s);
        cJSON_Delete(arr);
    }
    return 0;
}

/* ---- suite ---------------------------------------------------------------------------------- */

typedef struct suite_item {
    const char *scene;
    int noise;
    char pose;
} suite_item;


static int cmd_suite(int argc, char **argv, FILE *out, FILE *errs)
{
    const char *dir = NULL;
    uint64_t seed = 1;
    bool quick = false;
    double cam_scale = 1.0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (is_help(a)) {
            fputs(g_suite_help, out);
            return 0;
        } else if (strcmp(a, "--quick") == 0) {
            quick = true;
        } else if (strcmp(a, "--camera-scale") == 0) {
            if (i + 1 >= argc || !parse_double(argv[i + 1], 0.05, 4, &cam_scale)) {
                return usage_err(errs, "suite", "--camera-scale %s: expected a factor in [0.05, 4]%s",
                                 i + 1 < argc ? argv[i + 1] : "(missing)", "");
            }
            i++;
        } else if (strcmp(a, "--out") == 0 || strcmp(a, "--seed") == 0) {
            if (i + 1 >= argc) {
                return usage_err(errs, "suite", "%s: missing value%s", a, "");
            }
            if (a[2] == 'o') {
                dir = argv[++i];
            } else if (!parse_u64(argv[++i], &seed)) {
                return usage_err(errs, "suite", "--seed %s: expected an integer >= 0%s", argv[i], "");
            }
        } else {
            return usage_err(errs, "suite", "unknown option '%s'%s", a, "");
        }
    }
    if (dir == NULL) {
        return usage_err(errs, "suite", "--out is required%s%s", "", "");
    }
    static const char *const wounds[] = {"bowl-plane", "limb-ulcer", "heel-ulcer", "shallow-abrasion",
                                         "deep-crater", "granulating"};
    suite_item items[64];
    int n = 0;
    if (quick) {
        for (int i = 0; i < 6; i++) {
            items[n++] = (suite_item){wounds[i], 2, 'a'};
        }
        items[n++] = (suite_item){"bowl-limb", 2, 'a'};
        items[n++] = (suite_item){"plane", 2, 'a'};
    } else {
        for (int i = 0; i < 6; i++) {
            for (int lv = 2; lv <= 3; lv++) {
                items[n++] = (suite_item){wounds[i], lv, 'a'};
                items[n++] = (suite_item){wounds[i], lv, 'b'};
            }
        }
        items[n++] = (suite_item){"bowl-limb", 2, 'a'};
        items[n++] = (suite_item){"bowl-limb", 2, 'b'};
        items[n++] = (suite_item){"plane", 2, 'a'};
        items[n++] = (suite_item){"bowl-plane", 0, 'a'};
        items[n++] = (suite_item){"bowl-plane", 1, 'a'};
    }
    char err[512];
    struct stat st;
    if (stat(dir, &st) != 0 && mkdir(dir, 0777) != 0) {
        fprintf(errs, "woundsim suite: %s: cannot create the directory (%s)\n", dir, strerror(errno));
        return 1;
    }
    cJSON *index = cJSON_CreateObject();
    cJSON_AddStringToObject(index, "format", "woundsim-suite");
    cJSON_AddNumberToObject(index, "version", 1);
    cJSON_AddNumberToObject(index, "seed", (double)seed);
    cJSON *caps = cJSON_AddArrayToObject(index, "captures");
    double total = 0;
    for (int i = 0; i < n; i++) {
        sim_scene sc;
        sim_scene_builtin(items[i].scene, &sc);
        sim_suite_pose(items[i].pose, &sc);
        if (cam_scale != 1.0) {
            sim_scene_scale_camera(&sc, cam_scale);
        }
        if (sim_scene_prepare(&sc, err, sizeof err) != 0) {
            fprintf(errs, "woundsim suite: %s: %s\n", items[i].scene, err);
            cJSON_Delete(index);
            return 1;
        }
        sim_optics o;
        sim_optics_level(items[i].noise, &o);
        sim_export_opts x;
        sim_export_defaults(&x);
        x.seed = seed * 1000u + (uint64_t)i;
        char name[128], path[4300];
        snprintf(name, sizeof name, "%02d-%s-n%d-%c", i, items[i].scene, items[i].noise, items[i].pose);
        snprintf(path, sizeof path, "%s/%s", dir, name);
        sim_export_result res;
        if (sim_export_capture(&sc, &o, &x, path, &res, err, sizeof err) != 0) {
            fprintf(errs, "woundsim suite: %s: %s\n", name, err);
            cJSON_Delete(index);
            return 1;
        }
        total += res.total_cpu_s;
        cJSON *e = cJSON_CreateObject();
        cJSON_AddStringToObject(e, "dir", name);
        cJSON_AddStringToObject(e, "scene", items[i].scene);
        cJSON_AddNumberToObject(e, "noise", items[i].noise);
        cJSON_AddStringToObject(e, "pose", items[i].pose == 'a' ? "facing-150mm" : "tilted-140mm");
        cJSON_AddNumberToObject(e, "seed", (double)x.seed);
        cJSON *m = cJSON_AddObjectToObject(e, "truth");
        for (int k = 0; k < SIM_NMETRICS; k++) {
            cJSON_AddNumberToObject(m, sim_metric_key(k), sim_metric_get(&res.truth.m, k));
        }
        cJSON_AddNumberToObject(e, "cpu_s", res.total_cpu_s);
        cJSON_AddItemToArray(caps, e);
        fprintf(out, "woundsim suite: %s (%.2f s)\n", name, res.total_cpu_s);
    }
    char *text = cJSON_Print(index);
    cJSON_Delete(index);
    char path[4300];
    snprintf(path, sizeof path, "%s/index.json", dir);
    FILE *f = fopen(path, "w");
    bool ok = f != NULL && text != NULL && fputs(text, f) >= 0 && fputc('\n', f) != EOF;
    if (f != NULL) {
        ok = (fclose(f) == 0) && ok;
    }
    free(text);
    if (!ok) {
        fprintf(errs, "woundsim suite: %s: cannot write\n", path);
        return 1;
    }
    fprintf(out, "woundsim suite: wrote %d captures and %s (%.1f s CPU)\n", n, path, total);
    return 0;
}

/* ---- sheet -------------------------------------------------------------------------------------- */

static int cmd_sheet(int argc, char **argv, FILE *out, FILE *errs)
{
    const char *capdir = NULL, *png = NULL;
    long cols = 6, shrink = 4;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (is_help(a)) {
            fputs(g_sheet_help, out);
            return 0;
        }
        if (strcmp(a, "--png") == 0 || strcmp(a, "--cols") == 0 || strcmp(a, "--shrink") == 0) {
            if (i + 1 >= argc) {
                return usage_err(errs, "sheet", "%s: missing value%s", a, "");
            }
            const char *v = argv[++i];
            if (a[2] == 'p') {
                png = v;
            } else if (a[2] == 'c' && !parse_int(v, 1, 32, &cols)) {
                return usage_err(errs, "sheet", "--cols %s: expected 1 to 32%s", v, "");
            } else if (a[2] == 's' && !parse_int(v, 1, 64, &shrink)) {
                return usage_err(errs, "sheet", "--shrink %s: expected 1 to 64%s", v, "");
            }
        } else if (strncmp(a, "--", 2) == 0) {
            return usage_err(errs, "sheet", "unknown option '%s'%s", a, "");
        } else if (capdir == NULL) {
            capdir = a;
        } else {
            return usage_err(errs, "sheet", "unexpected argument '%s'%s", a, "");
        }
    }
    if (capdir == NULL || png == NULL) {
        return usage_err(errs, "sheet", "%s is required%s", capdir == NULL ? "CAPTURE" : "--png", "");
    }
    hal_capture *cap = calloc(1, sizeof *cap);
    if (cap == NULL) {
        fprintf(errs, "woundsim sheet: out of memory\n");
        return 1;
    }
    char err[512];
    if (hal_capture_read(capdir, cap, err, sizeof err) != 0) {
        fprintf(errs, "woundsim sheet: %s\n", err);
        free(cap);
        return 1;
    }
    int W = cap->width, H = cap->height, nf = cap->nframes;
    size_t n = (size_t)W * H;
    int ntiles = nf + 2;
    sim_sheet_tile *tiles = calloc((size_t)ntiles, sizeof *tiles);
    uint16_t *px = malloc(sizeof(uint16_t) * n * (size_t)nf);
    float *depth = malloc(sizeof(float) * n);
    uint8_t *rgb = NULL;
    int rc = 1;
    if (tiles == NULL || px == NULL || depth == NULL) {
        fprintf(errs, "woundsim sheet: out of memory\n");
        goto out;
    }
    int maxval = cap->bit_depth == 8 ? 255 : (1 << cap->bit_depth) - 1;
    sim_sheet_poly mpoly = {NULL, 0, {60, 230, 60}}, opoly = {NULL, 0, {240, 40, 40}};
    if (cap->truth_margin_n > 0) {
        mpoly.pts = (const double(*)[2])cap->truth_margin;
        mpoly.n = cap->truth_margin_n;
    }
    if (cap->outline_n > 0) {
        opoly.pts = (const double(*)[2])cap->outline;
        opoly.n = cap->outline_n;
    }
    for (int k = 0; k < nf; k++) {
        if (hal_capture_load_frame(cap, k, px + n * (size_t)k, err, sizeof err) != 0) {
            fprintf(errs, "woundsim sheet: %s\n", err);
            goto out;
        }
        tiles[k].grey = px + n * (size_t)k;
        tiles[k].black = cap->black_level;
        tiles[k].maxval = maxval;
        char lab[SIM_SHEET_LABEL - 12];
        sim_pattern_label(&cap->frames[k].pattern, lab, sizeof lab);
        snprintf(tiles[k].label, sizeof tiles[k].label, "%d %s", k, lab);
    }
    tiles[0].poly[0] = mpoly;
    tiles[0].poly[1] = opoly;
    int t = nf;
    if (cap->truth_depth[0] != '\0' && hal_capture_load_truth_depth(cap, depth, err, sizeof err) == 0) {
        float lo = INFINITY, hi = -INFINITY;
        for (size_t p = 0; p < n; p++) {
            if (isfinite(depth[p])) {
                lo = depth[p] < lo ? depth[p] : lo;
                hi = depth[p] > hi ? depth[p] : hi;
            }
        }
        tiles[t].values = depth;
        tiles[t].vmin = lo;
        tiles[t].vmax = hi > lo ? hi : lo + 1;
        snprintf(tiles[t].label, sizeof tiles[t].label, "depth %.0f-%.0f mm", (double)lo, (double)hi);
        tiles[t].poly[0] = mpoly;
        tiles[t].poly[1] = opoly;
        t++;
    }
    if (cap->photo[0] != '\0') {
        char path[4400];
        int pw, ph, pm;
        uint16_t *prgb = NULL;
        if (hal_capture_resolve(cap, cap->photo, path, sizeof path, err, sizeof err) == 0 &&
            hal_ppm_read(path, &pw, &ph, &pm, &prgb, err, sizeof err) == 0 && pw == W && ph == H) {
            rgb = malloc(3 * n);
            if (rgb != NULL) {
                for (size_t p = 0; p < 3 * n; p++) {
                    rgb[p] = (uint8_t)(prgb[p] * 255u / (unsigned)pm);
                }
                tiles[t].rgb = rgb;
                snprintf(tiles[t].label, sizeof tiles[t].label, "photo");
                t++;
            }
        }
        free(prgb);
    }
    if (sim_sheet_png(png, W, H, tiles, t, (int)cols, (int)shrink, err, sizeof err) != 0) {
        fprintf(errs, "woundsim sheet: %s\n", err);
        goto out;
    }
    rc = 0;
out:
    hal_capture_free(cap);
    free(cap);
    free(tiles);
    free(px);
    free(depth);
    free(rgb);
    return rc;
}

/* ---- main ------------------------------------------------------------------------------------- */

int woundsim_main(int argc, char **argv, FILE *out, FILE *errs)
{
    if (argc < 2) {
        fprintf(errs, "woundsim: expected a command: render, scenes, suite or sheet (woundsim --help)\n");
        return EXIT_USAGE;
    }
    const char *cmd = argv[1];
    if (is_help(cmd) || strcmp(cmd, "help") == 0) {
        fputs(g_usage, out);
        return 0;
    }
    if (strcmp(cmd, "render") == 0) {
        return cmd_render(argc - 1, argv + 1, out, errs);
    }
    if (strcmp(cmd, "scenes") == 0) {
        return cmd_scenes(argc - 1, argv + 1, out, errs);
    }
    if (strcmp(cmd, "suite") == 0) {
        return cmd_suite(argc - 1, argv + 1, out, errs);
    }
    if (strcmp(cmd, "sheet") == 0) {
        return cmd_sheet(argc - 1, argv + 1, out, errs);
    }
    if (strcmp(cmd, "series") == 0) {
        return sim_series_main(argc - 1, argv + 1, out, errs);
    }
    fprintf(errs, "woundsim: unknown command '%s' (woundsim --help)\n", cmd);
    return EXIT_USAGE;
}
