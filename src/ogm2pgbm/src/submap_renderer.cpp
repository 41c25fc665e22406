#include "ogm2pgbm/submap_renderer.h"

#include "ogm2pgbm/free_space_mask.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace ogm2pgbm {
namespace {

// A 2D rigid transform (the renderer only needs the planar part of the 3D poses).
struct Pose2 {
  double x = 0.0, y = 0.0, yaw = 0.0;
  Eigen::Vector2d apply(const Eigen::Vector2d& p) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {x + c * p.x() - s * p.y(), y + s * p.x() + c * p.y()};
  }
  Pose2 inverse() const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return {-(c * x + s * y), s * x - c * y, -yaw};
  }
};

Pose2 planar(const Rigid3& t) { return {t.translation.x(), t.translation.y(), t.yaw()}; }

// One submap prepared for sampling.
struct Source {
  const Submap* submap;
  Pose2 output_from_grid;
  Pose2 grid_from_output;
};

double logOdds(double p) { return std::log(p / (1.0 - p)); }

std::string name(const Submap& s) {
  return "submap (" + std::to_string(s.id.trajectory_id) + ", " + std::to_string(s.id.submap_index) + ")";
}

void checkGrid(const Submap& s) {
  const SubmapGrid& g = s.grid;
  if (!(g.resolution > 0.0) || !std::isfinite(g.resolution) || !std::isfinite(g.max_x) || !std::isfinite(g.max_y))
    throw std::invalid_argument(name(s) + ": grid resolution or limits invalid");
  if (g.num_x_cells < 0 || g.num_y_cells < 0 ||
      g.cells.size() != static_cast<size_t>(g.num_x_cells) * static_cast<size_t>(g.num_y_cells))
    throw std::invalid_argument(name(s) + ": grid has " + std::to_string(g.cells.size()) + " cells for " +
                                std::to_string(g.num_x_cells) + " x " + std::to_string(g.num_y_cells));
}

bool knownBoxEmpty(const SubmapGrid& g) {
  return g.empty() || g.known_max_x < g.known_min_x || g.known_max_y < g.known_min_y;
}

// The corners of a submap's known cells, in the grid's local frame.
std::vector<Eigen::Vector2d> knownCorners(const SubmapGrid& g) {
  const int x0 = std::max(0, g.known_min_x), x1 = std::min(g.num_x_cells - 1, g.known_max_x);
  const int y0 = std::max(0, g.known_min_y), y1 = std::min(g.num_y_cells - 1, g.known_max_y);
  const double h = 0.5 * g.resolution;
  const Eigen::Vector2d a = g.cellCenter(x0, y0), b = g.cellCenter(x1, y1);  // a: largest x and y
  return {{a.x() + h, a.y() + h}, {b.x() - h, a.y() + h}, {a.x() + h, b.y() - h}, {b.x() - h, b.y() - h}};
}

// The submaps to draw and the output grid's placement.
struct Prepared {
  std::vector<Source> sources;
  RenderFrame frame;
};

