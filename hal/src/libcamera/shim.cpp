/*
 * The libcamera shim (hal/libcamera.h): C++17 over libcamera's public API, a C ABI out.
 * Completed requests cross from libcamera's thread to dequeue through a mutex-guarded
 * queue of Request pointers; the frame lent is the buffer's mapped plane.
 */
#include "shim.h"

#include <libcamera/libcamera.h>
#include <libcamera/version.h>

#include <stdlib.h>
#include <sys/mman.h>

#include <chrono>
#include <condition_variable>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

using namespace libcamera;

namespace {

/* ---- the controls of this libcamera release (renamed in later releases) ------------------ */
void set_manual_exposure(ControlList &c, int32_t exposure_us, float gain)
{
#if LIBCAMERA_VERSION_MAJOR == 0 && LIBCAMERA_VERSION_MINOR < 5
    c.set(controls::AeEnable, false);
#else
    c.set(controls::ExposureTimeMode, controls::ExposureTimeModeManual);
    c.set(controls::AnalogueGainMode, controls::AnalogueGainModeManual);
#endif
    c.set(controls::ExposureTime, exposure_us);
    c.set(controls::AnalogueGain, gain);
}

struct FormatMap {
    PixelFormat pf;
    hal_pixfmt format;
    int bits;
};

const FormatMap kFormats[] = {
    {formats::R8, HAL_PIX_Y8, 8},          {formats::R10, HAL_PIX_Y16, 10},
    {formats::R12, HAL_PIX_Y16, 12},       {formats::R10_CSI2P, HAL_PIX_Y10P, 10},
    {formats::YUYV, HAL_PIX_YUYV, 8},
};

struct Mapped {
    void *start = nullptr;
    size_t length = 0;
    const uint8_t *data = nullptr;
};

} // namespace

struct hal_libcamera {
    std::unique_ptr<CameraManager> cm;
    std::shared_ptr<Camera> camera;
    std::unique_ptr<CameraConfiguration> config;
    Stream *stream = nullptr;
    std::unique_ptr<FrameBufferAllocator> allocator;
    std::vector<std::unique_ptr<Request>> requests;
    std::vector<Mapped> maps;
    std::vector<bool> lent;
    ControlList controls{controls::controls};
    bool acquired = false, configured = false, streaming = false, have_exposure = false;
    hal_pixfmt format = HAL_PIX_Y8;
    int bits = 8, width = 0, height = 0, stride = 0, lend_limit = 0, nlent = 0;
    bool have_seq = false;
    uint32_t last_seq = 0;
    std::mutex mu;
    std::condition_variable cv;
    std::deque<Request *> done;
    std::string err;

    int fail(int code, const char *fmt, ...)
    {
        char buf[256];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(buf, sizeof buf, fmt, ap);
        va_end(ap);
        err = buf;
        return code;
    }

    /* libcamera's thread */
    void completed(Request *r)
    {
        if (r->status() == Request::RequestCancelled) {
            return;
        }
        {
            std::lock_guard<std::mutex> lock(mu);
            done.push_back(r);
        }
        cv.notify_one();
    }

    void release_buffers()
    {
        for (Mapped &m : maps) {
            if (m.start != nullptr) {
                munmap(m.start, m.length);
            }
        }
        maps.clear();
        requests.clear();
        lent.clear();
        if (allocator && stream != nullptr) {
            allocator->free(stream);
        }
        allocator.reset();
        std::lock_guard<std::mutex> lock(mu);
        done.clear();
        nlent = 0;
    }
};

namespace {

int start_manager(std::unique_ptr<CameraManager> &cm, char *err, size_t errlen)
{
    setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0); /* its INFO and WARN lines are not ours to print */
    cm = std::make_unique<CameraManager>();
    int r = cm->start();
    if (r != 0) {
        snprintf(err, errlen, "libcamera: the camera manager did not start: %s", strerror(-r));
        cm.reset();
        return HAL_EIO;
    }
    return 0;
}

std::string model_of(const std::shared_ptr<Camera> &cam)
{
    const ControlList &p = cam->properties();
    if (p.contains(properties::Model.id())) {
        return p.get(properties::Model).value_or(std::string("camera"));
    }
    return "camera";
}

