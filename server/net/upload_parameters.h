// An upload's parameters, from the query string or X-Semap-* headers, checked for form
// (docs/api.md): name, calibration, classes, model, crf, crf_every, max_frames.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <utility>

#include "service/upload_request.h"

namespace semap::net {

// Which parameters an upload takes (their X-Semap-* headers replace '_' with '-').
inline constexpr const char* kUploadParameters[] = {"name", "calibration", "classes",   "model",
                                                    "crf",  "crf_every",   "max_frames"};

// A parameter the request got wrong: the API's error code and a message that names it.
struct BadUploadParameter : std::invalid_argument {
  explicit BadUploadParameter(const std::string& message, std::string error_code = "bad_parameter")
      : std::invalid_argument(message), code(std::move(error_code)) {}
  std::string code;
};

// Throws BadUploadParameter for an unknown parameter or a value of the wrong form.
service::UploadRequest parseUploadParameters(const std::map<std::string, std::string>& parameters);

}  // namespace semap::net