Prepared prepare(const PoseGraphMap& map, const SubmapRenderOptions& options) {
  Prepared out;
  std::vector<Source>& sources = out.sources;
  double finest = std::numeric_limits<double>::infinity();
  for (const Submap& s : map.submaps) {
    if (!s.finished && !options.include_unfinished) continue;
    checkGrid(s);
    if (knownBoxEmpty(s.grid)) continue;
    const Pose2 output_from_grid = planar(options.output_from_map * s.global_pose * s.local_pose.inverse());
    if (!std::isfinite(output_from_grid.x) || !std::isfinite(output_from_grid.y) || !std::isfinite(output_from_grid.yaw))
      throw std::invalid_argument(name(s) + ": pose is not finite");
    sources.push_back({&s, output_from_grid, output_from_grid.inverse()});
    finest = std::min(finest, s.grid.resolution);
  }

  RenderFrame& frame = out.frame;
  if (options.frame) {
    frame = *options.frame;
    if (!(frame.resolution > 0.0) || frame.width <= 0 || frame.height <= 0)
      throw std::invalid_argument("render frame needs resolution > 0 and a positive size");
  } else {
    frame.resolution = options.resolution > 0.0 ? options.resolution : (sources.empty() ? 0.05 : finest);
    if (sources.empty()) {
      frame.width = frame.height = 1;  // nothing observed: one unknown cell, still a valid map
    } else {
      double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
      double max_x = -min_x, max_y = -min_x;
      for (const Source& src : sources)
        for (const Eigen::Vector2d& c : knownCorners(src.submap->grid)) {
          const Eigen::Vector2d w = src.output_from_grid.apply(c);
          min_x = std::min(min_x, w.x()), min_y = std::min(min_y, w.y());
          max_x = std::max(max_x, w.x()), max_y = std::max(max_y, w.y());
        }
      // The output's cell boundaries lie on the lattice of the submaps' cells where the first submap of the
      // output's resolution is axis-aligned in the output frame (ogm2pgbm's grids all share the OGM's lattice,
      // which ifc2ogm may shift by a sub-cell phase to put the walls on cell boundaries: resampling onto
      // another lattice would move every face by up to a cell), else on multiples of the resolution; either
      // keeps renderings of the same map cell-aligned. The tolerance keeps a bound that is on the lattice up to
      // rounding (-0.5000000000000001) from adding a cell.
      constexpr double kSnapTolerance = 1e-6;  // cells
      Eigen::Vector2d lattice = Eigen::Vector2d::Zero();
      for (const Source& src : sources) {
        const double yaw = std::remainder(src.output_from_grid.yaw, M_PI / 2);
        if (std::abs(src.submap->grid.resolution - frame.resolution) > 1e-9 * frame.resolution) continue;
        if (std::abs(yaw) < 1e-9) lattice = src.output_from_grid.apply(knownCorners(src.submap->grid).front());
        break;
      }
      auto snap = [&](double v, double phase) {
        return phase + std::floor((v - phase) / frame.resolution + kSnapTolerance) * frame.resolution;
      };
      frame.origin_x = snap(min_x, lattice.x());
      frame.origin_y = snap(min_y, lattice.y());
      const double w = std::ceil((max_x - frame.origin_x) / frame.resolution - kSnapTolerance);
      const double h = std::ceil((max_y - frame.origin_y) / frame.resolution - kSnapTolerance);
      if (!(w * h <= static_cast<double>(options.max_cells)))
        throw std::invalid_argument("rendering would need " + std::to_string(w) + " x " + std::to_string(h) +
                                    " cells (more than max_cells " + std::to_string(options.max_cells) + ")");
      frame.width = std::max(1, static_cast<int>(w));
      frame.height = std::max(1, static_cast<int>(h));
    }
  }
  if (static_cast<double>(frame.width) * frame.height > static_cast<double>(options.max_cells))
    throw std::invalid_argument("rendering would need " + std::to_string(frame.width) + " x " +
                                std::to_string(frame.height) + " cells (more than max_cells)");
  return out;
}

// Calls visit(x, y, p) for every output cell a submap knows, with p its probability there: the most occupied of
// k x k samples per output cell (k = 1: the cell centre's submap cell).
// The output cells a submap's known box covers (bounding box in output cell coordinates);
// false when none.
bool coveredCells(const Source& src, const RenderFrame& frame, int* x0, int* x1, int* y0, int* y1) {
  const Pose2 cells_from_output = Pose2{frame.origin_x, frame.origin_y, frame.origin_yaw}.inverse();
  double lo_x = std::numeric_limits<double>::infinity(), lo_y = lo_x, hi_x = -lo_x, hi_y = -lo_x;
  for (const Eigen::Vector2d& c : knownCorners(src.submap->grid)) {
    const Eigen::Vector2d q = cells_from_output.apply(src.output_from_grid.apply(c)) / frame.resolution;
    lo_x = std::min(lo_x, q.x()), lo_y = std::min(lo_y, q.y());
    hi_x = std::max(hi_x, q.x()), hi_y = std::max(hi_y, q.y());
  }
  // Clamped before the int conversion: a far-away submap must not overflow it.
  auto cell = [](double v, int size) { return static_cast<int>(std::floor(std::clamp(v, -1.0, double(size)))); };
  *x0 = std::max(0, cell(lo_x, frame.width)), *x1 = std::min(frame.width - 1, cell(hi_x, frame.width));
  *y0 = std::max(0, cell(lo_y, frame.height)), *y1 = std::min(frame.height - 1, cell(hi_y, frame.height));
  return *x0 <= *x1 && *y0 <= *y1;
}