hal_libcamera *ctx_of(void *ctx)
{
    return static_cast<hal_libcamera *>(ctx);
}

/* ---- camera operations ------------------------------------------------------------------ */

int lc_open(void *ctx, hal_camera_format *want)
{
    hal_libcamera *c = ctx_of(ctx);
    if (c == nullptr || want == nullptr) {
        return HAL_EINVAL;
    }
    if (c->acquired) {
        return c->fail(HAL_EBUSY, "libcamera %s: already open", c->camera->id().c_str());
    }
    if (c->camera->acquire() != 0) {
        return c->fail(HAL_EBUSY, "libcamera %s: in use by another process", c->camera->id().c_str());
    }
    c->acquired = true;
    c->config = c->camera->generateConfiguration({StreamRole::Raw});
    if (!c->config || c->config->size() < 1) {
        return c->fail(HAL_EINVAL, "libcamera %s: no raw stream", c->camera->id().c_str());
    }
    StreamConfiguration &sc = c->config->at(0);
    /* the listed format nearest in bit depth to the request, preferring the exact one */
    const FormatMap *best = nullptr;
    int best_d = 1000;
    for (const PixelFormat &pf : sc.formats().pixelformats()) {
        for (const FormatMap &m : kFormats) {
            if (m.pf != pf) {
                continue;
            }
            int d = std::abs(m.bits - want->bit_depth) * 2 + (m.format == want->format ? 0 : 1);
            if (d < best_d) {
                best_d = d;
                best = &m;
            }
        }
    }
    if (best == nullptr) {
        return c->fail(HAL_EINVAL, "libcamera %s: offers no R8, R10, R12, R10_CSI2P or YUYV stream",
                       c->camera->id().c_str());
    }
    sc.pixelFormat = best->pf;
    if (want->width > 0 && want->height > 0) {
        sc.size = Size(static_cast<unsigned>(want->width), static_cast<unsigned>(want->height));
    }
    if (c->config->validate() == CameraConfiguration::Invalid || sc.pixelFormat != best->pf) {
        return c->fail(HAL_EINVAL, "libcamera %s: the stream configuration was refused",
                       c->camera->id().c_str());
    }
    if (c->camera->configure(c->config.get()) != 0) {
        return c->fail(HAL_EIO, "libcamera %s: configure failed", c->camera->id().c_str());
    }
    c->configured = true;
    c->stream = sc.stream();
    c->format = best->format;
    c->bits = best->bits;
    c->width = static_cast<int>(sc.size.width);
    c->height = static_cast<int>(sc.size.height);
    c->stride = static_cast<int>(sc.stride != 0 ? sc.stride : hal_row_bytes(c->format, c->width));
    want->width = c->width;
    want->height = c->height;
    want->format = c->format;
    want->bit_depth = c->bits;
    return 0;
}

int lc_set_exposure(void *ctx, uint32_t exposure_us, float gain)
{
    hal_libcamera *c = ctx_of(ctx);
    if (c == nullptr || !c->configured) {
        return HAL_ESTATE;
    }
    if (exposure_us == 0 || exposure_us > 10000000u || !(gain >= 1.0f && gain <= 64.0f)) {
        return c->fail(HAL_EINVAL, "libcamera: exposure %u us at gain %g is out of range", exposure_us,
                       static_cast<double>(gain));
    }
    set_manual_exposure(c->controls, static_cast<int32_t>(exposure_us), gain);
    c->have_exposure = true;
    return 0;
}

