/*
 * Pattern definitions shared by projector, simulator and decoder.
 */
#include "pdecore/pattern.h"
#include "pdecore/pdmath.h"

int pde_pattern_check(const pde_pattern *p, int proj_width, int proj_height)
{
    if (p == NULL || proj_width < 1 || proj_height < 1) {
        return PDE_EINVAL;
    }
    switch (p->kind) {
    case PDE_PATTERN_WHITE:
    case PDE_PATTERN_BLACK:
        return 0;
    case PDE_PATTERN_GRAY: {
        if (p->axis != PDE_AXIS_X && p->axis != PDE_AXIS_Y) {
            return PDE_EINVAL;
        }
        int n = p->axis == PDE_AXIS_X ? proj_width : proj_height;
        if (p->bit < 0 || p->bit >= 16 || (1L << p->bit) >= (long)n) {
            return PDE_EINVAL;
        }
        return 0;
    }
    case PDE_PATTERN_PHASE:
        if (p->axis != PDE_AXIS_X && p->axis != PDE_AXIS_Y) {
            return PDE_EINVAL;
        }
        if (!pde_isfinite(p->period)) {
            return PDE_EDOM;
        }
        if (!(p->period > PDE_R(0)) || p->steps < 3 || p->steps > 64 || p->step < 0 ||
            p->step >= p->steps) {
            return PDE_EINVAL;
        }
        return 0;
    default:
        return PDE_EINVAL;
    }
}

pde_real pde_pattern_value(const pde_pattern *p, int c)
{
    switch (p->kind) {
    case PDE_PATTERN_WHITE:
        return PDE_R(1);
    case PDE_PATTERN_GRAY: {
        unsigned g = (unsigned)c ^ ((unsigned)c >> 1);
        bool on = ((g >> (unsigned)p->bit) & 1u) != 0u;
        return on != p->inverted ? PDE_R(1) : PDE_R(0);
    }
    case PDE_PATTERN_PHASE: {
        /* reduce c + 1/2 modulo P first (exact for integer periods), so that the angle
         * stays within a turn and float keeps its precision across wide projectors */
        pde_real x = (pde_real)c + PDE_R(0.5);
        x -= p->period * pde_floor(x / p->period);
        pde_real ph = PDE_TWO_PI * (x / p->period - (pde_real)p->step / (pde_real)p->steps);
        return PDE_R(0.5) + PDE_R(0.5) * pde_cos(ph);
    }
    default:
        return PDE_R(0);
    }
}

int pde_pattern_row(const pde_pattern *p, int proj_width, int proj_height, int y, pde_real *out)
{
    int err = pde_pattern_check(p, proj_width, proj_height);
    if (err) {
        return err;
    }
    if (y < 0 || y >= proj_height || out == NULL) {
        return PDE_EINVAL;
    }
    for (int x = 0; x < proj_width; x++) {
        out[x] = pde_pattern_value(p, p->axis == PDE_AXIS_Y ? y : x);
    }
    return 0;
}

int pde_pattern_row_u8(const pde_pattern *p, int proj_width, int proj_height, int y,
                       pde_real gamma, uint8_t *out)
{
    int err = pde_pattern_check(p, proj_width, proj_height);
    if (err) {
        return err;
    }
    if (y < 0 || y >= proj_height || out == NULL || !pde_isfinite(gamma) || !(gamma > PDE_R(0))) {
        return PDE_EINVAL;
    }
    const pde_real inv = PDE_R(1) / gamma;
    for (int x = 0; x < proj_width; x++) {
        pde_real v = pde_pattern_value(p, p->axis == PDE_AXIS_Y ? y : x);
        pde_real e = v > PDE_R(0) ? pde_exp(inv * pde_log(v)) : PDE_R(0);
        out[x] = (uint8_t)pde_round(PDE_R(255) * pde_fmin(e, PDE_R(1)));
    }
    return 0;
}

int pde_pattern_gray_top_bit(int n)
{
    int b = 0;
    while ((1L << (b + 1)) < (long)n) {
        b++;
    }
    return b;
}

int pde_pattern_standard_set(int proj_width, pde_pattern *out, int cap, int *count)
{
    if (count == NULL || proj_width < 2 * PDE_STD_PERIOD) {
        return PDE_EINVAL;
    }
    int top = pde_pattern_gray_top_bit(proj_width);
    int n = 2 + 2 * (top - PDE_STD_GRAY_LOW_BIT + 1) + PDE_STD_STEPS;
    *count = n;
    if (cap < n || out == NULL) {
        return cap == 0 && out == NULL ? 0 : PDE_ENOSPC;
    }
    const pde_pattern zero = {PDE_PATTERN_WHITE, PDE_AXIS_X, 0, false, PDE_R(0), 0, 0};
    int k = 0;
    out[k] = zero;
    out[k++].kind = PDE_PATTERN_WHITE;
    out[k] = zero;
    out[k++].kind = PDE_PATTERN_BLACK;
    for (int b = top; b >= PDE_STD_GRAY_LOW_BIT; b--) {
        for (int inv = 0; inv < 2; inv++) {
            out[k] = zero;
            out[k].kind = PDE_PATTERN_GRAY;
            out[k].bit = b;
            out[k].inverted = inv != 0;
            k++;
        }
    }
    for (int s = 0; s < PDE_STD_STEPS; s++) {
        out[k] = zero;
        out[k].kind = PDE_PATTERN_PHASE;
        out[k].period = PDE_R(PDE_STD_PERIOD);
        out[k].steps = PDE_STD_STEPS;
        out[k].step = s;
        k++;
    }
    return 0;
}

