/*
 * Contact sheets in PNG (libpng): shrunk tiles, a label under each in a small 5x7
 * bitmap font, polygons over tiles.
 */
#include "sim/util.h"
#include "sim/sheet.h"

#include <math.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pdecore/pattern.h"

#define fail sim_fail

/* 5x7 glyphs, rows top to bottom, '#' = ink */
typedef struct glyph {
    char c;
    const char *rows; /* 35 characters */
} glyph;

static const glyph g_font[] = {
    {'0', ".###.#...##..###.#.###..##...#.###."},
    {'1', "..#...##....#....#....#....#...###."},
    {'2', ".###.#...#....#...#...#...#...#####"},
    {'3', "#####...#...#.....#.....##...#.###."},
    {'4', "...#...##..#.#.#..#.#####...#....#."},
    {'5', "######....####.....#....##...#.###."},
    {'6', "..##..#...#....####.#...##...#.###."},
    {'7', "#####....#...#...#...#....#....#..."},
    {'8', ".###.#...##...#.###.#...##...#.###."},
    {'9', ".###.#...##...#.####....#...#..##.."},
    {'a', "...........###.....#.#####...#.####"},
    {'b', "#....#....#.##.##..##...##...#####."},
    {'c', "...........###.#....#....#...#.###."},
    {'d', "....#....#.##.##..###...##...#.####"},
    {'e', "...........###.#...#######.....###."},
    {'f', "..##..#..#.#...###...#....#....#..."},
    {'g', "......#####...#.####....##...#.###."},
    {'h', "#....#....#.##.##..##...##...##...#"},
    {'i', "..#........##....#....#....#...###."},
    {'j', "...#........##....#....#.#..#..##.."},
    {'k', "#....#....#..#.#.#..##...#.#..#..#."},
    {'l', ".##....#....#....#....#....#...###."},
    {'m', "..........##.#.#.#.##.#.##...##...#"},
    {'n', "..........#.##.##..##...##...##...#"},
    {'o', "...........###.#...##...##...#.###."},
    {'p', "..........####.#...#####.#....#...."},
    {'q', "...........##.##..##.####....#....#"},
    {'r', "..........#.##.##..##....#....#...."},
    {'s', "...........###.#.....###.....#####."},
    {'t', ".#....#...###...#....#....#..#..##."},
    {'u', "..........#...##...##...##..##.##.#"},
    {'v', "..........#...##...##...#.#.#...#.."},
    {'w', "..........#...##...##.#.##.#.#.#.#."},
    {'x', "..........#...#.#.#...#...#.#.#...#"},
    {'y', "..........#...##...#.####....#.###."},
    {'z', "..........#####...#...#...#...#####"},
    {' ', "..................................."},
    {'.', "..........................##...##.."},
    {'-', "...............#####..............."},
    {'/', ".........#...#...#...#...#........."},
    {':', "......##...##........##...##......."},
    {'=', "..........#####.....#####.........."},
    {'_', "..............................#####"},
    {'(', "..#...#...#....#....#.....#.....#.."},
    {')', "..#.....#.....#....#....#...#...#.."},
    {'%', "##...##..#...#...#...#...#..##...##"},
    {'+', ".......#....#..#####..#....#......."},
};

static const char *glyph_rows(char c)
{
    if (c >= 'A' && c <= 'Z') {
        c = (char)(c - 'A' + 'a');
    }
    for (size_t i = 0; i < sizeof g_font / sizeof g_font[0]; i++) {
        if (g_font[i].c == c) {
            return g_font[i].rows;
        }
    }
    return NULL;
}

static void put(uint8_t *img, int IW, int IH, int x, int y, const uint8_t rgb[3])
{
    if (x < 0 || y < 0 || x >= IW || y >= IH) {
        return;
    }
    uint8_t *p = img + 3 * ((size_t)y * IW + x);
    p[0] = rgb[0];
    p[1] = rgb[1];
    p[2] = rgb[2];
}

