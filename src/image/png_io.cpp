#include "image/png_io.h"

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <string>

#include "core/file_io.h"

namespace ssm {

namespace {

// libpng reports errors through longjmp; the message is kept for the Diagnostics.
struct PngContext {
  char message[256] = {};
  std::string* output = nullptr;       // writing
  const std::string* input = nullptr;  // reading
  size_t offset = 0;
};

void on_error(png_structp png, png_const_charp message) {
  auto* context = static_cast<PngContext*>(png_get_error_ptr(png));
  std::snprintf(context->message, sizeof(context->message), "%s", message);
  png_longjmp(png, 1);
}

void on_warning(png_structp, png_const_charp) {}

void write_bytes(png_structp png, png_bytep data, png_size_t length) {
  auto* context = static_cast<PngContext*>(png_get_io_ptr(png));
  context->output->append(reinterpret_cast<const char*>(data), length);
}

void flush_bytes(png_structp) {}

void read_bytes(png_structp png, png_bytep data, png_size_t length) {
  auto* context = static_cast<PngContext*>(png_get_io_ptr(png));
  if (context->input->size() - context->offset < length) {
    png_error(png, "the file is truncated");
  }
  std::memcpy(data, context->input->data() + context->offset, length);
  context->offset += length;
}

// Encodes rows (already in PNG byte order) with the given colour type and bit depth into
// *bytes. The objects libpng's longjmp could see half-changed live in the caller's frame, so
// nothing in this frame is modified between setjmp and longjmp.
Status encode_rows(const char* path, png_bytepp rows, uint32_t width, uint32_t height,
                   int colour_type, int bit_depth, PngContext* context, Diagnostics& diag) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, context, on_error, on_warning);
  if (png == nullptr) return diag.fail(Status::kOutOfMemory, "%s: libpng cannot start", path);
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return diag.fail(Status::kIo, "%s: cannot encode the PNG: %s", path, context->message);
  }
  png_set_write_fn(png, context, write_bytes, flush_bytes);
  png_set_IHDR(png, info, width, height, bit_depth, colour_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return Status::kOk;
}

Status encode(const char* path, std::vector<png_bytep>& rows, uint32_t width, uint32_t height,
              int colour_type, int bit_depth, Diagnostics& diag) {
  PngContext context;
  std::string bytes;
  context.output = &bytes;
  const Status status =
      encode_rows(path, rows.data(), width, height, colour_type, bit_depth, &context, diag);
  if (status != Status::kOk) return status;
  return write_file_atomically(path, bytes, diag);
}

// What decode() found: the pixels as libpng delivers them (8 or 16 bits per sample).
struct Decoded {
  uint32_t width = 0;
  uint32_t height = 0;
  int depth = 0;
  const char* refusal = nullptr;  // why the image is not served, or nullptr
  std::vector<uint8_t> data;
  std::vector<png_bytep> rows;
};

Status decode(const char* path, PngContext* context, Decoded* out, Diagnostics& diag) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, context, on_error, on_warning);
  if (png == nullptr) return diag.fail(Status::kOutOfMemory, "%s: libpng cannot start", path);
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return diag.fail(Status::kMalformed, "%s: %s", path, context->message);
  }
  png_set_read_fn(png, context, read_bytes);
  png_set_user_limits(png, 1u << 15, 1u << 15);  // a forged header cannot ask for terabytes
  png_read_info(png, info);
  out->width = png_get_image_width(png, info);
  out->height = png_get_image_height(png, info);
  out->depth = png_get_bit_depth(png, info);
  const int colour = png_get_color_type(png, info);
  if (colour != PNG_COLOR_TYPE_GRAY) {
    out->refusal = colour == PNG_COLOR_TYPE_PALETTE      ? "a palette image"
                   : colour == PNG_COLOR_TYPE_GRAY_ALPHA ? "a grayscale image with alpha"
                                                         : "a colour image";
  } else if (png_get_interlace_type(png, info) != PNG_INTERLACE_NONE) {
    out->refusal = "interlaced";
  }
  if (out->refusal != nullptr) {
    png_destroy_read_struct(&png, &info, nullptr);
    return Status::kOk;
  }
  if (out->depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  png_read_update_info(png, info);
  const size_t row_bytes = png_get_rowbytes(png, info);
  out->data.resize(row_bytes * out->height);
  out->rows.resize(out->height);
  for (uint32_t y = 0; y < out->height; ++y) out->rows[y] = out->data.data() + y * row_bytes;
  png_read_image(png, out->rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return Status::kOk;
}

}  // namespace

Status write_png_gray16(const char* path, const uint16_t* values, uint32_t width, uint32_t height,
                        Diagnostics& diag) {
  if (width == 0 || height == 0 || values == nullptr) {
    return diag.fail(Status::kInvalidArgument, "%s: cannot write an empty %u x %u image", path,
                     width, height);
  }
  // PNG stores 16-bit samples big-endian.
  std::vector<uint8_t> data(size_t{width} * height * 2);
  for (size_t i = 0; i < size_t{width} * height; ++i) {
    data[2 * i] = static_cast<uint8_t>(values[i] >> 8);
    data[2 * i + 1] = static_cast<uint8_t>(values[i] & 0xFF);
  }
  std::vector<png_bytep> rows(height);
  for (uint32_t y = 0; y < height; ++y) rows[y] = data.data() + size_t{y} * width * 2;
  return encode(path, rows, width, height, PNG_COLOR_TYPE_GRAY, 16, diag);
}

Status write_png_rgb8(const char* path, const uint8_t* rgb, uint32_t width, uint32_t height,
                      Diagnostics& diag) {
  if (width == 0 || height == 0 || rgb == nullptr) {
    return diag.fail(Status::kInvalidArgument, "%s: cannot write an empty %u x %u image", path,
                     width, height);
  }
  std::vector<png_bytep> rows(height);
  for (uint32_t y = 0; y < height; ++y) {
    rows[y] = const_cast<png_bytep>(rgb + size_t{y} * width * 3);
  }
  return encode(path, rows, width, height, PNG_COLOR_TYPE_RGB, 8, diag);
}

Status read_png_gray16(const char* path, GrayImage16* out, Diagnostics& diag) {
  *out = GrayImage16();
  std::string bytes;
  Status status = read_whole_file(path, &bytes, diag);
  if (status != Status::kOk) return status;
  if (bytes.size() < 8 || png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) != 0) {
    return diag.fail(Status::kMalformed, "%s: not a PNG file (no PNG signature)", path);
  }
  PngContext context;
  context.input = &bytes;
  Decoded decoded;
  status = decode(path, &context, &decoded, diag);
  if (status != Status::kOk) return status;
  if (decoded.refusal != nullptr) {
    return diag.fail(Status::kUnsupported, "%s: %s, expected a non-interlaced grayscale PNG", path,
                     decoded.refusal);
  }
  const std::vector<uint8_t>& data = decoded.data;
  const int depth = decoded.depth;
  GrayImage16 image;
  image.width = decoded.width;
  image.height = decoded.height;
  image.values.resize(size_t{image.width} * image.height);
  for (size_t i = 0; i < image.values.size(); ++i) {
    if (depth == 16) {
      image.values[i] = static_cast<uint16_t>(data[2 * i] << 8 | data[2 * i + 1]);
    } else {
      // Scale 8-bit (expanded from 1, 2, 4 bits as well) to 16 bits: 255 -> 65535.
      image.values[i] = static_cast<uint16_t>(data[i] * 257);
    }
  }
  *out = std::move(image);
  return Status::kOk;
}

}  // namespace ssm
