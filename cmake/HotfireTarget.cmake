# Target-scoped settings shared by every Hotfire target. Nothing here touches global flags.
#
# Results must not depend on the machine, so no -ffast-math and no -march=native: the engine's
# outputs are compared bit for bit between the offline tool, the service and other machines.

function(hotfire_configure_target target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror)
  if(HOTFIRE_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined
                                             -fno-omit-frame-pointer)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
endfunction()
