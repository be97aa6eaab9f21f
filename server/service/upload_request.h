// What an upload asks for, its form already checked where the request was read
// (net/upload_parameters.h): names are plain, numbers are numbers, a preset is a preset. The
// service checks what needs the server: the model is there, the video opens, the calibration
// fits the video.
#pragma once

#include <string>

namespace semap::service {

struct UploadRequest {
  std::string name;         // empty: "upload <id>"
  std::string calibration;  // a calib.json object's text, a preset name, or empty
  std::string classes;      // a built-in class set; empty: the model's
  std::string model;        // a model's name; empty: the default model
  std::string crf;          // final | periodic | off; empty: the job's default
  int crf_every = 0;        // 0: the job's default
  int max_frames = 0;       // 0: every frame
};

}  // namespace semap::service
