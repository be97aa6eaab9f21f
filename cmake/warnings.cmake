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

# SEMAP_FUZZ adds the libFuzzer harnesses (fuzz/) to the AddressSanitizer + UBSan build, so
# that one build serves both the sanitized test suite and the fuzzers (a second cold build
# cost CI some nine minutes). The libraries whose parsers the harnesses reach are compiled
# with libFuzzer's coverage instrumentation; the rest (SLAM, the ray caster, the pipeline,
# the tests) are not, so the sanitized suite runs at plain ASan speed there. Needs clang.
set(SEMAP_FUZZ_COVERED semap_core semap_gpu semap_map semap_semantics semap_stream
    semap_service semap_store semap_net semap_foxglove)
if(SEMAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SEMAP_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++), "
                        "not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(NOT SEMAP_SANITIZE STREQUAL "address,undefined")
    message(FATAL_ERROR "SEMAP_FUZZ goes with SEMAP_SANITIZE=address,undefined, "
                        "not '${SEMAP_SANITIZE}'")
  endif()
endif()

set(SEMAP_SANITIZER_FLAGS "")
if(SEMAP_SANITIZE)
  set(SEMAP_SANITIZER_FLAGS -fsanitize=${SEMAP_SANITIZE} -fno-omit-frame-pointer
      -fno-sanitize-recover=all)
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
  if(SEMAP_FUZZ AND target IN_LIST SEMAP_FUZZ_COVERED)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
  if(SEMAP_SANITIZER_FLAGS)
    target_compile_definitions(${target} PRIVATE SEMAP_SANITIZED=1)
    target_link_options(${target} PUBLIC ${SEMAP_SANITIZER_FLAGS})
  endif()
endfunction()
