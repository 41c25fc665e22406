#include "image_header.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <vector>

namespace bim_map_server {
namespace {

// The codecs' best compression ratios. Deflate: a 258-byte match per ~2 bits, about 1032:1. LZW: one
// 12-bit code per string of up to 4096 bytes. JPEG: every 8 x 8 block of every component needs at least
// one bit (its DC code), i.e. 512 samples per byte.
constexpr double kDeflateRatio = 1032.0;
constexpr double kLzwRatio = 4096.0 * 8.0 / 12.0;
constexpr double kJpegRatio = 512.0;

[[noreturn]] void malformed(const std::string& what) { throw std::invalid_argument(what); }

class Bytes {
 public:
  explicit Bytes(const std::string& path) : in_(path, std::ios::binary) {
    std::error_code ec;
    size_ = std::filesystem::file_size(path, ec);
    if (ec || !in_) malformed("cannot be read");
  }
  uint64_t size() const { return size_; }
  // `n` bytes at `offset`; an empty string when the file is shorter.
  std::string at(uint64_t offset, size_t n) {
    if (offset > size_ || n > size_ - offset) return {};
    std::string s(n, '\0');
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset));
    in_.read(&s[0], static_cast<std::streamsize>(n));
    return in_ ? s : std::string();
  }

 private:
  std::ifstream in_;
  uint64_t size_ = 0;
};

uint64_t be(const std::string& s, size_t at, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = v << 8 | static_cast<unsigned char>(s[at + i]);
  return v;
}
uint64_t le(const std::string& s, size_t at, int n) {
  uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = v << 8 | static_cast<unsigned char>(s[at + i]);
  return v;
}

// P1..P6: ASCII width, height (and maxval) separated by whitespace and # comments, one whitespace byte,
// then the raster.
ImageHeader netpbm(Bytes& file) {
  const std::string head = file.at(0, static_cast<size_t>(std::min<uint64_t>(file.size(), 1024)));
  const char kind = head[1];
  size_t i = 2;
  const auto field = [&]() {
    for (;;) {
      while (i < head.size() && std::isspace(static_cast<unsigned char>(head[i]))) ++i;
      if (i >= head.size() || head[i] != '#') break;
      while (i < head.size() && head[i] != '\n' && head[i] != '\r') ++i;
    }
    if (i >= head.size() || !std::isdigit(static_cast<unsigned char>(head[i])))
      malformed("has a malformed netpbm header (expected width, height and maxval in ASCII)");
    uint64_t v = 0;
    for (int digits = 0; i < head.size() && std::isdigit(static_cast<unsigned char>(head[i])); ++i, ++digits) {
      if (digits == 12) malformed("has a netpbm header field of more than 12 digits");
      v = v * 10 + static_cast<uint64_t>(head[i] - '0');
    }
    return v;
  };
  ImageHeader h;
  h.format = "netpbm";
  h.width = field();
  h.height = field();
  const bool bitmap = kind == '1' || kind == '4';
  const uint64_t maxval = bitmap ? 1 : field();
  ++i;  // the whitespace byte before the raster
  const double samples = static_cast<double>(h.width) * static_cast<double>(h.height) * (kind == '3' || kind == '6' ? 3 : 1);
  const double sample_bytes = maxval > 255 ? 2 : 1;
  if (kind == '4') h.pixel_bytes = static_cast<double>((h.width + 7) / 8) * static_cast<double>(h.height);
  else if (kind == '5' || kind == '6') h.pixel_bytes = samples * sample_bytes;
  else if (kind == '1') h.pixel_bytes = samples;  // one digit per pixel, which may touch
  else h.pixel_bytes = samples > 0 ? 2 * samples - 1 : 0;  // a number and a separator per sample
  h.data_bytes = file.size() > i ? file.size() - i : 0;
  return h;
}

ImageHeader png(Bytes& file) {
  const std::string ihdr = file.at(8, 25);  // length, "IHDR", width, height, depth, colour type, ...
  if (ihdr.size() != 25 || ihdr.compare(4, 4, "IHDR") != 0) malformed("is a png without its IHDR header");
  ImageHeader h;
  h.format = "png";
  h.width = be(ihdr, 8, 4);
  h.height = be(ihdr, 12, 4);
  const uint64_t depth = static_cast<unsigned char>(ihdr[16]), colour = static_cast<unsigned char>(ihdr[17]);
  const uint64_t channels = colour == 0 ? 1 : colour == 2 ? 3 : colour == 3 ? 1 : colour == 4 ? 2 : 4;
  // A filter byte per row (interlaced images have more rows, so this is a lower bound).
  h.pixel_bytes = static_cast<double>(h.height) * (1.0 + std::ceil(static_cast<double>(h.width * channels * depth) / 8.0));
  h.data_bytes = file.size() - 33;
  h.max_ratio = kDeflateRatio;
  return h;
}

