# The installable C/C++ package of fj: builds the fjc crate with cargo and
# installs, under CMAKE_INSTALL_PREFIX,
#   include/fj.h
#   lib/libfjc.a, lib/libfjc.so.<version> (+ the libfjc.so.<abi> and
#     libfjc.so links; SONAME libfjc.so.<abi>, set by fjc/build.rs)
#   lib/cmake/fj/fjConfig.cmake, fjConfigVersion.cmake: find_package(fj
#     CONFIG) with the imported targets fj::fj (shared) and fj::fj_static
#   lib/pkgconfig/fj.pc: pkg-config fj (add --static for libfjc.a's
#     system libraries)
#
#   cmake -S fjc -B target/fjc-cmake -DCMAKE_BUILD_TYPE=Release
#   cmake --build target/fjc-cmake
#   cmake --install target/fjc-cmake --prefix /opt/fj
#
# The version is the workspace's (`[workspace.package] version` in the
# top-level Cargo.toml, which every crate inherits), read here: one place
# for it, and fj_version() returns the same. The models compiled in are the files in models/ when
# cargo builds. FJ_CARGO_TARGET_DIR picks cargo's target directory (the
# workspace's target/ by default); with -DFJ_CARGO=OFF nothing is built and
# the libraries already in FJ_CARGO_TARGET_DIR/release are installed.
cmake_minimum_required(VERSION 3.16)

file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/../Cargo.toml" fj_version_line
     REGEX "^version = \"[0-9]+\\.[0-9]+\\.[0-9]+\"$" LIMIT_COUNT 1)
if(NOT fj_version_line MATCHES "\"([0-9]+)\\.([0-9]+)\\.([0-9]+)\"")
  message(FATAL_ERROR "Cargo.toml ([workspace.package]): no line 'version = \"MAJOR.MINOR.PATCH\"'")
endif()
set(fj_major ${CMAKE_MATCH_1})
set(fj_minor ${CMAKE_MATCH_2})
set(fj_patch ${CMAKE_MATCH_3})

project(fj VERSION ${fj_major}.${fj_minor}.${fj_patch}
        DESCRIPTION "C ABI of the flexible-joint controllers fj generates"
        LANGUAGES C)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# The ABI part of the SONAME, as fjc/build.rs makes it: the major version,
# or 0.<minor> while the major is 0 (cargo's reading of 0.x versions).
if(fj_major EQUAL 0)
  set(FJ_SOVERSION 0.${fj_minor})
  set(fj_compatibility SameMinorVersion)
else()
  set(FJ_SOVERSION ${fj_major})
  set(fj_compatibility SameMajorVersion)
endif()

get_filename_component(fj_workspace "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)
set(FJ_CARGO_TARGET_DIR "${fj_workspace}/target" CACHE PATH "cargo's target directory")
option(FJ_CARGO "Build fjc with cargo (--locked --release) as part of this build" ON)
set(fj_release "${FJ_CARGO_TARGET_DIR}/release")
set(fj_static_lib "${fj_release}/libfjc.a")
set(fj_shared_lib "${fj_release}/libfjc.so")

if(FJ_CARGO)
  find_program(CARGO cargo REQUIRED)
  # Always run: cargo knows whether anything changed (a source, a model file).
  add_custom_target(fjc_cargo ALL
    COMMAND ${CMAKE_COMMAND} -E env CARGO_TARGET_DIR=${FJ_CARGO_TARGET_DIR}
            ${CARGO} build --locked --release -p fjc
    WORKING_DIRECTORY "${fj_workspace}"
    BYPRODUCTS "${fj_static_lib}" "${fj_shared_lib}"
    COMMENT "cargo build --locked --release -p fjc"
    USES_TERMINAL)
endif()

install(FILES "${CMAKE_CURRENT_SOURCE_DIR}/include/fj.h" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES "${fj_static_lib}" DESTINATION ${CMAKE_INSTALL_LIBDIR})
# The real file carries the full version; libfjc.so.<abi> (the SONAME, what
# programs load) and libfjc.so (what the linker finds for -lfjc) link to it.
set(fj_shared_real libfjc.so.${PROJECT_VERSION})
install(FILES "${fj_shared_lib}" DESTINATION ${CMAKE_INSTALL_LIBDIR} RENAME ${fj_shared_real})
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/links")
file(CREATE_LINK ${fj_shared_real} "${CMAKE_CURRENT_BINARY_DIR}/links/libfjc.so.${FJ_SOVERSION}" SYMBOLIC)
file(CREATE_LINK libfjc.so.${FJ_SOVERSION} "${CMAKE_CURRENT_BINARY_DIR}/links/libfjc.so" SYMBOLIC)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/links/libfjc.so.${FJ_SOVERSION}"
              "${CMAKE_CURRENT_BINARY_DIR}/links/libfjc.so"
        DESTINATION ${CMAKE_INSTALL_LIBDIR})

# What libfjc.a needs besides libc (Rust's std: threads, dlopen, libm);
# the shared library records these itself.
set(FJ_STATIC_SYSTEM_LIBS "-lpthread -ldl -lm")

set(fj_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/fj)
configure_package_config_file(cmake/fjConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/fjConfig.cmake"
  INSTALL_DESTINATION ${fj_cmake_dir}
  PATH_VARS CMAKE_INSTALL_INCLUDEDIR CMAKE_INSTALL_LIBDIR)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/fjConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY ${fj_compatibility})
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/fjConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/fjConfigVersion.cmake"
        DESTINATION ${fj_cmake_dir})

# fj.pc finds the prefix from its own place (${pcfiledir}), so it holds
# when `cmake --install --prefix` differs from the configured prefix.
set(fj_pc_dir ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
file(RELATIVE_PATH fj_pc_to_prefix "/prefix/${fj_pc_dir}" "/prefix")
string(REGEX REPLACE "/$" "" fj_pc_to_prefix "${fj_pc_to_prefix}")
configure_file(cmake/fj.pc.in "${CMAKE_CURRENT_BINARY_DIR}/fj.pc" @ONLY)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/fj.pc" DESTINATION ${fj_pc_dir})
