/*
 * choreo_freenect2_playback.c: the C ABI of choreo_freenect2.h, replaying frames from a folder.
 *
 * It stands in for libfreenect2 wherever that is not built (CI, developer machines, the tests of
 * the Rust binding) and simulates what is hard to provoke with hardware: several devices with
 * serials and independent clocks, a device unplugged after some frames that comes back later,
 * and broken installations. It behaves like the libfreenect2 shim where the Rust side can see it:
 * frames come as libfreenect2 delivers them (depth and IR as f32, colour as BGRX); an unplugged
 * device's waits time out and scans stop listing it; a handle opened before the unplug stays dead,
 * so the caller has to close it and open the device again, as with a real Kinect.
 *
 * Playback folder, version 1 (text is ASCII; binary is little-endian):
 *
 *   <dir>/playback.txt                 `key=value` lines, `#` starts a comment line:
 *       device=<serial>                  one line per device, in scan order (at most 16)
 *       pipelines=cpu,opengl,opencl,cuda the packet pipelines offered (default: cpu)
 *       fail=<what>                      a broken installation: library_missing (no context),
 *                                        permission (scans see Kinects they may not open),
 *                                        usb_bandwidth or usb_controller (opening fails)
 *   <dir>/<serial>/device.txt          `key=value` lines:
 *       ir=fx fy cx cy k1 k2 k3 p1 p2    the depth camera's intrinsics (choreo_fn2_ir_params)
 *       color=fx fy cx cy shift_d shift_m mx0..mx9 my0..my9   (choreo_fn2_color_params)
 *       unplug_at_frame=N                the device is unplugged when frame N is due (once) ...
 *       unplugged_scans=M                ... and left out of the next M scans, then returns and
 *                                        plays on from frame N
 *   <dir>/<serial>/<stream>-<index>.raw  stream: color, ir or depth; index: 000000, 000001, ...
 *       bytes 0-3 "CFN2", then u32 width_px, height_px, bytes_per_pixel, timestamp_ticks
 *       (0.125 ms), sequence; then the pixels row by row: depth u16 mm and ir u16 (2 bytes per
 *       pixel), color RGB8 (3 bytes per pixel).
 *   The recording ends at the first index whose file is missing for an opened stream; waits time
 *   out after that, like a device that stopped sending.
 */
#include "choreo_freenect2.h"

#include <errno.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_DEVICES 16
#define MAX_SERIAL 64
#define MAX_PATH 4096
/* Leaves room in a MAX_PATH buffer for "/<serial>/<stream>-<index>.raw". */
#define MAX_DIR (MAX_PATH - MAX_SERIAL - 64)
#define MAX_LINE 1024
#define HEADER_BYTES 24

enum fail_mode { FAIL_NONE, FAIL_PERMISSION, FAIL_USB_BANDWIDTH, FAIL_USB_CONTROLLER };

typedef struct playback_device {
  char serial[MAX_SERIAL];
  choreo_fn2_ir_params ir;
  choreo_fn2_color_params color;
  uint32_t unplug_at_frame; /* UINT32_MAX: never */
  uint32_t unplugged_scans;
  uint32_t next_frame;
  int unplugged;
  int was_unplugged;
  uint32_t absent_scans_left;
  /* Bumped on every unplug: a handle from an older generation is dead. */
  uint32_t generation;
  int open;
} playback_device;

struct choreo_fn2_context {
  /* The simulated bus: devices streaming on other threads share it with scans and opens. */
  pthread_mutex_t lock;
  char dir[MAX_DIR];
  char last_error[MAX_LINE];
  uint32_t pipelines;
  enum fail_mode fail;
  playback_device devices[MAX_DEVICES];
  uint32_t device_count;
  /* Indices into devices of the last scan. */
  uint32_t listed[MAX_DEVICES];
  uint32_t listed_count;
};