int lc_start(void *ctx, int nbuffers)
{
    hal_libcamera *c = ctx_of(ctx);
    if (c == nullptr || !c->configured) {
        return HAL_ESTATE;
    }
    if (c->streaming) {
        return c->fail(HAL_EBUSY, "libcamera: already streaming");
    }
    if (nbuffers < 1 || nbuffers > 32) {
        return c->fail(HAL_EINVAL, "libcamera: %d buffers; 1 to 32", nbuffers);
    }
    c->allocator = std::make_unique<FrameBufferAllocator>(c->camera);
    int n = c->allocator->allocate(c->stream);
    if (n < 1) {
        c->release_buffers();
        return c->fail(HAL_ENOMEM, "libcamera: no buffers could be allocated");
    }
    const auto &buffers = c->allocator->buffers(c->stream);
    for (size_t i = 0; i < buffers.size(); i++) {
        const FrameBuffer::Plane &pl = buffers[i]->planes()[0];
        size_t off = pl.offset == FrameBuffer::Plane::kInvalidOffset ? 0 : pl.offset;
        Mapped m;
        m.length = off + pl.length;
        m.start = mmap(nullptr, m.length, PROT_READ, MAP_SHARED, pl.fd.get(), 0);
        if (m.start == MAP_FAILED) {
            c->release_buffers();
            return c->fail(HAL_ENOMEM, "libcamera: mmap of buffer %zu failed", i);
        }
        m.data = static_cast<const uint8_t *>(m.start) + off;
        c->maps.push_back(m);
        std::unique_ptr<Request> r = c->camera->createRequest(i);
        if (!r || r->addBuffer(c->stream, buffers[i].get()) != 0) {
            c->release_buffers();
            return c->fail(HAL_ENOMEM, "libcamera: request %zu could not be made", i);
        }
        c->requests.push_back(std::move(r));
        c->lent.push_back(false);
    }
    c->camera->requestCompleted.connect(c, &hal_libcamera::completed);
    if (c->camera->start(c->have_exposure ? &c->controls : nullptr) != 0) {
        c->camera->requestCompleted.disconnect(c);
        c->release_buffers();
        return c->fail(HAL_EIO, "libcamera: the camera did not start");
    }
    for (auto &r : c->requests) {
        if (c->have_exposure) {
            r->controls().merge(c->controls);
        }
        c->camera->queueRequest(r.get());
    }
    c->streaming = true;
    c->lend_limit = nbuffers < static_cast<int>(c->requests.size()) ? nbuffers
                                                                     : static_cast<int>(c->requests.size());
    c->have_seq = false;
    return 0;
}

int lc_dequeue(void *ctx, hal_frame *frame, int timeout_ms)
{
    hal_libcamera *c = ctx_of(ctx);
    if (c == nullptr || !c->streaming) {
        return HAL_ESTATE;
    }
    if (frame == nullptr) {
        return HAL_EINVAL;
    }
    if (c->nlent >= c->lend_limit) {
        return c->fail(HAL_ESTATE, "libcamera: all %d buffers are lent; requeue one", c->nlent);
    }
    Request *r = nullptr;
    {
        std::unique_lock<std::mutex> lock(c->mu);
        if (!c->cv.wait_for(lock, std::chrono::milliseconds(timeout_ms > 0 ? timeout_ms : 0),
                            [c] { return !c->done.empty(); })) {
            return timeout_ms > 0 ? HAL_ETIMEDOUT : HAL_EAGAIN;
        }
        r = c->done.front();
        c->done.pop_front();
    }
    FrameBuffer *b = r->buffers().at(c->stream);
    const FrameMetadata &md = b->metadata();
    size_t idx = static_cast<size_t>(r->cookie());
    std::memset(frame, 0, sizeof *frame);
    frame->data = c->maps[idx].data;
    frame->size = md.planes().size() > 0 ? md.planes()[0].bytesused : 0;
    frame->width = c->width;
    frame->height = c->height;
    frame->stride = c->stride;
    frame->format = c->format;
    frame->bit_depth = c->bits;
    frame->sequence = md.sequence;
    frame->timestamp_us = static_cast<int64_t>(md.timestamp / 1000u);
    frame->pattern_index = HAL_PATTERN_UNKNOWN;
    size_t need = static_cast<size_t>(c->stride) * static_cast<size_t>(c->height - 1) +
                  hal_row_bytes(c->format, c->width);
    if (md.status != FrameMetadata::FrameSuccess || frame->size < need) {
        frame->flags |= HAL_FRAME_ERR_CORRUPT;
    }
    if (c->have_seq && md.sequence != c->last_seq + 1u) {
        frame->flags |= HAL_FRAME_ERR_DROPPED;
    }
    c->have_seq = true;
    c->last_seq = md.sequence;
    frame->buffer_index = static_cast<int>(idx);
    c->lent[idx] = true;
    c->nlent++;
    return 0;
}

