# Tests: GoogleTest suites (unit/), tests that drive the real executable and a real server
# (integration/), and the style check. Every test is registered with CTest.
#
# The sanitizer builds leave out what runs little of semap's own code: the style check, the
# viewer's JavaScript tests and its browser test (the server's side of the stream runs under
# the sanitizers in the server suites), and the CNNs' accuracy on CamVid (OpenCV's DNN code
# does the work; semap's segmenter is checked by the other segmentation tests).
#
# The ThreadSanitizer build (SEMAP_SANITIZE=thread) holds only the suites marked THREADED,
# the code that runs on several threads: the pipeline's stages, the stream relay, send queues
# and frame channel, the HTTP server, and of the real server the cases in TSAN_FILTER (the
# WebSocket fan-out, worker kills and resume). scripts/test.sh runs them with TSAN_OPTIONS
# that stop a process at its first report and apply tests/tsan.supp.
find_package(GTest REQUIRED)
include(GoogleTest)

set(SEMAP_TSAN_ONLY OFF)
if(SEMAP_SANITIZE STREQUAL "thread")
  set(SEMAP_TSAN_ONLY ON)
endif()

function(semap_add_gtest name)
  cmake_parse_arguments(ARG "THREADED;SERIAL" "TSAN_FILTER;SANITIZED_FILTER" "SOURCES;LIBS" ${ARGN})
  if(SEMAP_TSAN_ONLY AND NOT ARG_THREADED)
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  # Tests may read and write images with OpenCV directly (semap itself goes through core/media.h).
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} ${OpenCV_LIBS} GTest::gtest GTest::gtest_main
                                        semap_huge_page_new)
  semap_target_defaults(${name})
  # A suite's files share GoogleTest, Eigen and OpenCV headers: as unity files those are
  # compiled once per suite instead of once per file.
  set_target_properties(${name} PROPERTIES UNITY_BUILD ON)
  target_compile_definitions(${name} PRIVATE SEMAP_TEST_CACHE_DIR="${CMAKE_BINARY_DIR}/test-cache")
  set(filter "*")
  if(SEMAP_SANITIZE AND ARG_SANITIZED_FILTER)
    set(filter "${ARG_SANITIZED_FILTER}")
  endif()
  if(SEMAP_TSAN_ONLY AND ARG_TSAN_FILTER)
    set(filter "${ARG_TSAN_FILTER}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${filter}"
    PROPERTIES ENVIRONMENT "SEMAP_SHARED_DIR=${SEMAP_SHARED_DIR}" RUN_SERIAL ${ARG_SERIAL})
endfunction()

semap_add_gtest(gpu_tests
  SOURCES unit/gpu/context_test.cpp unit/gpu/buffer_test.cpp unit/gpu/split_array_test.cpp
          unit/gpu/scan_test.cpp unit/gpu/reduce_test.cpp unit/gpu/validation_test.cpp
          unit/gpu/fusion_test.cpp unit/gpu/crf_reference_test.cpp unit/gpu/crf_cpu_test.cpp unit/gpu/crf_cell_grid_test.cpp
          unit/gpu/sort_test.cpp unit/gpu/crf_cell_grid_gpu_test.cpp unit/gpu/device_probe_test.cpp
  LIBS semap_gpu semap_shaders semap_synth)
semap_add_gtest(net_tests THREADED
  SOURCES unit/net/url_test.cpp unit/net/router_test.cpp unit/net/http_server_test.cpp
          unit/net/client_limits_test.cpp unit/net/forwarded_test.cpp unit/net/upload_parameters_test.cpp
  LIBS semap_net Boost::headers)

semap_add_gtest(core_tests
  SOURCES unit/core/transform_test.cpp unit/core/class_set_test.cpp unit/core/score_map_test.cpp
          unit/core/json_number_test.cpp unit/core/latency_test.cpp unit/core/atomic_file_test.cpp
          unit/core/huge_page_new_test.cpp
          unit/core/camera_test.cpp unit/core/bounded_queue_test.cpp unit/core/media_test.cpp
          unit/core/parallel_test.cpp unit/core/image_pyramid_test.cpp
          unit/core/png_decoder_test.cpp
  LIBS semap_core opencv_imgcodecs PkgConfig::LIBDEFLATE)
semap_add_gtest(synth_tests
  SOURCES unit/synth/renderer_test.cpp unit/synth/trajectory_test.cpp
          unit/synth/simulated_cnn_test.cpp unit/synth/sequence_writer_test.cpp
          unit/synth/simulated_segmenter_test.cpp
  LIBS semap_synth semap_eval)
semap_add_gtest(eval_tests
  SOURCES unit/eval/trajectory_error_test.cpp unit/eval/label_metrics_test.cpp
          unit/eval/keyframe_depth_test.cpp
  LIBS semap_eval)
semap_add_gtest(semantics_tests SANITIZED_FILTER "-EnetOnCamvid.*"
  SOURCES unit/semantics/manifest_test.cpp unit/semantics/segmenter_test.cpp
  LIBS semap_semantics semap_eval)
