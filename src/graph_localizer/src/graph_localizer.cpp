#include "graph_localizer/graph_localizer.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <string>

namespace graph_localizer {

namespace {
// What a relocalization search found and how far it is from the tracked pose (the "relocalization candidate"
// and "relocalized" details).
std::string describeJump(bool global, double score, double tracked_score, double tracked_violation, const Pose2& from,
                         const Pose2& to) {
  char why[200];
  std::snprintf(why, sizeof(why),
                "%s search: score %.2f (the tracked pose %.2f, %.0f %% of its scan behind walls), %.2f m / %.0f deg "
                "from the tracked pose",
                global ? "whole-map" : "local", score, tracked_score, 100.0 * tracked_violation, from.distanceTo(to),
                std::abs(normalizeAngle(to.yaw - from.yaw)) * 180.0 / M_PI);
  return why;
}
}  // namespace

const char* toString(LocalizerState s) {
  switch (s) {
    case LocalizerState::kIdle: return "idle";
    case LocalizerState::kInitializing: return "initializing";
    case LocalizerState::kTracking: return "tracking";
    case LocalizerState::kLost: return "lost";
  }
  return "?";
}

GraphLocalizer::GraphLocalizer(std::shared_ptr<const FrozenMap> map, const LocalizerConfig& config)
    : map_(std::move(map)),
      config_(config),
      ceres_(config.ceres),
      search_(map_->merged(), config.search),
      window_(config.window),
      local_submap_(config.local_submap, config.grid) {}

void GraphLocalizer::setPose(const Pose2& pose, bool search, bool trusted, const std::optional<Pose2>& odom_at_pose) {
  pending_trusted_ = trusted;
  pending_pose_ = pose;
  pending_odom_ = odom_at_pose;
  pending_since_ = -1.0;
  pending_search_ = search;
  relocalization_.reset();
  global_ = false;
  state_ = LocalizerState::kInitializing;
  last_search_stamp_ = -1e300;
}

void GraphLocalizer::startGlobalLocalization() {
  pending_pose_.reset();
  global_ = true;
  state_ = LocalizerState::kInitializing;
  last_search_stamp_ = -1e300;
}

void GraphLocalizer::resetMonitor() {
  below_since_ = lost_since_ = -1.0;
  violation_ = SlowAverage();
  lines_near_ = lines_used_ = SlowAverage();
  lost_by_contradiction_ = false;
  contradicting_nodes_ = 0;
  relocalization_.reset();
}

void GraphLocalizer::reset() {
  window_.clear();
  local_submap_.clear();
  pending_pose_.reset();
  global_ = false;
  state_ = LocalizerState::kIdle;
  resetMonitor();
  typical_ = SlowAverage();
  last_ = LocalizerUpdate();
}

std::vector<Eigen::Vector2d> GraphLocalizer::thin(const std::vector<Eigen::Vector2d>& points, size_t n) const {
  if (points.size() <= n) return points;
  std::vector<Eigen::Vector2d> out;
  out.reserve(n);
  for (size_t k = 0; k < n; ++k) out.push_back(points[k * points.size() / n]);
  return out;
}

std::vector<MatchTarget> GraphLocalizer::frozenTargets(const Pose2& pose) const {
  std::vector<MatchTarget> targets;
  if (config_.match_fused_submaps) {
    targets.push_back({&map_->merged(), 1.0});
  } else {
    for (const FrozenSubmap* s : map_->submapsNear(pose.translation(), config_.max_submaps_to_match))
      targets.push_back({s->grid.get(), 1.0});
  }
  return targets;
}

ScanMatch GraphLocalizer::matchScan(const Pose2& start, const std::vector<Eigen::Vector2d>& points,
                                    const std::vector<MatchTarget>& targets) const {
  std::vector<ScanLine> lines;
  if (config_.ceres.line_weight > 0.0) lines = extractScanLines(points, config_.lines);
  return ceres_.match(start, start, points, targets, &lines, &map_->merged());
}

double GraphLocalizer::trackingScore(const Pose2& pose, const std::vector<Eigen::Vector2d>& points) const {
  if (points.empty()) return 0.0;
  size_t inliers = 0;
  for (const auto& p : points) inliers += map_->merged().wallDistanceAt(pose * p) < config_.inlier_distance;
  return static_cast<double>(inliers) / points.size();
}

double GraphLocalizer::violationFraction(const Pose2& pose, const std::vector<Eigen::Vector2d>& points) const {
  if (points.empty()) return 0.0;
  // A point is behind a wall when it lies more than violation_distance beyond the known free space and its beam
  // crossed a wall cell on the way: depth beyond the free space, not the matcher's signed distance (that
  // saturates at the truncation, and a pose-graph map's grid knows only a wall's first row, so a point 1 m
  // outside the building read as 2 cm behind a wall), and the crossed wall so that returns from space the map
  // never observed (a room Cartographer's robot did not enter) do not count.
  const MatchingGrid& grid = map_->merged();
  const Eigen::Vector2d origin = pose.translation();
  // A robot that is itself inside a wall or outside the building contradicts the map with its whole scan
  // (and its beams would cross no wall on their way out).
  if (!(grid.depthBeyondFreeAt(origin) <= config_.violation_distance)) return 1.0;
  const double step = 0.5 * grid.resolution();
  size_t beyond = 0;
  for (const auto& p : points) {
    const Eigen::Vector2d end = pose * p;
    if (!(grid.depthBeyondFreeAt(end) > config_.violation_distance)) continue;
    const Eigen::Vector2d ray = end - origin;
    const int steps = static_cast<int>(std::ceil(ray.norm() / step));
    for (int k = 1; k < steps; ++k) {
      if (grid.wallDistanceAt(origin + ray * (static_cast<double>(k) / steps)) == 0.0) {
        ++beyond;
        break;
      }
    }
  }
  return static_cast<double>(beyond) / points.size();
}

GraphLocalizer::Candidate GraphLocalizer::evaluate(const std::vector<Eigen::Vector2d>& points, const Pose2& guess) const {
  Candidate c;
  c.targets = frozenTargets(guess);
  // Refine from the guess (a search's cell-accurate pose, a given pose); a weak prior keeps it there if the
  // scan is degenerate.
  c.match = matchScan(guess, points, c.targets);
  // A refinement that slid far from its guess (along a corridor, into clutter) is not a refinement of it.
  if (!withinMaxCorrection(guess.between(c.match.pose))) return c;
  c.score = trackingScore(c.match.pose, points);
  c.violation = violationFraction(c.match.pose, points);
  c.merit = c.score - config_.violation_weight * c.violation;
  return c;
}

bool GraphLocalizer::initialize(double stamp, const std::vector<Eigen::Vector2d>& points, const Pose2& odom,
                                const Pose2& guess, const Acceptance& accept) {
  const Candidate c = evaluate(points, guess);
  if (c.score < config_.lost_score && !(pending_trusted_ && c.violation < config_.max_violation_fraction)) return false;
  if (accept && !accept(c.score, c.violation)) return false;
  commit(stamp, points, odom, c);
  return true;
}

void GraphLocalizer::commit(double stamp, const std::vector<Eigen::Vector2d>& points, const Pose2& odom,
                            const Candidate& c) {
  const ScanMatch& m = c.match;
  const std::vector<MatchTarget>& targets = c.targets;
  const double score = c.score, violation = c.violation;
  window_.clear();
  local_submap_.clear();
  WindowNode node;
  node.stamp = stamp;
  node.odom = odom;
  node.pose = m.pose;
  node.points = points;
  node.score = score;
  addScanToScanEdges(&node);  // the window is empty: only the node's own reference for the next nodes
  if (!targets.empty()) {
    const FrozenSubmap* s = map_->submapsNear(m.pose.translation(), 1).front();
    node.constraints.push_back({static_cast<int>(s - map_->submaps().data()), s->global_pose,
                                s->global_pose.inverse() * m.pose, m.information});
  }
  window_.add(std::move(node), nullptr);
  // Start as certain as the match says, but not more than a vague 10 cm / 3 degree prior allows.
  const Eigen::Matrix3d vague = Eigen::Vector3d(1.0 / 0.01, 1.0 / 0.01, 1.0 / 0.0025).asDiagonal();
  window_.setAnchorCovariance((m.information + vague).inverse());
  state_ = LocalizerState::kTracking;
  resetMonitor();
  pending_pose_.reset();
  global_ = false;
  last_.state = state_;
  last_.has_pose = true;
  last_.new_node = true;
  last_.pose = m.pose;
  last_.score = score;
  last_.violation = violation;
  last_.covariance = (m.information + vague).inverse() + mapCovariance(m.information);
}

Eigen::Matrix3d GraphLocalizer::mapCovariance(const Eigen::Matrix3d& information) const {
  Eigen::Matrix3d out = Eigen::Matrix3d::Zero();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(information.topLeftCorner<2, 2>());
  const double best = es.eigenvalues().maxCoeff();
  // A direction that fewer of the scan's walls constrain depends more on each of them: the map's error there
  // grows as the information falls (sigma^2 x best / lambda), down to map_constrained_ratio; below that the
  // direction counts as unconstrained (the window's odometry-driven uncertainty is what holds there).
  for (int k = 0; k < 2 && best > 0.0; ++k) {
    const double lambda = es.eigenvalues()(k);
    if (lambda >= config_.map_constrained_ratio * best)
      out.topLeftCorner<2, 2>() += config_.map_sigma * config_.map_sigma * (best / lambda) * es.eigenvectors().col(k) *
                                   es.eigenvectors().col(k).transpose();
  }
  if (information(2, 2) > 0.0) out(2, 2) += config_.map_sigma_yaw * config_.map_sigma_yaw;
  return out;
}

bool GraphLocalizer::withinMaxCorrection(const Pose2& correction) const {
  return std::hypot(correction.x, correction.y) <= config_.max_correction_translation &&
         std::abs(correction.yaw) <= config_.max_correction_rotation;
}

void GraphLocalizer::addScanToScanEdges(WindowNode* node) const {
  if (config_.scan_to_scan_matches <= 0) return;
  node->reference = std::make_shared<const ScanReference>(node->points, config_.scan_to_scan);
  const auto& nodes = window_.nodes();
  size_t back = 1;
  for (int k = 0; k < config_.scan_to_scan_matches; ++k, back *= static_cast<size_t>(std::max(2, config_.scan_to_scan_stride))) {
    if (back > nodes.size()) break;
    const WindowNode& ref = nodes[nodes.size() - back];
    if (!ref.reference) continue;
    // From the odometry (independent of the map match), kept only near it: a scan pair that slid along a
    // corridor or onto a person is not an edge.
    const Pose2 guess = ref.odom.between(node->odom);
    const ScanToScanMatch m = ref.reference->match(node->points, guess);
    if (!m.ok) continue;
    const Pose2 d = guess.between(m.relative);
    if (!withinMaxCorrection(d)) continue;
    node->relative.push_back({static_cast<int>(back), m.relative, m.information});
  }
}

std::optional<GraphLocalizer::Candidate> GraphLocalizer::search(double stamp, const std::vector<Eigen::Vector2d>& points,
                                                                bool global, const Pose2& center, double linear,
                                                                double angular, const Acceptance& accept) {
  last_search_stamp_ = stamp;
  const std::vector<Eigen::Vector2d> few = thin(points, static_cast<size_t>(config_.search_max_points));
  const CorrelativeMatch c = global ? search_.matchGlobal(few) : search_.match(center, linear, angular, few, config_.search.min_score);
  if (!c.found) return std::nullopt;
  // A search result must be physically possible, whoever asked: hardly any of its scan behind the map's walls.
  const Acceptance possible = [this](double, double violation) { return violation < config_.max_violation_fraction; };
  const Acceptance& ok = accept ? accept : possible;
  Candidate there = evaluate(points, c.pose);
  if (there.score < config_.lost_score || !ok(there.score, there.violation)) return std::nullopt;
  if (!global) {
    // Around a given pose the search finds the best of the window, which along a corridor's axis or among
    // look-alike rooms is anywhere: the given pose itself, refined, stays unless the search's pose is clearly
    // better (search_margin in the tracking score).
    Candidate here = evaluate(points, center);
    if (here.score >= config_.lost_score && ok(here.score, here.violation) &&
        there.merit < here.merit + config_.search_margin)
      return here;
  }
  return there;
}

bool GraphLocalizer::trySearch(double stamp, const std::vector<Eigen::Vector2d>& points, const Pose2& odom, bool global,
                               const Pose2& center, double linear, double angular, const Acceptance& accept) {
  const std::optional<Candidate> c = search(stamp, points, global, center, linear, angular, accept);
  if (!c) return false;
  commit(stamp, points, odom, *c);
  return true;
}

LocalizerUpdate GraphLocalizer::addScan(double stamp, const std::vector<Eigen::Vector2d>& points, const Pose2& odom) {
  LocalizerUpdate& u = last_;
  u.event.clear();
  u.new_node = false;
  if (points.empty()) {
    u.event = "empty scan";
    u.state = state_;
    return u;
  }

  if (state_ == LocalizerState::kIdle) {
    u.state = state_;
    return u;
  }

  if (state_ == LocalizerState::kInitializing) {
    bool ok = false;
    if (pending_pose_) {
      // The given pose holds at its odometry pose if given, else at the first scan after it; it is carried along
      // with odometry from there.
      if (pending_since_ < 0.0) {
        if (!pending_odom_) pending_odom_ = odom;
        pending_since_ = stamp;
      }
      const Pose2 guess = *pending_pose_ * pending_odom_->between(odom);
      ok = pending_search_ ? trySearch(stamp, points, odom, false, guess, config_.search.linear_search_window,
                                       config_.search.angular_search_window)
                           : initialize(stamp, points, odom, guess);
      // A search that finds nothing convincing (clutter hides the walls): take the given pose, refined by
      // Ceres, rather than wait while the robot drives on. A user's pose as is; GMCL's hand-off (it may be a
      // look-alike) only where it is physically possible: hardly any of the scan behind the map's walls.
      if (!ok && pending_search_ && stamp - pending_since_ >= config_.initial_search_timeout) {
        if (pending_trusted_) {
          ok = initialize(stamp, points, odom, guess);
        } else {
          ok = initialize(stamp, points, odom, guess, [this](double, double violation) {
            return violation < config_.handoff_max_violation_fraction;
          });
        }
      }
    } else if (global_ && stamp - last_search_stamp_ >= config_.relocalization_period) {
      ok = trySearch(stamp, points, odom, true, Pose2(), 0.0, 0.0);
    }
    u.state = state_;
    if (ok) u.event = "initialized";
    return u;
  }

  // Tracking or lost: predict with odometry from the newest node.
  const WindowNode& newest = window_.newest();
  const Pose2 prediction = newest.pose * newest.odom.between(odom);
  const Pose2 moved = newest.odom.between(odom);
  const bool due = stamp - newest.stamp >= config_.motion_filter_max_time_seconds ||
                   std::hypot(moved.x, moved.y) >= config_.motion_filter_max_distance_meters ||
                   std::abs(moved.yaw) >= config_.motion_filter_max_angle_radians;
  u.pose = prediction;
  u.has_pose = true;
  if (!due) {
    u.state = state_;
    return u;
  }

  std::vector<MatchTarget> targets = frozenTargets(prediction);
  const auto near = map_->submapsNear(prediction.translation(), 1);
  if (config_.use_local_submap && local_submap_.grid())
    targets.push_back({local_submap_.grid(), config_.local_submap_weight});
  const ScanMatch m = matchScan(prediction, points, targets);

  WindowNode node;
  node.stamp = stamp;
  node.odom = odom;
  node.points = points;
  const Pose2 correction = prediction.between(m.pose);
  const bool plausible = withinMaxCorrection(correction);
  node.pose = plausible ? m.pose : prediction;
  if (plausible && !near.empty()) {
    const FrozenSubmap* s = near.front();
    node.constraints.push_back({static_cast<int>(s - map_->submaps().data()), s->global_pose,
                                s->global_pose.inverse() * m.pose, m.information});
  }
  addScanToScanEdges(&node);
  WindowNode evicted;
  if (window_.add(std::move(node), &evicted) && config_.use_local_submap) local_submap_.insert(evicted.pose, evicted.points);
  u.covariance = window_.optimize();
  if (plausible) u.covariance += mapCovariance(m.information);
  const WindowNode& now = window_.newest();
  u.pose = now.pose;
  u.new_node = true;
  u.score = trackingScore(now.pose, points);
  u.violation = violationFraction(now.pose, points);
  u.lines_near_walls = m.lines_near_walls;
  u.lines_used = m.lines_used;

  // Tracking monitor: the score is judged against what is typical here (clutter lowers it everywhere), with
  // an absolute floor.
  const double threshold = std::max(config_.lost_score, config_.lost_score_relative * typical_.value);
  if (u.score >= threshold && state_ == LocalizerState::kTracking) {
    typical_.add(stamp, u.score, config_.typical_score_time_constant);
  }
  const bool contradicted_now = u.violation >= config_.lost_min_violation;
  if (u.score < threshold) {
    if (below_since_ < 0.0) below_since_ = stamp, contradicting_nodes_ = 0;
    contradicting_nodes_ += contradicted_now;
  } else {
    below_since_ = -1.0;
  }
  violation_.add(stamp, u.violation, config_.lost_violation_time_constant);
  lines_near_.add(stamp, u.lines_near_walls, config_.lost_line_time_constant);
  lines_used_.add(stamp, u.lines_used, config_.lost_line_time_constant);
  // Judged once the averages span a time constant: their plain mean over a shorter start is noisier than the
  // average they settle to (TST S3-1, heavy clutter at the true pose: 0.15 two seconds in, 0.3-0.8 later).
  const bool judged_by_lines = lines_near_.value >= std::max(1e-9, config_.lost_line_min_near_walls) &&
                               stamp - lines_near_.first >= config_.lost_line_time_constant;
  u.line_agreement = judged_by_lines ? lines_used_.value / lines_near_.value : 1.0;
  const bool lines_disagree = config_.lost_line_agreement > 0.0 && u.line_agreement < config_.lost_line_agreement;
  // Lost: a low score that the scan contradicts (points behind walls), or that lasts unexplained; or a scan
  // that stays behind walls, or whose lines cross the walls, whatever the score.
  const bool contradicted = contradicting_nodes_ >= config_.lost_min_contradicting_nodes;
  const bool low = below_since_ >= 0.0 && stamp - below_since_ > config_.lost_timeout &&
                   (contradicted || stamp - below_since_ > config_.lost_timeout_unexplained);
  const bool behind_walls = config_.lost_violation > 0.0 && violation_.value >= config_.lost_violation;
  if (state_ == LocalizerState::kTracking && (low || behind_walls || lines_disagree)) {
    state_ = LocalizerState::kLost;
    lost_since_ = stamp;
    lost_by_contradiction_ = !low;
    u.event = "lost";
    char why[160];
    if (low)
      std::snprintf(why, sizeof(why), "score %.2f below %.2f for %.1f s%s", u.score, threshold, stamp - below_since_,
                    contradicted ? ", scan behind the map's walls" : "");
    else if (lines_disagree)
      std::snprintf(why, sizeof(why), "the scan's lines cross the map's walls (agreement %.2f < %.2f)", u.line_agreement,
                    config_.lost_line_agreement);
    else
      std::snprintf(why, sizeof(why), "%.0f %% of the scan behind the map's walls (average)", 100.0 * violation_.value);
    u.detail = why;
  } else if (state_ == LocalizerState::kLost) {
    const bool clean = !lost_by_contradiction_ || (violation_.value < config_.lost_min_violation && !lines_disagree);
    // A candidate must look like tracking (score above the lost threshold, hardly any of the scan behind
    // walls) and be clearly better than where the robot is believed to be: in a room whose walls furniture
    // hides, the true pose scores low too, and a look-alike pose elsewhere can beat it by a little.
    const double current_score = u.score, current_violation = u.violation;
    const Acceptance accept = [&](double score, double violation) {
      return score >= threshold && violation < config_.max_violation_fraction &&
             score >= current_score + config_.relocalization_margin;
    };
    const Pose2 tracked = now.pose;  // copied: taking a candidate replaces the window
    if (below_since_ < 0.0 && !contradicted_now && clean) {
      state_ = LocalizerState::kTracking;
      relocalization_.reset();
      u.event = "recovered";
    } else if (relocalization_) {
      // Confirming a candidate: carried by odometry to this scan, refined, it must pass again.
      PendingRelocalization& r = *relocalization_;
      const Candidate c = evaluate(points, r.pose * r.odom.between(odom));
      char why[240];
      // (accept's threshold is at least lost_score; a refinement that slid away scores 0, all behind walls)
      if (accept(c.score, c.violation)) {
        r.pose = c.match.pose;
        r.odom = odom;
        ++r.nodes;
        if (stamp - r.since >= config_.relocalization_confirm_time) {
          std::snprintf(why, sizeof(why), "; confirmed over %d nodes, %.1f s (now %.2f against %.2f)", r.nodes,
                        stamp - r.since, c.score, current_score);
          const std::string detail =
              describeJump(r.global, r.score, r.tracked_score, r.tracked_violation, r.from, c.match.pose) + why;
          commit(stamp, points, odom, c);  // drops the candidate (resetMonitor)
          u.event = "relocalized";
          u.detail = detail;
        }
      } else {
        std::snprintf(why, sizeof(why),
                      "relocalization candidate not confirmed after %d nodes, %.1f s: it scores %.2f with %.0f %% of the "
                      "scan behind walls, the tracked pose %.2f",
                      r.nodes, stamp - r.since, c.score, 100.0 * c.violation, current_score);
        relocalization_.reset();
        u.event = "candidate rejected";
        u.detail = why;
      }
    } else if (stamp - last_search_stamp_ >= config_.relocalization_period &&
               (u.violation >= config_.max_violation_fraction || lines_disagree)) {
      // Only a scan that contradicts the tracked pose (beams through the map's walls, lines across them) moves
      // it: around the last pose first, the whole map once lost for long. While the tracked pose stays
      // physically possible (the map just hidden, by furniture in a room whose walls moved or by a ring of
      // clutter), it stays, lost, carried by odometry and the match: such a scan fits elsewhere too (a box of
      // clutter scores 0.7 in any room of its size; the duplex's S3-2 was relocalized 5 m and 90 degrees off so),
      // and a robot that was carried off sees through the walls of where it is believed to be.
      const bool global = stamp - lost_since_ > config_.lost_global_after;
      const std::optional<Candidate> c =
          search(stamp, points, global, tracked, 2.0 * config_.search.linear_search_window, M_PI / 2, accept);
      if (c) {
        PendingRelocalization r;
        r.pose = c->match.pose;
        r.odom = odom;
        r.from = tracked;
        r.since = stamp;
        r.global = global;
        r.score = c->score;
        r.tracked_score = current_score;
        r.tracked_violation = current_violation;
        const std::string detail = describeJump(global, r.score, current_score, current_violation, tracked, r.pose);
        if (config_.relocalization_confirm_time <= 0.0) {
          commit(stamp, points, odom, *c);
          u.event = "relocalized";
        } else {
          relocalization_ = r;
          u.event = "relocalization candidate";
        }
        u.detail = detail;
      }
    }
  }
  u.state = state_;
  return u;
}

}  // namespace graph_localizer
