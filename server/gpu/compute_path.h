// Where a computation with both a Vulkan and a C++ implementation runs: the CRF
// (gpu/crf/dense_crf.h) and label fusion (gpu/ops/fusion_cpu.h). Auto: on the Vulkan device,
// unless that is a CPU implementation — lavapipe runs its shaders on the same cores, and the
// C++ paths beat it there (the CRF 2.7-2.9x at 400 k points, fusion of a keyframe 1.1-1.3x:
// docs/benchmarks.md) — or none is usable.
#pragma once

#include <array>
#include <string>
#include <utility>

namespace semap::gpu {

struct DeviceInfo;

enum class ComputePath { Auto, Cpu, Device };
inline constexpr std::array<std::pair<ComputePath, const char*>, 3> kComputePathNames{
    {{ComputePath::Auto, "auto"}, {ComputePath::Cpu, "cpu"}, {ComputePath::Device, "device"}}};

// Whether `path` runs on the CPU's cores given the Vulkan device there is (null: none usable).
bool runsOnCpu(ComputePath path, const DeviceInfo* device);
// Why, in words, for reports: "C++ on all cores (...)" or the device's name.
std::string pathDescription(ComputePath path, const DeviceInfo* device);

}  // namespace semap::gpu
