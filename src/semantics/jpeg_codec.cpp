// libjpeg(-turbo) implementation of ImageCodec, in its own object file so
// programs that never use it need not link libjpeg.
#include <csetjmp>
#include <cstdio>

#include <jpeglib.h>

#include "travexplorer/semantics/model_server_clients.hpp"

namespace travexplorer {
namespace {

struct ErrorJump {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
};

void on_error(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<ErrorJump*>(cinfo->err);
  std::longjmp(e->jump, 1);
}
void on_message(j_common_ptr) {}

class LibJpegCodec final : public ImageCodec {
 public:
  std::string encode_jpeg(const RgbImage& image, int quality) const override {
    TRAVEXPLORER_ASSERT(!image.empty() && image.data.size() == size_t(3) * image.width * image.height,
                        "encode_jpeg needs a non-empty RGB image");
    jpeg_compress_struct c{};
    ErrorJump err{};
    c.err = jpeg_std_error(&err.mgr);
    err.mgr.error_exit = on_error;
    err.mgr.output_message = on_message;
    unsigned char* buf = nullptr;
    unsigned long size = 0;
    if (setjmp(err.jump)) {
      jpeg_destroy_compress(&c);
      std::free(buf);
      return {};
    }
    jpeg_create_compress(&c);
    jpeg_mem_dest(&c, &buf, &size);
    c.image_width = JDIMENSION(image.width);
    c.image_height = JDIMENSION(image.height);
    c.input_components = 3;
    c.in_color_space = JCS_RGB;
    jpeg_set_defaults(&c);
    jpeg_set_quality(&c, quality, TRUE);
    jpeg_start_compress(&c, TRUE);
    while (c.next_scanline < c.image_height) {
      JSAMPROW row = const_cast<JSAMPROW>(image.data.data() + size_t(c.next_scanline) * 3 * image.width);
      jpeg_write_scanlines(&c, &row, 1);
    }
    jpeg_finish_compress(&c);
    std::string out(reinterpret_cast<const char*>(buf), size);
    jpeg_destroy_compress(&c);
    std::free(buf);
    return out;
  }

  std::optional<RgbImage> decode_jpeg(std::string_view jpeg) const override {
    if (jpeg.empty()) return std::nullopt;
    jpeg_decompress_struct d{};
    ErrorJump err{};
    d.err = jpeg_std_error(&err.mgr);
    err.mgr.error_exit = on_error;
    err.mgr.output_message = on_message;
    RgbImage img;
    if (setjmp(err.jump)) {
      jpeg_destroy_decompress(&d);
      return std::nullopt;
    }
    jpeg_create_decompress(&d);
    jpeg_mem_src(&d, reinterpret_cast<const unsigned char*>(jpeg.data()), static_cast<unsigned long>(jpeg.size()));
    if (jpeg_read_header(&d, TRUE) != JPEG_HEADER_OK) {
      jpeg_destroy_decompress(&d);
      return std::nullopt;
    }
    d.out_color_space = JCS_RGB;
    jpeg_start_decompress(&d);
    img = RgbImage(int(d.output_width), int(d.output_height));
    while (d.output_scanline < d.output_height) {
      JSAMPROW row = img.data.data() + size_t(d.output_scanline) * 3 * img.width;
      jpeg_read_scanlines(&d, &row, 1);
    }
    jpeg_finish_decompress(&d);
    jpeg_destroy_decompress(&d);
    return img;
  }
};

}  // namespace

std::shared_ptr<const ImageCodec> make_libjpeg_codec() { return std::make_shared<LibJpegCodec>(); }

}  // namespace travexplorer