semap_add_gtest(map_tests SOURCES unit/map/gpu_semantic_map_test.cpp unit/map/ply_test.cpp
          unit/map/draco_export_test.cpp unit/map/draco_chunk_test.cpp unit/map/crf_cloud_test.cpp
          unit/map/crf_region_test.cpp unit/map/crf_region_device_test.cpp unit/map/fusion_runs_test.cpp
          unit/map/motion_check_test.cpp
  LIBS semap_map semap_synth draco::draco)
# The board calibration's and the self-calibration's accuracy take minutes under the sanitizers
# (hundreds of rendered frames, a search of some twenty bundles): release only (cli.semap
# calibrates under them too, and the self-calibration's fallbacks run there).
semap_add_gtest(slam_tests SANITIZED_FILTER "-BoardCalibration.Recovers*:SelfCalibration.Finds*:SelfCalibration.Recovers*"
  SOURCES unit/slam/tracker_test.cpp unit/slam/depth_filter_test.cpp unit/slam/slam_system_test.cpp
          unit/slam/inputs_test.cpp unit/slam/pose_graph_test.cpp unit/slam/initialiser_test.cpp
          unit/slam/real_data_test.cpp unit/slam/sim3_tracker_test.cpp unit/slam/map_optimiser_test.cpp
          unit/slam/feature_alignment_test.cpp unit/slam/window_bundle_test.cpp
          unit/slam/board_calibration_test.cpp unit/slam/self_calibration_test.cpp
          unit/slam/slam_options_test.cpp
  LIBS semap_slam semap_synth semap_eval)
semap_add_gtest(proto_tests SOURCES unit/proto/protocol_test.cpp LIBS semap_proto)
semap_add_gtest(foxglove_tests
  SOURCES unit/foxglove/translator_test.cpp unit/foxglove/mcap_writer_test.cpp
          unit/foxglove/ws_protocol_test.cpp
  LIBS semap_foxglove)
semap_add_gtest(service_tests THREADED
  SOURCES unit/stream/frame_channel_test.cpp unit/stream/stream_publisher_test.cpp
          unit/stream/live_source_test.cpp
          unit/service/send_queue_test.cpp unit/service/map_relay_test.cpp
          unit/store/catalog_test.cpp
  LIBS semap_stream semap_service semap_store semap_synth)
# The street with traffic checks figures, not plumbing the other cases do not: release only.
semap_add_gtest(pipeline_tests THREADED
  SANITIZED_FILTER "-MappingSessionTest.FusionAndTheCrfImproveTheLabelsOnAStreetWithTraffic"
  SOURCES unit/pipeline/mapping_session_test.cpp unit/pipeline/mapping_options_test.cpp
          unit/pipeline/map_evaluation_test.cpp
  LIBS semap_pipeline semap_synth)

# `semap serve` on loopback with real HTTP and WebSocket clients (tests/integration/).
# Serial: the cases time request rates and connection limits, and each runs whole mapping
# sessions in worker processes (both cores).
semap_add_gtest(server_integration_tests THREADED SERIAL
  TSAN_FILTER "ServerTest.UploadRunsToDoneAndTheStreamBuildsTheSameMap:ServerTest.ConnectionAndSubscriberLimitsAnswer503:ServerTest.AWorkerKilledAnywhereLeavesNoSnapshotAndResumesToTheSameMap:ServerTest.AKilledWorkerFailsOnlyItsOwnSession"
  SOURCES integration/server_test.cpp integration/server_limits_test.cpp
  integration/server_faults_test.cpp
  LIBS semap_map semap_synth semap_proto Boost::headers)
