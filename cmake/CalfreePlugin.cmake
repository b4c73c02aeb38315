# calfree_add_plugin(NAME SOURCES src... [LINK target...] [NO_INSTALL])
#
# Builds a calfree plugin: a shared module `calfree-NAME.so` linked against calfree::sdk,
# written into CALFREE_PLUGIN_OUTPUT_DIR (default: the current build folder) and installed into
# the plugin folder of the prefix. The same helper builds the in-tree plugins and plugins built
# out of tree against an installed calfree (find_package(calfree)).
function(calfree_add_plugin name)
  cmake_parse_arguments(ARG "NO_INSTALL" "" "SOURCES;LINK" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "calfree_add_plugin(${name}): SOURCES is required")
  endif()
  set(target calfree_plugin_${name})
  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE calfree::sdk ${ARG_LINK})
  # every symbol resolved when the plugin is linked, not at load time: a missing one is a link
  # error naming it. GNU ld, gold, lld and mold on Linux take -z defs. Under a sanitizer GCC links
  # its shared runtime (libasan, libubsan, libtsan) into the plugin, so -z defs holds; Clang
  # leaves the runtime to the program, whose __asan_* / __tsan_* symbols the plugin gets only
  # when it is loaded, so there it is left out.
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND
     (CMAKE_CXX_COMPILER_ID STREQUAL "GNU" OR (NOT CALFREE_SANITIZE AND NOT CALFREE_PLUGIN_SANITIZE)))
    target_link_options(${target} PRIVATE "LINKER:-z,defs")
  endif()
  if(COMMAND calfree_warnings)
    calfree_warnings(${target})
  endif()
  # out of tree: the sanitizer of the installed calfree (calfreeConfig.cmake); in the tree the
  # top-level CMakeLists.txt already applies it to every target
  if(CALFREE_PLUGIN_SANITIZE AND COMMAND calfree_sanitizer_flags)
    calfree_sanitizer_flags("${CALFREE_PLUGIN_SANITIZE}" compile link)
    target_compile_options(${target} PRIVATE ${compile})
    target_link_options(${target} PRIVATE ${link})
  endif()
  if(NOT CALFREE_PLUGIN_OUTPUT_DIR)
    set(CALFREE_PLUGIN_OUTPUT_DIR "${CMAKE_CURRENT_BINARY_DIR}")
  endif()
  if(NOT CALFREE_PLUGIN_SUBDIR)
    set(CALFREE_PLUGIN_SUBDIR "lib/calfree/plugins")
  endif()
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME "calfree-${name}"
    PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY "${CALFREE_PLUGIN_OUTPUT_DIR}"
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    BUILD_RPATH_USE_ORIGIN ON
    INSTALL_RPATH "$ORIGIN/../..")
  if(NOT ARG_NO_INSTALL)
    install(TARGETS ${target} LIBRARY DESTINATION "${CALFREE_PLUGIN_SUBDIR}")
  endif()
endfunction()

# calfree_add_conformance_test(NAME [CONFIG file] [SET key=value...] [TEST_NAME name]
#                              [TIMEOUT s])
#
# Adds a CTest test that runs `calfree conformance` (the contract checks of the plugin's kind,
# docs/plugin-guide.md "Conformance") on the plugin file calfree_add_plugin(NAME ...) builds.
# CONFIG gives what the plugin needs besides itself (the robot a vision rides on, a port, a
# scene's rig; default: calfree's embedded sim.yaml), SET overrides its keys as `--set` does.
# The test is called TEST_NAME (default: calfree.conformance.NAME) and passes when every check
# passes. Out of tree it runs the installed calfree (CALFREE_EXECUTABLE, from calfreeConfig.cmake);
# in calfree's own tree the one it builds. Call enable_testing() (or include(CTest)) first.
function(calfree_add_conformance_test name)
  cmake_parse_arguments(ARG "" "CONFIG;TEST_NAME;TIMEOUT" "SET" ${ARGN})
  set(target calfree_plugin_${name})
  if(NOT TARGET ${target})
    message(FATAL_ERROR "calfree_add_conformance_test(${name}): no plugin ${name} "
                        "(calfree_add_plugin(${name} ...) first)")
  endif()
  if(TARGET calfree)
    set(program "$<TARGET_FILE:calfree>")
  elseif(CALFREE_EXECUTABLE)
    set(program "${CALFREE_EXECUTABLE}")
  else()
    message(FATAL_ERROR "calfree_add_conformance_test(${name}): no calfree program "
                        "(find_package(calfree) sets CALFREE_EXECUTABLE)")
  endif()
  set(args conformance "$<TARGET_FILE:${target}>")
  if(ARG_CONFIG)
    get_filename_component(config "${ARG_CONFIG}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
    list(APPEND args --config "${config}")
  endif()
  foreach(assignment IN LISTS ARG_SET)
    list(APPEND args --set "${assignment}")
  endforeach()
  if(NOT ARG_TEST_NAME)
    set(ARG_TEST_NAME calfree.conformance.${name})
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_test(NAME ${ARG_TEST_NAME} COMMAND "${program}" ${args})
  set_tests_properties(${ARG_TEST_NAME} PROPERTIES TIMEOUT ${ARG_TIMEOUT})
endfunction()
