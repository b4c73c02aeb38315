# tests/ mirrors the source tree: tests/<module>/[<backend>/]<unit>_test.cpp, plus integration/.
find_package(GTest REQUIRED)
include(GoogleTest)
calfree_add_subdirs()
