# An out-of-tree calfree plugin: copy this folder, rename the plugin, build it against an
# installed calfree:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/path/to/calfree/prefix && cmake --build build
#   CALFREE_PLUGIN_PATH=$PWD/build calfree plugins
cmake_minimum_required(VERSION 3.25)
project(calfree_example_point LANGUAGES CXX)

find_package(calfree 0.1 REQUIRED)

calfree_add_plugin(example_point SOURCES point_robot.cpp)
