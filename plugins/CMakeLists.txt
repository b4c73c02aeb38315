# The plugin SDK: the public headers of the three plugin kinds and the library behind them
# (parameters, camera model and grid, the episode Environment, the in-memory Database).
add_library(calfree_sdk SHARED
  sdk/number_text.cpp
  sdk/params.cpp
  sdk/plugin.cpp
  sdk/robot.cpp
  sdk/learner.cpp
  sdk/camera.cpp
  sdk/vision.cpp
  sdk/environment.cpp
  sdk/database.cpp)
add_library(calfree::sdk ALIAS calfree_sdk)
# calfree/version.hpp: the project's VERSION, which plugins' handshakes carry, and the libstdc++
# string ABI the SDK is built with (plugin.hpp refuses a plugin compiled with the other one)
include(CheckCXXSourceCompiles)
check_cxx_source_compiles("#include <string>
#ifndef _GLIBCXX_USE_CXX11_ABI
#error not libstdc++
#endif
int main() {}" CALFREE_LIBSTDCXX)
check_cxx_source_compiles("#include <string>
#if !(_GLIBCXX_USE_CXX11_ABI == 1)
#error old string ABI
#endif
int main() {}" CALFREE_LIBSTDCXX_CXX11_ABI)
if(NOT CALFREE_LIBSTDCXX)
  set(abi -1)
elseif(CALFREE_LIBSTDCXX_CXX11_ABI)
  set(abi 1)
else()
  set(abi 0)
endif()
set(CALFREE_SDK_CXX11_ABI ${abi} CACHE INTERNAL "libstdc++ string ABI of the SDK (-1: not libstdc++)")
configure_file(include/calfree/version.hpp.in include/calfree/version.hpp @ONLY)
target_include_directories(calfree_sdk PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(calfree_sdk PUBLIC Eigen3::Eigen)
target_compile_features(calfree_sdk PUBLIC cxx_std_20)
set_target_properties(calfree_sdk PROPERTIES EXPORT_NAME sdk VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR})
calfree_warnings(calfree_sdk)
install(TARGETS calfree_sdk EXPORT calfreeTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/calfree DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN *.in EXCLUDE)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/calfree/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/calfree)
# what an author starts from: the guide and the three examples (a robot without and one with a
# scene, a learner)
install(DIRECTORY example example_scene example_learner DESTINATION ${CMAKE_INSTALL_DATADIR}/calfree)
install(FILES ${PROJECT_SOURCE_DIR}/docs/plugin-guide.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/calfree)
