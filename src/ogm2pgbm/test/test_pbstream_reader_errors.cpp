// Hostile and broken files: every one must give a PbstreamError naming the file (and the record),
// never a crash, a hang or an allocation driven by an untrusted size.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <random>
#include <set>

#include "ogm2pgbm/pbstream_reader.h"
#include "ogm2pgbm/pbstream_validator.h"
#include "ogm2pgbm/pbstream_writer.h"
#include "pbstream_test_util.h"

namespace ogm2pgbm {
namespace {

using namespace ogm2pgbm::testing;

// A valid file of the small map, and its raw pieces.
class HostilePbstream : public ::testing::Test {
 protected:
  void SetUp() override {
    valid_path_ = scratchDir() + "/valid.pbstream";
    writePbstream(smallMap(), valid_path_);
    valid_ = readFile(valid_path_);
    raw_ = splitRecords(valid_);
    ASSERT_EQ(raw_.records.size(), 9u);
    for (const RawRecord& r : raw_.records) compressed_.push_back(r.compressed);
  }

  // Writes `bytes` as a file and expects readPbstream to throw a PbstreamError whose message names the
  // file and contains `expected`.
  void expectRejected(const std::string& bytes, const std::string& expected, const PbstreamReaderOptions& options = {}) {
    const std::string path = scratchDir() + "/hostile_" + std::to_string(counter_++) + ".pbstream";
    writeFile(path, bytes);
    try {
      readPbstream(path, options);
      ADD_FAILURE() << "expected a PbstreamError containing '" << expected << "'";
    } catch (const PbstreamError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path), std::string::npos) << what;
      EXPECT_NE(what.find(expected), std::string::npos) << "expected '" << expected << "' in: " << what;
    }
  }

  std::string valid_path_, valid_;
  RawFile raw_;
  std::vector<std::string> compressed_;
  int counter_ = 0;
};

TEST_F(HostilePbstream, AcceptsTheUnmodifiedFile) { EXPECT_EQ(readPbstream(valid_path_).nodes.size(), 3u); }

