/*
 * The pictures a nurse reads (docs/records.md, "Pictures"):
 *   - the measurement's overlay: the white frame, the wound coloured by depth below the
 *     lid, the margin (yellow), the aim point (cyan), a depth colour legend in mm and a
 *     10 mm scale bar (`woundscan measure --png`);
 *   - the history picture (`woundscan history --png`): the latest overlay cropped to
 *     the wound with its legend and scale bar, the date and the headline figures, and
 *     the area over the visits with the fitted exponential, its 95% band and the
 *     4-week mark (green on track, red not, grey without a rule).
 * Text is DejaVu Sans through FreeType (fw/draw.h).
 */
#ifndef WOUNDSCAN_FW_CHART_H
#define WOUNDSCAN_FW_CHART_H

#include "fw/draw.h"
#include "fw/history.h"
#include "fw/measure.h"
#include "fw/scan.h"

/* The overlay at the capture's size into im (fw_image_new'ed here). Returns 0 or -1. */
int fw_chart_overlay(fw_image *im, const fw_scan *s, const fw_measurement *m);

/* The surface's scale at the wound: millimetres per image pixel (the median distance
 * between horizontal neighbours in and round the margin), or 0 when unknown. */
double fw_chart_mm_per_px(const fw_scan *s, const fw_measurement *m);

/* A vertical depth legend (ramp 0..max_depth_mm, labelled in mm) in the box at (x, y)
 * of height h, and a 10 mm scale bar starting at (x, y) for px_per_mm image pixels per
 * millimetre; both on a light backing so that they read over any picture. */
void fw_chart_legend(fw_image *im, fw_font *f, int x, int y, int h, double max_depth_mm);
void fw_chart_scale_bar(fw_image *im, fw_font *f, int x, int y, double px_per_mm);

/* The history picture of one wound. s and m: the latest visit's capture measured again
 * (NULL: drawn without the overlay, with note saying why). Returns 0, or FW_EIO or FW_ENOMEM with err. */
int fw_chart_history_png(const char *path, const fw_history *h, const fw_scan *s,
                         const fw_measurement *m, const char *note, char *err, size_t errlen);

#endif