int lc_requeue(void *ctx, const hal_frame *frame)
{
    hal_libcamera *c = ctx_of(ctx);
    if (c == nullptr || !c->streaming) {
        return HAL_ESTATE;
    }
    if (frame == nullptr || frame->buffer_index < 0 ||
        frame->buffer_index >= static_cast<int>(c->requests.size()) || !c->lent[frame->buffer_index]) {
        return HAL_EINVAL;
    }
    Request *r = c->requests[static_cast<size_t>(frame->buffer_index)].get();
    r->reuse(Request::ReuseBuffers);
    c->lent[frame->buffer_index] = false;
    c->nlent--;
    if (c->camera->queueRequest(r) != 0) {
        return c->fail(HAL_EIO, "libcamera: a request could not be queued again");
    }
    return 0;
}

int lc_stop(void *ctx)
{
    hal_libcamera *c = ctx_of(ctx);
    if (c == nullptr || !c->streaming) {
        return HAL_ESTATE;
    }
    int r = c->camera->stop();
    c->camera->requestCompleted.disconnect(c);
    c->release_buffers();
    c->streaming = false;
    return r != 0 ? c->fail(HAL_EIO, "libcamera: stop failed") : 0;
}

void lc_close(void *ctx)
{
    hal_libcamera *c = ctx_of(ctx);
    if (c == nullptr) {
        return;
    }
    if (c->streaming) {
        lc_stop(c);
    }
    c->config.reset();
    c->configured = false;
    if (c->acquired) {
        c->camera->release();
        c->acquired = false;
    }
}

const hal_camera_ops lcs_ops = {lc_open, lc_set_exposure, lc_start, lc_dequeue,
                                lc_requeue, lc_stop, lc_close, nullptr, nullptr};

int lcs_list(void (*fn)(void *ctx, const char *id, const char *model), void *ctx,
                       char *err, size_t errlen)
{
    std::unique_ptr<CameraManager> cm;
    int rc = start_manager(cm, err, errlen);
    if (rc) {
        return rc;
    }
    for (const std::shared_ptr<Camera> &cam : cm->cameras()) {
        fn(ctx, cam->id().c_str(), model_of(cam).c_str());
    }
    cm->stop();
    return 0;
}

int lcs_create(const char *id, hal_libcamera **out, char *err, size_t errlen)
{
    *out = nullptr;
    hal_libcamera *c = new (std::nothrow) hal_libcamera();
    if (c == nullptr) {
        snprintf(err, errlen, "libcamera: out of memory");
        return HAL_ENOMEM;
    }
    int rc = start_manager(c->cm, err, errlen);
    if (rc) {
        delete c;
        return rc;
    }
    std::vector<std::shared_ptr<Camera>> cams = c->cm->cameras();
    if (cams.empty()) {
        snprintf(err, errlen, "libcamera found no camera");
        c->cm->stop();
        delete c;
        return HAL_ENODEV;
    }
    if (id == nullptr || id[0] == '\0') {
        c->camera = cams[0];
    } else {
        c->camera = c->cm->get(id);
    }
    if (!c->camera) {
        snprintf(err, errlen, "libcamera has no camera '%s' (woundscan devices lists them)", id);
        c->cm->stop();
        delete c;
        return HAL_ENODEV;
    }
    *out = c;
    return 0;
}

void lcs_destroy(hal_libcamera *c)
{
    if (c == nullptr) {
        return;
    }
    lc_close(c);
    c->camera.reset();
    if (c->cm) {
        c->cm->stop();
    }
    delete c;
}

const char *lcs_error(const hal_libcamera *c)
{
    return c != nullptr ? c->err.c_str() : "";
}

const hal_lcshim lcs_table = {&lcs_ops, lcs_list, lcs_create, lcs_destroy, lcs_error};

} // namespace

/* the shared object's one export (shim.h) */
extern "C" __attribute__((visibility("default"))) const hal_lcshim *hal_lcshim_get(void)
{
    return &lcs_table;
}
