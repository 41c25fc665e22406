// GMCL's map side of the scan energy, built once per map: for every candidate laser position the energy
// a scan would have at every yaw, and the query for the similar energy region (SER) of a scan.
#pragma once

#include <mrpt/math/TPose2D.h>

#include <cstdint>
#include <random>
#include <vector>

#include "bim_map_server/occupancy_map.h"
#include "gmcl_handoff/gmcl_config.h"
#include "ogm2pgbm/ray_caster.h"

namespace gmcl_handoff {

// The (candidate, yaw bin) pairs whose map energy is within the threshold of a scan's energy.
struct SimilarEnergyRegion {
  std::vector<uint32_t> candidate;  // index into EnergyMap::candidates()
  std::vector<uint16_t> yaw_bin;    // laser yaw = yaw_bin * EnergyMap::yawStep()
  size_t size() const { return candidate.size(); }
  bool empty() const { return candidate.empty(); }
};

// Unlike the original GMCL (one random yaw per grid pose, recomputed per scan over the whole map), every
// candidate is a free position with clearance, ray-cast once in K directions; the energy of any yaw is
// the mean over the directions inside the sensor's field of view, kept per yaw bin, so a query is a
// scan over a table and nothing is ray-cast per scan.
//
// The K rays of all candidates are cast together, one sweep over the grid per direction: the rays of one
// direction are digital lines of one slope, so the distance to the end of the line from a cell is one step
// more than from the cell the line enters next, a row (or, for flat directions, a column) further along;
// sweeping the rows against the direction fills every cell's distance from the row before it. Each cell is
// visited once per direction, however long the rays (a ray cast per candidate crosses the same open space
// again for every candidate near it). A digital line stays within half a cell of the true ray, a diagonal
// step does not slip between two cells that touch at a corner, and the range is to the face of the cell it
// ends in, within a cell (the energies' 8-bit steps are 3.9 cm at 10 m).
class EnergyMap {
 public:
  struct Candidate {
    float x = 0.0f, y = 0.0f;  // laser position in the map frame [m]
  };

  // Casts `config.directions` rays of at most `range_max` from every candidate of `map`. Cells are classified
  // as ogm2pgbm's RayCaster does (>= occupied_min a wall, 0..free_max free, the rest unknown).
  EnergyMap(const bim_map_server::OccupancyMap& map, const EnergyMapConfig& config, double range_max,
            int free_max = 19, int occupied_min = 65);
  // The same on `caster`'s map.
  EnergyMap(const ogm2pgbm::RayCaster& caster, const EnergyMapConfig& config, double range_max)
      : EnergyMap(caster.map(), config, range_max) {}

  // The sensor's field of view [lo, hi] relative to the laser's x axis [rad]; recomputes the per-yaw
  // energies (cheap: no ray casting). Until called, the field of view is the full circle.
  void setFieldOfView(double lo, double hi);

  // Map energy of candidate `c` with the laser at yaw bin `yaw_bin`.
  double energy(size_t c, int yaw_bin) const { return window_[c * k_ + yaw_bin] * (1.0 / 65535.0); }

  // Every (candidate, yaw bin) with scan_energy - threshold - clutter_margin < energy < scan_energy +
  // threshold. Objects the map does not hold (furniture, people) only shorten ranges, so they raise a
  // scan's energy above its true pose's map energy: `clutter_margin` widens the window on that side only.
  SimilarEnergyRegion query(double scan_energy, double threshold, double clutter_margin = 0.0) const;

  // A laser pose drawn uniformly from the region (within its candidate's lattice cell and yaw bin).
  mrpt::math::TPose2D sample(const SimilarEnergyRegion& ser, std::mt19937_64& rng) const;
  // A laser pose drawn uniformly from all candidates and yaws (the region of a scan that matches nothing).
  mrpt::math::TPose2D sampleAny(std::mt19937_64& rng) const;

  // Nearest candidate to a position, or -1 when none lies within one lattice cell.
  long nearestCandidate(double x, double y) const;
  int yawBin(double yaw) const;

  const std::vector<Candidate>& candidates() const { return candidates_; }
  size_t size() const { return candidates_.size(); }
  bool empty() const { return candidates_.empty(); }
  int directions() const { return k_; }
  double yawStep() const { return 2.0 * M_PI / k_; }
  double rangeMax() const { return range_max_; }
  double spacing() const { return spacing_; }
  double buildSeconds() const { return build_seconds_; }
  double fovLo() const { return fov_lo_; }
  double fovHi() const { return fov_hi_; }

 private:
  int k_ = 72;
  double range_max_ = 10.0, spacing_ = 0.2;
  double fov_lo_ = -M_PI, fov_hi_ = M_PI;
  double build_seconds_ = 0.0;
  std::vector<Candidate> candidates_;
  std::vector<uint8_t> ray_energy_;  // candidates x K: 255 * (1 - r / r_max) per direction, 0 = no return
  std::vector<uint16_t> window_;     // candidates x K: 65535 * mean energy inside the field of view per yaw
  // Lattice index -> candidate (or -1), for nearestCandidate().
  int lattice_w_ = 0, lattice_h_ = 0;
  double lattice_x0_ = 0.0, lattice_y0_ = 0.0;
  std::vector<int32_t> lattice_;
};

}  // namespace gmcl_handoff
