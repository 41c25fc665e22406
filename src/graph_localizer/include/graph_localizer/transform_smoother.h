// Moves the published map -> odom transform towards the estimate at a bounded rate, so that corrections
// (after a hand-off, or a match pulling the pose back) never show up as jumps.
#pragma once

#include "graph_localizer/pose2.h"

namespace graph_localizer {

struct TransformSmootherOptions {
  double max_translation_rate = 0.2;  // m/s of correction
  double max_rotation_rate = 0.1;     // rad/s of correction
  double min_step = 0.005;            // m per update always allowed (0.2 m/s at 40 Hz), so tiny corrections are exact
  double min_rotation_step = 0.0025;  // rad per update
};

class TransformSmoother {
 public:
  explicit TransformSmoother(const TransformSmootherOptions& options = {}) : options_(options) {}
  // Start from a transform (e.g. the one another localizer published last), or jump to the target next time.
  void reset(const Pose2& start) {
    current_ = start;
    initialized_ = true;
  }
  void clear() { initialized_ = false; }
  bool initialized() const { return initialized_; }
  // One step after `dt` seconds: the robot pose the published transform implies (map_to_odom * odom) moves
  // towards `robot_in_map` at the bounded rates, translation and rotation about the robot itself (rotating
  // about the odom origin would swing a far-away robot). Returns the map -> odom transform to publish.
  Pose2 step(const Pose2& robot_in_map, const Pose2& odom, double dt);
  const Pose2& current() const { return current_; }

 private:
  TransformSmootherOptions options_;
  Pose2 current_;
  bool initialized_ = false;
};

}  // namespace graph_localizer
