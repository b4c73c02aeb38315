# tests/ mirrors the source tree: tests/<module>/[<backend>/]<unit>_test.cpp, plus integration/.
find_package(GTest REQUIRED)
include(GoogleTest)
# How much slower than an optimised build the programs run: the bounds of the end-to-end tests
# (their waits and ctest's TIMEOUT) scale with it. An unoptimised Debug build runs Bullet, the
# renderer and the detector several times slower; so do the sanitizers.
if(CMAKE_BUILD_TYPE STREQUAL "Debug" OR CALFREE_SANITIZE)
  set(CALFREE_TEST_TIME_SCALE 5)
else()
  set(CALFREE_TEST_TIME_SCALE 1)
endif()
# Whether calfree_add_plugin must link with -z defs here, as docs/plugin-guide.md promises (on
# Linux; not under a sanitizer with Clang): stated apart from cmake/CalfreePlugin.cmake, so the
# tests that build a plugin with a missing symbol fail when the helper stops doing it.
if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND
   (CMAKE_CXX_COMPILER_ID STREQUAL "GNU" OR NOT CALFREE_SANITIZE))
  set(CALFREE_TEST_ZDEFS defs)
else()
  set(CALFREE_TEST_ZDEFS no-defs)
endif()
calfree_add_subdirs()
