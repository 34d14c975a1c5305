// choreo_freenect2.cpp: the C ABI of choreo_freenect2.h over libfreenect2's C++ API.
//
// libfreenect2 reports most failures only through its logger (a device skipped during the scan
// for lack of permission, transfers that could not be submitted), so the shim installs a logger
// that remembers the last warning or error and forwards everything to libfreenect2's console
// logger; a failed call turns that message into a status (permission, USB bandwidth, USB
// controller) and keeps it as the context's last error. No C++ exception crosses the ABI.

#include "choreo_freenect2.h"

#include <libfreenect2/frame_listener_impl.h>
#include <libfreenect2/libfreenect2.hpp>
#include <libfreenect2/logger.h>
#include <libfreenect2/packet_pipeline.h>

#include <cstdlib>
#include <cstring>
#include <exception>
#include <mutex>
#include <string>
#include <vector>

namespace {

// Remembers the last warning or error libfreenect2 logged. The logger is process-wide in
// libfreenect2, hence the mutex: contexts on different threads share it.
class CaptureLogger : public libfreenect2::Logger {
public:
  explicit CaptureLogger(libfreenect2::Logger *forward) : forward_(forward) {
    // At least warnings reach log(), whatever the console shows: they are what we classify.
    level_ = forward_->level() > Warning ? forward_->level() : Warning;
  }

  void log(Level level, const std::string &message) override {
    if (level <= Warning) {
      std::lock_guard<std::mutex> lock(mutex_);
      last_ = message;
    }
    if (level <= forward_->level()) {
      forward_->log(level, message);
    }
  }

  // The message logged since the last take, "" if none.
  std::string take() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string message;
    message.swap(last_);
    return message;
  }

private:
  libfreenect2::Logger *forward_;
  std::mutex mutex_;
  std::string last_;
};

CaptureLogger &capture_logger() {
  // Leaked on purpose: libfreenect2 may log from its USB thread until the process ends.
  static CaptureLogger *logger = [] {
    // libfreenect2's console shows its Info chatter by default; Choreo shows warnings and
    // errors unless LIBFREENECT2_LOGGER_LEVEL asks for more (or less).
    libfreenect2::Logger *console =
        std::getenv("LIBFREENECT2_LOGGER_LEVEL") != nullptr
            ? libfreenect2::createConsoleLoggerWithDefaultLevel()
            : libfreenect2::createConsoleLogger(libfreenect2::Logger::Warning);
    auto *created = new CaptureLogger(console);
    libfreenect2::setGlobalLogger(created);
    return created;
  }();
  return *logger;
}

bool contains(const std::string &text, const char *needle) {
  return text.find(needle) != std::string::npos;
}

// The status a failure logged as `message` stands for; `otherwise` when it names no known cause.
int32_t classify(const std::string &message, int32_t otherwise) {
  if (contains(message, "LIBUSB_ERROR_ACCESS")) {
    return CHOREO_FN2_PERMISSION;
  }
  if (contains(message, "max iso packet size") || contains(message, "large iso buffer")) {
    return CHOREO_FN2_USB_CONTROLLER;
  }
  if (contains(message, "LIBUSB_ERROR_NO_MEM") || contains(message, "submissions failed") ||
      contains(message, "failed to submit transfer")) {
    return CHOREO_FN2_USB_BANDWIDTH;
  }
  if (contains(message, "LIBUSB_ERROR_NO_DEVICE")) {
    return CHOREO_FN2_NO_DEVICE;
  }
  return otherwise;
}

void copy_message(const std::string &message, char *buf, size_t buf_len) {
  if (buf == nullptr || buf_len == 0) {
    return;
  }
  size_t n = message.size() < buf_len - 1 ? message.size() : buf_len - 1;
  std::memcpy(buf, message.data(), n);
  buf[n] = '\0';
}

void fill_frame(const libfreenect2::Frame *frame, choreo_fn2_frame *out) {
  std::memset(out, 0, sizeof(*out));
  if (frame == nullptr) {
    return;
  }
  out->data = frame->data;
  out->width_px = static_cast<uint32_t>(frame->width);
  out->height_px = static_cast<uint32_t>(frame->height);
  out->bytes_per_pixel = static_cast<uint32_t>(frame->bytes_per_pixel);
  out->format = static_cast<uint32_t>(frame->format);
  out->timestamp_ticks = frame->timestamp;
  out->sequence = frame->sequence;
}

libfreenect2::PacketPipeline *make_pipeline(uint32_t pipeline) {
  switch (pipeline) {
  case CHOREO_FN2_PIPELINE_CPU:
    return new libfreenect2::CpuPacketPipeline();
#ifdef LIBFREENECT2_WITH_OPENGL_SUPPORT
  case CHOREO_FN2_PIPELINE_OPENGL:
    return new libfreenect2::OpenGLPacketPipeline();
#endif
#ifdef LIBFREENECT2_WITH_OPENCL_SUPPORT
  case CHOREO_FN2_PIPELINE_OPENCL:
    return new libfreenect2::OpenCLPacketPipeline();
#endif
#ifdef LIBFREENECT2_WITH_CUDA_SUPPORT
  case CHOREO_FN2_PIPELINE_CUDA:
    return new libfreenect2::CudaPacketPipeline();
#endif
  default:
    return nullptr;
  }
}

} // namespace