TEST_F(HostilePbstream, RejectsAMissingFile) {
  try {
    readPbstream(scratchDir() + "/does_not_exist.pbstream");
    FAIL();
  } catch (const PbstreamError& e) {
    EXPECT_NE(std::string(e.what()).find("does_not_exist.pbstream"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("not found"), std::string::npos);
  }
  EXPECT_THROW(readPbstream(scratchDir()), PbstreamError);  // a folder
}

TEST_F(HostilePbstream, RejectsWrongMagic) {
  std::string bytes = valid_;
  bytes[0] = '\x00';
  expectRejected(bytes, "wrong magic");
  expectRejected("", "too short");
  expectRejected("\xdb\x01\xf5", "too short");
  expectRejected(std::string(4096, 'x'), "wrong magic");
}

TEST_F(HostilePbstream, RejectsTruncatedPbstreamAtEveryLength) {
  // Every proper prefix is refused: mid-magic, mid-size-field or mid-payload by the reader; a cut at a
  // record boundary (the framing has no trailer) by the validator, because the pose graph then lists
  // submaps or nodes without records. Only the trajectory-data record may go missing unnoticed: it is
  // optional (older Cartographer files have none).
  std::set<uint64_t> boundaries;
  for (const RawRecord& r : raw_.records) boundaries.insert(r.offset);
  const uint64_t last_record = raw_.records.back().offset;
  for (size_t n = 0; n < valid_.size(); ++n) {
    const std::string path = scratchDir() + "/truncated.pbstream";
    writeFile(path, valid_.substr(0, n));
    if (!boundaries.count(n) || n <= raw_.records[2].offset) {
      EXPECT_THROW(readPbstream(path), PbstreamError) << "prefix of " << n << " bytes";
      continue;
    }
    PbstreamReadInfo info;
    const PoseGraphMap map = readPbstream(path, {}, &info);
    if (n < last_record) {
      EXPECT_FALSE(validate(map, &info).ok()) << "prefix of " << n << " bytes (record boundary)";
    }
  }
  // Cut in the middle of the fourth record's payload: the message names the record and its offset.
  const RawRecord& r = raw_.records[3];
  expectRejected(valid_.substr(0, r.offset + 8 + r.compressed.size() / 2),
                 "record 3 at byte " + std::to_string(r.offset));
}

TEST_F(HostilePbstream, RejectsASizeFieldLargerThanTheRemainingFile) {
  std::string bytes = valid_;
  const uint64_t at = raw_.records[4].offset;
  bytes.replace(at, 8, u64le(valid_.size() - at - 8 + 1));  // one byte more than the file holds
  expectRejected(bytes, "but only " + std::to_string(valid_.size() - at - 8) + " remain");
  // Larger than the record but within the file: the gzip stream ends before the record does.
  bytes = valid_;
  bytes.replace(at, 8, u64le(raw_.records[4].compressed.size() + 20));
  expectRejected(bytes, "20 bytes after the end of the gzip stream");
}

TEST_F(HostilePbstream, RejectsAnAbsurdSizeFieldWithoutAllocating) {
  // 2^62 and 2^64-1: an allocation of that size would throw std::bad_alloc (not a PbstreamError) or
  // abort; the reader must compare against the file size first.
  for (uint64_t size : {uint64_t{1} << 62, ~uint64_t{0}, uint64_t{3} << 30}) {
    std::string bytes = valid_;
    bytes.replace(raw_.records[1].offset, 8, u64le(size));
    expectRejected(bytes, "size field says " + std::to_string(size));
  }
}

TEST_F(HostilePbstream, RejectsGzipDataThatDoesNotInflate) {
  std::vector<std::string> records = compressed_;
  records[3] = std::string("\x1f\x8b\x08\x00garbage-garbage-garbage", 27);
  expectRejected(joinRecords(records), "record 3");
  records[3] = "not gzip at all";
  expectRejected(joinRecords(records), "does not inflate");
  records[3] = "";
  expectRejected(joinRecords(records), "empty payload");
  // A valid gzip stream cut short inside the record.
  records[3] = compressed_[3].substr(0, compressed_[3].size() - 6);
  expectRejected(joinRecords(records), "truncated");
  // A corrupted deflate body (the CRC or the data no longer match).
  records[3] = compressed_[3];
  records[3][records[3].size() / 2] ^= 0x55;
  records[3][records[3].size() - 5] ^= 0x55;
  expectRejected(joinRecords(records), "record 3");
  // Raw zlib (not gzip) is refused: Cartographer writes gzip.
  records[3] = compressed_[3];
  std::string zlib_stream;
  {
    const std::string payload = gunzipBytes(compressed_[3]);
    uLongf n = compressBound(payload.size());
    zlib_stream.resize(n);
    compress(reinterpret_cast<Bytef*>(&zlib_stream[0]), &n, reinterpret_cast<const Bytef*>(payload.data()), payload.size());
    zlib_stream.resize(n);
  }
  records[3] = zlib_stream;
  expectRejected(joinRecords(records), "does not inflate");
}

TEST_F(HostilePbstream, RejectsAnInflatedSizeBomb) {
  // 64 MiB of zeros compresses to about 64 KB; with a 16 MiB cap inflation must stop at the cap.
  std::vector<std::string> records = compressed_;
  records.push_back(gzipBytes(std::string(64u << 20, '\0')));
  PbstreamReaderOptions options;
  options.max_inflated_record_bytes = 16u << 20;
  expectRejected(joinRecords(records), "inflates to more than 16777216 bytes", options);
  // A compressed record larger than the cap is refused before it is read into memory.
  options.max_inflated_record_bytes = compressed_[1].size() - 1;
  expectRejected(valid_,
                 "record 1 at byte " + std::to_string(raw_.records[1].offset) + ": size field says " +
                     std::to_string(compressed_[1].size()) + " bytes, more than the record limit",
                 options);
  // The default cap is 1 GiB.
  EXPECT_EQ(PbstreamReaderOptions().max_inflated_record_bytes, size_t{1} << 30);
}

TEST_F(HostilePbstream, RejectsAMessageThatDoesNotParse) {
  std::vector<std::string> records = compressed_;
  // Field 3 (submap), length-delimited, claiming 1000 bytes with 2 present.
  records[3] = gzipBytes(std::string("\x1a\xe8\x07\x08\x01", 5));
  expectRejected(joinRecords(records), "does not parse as SerializedData");
  // An invalid wire type (7) at the top level.
  records[3] = gzipBytes(std::string("\x1f\x00", 2));
  expectRejected(joinRecords(records), "does not parse");
  records = compressed_;
  records[0] = gzipBytes(std::string("\x0a\x05\x01", 3));
  expectRejected(joinRecords(records), "does not parse as SerializationHeader");
}

TEST_F(HostilePbstream, RejectsRecordsInTheWrongOrder) {
  std::vector<std::string> r = compressed_;
  std::swap(r[1], r[2]);  // options before the pose graph
  expectRejected(joinRecords(r), "expected the pose graph as the second record");
  r = compressed_;
  std::swap(r[2], r[3]);  // a submap before the options
  expectRejected(joinRecords(r), "third record");
  r = compressed_;
  r.insert(r.begin() + 5, compressed_[1]);  // a second pose graph
  expectRejected(joinRecords(r), "second pose graph");
  r = compressed_;
  r.erase(r.begin());  // no header: the pose graph does not carry a valid version
  expectRejected(joinRecords(r), "record 0");
  r = {compressed_[0], compressed_[1]};  // ends before the options
  expectRejected(joinRecords(r), "ends after 2 records");
}

TEST_F(HostilePbstream, RejectsUnsupportedFormatVersions) {
  std::vector<std::string> r = compressed_;
  r[0] = gzipBytes(std::string("\x08\x03", 2));
  expectRejected(joinRecords(r), "unsupported serialization format version 3");
  r[0] = gzipBytes("");  // version 0 (the field omitted)
  expectRejected(joinRecords(r), "version 0");
  r[0] = gzipBytes(std::string("\x08\x01", 2));  // version 1 loads
  const std::string path = scratchDir() + "/v1.pbstream";
  writeFile(path, joinRecords(r));
  EXPECT_EQ(readPbstream(path).format_version, 1u);
}

TEST_F(HostilePbstream, RejectsTrailingGarbage) {
  expectRejected(valid_ + "abc", "3 trailing bytes");
  expectRejected(valid_ + std::string(8, '\0'), "empty payload");
  expectRejected(valid_ + u64le(5) + "hello", "does not inflate");
}

TEST_F(HostilePbstream, RejectsMalformedContents) {
  std::vector<std::string> r = compressed_;
  // A submap with no submap_2d (a 3D submap): SerializedData{submap{submap_id{}}}.
  r[3] = gzipBytes(std::string("\x1a\x02\x0a\x00", 4));
  expectRejected(joinRecords(r), "3D maps are not supported");
  // A submap grid cell of -5 (cells must be 16-bit values): Submap{submap_2d{grid{cells: [-5]}}}.
  const std::string cells = std::string("\x12\x0a", 2) + "\xfb\xff\xff\xff\xff\xff\xff\xff\xff\x01";
  const std::string grid = std::string("\x22") + static_cast<char>(cells.size()) + cells;
  const std::string submap_2d = std::string("\x12") + static_cast<char>(grid.size()) + grid;
  r[3] = gzipBytes(std::string("\x1a") + static_cast<char>(submap_2d.size()) + submap_2d);
  expectRejected(joinRecords(r), "cell 0 holds -5");
  // A node whose point cloud claims more points than its data holds: Node{node_data{cloud{num_points 7}}}.
  r = compressed_;
  const std::string cloud = std::string("\x08\x07\x1a\x05\x02\x00\x00\x00\x01", 9);
  const std::string node_data = std::string("\x1a") + static_cast<char>(cloud.size()) + cloud;
  const std::string node = std::string("\x2a") + static_cast<char>(node_data.size()) + node_data;
  r[5] = gzipBytes(std::string("\x22") + static_cast<char>(node.size()) + node);
  expectRejected(joinRecords(r), "point cloud");
}

TEST_F(HostilePbstream, NeverCrashesOnRandomByteFlips) {
  // Any outcome but a crash or a non-PbstreamError exception is fine: most flips hit gzip's CRC.
  std::mt19937 rng(7);
  const std::string path = scratchDir() + "/flipped.pbstream";
  for (int trial = 0; trial < 300; ++trial) {
    std::string bytes = valid_;
    const int flips = 1 + trial % 4;
    for (int k = 0; k < flips; ++k) bytes[rng() % bytes.size()] ^= static_cast<char>(1 + rng() % 255);
    writeFile(path, bytes);
    try {
      readPbstream(path);
    } catch (const PbstreamError&) {
    }
  }
  // Payloads that inflate fine but are random protobuf bytes.
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<std::string> r = compressed_;
    std::string junk(1 + rng() % 200, '\0');
    for (char& c : junk) c = static_cast<char>(rng());
    r[1 + rng() % (r.size() - 1)] = gzipBytes(junk);
    writeFile(path, joinRecords(r));
    try {
      readPbstream(path);
    } catch (const PbstreamError&) {
    }
  }
}