template <typename Visit>
void forEachKnownCell(const Source& src, const RenderFrame& frame, int k, Visit&& visit) {
  const SubmapGrid& g = src.submap->grid;
  const Pose2 output_from_cells{frame.origin_x, frame.origin_y, frame.origin_yaw};  // cell grid frame -> output
  const double res = frame.resolution;
  int x0, x1, y0, y1;
  if (!coveredCells(src, frame, &x0, &x1, &y0, &y1)) return;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      double best = -1.0;
      for (int sy = 0; sy < k; ++sy) {
        for (int sx = 0; sx < k; ++sx) {
          const Eigen::Vector2d in_cells((x + (sx + 0.5) / k) * res, (y + (sy + 0.5) / k) * res);
          const Eigen::Vector2d local = src.grid_from_output.apply(output_from_cells.apply(in_cells));
          int xi, yi;
          if (!g.cellIndex(local, &xi, &yi)) continue;
          best = std::max(best, g.probability(xi, yi));
        }
      }
      if (best >= 0.0) visit(x, y, best);  // unknown in this submap otherwise
    }
  }
}

// pixman's rounded a * b / 255 of 8-bit values (cairo composites with it).
int multiplyUnit8(int a, int b) {
  const int t = a * b + 0x80;
  return (t + (t >> 8)) >> 8;
}

}  // namespace

int cartographerLogOddsInteger(double probability) {
  const double lo = logOdds(1.0 - kMaxCorrespondenceCost), hi = logOdds(1.0 - kMinCorrespondenceCost);
  const double p = std::clamp(probability, 1.0 - static_cast<double>(kMaxCorrespondenceCost),
                              1.0 - static_cast<double>(kMinCorrespondenceCost));
  return std::clamp(static_cast<int>(std::lround((logOdds(p) - lo) * 254.0 / (hi - lo))) + 1, 1, 255);
}

CartographerPainting paintLikeCartographer(const PoseGraphMap& map, const SubmapRenderOptions& options) {
  const Prepared prepared = prepare(map, options);
  CartographerPainting out;
  out.frame = prepared.frame;
  const size_t n = static_cast<size_t>(out.frame.width) * out.frame.height;
  out.grey.assign(n, 128);  // the painter's background: red 0.5
  out.observed.assign(n, 0);
  // A submap cell as the painter's texel, premultiplied (value, alpha): free (delta > 0) is (delta, 0), added;
  // occupied is (0, -delta), which scales what is below by 1 - alpha / 255; p 0.5 exactly is (0, 1); unknown
  // (0, 0), transparent.
  auto texel = [](double p, int* value, int* alpha) {
    const int delta = 128 - cartographerLogOddsInteger(p);
    *value = delta > 0 ? delta : 0;
    *alpha = delta > 0 ? 0 : (delta < 0 ? -delta : 1);
  };
  auto over = [&](size_t i, int value, int alpha) {  // cairo's OVER, saturating at 255
    out.grey[i] = static_cast<uint8_t>(std::min(255, value + multiplyUnit8(out.grey[i], 255 - alpha)));
    out.observed[i] = 1;
  };
  for (const Source& src : prepared.sources) {  // in id order, each over the ones before
    if (!options.interpolate) {
      forEachKnownCell(src, out.frame, 1, [&](int x, int y, double p) {
        int value, alpha;
        texel(p, &value, &alpha);
        over(static_cast<size_t>(y) * out.frame.width + x, value, alpha);
      });
      continue;
    }
    // Bilinear in premultiplied (value, alpha) between the four texels around each output cell centre.
    const SubmapGrid& g = src.submap->grid;
    const Pose2 output_from_cells{out.frame.origin_x, out.frame.origin_y, out.frame.origin_yaw};
    int cx0, cx1, cy0, cy1;
    if (!coveredCells(src, out.frame, &cx0, &cx1, &cy0, &cy1)) continue;
    for (int y = std::max(0, cy0 - 1); y <= std::min(out.frame.height - 1, cy1 + 1); ++y)
      for (int x = std::max(0, cx0 - 1); x <= std::min(out.frame.width - 1, cx1 + 1); ++x) {
        const Eigen::Vector2d local = src.grid_from_output.apply(
            output_from_cells.apply({(x + 0.5) * out.frame.resolution, (y + 0.5) * out.frame.resolution}));
        const double fx = (g.max_y - local.y()) / g.resolution - 0.5, fy = (g.max_x - local.x()) / g.resolution - 0.5;
        if (!(fx > -1.0 && fy > -1.0 && fx < g.num_x_cells && fy < g.num_y_cells)) continue;
        const int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
        const double tx = fx - x0, ty = fy - y0;
        double value = 0.0, alpha = 0.0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int xi = x0 + dx, yi = y0 + dy;
            if (xi < 0 || yi < 0 || xi >= g.num_x_cells || yi >= g.num_y_cells) continue;
            const double p = g.probability(xi, yi);
            if (p < 0.0) continue;
            int v, a;
            texel(p, &v, &a);
            const double w = (dx ? tx : 1.0 - tx) * (dy ? ty : 1.0 - ty);
            value += w * v;
            alpha += w * a;
          }
        if (value > 0.0 || alpha > 0.0)
          over(static_cast<size_t>(y) * out.frame.width + x, static_cast<int>(std::lround(value)),
               static_cast<int>(std::lround(alpha)));
      }
  }
  return out;
}

