#include "ogm2pgbm/submap_builder.h"

#include "ogm2pgbm/parallel.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ogm2pgbm {

namespace {

float odds(float p) { return p / (1.0f - p); }
float probabilityFromOdds(float o) { return o / (1.0f + o); }

}  // namespace

LatticeReference LatticeReference::fromMap(const bim_map_server::OccupancyMap& map, double resolution,
                                           const Eigen::Vector2d& lattice_origin, int free_max, int occupied_min) {
  if (!(resolution > 0.0)) throw std::invalid_argument("LatticeReference: the resolution must be > 0");
  LatticeReference r;
  r.resolution_ = resolution;
  r.lattice_origin_ = lattice_origin;
  if (map.empty()) return r;
  const double c = std::cos(map.origin_yaw), s = std::sin(map.origin_yaw);
  auto world = [&](double mx, double my) {  // map-grid metres -> world
    return Eigen::Vector2d(map.origin_x + c * mx - s * my, map.origin_y + s * mx + c * my);
  };
  // The lattice cells under the map's four corners bound it.
  const double w = map.width * map.resolution, h = map.height * map.resolution;
  Eigen::Vector2d lo = world(0, 0), hi = lo;
  for (const Eigen::Vector2d& p : {world(w, 0), world(0, h), world(w, h)}) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  r.x0_ = static_cast<int>(std::floor((lo.x() - lattice_origin.x()) / resolution)) - 1;
  r.y0_ = static_cast<int>(std::floor((lo.y() - lattice_origin.y()) / resolution)) - 1;
  r.nx_ = static_cast<int>(std::floor((hi.x() - lattice_origin.x()) / resolution)) + 2 - r.x0_;
  r.ny_ = static_cast<int>(std::floor((hi.y() - lattice_origin.y()) / resolution)) + 2 - r.y0_;
  r.cls_.assign(static_cast<size_t>(r.nx_) * r.ny_, kUnknown);
  // Every map cell marks the lattice cells under s x s sample points of it: its centre when the lattice is as
  // fine or coarser (each map cell then lies in one lattice cell, exactly so on the map's own lattice), enough
  // points to reach every lattice cell when it is finer.
  const int k = std::max(1, static_cast<int>(std::ceil(map.resolution / resolution - 1e-9)));
  const double inv = 1.0 / resolution;
  for (int y = 0; y < map.height; ++y)
    for (int x = 0; x < map.width; ++x) {
      const int v = map.at(x, y);
      const uint8_t cls = v >= occupied_min ? kWall : (v >= 0 && v <= free_max ? kFree : kUnknown);
      if (cls == kUnknown) continue;
      for (int sy = 0; sy < k; ++sy)
        for (int sx = 0; sx < k; ++sx) {
          const Eigen::Vector2d p = world((x + (sx + 0.5) / k) * map.resolution, (y + (sy + 0.5) / k) * map.resolution);
          const int ix = static_cast<int>(std::floor((p.x() - lattice_origin.x()) * inv)) - r.x0_;
          const int iy = static_cast<int>(std::floor((p.y() - lattice_origin.y()) * inv)) - r.y0_;
          uint8_t& cell = r.cls_[static_cast<size_t>(iy) * r.nx_ + ix];
          cell = std::max(cell, cls);  // wall over free over unknown
        }
    }
  return r;
}

ProbabilityGridBuilder::ProbabilityGridBuilder(double resolution, const Eigen::Vector2d& min_corner,
                                               const Eigen::Vector2d& max_corner, double hit_probability,
                                               double miss_probability, const Eigen::Vector2d& lattice_origin,
                                               const LatticeReference* reference)
    : resolution_(resolution),
      lattice_origin_(lattice_origin),
      hit_odds_(odds(static_cast<float>(hit_probability))),
      miss_odds_(odds(static_cast<float>(miss_probability))),
      hit_p_(static_cast<float>(hit_probability)),
      miss_p_(static_cast<float>(miss_probability)),
      reference_(reference) {
  if (reference_ && (std::abs(reference_->resolution() - resolution) > 1e-12 * resolution ||
                     (reference_->latticeOrigin() - lattice_origin).norm() > 1e-9))
    throw std::invalid_argument("ProbabilityGridBuilder: the reference lies on another lattice");
  const Eigen::Vector2d lo = min_corner - lattice_origin, hi = max_corner - lattice_origin;
  x0_ = static_cast<int>(std::floor(lo.x() / resolution)) - 1;
  y0_ = static_cast<int>(std::floor(lo.y() / resolution)) - 1;
  nx_ = static_cast<int>(std::floor(hi.x() / resolution)) + 2 - x0_;
  ny_ = static_cast<int>(std::floor(hi.y() / resolution)) + 2 - y0_;
  const size_t n = static_cast<size_t>(nx_) * ny_;
  p_.assign(n, 0.0f);
  seen_.assign(reference_ ? 0 : n, 0);  // the once-per-scan stamps of the odds updates
}

