# libFuzzer build of the map loader (not a colcon package: scripts/fuzz.sh configures it with clang++ into
# build_fuzz/bim_map_server). Compiles the loader's core sources directly, instrumented like the harness.
cmake_minimum_required(VERSION 3.16)
project(bim_map_server_fuzz CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(PKG ${CMAKE_CURRENT_SOURCE_DIR}/..)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs)
find_package(yaml-cpp REQUIRED)

add_executable(fuzz_map_loader fuzz_map_loader.cpp ${PKG}/src/map_io.cpp ${PKG}/src/image_header.cpp
  ${PKG}/src/occupancy_map.cpp)
target_include_directories(fuzz_map_loader PRIVATE ${PKG}/include ${OpenCV_INCLUDE_DIRS})
target_link_libraries(fuzz_map_loader PRIVATE ${OpenCV_LIBS} yaml-cpp)
target_compile_options(fuzz_map_loader PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
target_link_options(fuzz_map_loader PRIVATE -fsanitize=fuzzer,address,undefined)
