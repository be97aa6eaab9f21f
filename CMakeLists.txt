# semap — semi-dense 3D semantic mapping from monocular SLAM.
# Top level: options, dependencies, one library per module under server/ (a DAG, see
# docs/architecture.md §2), shaders compiled to SPIR-V and embedded, tests.
cmake_minimum_required(VERSION 3.25)
project(semap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SEMAP_BUILD_TESTS "Build the GoogleTest suites and register them with CTest" ON)
option(SEMAP_WERROR "Treat compiler warnings in project code as errors" ON)
option(SEMAP_FUZZ "Also build the libFuzzer harnesses under fuzz/ (clang, address,undefined)" OFF)
set(SEMAP_SANITIZE "" CACHE STRING
    "Sanitizers for project code: empty, 'address,undefined' or 'thread'")
set(SEMAP_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH
    "Third-party test data and models (overridden at run time by SEMAP_SHARED_DIR)")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

include(cmake/warnings.cmake)
include(cmake/shaders.cmake)

find_package(Threads REQUIRED)
find_package(Vulkan 1.3 REQUIRED COMPONENTS glslangValidator)
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs videoio video dnn calib3d features2d aruco)
# The OpenCV parts semap's modules link: all but imgcodecs and videoio, which only the media
# plugin links (server/core/media.h says why). Tests may link all of ${OpenCV_LIBS}.
set(SEMAP_OPENCV_LIBS opencv_core opencv_imgproc opencv_video opencv_dnn opencv_calib3d
    opencv_features2d opencv_aruco)
find_package(Ceres 2.0 REQUIRED)
find_package(draco 1.5 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate>=1.14)

add_subdirectory(shaders)
add_subdirectory(proto)
add_subdirectory(server/core)
add_subdirectory(server/gpu)
add_subdirectory(server/synth)
add_subdirectory(server/eval)
add_subdirectory(server/slam)
add_subdirectory(server/semantics)
add_subdirectory(server/map)
add_subdirectory(server/pipeline)
add_subdirectory(server/stream)
add_subdirectory(server/foxglove)
add_subdirectory(server/store)
add_subdirectory(server/service)
add_subdirectory(server/net)
add_subdirectory(server/app)
if(SEMAP_BUILD_TESTS OR SEMAP_FUZZ)
  enable_testing()
endif()
if(SEMAP_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(SEMAP_FUZZ)
  add_subdirectory(fuzz)
endif()
