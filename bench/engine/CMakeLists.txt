# bench/engine: pretrain_bench, end-to-end pretraining throughput through the engine library and
# the real plugins (configs/sim.yaml), 1 and 2 threads alternately, projected and rendered cameras.
#   build/bin/pretrain_bench [--episodes 1500] [--rendered-episodes 40] [--reps 3] [--json]
add_executable(pretrain_bench pretrain_bench.cpp)
target_link_libraries(pretrain_bench PRIVATE calfree::engine CLI11::CLI11
                      nlohmann_json::nlohmann_json spdlog::spdlog)
target_compile_definitions(pretrain_bench PRIVATE CALFREE_CONFIGS="${PROJECT_SOURCE_DIR}/configs")
add_dependencies(pretrain_bench calfree_plugin_bullet_pa10 calfree_plugin_rendered
                 calfree_plugin_projected calfree_plugin_neighbour_spsa
                 calfree_plugin_database_only)
calfree_warnings(pretrain_bench)

# smoke test (a few seconds): runs, and the databases of 1 and 2 threads are identical (exit 1
# otherwise)
if(CALFREE_BUILD_TESTS)
  add_test(NAME bench.pretrain_bench_smoke
           COMMAND pretrain_bench --episodes 20 --rendered-episodes 2 --reps 1)
  set_tests_properties(bench.pretrain_bench_smoke PROPERTIES TIMEOUT 120)
endif()
