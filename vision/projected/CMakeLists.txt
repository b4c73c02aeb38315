add_library(calfree_projected_impl STATIC projected_vision.cpp)
set_target_properties(calfree_projected_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(calfree_projected_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calfree_projected_impl PUBLIC calfree_vision)
calfree_warnings(calfree_projected_impl)

calfree_add_plugin(projected SOURCES plugin.cpp LINK calfree_projected_impl)
# the GUI and video parts of OpenCV stay out of a plugin that does not use them
target_link_options(calfree_plugin_projected PRIVATE -Wl,--as-needed)