ImageHeader bmp(Bytes& file) {
  const std::string head = file.at(0, 34);
  if (head.empty()) malformed("is a bmp cut short in its header");
  const uint64_t offset = le(head, 10, 4);
  const int64_t width = static_cast<int32_t>(le(head, 18, 4)), height = static_cast<int32_t>(le(head, 22, 4));
  const uint64_t bits = le(head, 28, 2), compression = le(head, 30, 4);
  // RLE bitmaps can skip 255 x 255 pixels in 4 bytes: a size they declare says nothing about the file.
  if (compression != 0 && compression != 3) malformed("is a compressed bmp (only uncompressed bmps are read)");
  ImageHeader h;
  h.format = "bmp";
  h.width = static_cast<uint64_t>(width < 0 ? -width : width);
  h.height = static_cast<uint64_t>(height < 0 ? -height : height);  // negative: stored top-down
  h.pixel_bytes = std::ceil(static_cast<double>(h.width * bits) / 32.0) * 4.0 * static_cast<double>(h.height);
  h.data_bytes = file.size() > offset ? file.size() - offset : 0;
  return h;
}

ImageHeader jpeg(Bytes& file) {
  uint64_t at = 2;
  for (;;) {
    const std::string marker = file.at(at, 4);
    if (marker.size() != 4 || static_cast<unsigned char>(marker[0]) != 0xff)
      malformed("is a jpeg without a frame header (SOF)");
    const unsigned char type = static_cast<unsigned char>(marker[1]);
    if (type == 0xff) {  // a fill byte before a marker
      ++at;
      continue;
    }
    if (type == 0x01 || (type >= 0xd0 && type <= 0xd7)) {  // markers without a segment
      at += 2;
      continue;
    }
    if (type == 0xd9 || type == 0xda) malformed("is a jpeg without a frame header (SOF)");
    const uint64_t length = be(marker, 2, 2);
    if (type >= 0xc0 && type <= 0xcf && type != 0xc4 && type != 0xc8 && type != 0xcc) {
      const std::string sof = file.at(at + 4, 6);  // precision, height, width, components
      if (sof.size() != 6) malformed("is a jpeg with a truncated frame header");
      ImageHeader h;
      h.format = "jpeg";
      h.height = be(sof, 1, 2);
      h.width = be(sof, 3, 2);
      h.pixel_bytes = static_cast<double>(h.width) * static_cast<double>(h.height) * static_cast<unsigned char>(sof[5]);
      h.data_bytes = file.size() - at;
      h.max_ratio = kJpegRatio;
      return h;
    }
    if (length < 2) malformed("is a jpeg with a malformed segment");
    at += 2 + length;
  }
}

ImageHeader tiff(Bytes& file) {
  const std::string head = file.at(0, 8);
  if (head.size() != 8) malformed("is a tiff cut short in its header");
  const bool little = head[0] == 'I';
  const auto num = [&](const std::string& s, size_t at, int n) { return little ? le(s, at, n) : be(s, at, n); };
  if (num(head, 2, 2) != 42) malformed("is a BigTIFF or malformed tiff (only classic tiffs are read)");
  const uint64_t ifd = num(head, 4, 4);
  const std::string count_bytes = file.at(ifd, 2);
  if (count_bytes.empty()) malformed("is a tiff whose first directory lies outside the file");
  const uint64_t count = num(count_bytes, 0, 2);
  const std::string entries = file.at(ifd + 2, static_cast<size_t>(count * 12));
  if (entries.empty() && count > 0) malformed("is a tiff with a truncated directory");
  ImageHeader h;
  h.format = "tiff";
  uint64_t bits = 1, samples = 1, compression = 1;
  for (uint64_t e = 0; e < count; ++e) {
    const size_t at = static_cast<size_t>(e * 12);
    const uint64_t tag = num(entries, at, 2), type = num(entries, at + 2, 2), n = num(entries, at + 4, 4);
    // An inline SHORT or LONG (multi-valued BitsPerSample: the first value, from its offset).
    uint64_t value = type == 3 ? num(entries, at + 8, 2) : num(entries, at + 8, 4);
    if (tag == 258 && n > 1 && type == 3) {
      const std::string first = n > 2 ? file.at(num(entries, at + 8, 4), 2) : entries.substr(at + 8, 2);
      value = first.size() == 2 ? num(first, 0, 2) : 0;
    }
    if (tag == 256) h.width = value;
    else if (tag == 257) h.height = value;
    else if (tag == 258) bits = value;
    else if (tag == 259) compression = value;
    else if (tag == 277) samples = value;
  }
  h.pixel_bytes = std::ceil(static_cast<double>(h.width) * static_cast<double>(samples) * static_cast<double>(bits) / 8.0) *
                  static_cast<double>(h.height);
  h.data_bytes = file.size();
  h.max_ratio = compression == 1 ? 1.0 : compression == 32773 ? 64.0 : compression == 8 || compression == 32946 ? kDeflateRatio
              : compression == 7 ? kJpegRatio : kLzwRatio;
  return h;
}

}  // namespace

ImageHeader readImageHeader(const std::string& path) {
  Bytes file(path);
  const std::string magic = file.at(0, std::min<uint64_t>(file.size(), 8));
  const auto starts = [&](const char* m, size_t n) { return magic.size() >= n && std::memcmp(magic.data(), m, n) == 0; };
  if (magic.size() >= 2 && magic[0] == 'P' && magic[1] >= '1' && magic[1] <= '6') return netpbm(file);
  if (starts("\x89PNG\r\n\x1a\n", 8)) return png(file);
  if (starts("BM", 2)) return bmp(file);
  if (starts("\xff\xd8", 2)) return jpeg(file);
  if (starts("II", 2) || starts("MM", 2)) return tiff(file);
  malformed("is not a pgm/ppm/pbm, png, bmp, jpeg or tiff image");
}

}  // namespace bim_map_server
