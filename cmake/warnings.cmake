# Warning and sanitizer flags, applied per target with semap_target_defaults() so that
# third-party code (generated protobuf, system headers) is not held to -Werror.
set(SEMAP_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
    -Wold-style-cast -Wcast-align -Woverloaded-virtual
    # Vulkan's `VkFooCreateInfo info{VK_STRUCTURE_TYPE_FOO_CREATE_INFO};` value-initialises
    # every other member by design; -Wextra would flag each such line.
    -Wno-missing-field-initializers)
if(SEMAP_WERROR)
  list(APPEND SEMAP_WARNING_FLAGS -Werror)
endif()

# The fuzzing build (fuzz/) instruments all project code for libFuzzer's coverage and runs
# it under AddressSanitizer + UndefinedBehaviorSanitizer, so a harness finds memory errors
# as well as exceptions and broken invariants. Needs clang.
if(SEMAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SEMAP_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++), "
                        "not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(NOT SEMAP_SANITIZE)
    set(SEMAP_SANITIZE "address,undefined")
  endif()
endif()

set(SEMAP_SANITIZER_FLAGS "")
if(SEMAP_SANITIZE)
  set(SEMAP_SANITIZER_FLAGS -fsanitize=${SEMAP_SANITIZE} -fno-omit-frame-pointer
      -fno-sanitize-recover=all)
  if(SEMAP_FUZZ)
    list(APPEND SEMAP_SANITIZER_FLAGS -fsanitize=fuzzer-no-link)
  endif()
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC's instrumentation makes -Wmaybe-uninitialized fire falsely inside Boost.Beast's
    # parser (boost::optional); the normal build keeps the warning.
    list(APPEND SEMAP_WARNING_FLAGS -Wno-maybe-uninitialized)
  endif()
endif()

# SEMAP_SANITIZED tells code that it runs under a sanitizer (GCC and clang do not agree on
# the predefined macros for it).
function(semap_target_defaults target)
  target_compile_options(${target} PRIVATE ${SEMAP_WARNING_FLAGS} ${SEMAP_SANITIZER_FLAGS})
  if(SEMAP_SANITIZER_FLAGS)
    target_compile_definitions(${target} PRIVATE SEMAP_SANITIZED=1)
    target_link_options(${target} PUBLIC ${SEMAP_SANITIZER_FLAGS})
  endif()
endfunction()
