# bullet_pa10: the simulated PA-10 (Bullet + urdfdom). The implementation is a static library so
# tests and benchmarks link it directly; plugin.cpp registers it.
file(RELATIVE_PATH _models_rel "/${CALFREE_PLUGIN_SUBDIR}"
     "/${CMAKE_INSTALL_DATADIR}/calfree/models")
add_library(calfree_bullet_pa10_impl STATIC chain.cpp ik.cpp world.cpp bullet_pa10.cpp)
target_include_directories(calfree_bullet_pa10_impl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calfree_bullet_pa10_impl
  PUBLIC calfree::sdk Eigen3::Eigen
  PRIVATE PkgConfig::BULLET urdfdom::urdfdom_model ${CMAKE_DL_LIBS})
target_compile_definitions(calfree_bullet_pa10_impl PRIVATE
  CALFREE_MODELS_REL="${_models_rel}")
set_target_properties(calfree_bullet_pa10_impl PROPERTIES POSITION_INDEPENDENT_CODE ON)
calfree_warnings(calfree_bullet_pa10_impl)
# the bundled URDFs (robots/models) must be in the build tree's share folder before use
add_dependencies(calfree_bullet_pa10_impl calfree_models)

calfree_add_plugin(bullet_pa10 SOURCES plugin.cpp LINK calfree_bullet_pa10_impl)
