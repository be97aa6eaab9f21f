# core: what every module may use — version, logging. (Sim3/SE3, cameras, pyramids and
# queues join it with the SLAM work.)
configure_file(version.h.in "${CMAKE_BINARY_DIR}/generated/core/version.h" @ONLY)
add_library(semap_core log.cpp)
target_include_directories(semap_core PUBLIC "${PROJECT_SOURCE_DIR}/server"
                                             "${CMAKE_BINARY_DIR}/generated")
target_link_libraries(semap_core PUBLIC Threads::Threads)
semap_target_defaults(semap_core)
