# semantics: class remapping, model manifests, segmenters (OpenCV DNN, precomputed score
# maps, the simulated CNN) and the segmentation thread.
add_library(semap_semantics class_remap.cpp model_manifest.cpp segmenter.cpp dnn_segmenter.cpp
  simulated_segmenter.cpp segmentation_worker.cpp)
target_link_libraries(semap_semantics PUBLIC semap_core semap_synth ${OpenCV_LIBS})
target_include_directories(semap_semantics SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
semap_target_defaults(semap_semantics)
