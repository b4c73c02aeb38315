# calfree_warnings(target): warnings are errors in project code.
function(calfree_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror)
endfunction()