static void draw_text(uint8_t *img, int IW, int IH, int x0, int y0, const char *s, int scale,
                      const uint8_t rgb[3])
{
    for (int k = 0; s[k] != '\0'; k++) {
        const char *g = glyph_rows(s[k]);
        if (g != NULL && strlen(g) >= 35) {
            for (int r = 0; r < 7; r++) {
                for (int c = 0; c < 5; c++) {
                    if (g[r * 5 + c] == '#') {
                        for (int dy = 0; dy < scale; dy++) {
                            for (int dx = 0; dx < scale; dx++) {
                                put(img, IW, IH, x0 + (6 * k + c) * scale + dx, y0 + r * scale + dy, rgb);
                            }
                        }
                    }
                }
            }
        }
    }
}

static void draw_line(uint8_t *img, int IW, int IH, double x0, double y0, double x1, double y1,
                      const uint8_t rgb[3], int xmin, int ymin, int xmax, int ymax)
{
    if (!isfinite(x0) || !isfinite(y0) || !isfinite(x1) || !isfinite(y1)) {
        return;
    }
    double len = fmax(fabs(x1 - x0), fabs(y1 - y0));
    int n = (int)ceil(len) + 1;
    if (n > 100000) {
        return;
    }
    for (int i = 0; i <= n; i++) {
        double t = (double)i / n;
        int x = (int)floor(x0 + t * (x1 - x0) + 0.5), y = (int)floor(y0 + t * (y1 - y0) + 0.5);
        if (x >= xmin && x < xmax && y >= ymin && y < ymax) {
            put(img, IW, IH, x, y, rgb);
        }
    }
}

static void ramp(double t, uint8_t rgb[3])
{
    /* blue, cyan, green, yellow, red */
    static const double k[5][3] = {{0.1, 0.1, 0.9}, {0.0, 0.8, 0.9}, {0.1, 0.8, 0.1},
                                   {0.95, 0.9, 0.1}, {0.9, 0.1, 0.1}};
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    double x = t * 4.0;
    int i = (int)x;
    if (i > 3) {
        i = 3;
    }
    double f = x - i;
    for (int c = 0; c < 3; c++) {
        rgb[c] = (uint8_t)(255.0 * (k[i][c] + (k[i + 1][c] - k[i][c]) * f) + 0.5);
    }
}

