cmake_minimum_required(VERSION 3.25)
project(calfree VERSION 0.1.0 DESCRIPTION "Calibration-free hand-eye robot control via a database"
        LANGUAGES C CXX)

option(CALFREE_BUILD_TESTS "Build the test suite" ON)
option(CALFREE_BUILD_BENCHMARKS "Build the benchmarks" ON)
# Warnings are errors where the project checks itself (scripts/test.sh, CI, the presets of the
# sanitizer scripts); a user's build of any build type never fails on a warning.
option(CALFREE_WERROR "Treat compiler warnings as errors in calfree's own code" OFF)
set(CALFREE_SANITIZE "" CACHE STRING "Build with sanitizers: address (ASan+UBSan) or thread (TSan)")
set_property(CACHE CALFREE_SANITIZE PROPERTY STRINGS "" address thread)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
# The layout of the build folder is the layout of an install: bin/calfree, lib/ for the
# libraries, lib/calfree/plugins/ for every plugin. The loader finds plugins relative to the
# program, so the same rule works in both.
set(CALFREE_PLUGIN_SUBDIR "${CMAKE_INSTALL_LIBDIR}/calfree/plugins")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}")
set(CALFREE_PLUGIN_OUTPUT_DIR "${PROJECT_BINARY_DIR}/${CALFREE_PLUGIN_SUBDIR}")
set(CMAKE_BUILD_RPATH_USE_ORIGIN ON)
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

# every target, plugins (dlopen'ed MODULEs) included; docs/sanitizers.md, CMakePresets.json
include(cmake/CalfreeSanitizers.cmake)
calfree_sanitizer_flags("${CALFREE_SANITIZE}" CALFREE_SANITIZE_COMPILE CALFREE_SANITIZE_LINK)
add_compile_options(${CALFREE_SANITIZE_COMPILE})
add_link_options(${CALFREE_SANITIZE_LINK})

# libFuzzer targets (OFF by default; clang only): fuzz/CalfreeFuzz.cmake, docs/fuzzing.md
include(fuzz/CalfreeFuzz.cmake)

# ---- dependencies (Debian 12 packages; scripts/install-deps.sh installs them) ----
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio highgui)
find_package(urdfdom REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot-c++ plplot)
find_package(Threads REQUIRED)
# MPI (Open MPI from Debian) for pretraining across machines, `calfree pretrain --mpi`: used where
# found. Off by default under the sanitizers, whose leak and race reports Open MPI's own
# allocations and threads would fill (docs/sanitizers.md).
if(CALFREE_SANITIZE)
  set(calfree_mpi_default OFF)
else()
  set(calfree_mpi_default ON)
endif()
option(CALFREE_MPI "Build `calfree pretrain --mpi` where MPI is found" ${calfree_mpi_default})
set(CALFREE_HAVE_MPI OFF)
if(CALFREE_MPI)
  find_package(MPI COMPONENTS C)
  if(MPI_C_FOUND)
    set(CALFREE_HAVE_MPI ON)
  else()
    message(STATUS "calfree: MPI not found; `pretrain --mpi` is off (scripts/install-deps.sh installs Open MPI)")
  endif()
endif()

include(cmake/CalfreeWarnings.cmake)
include(cmake/CalfreePlugin.cmake)
include(cmake/CalfreeSubdirs.cmake)

# ---- the SDK: what plugins compile and link against ----
add_subdirectory(plugins)
# ---- modules ----
add_subdirectory(learning)
add_subdirectory(vision)
add_subdirectory(robots)
add_subdirectory(engine)

if(CALFREE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CALFREE_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(CALFREE_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# ---- install: program, plugins, SDK headers, libraries, CMake package ----
include(CMakePackageConfigHelpers)
install(EXPORT calfreeTargets NAMESPACE calfree:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/calfree)
configure_package_config_file(cmake/calfreeConfig.cmake.in
  "${PROJECT_BINARY_DIR}/calfreeConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/calfree
  PATH_VARS CALFREE_PLUGIN_SUBDIR CMAKE_INSTALL_BINDIR)
write_basic_package_version_file("${PROJECT_BINARY_DIR}/calfreeConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/calfreeConfig.cmake"
              "${PROJECT_BINARY_DIR}/calfreeConfigVersion.cmake"
              cmake/CalfreePlugin.cmake cmake/CalfreeWarnings.cmake cmake/CalfreeSanitizers.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/calfree)
install(DIRECTORY configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/calfree/configs)