struct choreo_fn2_device {
  choreo_fn2_context *ctx;
  uint32_t index;
  uint32_t generation;
  uint32_t streams;
  int holding;
  uint8_t *buffers[3]; /* color, ir, depth in libfreenect2's formats */
  char last_error[MAX_LINE];
};

static void format_into(char *buf, size_t buf_len, const char *format, va_list args) {
  if (buf == NULL || buf_len == 0) {
    return;
  }
  vsnprintf(buf, buf_len, format, args);
}

static int32_t fail(choreo_fn2_context *ctx, int32_t status, const char *format, ...) {
  va_list args;
  va_start(args, format);
  format_into(ctx->last_error, sizeof ctx->last_error, format, args);
  va_end(args);
  return status;
}

static int32_t device_fail(choreo_fn2_device *dev, int32_t status, const char *format, ...) {
  va_list args;
  va_start(args, format);
  format_into(dev->last_error, sizeof dev->last_error, format, args);
  va_end(args);
  return status;
}

static int32_t fail_into(char *buf, size_t buf_len, int32_t status, const char *format, ...) {
  va_list args;
  va_start(args, format);
  format_into(buf, buf_len, format, args);
  va_end(args);
  return status;
}

static void strip_line(char *line) {
  size_t n = strlen(line);
  while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r' || line[n - 1] == ' ')) {
    line[--n] = '\0';
  }
}

/* Splits "key=value"; returns 0 for blank and comment lines. */
static int split_key_value(char *line, char **key, char **value) {
  if (line[0] == '\0' || line[0] == '#') {
    return 0;
  }
  char *eq = strchr(line, '=');
  if (eq == NULL) {
    return -1;
  }
  *eq = '\0';
  *key = line;
  *value = eq + 1;
  return 1;
}

/* Parses exactly `count` floats separated by spaces. */
static int parse_floats(const char *text, float *out, int count) {
  const char *cursor = text;
  for (int i = 0; i < count; ++i) {
    char *end = NULL;
    errno = 0;
    out[i] = strtof(cursor, &end);
    if (end == cursor || errno != 0) {
      return -1;
    }
    cursor = end;
  }
  while (*cursor == ' ') {
    ++cursor;
  }
  return *cursor == '\0' ? 0 : -1;
}

static int parse_u32(const char *text, uint32_t *out) {
  char *end = NULL;
  errno = 0;
  unsigned long value = strtoul(text, &end, 10);
  if (end == text || *end != '\0' || errno != 0 || value > UINT32_MAX) {
    return -1;
  }
  *out = (uint32_t)value;
  return 0;
}

static int parse_pipelines(const char *text, uint32_t *mask) {
  static const char *names[] = {"cpu", "opengl", "opencl", "cuda"};
  *mask = 0;
  const char *cursor = text;
  while (*cursor != '\0') {
    size_t n = strcspn(cursor, ",");
    int known = 0;
    for (uint32_t p = 0; p < 4; ++p) {
      if (strlen(names[p]) == n && strncmp(cursor, names[p], n) == 0) {
        *mask |= 1u << p;
        known = 1;
      }
    }
    if (!known) {
      return -1;
    }
    cursor += n;
    if (*cursor == ',') {
      ++cursor;
    }
  }
  return 0;
}

/* A setting handler's answer for a line it cannot read; read_settings names the line. */
#define SETTING_BAD (-1)

typedef int32_t (*setting_handler)(void *target, const char *path, const char *key,
                                   const char *value, char *error, size_t error_len);

/* Reads the `key=value` file at `path`, handing each setting to `handle`, and stops at the
 * first status other than OK. */
