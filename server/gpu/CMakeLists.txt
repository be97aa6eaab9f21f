# gpu: the Vulkan compute layer (docs/architecture.md §8) and its kernels. Knows nothing of SLAM.
add_library(semap_gpu
  vk_check.cpp instance.cpp device_info.cpp device_probe.cpp context.cpp buffer.cpp split_array.cpp
  pipeline.cpp pipeline_cache.cpp recorder.cpp reference.cpp
  ops/tiled.cpp ops/scan.cpp ops/reduce.cpp ops/sort.cpp ops/fusion.cpp ops/fusion_cpu.cpp ops/world_points.cpp compute_path.cpp
  crf/cell_grid.cpp crf/cell_grid_gpu.cpp crf/device_cloud.cpp crf/crf_options.cpp crf/crf_reference.cpp crf/crf_cpu.cpp crf/crf_gpu.cpp crf/crf_graph_gpu.cpp crf/dense_crf.cpp crf/device_graph.cpp)
# The references must round like the shaders, which are `precise`: no fused multiply-add (the
# CPU path's graph keeps the reference's candidates by the same float radius test).
set_source_files_properties(reference.cpp ops/fusion_cpu.cpp crf/crf_reference.cpp crf/crf_cpu.cpp crf/cell_grid.cpp PROPERTIES COMPILE_OPTIONS
                            -ffp-contract=off)
target_link_libraries(semap_gpu
  PUBLIC semap_core Vulkan::Vulkan nlohmann_json::nlohmann_json
  PRIVATE semap_shaders)
semap_target_defaults(semap_gpu)
