/*
 * woundscan: the device application's command line (host build).
 *
 *   woundscan depth CAPTURE --ply OUT.ply [--pfm OUT.pfm] [--time] [--threads N]
 *   woundscan measure CAPTURE [--json] [--outline FILE] [--auto-margin] [--ply MESH.ply]
 *                     [--png OVERLAY.png] [--report-dir DIR] [--time]
 *   woundscan visit | history | export | template ...   (firmware/src/cmd_*.c, fw/cmd.h)
 *
 * CAPTURE is a capture directory (replayed through the HAL) or a device, NAME:ARG
 * ("sim:limb-ulcer,seed=3" renders a simulated wound on the fly). Exit status: 0
 * success; 1 failure, with one line saying why; 2 usage error.
 */
#include "fw/clock.h"
#include "fw/cmd_hw.h"
#include "fw/hw.h"
#include "fw/cmd.h"
#include "fw/measure.h"
#include "fw/outline.h"
#include "fw/output.h"
#include "fw/report.h"
#include "fw/scan.h"
#include "fw/status.h"
#include "fw/template.h"
#include "hal/backend.h"
#include "hal/capture.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

static const char *const usage_text =
    "usage: woundscan depth CAPTURE --ply OUT.ply [--pfm OUT.pfm] [--time] [--threads N]\n"
    "       woundscan measure CAPTURE [--json] [--outline FILE] [--auto-margin]\n"
    "                 [--ply MESH.ply] [--png OVERLAY.png] [--report-dir DIR] [--time]\n";

static void usage(FILE *f)
{
    fputs(usage_text, f);
    fputs(fw_cmd_hw_usage, f);
    fputs(fw_cmd_usage, f);
    fputs(fw_template_usage, f);
    fputs("CAPTURE: a capture directory, or a device NAME:ARG, one of:\n", f);
    for (int i = 0; hal_backend_at(i) != NULL; i++) {
        fprintf(f, "  %s\n", hal_backend_at(i)->usage);
    }
}

static int usage_error(const char *fmt, const char *arg)
{
    fprintf(stderr, "woundscan: ");
    fprintf(stderr, fmt, arg);
    fprintf(stderr, " (woundscan --help)\n");
    return 2;
}

static int fail(const char *what, const char *why)
{
    fprintf(stderr, "woundscan: %s: %s\n", what, why);
    return 1;
}

/* A capture directory becomes "replay:DIR"; anything with a backend prefix is a device. */
static void device_spec(const char *capture, char *spec, size_t len)
{
    struct stat st;
    const char *colon = strchr(capture, ':');
    if (stat(capture, &st) == 0 || colon == NULL) {
        snprintf(spec, len, "replay:%s", capture);
    } else {
        snprintf(spec, len, "%s", capture);
    }
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* `depth --time`: decode and triangulate the capture's frames, loaded once (those the
 * decoder reads: a passed-over frame is neither loaded nor given), several times, the
 * triangulator kept between runs (its first build is in the first run); the medians say
 * what the decoder and triangulation cost on this capture. */
