// Tracks the robot's pose on a frozen pose-graph map: the localizer pipeline (preprocessing, motion filter,
// Ceres matching against nearby frozen submaps and a local submap, sliding-window pose graph, tracking
// monitor, branch-and-bound (re)initialization). ROS-free; the nodelet feeds it scans and odometry.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <functional>
#include <optional>
#include <string>

#include "graph_localizer/fast_correlative_scan_matcher.h"
#include "graph_localizer/frozen_map.h"
#include "graph_localizer/localizer_config.h"

namespace graph_localizer {

enum class LocalizerState { kIdle, kInitializing, kTracking, kLost };

// Exponential average over time (irregular samples): each sample pulls it by 1 - exp(-dt / time_constant), and
// by 1 / n while that is more (the n-th sample), so that it starts as the plain mean of the samples so far. Started
// by the first sample alone, a 4 s average judged 2 s later was still 61 % that sample (the first node after an
// initialization, matched before the window settled).
struct SlowAverage {
  double value = 0.0;
  double stamp = -1.0;  // of the last sample, < 0 before the first
  double first = -1.0;  // of the first sample
  long count = 0;       // samples so far
  void add(double t, double x, double time_constant) {
    if (++count == 1) first = t;  // 1 / n is 1 then: the first sample sets it, whatever `stamp` holds
    const double decay = 1.0 - std::exp(-std::max(0.0, t - stamp) / time_constant);
    const double a = std::max(decay, 1.0 / static_cast<double>(count));
    value += a * (x - value);
    stamp = t;
  }
};
const char* toString(LocalizerState s);

struct LocalizerUpdate {
  LocalizerState state = LocalizerState::kIdle;
  bool has_pose = false;
  bool new_node = false;    // the scan was matched and added to the window
  Pose2 pose;               // robot in the map frame at the scan's time
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  double score = 0.0;       // tracking score of the last node, 0..1
  double violation = 0.0;   // share of the last node's scan points beyond the map's walls, 0..1
  int lines_near_walls = 0, lines_used = 0;  // of the last node's match (ScanMatch)
  double line_agreement = 1.0;  // slow average of lines_used over that of lines_near_walls (1 without lines)
  std::string event;        // "initialized", "lost", "relocalized", ... (empty if nothing happened)
  std::string detail;       // why: for "lost" which rule and its figures; for "relocalized" the search, scores, jump
};

class GraphLocalizer {
 public:
  GraphLocalizer(std::shared_ptr<const FrozenMap> map, const LocalizerConfig& config);

  // Starts from a pose (/initialpose, a hand-off): aligned by a local search (when `search`) and Ceres at the
  // next scan. A `trusted` pose (the user's) is taken as is when the search finds nothing for
  // initial_search_timeout; an untrusted one (GMCL's hand-off, which may be wrong) waits for the search.
  // `odom_at_pose`: the odometry pose at the given pose's time (its stamp). The pose is carried from there to
  // each scan by odometry; without it the pose holds at the next scan (GMCL's hand-off arrives a few scans
  // after the scan it was computed for, and the robot moved meanwhile).
  void setPose(const Pose2& pose, bool search = true, bool trusted = true,
               const std::optional<Pose2>& odom_at_pose = std::nullopt);
  // Whole-map search at the next scans until a pose scores well enough.
  void startGlobalLocalization();
  // Back to idle (time went backwards: the bag looped).
  void reset();

  // One scan: `points` in the robot frame (base_link), `odom` the odometry pose of the robot at the scan time.
  LocalizerUpdate addScan(double stamp, const std::vector<Eigen::Vector2d>& points, const Pose2& odom);

  // Share of `points` (robot frame) at `pose` that lie behind the map's walls (see violation_distance); 1 when
  // the pose itself is not in the map's free space.
  double violationFraction(const Pose2& pose, const std::vector<Eigen::Vector2d>& points) const;

  LocalizerState state() const { return state_; }
  const LocalizerUpdate& last() const { return last_; }
  const SlidingWindow& window() const { return window_; }
  const FrozenMap& map() const { return *map_; }
  const LocalSubmap& localSubmap() const { return local_submap_; }
  const LocalizerConfig& config() const { return config_; }

