/*
 * Files a scan or a measurement writes for people and other programs:
 *  - PLY (binary little-endian): the organised point grid as a triangle mesh, valid
 *    vertices only, faces from the pixel grid (two triangles per 2x2 block of valid
 *    pixels whose depths do not jump), so a capture's surface opens in MeshLab or
 *    CloudCompare; for a measurement, the bed and the lid, coloured apart;
 *  - PFM: camera Z in mm per pixel, NaN where invalid, as the capture format's truth
 *    depth map;
 *  - PNG: the white frame with the margin, the aim point, a depth colour map, its
 *    legend in mm and a 10 mm scale bar (fw/chart.h).
 */
#ifndef WOUNDSCAN_FW_OUTPUT_H
#define WOUNDSCAN_FW_OUTPUT_H

#include "fw/measure.h"
#include "fw/scan.h"

/* Each returns 0, or FW_EIO (the file could not be written) or FW_ENOMEM (fw/status.h),
 * with a one-line reason in err that names the path. */
int fw_write_scan_ply(const char *path, const fw_scan *s, char *err, size_t errlen);
int fw_write_scan_pfm(const char *path, const fw_scan *s, char *err, size_t errlen);
int fw_write_measure_ply(const char *path, const fw_scan *s, const fw_measurement *m, char *err,
                         size_t errlen);
int fw_write_overlay_png(const char *path, const fw_scan *s, const fw_measurement *m, char *err,
                         size_t errlen);

#endif
