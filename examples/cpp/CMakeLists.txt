# The same build as the Makefile, for CMake users (and the pattern for a
# ros2_control package: an imported static library with its include dir
# and the system libraries Rust's std needs). Build the library first:
#   cargo build --release -p fjc
#   cmake -S examples/cpp -B target/cpp-example-cmake && cmake --build target/cpp-example-cmake
cmake_minimum_required(VERSION 3.16)
project(fj_example LANGUAGES CXX)

set(FJ_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." CACHE PATH "The fj workspace")

add_library(fjc STATIC IMPORTED)
set_target_properties(fjc PROPERTIES
  IMPORTED_LOCATION "${FJ_ROOT}/target/release/libfjc.a"
  INTERFACE_INCLUDE_DIRECTORIES "${FJ_ROOT}/fjc/include"
  INTERFACE_LINK_LIBRARIES "pthread;dl;m")

add_executable(fj_example main.cpp)
target_compile_features(fj_example PRIVATE cxx_std_17)
target_link_libraries(fj_example PRIVATE fjc)
