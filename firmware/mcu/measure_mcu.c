/*
 * The whole measurement on a microcontroller (Cortex-M4F, QEMU's mps2-an386): pdecore and
 * this driver, nothing else but newlib's semihosting for file reads and printing.
 *
 * It reads a job (mcu_job.h: the capture's sensor, calibration, patterns, frame files,
 * outline and the host's figures), streams the frames one at a time from their PGM files
 * into the streaming decoder (one frame buffer, as a camera would hand them over), and
 * then makes the same pdecore calls, in the same order, as the Linux firmware's
 * fw_scan_run and fw_measure: pde_sl_feed / pde_sl_fx_finish, pde_tri_points_fx,
 * pde_lid_fill_holes, pde_wound_margin_check, pde_lid_masks_make, pde_lid_coverage,
 * pde_lid_fill_holes within the margin, pde_lid_smooth_bed, pde_lid_shadow_bound,
 * pde_lid_build, pde_wound_measure (the outline is the capture's: no edge check, so no
 * inward excursions' term). It prints
 *   m4f measurement: area A mm2 volume V mm3 max_depth D mm; host area A2 volume V2;
 *   text T B, ram R B, stack S B
 * (one line) and fails (exit 1) when the area is more than 0.5% or the volume more than
 * 1% off the host's, or anything is refused.
 *
 * Memory: one static arena, handed out by a bump allocator with marks: the decoder's
 * state, the frame buffer, the decoded columns and the triangulator's tables are given
 * back once the points are made, and the measurement's arrays take their place. text
 * is the image's flash (code, read-only data, initialised data: the linker's
 * __flash_end); ram is the RAM the run used: the static data and .bss without the
 * arena, the arena's high-water mark, newlib's heap (stdio buffers) and the stack's
 * high-water mark found by painting (tests/target/cm_startup.c).
 */
#include "mcu_job.h"
#include "pdecore/lid.h"
#include "pdecore/pdmath.h"
#include "pdecore/sl.h"
#include "pdecore/tri.h"
#include "pdecore/wound.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef MCU_JOB_PATH
#define MCU_JOB_PATH "build/cross/cortex-m4f/measure-job.txt"
#endif
#ifndef MCU_ARENA_BYTES
#define MCU_ARENA_BYTES (3600u * 1024u)
#endif

/* the same settings as the Linux firmware's defaults (firmware/src/measure.c) */
enum { MAX_HOLE_PX = 2500, SMOOTH_STEPS = 8, MAX_DEPTH_SMOOTH_PX = 4, SHADOW_REACH_PX = 256 };
#define MARGIN_SD_MM PDE_R(0.2)
#define AREA_TOL 0.005
#define VOLUME_TOL 0.01

unsigned long cm_stack_used(void);
extern uint8_t __flash_end, __bss_start__, __bss_end__, end, __stack_limit, __stack_top;
extern void *_sbrk(ptrdiff_t incr);

/* ---- the arena ------------------------------------------------------------------------- */

static uint8_t arena[MCU_ARENA_BYTES] __attribute__((aligned(8)));
static size_t arena_top, arena_peak;
static size_t g_scan_peak; /* the arena's high-water mark after the scan */

/* bytes from the arena, aligned to 8; NULL when it is full */
static void *take(size_t bytes)
{
    size_t at = (arena_top + 7u) & ~(size_t)7u;
    if (bytes > MCU_ARENA_BYTES || at > MCU_ARENA_BYTES - bytes) {
        return NULL;
    }
    arena_top = at + bytes;
    arena_peak = arena_top > arena_peak ? arena_top : arena_peak;
    return arena + at;
}

/* ---- the job ------------------------------------------------------------------------ */

typedef struct job {
    int width, height, bits;
    pde_rig rig;
    int nframes;
    pde_pattern pattern[MCU_JOB_MAX_FRAMES];
    char path[MCU_JOB_MAX_FRAMES][MCU_JOB_MAX_PATH];
    int outline_n;
    pde_real outline[2 * MCU_JOB_MAX_OUTLINE];
    double host_area, host_volume, host_depth;
    bool have_host;
} job;