struct choreo_fn2_context {
  libfreenect2::Freenect2 freenect2;
  std::vector<std::string> serials;
  std::string last_error;

  int32_t fail(int32_t status, const std::string &detail) {
    last_error = detail;
    return status;
  }
};

struct choreo_fn2_device {
  choreo_fn2_device(choreo_fn2_context *ctx, uint32_t streams)
      : ctx(ctx), listener(streams), streams(streams) {}

  choreo_fn2_context *ctx;
  libfreenect2::Freenect2Device *device = nullptr;
  libfreenect2::SyncMultiFrameListener listener;
  libfreenect2::FrameMap frames;
  bool holding = false;
  uint32_t streams;
  mutable std::string last_error;
};

extern "C" {

uint32_t choreo_fn2_abi_version(void) { return CHOREO_FN2_ABI_VERSION; }

const char *choreo_fn2_backend(void) { return "libfreenect2 " LIBFREENECT2_VERSION; }

int32_t choreo_fn2_context_new(choreo_fn2_context **out, char *error, size_t error_len) {
  if (out == nullptr) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  *out = nullptr;
  try {
    capture_logger();
    *out = new choreo_fn2_context();
    return CHOREO_FN2_OK;
  } catch (const std::exception &e) {
    copy_message(e.what(), error, error_len);
    return CHOREO_FN2_FAILED;
  }
}

int32_t choreo_fn2_playback_context_new(const char *dir, choreo_fn2_context **out, char *error,
                                        size_t error_len) {
  (void)dir;
  if (out != nullptr) {
    *out = nullptr;
  }
  copy_message("this build decodes a real Kinect v2 through libfreenect2; playback folders need a "
               "build without the `libfreenect2` cargo feature",
               error, error_len);
  return CHOREO_FN2_UNSUPPORTED;
}

void choreo_fn2_context_free(choreo_fn2_context *ctx) { delete ctx; }

const char *choreo_fn2_last_error(const choreo_fn2_context *ctx) {
  return ctx != nullptr ? ctx->last_error.c_str() : "";
}

uint32_t choreo_fn2_pipelines(const choreo_fn2_context *ctx) {
  (void)ctx;
  uint32_t mask = 1u << CHOREO_FN2_PIPELINE_CPU;
#ifdef LIBFREENECT2_WITH_OPENGL_SUPPORT
  mask |= 1u << CHOREO_FN2_PIPELINE_OPENGL;
#endif
#ifdef LIBFREENECT2_WITH_OPENCL_SUPPORT
  mask |= 1u << CHOREO_FN2_PIPELINE_OPENCL;
#endif
#ifdef LIBFREENECT2_WITH_CUDA_SUPPORT
  mask |= 1u << CHOREO_FN2_PIPELINE_CUDA;
#endif
  return mask;
}

int32_t choreo_fn2_enumerate(choreo_fn2_context *ctx, uint32_t *count) {
  if (ctx == nullptr || count == nullptr) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  *count = 0;
  try {
    ctx->last_error.clear();
    capture_logger().take();
    int found = ctx->freenect2.enumerateDevices();
    ctx->serials.clear();
    for (int i = 0; i < found; ++i) {
      ctx->serials.push_back(ctx->freenect2.getDeviceSerialNumber(i));
    }
    *count = static_cast<uint32_t>(ctx->serials.size());
    std::string logged = capture_logger().take();
    if (found == 0 && !logged.empty()) {
      // A Kinect was seen on the bus but could not be listed: say why rather than "none".
      return ctx->fail(classify(logged, CHOREO_FN2_FAILED), logged);
    }
    ctx->last_error = logged;
    return CHOREO_FN2_OK;
  } catch (const std::exception &e) {
    return ctx->fail(CHOREO_FN2_FAILED, e.what());
  }
}

int32_t choreo_fn2_serial(const choreo_fn2_context *ctx, uint32_t index, char *buf,
                          size_t buf_len) {
  if (ctx == nullptr || buf == nullptr || index >= ctx->serials.size() ||
      ctx->serials[index].size() + 1 > buf_len) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  copy_message(ctx->serials[index], buf, buf_len);
  return CHOREO_FN2_OK;
}

int32_t choreo_fn2_open(choreo_fn2_context *ctx, const char *serial, uint32_t pipeline,
                        uint32_t streams, choreo_fn2_device **out) {
  if (ctx == nullptr || serial == nullptr || out == nullptr || streams == 0 ||
      (streams & ~uint32_t(CHOREO_FN2_STREAM_COLOR | CHOREO_FN2_STREAM_IR |
                           CHOREO_FN2_STREAM_DEPTH)) != 0) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  *out = nullptr;
  choreo_fn2_device *dev = nullptr;
  try {
    ctx->last_error.clear();
    capture_logger().take();
    libfreenect2::PacketPipeline *packet_pipeline = make_pipeline(pipeline);
    if (packet_pipeline == nullptr) {
      return ctx->fail(CHOREO_FN2_PIPELINE_UNAVAILABLE,
                       "this libfreenect2 was built without that packet pipeline");
    }
    dev = new choreo_fn2_device(ctx, streams);
    // openDevice owns the pipeline from here, on success and failure alike.
    dev->device = ctx->freenect2.openDevice(std::string(serial), packet_pipeline);
    if (dev->device == nullptr) {
      delete dev;
      std::string logged = capture_logger().take();
      return ctx->fail(classify(logged, CHOREO_FN2_NO_DEVICE),
                       logged.empty() ? "no Kinect v2 with serial " + std::string(serial)
                                      : logged);
    }
    bool color = (streams & CHOREO_FN2_STREAM_COLOR) != 0;
    bool ir_or_depth = (streams & (CHOREO_FN2_STREAM_IR | CHOREO_FN2_STREAM_DEPTH)) != 0;
    if (color) {
      dev->device->setColorFrameListener(&dev->listener);
    }
    if (ir_or_depth) {
      dev->device->setIrAndDepthFrameListener(&dev->listener);
    }
    if (!dev->device->startStreams(color, ir_or_depth)) {
      std::string logged = capture_logger().take();
      dev->device->close();
      delete dev->device;
      delete dev;
      return ctx->fail(classify(logged, CHOREO_FN2_FAILED),
                       logged.empty() ? "the Kinect v2 did not start streaming" : logged);
    }
    *out = dev;
    return CHOREO_FN2_OK;
  } catch (const std::exception &e) {
    return ctx->fail(CHOREO_FN2_FAILED, e.what());
  }
}

int32_t choreo_fn2_calibration(const choreo_fn2_device *dev, choreo_fn2_ir_params *ir,
                               choreo_fn2_color_params *color) {
  if (dev == nullptr || ir == nullptr || color == nullptr) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  try {
    libfreenect2::Freenect2Device::IrCameraParams i = dev->device->getIrCameraParams();
    *ir = choreo_fn2_ir_params{i.fx, i.fy, i.cx, i.cy, i.k1, i.k2, i.k3, i.p1, i.p2};
    libfreenect2::Freenect2Device::ColorCameraParams c = dev->device->getColorCameraParams();
    *color = choreo_fn2_color_params{
        c.fx, c.fy, c.cx, c.cy, c.shift_d, c.shift_m,
        {c.mx_x3y0, c.mx_x0y3, c.mx_x2y1, c.mx_x1y2, c.mx_x2y0, c.mx_x0y2, c.mx_x1y1, c.mx_x1y0,
         c.mx_x0y1, c.mx_x0y0},
        {c.my_x3y0, c.my_x0y3, c.my_x2y1, c.my_x1y2, c.my_x2y0, c.my_x0y2, c.my_x1y1, c.my_x1y0,
         c.my_x0y1, c.my_x0y0}};
    return CHOREO_FN2_OK;
  } catch (const std::exception &e) {
    dev->last_error = e.what();
    return CHOREO_FN2_FAILED;
  }
}

int32_t choreo_fn2_wait(choreo_fn2_device *dev, uint32_t timeout_ms, choreo_fn2_frames *out) {
  if (dev == nullptr || out == nullptr || dev->holding) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  try {
    if (!dev->listener.waitForNewFrame(dev->frames, static_cast<int>(timeout_ms))) {
      return CHOREO_FN2_TIMEOUT;
    }
    dev->holding = true;
    auto find = [dev](uint32_t stream) -> const libfreenect2::Frame * {
      if ((dev->streams & stream) == 0) {
        return nullptr;
      }
      auto it = dev->frames.find(static_cast<libfreenect2::Frame::Type>(stream));
      return it != dev->frames.end() ? it->second : nullptr;
    };
    fill_frame(find(CHOREO_FN2_STREAM_COLOR), &out->color);
    fill_frame(find(CHOREO_FN2_STREAM_IR), &out->ir);
    fill_frame(find(CHOREO_FN2_STREAM_DEPTH), &out->depth);
    return CHOREO_FN2_OK;
  } catch (const std::exception &e) {
    dev->last_error = e.what();
    return CHOREO_FN2_FAILED;
  }
}

const char *choreo_fn2_device_error(const choreo_fn2_device *dev) {
  return dev != nullptr ? dev->last_error.c_str() : "";
}

void choreo_fn2_release(choreo_fn2_device *dev) {
  if (dev == nullptr || !dev->holding) {
    return;
  }
  dev->listener.release(dev->frames);
  dev->holding = false;
}

void choreo_fn2_close(choreo_fn2_device *dev) {
  if (dev == nullptr) {
    return;
  }
  try {
    choreo_fn2_release(dev);
    dev->device->stop();
    dev->device->close();
    delete dev->device;
  } catch (const std::exception &) {
    // Nothing is left to report the failure to: the device is going away either way.
  }
  delete dev;
}

} // extern "C"
