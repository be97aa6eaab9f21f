# eval: trajectory error (ATE/RPE after Umeyama alignment, TUM files), keyframe depth against
# true depth images, and labelling metrics.
add_library(semap_eval trajectory_io.cpp trajectory_error.cpp label_metrics.cpp keyframe_depth.cpp)
target_link_libraries(semap_eval PUBLIC semap_core ${SEMAP_OPENCV_LIBS})
target_include_directories(semap_eval SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
semap_target_defaults(semap_eval)
