// gmcl_replay: runs the GMCL filter core on a recorded bag (a bench sequence or a robot's bag), faster than
// real time and without ROS nodes, against the bag's ground truth: tracking RMSE from the true start pose,
// or global-localization convergence over many seeds. The same filter and parameters as the nodelet
// (parameter names as in README.md, given as name=value).
//
//   gmcl_replay --bag S2-1.bag --map design/STOREY.yaml [--global] [--runs N] [--seed S]
//               [--set name=value ...] [--csv errors.csv]
#include <mrpt/math/wrap2pi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "bim_map_server/map_io.h"
#include "gmcl_handoff/config_reader.h"
#include "gmcl_handoff/gmcl_filter.h"
#include "gmcl_handoff/handoff_monitor.h"
#include "ogm2pgbm/bag_reader.h"
#include "ogm2pgbm/statistics.h"

namespace {

using mrpt::math::TPose2D;
using gmcl_handoff::GmclConfig;
using ogm2pgbm::percentile;
using ogm2pgbm::rms;

TPose2D toTPose(const ogm2pgbm::Pose2D& p) { return TPose2D(p.x, p.y, p.yaw); }

// The odometry and true poses at `t`; false outside either recording.
bool posesAt(const ogm2pgbm::RecordedRun& rec, double t, TPose2D* odom, TPose2D* truth) {
  ogm2pgbm::Pose2D o, g;
  if (!ogm2pgbm::RecordedRun::at(rec.odom, t, &o) || !ogm2pgbm::RecordedRun::at(rec.truth, t, &g)) return false;
  *odom = toTPose(o), *truth = toTPose(g);
  return true;
}

// One filter update: its estimate, the error against the ground truth, and whether a hand-off went out.
struct Update {
  double t = 0.0;  // s after the first scan
  TPose2D pose;
  double err_trans = 0.0, err_rot = 0.0;  // m, rad
  double score = 0.0, consistency = 0.0;
  double cov_xx = 0.0, cov_yy = 0.0, cov_aa = 0.0, cov_xy = 0.0, cov_xa = 0.0, cov_ya = 0.0;
  bool handoff = false;
};

struct RunResult {
  std::vector<Update> history;  // per filter update
  double handoff_time = -1.0;                 // s after the first scan; < 0: never
  double handoff_error = 0.0;                 // m
  int handoffs = 0;
  double cpu_seconds = 0.0;             // CPU of the filter steps (calling thread), energy map build excluded
  std::vector<double> update_cpu;       // s per filter update (calling thread's CPU)
  double energy_seconds = 0.0;          // the energy map build (wall)
  std::vector<double> places;           // places that still explain the scans, per update
  double particles = 0.0;  // summed over updates
};

RunResult run(const ogm2pgbm::RecordedRun& rec, const bim_map_server::OccupancyMap& map, GmclConfig config, bool global,
              const TPose2D& start, bool until_converged) {
  gmcl_handoff::GmclFilter filter(config);
  filter.setMap(map);
  gmcl_handoff::HandoffMonitor monitor(config.handoff);
  if (global) {
    filter.requestGlobalLocalization();
  } else {
    mrpt::math::CMatrixDouble33 cov;
    cov.setZero();
    cov(0, 0) = config.initial_cov_xx, cov(1, 1) = config.initial_cov_yy, cov(2, 2) = config.initial_cov_aa;
    filter.initializeAround(start, cov);
    monitor.onFilterReset();
  }
  RunResult out;
  const double t0 = rec.scans.front().header.stamp.toSec();
  for (const auto& msg : rec.scans) {
    const double t = msg.header.stamp.toSec();
    TPose2D odom, truth;
    if (!posesAt(rec, t, &odom, &truth)) continue;
    auto mount = rec.mounts.find(msg.header.frame_id);
    gmcl_handoff::RangeScan scan;
    scan.stamp = t;
    scan.angle_min = msg.angle_min;
    scan.angle_increment = msg.angle_increment;
    scan.range_min = msg.range_min;
    scan.range_max = msg.range_max;
    scan.ranges = msg.ranges;
    scan.laser_pose = mount == rec.mounts.end() ? TPose2D() : toTPose(mount->second);
    const auto rep = filter.process(odom, scan);
    out.cpu_seconds += rep.cpu_seconds;
    out.energy_seconds += rep.energy_seconds;
    if (!rep.updated) continue;
    out.update_cpu.push_back(rep.cpu_seconds);
    out.places.push_back(static_cast<double>(filter.estimate().places.count));
    out.particles += filter.estimate().particles;
    if (rep.spread) monitor.onFilterReset();
    const auto& e = filter.estimate();
    const double et = std::hypot(e.pose.x - truth.x, e.pose.y - truth.y);
    Update u;
    u.t = t - t0;
    u.pose = e.pose;
    u.err_trans = et;
    u.err_rot = std::abs(mrpt::math::wrapToPi(e.pose.phi - truth.phi));
    u.score = e.match_score;
    u.consistency = e.consistency;
    u.cov_xx = e.cov(0, 0), u.cov_yy = e.cov(1, 1), u.cov_aa = e.cov(2, 2);
    u.cov_xy = e.cov(0, 1), u.cov_xa = e.cov(0, 2), u.cov_ya = e.cov(1, 2);
    u.handoff = monitor.onEstimate(t, e.cov, e.match_score, e.places);
    if (u.handoff && out.handoffs++ == 0) out.handoff_time = t - t0, out.handoff_error = et;
    out.history.push_back(u);
    monitor.onTime(t);
    // Early stop: converged (within 0.5 m for the last 2 s of updates) and the first hand-off made.
    if (until_converged && out.handoffs > 0 && et < 0.5) {
      const auto& v = out.history;
      double good_since = v.back().t;
      for (size_t k = v.size(); k-- > 0 && v[k].err_trans < 0.5;) good_since = v[k].t;
      if (v.back().t - good_since >= 2.0) break;
    }
  }
  return out;
}

// The bench's convergence (bench/scenario_bench/metrics.py): the first update from which the error stays
// below 0.5 m for 2 s.
double convergenceTime(const RunResult& r) {
  const auto& v = r.history;
  const size_t n = v.size();
  double next_bad = INFINITY;
  double tc = -1.0;
  for (size_t k = n; k-- > 0;) {
    if (v[k].err_trans >= 0.5) next_bad = v[k].t;
    else if (next_bad > v[k].t + 2.0 && v.back().t >= v[k].t + 2.0) tc = v[k].t;
  }
  return tc;
}

int usage(const char* why) {
  std::fprintf(stderr,
               "%s\nusage: gmcl_replay --bag BAG --map MAP.yaml [--global [--until-converged]] [--runs N] [--seed S]\n"
               "                   [--set name=value ...] [--params FILE.yaml] [--csv FILE] [--estimates FILE]\n"
               "                   [--scan /scan] [--odom /odom]\n"
               "                   [--truth /ground_truth]\n"
               "  Tracking (default): starts at the bag's first true pose; prints RMSE per run.\n"
               "  --global: global localization; prints success, convergence and hand-off times.\n"
               "  --until-converged: with --global, end each run once it converged (2 s within 0.5 m) and handed off\n"
               "    (the RMSE then covers only that stretch).\n"
               "  --set: any GMCL parameter of README.md (e.g. --set use_ser=false --set max_particles=3000).\n"
               "  --params: a yaml of GMCL parameters (name: value, as the launch file's params:=); --set wins.\n"
               "  --estimates: every filter update's estimate as gmcl_pose carries it (stamp, pose, covariance and\n"
               "  whether a hand-off went out), for the bench.\n",
               why);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string bag_path, map_path, csv_path, estimates_path, params_path;
  ogm2pgbm::RecordedRunTopics topics;
  bool global = false, until_converged = false;
  int runs = 1;
  unsigned seed = 1;
  std::map<std::string, std::string> sets;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    try {
      if (a == "--bag") bag_path = value();
      else if (a == "--map") map_path = value();
      else if (a == "--global") global = true;
      else if (a == "--until-converged") until_converged = true;
      else if (a == "--runs") runs = std::stoi(value());
      else if (a == "--seed") seed = static_cast<unsigned>(std::stoul(value()));
      else if (a == "--csv") csv_path = value();
      else if (a == "--estimates") estimates_path = value();
      else if (a == "--params") params_path = value();
      else if (a == "--scan") topics.scan = value();
      else if (a == "--odom") topics.odom = value();
      else if (a == "--truth") topics.truth = value();
      else if (a == "--set") {
        const std::string kv = value();
        if (!gmcl_handoff::KeyValueSource::parseAssignment(kv, &sets)) return usage(("--set " + kv + ": expected name=value").c_str());
      } else if (a == "-h" || a == "--help") return usage("");
      else return usage(("unknown argument " + a).c_str());
    } catch (const std::exception& e) {
      return usage(e.what());
    }
  }
  if (bag_path.empty() || map_path.empty()) return usage("--bag and --map are required");
  if (!params_path.empty()) {
    // The yaml a launch file's params:= would load: name: value pairs; an explicit --set wins.
    try {
      const YAML::Node doc = YAML::LoadFile(params_path);
      if (!doc.IsMap()) throw YAML::Exception(YAML::Mark::null_mark(), "expected a mapping name: value");
      for (const auto& kv : doc) {
        if (!kv.second.IsScalar())
          throw YAML::Exception(kv.second.Mark(), "the value of " + kv.first.as<std::string>() + " is not a scalar");
        sets.emplace(kv.first.as<std::string>(), kv.second.as<std::string>());
      }
    } catch (const YAML::Exception& e) {
      std::fprintf(stderr, "gmcl_replay: %s: %s\n", params_path.c_str(), e.what());
      return 2;
    }
  }
  if (runs < 1) return usage("--runs must be at least 1");

