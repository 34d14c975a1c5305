/*
 * choreo_freenect2.h: the C ABI between Choreo's Rust binding and a Kinect v2 backend.
 *
 * Two libraries implement it, and the Rust side cannot tell them apart:
 *   - shim/choreo_freenect2.cpp wraps libfreenect2's C++ API (cargo feature `libfreenect2`);
 *   - playback/choreo_freenect2_playback.c replays frames from a folder (the default, so CI and
 *     machines without libfreenect2 link it; its folder format is documented in that file).
 *
 * The ABI is deliberately small: a context lists devices by serial and opens them; a device
 * hands out one set of frames at a time, borrowed until released. Everything else (conversion to
 * Choreo's pixel formats, registration, pairing sensors, hot-unplug recovery) lives in Rust, so
 * both backends exercise the same Rust code.
 *
 * Every function returning int32_t returns a CHOREO_FN2_* status; on failure
 * choreo_fn2_last_error() (for a context) or choreo_fn2_device_error() (for a device) says more,
 * the library's own message where there is one. A context is used from one thread at a time; a
 * device may be used from another thread than its context, except for choreo_fn2_open() and
 * choreo_fn2_close(), which touch the context's device list.
 */
#ifndef CHOREO_FREENECT2_H
#define CHOREO_FREENECT2_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CHOREO_FN2_ABI_VERSION 1

/* Statuses. */
#define CHOREO_FN2_OK 0
/* No frame arrived within the timeout; the device may still be streaming. */
#define CHOREO_FN2_TIMEOUT 1
/* libfreenect2 is not available to this build (the playback library without a folder). */
#define CHOREO_FN2_LIBRARY_MISSING 2
/* No Kinect v2 with that serial (or none at all) is connected. */
#define CHOREO_FN2_NO_DEVICE 3
/* A Kinect v2 is connected but this user may not open it (no udev rule). */
#define CHOREO_FN2_PERMISSION 4
/* The USB transfers could not be set up: not enough usbfs memory or controller bandwidth. */
#define CHOREO_FN2_USB_BANDWIDTH 5
/* The port or controller cannot carry a Kinect v2 (a USB 2 port, or an unsupported chipset). */
#define CHOREO_FN2_USB_CONTROLLER 6
/* The requested packet pipeline was not compiled into the library. */
#define CHOREO_FN2_PIPELINE_UNAVAILABLE 7
/* A null pointer, a too small buffer, an index out of range, or the device is already open. */
#define CHOREO_FN2_INVALID_ARGUMENT 8
/* The call is not supported by this backend (a playback folder given to libfreenect2). */
#define CHOREO_FN2_UNSUPPORTED 9
/* Anything else; see choreo_fn2_last_error(). */
#define CHOREO_FN2_FAILED 10

/* Packet pipelines (which processor decodes depth and colour). choreo_fn2_pipelines() returns a
 * bit mask of (1 << pipeline) for those compiled in. */
#define CHOREO_FN2_PIPELINE_CPU 0
#define CHOREO_FN2_PIPELINE_OPENGL 1
#define CHOREO_FN2_PIPELINE_OPENCL 2
#define CHOREO_FN2_PIPELINE_CUDA 3

/* Stream bits for choreo_fn2_open(), equal to libfreenect2::Frame::Type. */
#define CHOREO_FN2_STREAM_COLOR 1
#define CHOREO_FN2_STREAM_IR 2
#define CHOREO_FN2_STREAM_DEPTH 4

/* Pixel formats of choreo_fn2_frame, equal to libfreenect2::Frame::Format. */
#define CHOREO_FN2_FORMAT_FLOAT 2 /* one f32 per pixel: depth in mm, or IR in [0, 65535] */
#define CHOREO_FN2_FORMAT_BGRX 4
#define CHOREO_FN2_FORMAT_RGBX 5

/* The depth (IR) camera's factory intrinsics: pinhole in pixels plus Brown distortion. */
typedef struct choreo_fn2_ir_params {
  float fx, fy, cx, cy;
  float k1, k2, k3, p1, p2;
} choreo_fn2_ir_params;

