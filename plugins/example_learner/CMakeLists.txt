# An out-of-tree calfree learner plugin: copy this folder, rename the plugin, build it against an
# installed calfree:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/path/to/calfree/prefix && cmake --build build
#   ctest --test-dir build    # the conformance checks
#   CALFREE_PLUGIN_PATH=$PWD/build calfree pretrain -c example_learner.yaml -n 200 --no-report
cmake_minimum_required(VERSION 3.25)
project(calfree_example_greedy LANGUAGES CXX)

find_package(calfree 0.1 REQUIRED)

calfree_add_plugin(example_greedy SOURCES greedy_learner.cpp)

# `ctest --test-dir build`: the plugin keeps the learner contract (calfree conformance, run by
# the installed calfree on the built plugin with this folder's config)
enable_testing()
calfree_add_conformance_test(example_greedy CONFIG example_learner.yaml)