void ProbabilityGridBuilder::update(int ix, int iy, bool hit) {
  if (ix < 0 || iy < 0 || ix >= nx_ || iy >= ny_) return;
  const size_t i = static_cast<size_t>(iy) * nx_ + ix;
  const float pmin = 1.0f - kMaxCorrespondenceCost, pmax = 1.0f - kMinCorrespondenceCost;
  if (reference_) {  // touched: the cell states what the reference says (hit or miss alike)
    if (p_[i] == 0.0f) {
      const LatticeReference::Class cls = reference_->at(x0_ + ix, y0_ + iy);
      p_[i] = cls == LatticeReference::kWall ? pmax : cls == LatticeReference::kFree ? pmin : 0.0f;
    }
    return;
  }
  if (seen_[i] == stamp_) return;  // once per scan
  seen_[i] = stamp_;
  if (p_[i] == 0.0f) {
    p_[i] = hit ? hit_p_ : miss_p_;
  } else {
    p_[i] = std::clamp(probabilityFromOdds(odds(p_[i]) * (hit ? hit_odds_ : miss_odds_)), pmin, pmax);
  }
}

void ProbabilityGridBuilder::insert(const RangeData& scan) {
  ++stamp_;
  const double inv = 1.0 / resolution_;
  const double ox = lattice_origin_.x(), oy = lattice_origin_.y();
  auto cellOf = [&](const Eigen::Vector2d& p, int* ix, int* iy) {
    *ix = static_cast<int>(std::floor((p.x() - ox) * inv)) - x0_;
    *iy = static_cast<int>(std::floor((p.y() - oy) * inv)) - y0_;
  };
  // Hits first, so a cell that both ends one beam and is crossed by another counts as hit.
  for (const auto& r : scan.returns) {
    int ix, iy;
    cellOf(r, &ix, &iy);
    update(ix, iy, true);
  }
  // Misses along every beam: exact traversal of the cells between the origin and the end point.
  auto traverse = [&](const Eigen::Vector2d& end, bool include_end) {
    const double gx = (scan.origin.x() - ox) * inv - x0_, gy = (scan.origin.y() - oy) * inv - y0_;
    const double ex = (end.x() - ox) * inv - x0_, ey = (end.y() - oy) * inv - y0_;
    int cx = static_cast<int>(std::floor(gx)), cy = static_cast<int>(std::floor(gy));
    const int tx = static_cast<int>(std::floor(ex)), ty = static_cast<int>(std::floor(ey));
    const double dx = ex - gx, dy = ey - gy;
    const int sx = dx > 0 ? 1 : -1, sy = dy > 0 ? 1 : -1;
    const double inf = 1e30;
    const double tdx = dx != 0 ? std::abs(1.0 / dx) : inf, tdy = dy != 0 ? std::abs(1.0 / dy) : inf;
    double tmx = dx != 0 ? (dx > 0 ? (cx + 1 - gx) : (gx - cx)) * tdx : inf;
    double tmy = dy != 0 ? (dy > 0 ? (cy + 1 - gy) : (gy - cy)) * tdy : inf;
    const int max_steps = std::abs(tx - cx) + std::abs(ty - cy);
    for (int s = 0; s <= max_steps; ++s) {
      const bool at_end = cx == tx && cy == ty;
      if (at_end && !include_end) break;
      update(cx, cy, false);
      if (at_end) break;
      if (tmx < tmy) {
        tmx += tdx;
        cx += sx;
      } else {
        tmy += tdy;
        cy += sy;
      }
    }
  };
  for (const auto& r : scan.returns) traverse(r, false);
  for (const auto& m : scan.misses) traverse(m, true);
}

SubmapGrid ProbabilityGridBuilder::finish() const {
  int min_x = nx_, min_y = ny_, max_x = -1, max_y = -1;
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix)
      if (p_[static_cast<size_t>(iy) * nx_ + ix] > 0.0f) {
        min_x = std::min(min_x, ix);
        max_x = std::max(max_x, ix);
        min_y = std::min(min_y, iy);
        max_y = std::max(max_y, iy);
      }
  SubmapGrid g;
  g.resolution = resolution_;
  if (max_x < 0) return g;
  // Cartographer's layout: `max` is the corner with the largest x and y; x_idx runs along -y, y_idx along -x.
  g.max_x = lattice_origin_.x() + (x0_ + max_x + 1) * resolution_;
  g.max_y = lattice_origin_.y() + (y0_ + max_y + 1) * resolution_;
  g.num_x_cells = max_y - min_y + 1;
  g.num_y_cells = max_x - min_x + 1;
  g.cells.assign(static_cast<size_t>(g.num_x_cells) * g.num_y_cells, kUnknownCell);
  for (int iy = min_y; iy <= max_y; ++iy)
    for (int ix = min_x; ix <= max_x; ++ix) {
      const float p = p_[static_cast<size_t>(iy) * nx_ + ix];
      if (p <= 0.0f) continue;
      const int x_idx = max_y - iy;
      const int y_idx = max_x - ix;
      g.cells[static_cast<size_t>(g.num_x_cells) * y_idx + x_idx] = correspondenceCostToValue(1.0f - p);
    }
  g.known_min_x = 0;
  g.known_min_y = 0;
  g.known_max_x = g.num_x_cells - 1;
  g.known_max_y = g.num_y_cells - 1;
  return g;
}

