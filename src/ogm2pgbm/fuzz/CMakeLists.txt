# libFuzzer build of the pbstream reader (not a colcon package: scripts/fuzz.sh configures it with clang++
# into build_fuzz/ogm2pgbm). Compiles the reader's core sources directly, instrumented like the harness.
cmake_minimum_required(VERSION 3.16)
project(ogm2pgbm_fuzz CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(PKG ${CMAKE_CURRENT_SOURCE_DIR}/..)

find_package(Protobuf REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Eigen3 REQUIRED)

protobuf_generate_cpp(PROTO_SRCS PROTO_HDRS ${PKG}/proto/pbstream.proto)

add_executable(fuzz_pbstream_reader
  fuzz_pbstream_reader.cpp
  ${PKG}/src/pbstream_reader.cpp
  ${PKG}/src/pbstream_validator.cpp
  ${PKG}/src/point_cloud_compression.cpp
  ${PKG}/src/pose_graph_map.cpp
  ${PROTO_SRCS})
target_include_directories(fuzz_pbstream_reader PRIVATE ${PKG}/include ${CMAKE_CURRENT_BINARY_DIR} ${EIGEN3_INCLUDE_DIRS})
target_link_libraries(fuzz_pbstream_reader PRIVATE protobuf::libprotobuf ZLIB::ZLIB)
# The generated code is protobuf's, not ours: no sanitizer noise from its own conventions is expected, but
# it is instrumented too so that a bad read in it is caught.
target_compile_options(fuzz_pbstream_reader PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
target_link_options(fuzz_pbstream_reader PRIVATE -fsanitize=fuzzer,address,undefined)
