add_executable(calfree_serial_bench serial_rtt_bench.cpp
               ${PROJECT_SOURCE_DIR}/robots/mock/mock_robot.cpp)
target_include_directories(calfree_serial_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/robots/twin)
target_link_libraries(calfree_serial_bench PRIVATE calfree_serial_impl calfree_twin
                      benchmark::benchmark spdlog::spdlog)
calfree_warnings(calfree_serial_bench)