static int32_t read_settings(const char *path, setting_handler handle, void *target, char *error,
                             size_t error_len) {
  FILE *file = fopen(path, "r");
  if (file == NULL) {
    return fail_into(error, error_len, CHOREO_FN2_FAILED, "%s: %s", path, strerror(errno));
  }
  char line[MAX_LINE];
  char original[MAX_LINE];
  int line_number = 0;
  int32_t status = CHOREO_FN2_OK;
  while (status == CHOREO_FN2_OK && fgets(line, sizeof line, file) != NULL) {
    ++line_number;
    strip_line(line);
    strcpy(original, line);
    char *key = NULL;
    char *value = NULL;
    int kind = split_key_value(line, &key, &value);
    if (kind == 0) {
      continue;
    }
    status = kind < 0 ? SETTING_BAD : handle(target, path, key, value, error, error_len);
    if (status == SETTING_BAD) {
      status = fail_into(error, error_len, CHOREO_FN2_FAILED, "%s line %d: cannot read `%s`",
                         path, line_number, original);
    }
  }
  fclose(file);
  return status;
}

typedef struct device_reading {
  playback_device *device;
  int have_ir;
  int have_color;
} device_reading;

static int32_t device_setting(void *target, const char *path, const char *key, const char *value,
                              char *error, size_t error_len) {
  (void)path;
  (void)error;
  (void)error_len;
  device_reading *reading = target;
  playback_device *device = reading->device;
  if (strcmp(key, "ir") == 0) {
    reading->have_ir = 1;
    return parse_floats(value, &device->ir.fx, 9) == 0 ? CHOREO_FN2_OK : SETTING_BAD;
  }
  if (strcmp(key, "color") == 0) {
    float values[26];
    if (parse_floats(value, values, 26) != 0) {
      return SETTING_BAD;
    }
    device->color.fx = values[0];
    device->color.fy = values[1];
    device->color.cx = values[2];
    device->color.cy = values[3];
    device->color.shift_d = values[4];
    device->color.shift_m = values[5];
    memcpy(device->color.mx, values + 6, sizeof device->color.mx);
    memcpy(device->color.my, values + 16, sizeof device->color.my);
    reading->have_color = 1;
    return CHOREO_FN2_OK;
  }
  if (strcmp(key, "unplug_at_frame") == 0) {
    return parse_u32(value, &device->unplug_at_frame) == 0 ? CHOREO_FN2_OK : SETTING_BAD;
  }
  if (strcmp(key, "unplugged_scans") == 0) {
    return parse_u32(value, &device->unplugged_scans) == 0 ? CHOREO_FN2_OK : SETTING_BAD;
  }
  return SETTING_BAD;
}

static int32_t read_device(const char *dir, playback_device *device, char *error,
                           size_t error_len) {
  char path[MAX_PATH];
  snprintf(path, sizeof path, "%s/%s/device.txt", dir, device->serial);
  device->unplug_at_frame = UINT32_MAX;
  device_reading reading = {device, 0, 0};
  int32_t status = read_settings(path, device_setting, &reading, error, error_len);
  if (status == CHOREO_FN2_OK && (!reading.have_ir || !reading.have_color)) {
    status = fail_into(error, error_len, CHOREO_FN2_FAILED, "%s: needs both ir= and color=",
                       path);
  }
  return status;
}

static int32_t playback_setting(void *target, const char *path, const char *key,
                                const char *value, char *error, size_t error_len) {
  choreo_fn2_context *ctx = target;
  if (strcmp(key, "device") == 0) {
    if (ctx->device_count == MAX_DEVICES || strlen(value) == 0 || strlen(value) >= MAX_SERIAL ||
        strchr(value, '/') != NULL) {
      return SETTING_BAD;
    }
    playback_device *device = &ctx->devices[ctx->device_count++];
    memset(device, 0, sizeof *device);
    strcpy(device->serial, value);
    return read_device(ctx->dir, device, error, error_len);
  }
  if (strcmp(key, "pipelines") == 0) {
    return parse_pipelines(value, &ctx->pipelines) == 0 ? CHOREO_FN2_OK : SETTING_BAD;
  }
  if (strcmp(key, "fail") == 0) {
    if (strcmp(value, "library_missing") == 0) {
      return fail_into(error, error_len, CHOREO_FN2_LIBRARY_MISSING,
                       "simulated by %s: libfreenect2 is not installed", path);
    }
    static const struct {
      const char *name;
      enum fail_mode mode;
    } modes[] = {{"permission", FAIL_PERMISSION},
                 {"usb_bandwidth", FAIL_USB_BANDWIDTH},
                 {"usb_controller", FAIL_USB_CONTROLLER}};
    for (size_t i = 0; i < sizeof modes / sizeof modes[0]; ++i) {
      if (strcmp(value, modes[i].name) == 0) {
        ctx->fail = modes[i].mode;
        return CHOREO_FN2_OK;
      }
    }
  }
  return SETTING_BAD;
}

