/*
 * opencv_peer CAPTURE [RESULT]: the peer that issue 11 compares WoundScan with. Decodes
 * a capture's Gray code frames with OpenCV's structured_light GrayCodePattern::
 * getProjPixel, every camera pixel, in process, and prints one JSON line: the decode's
 * CPU time (this thread) and the pixels it decoded. RESULT, when given, receives the
 * decode's CPU ms alone (for bench/bench_speed.c).
 *
 * The capture must hold the Gray pairs OpenCV's layout needs: for a W x H projector,
 * ceil(log2 W) column bits and ceil(log2 H) row bits, each pattern followed by its
 * inverse, highest bit first (the "opencv46" set: white, black, column pairs 9..0, a
 * phase, row pairs 9..0). The frames are loaded (hal/capture.h) and scaled to 8 bits,
 * OpenCV's input, before the clock starts; the white and black frames are not used by
 * getProjPixel.
 *
 * Built only when pkg-config finds opencv4 (Debian's libopencv-contrib-dev); the one
 * C++ program of tools/, for this harness.
 */
#include <opencv2/core.hpp>
#include <opencv2/structured_light.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <vector>

#include "hal/capture.h"

static double cpu_ms()
{
    timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return 1e3 * (double)t.tv_sec + 1e-6 * (double)t.tv_nsec;
}

static int bits_for(int n)
{
    int b = 0;
    while ((1 << b) < n) {
        b++;
    }
    return b;
}

int main(int argc, char **argv)
{
    if (argc < 2 || argc > 3) {
        std::fprintf(stderr, "usage: opencv_peer CAPTURE [RESULT]\n");
        return 2;
    }
    hal_capture *cap = static_cast<hal_capture *>(std::malloc(sizeof *cap));
    if (cap == nullptr) {
        std::fprintf(stderr, "opencv_peer: out of memory\n");
        return 1;
    }
    hal_capture_init(cap);
    char err[512] = "";
    if (hal_capture_read(argv[1], cap, err, sizeof err) != 0) {
        std::fprintf(stderr, "opencv_peer: %s: %s\n", argv[1], err);
        return 1;
    }
    const int pw = cap->rig.projector.width, ph = cap->rig.projector.height;
    const int w = cap->width, h = cap->height, shift = cap->bit_depth > 8 ? cap->bit_depth - 8 : 0;
    const int ncol = bits_for(pw), nrow = bits_for(ph);
    /* OpenCV's order: column bits (highest first), each pattern then its inverse, then rows */
    std::vector<int> order;
    for (int axis = 0; axis < 2; axis++) {
        const int top = (axis == 0 ? ncol : nrow) - 1;
        for (int b = top; b >= 0; b--) {
            for (int inv = 0; inv < 2; inv++) {
                int found = -1;
                for (int k = 0; k < cap->nframes; k++) {
                    const pde_pattern &p = cap->frames[k].pattern;
                    if (p.kind == PDE_PATTERN_GRAY && p.axis == (axis == 0 ? PDE_AXIS_X : PDE_AXIS_Y) &&
                        p.bit == b && (p.inverted ? 1 : 0) == inv) {
                        found = k;
                    }
                }
                if (found < 0) {
                    std::fprintf(stderr, "opencv_peer: %s: no %s Gray bit %d%s: OpenCV needs %d column and %d row pairs\n",
                                 argv[1], axis == 0 ? "column" : "row", b, inv ? " inverse" : "", ncol, nrow);
                    return 1;
                }
                order.push_back(found);
            }
        }
    }
    std::vector<cv::Mat> images;
    std::vector<uint16_t> px((size_t)w * (size_t)h);
    for (int k : order) {
        if (hal_capture_load_frame(cap, k, px.data(), err, sizeof err) != 0) {
            std::fprintf(stderr, "opencv_peer: %s\n", err);
            return 1;
        }
        cv::Mat m(h, w, CV_8UC1);
        for (int y = 0; y < h; y++) {
            uint8_t *row = m.ptr<uint8_t>(y);
            for (int x = 0; x < w; x++) {
                row[x] = (uint8_t)(px[(size_t)y * (size_t)w + (size_t)x] >> shift);
            }
        }
        images.push_back(m);
    }
    cv::Ptr<cv::structured_light::GrayCodePattern> gc = cv::structured_light::GrayCodePattern::create(pw, ph);
    const double t0 = cpu_ms();
    size_t decoded = 0;
    for (int y = 0; y < h; y++) {
        for (int x = 0; x < w; x++) {
            cv::Point p;
            if (!gc->getProjPixel(images, x, y, p)) { /* false: no error */
                decoded++;
            }
        }
    }
    const double ms = cpu_ms() - t0;
    std::printf("{\"tool\": \"opencv_peer\", \"capture\": \"%s\", \"frames_used\": %zu, "
                "\"decode_cpu_ms\": %.1f, \"pixels\": %d, \"decoded\": %zu, "
                "\"ns_per_pixel_frame\": %.3f}\n",
                argv[1], order.size(), ms, w * h, decoded, 1e6 * ms / ((double)w * h * (double)order.size()));
    if (argc == 3) {
        FILE *f = std::fopen(argv[2], "w");
        if (f == nullptr || std::fprintf(f, "%.3f\n", ms) < 0 || std::fclose(f) != 0) {
            std::fprintf(stderr, "opencv_peer: cannot write %s\n", argv[2]);
            return 1;
        }
    }
    hal_capture_free(cap);
    std::free(cap);
    return 0;
}
