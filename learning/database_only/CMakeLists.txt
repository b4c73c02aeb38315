# The `database_only` learner: implementation library (tests link it) and the plugin.
add_library(calfree_database_only_impl STATIC database_only_learner.cpp)
target_include_directories(calfree_database_only_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calfree_database_only_impl PUBLIC calfree::learning)
calfree_warnings(calfree_database_only_impl)
set_target_properties(calfree_database_only_impl PROPERTIES CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON)
calfree_add_plugin(database_only SOURCES plugin.cpp LINK calfree_database_only_impl)