static int time_depth(const hal_capture *cap, fw_scan *s, char *err, size_t errlen)
{
    const int runs = 7;
    int n = cap->nframes;
    size_t px = (size_t)cap->width * (size_t)cap->height;
    pde_sl_frame *views = calloc((size_t)n, sizeof *views);
    pde_pattern *pats = calloc((size_t)n, sizeof *pats);
    pde_sl_decoder *dec = malloc(sizeof *dec);
    if (views == NULL || pats == NULL || dec == NULL) {
        free(views);
        free(pats);
        free(dec);
        return fw_fail(err, errlen, FW_ENOMEM, "%d frames", n);
    }
    for (int k = 0; k < n; k++) {
        pats[k] = cap->frames[k].pattern;
    }
    pde_sl_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.width = cap->width;
    cfg.height = cap->height;
    cfg.bit_depth = cap->bit_depth;
    cfg.proj_width = cap->rig.projector.width;
    cfg.proj_height = cap->rig.projector.height;
    cfg.patterns = pats;
    cfg.count = n;
    int rc = pde_sl_check(&cfg);
    size_t need = rc == 0 ? pde_sl_workspace_size(&cfg) : 0;
    void *work = rc == 0 ? malloc(need) : NULL;
    if (rc == 0 && work == NULL) {
        rc = fw_fail(err, errlen, FW_ENOMEM, "the decoder's workspace");
    }
    if (rc == 0) {
        rc = pde_sl_init(dec, &cfg, work, need);
    }
    int nread = 0;
    for (int k = 0; rc == 0 && k < n; k++) {
        nread += pde_sl_reads(dec, k);
    }
    uint16_t *frames = rc == 0 ? malloc(px * (size_t)(nread > 0 ? nread : 1) * sizeof *frames) : NULL;
    if (rc == 0 && frames == NULL) {
        rc = fw_fail(err, errlen, FW_ENOMEM, "%d frames", nread);
    }
    for (int k = 0, j = 0; k < n && rc == 0; k++) {
        if (!pde_sl_reads(dec, k)) {
            continue; /* views[k].data stays NULL: never read */
        }
        rc = hal_capture_load_frame(cap, k, frames + px * (size_t)j, err, errlen);
        /* hal_capture_load_frame gives host-order 16-bit samples: Y16 is little-endian
         * on every host we build for */
        views[k].data = (const uint8_t *)(frames + px * (size_t)j);
        views[k].size = px * 2;
        views[k].width = cap->width;
        views[k].height = cap->height;
        views[k].stride = cap->width * 2;
        views[k].format = PDE_SL_Y16;
        views[k].bit_depth = cap->bit_depth;
        j++;
    }
    double td[16], tt[16];
    fw_ctx *tc = fw_ctx_new(); /* the triangulator built once, as a device keeps it */
    if (rc == 0 && tc == NULL) {
        rc = fw_fail(err, errlen, FW_ENOMEM, "a context");
    }
    for (int r = 0; rc == 0 && r < runs; r++) {
        double t0 = fw_now_ms();
        rc = pde_sl_init(dec, &cfg, work, need);
        if (rc == 0) {
            rc = pde_sl_fx_decode(dec, views, pats, n, s->x_q16, s->modulation, s->status);
        }
        td[r] = fw_now_ms() - t0;
        if (rc == 0) {
            rc = fw_scan_triangulate_in(tc, s, dec, 0, err, errlen);
            tt[r] = s->triangulate_ms;
        }
    }
    if (rc == 0) {
        qsort(td, runs, sizeof td[0], cmp_double);
        qsort(tt, runs, sizeof tt[0], cmp_double);
        printf("time: decode %.2f ms, triangulate %.2f ms (medians of %d runs over %d loaded frames "
               "of %d, %.2f ns per pixel per frame read for the decode)\n",
               td[runs / 2], tt[runs / 2], runs, nread, n,
               1e6 * td[runs / 2] / ((double)px * (nread > 0 ? nread : 1)));
    } else if (err[0] == '\0') {
        fw_fail(err, errlen, rc, "timing run failed");
    }
    fw_ctx_delete(tc);
    free(dec);
    free(work);
    free(frames);
    free(views);
    free(pats);
    return rc;
}

static void print_counts(const fw_scan *s)
{
    printf("valid pixels: %zu of %d, %.1f%% of the %zu lit\n", s->valid, s->width * s->height,
           100.0 * s->valid_fraction, s->lit);
    printf("rejected:");
    for (int k = 1; k < PDE_SL_NSTATUS; k++) {
        printf(" %s %u%s", pde_sl_status_name(k), s->counts[k], k + 1 < PDE_SL_NSTATUS ? "," : "\n");
    }
    size_t failed = (size_t)s->counts[PDE_SL_VALID] > s->valid ? s->counts[PDE_SL_VALID] - s->valid : 0;
    if (failed) {
        printf("decoded but not triangulated: %zu\n", failed);
    }
}

