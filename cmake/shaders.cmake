# semap_add_shader(NAME SOURCE [DEFINES d1 d2 ...])
# Compiles a GLSL compute shader to SPIR-V with glslangValidator and writes NAME.h holding
# `const uint32_t NAME[]`, so the binary carries its kernels and needs no shader files at run
# time. One source can be compiled several times with different -D defines (for example one
# variant per element type). The headers land in ${SEMAP_SHADER_INCLUDE_DIR}/shaders/.
set(SEMAP_SHADER_INCLUDE_DIR "${CMAKE_BINARY_DIR}/generated")
set_property(GLOBAL PROPERTY SEMAP_SHADER_HEADERS "")

function(semap_add_shader name source)
  cmake_parse_arguments(ARG "" "" "DEFINES" ${ARGN})
  set(out "${SEMAP_SHADER_INCLUDE_DIR}/shaders/${name}.h")
  set(defines "")
  foreach(d IN LISTS ARG_DEFINES)
    string(APPEND defines "-D${d}|")
  endforeach()
  file(GLOB includes "${CMAKE_CURRENT_SOURCE_DIR}/*.glsl")
  add_custom_command(
    OUTPUT "${out}"
    COMMAND ${CMAKE_COMMAND} "-DGLSLANG=$<TARGET_FILE:Vulkan::glslangValidator>"
            "-DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/${source}" "-DOUTPUT=${out}" "-DNAME=${name}"
            "-DINCLUDE_DIR=${CMAKE_CURRENT_SOURCE_DIR}" "-DDEFINES=${defines}"
            -P "${PROJECT_SOURCE_DIR}/cmake/compile_shader.cmake"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${source}" ${includes}
            "${PROJECT_SOURCE_DIR}/cmake/compile_shader.cmake"
    COMMENT "SPIR-V ${name} <- ${source}"
    VERBATIM)
  set_property(GLOBAL APPEND PROPERTY SEMAP_SHADER_HEADERS "${out}")
endfunction()
