# bench/learning: the hot parts of the database (lookups, SQLite commits) as Google Benchmarks,
# and learning_figures, the program behind the learning figures of the note.
add_executable(learning_database_bench database_bench.cpp)
target_link_libraries(learning_database_bench PRIVATE calfree::database_file benchmark::benchmark)
calfree_warnings(learning_database_bench)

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