static int cmd_depth(int argc, char **argv)
{
    const char *capture = NULL, *ply = NULL, *pfm = NULL;
    bool timing = false;
    int threads = 0;
    for (int i = 2; i < argc; i++) {
        if (strcmp(argv[i], "--ply") == 0 && i + 1 < argc) {
            ply = argv[++i];
        } else if (strcmp(argv[i], "--threads") == 0 && i + 1 < argc) {
            char *end = NULL;
            long n = strtol(argv[++i], &end, 10);
            if (end == argv[i] || *end != '\0' || n < 1 || n > FW_POOL_MAX_THREADS) {
                return usage_error("depth: --threads %s: expected 1 to 16", argv[i]);
            }
            threads = (int)n;
        } else if (strcmp(argv[i], "--pfm") == 0 && i + 1 < argc) {
            pfm = argv[++i];
        } else if (strcmp(argv[i], "--time") == 0) {
            timing = true;
        } else if (strcmp(argv[i], "--help") == 0) {
            usage(stdout);
            return 0;
        } else if (argv[i][0] == '-' || capture != NULL) {
            return usage_error("depth: unexpected argument '%s'", argv[i]);
        } else {
            capture = argv[i];
        }
    }
    if (capture == NULL) {
        return usage_error("depth: %s", "name a capture");
    }
    if (ply == NULL && pfm == NULL && !timing) {
        return usage_error("depth: %s", "give --ply OUT.ply (and/or --pfm, --time)");
    }
    char spec[4200], err[512] = "";
    device_spec(capture, spec, sizeof spec);
    hal_device dev;
    const hal_backend *backend = NULL;
    if (hal_device_open(spec, &dev, &backend, err, sizeof err) != 0) {
        return fail(capture, err);
    }
    fw_scan s;
    fw_scan_opts so = fw_scan_defaults();
    so.keep_white = false;
    so.threads = threads;
    so.depth_only = ply == NULL; /* the PFM is Z alone */
    int rc = fw_scan_run(&dev, &so, &s, err, sizeof err);
    if (rc == 0) {
        print_counts(&s);
        if (ply != NULL) {
            rc = fw_write_scan_ply(ply, &s, err, sizeof err);
        }
        if (rc == 0 && pfm != NULL) {
            rc = fw_write_scan_pfm(pfm, &s, err, sizeof err);
        }
        if (rc == 0 && timing) {
            if (strncmp(spec, "replay:", 7) == 0) {
                rc = time_depth(dev.capture, &s, err, sizeof err);
            } else {
                printf("time: session+decode %.2f ms, triangulate %.2f ms (one run through the device)\n",
                       s.decode_ms, s.triangulate_ms);
            }
        }
        fw_scan_free(&s);
    }
    backend->close(&dev);
    return rc ? fail(capture, err) : 0;
}

static int write_text_file(const char *dir, const char *name, const fw_report *r, bool json,
                           char *err, size_t errlen)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return FW_EIO;
    }
    int rc = json ? fw_report_write_json(r, f) : fw_report_write_text(r, f);
    if (fclose(f) != 0 || rc != 0) {
        return fw_fail(err, errlen, rc != 0 ? rc : FW_EIO, "%s", path);
    }
    return 0;
}

