# Every compute shader, compiled to SPIR-V and embedded as a C++ header (see
# cmake/shaders.cmake). Link `semap_shaders` to include "shaders/<name>.h".
foreach(type U32 F32)
  string(TOLOWER ${type} suffix)
  semap_add_shader(scan_tiles_${suffix} scan_tiles.comp DEFINES SEMAP_TYPE_${type})
  semap_add_shader(scan_add_${suffix} scan_add.comp DEFINES SEMAP_TYPE_${type})
  semap_add_shader(reduce_tiles_${suffix} reduce_tiles.comp DEFINES SEMAP_TYPE_${type})
  semap_add_shader(scan_tiles_subgroup_${suffix} scan_tiles_subgroup.comp DEFINES SEMAP_TYPE_${type})
  semap_add_shader(reduce_subgroup_${suffix} reduce_subgroup.comp DEFINES SEMAP_TYPE_${type})
endforeach()

semap_add_shader(fuse_labels fuse_labels.comp)
semap_add_shader(fuse_labels_subgroup fuse_labels.comp DEFINES SEMAP_SUBGROUP_APPEND)
semap_add_shader(world_points world_points.comp)
semap_add_shader(crf_iterate crf_iterate.comp)
semap_add_shader(crf_graph crf_graph.comp)

get_property(headers GLOBAL PROPERTY SEMAP_SHADER_HEADERS)
add_custom_target(semap_shader_headers DEPENDS ${headers})
add_library(semap_shaders INTERFACE)
target_include_directories(semap_shaders INTERFACE "${SEMAP_SHADER_INCLUDE_DIR}")
add_dependencies(semap_shaders semap_shader_headers)