/* ---- named sets ------------------------------------------------------------------------ */

static const char *const g_set_names[] = {"standard",  "gray-full",   "real-gray",    "opencv46",
                                          "fine-cue",  "fine-cue4",   "wb-fine-cue",  "wb-fine-cue4",
                                          "tri-freq",  "short-gray"};
#define NSETS ((int)(sizeof g_set_names / sizeof g_set_names[0]))

int pde_pattern_named_set_count(void)
{
    return NSETS;
}

const char *pde_pattern_named_set_name(int i)
{
    return i >= 0 && i < NSETS ? g_set_names[i] : NULL;
}

static bool same_name(const char *a, const char *b)
{
    while (*a != '\0' && *a == *b) {
        a++;
        b++;
    }
    return *a == *b;
}

/* a set being built: patterns are counted always and written while they fit */
typedef struct set_builder {
    pde_pattern *out;
    int cap, n;
} set_builder;

static void put(set_builder *b, pde_pattern_kind kind, pde_axis axis, int bit, bool inv,
                pde_real period, int steps, int step)
{
    if (b->out != NULL && b->n < b->cap) {
        pde_pattern *p = &b->out[b->n];
        p->kind = kind;
        p->axis = axis;
        p->bit = bit;
        p->inverted = inv;
        p->period = period;
        p->steps = steps;
        p->step = step;
    }
    b->n++;
}

static void put_refs(set_builder *b)
{
    put(b, PDE_PATTERN_WHITE, PDE_AXIS_X, 0, false, PDE_R(0), 0, 0);
    put(b, PDE_PATTERN_BLACK, PDE_AXIS_X, 0, false, PDE_R(0), 0, 0);
}

static void put_gray(set_builder *b, pde_axis axis, int top, int low, bool pairs)
{
    for (int bit = top; bit >= low; bit--) {
        put(b, PDE_PATTERN_GRAY, axis, bit, false, PDE_R(0), 0, 0);
        if (pairs) {
            put(b, PDE_PATTERN_GRAY, axis, bit, true, PDE_R(0), 0, 0);
        }
    }
}

static void put_phase(set_builder *b, pde_real period, int steps)
{
    for (int k = 0; k < steps; k++) {
        put(b, PDE_PATTERN_PHASE, PDE_AXIS_X, 0, false, period, steps, k);
    }
}

int pde_pattern_named_set(const char *name, int proj_width, int proj_height, pde_pattern *out,
                          int cap, int *count)
{
    if (count == NULL) {
        return PDE_EINVAL;
    }
    *count = 0;
    if (name == NULL || proj_width < 1 || proj_height < 1 || cap < 0) {
        return PDE_EINVAL;
    }
    int which = -1;
    for (int i = 0; i < NSETS; i++) {
        if (same_name(name, g_set_names[i])) {
            which = i;
        }
    }
    if (which == 0) {
        return pde_pattern_standard_set(proj_width, out, cap, count);
    }
    const int top = pde_pattern_gray_top_bit(proj_width);
    const pde_real W = (pde_real)proj_width;
    set_builder b = {out, cap, 0};
    switch (which) {
    case 1: /* gray-full */
        put_refs(&b);
        put_gray(&b, PDE_AXIS_X, top, 0, true);
        break;
    case 2: /* real-gray */
        if (top < 1) {
            return PDE_EINVAL;
        }
        put_refs(&b);
        put_gray(&b, PDE_AXIS_X, top, 1, false);
        break;
    case 3: /* opencv46 */
        if (proj_width <= 512 || proj_height <= 512) {
            return PDE_EINVAL;
        }
        put_refs(&b);
        put_gray(&b, PDE_AXIS_X, 9, 0, true);
        put_phase(&b, PDE_R(16), 4);
        put_gray(&b, PDE_AXIS_Y, 9, 0, true);
        break;
    case 4: /* fine-cue */
    case 5: /* fine-cue4 */
    case 6: /* wb-fine-cue */
    case 7: /* wb-fine-cue4 */
        if (proj_width < 48) {
            return PDE_EINVAL;
        }
        if (which >= 6) {
            put_refs(&b);
        }
        put_phase(&b, W / PDE_R(16), which == 5 || which == 7 ? 4 : 3);
        put_phase(&b, W, which == 5 || which == 7 ? 4 : 3);
        break;
    case 8: /* tri-freq */
        if (proj_width < 48) {
            return PDE_EINVAL;
        }
        /* W/16, 5W/64, 25W/256: 64, 80 and 100 px at 1024 columns, exact in binary, so
         * that the beats are the same in float and double */
        put_phase(&b, W / PDE_R(16), 3);
        put_phase(&b, W * PDE_R(5) / PDE_R(64), 3);
        put_phase(&b, W * PDE_R(25) / PDE_R(256), 3);
        break;
    case 9: /* short-gray */
        if (proj_width < 128) {
            return PDE_EINVAL;
        }
        put_refs(&b);
        put_gray(&b, PDE_AXIS_X, top, 5, false);
        put_phase(&b, PDE_R(64), 3);
        break;
    default:
        return PDE_EINVAL;
    }
    *count = b.n;
    if (out == NULL && cap == 0) {
        return 0;
    }
    return b.n > cap || out == NULL ? PDE_ENOSPC : 0;
}