static int32_t read_playback(choreo_fn2_context *ctx, char *error, size_t error_len) {
  char path[MAX_PATH];
  snprintf(path, sizeof path, "%s/playback.txt", ctx->dir);
  ctx->pipelines = 1u << CHOREO_FN2_PIPELINE_CPU;
  return read_settings(path, playback_setting, ctx, error, error_len);
}

uint32_t choreo_fn2_abi_version(void) { return CHOREO_FN2_ABI_VERSION; }

const char *choreo_fn2_backend(void) { return "playback"; }

int32_t choreo_fn2_context_new(choreo_fn2_context **out, char *error, size_t error_len) {
  const char *dir = getenv("CHOREO_KINECT2_PLAYBACK");
  if (out != NULL) {
    *out = NULL;
  }
  if (dir == NULL || dir[0] == '\0') {
    return fail_into(error, error_len, CHOREO_FN2_LIBRARY_MISSING,
                     "built with the playback library in place of libfreenect2 (the "
                     "`libfreenect2` cargo feature is off); CHOREO_KINECT2_PLAYBACK may name a "
                     "playback folder");
  }
  return choreo_fn2_playback_context_new(dir, out, error, error_len);
}

int32_t choreo_fn2_playback_context_new(const char *dir, choreo_fn2_context **out, char *error,
                                        size_t error_len) {
  if (dir == NULL || out == NULL) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  *out = NULL;
  if (strlen(dir) >= MAX_DIR) {
    return fail_into(error, error_len, CHOREO_FN2_INVALID_ARGUMENT, "path too long: %s", dir);
  }
  choreo_fn2_context *ctx = calloc(1, sizeof *ctx);
  if (ctx == NULL) {
    return fail_into(error, error_len, CHOREO_FN2_FAILED, "out of memory");
  }
  strcpy(ctx->dir, dir);
  int32_t status = read_playback(ctx, error, error_len);
  if (status == CHOREO_FN2_OK && pthread_mutex_init(&ctx->lock, NULL) != 0) {
    status = fail_into(error, error_len, CHOREO_FN2_FAILED, "cannot create a mutex");
  }
  if (status != CHOREO_FN2_OK) {
    free(ctx);
    return status;
  }
  *out = ctx;
  return CHOREO_FN2_OK;
}

void choreo_fn2_context_free(choreo_fn2_context *ctx) {
  if (ctx == NULL) {
    return;
  }
  pthread_mutex_destroy(&ctx->lock);
  free(ctx);
}

const char *choreo_fn2_last_error(const choreo_fn2_context *ctx) {
  return ctx != NULL ? ctx->last_error : "";
}

uint32_t choreo_fn2_pipelines(const choreo_fn2_context *ctx) {
  return ctx != NULL ? ctx->pipelines : 0;
}

