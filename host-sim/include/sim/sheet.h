/*
 * Contact sheets: a PNG grid of thumbnails of a capture's frames (and of its truth
 * maps), each labelled, with polygons (margin, outline) drawn over chosen tiles, so
 * that a person can look at a capture at a glance.
 */
#ifndef WOUNDSIM_SHEET_H
#define WOUNDSIM_SHEET_H

#include <stddef.h>
#include <stdint.h>

#define SIM_SHEET_LABEL 48

typedef struct sim_sheet_poly {
    const double (*pts)[2];  /* image coordinates of the source frame */
    int n;
    uint8_t rgb[3];
} sim_sheet_poly;

typedef struct sim_sheet_tile {
    /* one of: grey pixels (value - black) / (maxval - black), or float values mapped
     * through a colour ramp from vmin to vmax (NaN drawn black), or 8-bit RGB */
    const uint16_t *grey;
    int black, maxval;
    const float *values;
    float vmin, vmax;
    const uint8_t *rgb;
    char label[SIM_SHEET_LABEL];
    sim_sheet_poly poly[2];   /* n = 0: none */
} sim_sheet_tile;

/* Writes a PNG of ntiles tiles of W x H source pixels, each shrunk by `shrink`
 * (box filter), `cols` per row, with a label strip under each. Returns 0, or -1 with
 * the reason in err. */
int sim_sheet_png(const char *path, int W, int H, const sim_sheet_tile *tiles, int ntiles,
                  int cols, int shrink, char *err, size_t errlen);

/* A short label of a pattern ("gray x b9 inv", "phase x 32/4 s1"). */
struct pde_pattern;
void sim_pattern_label(const struct pde_pattern *p, char *out, size_t len);

#endif
