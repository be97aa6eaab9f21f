// Subcommands whose work lands with later issues. They are registered now so that the
// command line is stable and `--help` shows the whole tool; running one says so plainly and
// exits with kExitFailure rather than pretending to work.
#include <iostream>

#include "app/command.h"
#include "core/version.h"

namespace semap::app {

std::vector<Command> addPlannedCommands(CLI::App& root) {
  struct Planned {
    const char* name;
    const char* description;
  };
  static const Planned planned[] = {
      {"map", "Map a video or image folder offline: SLAM, segmentation, fusion, CRF, exports"},
  };
  std::vector<Command> commands;
  for (const Planned& p : planned) {
    CLI::App* app =
        root.add_subcommand(p.name, std::string(p.description) + " [not yet available]");
    addVersionFlag(*app);
    app->allow_extras();  // its options are not defined yet; say so instead of a parse error
    const std::string name = p.name;
    commands.push_back({name, app, [name] {
                          std::cerr << "semap " << name << ": not available in semap " << kVersion
                                    << " yet (see README, Status)\n";
                          return kExitFailure;
                        }});
  }
  return commands;
}

}  // namespace semap::app
