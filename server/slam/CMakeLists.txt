# slam: monocular semi-dense SLAM on the CPU (docs/architecture.md §4): epipolar stereo and the depth
# filter, SE3 and Sim3 direct alignment, the two-view initialiser, the keyframe graph with a
# Ceres Sim3 pose graph, the threaded system, and the inputs (video, image folders, TUM).
# Never includes Vulkan or Beast.
add_library(semap_slam epipolar_search.cpp depth_map.cpp final_depth.cpp tracking_reference.cpp se3_tracker.cpp
  sim3_tracker.cpp pose_graph.cpp map_optimiser.cpp two_view_initialiser.cpp slam_options.cpp
  slam_system.cpp tracking_stage.cpp depth_mapping_stage.cpp keyframe_graph_stage.cpp
  frame_source.cpp slam_runner.cpp track_bundle_adjustment.cpp optical_flow.cpp view_tracks.cpp
  view_reconstruction.cpp lens_bundle.cpp self_calibration.cpp two_view_geometry.cpp
  feature_alignment.cpp window_bundle_adjustment.cpp board_calibration.cpp)
target_link_libraries(semap_slam PUBLIC semap_core Ceres::ceres ${SEMAP_OPENCV_LIBS})
semap_target_defaults(semap_slam)
