add_library(calfree_rendered_impl STATIC rendered_vision.cpp)
set_target_properties(calfree_rendered_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(calfree_rendered_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calfree_rendered_impl PUBLIC calfree_vision)
calfree_warnings(calfree_rendered_impl)

calfree_add_plugin(rendered SOURCES plugin.cpp LINK calfree_rendered_impl)
# the GUI and video parts of OpenCV stay out of a plugin that does not use them
target_link_options(calfree_plugin_rendered PRIVATE -Wl,--as-needed)
