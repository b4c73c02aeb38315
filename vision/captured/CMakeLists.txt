add_library(calfree_captured_impl STATIC captured_vision.cpp)
set_target_properties(calfree_captured_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(calfree_captured_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calfree_captured_impl PUBLIC calfree_vision opencv_videoio)
calfree_warnings(calfree_captured_impl)

calfree_add_plugin(captured SOURCES plugin.cpp LINK calfree_captured_impl)
# the GUI part of OpenCV stays out of a plugin that does not use it
target_link_options(calfree_plugin_captured PRIVATE -Wl,--as-needed)