std::vector<std::pair<size_t, size_t>> SubmapBuilder::submapRanges(size_t offset, size_t count) const {
  std::vector<std::pair<size_t, size_t>> out;
  const size_t n = static_cast<size_t>(std::max(1, options_.num_range_data));
  for (size_t k = 0; k * n < count; ++k) {
    const size_t first = k * n, last = std::min(count, first + 2 * n);
    // A tail submap contained in its predecessor adds nothing (Cartographer would leave it unfinished).
    if (k > 0 && (k - 1) * n + 2 * n >= count) break;
    out.emplace_back(offset + first, offset + last);
  }
  return out;
}

PoseGraphMap SubmapBuilder::build(const SubmapBuildInput& in) const {
  const size_t n = in.poses.size();
  if (in.scans.size() != n || in.node_points.size() != n || in.timestamps.size() != n)
    throw std::invalid_argument("SubmapBuilder: poses, scans, node points and timestamps differ in count");
  PoseGraphMap map;
  for (size_t i = 0; i < n; ++i) {
    TrajectoryNode node;
    node.id = {0, static_cast<int>(i)};
    node.timestamp = in.timestamps[i];
    node.local_pose = node.global_pose = Rigid3::from2D(in.poses[i].x, in.poses[i].y, in.poses[i].yaw);
    node.points = in.node_points[i];
    map.nodes.push_back(std::move(node));
  }
  std::vector<size_t> starts = in.segment_starts;
  if (starts.empty() || starts.front() != 0) starts.insert(starts.begin(), 0);
  starts.push_back(n);
  std::vector<std::pair<size_t, size_t>> ranges;
  for (size_t s = 0; s + 1 < starts.size(); ++s)
    if (starts[s + 1] > starts[s])
      for (const auto& r : submapRanges(starts[s], starts[s + 1] - starts[s])) ranges.push_back(r);

  const bool known = options_.grid_model == GridModel::kKnown;
  if (known && !in.reference)
    throw std::invalid_argument("SubmapBuilder: the known-cells grid model needs a reference map (SubmapBuildInput::reference)");
  // Checked here, not only by each grid builder: those run on worker threads.
  if (known && (std::abs(in.reference->resolution() - options_.resolution) > 1e-12 * options_.resolution ||
                (in.reference->latticeOrigin() - options_.lattice_origin).norm() > 1e-9))
    throw std::invalid_argument("SubmapBuilder: the reference map lies on another lattice than the submaps");
  map.submaps.resize(ranges.size());
  parallelFor(ranges.size(), threads_, [&](size_t k) {
    const auto [first, last] = ranges[k];
    Eigen::Vector2d lo = in.scans[first].origin, hi = lo;
    for (size_t i = first; i < last; ++i) {
      lo = lo.cwiseMin(in.scans[i].origin);
      hi = hi.cwiseMax(in.scans[i].origin);
      for (const auto& p : in.scans[i].returns) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
      for (const auto& p : in.scans[i].misses) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    }
    ProbabilityGridBuilder grid(options_.resolution, lo, hi, options_.hit_probability, options_.miss_probability,
                                options_.lattice_origin, known ? in.reference : nullptr);
    for (size_t i = first; i < last; ++i) grid.insert(in.scans[i]);
    Submap& submap = map.submaps[k];
    submap.id = {0, static_cast<int>(k)};
    // Like Cartographer: the submap frame sits at the first scan's origin, axis-aligned with the map;
    // the grid is expressed in the trajectory frame, which here is the map frame itself.
    submap.local_pose = submap.global_pose =
        Rigid3::from2D(in.scans[first].origin.x(), in.scans[first].origin.y(), 0.0);
    submap.num_range_data = static_cast<int>(last - first);
    submap.finished = true;
    submap.grid = grid.finish();
  });
  for (size_t k = 0; k < ranges.size(); ++k) {
    const Rigid3 inv = map.submaps[k].local_pose.inverse();
    for (size_t i = ranges[k].first; i < ranges[k].second; ++i) {
      Constraint c;
      c.submap_id = map.submaps[k].id;
      c.node_id = map.nodes[i].id;
      c.relative_pose = inv * map.nodes[i].local_pose;
      c.tag = Constraint::Tag::kIntraSubmap;
      c.translation_weight = options_.translation_weight;
      c.rotation_weight = options_.rotation_weight;
      map.constraints.push_back(c);
    }
  }
  return map;
}

}  // namespace ogm2pgbm
