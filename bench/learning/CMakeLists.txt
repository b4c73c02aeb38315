# bench/learning: the hot parts of the database (lookups, neighbour search, SQLite commits) and
# one SPSA iteration as Google Benchmarks, and learning_figures, the program behind the learning figures of the note.
add_executable(learning_database_bench database_bench.cpp)
target_link_libraries(learning_database_bench PRIVATE calfree::database_file benchmark::benchmark)
calfree_warnings(learning_database_bench)

# one SPSA iteration through the Environment, on the kinematic PA-10 and on an ideal arm
add_executable(learning_spsa_bench spsa_bench.cpp)
target_link_libraries(learning_spsa_bench PRIVATE calfree::learning calfree_bullet_pa10_impl
                      calfree_projected_impl benchmark::benchmark)
calfree_warnings(learning_spsa_bench)

# the figures load the mock robot, the projected vision and the learners as plugins, through the
# test support library (built with the tests)
if(TARGET calfree_learning_test_support)
  add_executable(learning_figures learning_figures.cpp)
  target_link_libraries(learning_figures PRIVATE calfree_learning_test_support
                        nlohmann_json::nlohmann_json)
  calfree_warnings(learning_figures)
  add_dependencies(learning_figures calfree_plugin_mock calfree_plugin_projected calfree_plugin_spsa
                   calfree_plugin_neighbour_spsa calfree_plugin_database_only)
endif()
