# semantics: class remapping, model manifests, segmenters (OpenCV DNN, precomputed score
# maps) and the segmentation thread. The simulated CNN's segmenter is synth's.
add_library(semap_semantics class_remap.cpp model_manifest.cpp segmenter.cpp dnn_segmenter.cpp
  segmentation_worker.cpp)
target_link_libraries(semap_semantics PUBLIC semap_core ${SEMAP_OPENCV_LIBS})
target_include_directories(semap_semantics SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
semap_target_defaults(semap_semantics)
