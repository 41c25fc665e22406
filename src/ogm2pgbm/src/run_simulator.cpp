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

RunSimulatorConfig hokuyoUst10lxRun() {
  RunSimulatorConfig c;
  // urg_node reports the UST-10LX's limits as 0.02-30 m; the datasheet rates it to 10 m (at 10 % reflectance).
  c.laser = LaserSpec::fromFieldOfView(1081, 270.0 * M_PI / 180.0, 0.02, 30.0);
  LidarEffects& e = c.lidar;
  e.mixed_pixel_probability = 0.3;
  e.mixed_pixel_min_gap = 0.1;
  e.glass_return_normal = 0.8;
  e.glass_return_oblique = 0.05;
  e.glass_lobe_exponent = 8.0;
  e.grazing_dropout_start_deg = 75.0;
  e.rated_range = 10.0;
  e.detection_range = 25.0;
  e.no_return = NoReturn::kBelowRangeMin;
  e.error_code_range = 0.001;
  e.sweep = true;
  return c;
}

double beamTimeIncrement(const RunSimulatorConfig& c) {
  return c.lidar.sweep && c.scan_rate > 0.0 ? std::abs(c.laser.angle_increment) / (2.0 * M_PI * c.scan_rate) : 0.0;
}

RunSimulator::RunSimulator(const bim_map_server::OccupancyMap& world, const RunSimulatorConfig& config)
    : grid_(&world), config_(config), caster_(std::make_unique<RayCaster>(world)) {}

RunSimulator::RunSimulator(const MeshWorld& world, const RunSimulatorConfig& config,
                           const bim_map_server::OccupancyMap* drivable)
    : grid_(drivable), mesh_(&world), config_(config) {
  if (grid_) caster_ = std::make_unique<RayCaster>(*grid_);
}

Pose2D RunSimulator::truthAt(const TimedTrajectory& trajectory, double t) const {
  const double start = trajectory.startTime();
  if (config_.kidnap.enabled() && t >= start + config_.kidnap.at) return trajectory.at(t + config_.kidnap.skip);
  return trajectory.at(t);
}

Pose2D RunSimulator::laserPose(const Pose2D& base) const {
  return compose(base, Pose2D{config_.laser_x, config_.laser_y, config_.laser_yaw});
}

float RunSimulator::noReturn() const {
  switch (config_.noise_free ? NoReturn::kInfinity : config_.lidar.no_return) {
    case NoReturn::kNaN: return std::numeric_limits<float>::quiet_NaN();
    case NoReturn::kBelowRangeMin: return static_cast<float>(config_.lidar.error_code_range);
    case NoReturn::kInfinity: break;
  }
  return std::numeric_limits<float>::infinity();
}

RunSimulator::Echo RunSimulator::traceBeam(const Pose2D& l, double angle, const std::vector<Disc>& discs,
                                           std::mt19937_64* rng) const {
  const LidarEffects& e = config_.lidar;
  const bool falloff = rng && e.detection_range > 0.0 && e.detection_range > e.rated_range;
  const double reach = falloff ? std::min(config_.laser.range_max, e.detection_range) : config_.laser.range_max;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double dx = std::cos(angle), dy = std::sin(angle);
  Echo echo;
  double cos_incidence = 1.0;
  if (mesh_) {
    const double origin[3] = {l.x, l.y, config_.floor_z + config_.laser_z};
    const double dir[3] = {dx, dy, 0.0};
    double t_near = 0.0;
    for (int surfaces = 0; surfaces < 16; ++surfaces) {
      const MeshHit h = mesh_->cast(origin, dir, t_near, reach);
      if (!h.hit) break;
      if (h.surface == Surface::kGlass && rng) {
        const double p = e.glass_return_oblique +
                         (e.glass_return_normal - e.glass_return_oblique) * std::pow(h.cos_incidence, e.glass_lobe_exponent);
        if (uniform(*rng) >= p) {  // through the pane
          t_near = h.range + 1e-4;
          continue;
        }
      }
      echo = {true, h.range};
      cos_incidence = h.cos_incidence;
      break;
    }
  } else {
    const RayResult r = caster_->cast(l.x, l.y, angle, reach);
    if (r.hit()) echo = {true, r.range};
  }
  for (const Disc& d : discs) {
    const double t = rayDiscDistance(l.x, l.y, dx, dy, d);
    if (t > 0.0 && t <= reach && (!echo.hit || t < echo.range)) {
      echo = {true, t};
      cos_incidence = 1.0;  // people are drawn as round and rough: no grazing dropouts
    }
  }
  if (!echo.hit || !rng) return echo;
  if (e.grazing_dropout_start_deg < 90.0) {
    const double incidence = std::acos(std::clamp(cos_incidence, 0.0, 1.0)) * 180.0 / M_PI;
    if (incidence > e.grazing_dropout_start_deg &&
        uniform(*rng) < (incidence - e.grazing_dropout_start_deg) / (90.0 - e.grazing_dropout_start_deg))
      return {};
  }
  if (falloff && echo.range > e.rated_range &&
      uniform(*rng) < (echo.range - e.rated_range) / (e.detection_range - e.rated_range))
    return {};
  return echo;
}

std::vector<float> RunSimulator::castScan(const Pose2D& base, const std::vector<Disc>& people) const {
  const Pose2D l = laserPose(base);
  std::vector<float> out(config_.laser.num_beams, std::numeric_limits<float>::infinity());
  for (int i = 0; i < config_.laser.num_beams; ++i) {
    const Echo echo = traceBeam(l, l.yaw + config_.laser.angle(i), people, nullptr);
    if (echo.hit && echo.range >= config_.laser.range_min && echo.range <= config_.laser.range_max)
      out[i] = static_cast<float>(echo.range);
  }
  return out;
}

