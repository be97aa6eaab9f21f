# map: the semantic map (points anchored to keyframes, GPU-resident state), normals from
# keyframe depth, moving points, and the file formats of the map (PLY, Draco).
add_library(semap_map gpu_semantic_map.cpp map_crf_device.cpp crf_region_device.cpp fusion_runs.cpp crf_region.cpp motion_check.cpp normals.cpp ply.cpp
  crf_cloud.cpp draco_export.cpp
  draco_chunk.cpp)
target_link_libraries(semap_map PUBLIC semap_core semap_gpu ${SEMAP_OPENCV_LIBS} PRIVATE draco::draco semap_shaders)
target_include_directories(semap_map SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
semap_target_defaults(semap_map)
