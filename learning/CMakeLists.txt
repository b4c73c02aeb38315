# learning/: the database's SQLite store (the in-memory table is in the SDK), SPSA, and the
# learner strategies, each a plugin in a folder of its own (spsa, neighbour_spsa, database_only).
#
# calfree_learning: SPSA, Broyden, and the keys and episode steps the learners are made of
# (calfree/learning/reaching.hpp; no SQLite).
# calfree_database_file: the SQLite store and the db stats/export/merge functions.
# Both are static PIC libraries so plugins, the engine and the tests link them directly.
# (The in-memory table, calfree/database.hpp, is part of calfree::sdk: plugins/sdk/database.cpp.)
add_library(calfree_learning STATIC spsa.cpp broyden.cpp reaching.cpp)
add_library(calfree::learning ALIAS calfree_learning)
target_include_directories(calfree_learning PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(calfree_learning PUBLIC calfree::sdk)
calfree_warnings(calfree_learning)
# linked statically into each learner plugin: keep its symbols out of the plugins' exports
set_target_properties(calfree_learning PROPERTIES CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON)

add_library(calfree_database_file STATIC database_file.cpp database_tools.cpp)
add_library(calfree::database_file ALIAS calfree_database_file)
target_include_directories(calfree_database_file PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(calfree_database_file
  PUBLIC calfree::sdk nlohmann_json::nlohmann_json
  PRIVATE SQLite::SQLite3 fmt::fmt)
calfree_warnings(calfree_database_file)

calfree_add_subdirs()