int sim_sheet_png(const char *path, int W, int H, const sim_sheet_tile *tiles, int ntiles,
                  int cols, int shrink, char *err, size_t errlen)
{
    if (W < 1 || H < 1 || ntiles < 1 || cols < 1 || shrink < 1) {
        return fail(err, errlen, "sheet: nothing to draw");
    }
    const int tw = (W + shrink - 1) / shrink, th = (H + shrink - 1) / shrink;
    const int label_h = 20, gap = 4;
    const int rows = (ntiles + cols - 1) / cols;
    const int IW = cols * (tw + gap) + gap, IH = rows * (th + label_h + gap) + gap;
    uint8_t *img = calloc((size_t)IW * IH, 3);
    if (img == NULL) {
        return fail(err, errlen, "sheet: out of memory");
    }
    memset(img, 40, (size_t)IW * IH * 3);
    const uint8_t white[3] = {235, 235, 235};
    for (int k = 0; k < ntiles; k++) {
        const sim_sheet_tile *t = &tiles[k];
        int ox = gap + (k % cols) * (tw + gap), oy = gap + (k / cols) * (th + label_h + gap);
        for (int y = 0; y < th; y++) {
            for (int x = 0; x < tw; x++) {
                double acc[3] = {0, 0, 0};
                int cnt = 0, nan = 0;
                for (int dy = 0; dy < shrink; dy++) {
                    int sy = y * shrink + dy;
                    if (sy >= H) {
                        break;
                    }
                    for (int dx = 0; dx < shrink; dx++) {
                        int sx = x * shrink + dx;
                        if (sx >= W) {
                            break;
                        }
                        size_t p = (size_t)sy * W + sx;
                        if (t->rgb != NULL) {
                            for (int c = 0; c < 3; c++) {
                                acc[c] += t->rgb[3 * p + c];
                            }
                        } else if (t->values != NULL) {
                            if (isfinite(t->values[p])) {
                                acc[0] += t->values[p];
                            } else {
                                nan++;
                            }
                        } else if (t->grey != NULL) {
                            acc[0] += t->grey[p];
                        }
                        cnt++;
                    }
                }
                uint8_t px[3] = {0, 0, 0};
                if (t->rgb != NULL) {
                    for (int c = 0; c < 3; c++) {
                        px[c] = (uint8_t)(acc[c] / cnt + 0.5);
                    }
                } else if (t->values != NULL) {
                    if (cnt - nan > 0 && nan * 2 < cnt) {
                        double v = acc[0] / (cnt - nan);
                        ramp(t->vmax > t->vmin ? (v - t->vmin) / (t->vmax - t->vmin) : 0.5, px);
                    }
                } else if (t->grey != NULL) {
                    double range = t->maxval - t->black;
                    double v = range > 0 ? (acc[0] / cnt - t->black) / range : 0;
                    v = v < 0 ? 0 : (v > 1 ? 1 : v);
                    /* display gamma, so dark frames stay readable */
                    uint8_t g = (uint8_t)(255.0 * pow(v, 1.0 / 2.2) + 0.5);
                    px[0] = px[1] = px[2] = g;
                }
                put(img, IW, IH, ox + x, oy + y, px);
            }
        }
        for (int q = 0; q < 2; q++) {
            const sim_sheet_poly *pl = &t->poly[q];
            for (int i = 0; i < pl->n; i++) {
                const double *a = pl->pts[i], *b = pl->pts[(i + 1) % pl->n];
                draw_line(img, IW, IH, ox + a[0] / shrink, oy + a[1] / shrink, ox + b[0] / shrink,
                          oy + b[1] / shrink, pl->rgb, ox, oy, ox + tw, oy + th);
            }
        }
        char lab[SIM_SHEET_LABEL];
        snprintf(lab, sizeof lab, "%s", t->label);
        int maxch = tw / 12;
        if (maxch >= 0 && maxch < (int)sizeof lab) {
            lab[maxch] = '\0';
        }
        draw_text(img, IW, IH, ox + 2, oy + th + 3, lab, 2, white);
    }
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        free(img);
        return fail(err, errlen, "%s: cannot create", path);
    }
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png != NULL ? png_create_info_struct(png) : NULL;
    if (png == NULL || info == NULL) {
        png_destroy_write_struct(&png, &info);
        fclose(f);
        free(img);
        return fail(err, errlen, "%s: libpng failed", path);
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        fclose(f);
        free(img);
        return fail(err, errlen, "%s: write error", path);
    }
    png_init_io(png, f);
    png_set_IHDR(png, info, (png_uint_32)IW, (png_uint_32)IH, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int y = 0; y < IH; y++) {
        png_write_row(png, img + 3 * (size_t)y * IW);
    }
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    free(img);
    if (fclose(f) != 0) {
        return fail(err, errlen, "%s: write error", path);
    }
    return 0;
}

void sim_pattern_label(const struct pde_pattern *p, char *out, size_t len)
{
    const char *ax = p->axis == PDE_AXIS_Y ? "y" : "x";
    switch (p->kind) {
    case PDE_PATTERN_WHITE:
        snprintf(out, len, "white");
        break;
    case PDE_PATTERN_BLACK:
        snprintf(out, len, "black");
        break;
    case PDE_PATTERN_GRAY:
        snprintf(out, len, "gray %s b%d%s", ax, p->bit, p->inverted ? " inv" : "");
        break;
    case PDE_PATTERN_PHASE:
        snprintf(out, len, "phase %s %g/%d s%d", ax, (double)p->period, p->steps, p->step);
        break;
    default:
        snprintf(out, len, "?");
        break;
    }
}