// --- Issue 8's list, cases the tests above do not pin ---------------------------------------------

// Protobuf wire pieces: a length-delimited field and a varint field. Appended to a serialized message they
// merge into it (sub-messages merge, repeated fields append, scalars are replaced), which lets a test change
// one field of a real record.
std::string lengthField(int number, const std::string& bytes) {
  std::string out(1, static_cast<char>((number << 3) | 2));
  for (uint64_t n = bytes.size(); ; n >>= 7) {
    out += static_cast<char>((n & 0x7f) | (n >= 0x80 ? 0x80 : 0));
    if (n < 0x80) break;
  }
  return out + bytes;
}
std::string varintField(int number, uint64_t value) {
  std::string out(1, static_cast<char>(number << 3));
  for (;; value >>= 7) {
    out += static_cast<char>((value & 0x7f) | (value >= 0x80 ? 0x80 : 0));
    if (value < 0x80) break;
  }
  return out;
}
// SerializedData{submap{submap_2d{grid{<grid_fields>}}}}.
std::string submapGridFields(const std::string& grid_fields) {
  return lengthField(3, lengthField(2, lengthField(4, grid_fields)));
}

TEST_F(HostilePbstream, ReportsASubmapWithoutAPoseInThePoseGraph) {
  // The first submap record renamed to (0, 7): the pose graph has no pose for it (and lists (0, 0) without a
  // record). The framing and the messages are fine, so the reader takes it; the validator, which every consumer
  // runs (graph_localizer's FrozenMap::load, pbstream_to_ogm, pbstream_info), refuses the map naming the submap.
  std::vector<std::string> r = compressed_;
  r[3] = gzipBytes(gunzipBytes(compressed_[3]) + lengthField(3, lengthField(1, varintField(2, 7))));
  const std::string path = scratchDir() + "/submap_without_pose.pbstream";
  writeFile(path, joinRecords(r));
  PbstreamReadInfo info;
  const PoseGraphMap map = readPbstream(path, {}, &info);
  ASSERT_EQ(info.submaps_without_pose.size(), 1u);
  EXPECT_EQ(info.submaps_without_pose[0].submap_index, 7);
  const ValidationReport report = validate(map, &info);
  EXPECT_FALSE(report.ok());
  const std::string text = report.toString();
  EXPECT_NE(text.find("error: submap has no pose in the pose graph (1): submap (0, 7)"), std::string::npos) << text;
  EXPECT_NE(text.find("pose graph lists submaps that have no Submap record"), std::string::npos) << text;
}

