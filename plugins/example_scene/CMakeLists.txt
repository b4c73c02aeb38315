# An out-of-tree simulated robot with a scene, so calfree's simulated cameras (`projected`,
# `rendered`) see it. Copy this folder, rename the plugin, build it against an installed calfree:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/path/to/calfree/prefix && cmake --build build
#   CALFREE_PLUGIN_PATH=$PWD/build calfree pretrain -c example_scene.yaml
cmake_minimum_required(VERSION 3.25)
project(calfree_example_scene LANGUAGES CXX)

find_package(calfree 0.1 REQUIRED)

calfree_add_plugin(example_scene SOURCES scene_robot.cpp)
