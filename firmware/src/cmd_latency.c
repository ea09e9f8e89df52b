/*
 * `woundscan calibrate-latency DEVICE [--calibration FILE] [--projector SPEC]
 *  [--flashes N] [--save]`: flashes the projector black to white and watches the camera
 * for the first frame in the new light, several times; prints the latency from the
 * projector's report (vsync, page flip) to that frame, in microseconds and frames.
 * With --save the latency goes into the calibration file as projector_latency_us, which
 * measure then uses; otherwise give it to measure as --latency-us N.
 */
#include "fw/cmd_hw.h"
#include "fw/hw.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int fw_cmd_calibrate_latency(int argc, char **argv)
{
    fw_hw h;
    fw_hw_init(&h);
    h.no_sync = true;
    const char *device = NULL;
    int flashes = 3;
    bool save = false;
    char err[512] = "";
    for (int i = 2; i < argc; i++) {
        int r = fw_hw_arg(&h, argc, argv, &i, err, sizeof err);
        if (r < 0) {
            fprintf(stderr, "woundscan: calibrate-latency: %s (woundscan --help)\n", err);
            return 2;
        }
        if (r > 0) {
            continue;
        }
        if (strcmp(argv[i], "--flashes") == 0 && i + 1 < argc) {
            char *end;
            long n = strtol(argv[++i], &end, 10);
            if (*end != '\0' || n < 1 || n > 16) {
                fprintf(stderr, "woundscan: calibrate-latency: --flashes %s: 1 to 16 (woundscan --help)\n",
                        argv[i]);
                return 2;
            }
            flashes = (int)n;
        } else if (strcmp(argv[i], "--save") == 0) {
            save = true;
        } else if (argv[i][0] == '-' || device != NULL) {
            fprintf(stderr, "woundscan: calibrate-latency: unexpected argument '%s' (woundscan --help)\n",
                    argv[i]);
            return 2;
        } else {
            device = argv[i];
        }
    }
    if (device == NULL) {
        fprintf(stderr, "woundscan: calibrate-latency: name a device (woundscan --help)\n");
        return 2;
    }
    if (save && h.calibration == NULL) {
        fprintf(stderr, "woundscan: calibrate-latency: --save writes into --calibration FILE; give one "
                        "(woundscan --help)\n");
        return 2;
    }
    if (h.save_dir != NULL || h.latency_us >= 0) {
        fprintf(stderr, "woundscan: calibrate-latency: --save-capture and --latency-us belong to measure "
                        "(woundscan --help)\n");
        return 2;
    }
    if (fw_hw_open(&h, device, err, sizeof err) != 0) {
        fprintf(stderr, "woundscan: %s: %s\n", device, err);
        return 1;
    }
    fw_latency lat;
    int rc = fw_latency_measure(&h.dev, flashes, &lat, err, sizeof err);
    fw_hw_close(&h);
    if (rc == 0 && save) {
        rc = hal_calibration_set_latency(h.calibration, (double)lat.latency_us, err, sizeof err);
    }
    if (rc) {
        fprintf(stderr, "woundscan: %s: %s\n", device, err);
        return 1;
    }
    printf("latency: %lld us (%d frames of %lld us), over %d flashes (%lld..%lld us); dark %.1f DN, lit %.1f DN\n",
           (long long)lat.latency_us, lat.frames, (long long)lat.frame_period_us, lat.flashes,
           (long long)lat.min_us, (long long)lat.max_us, lat.dark_dn, lat.bright_dn);
    if (save) {
        printf("saved as projector_latency_us in %s\n", h.calibration);
    } else {
        printf("measure with --latency-us %lld, or run again with --calibration FILE --save\n",
               (long long)lat.latency_us);
    }
    return 0;
}
