/*
 * Images, lines, FreeType text and PNG output (fw/draw.h).
 */
#include "fw/status.h"
#include "fw/draw.h"

#include <errno.h>
#include <ft2build.h>
#include FT_FREETYPE_H
#include <math.h>
#include <png.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

struct fw_font {
    FT_Library lib;
    FT_Face face[2];
};

int fw_image_new(fw_image *im, int w, int h, const uint8_t bg[3])
{
    im->w = im->h = 0;
    im->rgb = NULL;
    if (w < 1 || h < 1 || w > 16384 || h > 16384) {
        return FW_EINVAL;
    }
    im->rgb = malloc((size_t)w * (size_t)h * 3);
    if (im->rgb == NULL) {
        return FW_ENOMEM;
    }
    im->w = w;
    im->h = h;
    for (size_t k = 0; k < (size_t)w * (size_t)h; k++) {
        memcpy(im->rgb + 3 * k, bg, 3);
    }
    return 0;
}

void fw_image_free(fw_image *im)
{
    free(im->rgb);
    im->rgb = NULL;
    im->w = im->h = 0;
}

static void blend(fw_image *im, int x, int y, const uint8_t c[3], double a)
{
    if (x < 0 || y < 0 || x >= im->w || y >= im->h || a <= 0) {
        return;
    }
    uint8_t *p = im->rgb + 3 * ((size_t)y * (size_t)im->w + (size_t)x);
    a = a > 1 ? 1 : a;
    for (int i = 0; i < 3; i++) {
        p[i] = (uint8_t)lround(p[i] + a * (c[i] - p[i]));
    }
}

void fw_image_shade(fw_image *im, int x, int y, int w, int h, const uint8_t c[3], double a)
{
    for (int j = y; j < y + h; j++) {
        for (int i = x; i < x + w; i++) {
            blend(im, i, j, c, a);
        }
    }
}

void fw_image_rect(fw_image *im, int x, int y, int w, int h, const uint8_t c[3])
{
    fw_image_shade(im, x, y, w, h, c, 1.0);
}

void fw_image_line(fw_image *im, double x0, double y0, double x1, double y1, double width,
                   const uint8_t c[3], double dash)
{
    double len = hypot(x1 - x0, y1 - y0);
    int steps = (int)ceil(len * 2) + 1;
    double r = 0.5 * (width < 1 ? 1 : width);
    for (int i = 0; i <= steps; i++) {
        double t = (double)i / steps;
        if (dash > 0 && fmod(t * len, 2 * dash) > dash) {
            continue;
        }
        double x = x0 + t * (x1 - x0), y = y0 + t * (y1 - y0);
        for (int yy = (int)floor(y - r); yy <= (int)ceil(y + r); yy++) {
            for (int xx = (int)floor(x - r); xx <= (int)ceil(x + r); xx++) {
                double d = hypot(xx - x, yy - y);
                if (d <= r + 0.5) {
                    blend(im, xx, yy, c, d <= r - 0.5 ? 1.0 : r + 0.5 - d);
                }
            }
        }
    }
}

void fw_image_disc(fw_image *im, double x, double y, double r, const uint8_t c[3])
{
    for (int yy = (int)floor(y - r - 1); yy <= (int)ceil(y + r + 1); yy++) {
        for (int xx = (int)floor(x - r - 1); xx <= (int)ceil(x + r + 1); xx++) {
            double d = hypot(xx - x, yy - y);
            blend(im, xx, yy, c, d <= r - 0.5 ? 1.0 : r + 0.5 - d);
        }
    }
}

void fw_image_blit(fw_image *dst, int dx, int dy, int dw, int dh, const fw_image *src, int sx,
                   int sy, int sw, int sh)
{
    for (int j = 0; j < dh; j++) {
        double v = sy + (j + 0.5) * sh / (double)dh - 0.5;
        int v0 = (int)floor(v);
        double fv = v - v0;
        for (int i = 0; i < dw; i++) {
            double u = sx + (i + 0.5) * sw / (double)dw - 0.5;
            int u0 = (int)floor(u);
            double fu = u - u0;
            double acc[3] = {0, 0, 0};
            for (int q = 0; q < 4; q++) {
                int uu = u0 + (q & 1), vv = v0 + (q >> 1);
                uu = uu < 0 ? 0 : uu >= src->w ? src->w - 1 : uu;
                vv = vv < 0 ? 0 : vv >= src->h ? src->h - 1 : vv;
                double wgt = ((q & 1) ? fu : 1 - fu) * ((q >> 1) ? fv : 1 - fv);
                const uint8_t *p = src->rgb + 3 * ((size_t)vv * (size_t)src->w + (size_t)uu);
                for (int k = 0; k < 3; k++) {
                    acc[k] += wgt * p[k];
                }
            }
            int x = dx + i, y = dy + j;
            if (x >= 0 && y >= 0 && x < dst->w && y < dst->h) {
                uint8_t *p = dst->rgb + 3 * ((size_t)y * (size_t)dst->w + (size_t)x);
                for (int k = 0; k < 3; k++) {
                    p[k] = (uint8_t)lround(acc[k]);
                }
            }
        }
    }
}

