// libFuzzer target: the pbstream reader and validator on hostile bytes. The contract under test: any input
// gives a map or a PbstreamError, never a crash, a leak, a hang or an allocation driven by a declared size.
//
// Input: byte 0 picks how the rest is used, so mutations reach both the framing and the messages (the
// records are gzip streams with a CRC: a mutated compressed byte almost never gets past inflate):
//   even: the rest is a .pbstream file as is (magic, size fields, gzip);
//   odd:  the rest is a list of records' inflated payloads, each a 4-byte little-endian length and the
//         protobuf bytes; the harness adds the magic, the size fields and the gzip framing.
// Seeds in src/ogm2pgbm/fuzz/corpus/ (made by make_corpus.py); run by scripts/fuzz.sh.
#include <zlib.h>

#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "ogm2pgbm/pbstream_format.h"
#include "ogm2pgbm/pbstream_reader.h"
#include "ogm2pgbm/pbstream_validator.h"

namespace {

void appendU64(std::string* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

std::string gzip(const uint8_t* data, size_t size) {
  z_stream zs{};
  if (deflateInit2(&zs, 1, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) __builtin_trap();
  std::string out(deflateBound(&zs, size), '\0');
  zs.next_in = const_cast<Bytef*>(data);
  zs.avail_in = static_cast<uInt>(size);
  zs.next_out = reinterpret_cast<Bytef*>(&out[0]);
  zs.avail_out = static_cast<uInt>(out.size());
  if (deflate(&zs, Z_FINISH) != Z_STREAM_END) __builtin_trap();
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

// The odd-mode input as a .pbstream file.
std::string frameRecords(const uint8_t* data, size_t size) {
  std::string file;
  appendU64(&file, ogm2pgbm::kPbstreamMagic);
  size_t i = 0;
  while (i + 4 <= size) {
    size_t len = static_cast<size_t>(data[i]) | static_cast<size_t>(data[i + 1]) << 8 |
                 static_cast<size_t>(data[i + 2]) << 16 | static_cast<size_t>(data[i + 3]) << 24;
    i += 4;
    if (len > size - i) len = size - i;
    const std::string compressed = gzip(data + i, len);
    appendU64(&file, compressed.size());
    file += compressed;
    i += len;
  }
  return file;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string bytes = (data[0] & 1) ? frameRecords(data + 1, size - 1)
                                          : std::string(reinterpret_cast<const char*>(data + 1), size - 1);
  std::istringstream in(bytes);
  ogm2pgbm::PbstreamReadInfo info;
  ogm2pgbm::PoseGraphMap map;
  try {
    map = ogm2pgbm::readPbstream(in, "fuzz input", {}, &info);
  } catch (const ogm2pgbm::PbstreamError& e) {
    // The documented refusal, which must name the input; anything else thrown escapes: a crash.
    if (std::string(e.what()).find("'fuzz input'") == std::string::npos) __builtin_trap();
    return 0;
  }
  const ogm2pgbm::ValidationReport report = ogm2pgbm::validate(map, &info);
  (void)report.toString();
  return 0;
}
