#include "gmcl_handoff/place_tracker.h"

#include <mrpt/math/wrap2pi.h>
#include <mrpt/poses/CPose2D.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>
#include <unordered_map>

namespace gmcl_handoff {

using mrpt::math::TPose2D;

namespace {

TPose2D compose(const TPose2D& a, const TPose2D& b) {
  return (mrpt::poses::CPose2D(a) + mrpt::poses::CPose2D(b)).asTPose();
}

// A mode of the particle set: its best particle stands for it.
struct Mode {
  size_t seed;        // particle index
  int place = -1;     // the place it lies at, or -1: a candidate for a new place
};

// Seeds of the modes whose raw weight trails the best particle's by more than this many log_ratios are not
// fitted: a particle's pose is at most a few tenths of a metre from its mode's peak (the filter's motion
// samples), which costs it a few log_ratios at most.
constexpr double kCandidateGapRatios = 3.0;
// Refuted places remembered (the latest); a place is ruled out once, not every time particles return to it.
constexpr size_t kMaxRefuted = 64;

}  // namespace

void PlaceTracker::reset() {
  places_.clear();
  refuted_places_.clear();
  fresh_ = true;
  refuted_ = 0;
}

bool PlaceTracker::samePlace(const TPose2D& a, const TPose2D& b) const {
  return std::hypot(a.x - b.x, a.y - b.y) < config_.separation_xy &&
         std::abs(mrpt::math::wrapToPi(a.phi - b.phi)) < config_.separation_yaw;
}

int PlaceTracker::placeAt(const TPose2D& pose) const {
  int best = -1;
  double best_d = 0.0;
  for (size_t i = 0; i < places_.size(); ++i) {
    if (!samePlace(pose, places_[i].pose)) continue;
    const double d = std::hypot(pose.x - places_[i].pose.x, pose.y - places_[i].pose.y);
    if (best < 0 || d < best_d) best = static_cast<int>(i), best_d = d;
  }
  return best;
}

double PlaceTracker::logRatio() const {
  if (places_.size() < 2) return std::numeric_limits<double>::infinity();
  return places_[0].evidence - places_[1].evidence;
}

double PlaceTracker::fit(TPose2D* pose, double at_pose, const LogLikelihood& log_likelihood,
                         size_t* evaluations) const {
  // Pattern search: the best of the six axis steps while it improves, then half the steps; from 0.1 m /
  // 0.05 rad down to 1.25 cm / 0.36 deg (the fit is a few centimetres, the filter's own spread).
  double best = at_pose;
  double step_xy = 0.1, step_yaw = 0.05;
  for (int level = 0; level < 4; ++level, step_xy *= 0.5, step_yaw *= 0.5) {
    for (int iteration = 0; iteration < 6; ++iteration) {
      const TPose2D steps[6] = {{step_xy, 0, 0}, {-step_xy, 0, 0}, {0, step_xy, 0},
                                {0, -step_xy, 0}, {0, 0, step_yaw}, {0, 0, -step_yaw}};
      TPose2D best_pose = *pose;
      double best_step = best;
      for (const TPose2D& s : steps) {
        const TPose2D c(pose->x + s.x, pose->y + s.y, mrpt::math::wrapToPi(pose->phi + s.phi));
        const double l = log_likelihood(c);
        ++*evaluations;
        if (l > best_step) best_step = l, best_pose = c;
      }
      if (!(best_step > best)) break;
      best = best_step;
      *pose = best_pose;
    }
  }
  return best;
}

size_t PlaceTracker::update(const TPose2D& delta, const std::vector<TPose2D>& poses,
                            const std::vector<double>& log_weights, const LogLikelihood& log_likelihood,
                            const PastLogLikelihood& past_log_likelihood, size_t past_available) {
  size_t evaluations = 0;
  const size_t n = std::min(poses.size(), log_weights.size());
  // 1. The places move with the odometry, and so do those the scans ruled out.
  for (Place& p : places_) p.pose = compose(p.pose, delta), p.in_particles = false;
  for (Place& p : refuted_places_) p.pose = compose(p.pose, delta);

  // 2. The particle set's modes, best particle first: a particle starts a mode unless it lies at the best
  //    particle of one (a hash grid of separation-sized cells finds those).
  const size_t budget = static_cast<size_t>(std::max(0, config_.candidates) * (fresh_ ? 8 : 1));
  std::vector<size_t> order;
  order.reserve(n);
  double max_w = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i)
    if (std::isfinite(log_weights[i])) order.push_back(i), max_w = std::max(max_w, log_weights[i]);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return log_weights[a] > log_weights[b]; });
  std::vector<Mode> modes;
  std::unordered_map<int64_t, std::vector<size_t>> grid;  // cell -> modes whose seed lies in it
  const double cell = config_.separation_xy;
  auto key = [](int64_t ix, int64_t iy) {  // shifted as unsigned: a negative cell index is no undefined shift
    return static_cast<int64_t>((static_cast<uint64_t>(ix) << 32) ^ (static_cast<uint64_t>(iy) & 0xffffffffull));
  };
  size_t candidates = 0;
  for (size_t i : order) {
    const TPose2D& p = poses[i];
    const int64_t ix = static_cast<int64_t>(std::floor(p.x / cell)), iy = static_cast<int64_t>(std::floor(p.y / cell));
    bool member = false;
    for (int64_t dx = -1; dx <= 1 && !member; ++dx)
      for (int64_t dy = -1; dy <= 1 && !member; ++dy) {
        auto it = grid.find(key(ix + dx, iy + dy));
        if (it == grid.end()) continue;
        for (size_t m : it->second)
          if (samePlace(p, poses[modes[m].seed])) {
            member = true;
            break;
          }
      }
    if (member) continue;
    Mode mode{i, placeAt(p)};
    if (mode.place < 0) {
      // A candidate for a new place, within the budget and not hopelessly behind the best particle.
      if (candidates >= budget || log_weights[i] < max_w - kCandidateGapRatios * config_.log_ratio) continue;
      ++candidates;
    }
    grid[key(ix, iy)].push_back(modes.size());
    modes.push_back(mode);
  }

  // 3. Each place is fitted to the scan from where the odometry carried it. (Not from the particles: a place
  //    the particles sit at would be fitted from more starts than one they left, and their evidence would
  //    part for that alone.)
  for (const Mode& m : modes)
    if (m.place >= 0) places_[m.place].in_particles = true;
  std::vector<double> at_start(places_.size());
  for (size_t k = 0; k < places_.size(); ++k) at_start[k] = log_likelihood(places_[k].pose), ++evaluations;
  // Evidence is kept relative to the best place (0 before this scan).
  double best = -std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < places_.size(); ++k) {
    Place& p = places_[k];
    p.last_log_likelihood = fit(&p.pose, at_start[k], log_likelihood, &evaluations);
    p.evidence += p.last_log_likelihood;
    ++p.updates;
    p.trail.emplace_back(p.pose, p.last_log_likelihood);
    while (p.trail.size() > static_cast<size_t>(std::max(0, config_.history)) + 1) p.trail.pop_front();
    best = std::max(best, p.evidence);
  }
  const Place* reference = nullptr;  // the best place: its fitted path carries a new place back in time
  for (const Place& p : places_)
    if (!reference || p.evidence > reference->evidence) reference = &p;

  // 4. New places from the modes that lie at none, fitted the same way. A place found now has no evidence of
  //    its own yet: it is judged on the recent scans (below); a place the scans already ruled out starts
  //    where it was dropped (particles returning to it are no new evidence: they follow their own weights,
  //    and would bring it back again and again).
  std::vector<Place> found;
  for (const Mode& m : modes) {
    if (m.place >= 0) continue;
    Place c;
    c.pose = poses[m.seed];
    const double l0 = log_likelihood(c.pose);
    ++evaluations;
    c.last_log_likelihood = fit(&c.pose, l0, log_likelihood, &evaluations);
    if (!std::isfinite(c.last_log_likelihood)) continue;
    bool known = false;
    for (const Place& p : places_) known = known || samePlace(c.pose, p.pose);
    for (Place& f : found)
      if (samePlace(c.pose, f.pose)) {
        known = true;
        if (c.last_log_likelihood > f.last_log_likelihood) f.pose = c.pose, f.last_log_likelihood = c.last_log_likelihood;
      }
    if (known) continue;
    c.in_particles = true;
    c.updates = 1;
    found.push_back(c);
  }
  for (Place& c : found) {
    // Judged on the scans of the last place_history updates: carried back along the best place's fitted
    // path (the robot's motion, as the scans corrected it), level with the best place before them.
    c.trail.clear();
    double start = 0.0, own = 0.0;
    if (reference) {
      const size_t n = std::min({past_available, reference->trail.size() - 1, static_cast<size_t>(std::max(0, config_.history))});
      const TPose2D now_inv = (mrpt::poses::CPose2D() - mrpt::poses::CPose2D(reference->trail.back().first)).asTPose();
      double theirs = 0.0;
      for (size_t j = n; j >= 1; --j) {
        const auto& [then, l_then] = reference->trail[reference->trail.size() - 1 - j];
        const TPose2D pose = compose(c.pose, compose(now_inv, then));
        const double l = past_log_likelihood ? past_log_likelihood(j, pose) : l_then;
        ++evaluations;
        c.trail.emplace_back(pose, l);
        own += l, theirs += l_then;
      }
      start = reference->evidence - reference->last_log_likelihood - theirs;
    }
    c.trail.emplace_back(c.pose, c.last_log_likelihood);
    c.evidence = start + own + c.last_log_likelihood;
    // A place the scans already ruled out starts no better than where it was dropped (relative to the best).
    for (const Place& r : refuted_places_)
      if (samePlace(c.pose, r.pose)) c.evidence = std::min(c.evidence, r.evidence + c.last_log_likelihood);
    best = std::max(best, c.evidence);
  }
  for (Place& c : found)
    if (c.evidence >= best - config_.log_ratio) places_.push_back(c);
  fresh_ = false;

  // 5. Places that the fits moved onto one another are one (the better evidence stays); then best first,
  //    evidence relative to the best, and the places the scans have told apart dropped.
  std::sort(places_.begin(), places_.end(), [](const Place& a, const Place& b) { return a.evidence > b.evidence; });
  std::vector<Place> kept;
  for (const Place& p : places_) {
    bool dup = false;
    for (Place& k : kept)
      if (samePlace(p.pose, k.pose)) {
        dup = true;
        k.in_particles = k.in_particles || p.in_particles;
      }
    if (!dup) kept.push_back(p);
  }
  places_.swap(kept);
  if (!places_.empty()) {
    const double top = places_.front().evidence;
    for (Place& p : places_) p.evidence -= top;
  }
  for (auto it = places_.begin(); it != places_.end();) {
    if (it->evidence >= -config_.log_ratio) {
      ++it;
      continue;
    }
    ++refuted_;
    refuted_places_.push_back(*it);
    it = places_.erase(it);
  }
  if (refuted_places_.size() > kMaxRefuted)
    refuted_places_.erase(refuted_places_.begin(), refuted_places_.end() - kMaxRefuted);
  if (places_.size() > static_cast<size_t>(std::max(1, config_.max_places))) places_.resize(std::max(1, config_.max_places));
  return evaluations;
}

}  // namespace gmcl_handoff