CartographerRenderCheck checkCartographerRendering(const PoseGraphMap& map, const bim_map_server::OccupancyMap& ogm,
                                                   SubmapRenderOptions options, double occupied_threshold,
                                                   double free_threshold) {
  // The painting covers the OGM at its own cells, or at options.resolution (each OGM cell then reads the painted
  // cell under its centre).
  RenderFrame frame = RenderFrame::of(ogm);
  const bool resampled = options.resolution > 0.0 && std::abs(options.resolution - ogm.resolution) > 1e-9;
  if (resampled) {
    frame.resolution = options.resolution;
    frame.width = static_cast<int>(std::ceil(ogm.width * ogm.resolution / options.resolution));
    frame.height = static_cast<int>(std::ceil(ogm.height * ogm.resolution / options.resolution));
  }
  options.frame = frame;
  const CartographerPainting paint = paintLikeCartographer(map, options);
  const FreeSpace space = FreeSpaceMask().compute(ogm);
  CartographerRenderCheck check;
  auto inside = [&](int x, int y) { return ogm.inside(x, y) && space.inside(y, x) != 0; };
  for (int y = 0; y < ogm.height; ++y)
    for (int x = 0; x < ogm.width; ++x) {
      size_t i = ogm.index(x, y);
      if (resampled) {
        const int px = std::min(frame.width - 1, static_cast<int>((x + 0.5) * ogm.resolution / frame.resolution));
        const int py = std::min(frame.height - 1, static_cast<int>((y + 0.5) * ogm.resolution / frame.resolution));
        i = static_cast<size_t>(py) * frame.width + px;
      }
      const bool painted = paint.observed[i] != 0;
      if (inside(x, y)) {
        ++check.free_cells;
        check.free_cells_free += painted && paint.occupancy(i) <= free_threshold;
      } else if (space.occupied(y, x) &&
                 (inside(x - 1, y) || inside(x + 1, y) || inside(x, y - 1) || inside(x, y + 1))) {
        ++check.wall_faces;
        check.wall_faces_occupied += painted && paint.occupancy(i) >= occupied_threshold;
      }
    }
  return check;
}

bim_map_server::OccupancyMap renderSubmaps(const PoseGraphMap& map, const SubmapRenderOptions& options) {
  if (options.painting == SubmapPainting::kCartographer) {
    const CartographerPainting paint = paintLikeCartographer(map, options);
    const RenderFrame& f = paint.frame;
    bim_map_server::OccupancyMap out(f.width, f.height, f.resolution, f.origin_x, f.origin_y);
    out.origin_yaw = f.origin_yaw;
    for (size_t i = 0; i < out.data.size(); ++i)
      if (paint.observed[i]) out.data[i] = static_cast<int8_t>(std::lround(paint.occupancy(i) * 100.0));
    return out;
  }
  const Prepared prepared = prepare(map, options);
  const RenderFrame& frame = prepared.frame;
  bim_map_server::OccupancyMap out(frame.width, frame.height, frame.resolution, frame.origin_x, frame.origin_y);
  out.origin_yaw = frame.origin_yaw;
  const size_t n = static_cast<size_t>(frame.width) * frame.height;
  std::vector<float> evidence(n, 0.f);
  std::vector<uint8_t> observed(n, 0);
  for (const Source& src : prepared.sources) {
    const int k = std::max(1, static_cast<int>(std::ceil(frame.resolution / src.submap->grid.resolution - 1e-9)));
    forEachKnownCell(src, frame, k, [&](int x, int y, double best) {
      const double p = std::clamp(best, 1.0 - kMaxCorrespondenceCost, 1.0 - kMinCorrespondenceCost);
      const size_t i = out.index(x, y);
      evidence[i] += static_cast<float>(logOdds(p));
      observed[i] = 1;
    });
  }

  const double free_l = logOdds(options.free_threshold), occupied_l = logOdds(options.occupied_threshold);
  for (size_t i = 0; i < n; ++i) {
    if (!observed[i]) continue;
    if (evidence[i] > occupied_l) out.data[i] = bim_map_server::kOccupied;
    else if (evidence[i] < free_l) out.data[i] = bim_map_server::kFree;
  }
  return out;
}

}  // namespace ogm2pgbm
