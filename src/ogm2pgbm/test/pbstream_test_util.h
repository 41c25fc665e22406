// Test helpers: a small hand-made PoseGraphMap, and an independent reading of the raw file (framing,
// gzip, protobuf wire format) so tests pin bytes without going through the library's own reader.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "ogm2pgbm/pose_graph_map.h"

namespace ogm2pgbm {
namespace testing {

// A scratch folder per test process, removed at exit.
inline std::string scratchDir() {
  static const std::string dir = [] {
    const auto d = std::filesystem::temp_directory_path() / ("ogm2pgbm_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    struct Cleanup {
      std::filesystem::path d;
      ~Cleanup() {
        std::error_code ec;
        std::filesystem::remove_all(d, ec);
      }
    };
    static Cleanup cleanup{d};
    return d.string();
  }();
  return dir;
}

inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline void writeFile(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::string u64le(uint64_t v) {
  std::string s(8, '\0');
  for (int i = 0; i < 8; ++i) s[i] = static_cast<char>((v >> (8 * i)) & 0xff);
  return s;
}

inline uint64_t readU64le(const std::string& s, size_t at) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[at + i]);
  return v;
}

inline std::string gzipBytes(const std::string& data) {
  z_stream zs{};
  deflateInit2(&zs, Z_BEST_COMPRESSION, Z_DEFLATED, 15 + 16, 9, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&zs, data.size()), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  zs.avail_in = static_cast<uInt>(data.size());
  zs.next_out = reinterpret_cast<Bytef*>(&out[0]);
  zs.avail_out = static_cast<uInt>(out.size());
  deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

inline std::string gunzipBytes(const std::string& data) {
  z_stream zs{};
  inflateInit2(&zs, 15 + 16);
  std::string out;
  char buf[1 << 16];
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  zs.avail_in = static_cast<uInt>(data.size());
  int rc = Z_OK;
  while (rc == Z_OK) {
    zs.next_out = reinterpret_cast<Bytef*>(buf);
    zs.avail_out = sizeof(buf);
    rc = inflate(&zs, Z_NO_FLUSH);
    out.append(buf, sizeof(buf) - zs.avail_out);
  }
  inflateEnd(&zs);
  if (rc != Z_STREAM_END) throw std::runtime_error("test gunzip failed");
  return out;
}

// The framing of a file, read independently of the library.
struct RawRecord {
  uint64_t offset = 0;           // of the size field
  std::string compressed;        // the payload as stored
};
struct RawFile {
  uint64_t magic = 0;
  std::vector<RawRecord> records;
  uint64_t consumed = 0;  // bytes covered by magic + records
  uint64_t size = 0;
};

inline RawFile splitRecords(const std::string& bytes) {
  RawFile f;
  f.size = bytes.size();
  f.magic = readU64le(bytes, 0);
  size_t at = 8;
  while (at + 8 <= bytes.size()) {
    const uint64_t n = readU64le(bytes, at);
    if (n > bytes.size() - at - 8) break;
    f.records.push_back({at, bytes.substr(at + 8, n)});
    at += 8 + n;
  }
  f.consumed = at;
  return f;
}

// Re-frames records (compressed payloads) into a file.
inline std::string joinRecords(const std::vector<std::string>& compressed_payloads) {
  std::string out = u64le(0x7b1d1f7b5bf501dbULL);
  for (const std::string& p : compressed_payloads) out += u64le(p.size()) + p;
  return out;
}

// One field of a protobuf message in wire format.
struct WireField {
  int number = 0;
  int wire_type = 0;
  uint64_t varint = 0;  // wire types 0, 1 (raw 64 bits), 5 (raw 32 bits)
  std::string bytes;    // wire type 2
};

inline uint64_t readVarint(const std::string& s, size_t* at) {
  uint64_t v = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (*at >= s.size()) throw std::runtime_error("varint runs past the end");
    const unsigned char c = static_cast<unsigned char>(s[(*at)++]);
    v |= static_cast<uint64_t>(c & 0x7f) << shift;
    if (c < 0x80) return v;
  }
  throw std::runtime_error("varint too long");
}

inline std::vector<WireField> wireFields(const std::string& s) {
  std::vector<WireField> out;
  size_t at = 0;
  while (at < s.size()) {
    const uint64_t key = readVarint(s, &at);
    WireField f;
    f.number = static_cast<int>(key >> 3);
    f.wire_type = static_cast<int>(key & 7);
    if (f.wire_type == 0) {
      f.varint = readVarint(s, &at);
    } else if (f.wire_type == 1 || f.wire_type == 5) {
      const int n = f.wire_type == 1 ? 8 : 4;
      for (int i = n - 1; i >= 0; --i) f.varint = (f.varint << 8) | static_cast<unsigned char>(s.at(at + i));
      at += n;
    } else if (f.wire_type == 2) {
      const uint64_t n = readVarint(s, &at);
      f.bytes = s.substr(at, n);
      at += n;
    } else {
      throw std::runtime_error("unexpected wire type");
    }
    out.push_back(f);
  }
  return out;
}

// The first field with this number (fails the test when missing).
inline WireField field(const std::string& message, int number) {
  for (const WireField& f : wireFields(message))
    if (f.number == number) return f;
  ADD_FAILURE() << "field " << number << " missing";
  return {};
}

inline bool hasField(const std::string& message, int number) {
  for (const WireField& f : wireFields(message))
    if (f.number == number) return true;
  return false;
}

inline double asDouble(const WireField& f) {
  double d;
  std::memcpy(&d, &f.varint, 8);
  return d;
}

inline float asFloat(const WireField& f) {
  const uint32_t bits = static_cast<uint32_t>(f.varint);
  float v;
  std::memcpy(&v, &bits, 4);
  return v;
}

inline std::vector<int64_t> packedVarints(const std::string& bytes) {
  std::vector<int64_t> v;
  size_t at = 0;
  while (at < bytes.size()) v.push_back(static_cast<int64_t>(readVarint(bytes, &at)));
  return v;
}

// A square grid of side n at `res` whose cells are all `value`, with every cell known.
inline SubmapGrid uniformGrid(int n, double res, double max_x, double max_y, uint16_t value) {
  SubmapGrid g;
  g.resolution = res;
  g.max_x = max_x;
  g.max_y = max_y;
  g.num_x_cells = n;
  g.num_y_cells = n;
  g.cells.assign(static_cast<size_t>(n) * n, value);
  g.known_min_x = 0;
  g.known_min_y = 0;
  g.known_max_x = n - 1;
  g.known_max_y = n - 1;
  return g;
}

// Two submaps (the second rotated and not square), three nodes with points, intra and inter constraints.
inline PoseGraphMap smallMap() {
  PoseGraphMap m;
  Submap a;
  a.id = {0, 0};
  a.local_pose = Rigid3::from2D(0.0, 0.0, 0.0);
  a.global_pose = Rigid3::from2D(0.0, 0.0, 0.0);
  a.num_range_data = 180;
  a.grid = uniformGrid(6, 0.05, 0.15, 0.15, correspondenceCostToValue(0.9f));  // free
  a.grid.cells[3] = correspondenceCostToValue(0.1f);                            // one occupied cell
  a.grid.cells[7] = kUnknownCell;
  m.submaps.push_back(a);

  Submap b;
  b.id = {0, 1};
  b.local_pose = Rigid3::from2D(1.0, 0.5, 0.0);
  b.global_pose = Rigid3::from2D(1.2, 0.4, 0.3);
  b.num_range_data = 90;
  b.finished = false;
  b.grid.resolution = 0.1;
  b.grid.max_x = 1.3;
  b.grid.max_y = 0.8;
  b.grid.num_x_cells = 4;
  b.grid.num_y_cells = 3;
  for (int i = 0; i < 12; ++i) b.grid.cells.push_back(static_cast<uint16_t>(1 + i * 2700));
  b.grid.known_min_x = 1;
  b.grid.known_min_y = 0;
  b.grid.known_max_x = 3;
  b.grid.known_max_y = 2;
  m.submaps.push_back(b);

  for (int i = 0; i < 3; ++i) {
    TrajectoryNode n;
    n.id = {0, i};
    n.timestamp = toUniversalTicks(1700000000.25 + i * 0.1);
    n.local_pose = i == 0 ? Rigid3() : Rigid3::from2D(0.1 * i, -0.05 * i, 0.02 * i);
    n.global_pose = i == 0 ? Rigid3() : Rigid3::from2D(0.1 * i + 0.01, -0.05 * i, 0.021 * i);
    for (int k = 0; k < 50; ++k) {
      const double a = k * 0.12;
      n.points.emplace_back(static_cast<float>((2.0 + i) * std::cos(a)), static_cast<float>((2.0 + i) * std::sin(a)), 0.f);
    }
    m.nodes.push_back(n);
  }
  for (int i = 0; i < 3; ++i) {
    Constraint c;
    c.submap_id = {0, 0};
    c.node_id = {0, i};
    c.relative_pose = Rigid3::from2D(0.1 * i, 0.0, 0.01 * i);
    c.translation_weight = 1e5;
    c.rotation_weight = 1e5;
    m.constraints.push_back(c);
  }
  Constraint inter;
  inter.submap_id = {0, 1};
  inter.node_id = {0, 0};
  inter.relative_pose = Rigid3::from2D(-1.0, -0.5, -0.3);
  inter.tag = Constraint::Tag::kInterSubmap;
  inter.translation_weight = 1.1e4;
  inter.rotation_weight = 1e5;
  m.constraints.push_back(inter);
  return m;
}

}  // namespace testing
}  // namespace ogm2pgbm