static int cmd_measure(int argc, char **argv)
{
    const char *capture = NULL, *outline = NULL, *ply = NULL, *png = NULL, *rdir = NULL;
    bool json = false, timing = false;
    fw_measure_opts mo = fw_measure_defaults();
    fw_hw hw;
    fw_hw_init(&hw);
    char hwerr[512];
    for (int i = 2; i < argc; i++) {
        int hr = fw_hw_arg(&hw, argc, argv, &i, hwerr, sizeof hwerr);
        if (hr != 0) {
            if (hr < 0) {
                return usage_error("measure: %s", hwerr);
            }
        } else if (strcmp(argv[i], "--json") == 0) {
            json = true;
        } else if (strcmp(argv[i], "--auto-margin") == 0) {
            mo.auto_margin = true;
        } else if (strcmp(argv[i], "--time") == 0) {
            timing = true;
        } else if (strcmp(argv[i], "--outline") == 0 && i + 1 < argc) {
            outline = argv[++i];
        } else if (strcmp(argv[i], "--ply") == 0 && i + 1 < argc) {
            ply = argv[++i];
        } else if (strcmp(argv[i], "--png") == 0 && i + 1 < argc) {
            png = argv[++i];
        } else if (strcmp(argv[i], "--report-dir") == 0 && i + 1 < argc) {
            rdir = argv[++i];
        } else if (strcmp(argv[i], "--help") == 0) {
            usage(stdout);
            return 0;
        } else if (argv[i][0] == '-' || capture != NULL) {
            return usage_error("measure: unexpected argument '%s'", argv[i]);
        } else {
            capture = argv[i];
        }
    }
    if (capture == NULL) {
        return usage_error("measure: %s", "name a capture");
    }
    char spec[4200], err[512] = "";
    double *xy = NULL;
    if (outline != NULL) {
        if (fw_outline_read(outline, &xy, &mo.outline_n, err, sizeof err) != 0) {
            fprintf(stderr, "woundscan: %s\n", err);
            return 1;
        }
        mo.outline = xy;
    }
    device_spec(capture, spec, sizeof spec);
    if (fw_hw_open(&hw, spec, err, sizeof err) != 0) {
        free(xy);
        return fail(capture, err);
    }
    hal_device dev = hw.dev;
    double t0 = fw_now_ms();
    fw_scan s;
    fw_scan_opts so = fw_hw_scan_opts(&hw);
    int rc = fw_scan_run(&dev, &so, &s, err, sizeof err);
    if (rc == 0) {
        rc = fw_hw_finish(&hw, err, sizeof err);
    }
    fw_measurement m;
    memset(&m, 0, sizeof m);
    if (rc == 0) {
        rc = fw_measure(&s, dev.capture, &mo, &m, err, sizeof err);
        double total = fw_now_ms() - t0;
        if (rc == 0) {
            snprintf(m.report.capture, sizeof m.report.capture, "%s", capture);
            rc = json ? fw_report_write_json(&m.report, stdout) : fw_report_write_text(&m.report, stdout);
            if (rc == 0 && ply != NULL) {
                rc = fw_write_measure_ply(ply, &s, &m, err, sizeof err);
            }
            if (rc == 0 && png != NULL) {
                rc = fw_write_overlay_png(png, &s, &m, err, sizeof err);
            }
            if (rc == 0 && rdir != NULL) {
                rc = write_text_file(rdir, "report.txt", &m.report, false, err, sizeof err);
                if (rc == 0) {
                    rc = write_text_file(rdir, "report.json", &m.report, true, err, sizeof err);
                }
            }
            if (rc == 0 && timing) {
                fprintf(json ? stderr : stdout,
                        "time: session+decode %.1f ms, triangulate %.1f ms, fill %.1f ms, margin %.1f ms, "
                        "lid %.1f ms, metrics %.1f ms, model %.1f ms, record %.2f ms; total %.1f ms\n",
                        s.decode_ms, s.triangulate_ms, m.t_fill, m.t_margin, m.t_lid, m.t_metrics,
                        m.t_model, m.t_record, total);
            }
        }
        fw_measurement_free(&m);
        fw_scan_free(&s);
    }
    fw_hw_close(&hw);
    free(xy);
    if (rc != 0 && err[0] == '\0') {
        fw_fail(err, sizeof err, rc, "the report");
    }
    return rc ? fail(capture, err) : 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "help") == 0) {
        usage(stdout);
        return 0;
    }
    if (strcmp(argv[1], "depth") == 0) {
        return cmd_depth(argc, argv);
    }
    if (strcmp(argv[1], "measure") == 0) {
        return cmd_measure(argc, argv);
    }
    if (strcmp(argv[1], "devices") == 0) {
        return fw_cmd_devices(argc, argv);
    }
    if (strcmp(argv[1], "calibrate-latency") == 0) {
        return fw_cmd_calibrate_latency(argc, argv);
    }
    if (strcmp(argv[1], "visit") == 0) {
        return fw_cmd_visit(argc, argv);
    }
    if (strcmp(argv[1], "history") == 0) {
        return fw_cmd_history(argc, argv);
    }
    if (strcmp(argv[1], "export") == 0) {
        return fw_cmd_export(argc, argv);
    }
    if (strcmp(argv[1], "template") == 0) {
        return fw_cmd_template(argc, argv);
    }
    return usage_error("unknown command '%s'", argv[1]);
}
