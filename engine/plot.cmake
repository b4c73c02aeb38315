# calfree_plot: PNG figures drawn with PLplot (include/calfree/engine/plot.hpp). Included from
# engine/CMakeLists.txt; a library of its own so programs that draw no figures need no PLplot.
# Besides the C++ binding (PkgConfig::PLPLOT) it calls the C library directly (plgDevs).
pkg_check_modules(PLPLOT_C REQUIRED IMPORTED_TARGET plplot)
add_library(calfree_plot STATIC ${CMAKE_CURRENT_LIST_DIR}/src/plot.cpp)
add_library(calfree::plot ALIAS calfree_plot)
target_include_directories(calfree_plot PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_LIST_DIR}/include>)
target_link_libraries(calfree_plot PRIVATE PkgConfig::PLPLOT PkgConfig::PLPLOT_C ${OpenCV_LIBS}
                      Threads::Threads)
calfree_warnings(calfree_plot)
