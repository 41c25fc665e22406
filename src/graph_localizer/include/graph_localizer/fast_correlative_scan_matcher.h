// Finds a scan's pose in a map by exhaustive branch-and-bound search over a window (Olson's correlative scan
// matching with precomputed max grids, as Cartographer's FastCorrelativeScanMatcher2D). Deterministic.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "graph_localizer/matching_grid.h"
#include "graph_localizer/pose2.h"

namespace graph_localizer {

struct FastCorrelativeScanMatcherOptions {
  int branch_and_bound_depth = 7;       // levels of max grids: coarsest cells are 2^(depth-1) map cells wide
  double linear_search_window = 1.0;    // half width [m] of a local search (hand-off, /initialpose)
  double angular_search_window = 0.35;  // half width [rad] of a local search
  double min_score = 0.5;               // local search: best candidate must score at least this
  double global_localization_min_score = 0.6;
};

struct CorrelativeMatch {
  Pose2 pose;
  double score = 0.0;  // mean hit likelihood of the scan points, 0..1
  bool found = false;
};

class FastCorrelativeScanMatcher {
 public:
  FastCorrelativeScanMatcher(const MatchingGrid& grid, const FastCorrelativeScanMatcherOptions& options);

  // Search within the options' windows around `center`.
  CorrelativeMatch matchLocal(const Pose2& center, const std::vector<Eigen::Vector2d>& points) const;
  // Search the whole map at all headings.
  CorrelativeMatch matchGlobal(const std::vector<Eigen::Vector2d>& points) const;
  // Search a given window; `min_score` prunes (the result is the best above it, if any).
  CorrelativeMatch match(const Pose2& center, double linear_window, double angular_window,
                         const std::vector<Eigen::Vector2d>& points, double min_score) const;
  // Mean likelihood of the points at one pose (the score the search maximizes).
  double score(const Pose2& pose, const std::vector<Eigen::Vector2d>& points) const;

 private:
  struct Candidate {
    int angle_index;
    int x, y;  // offset in cells at level 0
    double score;
  };
  double scoreCandidate(int level, const std::vector<Eigen::Vector2i>& cells, int x, int y) const;
  void search(int level, std::vector<Candidate>& candidates, const std::vector<std::vector<Eigen::Vector2i>>& rotated,
              CorrelativeMatch* best, const Candidate** best_candidate, double* best_score,
              std::vector<Candidate>* storage) const;

  const MatchingGrid& grid_;
  FastCorrelativeScanMatcherOptions options_;
  int pad_;            // cells of zero padding around the grid in every level
  int width_, height_; // padded size
  std::vector<std::vector<float>> levels_;  // levels_[k]: max over [x, x+2^k) x [y, y+2^k)
};

}  // namespace graph_localizer
