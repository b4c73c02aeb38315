# Compiles every SDK header under CALFREE_INCLUDE (an installed prefix's include folder) alone,
# one translation unit each, with only that folder and Eigen on the include path: a header that
# needs anything else (a header of learning/, a missing include) fails here. Each is included
# twice, for its include guard. Configured by example_install_test.sh.
cmake_minimum_required(VERSION 3.25)
project(calfree_sdk_headers LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
file(GLOB_RECURSE headers RELATIVE "${CALFREE_INCLUDE}" "${CALFREE_INCLUDE}/calfree/*.hpp")
if(NOT headers)
  message(FATAL_ERROR "no SDK headers under CALFREE_INCLUDE='${CALFREE_INCLUDE}'")
endif()
set(sources)
foreach(header IN LISTS headers)
  string(MAKE_C_IDENTIFIER "${header}" name)
  set(source "${PROJECT_BINARY_DIR}/${name}.cpp")
  file(CONFIGURE OUTPUT "${source}" CONTENT "#include <${header}>\n#include <${header}>\n")
  list(APPEND sources "${source}")
endforeach()
add_library(sdk_headers OBJECT ${sources})
target_include_directories(sdk_headers PRIVATE "${CALFREE_INCLUDE}")
target_link_libraries(sdk_headers PRIVATE Eigen3::Eigen)
target_compile_options(sdk_headers PRIVATE -Wall -Wextra -Wpedantic -Werror)