static job g_job;
static char g_line[MCU_JOB_MAX_LINE];

/* n numbers from s into v; false when there are fewer or junk follows */
static bool numbers(const char *s, double *v, int n, const char **rest)
{
    for (int i = 0; i < n; i++) {
        char *e;
        v[i] = strtod(s, &e);
        if (e == s) {
            return false;
        }
        s = e;
    }
    if (rest != NULL) {
        *rest = s;
        return true;
    }
    while (*s == ' ' || *s == '\n' || *s == '\r') {
        s++;
    }
    return *s == '\0';
}

static bool lens_of(const char *s, pde_lens *l)
{
    double v[11];
    if (!numbers(s, v, 11, NULL)) {
        return false;
    }
    l->width = (int)v[0];
    l->height = (int)v[1];
    l->fx = (pde_real)v[2];
    l->fy = (pde_real)v[3];
    l->cx = (pde_real)v[4];
    l->cy = (pde_real)v[5];
    for (int i = 0; i < 5; i++) {
        l->dist[i] = (pde_real)v[6 + i];
    }
    return true;
}

static int read_job(const char *path, job *j)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        printf("m4f: cannot open the job %s (make test-cortex-m writes it)\n", path);
        return 1;
    }
    memset(j, 0, sizeof *j);
    int lineno = 0;
    bool ended = false, ok = true;
    while (ok && !ended && fgets(g_line, sizeof g_line, f) != NULL) {
        lineno++;
        double v[9];
        const char *rest;
        if (lineno == 1) {
            ok = strncmp(g_line, MCU_JOB_MAGIC, strlen(MCU_JOB_MAGIC)) == 0;
        } else if (strncmp(g_line, "sensor ", 7) == 0) {
            ok = numbers(g_line + 7, v, 3, NULL);
            j->width = (int)v[0];
            j->height = (int)v[1];
            j->bits = (int)v[2];
        } else if (strncmp(g_line, "camera ", 7) == 0) {
            ok = lens_of(g_line + 7, &j->rig.camera);
        } else if (strncmp(g_line, "projector ", 10) == 0) {
            ok = lens_of(g_line + 10, &j->rig.projector);
        } else if (strncmp(g_line, "R ", 2) == 0) {
            ok = numbers(g_line + 2, v, 9, NULL);
            for (int i = 0; i < 9; i++) {
                j->rig.R[i] = (pde_real)v[i];
            }
        } else if (strncmp(g_line, "t ", 2) == 0) {
            ok = numbers(g_line + 2, v, 3, NULL);
            for (int i = 0; i < 3; i++) {
                j->rig.t[i] = (pde_real)v[i];
            }
        } else if (strncmp(g_line, "frame ", 6) == 0) {
            ok = j->nframes < MCU_JOB_MAX_FRAMES && numbers(g_line + 6, v, 7, &rest);
            if (ok) {
                pde_pattern *p = &j->pattern[j->nframes];
                p->kind = (pde_pattern_kind)(int)v[0];
                p->axis = (pde_axis)(int)v[1];
                p->bit = (int)v[2];
                p->inverted = v[3] != 0;
                p->period = (pde_real)v[4];
                p->steps = (int)v[5];
                p->step = (int)v[6];
                while (*rest == ' ') {
                    rest++;
                }
                size_t len = strcspn(rest, "\r\n");
                ok = len > 0 && len < MCU_JOB_MAX_PATH;
                if (ok) {
                    memcpy(j->path[j->nframes], rest, len);
                    j->path[j->nframes][len] = '\0';
                    j->nframes++;
                }
            }
        } else if (strncmp(g_line, "outline ", 8) == 0) {
            ok = j->outline_n < MCU_JOB_MAX_OUTLINE && numbers(g_line + 8, v, 2, NULL);
            if (ok) {
                j->outline[2 * j->outline_n] = (pde_real)v[0];
                j->outline[2 * j->outline_n + 1] = (pde_real)v[1];
                j->outline_n++;
            }
        } else if (strncmp(g_line, "host ", 5) == 0) {
            ok = numbers(g_line + 5, v, 3, NULL);
            j->host_area = v[0];
            j->host_volume = v[1];
            j->host_depth = v[2];
            j->have_host = ok;
        } else if (strncmp(g_line, "end", 3) == 0) {
            ended = true;
        } else {
            ok = false;
        }
    }
    fclose(f);
    if (!ok || !ended || j->nframes == 0 || j->outline_n < 3 || !j->have_host) {
        printf("m4f: %s: %s at line %d\n", path, ok ? "incomplete job" : "malformed job", lineno);
        return 1;
    }
    j->rig.camera.width = j->width;
    j->rig.camera.height = j->height;
    return 0;
}

