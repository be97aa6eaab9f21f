# stream: the live map stream (docs/architecture.md §9): jobs as workers read them, the framed protobuf
# link between a worker and the server, and the publisher that turns a mapping session's
# events into stream messages (Draco chunks, label and pose updates, previews, status), and a
# live camera's frames as a worker receives them.
add_library(semap_stream job.cpp frame_channel.cpp stream_publisher.cpp live_source.cpp)
target_link_libraries(semap_stream PUBLIC semap_pipeline semap_map semap_proto
  nlohmann_json::nlohmann_json)
semap_target_defaults(semap_stream)
