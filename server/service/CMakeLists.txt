# service: the server's sessions (docs/architecture.md §3, §10, §11): catalog-backed queue, one worker
# process per running session, and the relay that keeps each session's live map for its
# subscribers.
add_library(semap_service send_queue.cpp map_relay.cpp worker_process.cpp worker_input.cpp
  session_manager.cpp)
target_link_libraries(semap_service PUBLIC semap_stream semap_store semap_proto semap_core
  PRIVATE semap_semantics)
semap_target_defaults(semap_service)
