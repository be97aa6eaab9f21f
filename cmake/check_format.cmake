# The style test: every C++ file under server/, tests/ and fuzz/ must be clang-format clean.
# Run: cmake -DSOURCE_DIR=<repo> -P cmake/check_format.cmake   (fix with scripts/format.sh)
find_program(CLANG_FORMAT NAMES clang-format clang-format-14 REQUIRED)
file(GLOB_RECURSE files "${SOURCE_DIR}/server/*.h" "${SOURCE_DIR}/server/*.cpp"
     "${SOURCE_DIR}/tests/*.h" "${SOURCE_DIR}/tests/*.cpp"
     "${SOURCE_DIR}/fuzz/*.h" "${SOURCE_DIR}/fuzz/*.cpp")
execute_process(COMMAND "${CLANG_FORMAT}" --dry-run --Werror ${files}
                RESULT_VARIABLE result ERROR_VARIABLE errors)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "clang-format differences (run scripts/format.sh):\n${errors}")
endif()
list(LENGTH files count)
message(STATUS "clang-format: ${count} files clean")
