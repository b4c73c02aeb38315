# Round trip of one command over a pty (Google Benchmark, mock robot behind the twin device):
#   build-*/bin/calfree_serial_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only
add_executable(calfree_serial_bench serial_rtt_bench.cpp
               ${PROJECT_SOURCE_DIR}/robots/mock/mock_robot.cpp)
target_include_directories(calfree_serial_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/robots/twin)
target_link_libraries(calfree_serial_bench PRIVATE calfree_serial_impl calfree_twin
                      benchmark::benchmark spdlog::spdlog)
calfree_warnings(calfree_serial_bench)

# The hardware figures for the note: round trip over the pty, MJPEG observation latency against
# rendered in-process, and a reach episode over the twin against simulation (medians).
#   build-*/bin/hardware_figures [--episodes 5] [--observations 60] [--fps 25 --fps 100] [--json F]
add_executable(hardware_figures hardware_figures.cpp)
target_link_libraries(hardware_figures PRIVATE calfree::engine calfree_twin calfree_serial_impl CLI11::CLI11
                      nlohmann_json::nlohmann_json spdlog::spdlog)
target_compile_definitions(hardware_figures PRIVATE
  CALFREE_CONFIGS="${PROJECT_SOURCE_DIR}/configs")
add_dependencies(hardware_figures calfree_plugin_bullet_pa10 calfree_plugin_rendered
                 calfree_plugin_captured calfree_plugin_serial calfree_plugin_neighbour_spsa
                 calfree_plugin_projected)
calfree_warnings(hardware_figures)