static int32_t enumerate_locked(choreo_fn2_context *ctx, uint32_t *count) {
  ctx->last_error[0] = '\0';
  ctx->listed_count = 0;
  *count = 0;
  if (ctx->fail == FAIL_PERMISSION && ctx->device_count > 0) {
    return fail(ctx, CHOREO_FN2_PERMISSION,
                "failed to open Kinect v2: @1:4 LIBUSB_ERROR_ACCESS Access denied "
                "(insufficient permissions) [simulated]");
  }
  for (uint32_t i = 0; i < ctx->device_count; ++i) {
    playback_device *device = &ctx->devices[i];
    if (device->unplugged) {
      if (device->absent_scans_left > 0) {
        --device->absent_scans_left;
        continue;
      }
      device->unplugged = 0;
    }
    ctx->listed[ctx->listed_count++] = i;
  }
  *count = ctx->listed_count;
  return CHOREO_FN2_OK;
}

int32_t choreo_fn2_enumerate(choreo_fn2_context *ctx, uint32_t *count) {
  if (ctx == NULL || count == NULL) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  pthread_mutex_lock(&ctx->lock);
  int32_t status = enumerate_locked(ctx, count);
  pthread_mutex_unlock(&ctx->lock);
  return status;
}

int32_t choreo_fn2_serial(const choreo_fn2_context *ctx, uint32_t index, char *buf,
                          size_t buf_len) {
  if (ctx == NULL || buf == NULL || index >= ctx->listed_count) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  const char *serial = ctx->devices[ctx->listed[index]].serial;
  if (strlen(serial) + 1 > buf_len) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  strcpy(buf, serial);
  return CHOREO_FN2_OK;
}

static int32_t open_locked(choreo_fn2_context *ctx, const char *serial, uint32_t pipeline,
                           uint32_t streams, choreo_fn2_device **out) {
  ctx->last_error[0] = '\0';
  if (pipeline >= 32 || (ctx->pipelines & (1u << pipeline)) == 0) {
    return fail(ctx, CHOREO_FN2_PIPELINE_UNAVAILABLE,
                "the playback folder offers no such packet pipeline");
  }
  uint32_t index = UINT32_MAX;
  for (uint32_t i = 0; i < ctx->listed_count; ++i) {
    if (strcmp(ctx->devices[ctx->listed[i]].serial, serial) == 0) {
      index = ctx->listed[i];
    }
  }
  if (index == UINT32_MAX || ctx->devices[index].unplugged) {
    return fail(ctx, CHOREO_FN2_NO_DEVICE, "no Kinect v2 with serial %s in the last scan", serial);
  }
  if (ctx->fail == FAIL_USB_BANDWIDTH) {
    return fail(ctx, CHOREO_FN2_USB_BANDWIDTH,
                "failed to submit transfer: LIBUSB_ERROR_NO_MEM Insufficient memory [simulated]");
  }
  if (ctx->fail == FAIL_USB_CONTROLLER) {
    return fail(ctx, CHOREO_FN2_USB_CONTROLLER,
                "max iso packet size for endpoint 0x84 too small! (expected: 33792 got: 0) "
                "[simulated]");
  }
  playback_device *device = &ctx->devices[index];
  if (device->open) {
    return fail(ctx, CHOREO_FN2_INVALID_ARGUMENT, "Kinect v2 %s is already open", serial);
  }
  choreo_fn2_device *dev = calloc(1, sizeof *dev);
  if (dev == NULL) {
    return fail(ctx, CHOREO_FN2_FAILED, "out of memory");
  }
  dev->ctx = ctx;
  dev->index = index;
  dev->generation = device->generation;
  dev->streams = streams;
  device->open = 1;
  *out = dev;
  return CHOREO_FN2_OK;
}

int32_t choreo_fn2_open(choreo_fn2_context *ctx, const char *serial, uint32_t pipeline,
                        uint32_t streams, choreo_fn2_device **out) {
  const uint32_t all_streams =
      CHOREO_FN2_STREAM_COLOR | CHOREO_FN2_STREAM_IR | CHOREO_FN2_STREAM_DEPTH;
  if (ctx == NULL || serial == NULL || out == NULL || streams == 0 ||
      (streams & ~all_streams) != 0) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  *out = NULL;
  pthread_mutex_lock(&ctx->lock);
  int32_t status = open_locked(ctx, serial, pipeline, streams, out);
  pthread_mutex_unlock(&ctx->lock);
  return status;
}

