/*
 * Pictures for people: an RGB image in memory, lines and boxes, text through FreeType
 * with Debian's DejaVu Sans, the depth colour ramp, and PNG output (libpng).
 */
#ifndef WOUNDSCAN_FW_DRAW_H
#define WOUNDSCAN_FW_DRAW_H

#include <stddef.h>
#include <stdint.h>

#define FW_FONT_PATH "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"
#define FW_FONT_BOLD_PATH "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf"

typedef struct fw_image {
    int w, h;
    uint8_t *rgb;            /* w * h * 3, row-major; owned */
} fw_image;

/* A w x h image filled with bg. Returns 0, FW_ENOMEM or FW_EINVAL (a size outside 1..16384). */
int fw_image_new(fw_image *im, int w, int h, const uint8_t bg[3]);
void fw_image_free(fw_image *im);

void fw_image_rect(fw_image *im, int x, int y, int w, int h, const uint8_t c[3]);
/* blends c over the box with opacity a in [0, 1] */
void fw_image_shade(fw_image *im, int x, int y, int w, int h, const uint8_t c[3], double a);
/* a line width px wide (>= 1); dash > 0: dashes of that length */
void fw_image_line(fw_image *im, double x0, double y0, double x1, double y1, double width,
                   const uint8_t c[3], double dash);
/* a filled disc of radius r (antialiased edge) */
void fw_image_disc(fw_image *im, double x, double y, double r, const uint8_t c[3]);
/* copies src's box (sx, sy, sw, sh) scaled into dst's box (dx, dy, dw, dh), bilinear */
void fw_image_blit(fw_image *dst, int dx, int dy, int dw, int dh, const fw_image *src, int sx,
                   int sy, int sw, int sh);

int fw_image_write_png(const fw_image *im, const char *path, char *err, size_t errlen);

/* the depth ramp (blue, green, yellow, red) for t in [0, 1] */
void fw_depth_colour(double t, uint8_t rgb[3]);

typedef struct fw_font fw_font;

/* Opens DejaVu Sans (and its bold when present). Returns 0, or FW_EIO or FW_ENOMEM with a one-line reason
 * ("font /usr/share/...: not found; install fonts-dejavu-core"). */
int fw_font_open(fw_font **out, char *err, size_t errlen);
void fw_font_close(fw_font *f);

/* Draws UTF-8 text with its baseline at (x, y), size px pixels (em), bold or not;
 * returns the width drawn in pixels. fw_text_width measures without drawing. */
int fw_text(fw_image *im, fw_font *f, int x, int y, int px, int bold, const uint8_t c[3],
            const char *utf8);
int fw_text_width(fw_font *f, int px, int bold, const char *utf8);

#endif
