// Picture files by extension (svkit/render.h): PNG through svkit's own
// encoder (render.cpp), JPEG through libjpeg (Debian's libjpeg62-turbo).
#include <algorithm>
#include <cctype>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <ostream>
#include <string>

#include <jpeglib.h>

#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/render.h"

namespace svkit {
namespace {

void check_image(const Image& image, const char* format) {
  if (image.width < 1 || image.height < 1 ||
      image.rgb.size() != 3 * static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    throw InvalidArgument(std::string(format) + ": image of " + std::to_string(image.width) + " x " +
                          std::to_string(image.height) + " px with " + std::to_string(image.rgb.size()) + " bytes");
}

// libjpeg reports errors through error_exit, which must not return: jump
// back to jpeg_compress_rgb with the message.
struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void jpeg_error_exit(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->message);
  std::longjmp(err->jump, 1);
}

// Plain C state only between setjmp and longjmp (no destructors skipped).
// Returns false with `err.message` set on a libjpeg error; `*out` is
// malloc'ed by libjpeg and freed by the caller.
bool jpeg_compress_rgb(const Image& image, int quality, JpegError& err, unsigned char** out, unsigned long* size) {
  jpeg_compress_struct cinfo;
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpeg_error_exit;
  if (setjmp(err.jump)) {
    jpeg_destroy_compress(&cinfo);
    return false;
  }
  jpeg_create_compress(&cinfo);
  jpeg_mem_dest(&cinfo, out, size);
  cinfo.image_width = static_cast<JDIMENSION>(image.width);
  cinfo.image_height = static_cast<JDIMENSION>(image.height);
  cinfo.input_components = 3;
  cinfo.in_color_space = JCS_RGB;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, quality, TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  const std::size_t stride = 3 * static_cast<std::size_t>(image.width);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(image.rgb.data() + cinfo.next_scanline * stride);
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  jpeg_destroy_compress(&cinfo);
  return true;
}

}  // namespace

std::string encode_jpeg(const Image& image, int quality) {
  check_image(image, "JPEG");
  if (quality < 1 || quality > 100) throw InvalidArgument("JPEG quality must be 1..100, got " + std::to_string(quality));
  JpegError err{};
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  const bool ok = jpeg_compress_rgb(image, quality, err, &buf, &size);
  std::string bytes;
  if (ok) bytes.assign(reinterpret_cast<const char*>(buf), size);
  std::free(buf);
  if (!ok) throw IoError(std::string("JPEG encoder: ") + err.message);
  return bytes;
}

ImageFormat image_format(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".png") return ImageFormat::Png;
  if (ext == ".jpg" || ext == ".jpeg") return ImageFormat::Jpeg;
  throw InvalidArgument("'" + path.string() + "': pictures are written as .png, .jpg or .jpeg, not '" +
                        (ext.empty() ? std::string("(no extension)") : ext) + "'");
}

void write_image(const std::filesystem::path& path, const Image& image, int jpeg_quality) {
  const std::string bytes = image_format(path) == ImageFormat::Png ? encode_png(image) : encode_jpeg(image, jpeg_quality);
  write_atomically(path, [&](std::ostream& os) { os.write(bytes.data(), static_cast<std::streamsize>(bytes.size())); });
}

}  // namespace svkit
