# core: what every module may use — version, logging, transforms (SE3/Sim3), the pinhole
# camera with distortion, its calibration (presets, files) and its rectifier, image pyramids,
# class sets, queues, JSON helpers.
configure_file(version.h.in "${CMAKE_BINARY_DIR}/generated/core/version.h" @ONLY)
add_library(semap_core log.cpp calibration.cpp json_number.cpp latency.cpp transform.cpp camera.cpp class_set.cpp parallel.cpp score_map.cpp
  paths.cpp atomic_file.cpp rectifier.cpp image_pyramid.cpp)
target_compile_definitions(semap_core PRIVATE SEMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(semap_core PUBLIC "${PROJECT_SOURCE_DIR}/server"
                                             "${CMAKE_BINARY_DIR}/generated")
# Only the OpenCV parts core uses (matrices, remapping, undistortion); modules that decode
# images or video, or run networks, link those parts themselves.
target_link_libraries(semap_core PUBLIC Threads::Threads Eigen3::Eigen nlohmann_json::nlohmann_json
  opencv_core opencv_imgproc opencv_calib3d)
target_include_directories(semap_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
semap_target_defaults(semap_core)