int32_t choreo_fn2_calibration(const choreo_fn2_device *dev, choreo_fn2_ir_params *ir,
                               choreo_fn2_color_params *color) {
  if (dev == NULL || ir == NULL || color == NULL) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  const playback_device *device = &dev->ctx->devices[dev->index];
  *ir = device->ir;
  *color = device->color;
  return CHOREO_FN2_OK;
}

static uint32_t read_u32_le(const uint8_t *bytes) {
  return (uint32_t)bytes[0] | ((uint32_t)bytes[1] << 8) | ((uint32_t)bytes[2] << 16) |
         ((uint32_t)bytes[3] << 24);
}

/* Loads one frame file into libfreenect2's format. Returns TIMEOUT when the file does not exist
 * (the recording has ended). */
static int32_t load_frame(choreo_fn2_device *dev, const char *stream, uint32_t stream_bpp,
                          uint32_t slot, choreo_fn2_frame *out) {
  choreo_fn2_context *ctx = dev->ctx;
  const playback_device *device = &ctx->devices[dev->index];
  char path[MAX_PATH];
  snprintf(path, sizeof path, "%s/%s/%s-%06u.raw", ctx->dir, device->serial, stream,
           device->next_frame);
  FILE *file = fopen(path, "rb");
  if (file == NULL) {
    return errno == ENOENT ? CHOREO_FN2_TIMEOUT
                           : device_fail(dev, CHOREO_FN2_FAILED, "%s: %s", path, strerror(errno));
  }
  uint8_t header[HEADER_BYTES];
  int32_t status = CHOREO_FN2_OK;
  if (fread(header, 1, HEADER_BYTES, file) != HEADER_BYTES || memcmp(header, "CFN2", 4) != 0) {
    status = device_fail(dev, CHOREO_FN2_FAILED, "%s: no CFN2 header", path);
  }
  uint32_t width_px = read_u32_le(header + 4);
  uint32_t height_px = read_u32_le(header + 8);
  uint32_t bpp = read_u32_le(header + 12);
  if (status == CHOREO_FN2_OK &&
      (bpp != stream_bpp || width_px == 0 || height_px == 0 || width_px > 8192 ||
       height_px > 8192)) {
    status = device_fail(dev, CHOREO_FN2_FAILED,
                  "%s: header says %ux%u at %u bytes per pixel; %s needs %u", path, width_px,
                  height_px, bpp, stream, stream_bpp);
  }
  size_t pixels = (size_t)width_px * height_px;
  uint8_t *raw = status == CHOREO_FN2_OK ? malloc(pixels * bpp) : NULL;
  uint8_t *converted = status == CHOREO_FN2_OK ? malloc(pixels * 4) : NULL;
  if (status == CHOREO_FN2_OK && (raw == NULL || converted == NULL)) {
    status = device_fail(dev, CHOREO_FN2_FAILED, "out of memory");
  }
  if (status == CHOREO_FN2_OK && fread(raw, 1, pixels * bpp, file) != pixels * bpp) {
    status = device_fail(dev, CHOREO_FN2_FAILED, "%s: expected %zu bytes of pixels after the header",
                  path, pixels * bpp);
  }
  fclose(file);
  if (status != CHOREO_FN2_OK) {
    free(raw);
    free(converted);
    return status;
  }
  if (bpp == 3) {
    /* RGB8 to BGRX, as libfreenect2's colour decoders deliver it. */
    for (size_t i = 0; i < pixels; ++i) {
      converted[4 * i + 0] = raw[3 * i + 2];
      converted[4 * i + 1] = raw[3 * i + 1];
      converted[4 * i + 2] = raw[3 * i + 0];
      converted[4 * i + 3] = 0;
    }
    out->format = CHOREO_FN2_FORMAT_BGRX;
  } else {
    /* u16 to f32, as libfreenect2's depth decoders deliver depth (mm) and IR. */
    float *values = (float *)(void *)converted;
    for (size_t i = 0; i < pixels; ++i) {
      values[i] = (float)((uint32_t)raw[2 * i] | ((uint32_t)raw[2 * i + 1] << 8));
    }
    out->format = CHOREO_FN2_FORMAT_FLOAT;
  }
  free(raw);
  dev->buffers[slot] = converted;
  out->data = converted;
  out->width_px = width_px;
  out->height_px = height_px;
  out->bytes_per_pixel = 4;
  out->timestamp_ticks = read_u32_le(header + 16);
  out->sequence = read_u32_le(header + 20);
  return CHOREO_FN2_OK;
}

