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
calfree_add_subdirs()
