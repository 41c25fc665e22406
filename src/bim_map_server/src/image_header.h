// What an image file declares about its pixels, read from its header without decoding it: the loader
// checks a declared size against the file before OpenCV allocates for it.
#pragma once

#include <cstdint>
#include <string>

namespace bim_map_server {

struct ImageHeader {
  std::string format;        // "netpbm", "png", "bmp", "jpeg" or "tiff"
  uint64_t width = 0;        // pixels
  uint64_t height = 0;
  double pixel_bytes = 0.0;  // the pixels as stored uncompressed (double: declared sizes can overflow uint64)
  uint64_t data_bytes = 0;   // bytes of the file after the header, where the pixels are
  // Pixel bytes one stored byte can hold at most: 1 uncompressed, the codec's best ratio otherwise. A file
  // with pixel_bytes > data_bytes * max_ratio cannot hold what it declares.
  double max_ratio = 1.0;
};

// Reads the header of a pgm/ppm/pbm (P1..P6), png, bmp (uncompressed), jpeg or tiff (the formats map
// images come in). Throws std::invalid_argument for other formats and malformed headers.
ImageHeader readImageHeader(const std::string& path);

}  // namespace bim_map_server
