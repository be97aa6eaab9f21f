# core: what every module may use — version, logging, transforms (SE3/Sim3), the pinhole
# camera with distortion, its calibration (presets, files) and its rectifier, image pyramids,
# class sets, queues, JSON helpers, and images and videos on disk (through the media plugin).
configure_file(version.h.in "${CMAKE_BINARY_DIR}/generated/core/version.h" @ONLY)
add_library(semap_core media.cpp log.cpp calibration.cpp json_number.cpp latency.cpp transform.cpp camera.cpp class_set.cpp parallel.cpp score_map.cpp
  paths.cpp atomic_file.cpp rectifier.cpp image_pyramid.cpp png_decoder.cpp)
target_compile_definitions(semap_core PRIVATE SEMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(semap_core PUBLIC "${PROJECT_SOURCE_DIR}/server"
                                             "${CMAKE_BINARY_DIR}/generated")
# Only the OpenCV parts core uses (matrices, remapping, undistortion); modules that decode
# images or video, or run networks, link those parts themselves.
target_link_libraries(semap_core PUBLIC Threads::Threads Eigen3::Eigen nlohmann_json::nlohmann_json
  opencv_core opencv_imgproc opencv_calib3d)
target_include_directories(semap_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
# libdeflate: the plain PNG files' inflation (png_decoder.cpp).
target_link_libraries(semap_core PRIVATE PkgConfig::LIBDEFLATE)
semap_target_defaults(semap_core)

# The media plugin (core/media.h): the only code that links OpenCV's imgcodecs and videoio,
# loaded by the first image or video a process reads or writes. It sits beside `semap` at the
# top of the build folder; media.cpp also knows where the build put it.
add_library(semap_media_plugin MODULE media_plugin.cpp)
set_target_properties(semap_media_plugin PROPERTIES OUTPUT_NAME semap_media
                      LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_include_directories(semap_media_plugin PRIVATE "${PROJECT_SOURCE_DIR}/server")
target_include_directories(semap_media_plugin SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(semap_media_plugin PRIVATE opencv_core opencv_imgcodecs opencv_videoio)
semap_target_defaults(semap_media_plugin)
target_compile_definitions(semap_core PRIVATE
  SEMAP_MEDIA_PLUGIN_PATH="$<TARGET_FILE:semap_media_plugin>")
target_link_libraries(semap_core PUBLIC ${CMAKE_DL_LIBS})
# Whatever links core runs with the plugin built.
add_dependencies(semap_core semap_media_plugin)

# semap's operator new (huge_page_new.cpp) for the executables, which link this library; code
# in the other libraries runs with whichever operator new its program has.
add_library(semap_huge_page_new OBJECT huge_page_new.cpp)
semap_target_defaults(semap_huge_page_new)
