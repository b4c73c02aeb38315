# bench/robots/bullet_pa10: one 50 mm move_by in full and kinematic dynamics, with IK iterations
# per move, plus the IK solve and one collision check on their own.
#   build-*/bin/bullet_pa10_bench --benchmark_repetitions=10 --benchmark_report_aggregates_only
add_executable(bullet_pa10_bench bullet_pa10_bench.cpp)
target_link_libraries(bullet_pa10_bench PRIVATE calfree_bullet_pa10_impl benchmark::benchmark)
calfree_warnings(bullet_pa10_bench)
