// `semap bench ply`: writing and reading a binary PLY point table (semap crf's input and
// output, map.ply) against the disk itself: the same bytes written and read with plain
// stdio in the same run are the reference, so the ratio says how far from disk speed the
// PLY code is. The default size is issue 27's: 400 k points with 20 properties.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/command.h"
#include "core/atomic_file.h"
#include "core/latency.h"
#include "map/ply.h"

namespace semap::app {
namespace {

namespace fs = std::filesystem;

struct PlyBenchOptions {
  uint64_t points = 400'000;
  int properties = 20;  // one uchar label, the rest floats
  std::string directory = fs::temp_directory_path().string();
};

map::PlyTable randomTable(const PlyBenchOptions& o) {
  map::PlyTable t;
  t.properties.push_back({"label", "uchar"});
  for (int c = 1; c < o.properties; ++c) t.properties.push_back({"p" + std::to_string(c), "float"});
  std::mt19937 random(1);
  std::uniform_real_distribution<float> value(-10.f, 10.f);
  t.values.resize(o.points * static_cast<size_t>(o.properties));
  for (size_t i = 0; i < t.values.size(); ++i)
    t.values[i] = i % static_cast<size_t>(o.properties) == 0 ? static_cast<double>(i % 13)
                                                             : static_cast<double>(value(random));
  return t;
}

// The bytes written and read back with plain stdio: what the disk and the page cache allow.
std::pair<double, double> diskMilliseconds(const fs::path& file, const std::string& bytes) {
  auto start = std::chrono::steady_clock::now();
  writeFileAtomically(file, bytes);
  const double write_ms = millisecondsSince(start);
  start = std::chrono::steady_clock::now();
  std::string back(bytes.size(), '\0');
  std::FILE* f = std::fopen(file.string().c_str(), "rb");
  if (f == nullptr) throw std::runtime_error("cannot read " + file.string());
  const size_t got = std::fread(back.data(), 1, back.size(), f);
  std::fclose(f);
  if (got != bytes.size()) throw std::runtime_error("short read of " + file.string());
  return {write_ms, millisecondsSince(start)};
}

int benchPly(const PlyBenchOptions& o) {
  const map::PlyTable table = randomTable(o);
  const fs::path file = fs::path(o.directory) / "semap-bench.ply";
  const fs::path raw = fs::path(o.directory) / "semap-bench.raw";
  auto start = std::chrono::steady_clock::now();
  map::writePly(file, table);
  const double write_ms = millisecondsSince(start);
  start = std::chrono::steady_clock::now();
  const map::PlyTable back = map::readPly(file);
  const double read_ms = millisecondsSince(start);
  const bool correct =
      back.values == table.values && back.properties.size() == table.properties.size();
  const auto [disk_write_ms, disk_read_ms] = diskMilliseconds(raw, map::encodePly(table));
  const auto bytes = fs::file_size(file);
  fs::remove(file), fs::remove(raw);
  std::cout << nlohmann::json{{"benchmark", "ply"},
                              {"points", o.points},
                              {"properties", o.properties},
                              {"bytes", bytes},
                              {"write_ms", write_ms},
                              {"read_ms", read_ms},
                              {"disk_write_ms", disk_write_ms},
                              {"disk_read_ms", disk_read_ms},
                              {"ratio_write_over_disk", write_ms / disk_write_ms},
                              {"ratio_read_over_disk", read_ms / disk_read_ms},
                              {"correct", correct}}
                   .dump(2)
            << std::endl;
  return correct ? kExitOk : kExitFailure;
}

}  // namespace

Command addPlyBench(CLI::App& bench) {
  auto o = std::make_shared<PlyBenchOptions>();
  CLI::App* app = bench.add_subcommand(
      "ply", "Write and read a binary PLY point table against plain disk I/O of its bytes");
  addVersionFlag(*app);
  app->add_option("--points", o->points, "Rows")
      ->capture_default_str()
      ->check(CLI::Range(uint64_t{1}, uint64_t{50'000'000}));
  app->add_option("--properties", o->properties, "Columns: a uchar label, the rest floats")
      ->capture_default_str()
      ->check(CLI::Range(1, 200));
  app->add_option("--dir", o->directory, "Where the files are written (removed after)")
      ->capture_default_str()
      ->check(CLI::ExistingDirectory);
  return {"bench ply", app, [o] { return benchPly(*o); }};
}

}  // namespace semap::app
