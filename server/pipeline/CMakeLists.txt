# pipeline: the mapping session (docs/architecture.md §3): SLAM -> segmentation (keyframes only) ->
# the semantic thread that owns the GPU (fusion, pose updates, the CRF) -> publishers; and
# the semi-dense labelling evaluation (the paper's Table 1).
add_library(semap_pipeline mapping_options.cpp mapping_session.cpp map_evaluation.cpp map_files.cpp)
target_link_libraries(semap_pipeline PUBLIC semap_core semap_slam semap_semantics semap_map
  semap_gpu semap_eval)
semap_target_defaults(semap_pipeline)
