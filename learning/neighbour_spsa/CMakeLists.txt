# The `neighbour_spsa` learner: implementation library (tests link it) and the plugin.
add_library(calfree_neighbour_spsa_impl STATIC neighbour_spsa_learner.cpp)
target_include_directories(calfree_neighbour_spsa_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calfree_neighbour_spsa_impl PUBLIC calfree::learning)
calfree_warnings(calfree_neighbour_spsa_impl)
set_target_properties(calfree_neighbour_spsa_impl PROPERTIES CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON)
calfree_add_plugin(neighbour_spsa SOURCES plugin.cpp LINK calfree_neighbour_spsa_impl)
