# An out-of-tree calfree plugin: copy this folder, rename the plugin, build it against an
# installed calfree:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/path/to/calfree/prefix && cmake --build build
#   ctest --test-dir build    # the conformance checks
#   CALFREE_PLUGIN_PATH=$PWD/build calfree plugins
cmake_minimum_required(VERSION 3.25)
project(calfree_example_point LANGUAGES CXX)

find_package(calfree 0.1 REQUIRED)

calfree_add_plugin(example_point SOURCES point_robot.cpp)

# `ctest --test-dir build`: the plugin keeps the robot contract (calfree conformance, run by the
# installed calfree on the built plugin with this folder's config)
enable_testing()
calfree_add_conformance_test(example_point CONFIG example.yaml)
