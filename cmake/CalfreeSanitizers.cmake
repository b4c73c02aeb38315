# Sanitizer flags for CALFREE_SANITIZE (docs/sanitizers.md):
#   address  AddressSanitizer + LeakSanitizer + UndefinedBehaviorSanitizer (with
#            float-cast-overflow); undefined behaviour aborts the process (-fno-sanitize-recover),
#            so it fails the test instead of printing and going on
#   thread   ThreadSanitizer
# Empty or OFF: no sanitizer. Installed with the CMake package so that calfree_add_plugin() builds
# out-of-tree plugins with the flags of the calfree they are loaded into.
function(calfree_sanitizer_flags mode out_compile out_link)
  if(NOT mode)
    set(compile "")
    set(link "")
  elseif(mode STREQUAL "address")
    # float-cast-overflow is not part of GCC's "undefined": a NaN or huge pixel turned into a
    # grid index is exactly the undefined behaviour this code can have
    set(compile -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all
                -fno-omit-frame-pointer)
    set(link -fsanitize=address,undefined,float-cast-overflow)
  elseif(mode STREQUAL "thread")
    set(compile -fsanitize=thread -fno-omit-frame-pointer)
    set(link -fsanitize=thread)
  else()
    message(FATAL_ERROR "CALFREE_SANITIZE=${mode}: expected address, thread or empty")
  endif()
  # GCC's manual: sanitizers raise the rate of false -Wmaybe-uninitialized warnings (std::regex
  # and std::function in libstdc++ 12 under -fsanitize=address), which -Werror would make fatal
  if(mode)
    list(APPEND compile $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
  endif()
  set(${out_compile} "${compile}" PARENT_SCOPE)
  set(${out_link} "${link}" PARENT_SCOPE)
endfunction()
