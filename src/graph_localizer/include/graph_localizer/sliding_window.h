// A small pose graph over the most recent nodes: odometry edges between consecutive nodes, scan-to-scan edges and
// match constraints to the frozen submaps, optimized with robust losses (a fixed-lag smoother).
#pragma once

#include <Eigen/Core>
#include <deque>
#include <memory>
#include <vector>

#include "graph_localizer/pose2.h"

namespace graph_localizer {

struct SlidingWindowOptions {
  int window_size = 60;                       // nodes kept (~3-30 s); the oldest carries a prior from earlier windows
  // Odometry noise per edge: a floor plus a share of the motion (wheel slip grows with distance and turns;
  // conservative so that scans, not odometry, decide).
  double odometry_translation_sigma = 0.005;  // m
  double odometry_translation_sigma_per_meter = 0.03;  // wheel odometry drifts ~2 %; trusting it carries the pose through rooms whose walls furniture hides
  double odometry_rotation_sigma = 0.002;     // rad
  double odometry_rotation_sigma_per_radian = 0.1;
  // Robust loss on match constraints (Cauchy, in units of the constraint's standard deviation): a bad match
  // (clutter, people) is down-weighted instead of dragging the window.
  double match_loss_scale = 3.0;
  // Robust loss on scan-to-scan edges (Cauchy, in stds): a pair misled by people walking is down-weighted.
  double scan_to_scan_loss_scale = 3.0;
  // The solve (Levenberg-Marquardt on the banded normal equations) stops after max_num_iterations steps or when
  // a step lowers the cost by less than this share.
  int max_num_iterations = 10;
  double function_tolerance = 1e-3;
};

// A constraint from scan matching: the node's pose in a frozen submap's frame (the submap is fixed in the
// map, so this places the node in the map), with the match's information matrix.
struct MatchConstraint {
  int submap_index = -1;        // index into FrozenMap::submaps(), -1 = the merged map
  Pose2 submap_pose;            // frozen submap origin in the map frame
  Pose2 relative_pose;          // node in the submap frame
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
};

// A scan-to-scan edge: this node's pose in the frame of the node `back` places earlier in the window.
struct RelativeConstraint {
  int back = 1;
  Pose2 relative;
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
};

class ScanReference;

struct WindowNode {
  double stamp = 0.0;
  Pose2 odom;   // odometry pose of the robot at `stamp`
  Pose2 pose;   // estimate in the map frame (optimized)
  std::vector<MatchConstraint> constraints;
  std::vector<Eigen::Vector2d> points;  // the node's scan in the robot frame (for the local submap)
  std::vector<RelativeConstraint> relative;        // scan-to-scan edges to earlier nodes of the window
  std::shared_ptr<const ScanReference> reference;  // the scan prepared for later nodes' scan-to-scan matching
  double score = 0.0;
};

class SlidingWindow {
 public:
  explicit SlidingWindow(const SlidingWindowOptions& options = {}) : options_(options) {}
  void clear() {
    nodes_.clear();
    has_anchor_prior_ = false;
  }
  // Uncertainty of the first node (e.g. of the initial pose); later anchors inherit their marginal covariance.
  void setAnchorCovariance(const Eigen::Matrix3d& covariance);
  // Appends a node (its `pose` is the initial guess) and returns the node that left the window, if any.
  bool add(WindowNode node, WindowNode* evicted);
  // Optimizes the window; the oldest node is held by a prior: what the nodes that left the window knew,
  // marginalized onto it (marginalizeOldest), so uncertainty that no constraint reduces (along a featureless
  // corridor) keeps growing instead of being reset by a fixed anchor, and no constraint is counted twice.
  // Returns the covariance of the newest node's pose (x, y, yaw).
  Eigen::Matrix3d optimize();
  bool empty() const { return nodes_.empty(); }
  size_t size() const { return nodes_.size(); }
  const WindowNode& newest() const { return nodes_.back(); }
  const std::deque<WindowNode>& nodes() const { return nodes_; }
  // The odometry edge's covariance for a relative motion (odometry_* options).
  Eigen::Matrix3d odometryCovariance(const Pose2& delta) const;
  // The anchor prior (pose and covariance) of the oldest node that stays.
  const Pose2& anchorPose() const { return anchor_pose_; }
  const Eigen::Matrix3d& anchorCovariance() const { return anchor_covariance_; }

 private:
  // Before the oldest node leaves: its prior and its own match constraints, carried through the odometry
  // edge to the next node, become that node's prior.
  void marginalizeOldest();
  SlidingWindowOptions options_;
  std::deque<WindowNode> nodes_;
  bool has_anchor_prior_ = false;
  Pose2 anchor_pose_;
  Eigen::Matrix3d anchor_covariance_ = Eigen::Matrix3d::Identity();
};

}  // namespace graph_localizer
