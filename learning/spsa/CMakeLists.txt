# The `spsa` learner: implementation library (tests link it) and the plugin.
add_library(calfree_spsa_impl STATIC spsa_learner.cpp)
target_include_directories(calfree_spsa_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calfree_spsa_impl PUBLIC calfree::learning)
calfree_warnings(calfree_spsa_impl)
set_target_properties(calfree_spsa_impl PROPERTIES CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON)
calfree_add_plugin(spsa SOURCES plugin.cpp LINK calfree_spsa_impl)
