// Synthetic sequences rendered once per test binary and build, then shared by its test
// processes: CTest runs every test case in a process of its own, so a suite fixture that
// renders its sequence would render it once per case — and a sanitizer build renders some
// thirty times slower (17 server cases spent 17 s each re-rendering the same clip).
//
// The cache lives in the build directory (SEMAP_TEST_CACHE_DIR), keyed by the options and the
// test binary's size and time stamp, so a rebuilt renderer renders anew. A sequence is
// rendered into a directory of its own and renamed into place, so that processes running at
// once never see half a sequence. Callers must not change what is in it.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <functional>
#include <sstream>
#include <string>
#include <system_error>

#include "synth/sequence_writer.h"

namespace semap::test {

inline std::filesystem::path cachedSequence(const synth::SequenceOptions& o) {
  namespace fs = std::filesystem;
  const fs::path binary = fs::read_symlink("/proc/self/exe");
  std::ostringstream key;
  key << binary.filename().string() << ' ' << fs::file_size(binary) << ' '
      << fs::last_write_time(binary).time_since_epoch().count() << ' ' << o.scene << ' '
      << o.trajectory << ' ' << o.traffic << ' ' << o.frames << ' ' << o.seed << ' '
      << o.camera.width << 'x' << o.camera.height << ' ' << o.camera.fx << ' ' << o.camera.fy << ' '
      << o.camera.cx << ' ' << o.camera.cy << ' ' << o.exposure_change << o.write_video << ' '
      << o.scores_every << ' ' << o.cnn.accuracy << ' ' << o.cnn.blob_size_px << ' '
      << o.cnn.confusion << ' ' << o.cnn.seed << ' ' << o.render.supersampling << ' '
      << o.render.exposure_gain;
  const fs::path root = SEMAP_TEST_CACHE_DIR;
  const fs::path final_dir = root / std::to_string(std::hash<std::string>{}(key.str()));
  if (fs::is_regular_file(final_dir / "sequence.json")) return final_dir;
  fs::create_directories(root);
  const fs::path partial =
      root / (final_dir.filename().string() + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(partial);
  synth::writeSequence(o, partial);
  std::error_code taken;  // another process got there first: use its copy
  fs::rename(partial, final_dir, taken);
  if (taken) fs::remove_all(partial);
  return final_dir;
}

}  // namespace semap::test