std::vector<float> RunSimulator::simulateScan(const TimedTrajectory& trajectory, double t,
                                              const std::vector<PersonTrack>& people, uint64_t scan_seed) const {
  const RunSimulatorConfig& c = config_;
  const LidarEffects& e = c.lidar;
  const bool ideal = c.noise_free;
  std::mt19937_64 rng(scan_seed);
  std::mt19937_64* effects = ideal ? nullptr : &rng;
  const double dt = beamTimeIncrement(c);
  const int n = c.laser.num_beams;
  std::vector<Echo> echoes(n);
  if (dt > 0.0) {
    // The mirror sweeps: every beam from where the laser is when it fires. Over a sweep (under 25 ms) the
    // robot's and the people's motion is interpolated between the sweep's first and last beam.
    const double span = (n - 1) * dt;
    const Pose2D b0 = truthAt(trajectory, t), b1 = truthAt(trajectory, t + span);
    const std::vector<Disc> d0 = peopleAt(people, t), d1 = peopleAt(people, t + span);
    const bool same_people = d0.size() == d1.size();
    const double jump = trajectory.startTime() + c.kidnap.at;
    const bool kidnapped_now = c.kidnap.enabled() && t < jump && t + span >= jump;  // then beam by beam
    std::vector<Disc> discs = d0;
    for (int i = 0; i < n; ++i) {
      const double f = n > 1 ? static_cast<double>(i) / (n - 1) : 0.0;
      const Pose2D bi = kidnapped_now ? truthAt(trajectory, t + i * dt)
                                      : Pose2D{b0.x + f * (b1.x - b0.x), b0.y + f * (b1.y - b0.y),
                                               wrap(b0.yaw + f * wrap(b1.yaw - b0.yaw))};
      const Pose2D l = laserPose(bi);
      if (same_people)
        for (size_t k = 0; k < discs.size(); ++k)
          discs[k] = {d0[k].x + f * (d1[k].x - d0[k].x), d0[k].y + f * (d1[k].y - d0[k].y), d0[k].radius};
      else
        discs = peopleAt(people, t + i * dt);  // someone appears or leaves during the sweep
      echoes[i] = traceBeam(l, l.yaw + c.laser.angle(i), discs, effects);
    }
  } else {
    const Pose2D l = laserPose(truthAt(trajectory, t));
    const std::vector<Disc> discs = peopleAt(people, t);
    for (int i = 0; i < n; ++i) echoes[i] = traceBeam(l, l.yaw + c.laser.angle(i), discs, effects);
  }
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  if (!ideal && e.mixed_pixel_probability > 0.0) {
    // A beam whose footprint straddles a depth edge returns a blend of the two surfaces.
    const std::vector<Echo> clean = echoes;
    for (int i = 0; i + 1 < n; ++i) {
      if (!clean[i].hit || !clean[i + 1].hit) continue;
      const double near = std::min(clean[i].range, clean[i + 1].range), far = std::max(clean[i].range, clean[i + 1].range);
      if (far - near <= e.mixed_pixel_min_gap || uniform(rng) >= e.mixed_pixel_probability) continue;
      const int k = uniform(rng) < 0.5 ? i : i + 1;
      echoes[k].range = near + uniform(rng) * (far - near);
    }
  }
  std::normal_distribution<double> gauss(0.0, c.range_noise);
  const float none = noReturn();
  std::vector<float> out(n, none);
  for (int i = 0; i < n; ++i) {
    if (!echoes[i].hit) continue;
    double r = echoes[i].range;
    if (!ideal && c.range_noise > 0.0) r += gauss(rng);
    if (r >= c.laser.range_min && r <= c.laser.range_max) out[i] = static_cast<float>(r);
  }
  return out;
}

SimulatedRun RunSimulator::simulate(const TimedTrajectory& trajectory, const std::vector<PersonTrack>& people) const {
  const RunSimulatorConfig& c = config_;
  if (!(c.scan_rate > 0.0) || !(c.odom_rate > 0.0)) throw std::invalid_argument("sensor rates must be > 0");
  if (c.scan_phase < 0.0) throw std::invalid_argument("the scan phase must be >= 0");
  if (c.range_noise < 0.0) throw std::invalid_argument("the range noise must be >= 0");
  const LidarEffects& e = c.lidar;
  for (double p : {e.mixed_pixel_probability, e.glass_return_normal, e.glass_return_oblique})
    if (!(p >= 0.0 && p <= 1.0)) throw std::invalid_argument("the LiDAR's probabilities must lie in [0, 1]");
  if (!(e.mixed_pixel_min_gap >= 0.0) || !(e.glass_lobe_exponent >= 0.0) || !(e.grazing_dropout_start_deg >= 0.0))
    throw std::invalid_argument("mixed-pixel gap, glass lobe and grazing angle must be >= 0");
  if (e.detection_range > 0.0 && !(e.detection_range > e.rated_range))
    throw std::invalid_argument("the detection range must exceed the rated range");
  if (!mesh_ && !grid_) throw std::invalid_argument("no world to cast in");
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
    if (grid_ && (!grid_->worldToCell(p.x, p.y, &cx, &cy) || !caster_->isFree(cx, cy)))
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

  // Scans: independent per stamp (each with its own noise stream), so they are cast in parallel.
  run.scans.resize(run.scan_times.size());
  parallelFor(run.scan_times.size(), c.threads,
              [&](size_t i) { run.scans[i] = simulateScan(trajectory, run.scan_times[i], people, mix(c.seed, i)); });
  return run;
}

}  // namespace ogm2pgbm
