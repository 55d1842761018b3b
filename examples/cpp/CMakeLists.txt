# The C++ example built against the installed fj package (the pattern for a
# ros2_control package: find_package(fj) and link fj::fj or fj::fj_static).
# Install the package first (fjc/CMakeLists.txt), then point
# CMAKE_PREFIX_PATH at its prefix:
#   cmake -S fjc -B target/fjc-cmake -DCMAKE_BUILD_TYPE=Release
#   cmake --build target/fjc-cmake && cmake --install target/fjc-cmake --prefix target/fj-prefix
#   cmake -S examples/cpp -B target/cpp-example -DCMAKE_PREFIX_PATH=$PWD/target/fj-prefix
#   cmake --build target/cpp-example && ctest --test-dir target/cpp-example --output-on-failure
cmake_minimum_required(VERSION 3.16)
project(fj_example LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

# This example is written against fj 0.1's ABI (0.x: the same minor).
find_package(fj 0.1 CONFIG REQUIRED)
message(STATUS "fj ${fj_VERSION} from ${fj_DIR}")

set(fj_example_headers fj.hpp fj_effort_controller.hpp drive.hpp)
function(fj_example_program name source library)
  add_executable(${name} ${source} ${fj_example_headers})
  target_compile_features(${name} PRIVATE cxx_std_17)
  set_target_properties(${name} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${name} PRIVATE -Wall -Wextra -Werror -pedantic)
  target_link_libraries(${name} PRIVATE ${library})
endfunction()

# The closed loop against the shared library (its RPATH points at the
# installed lib/) and against the static one; the drive conversions.
fj_example_program(fj_example main.cpp fj::fj)
fj_example_program(fj_example_static main.cpp fj::fj_static)
fj_example_program(drive_check drive_check.cpp fj::fj_static)

# The closed loops CI runs (thresholds: README.md here).
enable_testing()
add_test(NAME drive_check COMMAND drive_check)
set_tests_properties(drive_check PROPERTIES PASS_REGULAR_EXPRESSION "drive_check: ok")
add_test(NAME two_link_1kHz COMMAND fj_example --model two_link --rate 1000 --max-e1 1e-5)
add_test(NAME panda_1kHz COMMAND fj_example_static --model panda --rate 1000 --max-e1 1e-4)
# The Panda through drives (README.md here: mapping a drive's interfaces):
# 2^20-count link encoders, 2^14-count motor encoders behind 100:1 and 80:1
# gears, mixed signs, offsets, a current command; the hardware reports
# whole counts.
add_test(NAME panda_1kHz_drives COMMAND fj_example --model panda --rate 1000 --max-e1 1e-4
  --link-counts 2^20 --motor-counts 2^14 --gear-ratio 100,100,100,100,80,80,80
  --link-sign 1,-1,1,-1,1,-1,1 --motor-sign -1,1,1,-1,1,1,-1
  --link-offset 12345,-500,0,7,99,-3,1 --motor-offset 1000000,-2,0,5,-77777,3,8 --torque-constant 0.1)
