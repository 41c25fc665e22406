#include "gmcl_handoff/energy_map.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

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

EnergyMap::EnergyMap(const ogm2pgbm::RayCaster& caster, const EnergyMapConfig& config, double range_max)
    : k_(config.directions), range_max_(range_max), spacing_(config.cell_spacing) {
  if (k_ < 4 || k_ > 3600) throw std::invalid_argument("energy_directions must be within 4..3600");
  if (!(spacing_ > 0.0)) throw std::invalid_argument("energy_cell_spacing must be positive");
  if (!(range_max_ > 0.0)) throw std::invalid_argument("the energy map needs a positive laser range_max");
  const auto t0 = std::chrono::steady_clock::now();
  const auto& map = caster.map();
  const Bounds b = worldBounds(map);
  lattice_x0_ = b.x0 + 0.5 * spacing_;
  lattice_y0_ = b.y0 + 0.5 * spacing_;
  lattice_w_ = std::max(0, static_cast<int>(std::floor((b.x1 - b.x0) / spacing_)));
  lattice_h_ = std::max(0, static_cast<int>(std::floor((b.y1 - b.y0) / spacing_)));

  std::vector<double> angle_k(k_);
  for (int k = 0; k < k_; ++k) angle_k[k] = k * yawStep();

  // Rows of the lattice are independent: each fills its own output, concatenated in order afterwards, so
  // the result does not depend on the thread count.
  struct Row {
    std::vector<Candidate> cand;
    std::vector<int> ix;
    std::vector<uint8_t> energy;
  };
  std::vector<Row> rows(lattice_h_);
  const double min_clearance = config.min_clearance;
  ogm2pgbm::parallelFor(static_cast<size_t>(lattice_h_), config.threads, [&](size_t iy) {
    Row& row = rows[iy];
    std::vector<uint8_t> e(k_);
    const double y = lattice_y0_ + iy * spacing_;
    for (int ix = 0; ix < lattice_w_; ++ix) {
      const double x = lattice_x0_ + ix * spacing_;
      int cx, cy;
      if (!map.worldToCell(x, y, &cx, &cy) || !caster.isFree(cx, cy)) continue;
      double clearance = range_max_;
      for (int k = 0; k < k_; ++k) {
        const ogm2pgbm::RayResult r = caster.cast(x, y, angle_k[k], range_max_);
        if (r.end != ogm2pgbm::RayEnd::kMaxRange) clearance = std::min(clearance, r.range);
        if (clearance < min_clearance) break;
        e[k] = r.hit() ? static_cast<uint8_t>(std::lround(255.0 * std::max(0.0, 1.0 - r.range / range_max_))) : 0;
      }
      if (clearance < min_clearance) continue;
      row.cand.push_back({static_cast<float>(x), static_cast<float>(y)});
      row.ix.push_back(ix);
      row.energy.insert(row.energy.end(), e.begin(), e.end());
    }
  });
  lattice_.assign(static_cast<size_t>(lattice_w_) * lattice_h_, -1);
  for (int iy = 0; iy < lattice_h_; ++iy) {
    Row& row = rows[iy];
    for (size_t i = 0; i < row.cand.size(); ++i) {
      lattice_[static_cast<size_t>(iy) * lattice_w_ + row.ix[i]] = static_cast<int32_t>(candidates_.size());
      candidates_.push_back(row.cand[i]);
    }
    ray_energy_.insert(ray_energy_.end(), row.energy.begin(), row.energy.end());
    Row().cand.swap(row.cand);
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
  for (size_t c = 0; c < candidates_.size(); ++c) {
    const uint8_t* e = &ray_energy_[c * k_];
    prefix[0] = 0;
    for (int i = 0; i < 2 * k_; ++i) prefix[i + 1] = prefix[i] + e[i % k_];
    uint16_t* w = &window_[c * k_];
    for (int j = 0; j < k_; ++j) {
      const int s = (j + offset) % k_;
      const uint32_t sum = prefix[s + n] - prefix[s];
      w[j] = static_cast<uint16_t>(std::min<uint32_t>(65535, (sum * 257u + n / 2) / n));  // 65535 / 255 = 257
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
