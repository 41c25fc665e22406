// Constants of the Cartographer .pbstream framing and the error both the reader and the writer throw.
#pragma once

#include <cstdint>
#include <stdexcept>

namespace ogm2pgbm {

// A .pbstream that cannot be read or written. what() names the file, the record and the problem.
class PbstreamError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Little-endian uint64 at the start of every file (bytes db 01 f5 5b 7b 1f 1d 7b).
constexpr uint64_t kPbstreamMagic = 0x7b1d1f7b5bf501dbULL;
// The serialization format we write; readers accept 1 and 2 (they differ only for 3D submaps).
constexpr uint32_t kPbstreamFormatVersion = 2;

}  // namespace ogm2pgbm