static int32_t wait_locked(choreo_fn2_device *dev, choreo_fn2_frames *out) {
  playback_device *device = &dev->ctx->devices[dev->index];
  if (dev->generation != device->generation || device->unplugged) {
    return CHOREO_FN2_TIMEOUT;
  }
  if (!device->was_unplugged && device->next_frame == device->unplug_at_frame) {
    device->unplugged = 1;
    device->was_unplugged = 1;
    device->absent_scans_left = device->unplugged_scans;
    device->generation++;
    device->open = 0;
    return CHOREO_FN2_TIMEOUT;
  }
  static const struct {
    uint32_t bit;
    const char *name;
    uint32_t bytes_per_pixel;
  } streams[3] = {{CHOREO_FN2_STREAM_COLOR, "color", 3},
                  {CHOREO_FN2_STREAM_IR, "ir", 2},
                  {CHOREO_FN2_STREAM_DEPTH, "depth", 2}};
  choreo_fn2_frame *slots[3] = {&out->color, &out->ir, &out->depth};
  dev->holding = 1;
  for (uint32_t s = 0; s < 3; ++s) {
    if ((dev->streams & streams[s].bit) == 0) {
      continue;
    }
    int32_t status = load_frame(dev, streams[s].name, streams[s].bytes_per_pixel, s, slots[s]);
    if (status != CHOREO_FN2_OK) {
      choreo_fn2_release(dev);
      memset(out, 0, sizeof *out);
      return status;
    }
  }
  device->next_frame++;
  return CHOREO_FN2_OK;
}

int32_t choreo_fn2_wait(choreo_fn2_device *dev, uint32_t timeout_ms, choreo_fn2_frames *out) {
  (void)timeout_ms; /* Playback never blocks: a frame is there or it is not. */
  if (dev == NULL || out == NULL || dev->holding) {
    return CHOREO_FN2_INVALID_ARGUMENT;
  }
  memset(out, 0, sizeof *out);
  dev->last_error[0] = '\0';
  pthread_mutex_lock(&dev->ctx->lock);
  int32_t status = wait_locked(dev, out);
  pthread_mutex_unlock(&dev->ctx->lock);
  return status;
}

const char *choreo_fn2_device_error(const choreo_fn2_device *dev) {
  return dev != NULL ? dev->last_error : "";
}

void choreo_fn2_release(choreo_fn2_device *dev) {
  if (dev == NULL) {
    return;
  }
  for (int s = 0; s < 3; ++s) {
    free(dev->buffers[s]);
    dev->buffers[s] = NULL;
  }
  dev->holding = 0;
}

void choreo_fn2_close(choreo_fn2_device *dev) {
  if (dev == NULL) {
    return;
  }
  choreo_fn2_release(dev);
  choreo_fn2_context *ctx = dev->ctx;
  pthread_mutex_lock(&ctx->lock);
  playback_device *device = &ctx->devices[dev->index];
  if (dev->generation == device->generation) {
    device->open = 0;
  }
  pthread_mutex_unlock(&ctx->lock);
  free(dev);
}
