# net: HTTP (and, with the server work, WebSocket) on Boost.Beast, routing, static files.
add_library(semap_net http_types.cpp beast_request.cpp url.cpp client_limits.cpp forwarded.cpp router.cpp api_routes.cpp upload_parameters.cpp websocket_session.cpp foxglove_session.cpp live_session.cpp http_server.cpp)
target_link_libraries(semap_net PUBLIC semap_core semap_service semap_foxglove nlohmann_json::nlohmann_json Boost::headers)
semap_target_defaults(semap_net)
