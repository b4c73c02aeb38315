# vision/: the library behind the camera backends (marker detector, OSMesa scene renderer,
# camera geometry, recorder, live view) and the backends themselves, one plugin per folder:
# rendered/, projected/, captured/.
add_library(calfree_vision STATIC
  detector.cpp
  geometry.cpp
  live_view.cpp
  recorder.cpp
  renderer.cpp)
add_library(calfree::vision ALIAS calfree_vision)
set_target_properties(calfree_vision PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(calfree_vision PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
# Only OSMesa, never libGL: the renderer fetches every GL entry point from OSMesa itself.
target_link_libraries(calfree_vision
  PUBLIC calfree::sdk opencv_core opencv_imgproc
  PRIVATE opencv_imgcodecs opencv_videoio opencv_highgui PkgConfig::OSMESA spdlog::spdlog
          ${CMAKE_DL_LIBS})
calfree_warnings(calfree_vision)

calfree_add_subdirs()
