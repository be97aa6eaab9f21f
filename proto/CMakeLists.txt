# proto: the wire protocol, compiled for C++ at build time. Generated code is not held to
# the project's warning flags.
find_package(Protobuf 3.12 REQUIRED)
protobuf_generate_cpp(SEMAP_PROTO_SOURCES SEMAP_PROTO_HEADERS semap.proto)
add_library(semap_proto ${SEMAP_PROTO_SOURCES} ${SEMAP_PROTO_HEADERS})
target_include_directories(semap_proto SYSTEM PUBLIC "${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(semap_proto PUBLIC protobuf::libprotobuf)
