// graph_localizer_replay: runs the graph localizer core on a recorded bag (a bench sequence or a robot's bag with
// ground truth), as fast as one thread can, without ROS nodes: tracking accuracy against the bag's ground truth
// and the per-scan processing time (preprocessing + localizer, what the nodelet's processing_time reports minus
// tf lookups). The same core and parameter names as the nodelet (README.md), given as name=value.
//
//   graph_localizer_replay --bag S2-1.bag --pbstream MAP.pbstream [--global] [--set name=value ...]
//                          [--csv errors.csv] [--estimates poses.csv] [--scan /scan] [--odom /odom]
//                          [--truth /ground_truth]
//
// Pin it to one core for the timing figures: taskset -c 0 graph_localizer_replay ...
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <sys/resource.h>
#include <time.h>

#include "bim_map_server/parameter_source.h"
#include "graph_localizer/config_reader.h"
#include "graph_localizer/graph_localizer.h"
#include "graph_localizer/scan_preprocessor.h"
#include "ogm2pgbm/bag_reader.h"
#include "ogm2pgbm/statistics.h"

namespace {

// CPU time of the calling thread [ms]: the per-scan figures are the main thread's work (a local submap rebuild
// on the worker thread is waited for only when the bag is replayed much faster than real time).
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * ts.tv_sec + 1e-6 * ts.tv_nsec;
}

using graph_localizer::Pose2;
using ogm2pgbm::percentile;
using ogm2pgbm::rms;

Pose2 toPose2(const ogm2pgbm::Pose2D& p) { return Pose2(p.x, p.y, p.yaw); }

