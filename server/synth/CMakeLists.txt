# synth: synthetic scenes with ground truth, a CPU ray caster, trajectories, a simulated
# CNN, and the TUM-layout sequence writer. Depends on core only.
add_library(semap_synth texture.cpp scene.cpp scenes.cpp renderer.cpp trajectory.cpp
  simulated_cnn.cpp sequence_writer.cpp noisy_cloud.cpp)
target_link_libraries(semap_synth PUBLIC semap_core ${OpenCV_LIBS})
target_include_directories(semap_synth SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
semap_target_defaults(semap_synth)
