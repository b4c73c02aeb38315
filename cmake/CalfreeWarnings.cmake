# calfree_warnings(target): -Wall -Wextra for calfree's code, and -Werror where the project
# checks itself (CALFREE_WERROR: scripts/test.sh, CI, the sanitizer presets). Installed with the
# CMake package: a plugin author's calfree_add_plugin() gets the warnings, and errors only if
# the author sets CALFREE_WERROR too.
function(calfree_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  if(CALFREE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
