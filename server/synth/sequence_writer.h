// Writes a synthetic sequence in the TUM RGB-D layout, so that TUM tools and semap's own
// inputs read it:
//   rgb/NNNNNN.png, depth/NNNNNN.png (16-bit, 5000 per metre, 0 = none), labels/NNNNNN.png
//   (class index), with traffic motion/NNNNNN.png (255 where a moving object is seen), rgb.txt,
//   depth.txt, groundtruth.txt (t tx ty tz qx qy qz qw, world_from_camera), calib.json,
//   classes.json, sequence.json (how it was made), and a video: video.mp4 (H.264) when OpenCV's
//   FFmpeg can encode it, else video.avi (MJPG).
// Optionally the simulated CNN's scores for every K-th frame: scores/NNNNNN.npy.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "core/camera.h"
#include "synth/renderer.h"
#include "synth/simulated_cnn.h"

namespace semap::synth {

struct SequenceOptions {
  std::string scene = "indoor";         // indoor | outdoor
  std::string trajectory = "handheld";  // see trajectoryNames()
  bool traffic = false;                 // moving cars and people (outdoor only)
  int frames = 300;
  uint32_t seed = 1;
  PinholeCamera camera;          // 640 x 480, fx = fy = 525 by default
  bool exposure_change = false;  // vary the exposure smoothly between frames (+-20 %)
  bool write_video = true;
  int scores_every = 0;     // write simulated CNN scores every K frames (0 = never)
  SimulatedCnnOptions cnn;  // for scores/ and cnn.json
  RenderOptions render;

  template <class Self, class Visit>  // for JSON (core/json_fields.h)
  static void fields(Self& self, Visit&& visit) {
    visit("scene", self.scene);
    visit("trajectory", self.trajectory);
    visit("traffic", self.traffic);
    visit("frames", self.frames);
    visit("seed", self.seed);
    visit("camera", self.camera);
    visit("exposure_change", self.exposure_change);
    visit("write_video", self.write_video);
    visit("scores_every", self.scores_every);
    visit("cnn", self.cnn);
    visit("render", self.render);
  }
  void validate() const;  // throws std::invalid_argument naming the field
  nlohmann::json toJson() const;
  // Options saved by toJson (or any part of them: missing keys keep their defaults), checked;
  // throws std::invalid_argument naming the key.
  static SequenceOptions fromJson(const nlohmann::json& json);
  // The same from a file: the options themselves, or a sequence.json holding them under
  // "options" (to render that sequence again); throws std::runtime_error naming the file.
  static SequenceOptions fromFile(const std::filesystem::path& file);
};

struct SequenceSummary {
  int frames = 0;
  std::string video_file;   // "video.mp4", "video.avi" or "" (none written)
  std::string video_codec;  // "H.264", "MJPG" or ""
  double trajectory_length_m = 0;
  double seconds = 0;  // wall time spent
};

// Renders and writes the sequence into `directory` (created; must be empty or absent).
// `progress(done, total)` is called after each frame when given.
SequenceSummary writeSequence(const SequenceOptions& options,
                              const std::filesystem::path& directory,
                              const std::function<void(int, int)>& progress = {});

}  // namespace semap::synth