/* The colour camera's factory calibration as libfreenect2 reads it from the device: intrinsics,
 * the depth-dependent shift (shift_d, shift_m) and the two cubic polynomials mapping normalised
 * depth-camera coordinates to colour coordinates, coefficients in the order
 * x3y0 x0y3 x2y1 x1y2 x2y0 x0y2 x1y1 x1y0 x0y1 x0y0. */
typedef struct choreo_fn2_color_params {
  float fx, fy, cx, cy;
  float shift_d, shift_m;
  float mx[10];
  float my[10];
} choreo_fn2_color_params;

/* One frame of one stream, borrowed from the device until choreo_fn2_release(). */
typedef struct choreo_fn2_frame {
  const uint8_t *data; /* NULL when the stream was not opened */
  uint32_t width_px;
  uint32_t height_px;
  uint32_t bytes_per_pixel;
  uint32_t format;          /* CHOREO_FN2_FORMAT_* */
  uint32_t timestamp_ticks; /* the device's clock, in units of 0.125 ms */
  uint32_t sequence;        /* the device's frame counter */
} choreo_fn2_frame;

typedef struct choreo_fn2_frames {
  choreo_fn2_frame color;
  choreo_fn2_frame ir;
  choreo_fn2_frame depth;
} choreo_fn2_frames;

typedef struct choreo_fn2_context choreo_fn2_context;
typedef struct choreo_fn2_device choreo_fn2_device;

/* CHOREO_FN2_ABI_VERSION of the library linked. */
uint32_t choreo_fn2_abi_version(void);
/* The backend, for messages: "libfreenect2 0.2.0" or "playback". Static storage. */
const char *choreo_fn2_backend(void);

/* A context for the default backend. The playback library reads its folder from the
 * CHOREO_KINECT2_PLAYBACK environment variable (and reports LIBRARY_MISSING without one). As no
 * context exists on failure, the detail goes to `error` (NUL-terminated, truncated to fit). */
int32_t choreo_fn2_context_new(choreo_fn2_context **out, char *error, size_t error_len);
/* A context replaying the folder `dir`; libfreenect2 returns UNSUPPORTED. */
int32_t choreo_fn2_playback_context_new(const char *dir, choreo_fn2_context **out, char *error,
                                        size_t error_len);
void choreo_fn2_context_free(choreo_fn2_context *ctx);
/* The detail of the context's last failure, "" if none; valid until the next call on ctx. */
const char *choreo_fn2_last_error(const choreo_fn2_context *ctx);
/* Bit mask of the packet pipelines available. */
uint32_t choreo_fn2_pipelines(const choreo_fn2_context *ctx);

/* Scans the bus; `count` receives the number of devices listed. Returns PERMISSION or
 * USB_CONTROLLER when a Kinect v2 was seen but none could be listed. */
int32_t choreo_fn2_enumerate(choreo_fn2_context *ctx, uint32_t *count);
/* The serial of the index-th device of the last scan, NUL-terminated into buf. */
int32_t choreo_fn2_serial(const choreo_fn2_context *ctx, uint32_t index, char *buf,
                          size_t buf_len);

/* Opens and starts the device with that serial, decoding with `pipeline`, streaming the
 * CHOREO_FN2_STREAM_* bits in `streams`. */
int32_t choreo_fn2_open(choreo_fn2_context *ctx, const char *serial, uint32_t pipeline,
                        uint32_t streams, choreo_fn2_device **out);
/* The device's factory calibration. */
int32_t choreo_fn2_calibration(const choreo_fn2_device *dev, choreo_fn2_ir_params *ir,
                               choreo_fn2_color_params *color);
/* Waits up to timeout_ms for the next set of frames of all opened streams. On OK the frames
 * stay valid until choreo_fn2_release(), which must be called before the next wait. */
int32_t choreo_fn2_wait(choreo_fn2_device *dev, uint32_t timeout_ms, choreo_fn2_frames *out);
/* The detail of the device's last failure, "" if none; valid until the next call on dev. */
const char *choreo_fn2_device_error(const choreo_fn2_device *dev);
void choreo_fn2_release(choreo_fn2_device *dev);
/* Stops the streams, closes the device and frees it. NULL is allowed. */
void choreo_fn2_close(choreo_fn2_device *dev);

#ifdef __cplusplus
}
#endif

#endif /* CHOREO_FREENECT2_H */