TEST_F(HostilePbstream, RejectsGridsWithOutOfRangeCells) {
  // A cell above 16 bits: refused by the reader, naming the submap and the cell.
  std::vector<std::string> r = compressed_;
  r[3] = gzipBytes(gunzipBytes(compressed_[3]) + submapGridFields(lengthField(2, std::string("\xf0\xa2\x04", 3))));
  expectRejected(joinRecords(r), "submap (0, 0): cell 36 holds 70000 (expected a 16-bit correspondence-cost value)");
  // A cell with bit 15 (Cartographer's update marker) set, one cell more than num_x_cells * num_y_cells: read,
  // then refused by the validator.
  r[3] = gzipBytes(gunzipBytes(compressed_[3]) + submapGridFields(lengthField(2, varintField(0, 40000).substr(1))));
  std::string path = scratchDir() + "/marked_cell.pbstream";
  writeFile(path, joinRecords(r));
  PbstreamReadInfo info;
  PoseGraphMap map = readPbstream(path, {}, &info);
  std::string text = validate(map, &info).toString();
  EXPECT_NE(text.find("error: grid values have bit 15 (the update marker) set (1): submap (0, 0): 1 cells"),
            std::string::npos) << text;
  EXPECT_NE(text.find("error: grid cells do not match num_x_cells * num_y_cells (1): submap (0, 0) has 37 values, "
                      "expected 36"), std::string::npos) << text;
  // Cell limits of 2^30 x 2^30 with 36 cells: named by the validator; nothing sized by the limits is allocated
  // before it (the reader only keeps the cells the file holds).
  const std::string limits = lengthField(1, lengthField(3, varintField(1, 1u << 30) + varintField(2, 1u << 30)));
  r[3] = gzipBytes(gunzipBytes(compressed_[3]) + submapGridFields(limits));
  path = scratchDir() + "/huge_limits.pbstream";
  writeFile(path, joinRecords(r));
  map = readPbstream(path, {}, &info);
  text = validate(map, &info).toString();
  EXPECT_NE(text.find("submap (0, 0) has 36 values, expected 1152921504606846976"), std::string::npos) << text;
}

