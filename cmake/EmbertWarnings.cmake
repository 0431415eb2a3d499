# Project-wide compile flags. Targets opt in with embert_target_defaults(target).
add_library(embert_compile_flags INTERFACE)
target_compile_options(embert_compile_flags INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic>)
if(EMBERT_WERROR)
  target_compile_options(embert_compile_flags INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-Werror>)
endif()
if(EMBERT_NATIVE)
  target_compile_options(embert_compile_flags INTERFACE -march=native)
endif()
if(EMBERT_SANITIZE)
  target_compile_options(embert_compile_flags INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(embert_compile_flags INTERFACE -fsanitize=address,undefined)
endif()

function(embert_target_defaults target)
  target_link_libraries(${target} PRIVATE embert_compile_flags)
endfunction()

# embert_version: the generated embert/version.h with the project version.
configure_file(${CMAKE_CURRENT_LIST_DIR}/version.h.in
               ${CMAKE_BINARY_DIR}/generated/embert/version.h @ONLY)
add_library(embert_version INTERFACE)
target_include_directories(embert_version INTERFACE ${CMAKE_BINARY_DIR}/generated)