int usage(const char* why) {
  std::fprintf(stderr,
               "%s\nusage: graph_localizer_replay --bag BAG --pbstream MAP.pbstream [--global | --handoff T,X,Y,YAW ...]\n"
               "                              [--set name=value ...] [--csv FILE] [--estimates FILE] [--scan /scan]\n"
               "                              [--odom /odom] [--truth /ground_truth]\n"
               "  Tracking (default): starts at the bag's first true pose (as initial_pose_* with the search);\n"
               "  --global: no initial pose (whole-map search). Prints the RMSE over the tracked scans, the final\n"
               "  error, lost episodes and the processing time per scan and per node (median / p99 / max).\n"
               "  --handoff: GMCL's hand-off poses (T s after the first scan; e.g. from gmcl_replay --csv), taken as the\n"
               "  nodelet takes them (searched around, not trusted) until it first tracks; starts waiting for the first.\n"
               "  --set: any graph_localizer parameter of README.md (e.g. --set truncation=0.08).\n"
               "  --estimates: the poses the nodelet publishes on graph_pose (while tracking), one per line:\n"
               "  stamp,x,y,yaw and the covariance cov_xx,cov_xy,cov_xa,cov_yy,cov_ya,cov_aa (the bench reads it).\n",
               why);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string bag_path, pbstream_path, csv_path, estimates_path;
  ogm2pgbm::RecordedRunTopics topics;
  bool global = false;
  std::map<std::string, std::string> sets;
  std::vector<std::pair<double, Pose2>> handoffs;  // (s after the first scan, pose), in time order
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") return usage("");
    if (a == "--global") {
      global = true;
      continue;
    }
    if (i + 1 >= argc) return usage((a + " needs a value").c_str());
    const std::string v = argv[++i];
    if (a == "--bag") bag_path = v;
    else if (a == "--pbstream") pbstream_path = v;
    else if (a == "--csv") csv_path = v;
    else if (a == "--estimates") estimates_path = v;
    else if (a == "--scan") topics.scan = v;
    else if (a == "--odom") topics.odom = v;
    else if (a == "--truth") topics.truth = v;
    else if (a == "--handoff") {
      double t = 0.0, x = 0.0, y = 0.0, yaw = 0.0;
      char end = 0;
      if (std::sscanf(v.c_str(), "%lf,%lf,%lf,%lf%c", &t, &x, &y, &yaw, &end) != 4 || !std::isfinite(t + x + y + yaw))
        return usage(("--handoff " + v + ": expected T,X,Y,YAW (s, m, m, rad)").c_str());
      if (!handoffs.empty() && t < handoffs.back().first) return usage("--handoff: give them in time order");
      handoffs.emplace_back(t, Pose2(x, y, yaw));
    }
    else if (a == "--set") {
      if (!bim_map_server::KeyValueSource::parseAssignment(v, &sets))
        return usage(("--set " + v + ": expected name=value").c_str());
    } else return usage(("unknown argument " + a).c_str());
  }
  if (bag_path.empty() || pbstream_path.empty()) return usage("--bag and --pbstream are required");
  if (global && !handoffs.empty()) return usage("--global and --handoff exclude each other");

  bool bad = false;
  bim_map_server::KeyValueSource source(sets, [&](const std::string& m) {
    std::fprintf(stderr, "graph_localizer_replay: %s\n", m.c_str());
    bad = true;
  });
  const graph_localizer::LocalizerConfig config = graph_localizer::readLocalizerConfig(source);
  for (const auto& name : source.unused()) {
    std::fprintf(stderr, "graph_localizer_replay: --set %s: no such graph_localizer parameter\n", name.c_str());
    bad = true;
  }
  if (bad) return 2;

  std::optional<ogm2pgbm::RecordedRun> loaded;
  std::shared_ptr<graph_localizer::FrozenMap> map;
  const auto load0 = std::chrono::steady_clock::now();
  try {
    map = graph_localizer::FrozenMap::load(pbstream_path, config.grid);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "graph_localizer_replay: %s\n", e.what());
    return 1;
  }
  const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - load0).count();
  try {
    loaded = ogm2pgbm::readRecordedRun(bag_path, topics);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "graph_localizer_replay: %s\n", e.what());
    return 1;
  }
  const ogm2pgbm::RecordedRun& rec = *loaded;
  const double t0 = rec.scans.front().header.stamp.toSec();
  const double duration = rec.scans.back().header.stamp.toSec() - t0;
  std::printf("bag %s: %zu scans (%zu beams) over %.1f s; pbstream %s (%zu submaps, loaded in %.2f s); %s\n",
              bag_path.c_str(), rec.scans.size(), rec.scans.front().ranges.size(), duration, pbstream_path.c_str(),
              map->submaps().size(), load_s,
              global ? "global localization" : handoffs.empty() ? "tracking from the true start pose" : "waiting for hand-offs");

  std::ofstream csv;
  if (!csv_path.empty()) {
    csv.open(csv_path);
    if (!csv) {
      std::fprintf(stderr, "graph_localizer_replay: cannot write %s\n", csv_path.c_str());
      return 1;
    }
    csv << "t,state,x,y,yaw,true_x,true_y,true_yaw,err_trans_m,err_rot_deg,score,violation,processing_ms,new_node,event,lines_near_walls,lines_used,line_agreement\n";
  }

  std::ofstream estimates;
  if (!estimates_path.empty()) {
    estimates.open(estimates_path);
    if (!estimates) {
      std::fprintf(stderr, "graph_localizer_replay: cannot write %s\n", estimates_path.c_str());
      return 1;
    }
    estimates << "stamp,x,y,yaw,cov_xx,cov_xy,cov_xa,cov_yy,cov_ya,cov_aa\n";
    estimates.precision(17);  // stamps of 1.7e9 s to the microsecond
  }

  graph_localizer::ScanPreprocessor preprocessor(config.scan);
  graph_localizer::GraphLocalizer localizer(map, config);
  if (global) localizer.startGlobalLocalization();
  else if (handoffs.empty()) localizer.setPose(toPose2(rec.truth.at(t0)), true);
  size_t next_handoff = 0;

  std::vector<double> err_t, err_r, scan_ms, node_ms;
  double first_tracking = -1.0, final_error = NAN, final_rot = NAN, worst = 0.0;
  // Seconds tracked, of them more than 0.5 m off (a look-alike taken for the truth), and since when the
  // estimate is tracking within 0.5 m for good.
  double tracked_s = 0.0, wrong_s = 0.0, right_since = 0.0, previous_t = NAN;
  int lost_episodes = 0, skipped = 0;
  graph_localizer::LocalizerState previous = localizer.state();
  const auto wall0 = std::chrono::steady_clock::now();
  for (const auto& msg : rec.scans) {
    const double t = msg.header.stamp.toSec();
    ogm2pgbm::Pose2D odom, truth;
    if (!ogm2pgbm::RecordedRun::at(rec.odom, t, &odom) || !ogm2pgbm::RecordedRun::at(rec.truth, t, &truth)) {
      ++skipped;
      continue;
    }
    auto mount = rec.mounts.find(msg.header.frame_id);
    const Pose2 laser = mount == rec.mounts.end() ? Pose2() : toPose2(mount->second);
    // A sweeping laser: the odometry's motion over the sweep, as the nodelet takes it from tf.
    std::optional<graph_localizer::SweepMotion> sweep;
    ogm2pgbm::Pose2D odom_end;
    if (preprocessor.deskews() && msg.time_increment > 0.0f && msg.ranges.size() > 1 &&
        ogm2pgbm::RecordedRun::at(rec.odom, t + msg.time_increment * (msg.ranges.size() - 1), &odom_end))
      sweep = graph_localizer::SweepMotion{toPose2(odom).between(toPose2(odom_end))};
    const double c0 = threadCpuMs();
    graph_localizer::ScanStats stats;
    const auto points = preprocessor.process(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min,
                                             msg.range_max, laser, &stats, sweep ? &*sweep : nullptr);
    if (points.empty() || !stats.bad_geometry.empty()) {
      ++skipped;
      continue;
    }
    // GMCL's hand-offs as the nodelet takes them (searched around, not trusted), until the localizer first
    // tracks: a GMCL run on its own goes on from its own estimate, while in the system it restarts its global
    // localization when the graph localizer is lost (the system rostests cover that).
    for (; next_handoff < handoffs.size() && handoffs[next_handoff].first <= t - t0; ++next_handoff) {
      if (first_tracking >= 0.0) continue;
      const Pose2& h = handoffs[next_handoff].second;
      localizer.setPose(h, true, /*trusted=*/false);
      if (csv) csv << (t - t0) << ",handoff," << h.x << ',' << h.y << ',' << h.yaw << ",,,,,,,,,,handoff\n";
    }
    const graph_localizer::LocalizerUpdate u = localizer.addScan(t, points, toPose2(odom));
    const double ms = threadCpuMs() - c0;
    scan_ms.push_back(ms);
    if (u.new_node) node_ms.push_back(ms);
    if (u.state == graph_localizer::LocalizerState::kLost && previous != graph_localizer::LocalizerState::kLost) {
      ++lost_episodes;
      std::printf("LOST at %.2f s: %s\n", t - t0, u.detail.c_str());
    } else if (u.event == "corrected" || u.event == "relocalized" || u.event == "relocalization candidate" ||
               u.event == "candidate rejected") {
      std::printf("%s at %.2f s: %s\n", u.event.c_str(), t - t0, u.detail.c_str());
    }
    previous = u.state;
    // Errors of every pose (the CSV shows them while lost too); the figures count the tracked ones.
    const double et = u.has_pose ? std::hypot(u.pose.x - truth.x, u.pose.y - truth.y) : NAN;
    const double er = u.has_pose ? std::abs(graph_localizer::normalizeAngle(u.pose.yaw - truth.yaw)) * 180.0 / M_PI : NAN;
    const bool tracking = u.state == graph_localizer::LocalizerState::kTracking && u.has_pose;
    if (tracking && std::isfinite(previous_t)) {
      tracked_s += t - previous_t;
      if (et > 0.5) wrong_s += t - previous_t;
    }
    if (!tracking || et > 0.5) right_since = t - t0;
    previous_t = t;
    if (tracking && estimates) {
      const Eigen::Matrix3d& c = u.covariance;
      estimates << t << ',' << u.pose.x << ',' << u.pose.y << ',' << u.pose.yaw << ',' << c(0, 0) << ',' << c(0, 1) << ','
                << c(0, 2) << ',' << c(1, 1) << ',' << c(1, 2) << ',' << c(2, 2) << '\n';
    }
    if (tracking) {
      if (first_tracking < 0.0) first_tracking = t - t0;
      err_t.push_back(et), err_r.push_back(er);
      worst = std::max(worst, et);
      final_error = et, final_rot = er;
    }
    if (csv)
      csv << t - t0 << ',' << graph_localizer::toString(u.state) << ',' << u.pose.x << ',' << u.pose.y << ','
          << u.pose.yaw << ',' << truth.x << ',' << truth.y << ',' << truth.yaw << ',' << et << ',' << er << ',' << u.score << ',' << u.violation << ',' << ms << ','
          << u.new_node << ',' << u.event << ',' << u.lines_near_walls << ',' << u.lines_used << ',' << u.line_agreement << '\n';
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (err_t.empty()) {
    std::printf("never tracking: %zu scans processed, %d skipped, %d lost episodes\n", scan_ms.size(), skipped,
                lost_episodes);
    return 3;
  }
  std::printf("tracking from %.2f s on %zu of %zu scans: RMSE %.2f cm / %.3f deg, median %.2f cm / %.3f deg, "
              "p99 %.2f cm / %.3f deg, max %.2f cm, final %.2f cm / %.3f deg; %d lost episode(s), %d scan(s) skipped\n",
              first_tracking, err_t.size(), rec.scans.size(), 100.0 * rms(err_t), rms(err_r),
              100.0 * percentile(err_t, 0.5), percentile(err_r, 0.5), 100.0 * percentile(err_t, 0.99),
              percentile(err_r, 0.99), 100.0 * worst, 100.0 * final_error, final_rot, lost_episodes, skipped);
  std::printf("tracking for %.1f s, %.1f s of it more than 0.5 m off; within 0.5 m for good from %.1f s\n", tracked_s,
              wrong_s, right_since);
  std::printf("processing time per scan: median %.3f ms, p99 %.3f ms, max %.3f ms; per node (%zu): median %.3f ms, "
              "p99 %.3f ms, max %.3f ms; %.1f s wall for %.1f s of data (%.0fx real time)\n",
              percentile(scan_ms, 0.5), percentile(scan_ms, 0.99), percentile(scan_ms, 1.0), node_ms.size(),
              percentile(node_ms, 0.5), percentile(node_ms, 0.99), percentile(node_ms, 1.0), wall, duration,
              duration / std::max(wall, 1e-9));
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double process_ms = 1e3 * (usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                            1e-3 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  const double worker_ms = process_ms - threadCpuMs();
  std::printf("the localizer's worker thread (local submap rebuilds): %.2f s CPU over %.1f s of data (%.1f %% of a core)\n",
              1e-3 * worker_ms, duration, 0.1 * worker_ms / std::max(duration, 1e-9));
  return 0;
}
