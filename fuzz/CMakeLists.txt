# libFuzzer harnesses, one per parser of outside input, built in the AddressSanitizer build
# (-DSEMAP_FUZZ=ON, set by `scripts/build.sh --sanitize address,undefined`). Each is a CTest
# test (label "fuzz") that replays its committed inputs, then fuzzes for SEMAP_FUZZ_SECONDS
# (the cache variable, or the environment variable of that name at test time); see
# fuzz/README.md.
set(SEMAP_FUZZ_SECONDS 20 CACHE STRING "Seconds each harness fuzzes in the test run")

function(semap_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name}_fuzzer ${name}_fuzzer.cpp)
  target_include_directories(${name}_fuzzer PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(${name}_fuzzer PRIVATE ${ARG_LIBS})
  semap_target_defaults(${name}_fuzzer)
  target_compile_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
  add_test(NAME fuzz.${name}
           COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/run.sh" "$<TARGET_FILE:${name}_fuzzer>" ${name}
                   ${SEMAP_FUZZ_SECONDS})
  # The fuzzing time plus replaying the inputs and starting up.
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 900)
endfunction()

semap_add_fuzzer(ply LIBS semap_map)
semap_add_fuzzer(crf_options LIBS semap_gpu)
semap_add_fuzzer(calibration LIBS semap_core)
semap_add_fuzzer(png LIBS semap_core opencv_imgcodecs PkgConfig::LIBDEFLATE)
semap_add_fuzzer(manifest LIBS semap_semantics)
semap_add_fuzzer(class_set LIBS semap_core)
semap_add_fuzzer(client_message LIBS semap_net)
semap_add_fuzzer(foxglove_client LIBS semap_foxglove)
semap_add_fuzzer(router LIBS semap_net semap_service semap_store Boost::headers)
semap_add_fuzzer(url LIBS semap_net)
semap_add_fuzzer(stream_snapshot LIBS semap_service)