  GmclConfig base;
  base.handoff.enabled = true;
  bool bad = false;
  gmcl_handoff::KeyValueSource source(sets, [&](const std::string& m) {
    std::fprintf(stderr, "gmcl_replay: %s\n", m.c_str());
    bad = true;
  });
  gmcl_handoff::readGmclConfig(source, &base, [&](const std::string& m) {
    std::fprintf(stderr, "gmcl_replay: %s\n", m.c_str());
    bad = true;
  });
  for (const auto& name : source.unused()) {
    std::fprintf(stderr, "gmcl_replay: --set %s: no such GMCL parameter\n", name.c_str());
    bad = true;
  }
  if (bad) return 2;

  std::optional<ogm2pgbm::RecordedRun> loaded;
  bim_map_server::OccupancyMap map;
  try {
    map = bim_map_server::loadMap(map_path);
    loaded = ogm2pgbm::readRecordedRun(bag_path, topics);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gmcl_replay: %s\n", e.what());
    return 1;
  }
  const ogm2pgbm::RecordedRun& rec = *loaded;
  const TPose2D start = toTPose(rec.truth.at(rec.scans.front().header.stamp.toSec()));
  const double duration = rec.scans.back().header.stamp.toSec() - rec.scans.front().header.stamp.toSec();
  std::printf("bag %s: %zu scans over %.1f s; map %s; %s, %d run(s) from seed %u\n", bag_path.c_str(),
              rec.scans.size(), duration, map_path.c_str(), global ? "global localization" : "tracking", runs, seed);

