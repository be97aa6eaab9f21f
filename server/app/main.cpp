// semap — semi-dense 3D semantic mapping from monocular SLAM. The command-line front door:
// `semap serve | live | map | slam | synth | calibrate | segment | crf | eval | bench | devices`.
#include <glog/logging.h>

#include <csignal>
#include <cstdio>
#include <exception>
#include <iostream>

#include "app/command.h"
#include "core/version.h"

namespace semap::app {

void addVersionFlag(CLI::App& app) { app.set_version_flag("--version", std::string(kVersion)); }

namespace {
std::atomic<bool> stop_requested{false};
extern "C" void requestStop(int signal_number) {
  stop_requested = true;
  std::signal(signal_number, SIG_DFL);
}
}  // namespace

std::atomic<bool>& stopOnSignals() {
  std::signal(SIGINT, requestStop);
  std::signal(SIGTERM, requestStop);
  return stop_requested;
}

std::function<void(int, int)> frameProgress(std::string prefix, bool quiet) {
  return [prefix = std::move(prefix), quiet](int done, int total) {
    if (quiet || (done % 50 != 0 && done != total)) return;
    std::cerr << "\r" << prefix << ": " << done;
    if (total > 0) std::cerr << "/" << total;
    std::cerr << " frames" << std::flush;
  };
}

namespace {

int runMain(int argc, char** argv) {
  // Ceres logs through glog; its warnings (a bundle step refused and retried with more
  // damping) are not the user's business. Errors still show.
  FLAGS_minloglevel = google::GLOG_ERROR;
  CLI::App root(
      "semap " + std::string(kVersion) + " — semi-dense 3D semantic mapping from monocular SLAM",
      "semap");
  root.require_subcommand(1);
  addVersionFlag(root);

  std::vector<Command> commands;
  commands.push_back(addServeCommand(root));
  commands.push_back(addDevicesCommand(root));
  commands.push_back(addSynthCommand(root));
  commands.push_back(addSlamCommand(root));
  commands.push_back(addCalibrateCommand(root));
  commands.push_back(addMapCommand(root));
  commands.push_back(addWorkerCommand(root));
  commands.push_back(addLiveCommand(root));
  commands.push_back(addSegmentCommand(root));
  commands.push_back(addCrfCommand(root));
  for (Command& c : addBenchCommands(root)) commands.push_back(std::move(c));
  for (Command& c : addEvalCommands(root)) commands.push_back(std::move(c));

  try {
    root.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return root.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "semap: " << e.what() << "\n"
              << "Run 'semap --help' or 'semap <command> --help' for usage.\n";
    return kExitUsage;
  }

  for (const Command& c : commands) {
    if (!c.app->parsed()) continue;
    // A command group (bench) has its own subcommands: run the chosen leaf.
    if (!c.run) continue;
    try {
      return c.run();
    } catch (const std::exception& e) {
      std::cerr << "semap " << c.name << ": error: " << e.what() << "\n";
      return kExitFailure;
    }
  }
  std::cerr << "semap: no command given; run 'semap --help'\n";
  return kExitUsage;
}

}  // namespace
}  // namespace semap::app

int main(int argc, char** argv) { return semap::app::runMain(argc, argv); }
