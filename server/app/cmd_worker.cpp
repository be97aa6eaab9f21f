// `semap worker`: one session of the server (docs/architecture.md §3). The server starts it with
// the session's job.json and a socket on --fd; it maps the input as `semap map` does, streams the
// map to the server as it grows (stream/stream_publisher.h), and writes the snapshot into DIR/map
// (built in DIR/map.partial and renamed, so a crash leaves no half snapshot). SIGTERM ends the
// input early; what was mapped is kept and the session ends interrupted. A live session's frames
// come from the server on the same socket (stream/live_source.h) and are recorded into the job's
// input; the client ending the stream, or going away, ends the input and the session is done.
//
// `semap worker --probe FILE` prints what OpenCV sees in a file (frames, size) and fails for
// anything it cannot decode: the server's upload check, run apart from the server.
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "app/command.h"
#include "app/map_outputs.h"
#include "app/session_segmenter.h"
#include "core/log.h"
#include "foxglove/mcap_recorder.h"
#include "slam/frame_source.h"
#include "stream/frame_channel.h"
#include "stream/job.h"
#include "stream/live_source.h"
#include "stream/stream_publisher.h"
#include "synth/sequence_writer.h"

namespace semap::app {
namespace {

namespace fs = std::filesystem;

// Fault injection for the server's fault tests: SEMAP_WORKER_FAULT=<point> makes the worker
// kill itself with SIGKILL (as the kernel's out-of-memory killer would) at that point:
//   decoding  after the 10th frame is read
//   crf       when the CRF's labels are sent (the CRF has run, nothing is written yet)
//   snapshot  when map.partial is complete, before it is renamed to map
struct FaultPoint {
  std::string at = std::getenv("SEMAP_WORKER_FAULT") ? std::getenv("SEMAP_WORKER_FAULT") : "";
  void reached(std::string_view point) const {
    if (at == point) ::raise(SIGKILL);
  }
};

struct WorkerArgs {
  std::string job;
  std::string probe;
  int fd = -1;
};

int runProbe(const std::string& file) {
  const std::unique_ptr<slam::FrameSource> source = slam::openFrameSource(file);
  const cv::Size size = source->frameSize();
  // A file that opens but yields no frame is as useless as one that does not open.
  if (!source->next()) throw std::runtime_error("no frame could be decoded from it");
  std::cout << nlohmann::json{{"frames", source->frameCount()},
                              {"width", size.width},
                              {"height", size.height},
                              {"source", source->description()}}
                   .dump()
            << std::endl;
  return kExitOk;
}

// The demo's sequence: small enough to map within a minute here, with every indoor class.
void synthesizeDemo(const fs::path& directory, int frames, const std::atomic<bool>& stop) {
  if (fs::is_regular_file(directory / "sequence.json")) return;
  const fs::path partial = directory.string() + ".partial";
  fs::remove_all(partial);
  synth::SequenceOptions o;
  o.scene = "indoor";
  o.trajectory = "handheld";
  o.frames = frames;
  o.camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
  synth::writeSequence(o, partial, [&stop](int, int) {
    // A stop request during the rendering ends it: there is nothing to keep yet.
    if (stop) throw std::runtime_error("stopped while rendering the demo sequence");
  });
  fs::remove_all(directory);
  fs::rename(partial, directory);
}

// What a live session's user should know about its input, after it ended.
std::vector<std::string> liveWarnings(const stream::LiveSource& live, uint64_t dropped) {
  std::vector<std::string> out = live.warnings();
  if (dropped > 0)
    out.insert(out.begin(), std::to_string(dropped) + " of " +
                                std::to_string(live.stats().received) +
                                " live frames dropped before tracking: they came faster than "
                                "the tracker");
  return out;
}

int runWorker(const WorkerArgs& args) {
  if (!args.probe.empty()) return runProbe(args.probe);
  if (args.job.empty() || args.fd < 0) throw std::invalid_argument("worker: give --job and --fd");
  std::ifstream in(args.job);
  if (!in) throw std::runtime_error("worker: cannot read " + args.job);
  const stream::Job job = stream::Job::fromJson(nlohmann::json::parse(in));
  const fs::path dir = fs::path(args.job).parent_path();
  std::atomic<bool>& stop_requested = stopOnSignals();

  stream::FrameWriter writer(args.fd);
  const FaultPoint fault;
  std::unique_ptr<stream::StreamPublisher> publisher;
  try {
    if (job.synthesize) synthesizeDemo(job.input, job.synthesize_frames, stop_requested);
    pipeline::MappingOptions o = job.mappingOptions();
    o.run.stop = &stop_requested;
    stream::LiveClock live_clock;
    // The stream as Foxglove sees it, recorded beside the snapshot until it joins it.
    foxglove::McapRecorder recorder(dir / "map.mcap.partial");
    publisher = std::make_unique<stream::StreamPublisher>(
        [&writer, &stop_requested, &fault, &recorder](const proto::ServerMessage& m) {
          // A message per frame, and the keyframe still refined, are for watching, not for
          // the recording.
          if (!m.has_tracked() && !(m.has_chunk() && m.chunk().provisional()))
            recorder.record(m, foxglove::nowNs());
          if (m.has_labels() && m.labels().layer() == proto::LabelUpdate::CRF) fault.reached("crf");
          // The server has gone: stop, there is no one to map for.
          if (!writer.write(m)) stop_requested = true;
        },
        stream::StreamPublisherOptions{.preview_dir = dir / "previews",
                                       .live_clock = job.live ? &live_clock : nullptr});
    fs::create_directories(dir / "previews");
    std::unique_ptr<stream::LiveSource> live;
    if (job.live) {
      // Latency (docs/architecture.md §3): the keyframe being refined is shown three times a
      // second at 15 fps, and a final one joins the map at once.
      o.run.slam.live = true;
      o.run.slam.keyframe_snapshot_every = 5;
      o.motion_waits_for_next = false;
      live = std::make_unique<stream::LiveSource>(
          args.fd,
          stream::LiveSourceOptions{.size = {job.live->width, job.live->height},
                                    .fps = job.live->fps,
                                    .recording = job.input,
                                    .stop = &stop_requested},
          live_clock, [&publisher] { publisher->frameDropped(); });
    }
    const pipeline::MappingResult result = pipeline::runMapping(
        o, makeSessionSegmenter(o), publisher.get(),
        [&](int read, int total) {
          publisher->progress(read, total);
          if (read >= 10) fault.reached("decoding");
        },
        live.get());
    std::vector<std::string> input_warnings;
    if (live) input_warnings = liveWarnings(*live, publisher->framesDropped());
    live.reset();  // the recording is complete
    const fs::path partial = dir / "map.partial";
    fs::remove_all(partial);
    const MapOutputs out = writeMapOutputs(result, o, partial);
    const auto state =
        stop_requested ? proto::SessionStatus::INTERRUPTED : proto::SessionStatus::DONE;
    std::vector<std::string> warnings = out.warnings();
    warnings.insert(warnings.end(), input_warnings.begin(), input_warnings.end());
    recorder.finish(publisher->statusMessage(state, "", warnings), partial / "map.mcap");
    fault.reached("snapshot");
    fs::remove_all(dir / "map");
    fs::rename(partial, dir / "map");
    publisher->finalStatus(state, "", warnings);
    return kExitOk;
  } catch (const std::exception& e) {
    log::error("worker", e.what());
    proto::ServerMessage m;
    m.mutable_status()->set_state(proto::SessionStatus::FAILED);
    m.mutable_status()->set_error(e.what());
    writer.write(m);
    return kExitFailure;
  }
}

}  // namespace

Command addWorkerCommand(CLI::App& root) {
  auto args = std::make_shared<WorkerArgs>();
  CLI::App* app = root.add_subcommand(
      "worker", "Run one session for the server (started by `semap serve`), or probe a video");
  addVersionFlag(*app);
  app->add_option("--job", args->job, "The session's job.json");
  app->add_option("--fd", args->fd, "File descriptor of the socket to the server");
  app->add_option("--probe", args->probe, "Print what OpenCV reads in FILE and exit");
  return {"worker", app, [args] { return runWorker(*args); }};
}

}  // namespace semap::app