target_include_directories(server_integration_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/integration")
target_compile_definitions(server_integration_tests PRIVATE SEMAP_BINARY="$<TARGET_FILE:semap>")
add_dependencies(server_integration_tests semap)

if(SEMAP_TSAN_ONLY)
  return()
endif()

# The module graph of docs/architecture.md §2 against every include and CMake link.
add_test(NAME style.module_graph
  COMMAND python3 "${CMAKE_CURRENT_SOURCE_DIR}/integration/module_graph_test.py" "${PROJECT_SOURCE_DIR}")

# Every member of an options struct is in its JSON field list (report.json, --options).
add_test(NAME style.options_fields
  COMMAND python3 "${CMAKE_CURRENT_SOURCE_DIR}/integration/options_fields_test.py" "${PROJECT_SOURCE_DIR}")

# No function over 100 lines in server/ without a comment saying why.
add_test(NAME style.function_length
  COMMAND python3 "${CMAKE_CURRENT_SOURCE_DIR}/integration/function_length_test.py" "${PROJECT_SOURCE_DIR}")

# The real executable: command line, exit codes, `devices`, `bench`, and `serve` on loopback.
add_test(NAME cli.semap
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_test.sh" "$<TARGET_FILE:semap>")
add_test(NAME serve.healthz_and_static
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/integration/serve_test.sh" "$<TARGET_FILE:semap>"
          "${PROJECT_SOURCE_DIR}/web/dist")
set_tests_properties(cli.semap serve.healthz_and_static PROPERTIES
  ENVIRONMENT "SEMAP_SHARED_DIR=${SEMAP_SHARED_DIR}")
set_tests_properties(serve.healthz_and_static PROPERTIES TIMEOUT 300)
# The command-line test runs SLAM, whole mapping sessions and the benchmarks: 64-98 s on the
# release build, 218-313 s under AddressSanitizer here (a slower machine needs more).
set_tests_properties(cli.semap PROPERTIES TIMEOUT 600)

# Foxglove's own client (@foxglove/ws-protocol) on a session's /foxglove endpoint while it maps,
# and map.mcap read with @mcap/core: the map they carry is map.ply's. In the sanitizer builds
# too (the server's side of the protocol runs only here), without `semap map`'s own recording.
set(foxglove_mode "")
if(SEMAP_SANITIZE)
  set(foxglove_mode "--live-only")
endif()
add_test(NAME serve.foxglove
  COMMAND node "${PROJECT_SOURCE_DIR}/web/test/foxglove/foxglove_test.mjs" "$<TARGET_FILE:semap>"
          ${foxglove_mode})
set_tests_properties(serve.foxglove PROPERTIES TIMEOUT 600)

# `semap live` streaming a synthetic drive into a real server: the session's snapshots and
# recording, latencies, ATE within 1.5x of the file's; a client killed mid-stream, refused
# starts, a resume from the recording. Sanitizer builds leave out what depends on speed.
set(live_mode "")
if(SEMAP_SANITIZE)
  set(live_mode "--no-accuracy")
endif()
add_test(NAME serve.live_cli
  COMMAND /usr/bin/python3 "${CMAKE_CURRENT_SOURCE_DIR}/integration/live_test.py"
          "$<TARGET_FILE:semap>" ${live_mode})
# Serial: it streams at the clip's own rate and measures latencies on both cores.
set_tests_properties(serve.live_cli PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)

if(SEMAP_SANITIZE)
  return()  # see the top of this file
endif()

# The shipped default model's accuracy on the CamVid test split (`semap segment` + `semap eval
# labels`), the figures models/semap-deeplab-camvid/README.md publishes.
add_test(NAME model.default_on_camvid
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/integration/model_test.sh" "$<TARGET_FILE:semap>")
set_tests_properties(model.default_on_camvid PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
  ENVIRONMENT "SEMAP_SHARED_DIR=${SEMAP_SHARED_DIR}")

# The CRF against the reference dense CRF (the densecrf anchor) on its 100 k-point room cloud:
# semap's default at least as accurate as densecrf's default.
add_test(NAME crf.against_densecrf
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/integration/crf_anchor_test.sh" "$<TARGET_FILE:semap>")
set_tests_properties(crf.against_densecrf PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
  ENVIRONMENT "SEMAP_SHARED_DIR=${SEMAP_SHARED_DIR}")

# The real-street benchmark: `semap map` on CamVid's seq15hz, `semap eval map` on every labelled
# frame checked against an independent projection (project_map.py), and a regression floor.
add_test(NAME map.real_street
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/integration/street_map_test.sh" "$<TARGET_FILE:semap>")
set_tests_properties(map.real_street PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
  ENVIRONMENT "SEMAP_SHARED_DIR=${SEMAP_SHARED_DIR}")

# `semap serve --trusted-proxy` behind a real nginx on loopback: upload, stream, snapshot, and
# per-client limits that tell the proxy's clients apart.
add_test(NAME serve.behind_nginx
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/integration/proxy_test.sh" "$<TARGET_FILE:semap>")
set_tests_properties(serve.behind_nginx PROPERTIES TIMEOUT 300)

# The viewer in headless Chromium (Playwright) against a real server: upload through the page,
# point counts, colour modes, class toggles, reconnection.
add_test(NAME web.viewer_in_chromium
  COMMAND node "${PROJECT_SOURCE_DIR}/web/test/browser/viewer_test.mjs" "$<TARGET_FILE:semap>"
          "${PROJECT_SOURCE_DIR}/web/dist" "${CMAKE_BINARY_DIR}/test-artifacts")
# Serial: it measures frame times to size the point budget it then checks.
set_tests_properties(web.viewer_in_chromium PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE
  ENVIRONMENT "SEMAP_SHARED_DIR=${SEMAP_SHARED_DIR}")

# The viewer's live camera in headless Chromium with a fake camera playing a synthetic drive: the
# map grows while frames come, Stop finishes the session, its ATE within 1.5x of the file's.
add_test(NAME web.live_camera_in_chromium
  COMMAND node "${PROJECT_SOURCE_DIR}/web/test/browser/live_camera_test.mjs" "$<TARGET_FILE:semap>"
          "${PROJECT_SOURCE_DIR}/web/dist")
# Serial: the page sends at the rate the server keeps up with on both cores.
set_tests_properties(web.live_camera_in_chromium PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# The viewer's unit tests (Vitest), run where scripts/install-deps.sh put node_modules.
add_test(NAME web.unit COMMAND npm test --silent
  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}/web")

# House style: clang-format over every C++ file in the tree.
add_test(NAME style.clang_format
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -P "${PROJECT_SOURCE_DIR}/cmake/check_format.cmake")
