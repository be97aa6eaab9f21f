// How the `semap` executable is put together: each subcommand registers its options on a
// CLI11 sub-app and returns the function that runs it. main.cpp parses, then runs the one
// chosen. A run function returns the process exit code; it may throw, and main turns the
// exception into one error line and exit code 1.
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <functional>
#include <string>
#include <vector>

namespace semap::app {

struct Command {
  std::string name;  // as typed, e.g. "bench scan"
  CLI::App* app = nullptr;
  std::function<int()> run;
};

// Exit codes of `semap`.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // the command ran and failed (bad file, no device, ...)
inline constexpr int kExitUsage = 2;    // bad command line

Command addServeCommand(CLI::App& root);
Command addDevicesCommand(CLI::App& root);
Command addSynthCommand(CLI::App& root);
Command addSegmentCommand(CLI::App& root);
Command addCrfCommand(CLI::App& root);
Command addSlamCommand(CLI::App& root);
Command addCalibrateCommand(CLI::App& root);
Command addMapCommand(CLI::App& root);
Command addWorkerCommand(CLI::App& root);
Command addLiveCommand(CLI::App& root);
std::vector<Command> addBenchCommands(CLI::App& root);
Command addSlamBench(CLI::App& bench);   // `bench slam`, registered by addBenchCommands
Command addMapBench(CLI::App& bench);    // `bench map`, likewise
Command addServeBench(CLI::App& bench);  // `bench serve`, likewise
Command addPlyBench(CLI::App& bench);    // `bench ply`, likewise
Command addLiveBench(CLI::App& bench);   // `bench live`, likewise
std::vector<Command> addEvalCommands(CLI::App& root);

// Adds --version to a subcommand, so `semap <cmd> --version` works like `semap --version`.
void addVersionFlag(CLI::App& app);

// A progress(done, total) callback that shows "<prefix>: done/total frames" on stderr every
// 50 frames and at the end (nothing when `quiet`); total < 0 means unknown.
std::function<void(int, int)> frameProgress(std::string prefix, bool quiet);

// The callback of an option that loads a file (--options FILE): runs `load` on the file; what
// it throws is a usage error naming the option (exit 2), as a bad flag is. Registered with
// trigger_on_parse(), it runs where the option stands, before the other options are stored,
// so that the flags given with it override the file's values.
template <class Load>
auto loadingOption(const char* name, Load load) {
  return [name, load](const std::string& file) {
    try {
      load(file);
    } catch (const std::exception& e) {
      throw CLI::ValidationError(name, e.what());
    }
  };
}

// Adds --options FILE (every option from a JSON file, read by Options::fromFile while the
// command line is parsed, so that flags given too override it; `also_reads` says what other
// file holds them) and --print-options (sets `print`). `options` and `print` must outlive the
// parse, as every option's target does.
template <class Options>
void addOptionsFileFlags(CLI::App& app, Options& options, bool& print,
                         const std::string& also_reads = {}) {
  app.add_option_function<std::string>(
         "--options",
         loadingOption("--options",
                       [&options](const std::string& file) { options = Options::fromFile(file); }),
         "Every option from a JSON file: what --print-options writes" + also_reads +
             "; flags given too override it")
      ->trigger_on_parse()
      ->check(CLI::ExistingFile);
  app.add_flag("--print-options", print,
               "Print every option as JSON (what --options reads) and exit");
}

// Makes the first SIGINT or SIGTERM set the returned flag (a long job then ends its input
// early and keeps what it has); a second signal kills the process as usual.
std::atomic<bool>& stopOnSignals();

}  // namespace semap::app
