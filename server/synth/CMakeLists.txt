# synth: synthetic scenes with ground truth, a CPU ray caster, trajectories, a simulated
# CNN (and its segmenter), and the TUM-layout sequence writer.
add_library(semap_synth texture.cpp scene.cpp scenes.cpp renderer.cpp trajectory.cpp
  simulated_cnn.cpp simulated_segmenter.cpp sequence_writer.cpp noisy_cloud.cpp)
target_link_libraries(semap_synth PUBLIC semap_core semap_semantics ${SEMAP_OPENCV_LIBS})
target_include_directories(semap_synth SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
semap_target_defaults(semap_synth)
# The ray caster's inner loop (scene intersection, textures) is left uninstrumented in the
# sanitizer builds: instrumented, it rendered 11 times slower than the release build and the
# sanitized SLAM tests spent most of their time rendering (the depth filter's convergence
# test 35 s, 5.9 s without), while it reads no outside input (scenes are built in code).
# Everything around it (sequence writing, trajectories, the simulated CNN) stays instrumented.
if(SEMAP_SANITIZE)
  set_source_files_properties(renderer.cpp scene.cpp texture.cpp
    PROPERTIES COMPILE_OPTIONS -fno-sanitize=all)
endif()
