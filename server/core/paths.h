// Where semap finds what it does not ship: third-party data and models in ../shared
// (SEMAP_SHARED_DIR overrides), and models on a search path.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace semap {

// $SEMAP_SHARED_DIR if set, else ../shared relative to the source tree this binary was built
// from. Not checked for existence.
std::filesystem::path sharedDataDir();

// Where semap keeps what it can recompute (the Vulkan device probe, pipeline caches): `given`
// if not empty, else $SEMAP_CACHE_DIR, else $XDG_CACHE_HOME/semap, else ~/.cache/semap; empty
// when none of them is set (then nothing is cached). Not created here.
std::filesystem::path cacheDir(const std::filesystem::path& given = {});

// Directories searched for a model by name, in order: each entry of $SEMAP_MODEL_PATH
// (colon-separated), the project's models/, and <shared>/models.
std::vector<std::filesystem::path> modelSearchPath();

// Frame `index` of a video as a file stem: six digits ("000042"), as `semap synth` names
// its images.
std::string indexedFrameName(int index);

// A name from a request (a model, a session id) that is safe as a file name: 1-64 letters,
// digits, '-', '_' or '.', not starting with '.', so never a path.
bool isPlainName(std::string_view name);

}  // namespace semap
