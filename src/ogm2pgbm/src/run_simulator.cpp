#include "ogm2pgbm/run_simulator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "ogm2pgbm/parallel.h"
#include "ogm2pgbm/pose_graph_map.h"

namespace ogm2pgbm {

namespace {

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

Rigid3 toRigid(const Pose2D& p) { return Rigid3::from2D(p.x, p.y, p.yaw); }
Pose2D toPose(const Rigid3& r) { return {r.translation.x(), r.translation.y(), r.yaw()}; }

// a^-1 * b: the motion from a to b in a's frame.
Pose2D between(const Pose2D& a, const Pose2D& b) { return toPose(toRigid(a).inverse() * toRigid(b)); }
Pose2D compose(const Pose2D& a, const Pose2D& b) { return toPose(toRigid(a) * toRigid(b)); }

// Ticks of a sensor running at `rate` from `first` to `end` (inclusive, with a little slack for rounding).
std::vector<double> schedule(double first, double end, double rate) {
  std::vector<double> t;
  for (long k = 0;; ++k) {
    const double s = first + static_cast<double>(k) / rate;
    if (s > end + 1e-9) break;
    t.push_back(s);
  }
  return t;
}

// A seed per scan so the noise of scan i does not depend on the thread that computes it.
uint64_t mix(uint64_t seed, uint64_t i) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (i + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// LaserScan ranges of cast beams: a hit within the sensor's limits, +Inf (no return, REP 117) otherwise.
// (bag_writer.h's toLaserRanges does the same on the ROS side; the core cannot link it.)
std::vector<float> laserRanges(const std::vector<RayResult>& rays, const LaserSpec& spec) {
  std::vector<float> out(rays.size(), std::numeric_limits<float>::infinity());
  for (size_t i = 0; i < rays.size(); ++i)
    if (rays[i].hit() && rays[i].range >= spec.range_min && rays[i].range <= spec.range_max)
      out[i] = static_cast<float>(rays[i].range);
  return out;
}

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

TimedTrajectory::TimedTrajectory(std::vector<TimedPose> samples) : samples_(std::move(samples)) {
  if (samples_.empty()) throw std::invalid_argument("the trajectory has no poses");
  for (size_t i = 1; i < samples_.size(); ++i)
    if (!(samples_[i].t > samples_[i - 1].t))
      throw std::invalid_argument("trajectory times must increase strictly (sample " + std::to_string(i) + " at t=" +
                                  fmt(samples_[i].t) + " s follows t=" + fmt(samples_[i - 1].t) + " s)");
}

Pose2D TimedTrajectory::at(double t) const {
  if (t <= samples_.front().t) return samples_.front().pose;
  if (t >= samples_.back().t) return samples_.back().pose;
  const auto it = std::upper_bound(samples_.begin(), samples_.end(), t,
                                   [](double v, const TimedPose& p) { return v < p.t; });
  const TimedPose& b = *it;
  const TimedPose& a = *(it - 1);
  const double f = (t - a.t) / (b.t - a.t);
  return {a.pose.x + f * (b.pose.x - a.pose.x), a.pose.y + f * (b.pose.y - a.pose.y),
          wrap(a.pose.yaw + f * wrap(b.pose.yaw - a.pose.yaw))};
}

std::vector<Disc> peopleAt(const std::vector<PersonTrack>& people, double t) {
  std::vector<Disc> out;
  for (const PersonTrack& p : people) {
    if (p.t.empty() || t < p.t.front() || t > p.t.back()) continue;
    const size_t j = static_cast<size_t>(std::upper_bound(p.t.begin(), p.t.end(), t) - p.t.begin());
    if (j >= p.t.size()) {
      out.push_back({p.x.back(), p.y.back(), p.radius});
      continue;
    }
    const size_t i = j - 1;
    const double f = (t - p.t[i]) / (p.t[j] - p.t[i]);
    out.push_back({p.x[i] + f * (p.x[j] - p.x[i]), p.y[i] + f * (p.y[j] - p.y[i]), p.radius});
  }
  return out;
}

LaserSpec hokuyoUst10lx() { return LaserSpec::fromFieldOfView(1081, 270.0 * M_PI / 180.0, 0.06, 10.0); }

std::vector<Pose2D> simulateWheelOdometry(const std::vector<Pose2D>& motion, const OdometryNoise& noise,
                                          double step_distance, double step_angle) {
  if (motion.empty()) return {};
  // Increment boundaries along the motion, and each tick's progress within its increment: distance plus
  // rotation weighted as 0.5 m per rad, so in-place turns progress too.
  std::vector<size_t> keys{0};
  std::vector<double> progress(motion.size(), 0.0);
  double d = 0.0, a = 0.0, c = 0.0;
  for (size_t i = 1; i < motion.size(); ++i) {
    const double dd = std::hypot(motion[i].x - motion[i - 1].x, motion[i].y - motion[i - 1].y);
    const double da = std::abs(wrap(motion[i].yaw - motion[i - 1].yaw));
    d += dd;
    a += da;
    c += dd + 0.5 * da;
    progress[i] = c;
    if (d >= step_distance || a >= step_angle || i + 1 == motion.size()) {
      keys.push_back(i);
      d = a = c = 0.0;
    }
  }
  std::vector<Pose2D> key_truth;
  for (size_t k : keys) key_truth.push_back(motion[k]);
  const std::vector<Pose2D> key_odom = simulateOdometry(key_truth, noise);

  std::vector<Pose2D> odom(motion.size());
  odom[0] = key_odom[0];
  for (size_t j = 0; j + 1 < keys.size(); ++j) {
    const size_t k0 = keys[j], k1 = keys[j + 1];
    const Pose2D true_step = between(motion[k0], motion[k1]);
    const Pose2D noisy_step = between(key_odom[j], key_odom[j + 1]);
    const Pose2D error = between(true_step, noisy_step);  // noisy_step = true_step * error
    const double total = progress[k1];
    for (size_t i = k0 + 1; i <= k1; ++i) {
      const double f = total > 0.0 ? progress[i] / total : 1.0;
      const Pose2D partial_error{f * error.x, f * error.y, f * error.yaw};
      odom[i] = compose(compose(key_odom[j], between(motion[k0], motion[i])), partial_error);
    }
    odom[k1] = key_odom[j + 1];  // exactly the model's increment at the boundary
  }
  return odom;
}

RunSimulator::RunSimulator(const bim_map_server::OccupancyMap& world, const RunSimulatorConfig& config)
    : world_(world), config_(config), caster_(world) {}

Pose2D RunSimulator::truthAt(const TimedTrajectory& trajectory, double t) const {
  const double start = trajectory.startTime();
  if (config_.kidnap.enabled() && t >= start + config_.kidnap.at) return trajectory.at(t + config_.kidnap.skip);
  return trajectory.at(t);
}

Pose2D RunSimulator::laserPose(const Pose2D& base) const {
  return compose(base, Pose2D{config_.laser_x, config_.laser_y, config_.laser_yaw});
}

std::vector<float> RunSimulator::castScan(const Pose2D& base, const std::vector<Disc>& people) const {
  const Pose2D l = laserPose(base);
  return laserRanges(caster_.scan(l.x, l.y, l.yaw, config_.laser, people), config_.laser);
}

SimulatedRun RunSimulator::simulate(const TimedTrajectory& trajectory, const std::vector<PersonTrack>& people) const {
  const RunSimulatorConfig& c = config_;
  if (!(c.scan_rate > 0.0) || !(c.odom_rate > 0.0)) throw std::invalid_argument("sensor rates must be > 0");
  if (c.scan_phase < 0.0) throw std::invalid_argument("the scan phase must be >= 0");
  if (c.range_noise < 0.0) throw std::invalid_argument("the range noise must be >= 0");
  if (!(c.noise_step_distance > 0.0) || !(c.noise_step_angle > 0.0))
    throw std::invalid_argument("odometry noise steps must be > 0");
  const double start = trajectory.startTime();
  double end = trajectory.endTime();
  if (c.kidnap.enabled()) {
    if (!(c.kidnap.skip > 0.0)) throw std::invalid_argument("the kidnapping needs a skip > 0 s");
    end -= c.kidnap.skip;
    if (start + c.kidnap.at >= end)
      throw std::invalid_argument("the kidnapping at " + fmt(c.kidnap.at) + " s (skipping " + fmt(c.kidnap.skip) +
                                  " s) does not fit into the trajectory's " + fmt(trajectory.endTime() - start) + " s");
  }

  SimulatedRun run;
  run.odom_times = schedule(start, end, c.odom_rate);
  run.scan_times = schedule(start + c.scan_phase, end, c.scan_rate);

  // Ground truth at every tick of either sensor.
  run.truth_times = run.odom_times;
  run.truth_times.insert(run.truth_times.end(), run.scan_times.begin(), run.scan_times.end());
  std::sort(run.truth_times.begin(), run.truth_times.end());
  run.truth_times.erase(std::unique(run.truth_times.begin(), run.truth_times.end(),
                                    [](double a, double b) { return std::abs(a - b) < 1e-9; }),
                        run.truth_times.end());
  for (double t : run.truth_times) {
    const Pose2D p = truthAt(trajectory, t);
    int cx, cy;
    if (!world_.worldToCell(p.x, p.y, &cx, &cy) || !caster_.isFree(cx, cy))
      throw std::invalid_argument("the robot would stand in a cell that is not free in the world at t=" +
                                  fmt(t - start) + " s (x=" + fmt(p.x) + ", y=" + fmt(p.y) +
                                  "): the trajectory is not drivable there");
    run.truth.push_back(p);
  }

  // The motion the wheels see: the truth, except that after a kidnapping the rest of the trajectory is moved
  // rigidly (J = T_before * T_after^-1) so that it continues where the robot was taken away.
  Pose2D jump{};
  if (c.kidnap.enabled()) {
    const Pose2D before = trajectory.at(start + c.kidnap.at);
    const Pose2D after = trajectory.at(start + c.kidnap.at + c.kidnap.skip);
    jump = compose(before, between(after, Pose2D{}));
  }
  std::vector<Pose2D> motion;
  motion.reserve(run.odom_times.size());
  for (double t : run.odom_times) {
    const Pose2D p = truthAt(trajectory, t);
    motion.push_back(c.kidnap.enabled() && t >= start + c.kidnap.at ? compose(jump, p) : p);
  }
  for (size_t i = 1; i < motion.size(); ++i)
    run.path_length += std::hypot(motion[i].x - motion[i - 1].x, motion[i].y - motion[i - 1].y);

  OdometryNoise noise = c.odometry;
  if (c.noise_free) noise.alpha1 = noise.alpha2 = noise.alpha3 = noise.alpha4 = 0.0;
  noise.seed = mix(c.seed, 0xD0D0);
  run.odom = simulateWheelOdometry(motion, noise, c.noise_step_distance, c.noise_step_angle);
  // Like a real robot's, the odometry starts at zero: the odom frame is where the robot was switched on.
  const Rigid3 to_odom = toRigid(run.odom.front()).inverse();
  for (Pose2D& o : run.odom) o = toPose(to_odom * toRigid(o));
  run.twist.resize(run.odom.size());
  for (size_t i = 0; i + 1 < run.odom.size(); ++i) {
    const Pose2D step = between(run.odom[i], run.odom[i + 1]);
    const double dt = run.odom_times[i + 1] - run.odom_times[i];
    run.twist[i] = {step.x / dt, step.yaw / dt};
  }
  if (run.odom.size() > 1) run.twist.back() = run.twist[run.twist.size() - 2];

  // Scans: independent per stamp, so they are cast in parallel.
  run.scans.resize(run.scan_times.size());
  const double inf = std::numeric_limits<float>::infinity();
  parallelFor(run.scan_times.size(), c.threads, [&](size_t i) {
    const double t = run.scan_times[i];
    std::vector<float> r = castScan(truthAt(trajectory, t), peopleAt(people, t));
    if (!c.noise_free && c.range_noise > 0.0) {
      std::mt19937_64 rng(mix(c.seed, i));
      std::normal_distribution<double> gauss(0.0, c.range_noise);
      for (float& v : r) {
        if (!std::isfinite(v)) continue;
        const double noisy = v + gauss(rng);
        v = noisy >= c.laser.range_min && noisy <= c.laser.range_max ? static_cast<float>(noisy)
                                                                       : static_cast<float>(inf);
      }
    }
    run.scans[i] = std::move(r);
  });
  return run;
}

}  // namespace ogm2pgbm
