# engine/: config loading and validation, the plugin loader, sessions, and the calfree program.

# configs/sim.yaml compiled in as the embedded default
set(embedded "${CMAKE_CURRENT_BINARY_DIR}/embedded_config.cpp")
add_custom_command(OUTPUT "${embedded}"
  COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/configs/sim.yaml -DOUT=${embedded}
          -DNAME=kEmbeddedDefaultConfig -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/configs/sim.yaml ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  COMMENT "Embedding configs/sim.yaml")

add_library(calfree_engine STATIC
  src/config.cpp
  src/loader.cpp
  src/sections.cpp
  src/setup.cpp
  src/episode.cpp
  src/progress.cpp
  src/pretrain.cpp
  src/messages.cpp
  src/ranks.cpp
  src/ranks_mpi.cpp
  src/track.cpp
  src/trajectory.cpp
  src/truth.cpp
  src/report.cpp
  src/conformance.cpp
  "${embedded}")
add_library(calfree::engine ALIAS calfree_engine)
target_include_directories(calfree_engine PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(calfree_engine PUBLIC calfree::sdk calfree::database_file yaml-cpp
                      TBB::tbb spdlog::spdlog fmt::fmt ${OpenCV_LIBS} ${CMAKE_DL_LIBS}
                      PRIVATE calfree::plot calfree::vision calfree::learning
                              PkgConfig::CPPHTTPLIB nlohmann_json::nlohmann_json)
calfree_warnings(calfree_engine)
# MPI for `calfree pretrain --mpi` where it is found (CALFREE_MPI; docs/scale-out.md)
if(CALFREE_HAVE_MPI)
  target_link_libraries(calfree_engine PRIVATE MPI::MPI_C)
  set_source_files_properties(src/ranks_mpi.cpp PROPERTIES COMPILE_DEFINITIONS CALFREE_HAVE_MPI=1)
endif()

add_executable(calfree
  cli/main.cpp
  cli/common.cpp
  cli/cmd_plugins.cpp
  cli/cmd_check.cpp
  cli/cmd_move.cpp
  cli/cmd_reference.cpp
  cli/cmd_compare.cpp
  cli/cmd_jobs.cpp
  cli/cmd_twin.cpp
  cli/cmd_db.cpp
  cli/cmd_reach.cpp
  cli/cmd_conformance.cpp)
target_link_libraries(calfree PRIVATE calfree::engine calfree_twin CLI11::CLI11 spdlog::spdlog
                      fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(calfree PRIVATE CALFREE_VERSION="${PROJECT_VERSION}")
calfree_warnings(calfree)
install(TARGETS calfree RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
include(${CMAKE_CURRENT_SOURCE_DIR}/plot.cmake)
