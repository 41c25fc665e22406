#include "gmcl_handoff/energy_map.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <thread>

#include <mrpt/math/wrap2pi.h>

#include "ogm2pgbm/parallel.h"

namespace gmcl_handoff {

namespace {

struct Bounds {
  double x0 = 0.0, y0 = 0.0, x1 = 0.0, y1 = 0.0;
};

// World bounding box of the grid (origin_yaw honoured).
Bounds worldBounds(const bim_map_server::OccupancyMap& map) {
  const double w = map.width * map.resolution, h = map.height * map.resolution;
  const double c = std::cos(map.origin_yaw), s = std::sin(map.origin_yaw);
  Bounds b{1e300, 1e300, -1e300, -1e300};
  for (const auto& p : {std::make_pair(0.0, 0.0), std::make_pair(w, 0.0), std::make_pair(0.0, h), std::make_pair(w, h)}) {
    const double x = map.origin_x + c * p.first - s * p.second, y = map.origin_y + s * p.first + c * p.second;
    b.x0 = std::min(b.x0, x), b.y0 = std::min(b.y0, y), b.x1 = std::max(b.x1, x), b.y1 = std::max(b.y1, y);
  }
  return b;
}

}  // namespace

namespace {

enum : uint8_t { kFreeCell = 0, kWallCell = 1, kUnknownCell = 2, kOutside = 3 };

// The distances along one direction's digital lines from every cell of a grid (rows x cols, row-major), swept
// row by row against the direction: the line from a cell enters the next row `row_step` (+-1) at a column
// shifted by the line's rounding. Each cell's value packs where its line ends: the distance in 1/64 cells
// (to the centre of the cell it ends in) above two bits of what it ends in (wall, unknown, outside); adding
// a step keeps the two bits. `on_row(r, values)` is called with every row's values once they are known.
struct Sweep {
  const uint8_t* cls;
  int rows, cols;
  double slope;    // columns per row along the line, |slope| <= 1
  int row_step;    // +1 or -1: the direction's sense along the rows
  double step_len; // length of one row step along the ray [cells]
};

constexpr int kFixed = 64;  // distance units per cell

template <class OnRow>
void sweep(const Sweep& s, const OnRow& on_row) {
  std::vector<int32_t> next(s.cols), cur(s.cols);
  const int32_t step = static_cast<int32_t>(std::lround(s.step_len * kFixed)) << 2;
  const int32_t half = static_cast<int32_t>(std::lround(0.5 * s.step_len * kFixed)) << 2;
  const int32_t outside = step | kOutside;
  const int c = s.cols;
  for (int i = 0; i < s.rows; ++i) {
    const int r = s.row_step > 0 ? s.rows - 1 - i : i;  // the far rows first
    const uint8_t* row = s.cls + static_cast<size_t>(r) * c;
    int32_t* v = cur.data();
    const int32_t* vn = next.data();
    if (i == 0) {  // the lines leave the grid
      for (int q = 0; q < c; ++q) v[q] = row[q] == kFreeCell ? outside : row[q];
    } else {
      // j increases along the ray; the line through this row's column q enters the next row at q + shift.
      const long j = static_cast<long>(r) * s.row_step;
      const int shift = static_cast<int>(std::floor(s.slope * (j + 1) + 0.5) - std::floor(s.slope * j + 0.5));
      if (shift == 0) {
        for (int q = 0; q < c; ++q) v[q] = row[q] == kFreeCell ? vn[q] + step : row[q];
      } else {
        // A diagonal step: it ends in the cell it passes at the corner if that one is not free.
        const int lo = shift > 0 ? 0 : 1, hi = shift > 0 ? c - 1 : c;
        for (int q = lo; q < hi; ++q) {
          const uint8_t beside = row[q + shift];
          v[q] = row[q] != kFreeCell ? row[q] : (beside == kFreeCell ? vn[q + shift] + step : (half | beside));
        }
        const int edge = shift > 0 ? c - 1 : 0;
        v[edge] = row[edge] == kFreeCell ? outside : row[edge];
      }
    }
    on_row(r, cur);
    cur.swap(next);
  }
}
}  // namespace

EnergyMap::EnergyMap(const bim_map_server::OccupancyMap& map, const EnergyMapConfig& config, double range_max,
                     int free_max, int occupied_min)
    : k_(config.directions), range_max_(range_max), spacing_(config.cell_spacing) {
  if (k_ < 4 || k_ > 3600) throw std::invalid_argument("energy_directions must be within 4..3600");
  if (!(spacing_ > 0.0)) throw std::invalid_argument("energy_cell_spacing must be positive");
  if (!(range_max_ > 0.0)) throw std::invalid_argument("the energy map needs a positive laser range_max");
  const auto t0 = std::chrono::steady_clock::now();
  const Bounds b = worldBounds(map);
  lattice_x0_ = b.x0 + 0.5 * spacing_;
  lattice_y0_ = b.y0 + 0.5 * spacing_;
  lattice_w_ = std::max(0, static_cast<int>(std::floor((b.x1 - b.x0) / spacing_)));
  lattice_h_ = std::max(0, static_cast<int>(std::floor((b.y1 - b.y0) / spacing_)));

  // The grid's cells, and transposed (the sweeps of flat directions run along its columns).
  const int w = map.width, h = map.height;
  std::vector<uint8_t> cls(static_cast<size_t>(w) * h), cls_t(cls.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int v = map.at(x, y);
      const uint8_t c = v >= occupied_min ? kWallCell : (v >= 0 && v <= free_max ? kFreeCell : kUnknownCell);
      cls[static_cast<size_t>(y) * w + x] = c;
      cls_t[static_cast<size_t>(x) * h + y] = c;
    }

  // The free lattice points, their cells bucketed by grid row and by grid column.
  struct Point {
    float x, y;
    int ix, iy, cx, cy;
  };
  std::vector<Point> points;
  for (int iy = 0; iy < lattice_h_; ++iy)
    for (int ix = 0; ix < lattice_w_; ++ix) {
      const double x = lattice_x0_ + ix * spacing_, y = lattice_y0_ + iy * spacing_;
      int cx, cy;
      if (!map.worldToCell(x, y, &cx, &cy) || cls[static_cast<size_t>(cy) * w + cx] != kFreeCell) continue;
      points.push_back({static_cast<float>(x), static_cast<float>(y), ix, iy, cx, cy});
    }
  const size_t n = points.size();
  // Two orders of the points: by grid row (for the steep directions' sweeps, row by row) and by grid column
  // (the flat ones'); each keeps the points a sweep row reaches together in memory.
  struct Order {
    std::vector<uint32_t> point;  // position -> point
    std::vector<uint32_t> at;     // point -> position
    std::vector<int> cell;        // position -> the point's cell along the sweep rows (column, or row)
    std::vector<size_t> start;    // sweep row -> its first position (rows + 1 entries)
  };
  auto order = [&](bool by_row) {
    Order o;
    o.point.resize(n);
    std::iota(o.point.begin(), o.point.end(), 0u);
    auto key = [&](uint32_t p) { return by_row ? std::make_pair(points[p].cy, points[p].cx) : std::make_pair(points[p].cx, points[p].cy); };
    std::sort(o.point.begin(), o.point.end(), [&](uint32_t a, uint32_t b) { return key(a) < key(b); });
    o.at.resize(n);
    o.cell.resize(n);
    const int rows = by_row ? h : w;
    o.start.assign(rows + 1, 0);
    for (size_t i = 0; i < n; ++i) {
      const Point& pt = points[o.point[i]];
      o.at[o.point[i]] = static_cast<uint32_t>(i);
      o.cell[i] = by_row ? pt.cx : pt.cy;
      ++o.start[(by_row ? pt.cy : pt.cx) + 1];
    }
    for (int r = 0; r < rows; ++r) o.start[r + 1] += o.start[r];
    return o;
  };
  const Order rows_order = order(true), cols_order = order(false);

  // One sweep per direction; directions in contiguous groups, one per thread, each with its own nearest end
  // (the clearance), so the result does not depend on the thread count.
  const double res = map.resolution, max_cells = range_max_ / res;
  std::vector<uint8_t> energy_by_dir(static_cast<size_t>(k_) * n, 0);  // per direction, in its sweep's order
  std::vector<bool> steep_dir(k_);
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int groups = std::max(1, std::min(k_, config.threads > 0 ? config.threads : hw));
  std::vector<std::vector<float>> nearest(2 * groups, std::vector<float>(n, static_cast<float>(max_cells)));
  for (int k = 0; k < k_; ++k) {
    const double a = k * yawStep() - map.origin_yaw;  // in the grid's frame
    steep_dir[k] = std::abs(std::sin(a)) >= std::abs(std::cos(a));
  }
  ogm2pgbm::parallelFor(static_cast<size_t>(groups), groups, [&](size_t g) {
    for (int k = static_cast<int>(g * k_ / groups); k < static_cast<int>((g + 1) * k_ / groups); ++k) {
      const double a = k * yawStep() - map.origin_yaw;
      const double c = std::cos(a), s = std::sin(a);
      const bool steep = steep_dir[k];
      Sweep sw;
      sw.cls = steep ? cls.data() : cls_t.data();
      sw.rows = steep ? h : w;
      sw.cols = steep ? w : h;
      const double major = steep ? s : c, minor = steep ? c : s;
      sw.row_step = major > 0 ? 1 : -1;
      sw.slope = minor / std::abs(major);
      sw.step_len = 1.0 / std::abs(major);
      uint8_t* out = energy_by_dir.data() + static_cast<size_t>(k) * n;  // no element to bind when n is 0
      const Order& o = steep ? rows_order : cols_order;
      float* near = nearest[2 * g + (steep ? 0 : 1)].data();
      const double half = 0.5 * sw.step_len;
      sweep(sw, [&](int r, const std::vector<int32_t>& values) {
        for (size_t i = o.start[r]; i < o.start[r + 1]; ++i) {
          const int32_t v = values[o.cell[i]];
          const double range = static_cast<double>(v >> 2) / kFixed - half;  // to the face of the end cell
          if (range >= max_cells) continue;
          near[i] = std::min(near[i], static_cast<float>(range));
          if ((v & 3) == kWallCell) out[i] = static_cast<uint8_t>(255.0 * std::max(0.0, 1.0 - range / max_cells) + 0.5);
        }
      });
    }
  });

  // Candidates: the points with clearance; their K energies side by side.
  const double min_clearance_cells = config.min_clearance / res;
  lattice_.assign(static_cast<size_t>(lattice_w_) * lattice_h_, -1);
  for (size_t p = 0; p < n; ++p) {
    const uint32_t in_rows = rows_order.at[p], in_cols = cols_order.at[p];
    float clearance = static_cast<float>(max_cells);
    for (int g = 0; g < groups; ++g)
      clearance = std::min({clearance, nearest[2 * g][in_rows], nearest[2 * g + 1][in_cols]});
    if (clearance < min_clearance_cells) continue;
    lattice_[static_cast<size_t>(points[p].iy) * lattice_w_ + points[p].ix] = static_cast<int32_t>(candidates_.size());
    candidates_.push_back({points[p].x, points[p].y});
    for (int k = 0; k < k_; ++k)
      ray_energy_.push_back(energy_by_dir[static_cast<size_t>(k) * n + (steep_dir[k] ? in_rows : in_cols)]);
  }
  setFieldOfView(-M_PI, M_PI);
  build_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void EnergyMap::setFieldOfView(double lo, double hi) {
  fov_lo_ = lo;
  fov_hi_ = hi;
  const double step = yawStep();
  const int first = static_cast<int>(std::ceil(lo / step - 1e-9));
  const int last = static_cast<int>(std::floor(hi / step + 1e-9));
  const int n = std::max(1, std::min(k_, last - first + 1));
  const int offset = ((first % k_) + k_) % k_;
  window_.assign(candidates_.size() * k_, 0);
  std::vector<uint32_t> prefix(2 * k_ + 1);
  const double inv_n = 1.0 / n;
  for (size_t c = 0; c < candidates_.size(); ++c) {
    const uint8_t* e = &ray_energy_[c * k_];
    prefix[0] = 0;
    for (int i = 0; i < 2 * k_; ++i) prefix[i + 1] = prefix[i] + e[i % k_];
    uint16_t* w = &window_[c * k_];
    for (int j = 0; j < k_; ++j) {
      const int s = (j + offset) % k_;
      const uint32_t sum = prefix[s + n] - prefix[s];
      // (sum * 257 + n / 2) / n, rounded down (65535 / 255 = 257), by a multiplication
      const uint32_t x = sum * 257u + static_cast<uint32_t>(n / 2);
      uint32_t q = static_cast<uint32_t>(x * inv_n);
      if ((q + 1) * static_cast<uint32_t>(n) <= x) ++q;
      else if (q * static_cast<uint32_t>(n) > x) --q;
      w[j] = static_cast<uint16_t>(std::min<uint32_t>(65535, q));
    }
  }
}

SimilarEnergyRegion EnergyMap::query(double scan_energy, double threshold, double clutter_margin) const {
  SimilarEnergyRegion ser;
  const double lo_d = (scan_energy - threshold - std::max(0.0, clutter_margin)) * 65535.0, hi_d = (scan_energy + threshold) * 65535.0;
  if (hi_d <= 0.0 || lo_d >= 65535.0) return ser;
  const int lo = static_cast<int>(std::floor(lo_d)), hi = static_cast<int>(std::ceil(hi_d));
  for (size_t c = 0; c < candidates_.size(); ++c) {
    const uint16_t* w = &window_[c * k_];
    for (int j = 0; j < k_; ++j) {
      const int v = w[j];
      if (v > lo && v < hi) {
        ser.candidate.push_back(static_cast<uint32_t>(c));
        ser.yaw_bin.push_back(static_cast<uint16_t>(j));
      }
    }
  }
  return ser;
}

mrpt::math::TPose2D EnergyMap::sample(const SimilarEnergyRegion& ser, std::mt19937_64& rng) const {
  if (ser.empty()) return sampleAny(rng);
  const size_t i = std::uniform_int_distribution<size_t>(0, ser.size() - 1)(rng);
  const Candidate& c = candidates_[ser.candidate[i]];
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  // The lattice cell around a candidate lies within its clearance (min_clearance >= spacing / sqrt(2) by
  // default), so the jittered position stays in free space.
  return {c.x + u(rng) * spacing_, c.y + u(rng) * spacing_, mrpt::math::wrapToPi((ser.yaw_bin[i] + u(rng)) * yawStep())};
}

mrpt::math::TPose2D EnergyMap::sampleAny(std::mt19937_64& rng) const {
  if (candidates_.empty()) return {};
  const Candidate& c = candidates_[std::uniform_int_distribution<size_t>(0, candidates_.size() - 1)(rng)];
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  return {c.x + u(rng) * spacing_, c.y + u(rng) * spacing_, std::uniform_real_distribution<double>(-M_PI, M_PI)(rng)};
}

long EnergyMap::nearestCandidate(double x, double y) const {
  const long ix = std::lround((x - lattice_x0_) / spacing_), iy = std::lround((y - lattice_y0_) / spacing_);
  if (ix < 0 || iy < 0 || ix >= lattice_w_ || iy >= lattice_h_) return -1;
  return lattice_[static_cast<size_t>(iy) * lattice_w_ + ix];
}

int EnergyMap::yawBin(double yaw) const {
  const long b = std::lround(yaw / yawStep());
  return static_cast<int>(((b % k_) + k_) % k_);
}

}  // namespace gmcl_handoff
