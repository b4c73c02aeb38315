# models/: the bundled URDFs. Copied into <build>/share/calfree/models at build time (the layout
# of an install, where the bullet_pa10 plugin looks for them) and installed to
# <prefix>/share/calfree/models. gen_pa10_urdf.py regenerates the PA-10 files.
set(_models pa10_7c.urdf pa10_6c.urdf)
set(_out_dir "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_DATADIR}/calfree/models")
set(_outputs)
foreach(m IN LISTS _models)
  add_custom_command(OUTPUT "${_out_dir}/${m}"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${_out_dir}"
    COMMAND ${CMAKE_COMMAND} -E copy_if_different "${CMAKE_CURRENT_SOURCE_DIR}/${m}"
            "${_out_dir}/${m}"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${m}"
    COMMENT "Copying model ${m}")
  list(APPEND _outputs "${_out_dir}/${m}")
endforeach()
add_custom_target(calfree_models ALL DEPENDS ${_outputs})
install(FILES ${_models} DESTINATION ${CMAKE_INSTALL_DATADIR}/calfree/models)
