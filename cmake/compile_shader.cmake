# Runs glslangValidator for one shader variant; prints its output only when it fails, so a
# good build stays quiet. Called by semap_add_shader() in shaders.cmake.
# DEFINES arrives as "-DA=1|-DB=2|" (a '|' list survives the custom command's quoting).
string(REPLACE "|" ";" DEFINES "${DEFINES}")
execute_process(
  COMMAND "${GLSLANG}" -V --target-env vulkan1.1 -S comp ${DEFINES} "-I${INCLUDE_DIR}"
          --vn "${NAME}" -o "${OUTPUT}" "${SOURCE}"
  RESULT_VARIABLE result
  OUTPUT_VARIABLE output
  ERROR_VARIABLE output)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "glslangValidator failed for ${SOURCE} (${NAME}):\n${output}")
endif()
