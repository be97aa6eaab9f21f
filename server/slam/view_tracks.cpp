#include "slam/view_tracks.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "core/median.h"
#include "slam/optical_flow.h"

namespace semap::slam {
namespace {

constexpr int kBlack = 3;  // grey levels at or below this are no picture

// A working pixel in the input's pixels (pixel centres kept).
Eigen::Vector2d inputPixel(const cv::Point2f& p, double to_input) {
  return {(p.x + 0.5) * to_input - 0.5, (p.y + 0.5) * to_input - 0.5};
}

struct LiveTrack {
  size_t id;             // index into ViewTracks::tracks
  cv::Point2f position;  // working pixels
  cv::Point2f at_view;   // where it was at the last view
};

// Corners away from the live tracks, so that the views keep `features` spread tracks.
void topUp(const cv::Mat& grey, const ViewTrackOptions& options, int view,
           std::vector<LiveTrack>* live, ViewTracks* out, double to_input) {
  const int wanted = options.features - static_cast<int>(live->size());
  if (wanted <= 0) return;
  // Black borders (letterboxing, a lens's dead corners) hold corners that stay put whatever
  // the camera does: none near them.
  const int radius = static_cast<int>(options.min_corner_distance);
  cv::Mat mask;
  cv::compare(grey, cv::Scalar(kBlack), mask, cv::CMP_GT);
  cv::erode(mask, mask,
            cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * radius + 1, 2 * radius + 1)));
  for (const LiveTrack& t : *live) cv::circle(mask, t.position, radius, cv::Scalar(0), -1);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(grey, corners, wanted, 0.001, options.min_corner_distance, mask);
  for (const cv::Point2f& c : corners) {
    live->push_back({out->tracks.size(), c, c});
    out->tracks.push_back({{view, inputPixel(c, to_input)}});
  }
}

}  // namespace

ViewTracks collectViewTracks(FrameSource& source, const ViewTrackOptions& options) {
  ViewTracks out;
  out.size = source.frameSize();
  const double scale =
      out.size.width > options.working_width ? double(options.working_width) / out.size.width : 1.0;
  const double to_input = 1.0 / scale;
  std::vector<LiveTrack> live;
  cv::Mat previous;
  size_t at_last_view = 0;  // live tracks in the frame after the last view (0: not yet)
  while (out.frames_read < options.max_frames &&
         static_cast<int>(out.view_frames.size()) < options.max_views) {
    std::optional<InputFrame> input = source.next();
    if (!input) break;
    ++out.frames_read;
    cv::Mat grey;
    cv::cvtColor(input->image, grey, cv::COLOR_BGR2GRAY);
    if (scale != 1.0) cv::resize(grey, grey, cv::Size(), scale, scale, cv::INTER_AREA);
    bool new_view = previous.empty();
    if (!previous.empty()) {
      std::vector<cv::Point2f> from, next;
      for (const LiveTrack& t : live) from.push_back(t.position);
      const std::vector<size_t> alive =
          followedBothWays(previous, grey, from, &next, options.max_forward_backward_px);
      std::vector<LiveTrack> kept;
      std::vector<double> motion;
      for (size_t i : alive) {
        kept.push_back({live[i].id, next[i], live[i].at_view});
        const cv::Point2f d = next[i] - live[i].at_view;
        motion.push_back(std::sqrt(d.dot(d)));
      }
      live.swap(kept);
      // Survival counts from the tracks followed into the frame after the view: corners too
      // weak to follow at all say nothing about the view leaving.
      if (at_last_view == 0) at_last_view = live.size();
      const double width = grey.cols;
      new_view = (!motion.empty() && median(motion) >= options.view_motion * width) ||
                 static_cast<double>(live.size()) <
                     options.min_survival * static_cast<double>(at_last_view);
    }
    previous = grey;
    if (!new_view) continue;
    const int view = static_cast<int>(out.view_frames.size());
    out.view_frames.push_back(input->index);
    for (LiveTrack& t : live) {
      t.at_view = t.position;
      out.tracks[t.id].push_back({view, inputPixel(t.position, to_input)});
    }
    topUp(grey, options, view, &live, &out, to_input);
    at_last_view = 0;
  }
  std::erase_if(out.tracks, [](const auto& t) { return t.size() < 2; });
  return out;
}

}  // namespace semap::slam