  std::ofstream csv;
  if (!csv_path.empty()) {
    csv.open(csv_path);
    if (!csv) {
      std::fprintf(stderr, "gmcl_replay: cannot write %s\n", csv_path.c_str());
      return 1;
    }
    csv << "run,t,x,y,yaw,err_trans_m,err_rot_deg,match_score,consistency,cov_xx,cov_yy,cov_aa,handoff\n";
  }
  std::ofstream estimates;
  if (!estimates_path.empty()) {
    estimates.open(estimates_path);
    if (!estimates) {
      std::fprintf(stderr, "gmcl_replay: cannot write %s\n", estimates_path.c_str());
      return 1;
    }
    estimates << "run,stamp,x,y,yaw,cov_xx,cov_xy,cov_xa,cov_yy,cov_ya,cov_aa,handoff\n";
    estimates.precision(17);  // stamps of 1.7e9 s to the microsecond
  }
  const double first_stamp = rec.scans.front().header.stamp.toSec();
  std::vector<double> conv_times, handoff_times, rmse_t, rmse_r, cpu_per_update, energy_build;
  int successes = 0, wrong_handoffs = 0;
  for (int k = 0; k < runs; ++k) {
    GmclConfig c = base;
    c.seed = seed + k;
    const auto wall0 = std::chrono::steady_clock::now();
    RunResult r;
    try {
      r = run(rec, map, c, global, start, until_converged);
    } catch (const std::exception& e) {  // a map the filter cannot use, a parameter it refuses
      std::fprintf(stderr, "gmcl_replay: %s: %s\n", map_path.c_str(), e.what());
      return 1;
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    for (const Update& u : r.history)
      if (csv)
        csv << k << ',' << u.t << ',' << u.pose.x << ',' << u.pose.y << ',' << u.pose.phi << ',' << u.err_trans << ','
            << u.err_rot * 180.0 / M_PI << ',' << u.score << ',' << u.consistency << ',' << u.cov_xx << ',' << u.cov_yy
            << ',' << u.cov_aa << ',' << u.handoff << '\n';
    for (const Update& u : r.history)
      if (estimates)
        estimates << k << ',' << first_stamp + u.t << ',' << u.pose.x << ',' << u.pose.y << ',' << u.pose.phi << ','
                  << u.cov_xx << ',' << u.cov_xy << ',' << u.cov_xa << ',' << u.cov_yy << ',' << u.cov_ya << ','
                  << u.cov_aa << ',' << u.handoff << '\n';
    cpu_per_update.insert(cpu_per_update.end(), r.update_cpu.begin(), r.update_cpu.end());
    if (r.energy_seconds > 0.0) energy_build.push_back(r.energy_seconds);
    const double tc = global ? convergenceTime(r) : 0.0;
    const bool ok = global ? (tc >= 0.0 && tc <= 0.95 * duration) : true;
    size_t from = 0;
    if (global && ok)
      while (from < r.history.size() && r.history[from].t < tc) ++from;
    std::vector<double> err_trans, err_rot;
    for (const Update& u : r.history) err_trans.push_back(u.err_trans), err_rot.push_back(u.err_rot);
    const double et = rms(err_trans, from), er = rms(err_rot, from) * 180.0 / M_PI;
    double worst = 0.0;
    for (size_t i = from; i < err_trans.size(); ++i) worst = std::max(worst, err_trans[i]);
    if (r.handoffs && r.handoff_error > 0.5) ++wrong_handoffs;
    if (ok) {
      ++successes;
      rmse_t.push_back(et), rmse_r.push_back(er);
      if (global) conv_times.push_back(tc);
    }
    if (r.handoff_time >= 0.0) handoff_times.push_back(r.handoff_time);
    if (global)
      std::printf("run %2d (seed %u): %s%s, hand-off %s (%.2f m off, %d sent), then RMSE %.2f cm / %.2f deg, "
                  "max %.2f m, %zu updates, %.1f s wall\n",
                  k, c.seed, ok ? "converged at " : "did not converge", ok ? (std::to_string(tc) + " s").c_str() : "",
                  r.handoff_time >= 0 ? (std::to_string(r.handoff_time) + " s").c_str() : "never", r.handoff_error,
                  r.handoffs, 100.0 * et, er, worst, r.history.size(), wall);
    else
      std::printf("run %2d (seed %u): RMSE %.2f cm / %.2f deg, max %.2f m, %zu updates, %.1f ms CPU per update, "
                  "%.0f particles on average, %.1f s wall\n",
                  k, c.seed, 100.0 * et, er, worst, r.history.size(), 1e3 * percentile(r.update_cpu, 0.5),
                  r.particles / std::max<size_t>(1, r.history.size()), wall);
  }
  std::printf("summary: %d/%d %s", successes, runs, global ? "converged" : "runs");
  if (global && !conv_times.empty())
    std::printf(", convergence median %.2f s p90 %.2f s", percentile(conv_times, 0.5), percentile(conv_times, 0.9));
  if (!handoff_times.empty())
    std::printf(", first hand-off median %.2f s (%d of %d more than 0.5 m off)", percentile(handoff_times, 0.5),
                wrong_handoffs, static_cast<int>(handoff_times.size()));
  if (!rmse_t.empty())
    std::printf(", RMSE median %.2f cm / %.2f deg", 100.0 * percentile(rmse_t, 0.5), percentile(rmse_r, 0.5));
  if (!cpu_per_update.empty()) {
    double sum = 0.0;
    for (double v : cpu_per_update) sum += v;
    std::printf(", %.1f ms CPU per update (median of %zu updates; p90 %.1f, mean %.1f ms)", 1e3 * percentile(cpu_per_update, 0.5),
                cpu_per_update.size(), 1e3 * percentile(cpu_per_update, 0.9), 1e3 * sum / cpu_per_update.size());
  }
  if (!energy_build.empty()) std::printf(", energy map %.2f s", percentile(energy_build, 0.5));
  std::printf("\n");
  return 0;
}
