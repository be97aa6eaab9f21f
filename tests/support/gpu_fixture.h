// A GoogleTest fixture for GPU tests: one validated Vulkan context per test binary, and a
// check after every test that the validation layer said nothing. A missing Vulkan device
// is a failure, not a skip: scripts/install-deps.sh installs lavapipe.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "gpu/context.h"
#include "gpu/ops/tiled.h"

namespace semap::test {

class GpuTest : public ::testing::Test {
 public:
  static gpu::Context& context() {
    static std::unique_ptr<gpu::Context> shared = [] {
      return std::make_unique<gpu::Context>(gpu::ContextOptions{.validation = true});
    }();
    return *shared;
  }

 protected:
  void SetUp() override { context().clearValidationMessages(); }
  void TearDown() override {
    const std::vector<std::string> messages = context().validationMessages();
    for (const std::string& m : messages) ADD_FAILURE() << "Vulkan validation: " << m;
    context().clearValidationMessages();
  }
};

// For tests parameterised over the two implementations of the tile kernels.
inline const gpu::KernelVariant kAllVariants[] = {gpu::KernelVariant::Subgroup,
                                                  gpu::KernelVariant::SharedMemory};
inline std::string variantName(const ::testing::TestParamInfo<gpu::KernelVariant>& param) {
  return param.param == gpu::KernelVariant::Subgroup ? "Subgroup" : "SharedMemory";
}

}  // namespace semap::test
