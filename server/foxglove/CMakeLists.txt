# foxglove: semap's map in Foxglove's terms (docs/architecture.md §9): the stream's messages
# translated into Foxglove's schemas, the foxglove.websocket.v1 protocol's messages, and
# MCAP recordings.
add_library(semap_foxglove channels.cpp translator.cpp ws_protocol.cpp mcap_writer.cpp
  mcap_recorder.cpp)
target_link_libraries(semap_foxglove PUBLIC semap_core semap_map semap_proto
  semap_foxglove_proto nlohmann_json::nlohmann_json)
semap_target_defaults(semap_foxglove)
