// Figures for the GMCL core: energy map build time on a 2500 x 2500 map, CPU time per filter update, and
// global-localization success and convergence time over simulated runs, GMCL against the AMCL-like
// baseline (all GMCL switches off) on the same runs.
//
//   rosrun gmcl_handoff gmcl_benchmark [--map MAP.yaml] [--runs N] [--duration S] [--cells C] [--seed S]
//                                      [--furniture N] [--skip-energy] [--only gmcl|amcl] [--verbose]
// --furniture N casts the scans in a copy of the map with N boxes the map does not hold (the filter still
// localizes on the plain map), as in the paper's furnished office.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "bim_map_server/map_io.h"
#include "gmcl_handoff/energy_map.h"
#include "gmcl_handoff/gmcl_filter.h"
#include "gmcl_handoff/handoff_monitor.h"
#include "gmcl_handoff/simulation.h"
#include "ogm2pgbm/statistics.h"

namespace {

using gmcl_handoff::GmclConfig;
using gmcl_handoff::GmclFilter;
namespace sim = gmcl_handoff::sim;
using ogm2pgbm::percentile;

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A map of `cells` x `cells` with the building of `map` scaled up (nearest neighbour): the same free
// area, finer cells.
bim_map_server::OccupancyMap upsample(const bim_map_server::OccupancyMap& map, int cells) {
  const double f = static_cast<double>(cells) / std::max(map.width, map.height);
  bim_map_server::OccupancyMap out(cells, cells, map.resolution / f, map.origin_x, map.origin_y, bim_map_server::kUnknown);
  for (int y = 0; y < cells; ++y)
    for (int x = 0; x < cells; ++x) {
      const int sx = static_cast<int>(x / f), sy = static_cast<int>(y / f);
      if (map.inside(sx, sy)) out.at(x, y) = map.at(sx, sy);
    }
  return out;
}

void energyBenchmark(const bim_map_server::OccupancyMap& map, int cells) {
  std::printf("\n## Energy map build (K = 72 directions, 0.2 m lattice, 2 threads)\n\n");
  std::printf("| map | cells | resolution [m] | free area [m²] | candidates | build [s] | SER query [ms] | memory [MB] |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  struct Case {
    std::string name;
    bim_map_server::OccupancyMap map;
  };
  std::vector<Case> cases;
  cases.push_back({"OGM_empty (as is)", map});
  cases.push_back({"OGM_empty upsampled", upsample(map, cells)});
  cases.push_back({"synthetic office", sim::syntheticOffice(cells, 0.05, 5.0, 1)});
  for (const Case& c : cases) {
    const ogm2pgbm::RayCaster caster(c.map);
    gmcl_handoff::EnergyMapConfig ec;
    ec.threads = 2;
    const auto t0 = std::chrono::steady_clock::now();
    gmcl_handoff::EnergyMap e(caster, ec, 10.0);
    e.setFieldOfView(-0.75 * M_PI, 0.75 * M_PI);
    const double build = seconds(t0);
    const auto t1 = std::chrono::steady_clock::now();
    const auto ser = e.query(0.6, 0.05);
    const double query = seconds(t1) * 1e3;
    const double free_area = c.map.count(bim_map_server::kFree) * c.map.resolution * c.map.resolution;
    const double mb = e.size() * e.directions() * 3.0 / 1e6;  // uint8 ray energies + uint16 window table
    std::printf("| %s | %d x %d | %.4f | %.0f | %zu | %.2f | %.1f | %.0f |\n", c.name.c_str(), c.map.width,
                c.map.height, c.map.resolution, free_area, e.size(), build, query, mb);
    (void)ser;
  }
}

struct RunResult {
  bool converged = false;
  double convergence_time = std::numeric_limits<double>::quiet_NaN();  // s from the start
  std::vector<double> cpu_global, cpu_tracking;  // s per filter update while spread / once converged
  double final_error = 0.0;
  double handoff_time = std::numeric_limits<double>::quiet_NaN();  // first estimate the monitor hands off
  bool handoff_wrong = false;                                      // ... more than 0.5 m from the truth
};

RunResult runOnce(const bim_map_server::OccupancyMap& map, const sim::Run& run, const GmclConfig& config,
                  bool verbose) {
  GmclFilter f(config);
  f.setMap(map);
  f.requestGlobalLocalization();
  gmcl_handoff::HandoffMonitor monitor(config.handoff);
  monitor.onFilterReset();
  RunResult res;
  double since = std::numeric_limits<double>::infinity();
  const double t_start = run.steps.front().t, t_end = run.steps.back().t;
  for (const auto& s : run.steps) {
    const auto rep = f.process({s.odom.x, s.odom.y, s.odom.yaw}, sim::toRangeScan(run, s));
    if (!rep.updated) {
      if (verbose && !rep.skipped.empty()) std::printf("t %7.2f  skipped: %s\n", s.t - t_start, rep.skipped.c_str());
      continue;
    }
    const auto& e = f.estimate();
    const double err = std::hypot(e.pose.x - s.truth.x, e.pose.y - s.truth.y);
    const double yaw_err = std::abs(mrpt::math::wrapToPi(e.pose.phi - s.truth.yaw));
    const bool ok = err < 0.5;
    if (ok && !std::isfinite(since)) since = s.t;
    if (!ok) since = std::numeric_limits<double>::infinity();
    const bool tight = e.cov(0, 0) < 0.05 && e.cov(1, 1) < 0.05 && e.cov(2, 2) < 0.05;
    (tight ? res.cpu_tracking : res.cpu_global).push_back(rep.seconds);
    if (std::isnan(res.handoff_time) && monitor.onEstimate(s.t, e.cov, e.match_score, e.places)) {
      res.handoff_time = s.t - t_start;
      res.handoff_wrong = err >= 0.5;
    }
    res.final_error = err;
    if (verbose)
      std::printf("t %7.2f  truth %6.2f %6.2f %5.2f  est %6.2f %6.2f %5.2f  err %5.2f m %4.2f rad  N %5zu  cov %.3f %.3f %.3f  "
                  "ser %zu  inj %zu  moves %zu  evals %zu  %.1f ms  score %.2f\n",
                  s.t - t_start, s.truth.x, s.truth.y, s.truth.yaw, e.pose.x, e.pose.y, e.pose.phi, err, yaw_err,
                  e.particles, e.cov(0, 0), e.cov(1, 1), e.cov(2, 2), rep.ser_size, rep.injected,
                  rep.intelligent_moves, rep.likelihood_evaluations, rep.seconds * 1e3, e.match_score);
  }
  // Converged: within 0.5 m from some time on until the end, reached within the first 95 % (the paper's rule).
  if (std::isfinite(since) && since - t_start <= 0.95 * (t_end - t_start)) {
    res.converged = true;
    res.convergence_time = since - t_start;
  }
  return res;
}

// The mirror-symmetric floor (sim::mirrorFloor): global localization from a drive down one wing, until the
// first hand-off. Per variant: hand-offs made before the far end was in view (the scans could not tell the
// wings apart yet), hand-offs in the true wing, and how long after seeing the far end they came.
void mirrorBenchmark(int runs, uint64_t first_seed, bool verbose) {
  const sim::MirrorFloor floor = sim::mirrorFloor();
  struct Variant {
    std::string name;
    GmclConfig config;
  };
  GmclConfig gmcl;
  gmcl.energy.threads = 1;
  GmclConfig amcl = gmcl;
  amcl.use_ser = amcl.use_optimal = amcl.use_intelligent = false;
  std::vector<Variant> variants = {{"GMCL, place gate", gmcl}, {"AMCL-like, place gate", amcl}};
  gmcl.places.enabled = amcl.places.enabled = false;
  variants.push_back({"GMCL, covariance gate only", gmcl});
  variants.push_back({"AMCL-like, covariance gate only", amcl});
  std::printf("\n## Mirror-symmetric floor (%d x %d cells, wings of %.0f m, the alcove at +x), %d runs, first hand-off\n\n",
              floor.map.width, floor.map.height, floor.wing_end, runs);
  std::printf("| filter | hand-offs | before the far end was seen | in the true wing | wait after seeing it: median / max [s] | "
              "hand-off after the start: median [s] | CPU / update [ms] |\n|---|---|---|---|---|---|---|\n");
  for (const Variant& v : variants) {
    int handed = 0, early = 0, right = 0;
    std::vector<double> waits, times, cpu;
    for (int r = static_cast<int>(first_seed); r < static_cast<int>(first_seed) + runs; ++r) {
      const sim::MirrorRun m = sim::mirrorRun(floor, static_cast<uint64_t>(r));
      double seen = std::numeric_limits<double>::infinity();
      for (size_t k = 0; k < m.run.steps.size(); ++k)
        if (m.seen[k]) {
          seen = m.run.steps[k].t;
          break;
        }
      GmclConfig c = v.config;
      c.seed = static_cast<uint32_t>(r);
      GmclFilter f(c);
      f.setMap(floor.map);
      f.requestGlobalLocalization();
      gmcl_handoff::HandoffMonitor monitor(c.handoff);
      const double t0 = m.run.steps.front().t;
      for (const auto& s : m.run.steps) {
        const auto rep = f.process({s.odom.x, s.odom.y, s.odom.yaw}, sim::toRangeScan(m.run, s));
        if (!rep.updated) continue;
        cpu.push_back(rep.cpu_seconds);
        if (rep.spread) monitor.onFilterReset();
        const auto& e = f.estimate();
        const double err = std::hypot(e.pose.x - s.truth.x, e.pose.y - s.truth.y);
        const bool handoff = monitor.onEstimate(s.t, e.cov, e.match_score, e.places);
        if (verbose) {
          std::printf("run %d t %6.2f%s err %6.2f cov %.3f %.3f %.3f N %5zu places %zu ratio %6.1f refuted %d%s%s |", r,
                      s.t - t0, s.t >= seen ? "*" : " ", err, e.cov(0, 0), e.cov(1, 1), e.cov(2, 2), e.particles,
                      e.places.count, e.places.log_ratio, e.places.refuted, e.places.at_best ? " at" : "   ",
                      rep.reseeded ? " RESEEDED" : "");
          for (size_t k = 0; k < std::min<size_t>(4, f.places().size()); ++k) {
            const auto& p = f.places().places()[k];
            std::printf(" (%.1f %.1f %.2f: %.1f, %.1f%s)", p.pose.x, p.pose.y, p.pose.phi, p.evidence,
                        p.last_log_likelihood, p.in_particles ? "" : " lone");
          }
          std::printf("  %.0f ms (%zu + %zu evaluations)\n", rep.cpu_seconds * 1e3, rep.likelihood_evaluations,
                      rep.place_evaluations);
        }
        if (handoff) {
          ++handed;
          early += s.t < seen;
          right += err < 0.5;
          waits.push_back(s.t - seen);
          times.push_back(s.t - t0);
          break;
        }
      }
      std::fprintf(stderr, "mirror run %d %s: %s\n", r, v.name.c_str(),
                   times.size() == static_cast<size_t>(handed) && handed ? "done" : "no hand-off yet");
    }
    std::printf("| %s | %d / %d | %d | %d | %.1f / %.1f | %.1f | %.1f |\n", v.name.c_str(), handed, runs, early, right,
                percentile(waits, 0.5), percentile(waits, 1.0), percentile(times, 0.5), 1e3 * percentile(cpu, 0.5));
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string map_path = std::string(GMCL_SHARED_DATA_DIR) + "/ogm/OGM_empty.yaml";
  int runs = 10, cells = 2500, furniture = 0;
  double duration = 40.0;
  uint64_t seed = 1;
  bool skip_energy = false, verbose = false, mirror = false;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "gmcl_benchmark: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--map") map_path = next();
    else if (a == "--runs") runs = std::stoi(next());
    else if (a == "--duration") duration = std::stod(next());
    else if (a == "--cells") cells = std::stoi(next());
    else if (a == "--seed") seed = std::stoull(next());
    else if (a == "--furniture") furniture = std::stoi(next());
    else if (a == "--skip-energy") skip_energy = true;
    else if (a == "--verbose") verbose = true;
    else if (a == "--only") only = next();
    else if (a == "--mirror") mirror = true;
    else {
      std::fprintf(stderr, "usage: gmcl_benchmark [--map MAP.yaml] [--runs N] [--duration S] [--cells C] [--seed S] "
                           "[--furniture N] [--skip-energy] [--only gmcl|amcl] [--mirror] [--verbose]\n");
      return 2;
    }
  }
  bim_map_server::OccupancyMap map;
  try {
    map = bim_map_server::loadMap(map_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gmcl_benchmark: %s\n", e.what());
    return 2;
  }
  if (mirror) {
    std::printf("# GMCL benchmark: the mirror-symmetric floor\n");
    mirrorBenchmark(runs, seed, verbose);
    return 0;
  }
  std::printf("# GMCL benchmark: %s (%d x %d, %.4f m)\n", map_path.c_str(), map.width, map.height, map.resolution);
  if (!skip_energy) energyBenchmark(map, cells);

  const auto path = sim::coveragePath(map, 0.1);
  const auto world = furniture > 0 ? sim::addFurniture(map, furniture, path, 0.6, seed) : map;
  std::mt19937_64 rng(seed);
  struct Variant {
    std::string name;
    GmclConfig config;
  };
  std::vector<Variant> variants;
  GmclConfig gmcl;
  gmcl.energy.threads = 2;
  GmclConfig amcl = gmcl;
  amcl.use_ser = amcl.use_optimal = amcl.use_intelligent = false;
  if (only.empty() || only == "gmcl") variants.push_back({"GMCL (SER + optimal + intelligent)", gmcl});
  if (only.empty() || only == "amcl") variants.push_back({"AMCL-like (all off)", amcl});
  std::vector<std::vector<RunResult>> results(variants.size());
  for (int r = 0; r < runs; ++r) {
    sim::SimulationOptions o;
    o.start_index = std::uniform_int_distribution<size_t>(0, path.size() - 1)(rng);
    o.duration = duration;
    o.seed = seed * 1000 + r;
    o.odometry.seed = o.seed;
    const sim::Run run = sim::simulate(world, path, o);
    for (size_t v = 0; v < variants.size(); ++v) {
      GmclConfig c = variants[v].config;
      c.seed = static_cast<uint32_t>(o.seed);
      results[v].push_back(runOnce(map, run, c, verbose));
      const auto& res = results[v].back();
      std::fprintf(stderr, "run %d (start %zu) %s: %s %.1f s, final error %.2f m\n", r, o.start_index,
                   variants[v].name.c_str(), res.converged ? "converged" : "FAILED", res.convergence_time,
                   res.final_error);
    }
  }
  std::printf("\n## Global localization, %d simulated runs of %.0f s (UST-10LX 270 deg / 1081 beams, 1 m/s, "
              "drifting odometry, %d boxes of unmapped furniture)\n\n", runs, duration, furniture);
  std::printf("| filter | success | median convergence [s] | p90 convergence [s] | hand-offs (wrong) | "
              "median hand-off [s] | CPU / update spread [ms] | CPU / update tracking [ms] |\n"
              "|---|---|---|---|---|---|---|---|\n");
  for (size_t v = 0; v < variants.size(); ++v) {
    std::vector<double> times, cpu_g, cpu_t, handoffs;
    int ok = 0, wrong = 0;
    for (const auto& r : results[v]) {
      if (r.converged) ++ok, times.push_back(r.convergence_time);
      if (!std::isnan(r.handoff_time)) handoffs.push_back(r.handoff_time), wrong += r.handoff_wrong;
      cpu_g.insert(cpu_g.end(), r.cpu_global.begin(), r.cpu_global.end());
      cpu_t.insert(cpu_t.end(), r.cpu_tracking.begin(), r.cpu_tracking.end());
    }
    std::printf("| %s | %d / %d | %.1f | %.1f | %zu (%d) | %.1f | %.1f | %.1f |\n", variants[v].name.c_str(), ok,
                runs, percentile(times, 0.5), percentile(times, 0.9), handoffs.size(), wrong,
                percentile(handoffs, 0.5), 1e3 * percentile(cpu_g, 0.5), 1e3 * percentile(cpu_t, 0.5));
  }
  std::printf("\nConverged = within 0.5 m of the truth from then on, reached within the first 95 %% of the run; "
              "hand-off = the first estimate HandoffMonitor would hand to the graph localizer (wrong: >= 0.5 m off); "
              "CPU = median wall time of one filter update (one core).\n");
  return 0;
}
