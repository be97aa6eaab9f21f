# app: the `semap` executable. Each subcommand lives in its own cmd_*.cpp.
add_executable(semap main.cpp cmd_calibrate.cpp cmd_serve.cpp cmd_devices.cpp cmd_bench.cpp cmd_synth.cpp cmd_eval.cpp cmd_segment.cpp cmd_crf.cpp cmd_map.cpp map_outputs.cpp cmd_worker.cpp cmd_live.cpp live_client.cpp cmd_bench_map.cpp cmd_bench_serve.cpp cmd_bench_live.cpp cmd_slam.cpp slam_outputs.cpp cmd_bench_slam.cpp cmd_bench_ply.cpp session_segmenter.cpp serve_options.cpp)
target_link_libraries(semap PRIVATE semap_core semap_gpu semap_synth semap_eval semap_semantics semap_map semap_net semap_slam semap_pipeline semap_stream semap_service semap_foxglove semap_huge_page_new CLI11::CLI11)
target_compile_definitions(semap PRIVATE
  SEMAP_SOURCE_WEB_DIST="${PROJECT_SOURCE_DIR}/web/dist")
semap_target_defaults(semap)
# Every subcommand compiles CLI11 and nlohmann/json, header-only libraries: as unity files
# they are compiled a few times instead of once per subcommand.
set_target_properties(semap PROPERTIES UNITY_BUILD ON)
# The binary at the top of the build folder, where the README and scripts expect it.
set_target_properties(semap PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
