# proto: the wire protocol, compiled for C++ at build time. Generated code is not held to
# the project's warning flags.
find_package(Protobuf 3.12 REQUIRED)
protobuf_generate_cpp(SEMAP_PROTO_SOURCES SEMAP_PROTO_HEADERS semap.proto)
add_library(semap_proto ${SEMAP_PROTO_SOURCES} ${SEMAP_PROTO_HEADERS})
target_include_directories(semap_proto SYSTEM PUBLIC "${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(semap_proto PUBLIC protobuf::libprotobuf)

# The Foxglove schemas (docs/architecture.md §9), as the maintained @foxglove/schemas package
# publishes them (a pinned devDependency of web/, so scripts/install-deps.sh brings them):
# the messages semap's Foxglove channels and map.mcap carry, with what they import.
set(SEMAP_FOXGLOVE_SCHEMAS "${PROJECT_SOURCE_DIR}/web/node_modules/@foxglove/schemas/schemas/proto"
    CACHE PATH "The .proto files of @foxglove/schemas")
if(NOT EXISTS "${SEMAP_FOXGLOVE_SCHEMAS}/foxglove/PointCloud.proto")
  message(FATAL_ERROR "No Foxglove schemas at ${SEMAP_FOXGLOVE_SCHEMAS}: run "
                      "scripts/install-deps.sh (npm ci in web/)")
endif()
set(SEMAP_FOXGLOVE_MESSAGES ArrowPrimitive Color CompressedImage CubePrimitive CylinderPrimitive
    FrameTransform FrameTransforms KeyValuePair LinePrimitive ModelPrimitive PackedElementField
    Point3 PointCloud Pose Quaternion SceneEntity SceneEntityDeletion SceneUpdate SpherePrimitive
    TextPrimitive TriangleListPrimitive Vector3)
set(foxglove_out "${CMAKE_CURRENT_BINARY_DIR}/foxglove_generated")
set(foxglove_protos "")
set(foxglove_sources "")
foreach(message IN LISTS SEMAP_FOXGLOVE_MESSAGES)
  list(APPEND foxglove_protos "${SEMAP_FOXGLOVE_SCHEMAS}/foxglove/${message}.proto")
  list(APPEND foxglove_sources "${foxglove_out}/foxglove/${message}.pb.cc")
endforeach()
string(REPLACE ".pb.cc" ".pb.h" foxglove_headers "${foxglove_sources}")
add_custom_command(
  OUTPUT ${foxglove_sources} ${foxglove_headers}
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${foxglove_out}"
  COMMAND protobuf::protoc --cpp_out "${foxglove_out}" -I "${SEMAP_FOXGLOVE_SCHEMAS}" ${foxglove_protos}
  DEPENDS ${foxglove_protos} protobuf::protoc
  COMMENT "Compiling the Foxglove schemas")
add_library(semap_foxglove_proto ${foxglove_sources} ${foxglove_headers})
target_include_directories(semap_foxglove_proto SYSTEM PUBLIC "${foxglove_out}")
target_link_libraries(semap_foxglove_proto PUBLIC protobuf::libprotobuf)
