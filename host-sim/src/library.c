/*
 * The template library: seeded random wounds per shape class (sim/library.h).
 */
#include "sim/library.h"
#include "sim/rng.h"
#include "sim/truth.h"

#include <stddef.h>
#include <string.h>
#include <stdio.h>

static double draw(sim_rng *r, double lo, double hi)
{
    return lo + (hi - lo) * sim_rng_uniform(r);
}

static void draw_wound(sim_rng *r, int margin, int bed, sim_scene *sc, sim_lib_wound *w)
{
    sim_scene_default(sc);
    sc->seed = sim_rng_u64(r);
    bool limb = sim_rng_uniform(r) < 1.0 / 3.0;
    double a = draw(r, 6.0, 25.0);
    double b = a * draw(r, 0.5, 1.0);
    sc->margin.a_mm = a;
    sc->margin.b_mm = b;
    sc->margin.angle_deg = limb ? draw(r, 75.0, 105.0) : draw(r, -90.0, 90.0);
    w->margin = margin;
    w->bed = bed;
    w->roughness = 0.0;
    w->limb_radius_mm = 0.0;
    if (limb) {
        sc->surface.kind = SIM_SURFACE_CYLINDER;
        sc->surface.radius_mm = draw(r, 35.0, 80.0);
        w->limb_radius_mm = sc->surface.radius_mm;
    }
    if (margin == 0) {
        sc->margin.kind = SIM_MARGIN_ELLIPSE;
    } else {
        sc->margin.kind = SIM_MARGIN_IRREGULAR;
        sc->margin.harmonics = 4 + (int)(sim_rng_u64(r) % 7u);
        sc->margin.irregularity = draw(r, 0.04, 0.20);
        w->roughness = sc->margin.irregularity;
    }
    sim_profile *p = &sc->profile;
    double dmax = 0.6 * b;
    switch (bed) {
    case 0:
        p->kind = SIM_PROFILE_BOWL;
        p->depth_mm = draw(r, 2.0, 10.0);
        break;
    case 1:
        p->kind = SIM_PROFILE_CRATER;
        p->depth_mm = draw(r, 3.0, 15.0);
        p->floor = draw(r, 0.3, 0.7);
        break;
    case 2:
        p->kind = SIM_PROFILE_CRATER;
        p->depth_mm = draw(r, 0.3, 1.5);
        p->floor = draw(r, 0.5, 0.85);
        break;
    default:
        p->kind = SIM_PROFILE_SLOPE;
        p->depth_mm = draw(r, 2.0, 10.0);
        p->slope = draw(r, 0.2, 0.8);
        p->slope_angle_deg = draw(r, -180.0, 180.0);
        break;
    }
    if (p->depth_mm > dmax && bed != 2) {
        p->depth_mm = dmax;
    }
}

int sim_lib_scene(sim_lib_set set, int margin, int bed, int i, sim_scene *sc,
                  sim_lib_wound *w)
{
    if ((set != SIM_LIB_TRAIN && set != SIM_LIB_TEST) || margin < 0 ||
        margin >= SIM_LIB_MARGINS || bed < 0 || bed >= SIM_LIB_BEDS || i < 0 || sc == NULL) {
        return -1;
    }
    sim_lib_wound tmp;
    if (w == NULL) {
        w = &tmp;
    }
    uint64_t stream = ((uint64_t)margin * SIM_LIB_BEDS + (uint64_t)bed) * 1000003u + (uint64_t)i;
    for (int k = 0; k < 16; k++) {
        sim_rng r;
        sim_rng_seed(&r, sim_rng_derive(SIM_LIB_SEED + (uint64_t)set, stream + (uint64_t)k * 7919u));
        draw_wound(&r, margin, bed, sc, w);
        char err[160];
        if (sim_scene_prepare(sc, err, sizeof err) == 0) {
            snprintf(sc->name, sizeof sc->name, "lib-%s-%s-%s-%d", set == SIM_LIB_TRAIN ? "train" : "test",
                     sim_lib_margin_name(margin), sim_lib_bed_name(bed), i);
            return 0;
        }
    }
    return -1;
}

int sim_lib_truth(sim_lib_set set, int margin, int bed, int i, int resolution, sim_scene *sc,
                  sim_lib_wound *w, struct sim_truth *truth)
{
    if (truth == NULL || sim_lib_scene(set, margin, bed, i, sc, w) != 0) {
        return -1;
    }
    return sim_truth_compute(sc, resolution, 0, truth);
}

int sim_lib_classify(const sim_scene *sc, sim_lib_wound *w)
{
    if (sc->margin.kind == SIM_MARGIN_NONE) {
        return -1;
    }
    memset(w, 0, sizeof *w);
    w->margin = sc->margin.kind == SIM_MARGIN_IRREGULAR;
    w->roughness = w->margin ? (sc->margin.irregularity < 0.4 ? sc->margin.irregularity : 0.4) : 0;
    switch (sc->profile.kind) {
    case SIM_PROFILE_BOWL:
        w->bed = 0;
        break;
    case SIM_PROFILE_CRATER:
        w->bed = sc->profile.depth_mm <= 1.5 ? 2 : 1;
        break;
    default:
        w->bed = 3;
    }
    w->limb_radius_mm = sc->surface.kind == SIM_SURFACE_CYLINDER ? sc->surface.radius_mm
                        : sc->surface.kind == SIM_SURFACE_HEEL   ? sc->surface.across_mm
                                                                 : 0;
    return 0;
}

void sim_lib_template_input(const sim_lib_wound *w, const struct sim_truth *truth,
                            pde_template_input *in)
{
    memset(in, 0, sizeof *in);
    in->length_mm = truth->m.length_mm;
    in->width_mm = truth->m.width_mm;
    in->depth_mm = truth->m.max_depth_mm;
    in->margin = w->margin;
    in->bed = w->bed;
    in->roughness = w->roughness;
    in->limb_radius_mm = w->limb_radius_mm;
}

const char *sim_lib_margin_name(int margin)
{
    return pde_template_margin_name(margin);
}

const char *sim_lib_bed_name(int bed)
{
    return pde_template_bed_name(bed);
}

_Static_assert(SIM_LIB_MARGINS == PDE_TEMPLATE_MARGINS && SIM_LIB_BEDS == PDE_TEMPLATE_BEDS,
               "the library's classes are the template's");