/* ---- frames, streamed from their files ---------------------------------------------- */

/* one header token of a PGM: skips white space and comments */
static bool pgm_int(FILE *f, long *v)
{
    int c = fgetc(f);
    while (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '#') {
        if (c == '#') {
            while (c != '\n' && c != EOF) {
                c = fgetc(f);
            }
        }
        c = fgetc(f);
    }
    if (c < '0' || c > '9') {
        return false;
    }
    long x = 0;
    while (c >= '0' && c <= '9' && x < 1000000) {
        x = 10 * x + (c - '0');
        c = fgetc(f);
    }
    *v = x;
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

/* Reads one binary PGM of the sensor's size into buf (width * height little-endian
 * 16-bit samples, the decoder's PDE_SL_Y16), a row at a time. */
static int load_frame(const job *j, int k, uint8_t *buf, pde_sl_frame *fr)
{
    FILE *f = fopen(j->path[k], "rb");
    if (f == NULL) {
        printf("m4f: frame %d: cannot open %s\n", k, j->path[k]);
        return 1;
    }
    long w = 0, h = 0, maxval = 0;
    bool ok = fgetc(f) == 'P' && fgetc(f) == '5' && pgm_int(f, &w) && pgm_int(f, &h) &&
              pgm_int(f, &maxval);
    if (!ok || w != j->width || h != j->height || maxval < 256 || maxval > 65535 ||
        maxval >= (1L << j->bits)) {
        fclose(f);
        printf("m4f: frame %d: %s is not a %dx%d 16-bit PGM of %d bits\n", k, j->path[k],
               j->width, j->height, j->bits);
        return 1;
    }
    size_t row = 2u * (size_t)w;
    for (long y = 0; y < h && ok; y++) {
        uint8_t *r = buf + (size_t)y * row;
        ok = fread(r, 1, row, f) == row;
        for (size_t i = 0; ok && i < row; i += 2) {
            /* PGM is big-endian; a sample over maxval is refused, as hal's reader does */
            uint8_t hi = r[i];
            r[i] = r[i + 1];
            r[i + 1] = hi;
            ok = (long)(r[i] | r[i + 1] << 8) <= maxval;
        }
    }
    fclose(f);
    if (!ok) {
        printf("m4f: frame %d: %s is truncated or has a sample over its maxval\n", k, j->path[k]);
        return 1;
    }
    fr->data = buf;
    fr->size = row * (size_t)h;
    fr->width = j->width;
    fr->height = j->height;
    fr->stride = (int)row;
    fr->format = PDE_SL_Y16;
    fr->bit_depth = j->bits;
    return 0;
}

static int refused(const char *stage, int rc)
{
    printf("m4f: %s: %s (%d)\n", stage, pde_strerror(rc), rc);
    return 1;
}

/* ---- the measurement -------------------------------------------------------------------- */

typedef struct result {
    pde_wound_metrics m;
    double valid_fraction;
} result;

/* frames -> decoder -> points: x, y, z, sigma and the decoder's status (the arena's,
 * kept); the rest given back */
static int scan(const job *j, pde_real *x, pde_real *y, pde_real *z, pde_real *sigma,
                uint8_t *status, double *valid_fraction)
{
    size_t n = (size_t)j->width * (size_t)j->height, mark = arena_top;
    pde_sl_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.width = j->width;
    cfg.height = j->height;
    cfg.bit_depth = j->bits;
    cfg.proj_width = j->rig.projector.width;
    cfg.proj_height = j->rig.projector.height;
    cfg.patterns = j->pattern;
    cfg.count = j->nframes;
    int rc = pde_sl_check(&cfg);
    if (rc) {
        return refused("the pattern sequence", rc);
    }
    size_t wbytes = pde_sl_workspace_size(&cfg);
    static pde_sl_decoder dec; /* about 5 KiB: not on the stack */
    int32_t *xq = take(n * sizeof *xq);
    uint16_t *mod = take(n * sizeof *mod);
    size_t decoded = arena_top; /* the decoder's state and the frame buffer go after it */
    void *work = take(wbytes);
    uint8_t *frame = take(2 * n);
    if (!work || !frame || !xq || !mod || !status) {
        printf("m4f: the arena (%u B) is too small for the decoder\n", (unsigned)MCU_ARENA_BYTES);
        return 1;
    }
    rc = pde_sl_init(&dec, &cfg, work, wbytes);
    for (int k = 0; rc == 0 && k < j->nframes; k++) {
        pde_sl_frame fr;
        if (load_frame(j, k, frame, &fr) != 0) {
            return 1;
        }
        rc = pde_sl_feed(&dec, &fr, &j->pattern[k]);
    }
    if (rc == 0) {
        rc = pde_sl_fx_finish(&dec, xq, mod, status);
    }
    if (rc) {
        return refused("decoding", rc);
    }
    /* the triangulator after the decoder's state is no longer needed: its tables take
     * the frame buffer's and the state's place */
    rc = pde_rig_check(&j->rig);
    if (rc) {
        return refused("the calibration", rc);
    }
    size_t tbytes = pde_tri_workspace_size(&j->rig);
    static pde_tri tri;
    arena_top = decoded;
    void *twork = take(tbytes);
    if (twork == NULL) {
        printf("m4f: the arena is too small for the triangulator (%u B)\n", (unsigned)tbytes);
        return 1;
    }
    rc = pde_tri_init(&tri, &j->rig, twork, tbytes);
    pde_real k = 0, floor_px = 0;
    /* the firmware's sensor noise: 3 DN at 10 bits, scaled with the bit depth */
    pde_sl_sigma_model(&dec, PDE_R(3.0) * (pde_real)(1L << j->bits) / PDE_R(1024.0), &k, &floor_px);
    size_t valid = 0;
    if (rc == 0) {
        rc = pde_tri_points_fx(&tri, xq, mod, k, floor_px, x, y, z, sigma, &valid);
    }
    if (rc) {
        return refused("triangulation", rc);
    }
    size_t lit = n > dec.counts[PDE_SL_SHADOW] ? n - dec.counts[PDE_SL_SHADOW] : 0;
    *valid_fraction = lit ? (double)valid / (double)lit : 0.0;
    arena_top = mark;
    g_scan_peak = arena_peak;
    return 0;
}

/* pde_lid_fill_holes with the arena's free part; its need is known after labelling */
static int fill(pde_lid_scan *s, int max_px, const uint8_t *within, int *filled)
{
    size_t mark = arena_top, peak = arena_peak, at = (arena_top + 7u) & ~(size_t)7u;
    size_t have = MCU_ARENA_BYTES - at;
    pde_lid_fill_info info;
    memset(&info, 0, sizeof info);
    void *work = take(have);
    int rc = pde_lid_fill_holes(s, max_px, within, work, have, &info);
    /* the high-water mark is what the call said it needed, not the whole free part */
    size_t used = at + (info.work_needed < have ? info.work_needed : have);
    arena_peak = used > peak ? used : peak;
    arena_top = mark;
    *filled += info.filled;
    return rc;
}

static int measure(const job *j, result *out)
{
    int w = j->width, h = j->height;
    size_t n = (size_t)w * (size_t)h;
    pde_real *x = take(n * sizeof *x), *y = take(n * sizeof *y), *z = take(n * sizeof *z);
    pde_real *sigma = take(n * sizeof *sigma);
    uint8_t *status = take(n);
    if (!x || !y || !z || !sigma || !status) {
        printf("m4f: the arena is too small for a %dx%d scan\n", w, h);
        return 1;
    }
    if (scan(j, x, y, z, sigma, status, &out->valid_fraction) != 0) {
        return 1;
    }
    if (out->valid_fraction < 0.5) {
        printf("m4f: only %.0f%% of the lit image could be decoded\n", 100.0 * out->valid_fraction);
        return 1;
    }
    pde_lid_scan s = {x, y, z, sigma, w, h, &j->rig.camera};
    uint8_t *raw = take(n), *mask = take(n), *gap = take(n);
    pde_real *lx = take(n * sizeof *lx), *ly = take(n * sizeof *ly), *lz = take(n * sizeof *lz);
    if (!raw || !mask || !gap || !lx || !ly || !lz) {
        printf("m4f: the arena is too small for the lid\n");
        return 1;
    }
    pde_lid_decoded(&s, raw);
    int filled = 0;
    int rc = fill(&s, MAX_HOLE_PX, NULL, &filled);
    if (rc) {
        return refused("hole filling", rc);
    }
    int where = -1;
    rc = pde_wound_margin_check(j->outline, j->outline_n, w, h, &where);
    if (rc) {
        printf("m4f: the outline is refused at vertex %d: %s\n", where, pde_strerror(rc));
        return 1;
    }
    pde_lid_masks mk;
    memset(&mk, 0, sizeof mk);
    mk.mask = mask;
    mk.gap = gap;
    mk.width = w;
    mk.height = h;
    size_t mark = arena_top, need = pde_lid_masks_workspace_size(j->outline, j->outline_n, w, h, NULL);
    void *work = take(need);
    rc = work == NULL ? PDE_ENOSPC : pde_lid_masks_make(j->outline, j->outline_n, NULL, &mk, work, need);
    arena_top = mark;
    if (rc) {
        return refused("the margin's masks", rc);
    }
    pde_lid_coverage_info cov;
    rc = pde_lid_coverage(raw, &mk, &cov);
    if (rc) {
        printf("m4f: too little decoded round the outline (gate %d): scan again\n", cov.shortfall);
        return 1;
    }
    rc = fill(&s, w * h, mask, &filled);
    if (rc) {
        return refused("hole filling in the margin", rc);
    }
    need = pde_lid_smooth_workspace_size(&mk);
    work = take(need);
    rc = work == NULL ? PDE_ENOSPC : pde_lid_smooth_bed(&s, &mk, SMOOTH_STEPS, work, need);
    arena_top = mark;
    if (rc) {
        return refused("the bed's smoothing", rc);
    }
    /* the fill in a wall's shadow: behind its shadow line (pdecore/lid.h) */
    pde_lid_shadow_info shi;
    rc = pde_lid_shadow_bound(&s, raw, status, mask, &j->rig, SHADOW_REACH_PX, &shi);
    if (rc) {
        return refused("the shadow's bound", rc);
    }
    const pde_real nan = pde_nan();
    for (size_t i = 0; i < n; i++) {
        lx[i] = ly[i] = lz[i] = nan;
    }
    pde_lid_info li;
    need = pde_lid_workspace_size(&mk, NULL);
    work = take(need);
    rc = work == NULL ? PDE_ENOSPC : pde_lid_build(&s, raw, &mk, NULL, lx, ly, lz, &li, work, need);
    arena_top = mark;
    if (rc) {
        return refused("the lid", rc);
    }
    pde_wound_input in;
    memset(&in, 0, sizeof in);
    pde_wound_surface bed = {x, y, z, w, h, w, 1}, lid = {lx, ly, lz, w, h, w, 1};
    pde_cview sv = {sigma, w, h, w};
    in.bed = bed;
    in.bed_sigma = sv;
    in.lid = lid;
    in.margin_xy = j->outline;
    in.margin_n = j->outline_n;
    in.margin_sd_mm = MARGIN_SD_MM;
    in.lid_sd_mm = li.lid_sd_mm;
    in.noise_corr_px = 1;
    in.max_depth_smooth_px = MAX_DEPTH_SMOOTH_PX; /* the averaged max depth, as the firmware's */
    size_t wb = pde_wound_workspace_size(&in);
    work = wb > 0 ? take(wb) : NULL;
    /* a refused input (query 0) gets pde_wound_measure's own code */
    rc = wb > 0 && work == NULL ? PDE_ENOSPC : pde_wound_measure(&in, work, wb, &out->m);
    arena_top = mark;
    if (rc) {
        return refused("the measurement", rc);
    }
    return 0;
}

static double rel_off(double a, double b)
{
    double d = a - b;
    d = d < 0 ? -d : d;
    return d / (b < 0 ? -b : b);
}

int main(void)
{
    job *j = &g_job;
    static result r;
    int bad = read_job(MCU_JOB_PATH, j);
    if (!bad) {
        bad = measure(j, &r);
    }
    if (bad) {
        printf("[  FAILED  ] 1 test(s): the m4f measurement\n");
        return 1;
    }
    double area = (double)r.m.value.area_mm2, vol = (double)r.m.value.volume_mm3;
    unsigned long text = (unsigned long)(uintptr_t)&__flash_end;
    unsigned long stat_ram = (unsigned long)(&__bss_end__ - &__bss_start__) - MCU_ARENA_BYTES;
    unsigned long heap = (unsigned long)((uint8_t *)_sbrk(0) - &end);
    unsigned long stack = cm_stack_used();
    unsigned long ram = stat_ram + (unsigned long)arena_peak + heap + stack;
    printf("m4f measurement: area %.2f mm2 volume %.2f mm3 max_depth %.3f mm; host area %.2f volume %.2f; "
           "text %lu B, ram %lu B, stack %lu B\n",
           area, vol, (double)r.m.value.max_depth_mm, j->host_area, j->host_volume, text, ram, stack);
    /* painting sees the words written: a stack that left the region fails here when it
     * wrote its bottom word; the chains of scripts/stack.py are the bound to trust */
    unsigned long region = (unsigned long)(&__stack_top - &__stack_limit);
    if (stack + 256u > region) {
        printf("m4f: the stack reached the bottom of its %lu B region\n", region);
        printf("[  FAILED  ] 1 test(s): the m4f measurement\n");
        return 1;
    }
    double da = rel_off(area, j->host_area), dv = rel_off(vol, j->host_volume);
    if (!(da <= AREA_TOL) || !(dv <= VOLUME_TOL)) {
        printf("m4f: area %.3f%% and volume %.3f%% off the host's (at most %.1f%% and %.1f%%)\n",
               100.0 * da, 100.0 * dv, 100.0 * AREA_TOL, 100.0 * VOLUME_TOL);
        printf("[  FAILED  ] 1 test(s): the m4f measurement\n");
        return 1;
    }
    printf("m4f: %dx%d, %d frames streamed, %.1f%% of the lit image decoded; area %.3f%%, volume %.3f%% "
           "off the host's; arena high-water %lu B after the scan, %lu B at the end\n",
           j->width, j->height, j->nframes, 100.0 * r.valid_fraction, 100.0 * da, 100.0 * dv,
           (unsigned long)g_scan_peak, (unsigned long)arena_peak);
    /* every figure of the report, named by pdecore's key table */
    printf("m4f report:");
    for (int i = 0; i < PDE_METRIC_COUNT; i++) {
        double v = (double)pde_metric_get(&r.m.value, i), sd = (double)pde_metric_get(&r.m.sd, i);
        if (sd > 0) {
            printf(" %s %.2f +- %.2f %s;", pde_metric_keys[i], v, sd, pde_metric_units[i]);
        } else {
            printf(" %s %.2f %s;", pde_metric_keys[i], v, pde_metric_units[i]);
        }
    }
    printf(" %.0f%% of the inside valid\n", 100.0 * (double)r.m.valid_fraction);
    printf("[  PASSED  ] 1 test(s).\n");
    return 0;
}
