#include "eval/trajectory_io.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"

namespace semap::eval {

std::vector<TimedPose> parseTumTrajectory(const std::string& text, const std::string& source) {
  std::vector<TimedPose> poses;
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream fields(line);
    double v[8];
    for (double& x : v) fields >> x;
    auto fail = [&](const std::string& why) {
      throw std::runtime_error(source + ":" + std::to_string(number) + ": " + why);
    };
    if (!fields) fail("expected 'timestamp tx ty tz qx qy qz qw'");
    for (double x : v)
      if (!std::isfinite(x)) fail("not a finite number");
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (q.norm() < 1e-6) fail("zero quaternion");
    if (!poses.empty() && v[0] < poses.back().t_s) fail("timestamps go backwards");
    poses.push_back({v[0], SE3(q, Eigen::Vector3d(v[1], v[2], v[3]))});
  }
  return poses;
}

std::vector<TimedPose> readTumTrajectory(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read trajectory " + file.string());
  std::stringstream text;
  text << in.rdbuf();
  return parseTumTrajectory(text.str(), file.string());
}

void writeTumTrajectory(const std::filesystem::path& file, const std::vector<TimedPose>& poses) {
  std::string out = "# timestamp tx ty tz qx qy qz qw (world_from_camera)\n";
  {
    char line[256];
    for (const TimedPose& p : poses) {
      const Eigen::Vector3d& t = p.world_from_camera.translation();
      const Eigen::Quaterniond& q = p.world_from_camera.rotation();
      std::snprintf(line, sizeof line, "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", p.t_s, t.x(),
                    t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
      out += line;
    }
  }
  writeFileAtomically(file, out);
}

}  // namespace semap::eval