int fw_image_write_png(const fw_image *im, const char *path, char *err, size_t errlen)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return FW_EIO;
    }
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    if (png == NULL || info == NULL || setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        fclose(f);
        unlink(path);
        snprintf(err, errlen, "%s: PNG encoding failed", path);
        return FW_EIO;
    }
    png_init_io(png, f);
    png_set_IHDR(png, info, (png_uint_32)im->w, (png_uint_32)im->h, 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int y = 0; y < im->h; y++) {
        png_write_row(png, im->rgb + 3 * (size_t)y * (size_t)im->w);
    }
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    if (fclose(f) != 0) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return FW_EIO;
    }
    return 0;
}

void fw_depth_colour(double t, uint8_t rgb[3])
{
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    double r = t < 0.5 ? 0 : (t - 0.5) * 2;
    double g = t < 0.5 ? t * 2 : 1 - (t - 0.5) * 1.2;
    double b = t < 0.5 ? 1 - t * 2 : 0;
    rgb[0] = (uint8_t)(255 * r);
    rgb[1] = (uint8_t)(255 * g);
    rgb[2] = (uint8_t)(255 * b);
}

int fw_font_open(fw_font **out, char *err, size_t errlen)
{
    *out = NULL;
    if (access(FW_FONT_PATH, R_OK) != 0) {
        snprintf(err, errlen, "font %s: not found (install Debian's fonts-dejavu-core)", FW_FONT_PATH);
        return FW_EIO;
    }
    fw_font *f = calloc(1, sizeof *f);
    if (f == NULL || FT_Init_FreeType(&f->lib) != 0) {
        free(f);
        snprintf(err, errlen, "FreeType could not start");
        return FW_ENOMEM;
    }
    if (FT_New_Face(f->lib, FW_FONT_PATH, 0, &f->face[0]) != 0) {
        FT_Done_FreeType(f->lib);
        free(f);
        snprintf(err, errlen, "font %s: FreeType cannot read it", FW_FONT_PATH);
        return FW_EIO;
    }
    if (access(FW_FONT_BOLD_PATH, R_OK) != 0 ||
        FT_New_Face(f->lib, FW_FONT_BOLD_PATH, 0, &f->face[1]) != 0) {
        f->face[1] = NULL;
    }
    *out = f;
    return 0;
}

void fw_font_close(fw_font *f)
{
    if (f != NULL) {
        for (int i = 0; i < 2; i++) {
            if (f->face[i] != NULL) {
                FT_Done_Face(f->face[i]);
            }
        }
        FT_Done_FreeType(f->lib);
        free(f);
    }
}

/* the next code point of UTF-8 text (invalid bytes read as '?') */
static unsigned next_cp(const char **s)
{
    const unsigned char *p = (const unsigned char *)*s;
    unsigned c = *p++;
    int more = c >= 0xf0 ? 3 : c >= 0xe0 ? 2 : c >= 0xc0 ? 1 : 0;
    if (c >= 0x80 && more == 0) {
        c = '?';
    } else if (more > 0) {
        c &= 0x3fu >> more;
        for (int i = 0; i < more; i++) {
            if ((*p & 0xc0) != 0x80) {
                c = '?';
                break;
            }
            c = (c << 6) | (*p++ & 0x3fu);
        }
    }
    *s = (const char *)p;
    return c;
}

static int draw_text(fw_image *im, fw_font *f, int x, int y, int px, int bold, const uint8_t c[3],
                     const char *s)
{
    FT_Face face = bold && f->face[1] != NULL ? f->face[1] : f->face[0];
    if (FT_Set_Pixel_Sizes(face, 0, (FT_UInt)(px > 2 ? px : 2)) != 0) {
        return 0;
    }
    int pen = x;
    while (*s) {
        unsigned cp = next_cp(&s);
        if (FT_Load_Char(face, cp, im != NULL ? FT_LOAD_RENDER : FT_LOAD_DEFAULT) != 0) {
            continue;
        }
        FT_GlyphSlot g = face->glyph;
        if (im != NULL) {
            const FT_Bitmap *b = &g->bitmap;
            for (unsigned r = 0; r < b->rows; r++) {
                for (unsigned q = 0; q < b->width; q++) {
                    double a = b->buffer[r * (unsigned)b->pitch + q] / 255.0;
                    blend(im, pen + g->bitmap_left + (int)q, y - g->bitmap_top + (int)r, c, a);
                }
            }
        }
        pen += (int)(g->advance.x >> 6);
    }
    return pen - x;
}

int fw_text(fw_image *im, fw_font *f, int x, int y, int px, int bold, const uint8_t c[3],
            const char *utf8)
{
    return draw_text(im, f, x, y, px, bold, c, utf8);
}

int fw_text_width(fw_font *f, int px, int bold, const char *utf8)
{
    return draw_text(NULL, f, 0, 0, px, bold, NULL, utf8);
}
