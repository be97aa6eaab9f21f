// The fixture of the server's integration tests: a synthetic room video (and its calibration)
// rendered once per build (support/sequence_cache.h), uploads, and error checks.
#pragma once

#include <gtest/gtest.h>

#include <cctype>
#include <cstdio>

#include "server_harness.h"
#include "support/sanitizers.h"
#include "support/sequence_cache.h"
#include "support/temp_dir.h"

namespace semap::test {

// Sanitizers slow the worker about that much.
inline constexpr double kSlowdown = kSanitized ? 10 : 1;

class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    synth::SequenceOptions o;
    o.frames = 120;
    o.camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
    o.render.supersampling = 1;
    const std::filesystem::path room = cachedSequence(o);
    video_ = readFile(room / "video.mp4");
    calibration_ = readFile(room / "calib.json");
  }
  static std::string encoded(const std::string& text) {
    std::string out;
    for (unsigned char c : text) {
      if (std::isalnum(c)) {
        out += static_cast<char>(c);
      } else {
        char hex[4];
        std::snprintf(hex, sizeof hex, "%%%02X", c);
        out += hex;
      }
    }
    return out;
  }
  static Reply upload(const Server& server, const std::string& body, const std::string& query = "",
                      std::map<std::string, std::string> headers = {}) {
    headers.emplace("Content-Type", "video/mp4");
    return server.request(http::verb::post, "/api/v1/sessions" + query, body, headers);
  }
  static std::string roomQuery() { return "?name=room.mp4&calibration=" + encoded(calibration_); }
  static bool finished(const nlohmann::json& s) {
    return s.value("state", "") == "done" || s.value("state", "") == "failed";
  }

  static inline std::string video_, calibration_;
};

inline void expectError(const Reply& r, int status, const std::string& what) {
  EXPECT_EQ(r.status, status) << what << ": " << r.body;
  const nlohmann::json j = r.json();
  EXPECT_TRUE(j.is_object() && j.contains("error") && j["error"].contains("code") &&
              j["error"].contains("message"))
      << what << ": " << r.body;
}

// The pid of the worker process running `session`, or -1.
inline pid_t workerOf(const std::string& session) {
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string cmdline = readFile(e.path() / "cmdline");
    if (cmdline.find(std::string("worker") + '\0' + "--job") != std::string::npos &&
        cmdline.find("/" + session + "/job.json") != std::string::npos)
      return std::stoi(e.path().filename().string());
  }
  return -1;
}

}  // namespace semap::test