 private:
  // Acceptance of a (re)localization candidate after refinement, from its score and violation share.
  using Acceptance = std::function<bool(double score, double violation)>;
  // A match this far from what odometry predicts is trusted (max_correction_translation / _rotation).
  bool withinMaxCorrection(const Pose2& correction) const;
  // Scan-to-scan edges from a new node to earlier ones of the window (and the node's own reference).
  void addScanToScanEdges(WindowNode* node) const;
  // A pose refined from a guess, with its score and violation share (not yet taken).
  struct Candidate {
    std::vector<MatchTarget> targets;
    ScanMatch match;
    double score = 0.0;
    double violation = 1.0;
    double merit = -1e9;  // score - violation_weight x violation: what candidates are compared by
  };
  Candidate evaluate(const std::vector<Eigen::Vector2d>& points, const Pose2& guess) const;
  // Starts tracking at a candidate: a new window, the match's information as the anchor's prior.
  void commit(double stamp, const std::vector<Eigen::Vector2d>& points, const Pose2& odom, const Candidate& c);
  // Tracking from the given pose `guess` refined, if it scores lost_score (a trusted one, the user's: or if it is
  // merely not contradicted, under max_violation_fraction of its scan behind walls: clutter may hide every wall)
  // and `accept` agrees.
  bool initialize(double stamp, const std::vector<Eigen::Vector2d>& points, const Pose2& odom, const Pose2& guess,
                  const Acceptance& accept = nullptr);
  // The pose a search finds (whole-map, or around `center` where `center` refined stays unless the search's pose
  // has clearly more merit), refined and accepted; none if nothing passes.
  std::optional<Candidate> search(double stamp, const std::vector<Eigen::Vector2d>& points, bool global,
                                  const Pose2& center, double linear, double angular, const Acceptance& accept);
  // search(), and tracking from what it found.
  bool trySearch(double stamp, const std::vector<Eigen::Vector2d>& points, const Pose2& odom, bool global,
                 const Pose2& center, double linear, double angular, const Acceptance& accept = nullptr);
  std::vector<MatchTarget> frozenTargets(const Pose2& pose) const;
  // Ceres match from `start` (also the prior) with the scan's lines against the merged map's wall directions
  // (in both matching modes; no lines are extracted with line_weight 0).
  ScanMatch matchScan(const Pose2& start, const std::vector<Eigen::Vector2d>& points,
                      const std::vector<MatchTarget>& targets) const;
  double trackingScore(const Pose2& pose, const std::vector<Eigen::Vector2d>& points) const;
  // The map's accuracy (map_sigma, map_sigma_yaw) in the directions a match with this information constrains.
  Eigen::Matrix3d mapCovariance(const Eigen::Matrix3d& information) const;
  std::vector<Eigen::Vector2d> thin(const std::vector<Eigen::Vector2d>& points, size_t n) const;

  std::shared_ptr<const FrozenMap> map_;
  LocalizerConfig config_;
  CeresScanMatcher ceres_;
  FastCorrelativeScanMatcher search_;
  SlidingWindow window_;
  LocalSubmap local_submap_;
  LocalizerState state_ = LocalizerState::kIdle;
  std::optional<Pose2> pending_pose_;
  std::optional<Pose2> pending_odom_;  // odometry at the pending pose (at its stamp, or at the first scan after it)
  double pending_since_ = -1.0;
  bool pending_trusted_ = true;
  bool pending_search_ = true;
  bool global_ = false;
  double last_search_stamp_ = -1e300;
  double below_since_ = -1.0;  // stamp since which the score is below lost_score, < 0 when fine
  int contradicting_nodes_ = 0;  // nodes since below_since_ with lost_min_violation of their scan behind walls
  double lost_since_ = -1.0;
  SlowAverage violation_;          // of the violation share (lost_violation_time_constant)
  SlowAverage lines_near_, lines_used_;  // lines per node on the map's walls, and along them (lost_line_time_constant)
  bool lost_by_contradiction_ = false;  // by the violation or the line agreement: back needs both clean
  SlowAverage typical_;          // of the score while tracking well (typical_score_time_constant)
  // A relocalization candidate awaiting confirmation (relocalization_confirm_time): its pose at `odom`.
  struct PendingRelocalization {
    Pose2 pose, odom, from;  // `from`: the tracked pose when it was found
    double since = 0.0;
    int nodes = 1;
    bool global = false;
    double score = 0.0, tracked_score = 0.0, tracked_violation = 0.0;  // when found
  };
  std::optional<PendingRelocalization> relocalization_;
  LocalizerUpdate last_;

  void resetMonitor();  // the lost / recovered bookkeeping, as after an initialization
};

}  // namespace graph_localizer