// Runs `read` in a child process whose address space is capped at its current size plus `headroom` bytes, so
// an allocation of gigabytes fails there (std::bad_alloc, not a PbstreamError) instead of succeeding lazily.
// The child exits 0 when `read` threw a PbstreamError containing `expected` within a second, with its peak
// RSS grown by under 32 MiB.
[[noreturn]] void readInCappedChild(const std::function<void()>& read, const std::string& expected, size_t headroom) {
  std::ifstream statm("/proc/self/statm");
  size_t pages = 0;
  statm >> pages;
  const rlim_t cap = pages * static_cast<size_t>(::sysconf(_SC_PAGESIZE)) + headroom;
  const rlimit limit{cap, cap};
  if (::setrlimit(RLIMIT_AS, &limit) != 0) std::_Exit(10);
  rusage before{};
  ::getrusage(RUSAGE_SELF, &before);
  const auto t0 = std::chrono::steady_clock::now();
  int code = 1;  // read returned
  try {
    read();
  } catch (const PbstreamError& e) {
    code = std::string(e.what()).find(expected) == std::string::npos ? 2 : 0;
    if (code) std::fprintf(stderr, "message: %s\n", e.what());
  } catch (const std::bad_alloc&) {
    code = 3;
  } catch (...) {
    code = 4;
  }
  rusage after{};
  ::getrusage(RUSAGE_SELF, &after);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "peak RSS %ld -> %ld KiB, %.3f s\n", before.ru_maxrss, after.ru_maxrss, seconds);
  if (code == 0 && after.ru_maxrss - before.ru_maxrss > 32 * 1024) code = 5;
  if (code == 0 && seconds > 1.0) code = 6;
  std::_Exit(code);
}

// Runs `read` in a child process whose address space is capped at its current size plus `headroom` bytes, so
// an allocation of gigabytes fails there (std::bad_alloc, not a PbstreamError) instead of succeeding lazily.
// Passes when `read` threw a PbstreamError containing `expected` within a second, the child's peak RSS grown
// by under 32 MiB (exit codes: 1 no error, 2 other message, 3 bad_alloc, 4 other exception, 5 RSS, 6 time).
void expectFailsFastWithoutAllocating(const std::function<void()>& read, const std::string& expected,
                                      size_t headroom = size_t{256} << 20) {
  EXPECT_EXIT(readInCappedChild(read, expected, headroom), ::testing::ExitedWithCode(0), "");
}

TEST_F(HostilePbstream, RejectsAHugeDeclaredSizeWithoutAllocating) {
  // A crafted header: the magic, then a record declaring 2^40 bytes (1 TiB) followed by a few bytes.
  const uint64_t tib = uint64_t{1} << 40;
  const std::string header = u64le(kPbstreamMagic) + u64le(tib) + std::string("\x1f\x8b\x08\x00", 4);
  const std::string path = scratchDir() + "/declares_1tib.pbstream";
  writeFile(path, header);
  expectFailsFastWithoutAllocating([&] { readPbstream(path); },
                                   "record 0 at byte 8: size field says 1099511627776 bytes but only 4 remain");
  // The same bytes from memory.
  expectFailsFastWithoutAllocating(
      [&] {
        std::istringstream in(header);
        readPbstream(in, "in-memory");
      },
      "pbstream 'in-memory': record 0 at byte 8: size field says 1099511627776 bytes");
  // A file that really is 1 TiB long (sparse: no disk used) so the size field fits it: the record limit (1 GiB)
  // refuses it before anything is read.
  const std::string sparse = scratchDir() + "/sparse_1tib.pbstream";
  writeFile(sparse, header);
  if (::truncate(sparse.c_str(), static_cast<off_t>(tib + 16)) != 0) GTEST_SKIP() << "no sparse files here";
  expectFailsFastWithoutAllocating([&] { readPbstream(sparse); },
                                   "size field says 1099511627776 bytes, more than the record limit of 1073741824");
  std::remove(sparse.c_str());
}

}  // namespace
}  // namespace ogm2pgbm
