#include "gmcl_handoff/gmcl_filter.h"

#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/math/wrap2pi.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/poses/CPose2D.h>
#include <mrpt/poses/CPose3D.h>
#include <mrpt/poses/CPosePDFGaussian.h>
#include <mrpt/poses/CPosePDFParticles.h>
#include <mrpt/random.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "gmcl_handoff/internal/gmcl_particles.h"

namespace gmcl_handoff {

using mrpt::math::TPose2D;
using mrpt::poses::CPose2D;

namespace {

// CPU time of the calling thread [s].
double threadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double logSumExp(const std::vector<double>& v) {
  if (v.empty()) return -std::numeric_limits<double>::infinity();
  const double m = *std::max_element(v.begin(), v.end());
  if (!std::isfinite(m)) return m;
  double s = 0.0;
  for (double x : v) s += std::exp(x - m);
  return m + std::log(s);
}

TPose2D compose(const TPose2D& a, const TPose2D& b) { return (CPose2D(a) + CPose2D(b)).asTPose(); }
TPose2D inverse(const TPose2D& a) { return (CPose2D() - CPose2D(a)).asTPose(); }

std::vector<TPose2D> drawGaussian(const TPose2D& mean, const mrpt::math::CMatrixDouble33& cov, size_t n) {
  std::vector<mrpt::math::CVectorDouble> samples;
  mrpt::poses::CPosePDFGaussian(CPose2D(mean), cov).drawManySamples(n, samples);
  std::vector<TPose2D> out;
  out.reserve(samples.size());
  for (const auto& s : samples) out.emplace_back(s[0], s[1], mrpt::math::wrapToPi(s[2]));
  return out;
}

}  // namespace

GmclFilter::GmclFilter(const GmclConfig& config)
    : config_(config),
      particles_(std::make_unique<internal::GmclParticles>(1)),
      injection_(config.recovery_alpha_slow, config.recovery_alpha_fast),
      intelligent_(config.intelligent_fraction, config.crossover_alpha, config.mutation_probability),
      places_(config.places) {
  if (config_.min_particles < 1 || config_.max_particles < config_.min_particles)
    throw std::invalid_argument("need 1 <= min_particles <= max_particles");
  if (config_.laser_max_beams < 2) throw std::invalid_argument("laser_max_beams must be at least 2");
  const uint32_t seed = config_.seed ? config_.seed : std::random_device{}();
  rng_.seed(seed);
  mrpt::random::Randomize(seed);  // MRPT's generator drives motion sampling and KLD resampling

  auto& o = pf_.m_options;
  o.PF_algorithm = mrpt::bayes::CParticleFilter::pfStandardProposal;
  o.adaptiveSampleSize = true;  // KLD: MRPT resamples while it predicts
  o.resamplingMethod = mrpt::bayes::CParticleFilter::prMultinomial;  // the only one MRPT's KLD accepts
  o.sampleSize = config_.max_particles;
  auto& kld = particles_->options.KLD_params;
  kld.KLD_binSize_XY = config_.kld_bin_xy;
  kld.KLD_binSize_PHI = config_.kld_bin_yaw;
  kld.KLD_epsilon = config_.kld_err;
  // AMCL's kld_z is the standard-normal quantile z_(1-delta); MRPT wants delta itself.
  kld.KLD_delta = 0.5 * std::erfc(config_.kld_z / std::sqrt(2.0));
  kld.KLD_minSampleSize = config_.min_particles;
  kld.KLD_maxSampleSize = config_.max_particles;
  kld.KLD_minSamplesPerBin = 0;
  particles_->setMinLoggingLevel(mrpt::system::LVL_ERROR);
}

GmclFilter::~GmclFilter() = default;

void GmclFilter::setMap(const bim_map_server::OccupancyMap& map) {
  if (map.empty()) throw std::invalid_argument("the map is empty (0 x 0 cells)");
  if (map.data.size() != static_cast<size_t>(map.width) * map.height)
    throw std::invalid_argument("the map's data size does not match width x height");
  if (!(map.resolution > 0.0)) throw std::invalid_argument("the map's resolution is not positive");
  if (std::abs(map.origin_yaw) > 1e-9)
    throw std::invalid_argument("the map's origin is rotated (yaw != 0), which MRPT's grid does not support");
  auto grid = std::make_shared<mrpt::maps::COccupancyGridMap2D>();
  const double res = map.resolution;
  // MRPT's grid lies on multiples of its resolution (it rounds both edges to them). A map whose grid ifc2ogm
  // shifted by a sub-cell phase (walls on cell boundaries) is given to MRPT at the nearest multiple, and each
  // pose whose likelihood it computes is shifted by the same offset (logLikelihood): exact, as a translation of
  // the whole map. The far edge is tried exact and half a cell short, whichever float rounding turns into the
  // map's size.
  const double ox = std::round(map.origin_x / res) * res, oy = std::round(map.origin_y / res) * res;
  grid_offset_x_ = map.origin_x - ox;
  grid_offset_y_ = map.origin_y - oy;
  for (double short_by : {0.0, 0.5, 0.25}) {
    grid->setSize(ox, ox + (map.width - short_by) * res, oy, oy + (map.height - short_by) * res, res, 0.5f);
    if (static_cast<int>(grid->getSizeX()) == map.width && static_cast<int>(grid->getSizeY()) == map.height) break;
  }
  if (static_cast<int>(grid->getSizeX()) != map.width || static_cast<int>(grid->getSizeY()) != map.height)
    throw std::invalid_argument("MRPT made a " + std::to_string(grid->getSizeX()) + " x " +
                                std::to_string(grid->getSizeY()) + " grid of a " + std::to_string(map.width) + " x " +
                                std::to_string(map.height) + " map");
  for (int y = 0; y < map.height; ++y)
    for (int x = 0; x < map.width; ++x) {
      const int v = map.at(x, y);  // MRPT stores the probability of being free
      grid->setCell(x, y, v < 0 ? 0.5f : 1.0f - std::min(v, 100) / 100.0f);
    }
  auto& lo = grid->likelihoodOptions;
  lo.likelihoodMethod = mrpt::maps::COccupancyGridMap2D::lmLikelihoodField_Thrun;
  lo.LF_stdHit = static_cast<float>(config_.laser_sigma_hit);
  lo.LF_zHit = static_cast<float>(config_.laser_z_hit);
  lo.LF_zRandom = static_cast<float>(config_.laser_z_rand);
  lo.LF_maxCorrsDistance = static_cast<float>(config_.laser_likelihood_max_dist);
  lo.LF_maxRange = static_cast<float>(config_.laser_max_range > 0.0 ? config_.laser_max_range : 10.0);
  lo.LF_decimation = 1;  // the scan is already thinned to laser_max_beams
  lo.LF_useSquareDist = false;
  lo.LF_alternateAverageMethod = false;
  lo.enableLikelihoodCache = true;
  grid_ = grid;
  particles_->options.metricMap = grid_;
  map_ = map;
  caster_ = std::make_unique<ogm2pgbm::RayCaster>(map_);
  beam_caster_ = std::make_unique<BeamCaster>(map_);
  energy_.reset();
  last_ser_ = {};
  last_ser_stamp_ = -1.0;
}

bool GmclFilter::isFree(double x, double y) const {
  int cx, cy;
  return caster_ && map_.worldToCell(x, y, &cx, &cy) && caster_->isFree(cx, cy);
}

void GmclFilter::initializeAround(const TPose2D& pose, const mrpt::math::CMatrixDouble33& cov) {
  const auto poses = drawGaussian(pose, cov, static_cast<size_t>(config_.max_particles));
  auto& p = particles_->m_particles;
  p.resize(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) p[i].d = poses[i], p[i].log_w = 0.0;
  injection_.reset();
  places_.reset();
  past_scans_.clear();
  state_ = State::kRunning;
  relocalize_ = false;
  have_odom_ = false;  // the next scan updates without motion, as AMCL does after an initial pose
  estimate_.valid = false;
}

void GmclFilter::requestGlobalLocalization() {
  state_ = State::kSpreadPending;
  relocalize_ = false;
}

void GmclFilter::requestRelocalization(const TPose2D& last_good) {
  state_ = State::kSpreadPending;
  relocalize_ = true;
  last_good_ = last_good;
}

std::vector<TPose2D> GmclFilter::particlePoses() const {
  std::vector<TPose2D> out;
  out.reserve(particles_->m_particles.size());
  for (const auto& p : particles_->m_particles) out.push_back(p.d);
  return out;
}

std::vector<double> GmclFilter::particleLogWeights() const {
  std::vector<double> out;
  out.reserve(particles_->m_particles.size());
  for (const auto& p : particles_->m_particles) out.push_back(p.log_w);
  return out;
}

mrpt::obs::CActionRobotMovement2D::TMotionModelOptions GmclFilter::motionOptions() const {
  mrpt::obs::CActionRobotMovement2D::TMotionModelOptions o;
  if (config_.odom_model_type == OdomModel::kDiff) {
    o.modelSelection = mrpt::obs::CActionRobotMovement2D::mmThrun;
    auto& t = o.thrunModel;
    // MRPT's default: its sampler draws from these samples by a linear scan, so more cost per particle.
    t.nParticlesCount = 300;
    t.alfa1_rot_rot = static_cast<float>(config_.odom_alpha1);
    t.alfa2_rot_trans = static_cast<float>(config_.odom_alpha2);
    t.alfa3_trans_trans = static_cast<float>(config_.odom_alpha3);
    t.alfa4_trans_rot = static_cast<float>(config_.odom_alpha4);
  } else {
    o.modelSelection = mrpt::obs::CActionRobotMovement2D::mmGaussian;
    auto& g = o.gaussianModel;
    g.a1 = std::max(config_.odom_alpha3, config_.odom_alpha5);
    g.a2 = config_.odom_alpha4;
    g.a3 = config_.odom_alpha2;
    g.a4 = config_.odom_alpha1;
    g.minStdXY = 0.005;
    g.minStdPHI = 0.002;
  }
  return o;
}

void GmclFilter::ensureEnergyMap(const RangeScan& scan, const RangeLimits& limits, UpdateReport* report) {
  if (!energy_ || std::abs(energy_->rangeMax() - limits.max) > 1e-6) {
    const double c0 = threadCpuSeconds();
    energy_ = std::make_unique<EnergyMap>(map_, config_.energy, limits.max);
    last_ser_stamp_ = -1.0;
    report->energy_seconds += energy_->buildSeconds();
    report->cpu_seconds -= threadCpuSeconds() - c0;  // the build is reported on its own
  }
  double lo, hi;
  fieldOfView(scan, &lo, &hi);
  if (std::abs(lo - energy_->fovLo()) > 1e-6 || std::abs(hi - energy_->fovHi()) > 1e-6) {
    energy_->setFieldOfView(lo, hi);
    last_ser_stamp_ = -1.0;
  }
}

const SimilarEnergyRegion& GmclFilter::serFor(const RangeScan& scan, const RangeLimits& limits,
                                              UpdateReport* report) {
  ensureEnergyMap(scan, limits, report);
  if (last_ser_stamp_ != scan.stamp) {
    const double e = scanEnergy(scan, limits, energy_->yawStep());
    last_ser_ = energy_->query(e, config_.ser_energy_threshold, config_.ser_clutter_margin);
    last_ser_stamp_ = scan.stamp;
    last_scan_energy_ = e;
  }
  report->scan_energy = last_scan_energy_;
  report->ser_size = last_ser_.size();
  return last_ser_;
}

std::vector<TPose2D> GmclFilter::drawGlobalPoses(size_t n, const RangeScan& scan, const RangeLimits& limits,
                                                 UpdateReport* report) {
  std::vector<TPose2D> out;
  if (n == 0) return out;
  if (config_.use_ser) {
    const SimilarEnergyRegion& ser = serFor(scan, limits, report);
    if (!energy_->empty()) {
      // An empty region (a scan unlike any map pose, e.g. heavy clutter) falls back to every candidate.
      const TPose2D mount_inv = inverse(scan.laser_pose);
      out.reserve(n);
      for (size_t i = 0; i < n; ++i) out.push_back(compose(energy_->sample(ser, rng_), mount_inv));
      return out;
    }
  }
  // AMCL-like: uniform over the free cells, with MRPT's own initializer.
  mrpt::slam::CMonteCarloLocalization2D uniform(1);
  try {
    uniform.resetUniformFreeSpace(grid_.get(), 0.7, static_cast<int>(n));
  } catch (const std::exception&) {
    return out;  // no free cell at all
  }
  for (const auto& p : uniform.m_particles) out.push_back(p.d);
  return out;
}

GmclFilter::PreparedScan GmclFilter::prepare(const mrpt::obs::CObservation2DRangeScan::Ptr& obs) const {
  PreparedScan out;
  out.obs = obs;
  const size_t m = obs->getScanSize();
  const double yaw = obs->sensorPose.yaw();
  out.mount = TPose2D(obs->sensorPose.x(), obs->sensorPose.y(), 0.0);
  // MRPT's layout: m beams spread evenly over the aperture, centred on the sensor's heading.
  const double step = m > 1 ? obs->aperture / static_cast<double>(m - 1) : 0.0;
  for (size_t k = 0; k < m; ++k) {
    if (!obs->getScanRangeValidity(k)) continue;
    const double a = obs->rightToLeft ? -0.5 * obs->aperture + step * k : 0.5 * obs->aperture - step * k;
    out.beams.push_back({std::cos(yaw + a), std::sin(yaw + a), static_cast<double>(obs->getScanRange(k)), 0.0, 0.0});
  }
  out.range_max = obs->maxRange;
  // The parts of each beam's likelihood that do not depend on the pose.
  out.p_rand = config_.laser_z_rand / std::max(1e-3, out.range_max);
  out.log_rand = std::log(out.p_rand);
  const double lambda = config_.laser_lambda_short;
  for (Beam2D& b : out.beams) {
    b.p_short = out.p_rand + config_.laser_z_short * lambda * std::exp(-lambda * b.range);
    b.log_short = std::log(b.p_short);
  }
  return out;
}

double GmclFilter::beamLogLikelihood(const PreparedScan& scan, const TPose2D& pose) const {
  const double c = std::cos(pose.phi), s = std::sin(pose.phi);
  const TPose2D& mount = scan.mount;
  const double lx = pose.x + c * mount.x - s * mount.y, ly = pose.y + s * mount.x + c * mount.y;
  const double sigma = config_.laser_sigma_hit, inv_sigma = 1.0 / sigma;
  constexpr size_t kChunk = 32;
  double dx[kChunk], dy[kChunk], reach[kChunk];
  ogm2pgbm::RayResult rays[kChunk];
  double sum = 0.0;
  for (size_t first = 0; first < scan.beams.size(); first += kChunk) {
    const size_t n = std::min(kChunk, scan.beams.size() - first);
    for (size_t k = 0; k < n; ++k) {
      const Beam2D& b = scan.beams[first + k];
      dx[k] = c * b.cos_a - s * b.sin_a, dy[k] = s * b.cos_a + c * b.sin_a;
      // Only the stretch up to just past the return matters: a wall further away makes the return short.
      reach[k] = std::min(b.range + 3.0 * sigma, scan.range_max);
    }
    beam_caster_->cast(lx, ly, dx, dy, reach, n, rays);
    for (size_t k = 0; k < n; ++k) {
      const Beam2D& b = scan.beams[first + k];
      const ogm2pgbm::RayResult& ray = rays[k];
      if (!ray.hit()) {
        sum += b.log_short;  // no wall before the return (or the beam left the known map): an unmapped obstacle
        continue;
      }
      const double z = (b.range - ray.range) * inv_sigma;
      if (std::abs(z) >= 5.0) {
        sum += b.range < ray.range ? b.log_short : scan.log_rand;  // far short of the wall, or through it
        continue;
      }
      sum += std::log((b.range < ray.range ? b.p_short : scan.p_rand) + config_.laser_z_hit * std::exp(-0.5 * z * z));
    }
  }
  return sum;
}

double GmclFilter::scanLogLikelihood(const RangeScan& scan, const TPose2D& pose) {
  const double none = -std::numeric_limits<double>::infinity();
  if (!grid_) return none;
  const RangeLimits limits = effectiveLimits(scan, config_.laser_min_range, config_.laser_max_range);
  if (!validateScan(scan, limits).empty()) return none;
  const auto obs = toObservation(scan, limits, config_.laser_max_beams);
  if (!obs || countHits(scan, limits) == 0) return none;
  UpdateReport unused;
  return logLikelihood(prepare(obs), pose, &unused);
}

double GmclFilter::logLikelihood(const PreparedScan& scan, const TPose2D& pose, UpdateReport* report) const {
  ++report->likelihood_evaluations;
  if (config_.laser_model_type == LaserModel::kBeam) return config_.laser_likelihood_power * beamLogLikelihood(scan, pose);
  const TPose2D in_grid(pose.x - grid_offset_x_, pose.y - grid_offset_y_, pose.phi);  // see setMap
  return config_.laser_likelihood_power *
         grid_->computeObservationLikelihood(*scan.obs, mrpt::poses::CPose3D(CPose2D(in_grid)));
}

bool GmclFilter::spread(const RangeScan& scan, const RangeLimits& limits, UpdateReport* report) {
  const size_t n = static_cast<size_t>(std::max(config_.spread_particles, config_.max_particles));
  // A relocalization adds particles around the last good pose to a full global spread.
  const size_t n_local = relocalize_ ? static_cast<size_t>(std::lround(std::max(0.0, config_.wake_local_fraction) * n)) : 0;
  std::vector<TPose2D> poses;
  if (n_local > 0) {
    mrpt::math::CMatrixDouble33 cov;
    cov.setZero();
    cov(0, 0) = cov(1, 1) = config_.wake_local_std_xy * config_.wake_local_std_xy;
    cov(2, 2) = config_.wake_local_std_yaw * config_.wake_local_std_yaw;
    poses = drawGaussian(last_good_, cov, n_local);
  }
  const auto global = drawGlobalPoses(n, scan, limits, report);
  if (global.empty()) return false;
  poses.insert(poses.end(), global.begin(), global.end());
  auto& p = particles_->m_particles;
  p.resize(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) p[i].d = poses[i], p[i].log_w = 0.0;
  injection_.reset();
  places_.reset();
  past_scans_.clear();
  relocalize_ = false;
  return true;
}

void GmclFilter::step(const TPose2D& delta, const RangeScan& scan, const RangeLimits& limits, UpdateReport* report) {
  const PreparedScan& obs = current_;
  auto& P = particles_->m_particles;
  // 1. Prediction (MRPT): KLD-sampling from the weighted set, each draw moved by the motion model.
  const bool moving = std::hypot(delta.x, delta.y) > 1e-9 || std::abs(delta.phi) > 1e-9;
  std::vector<TPose2D> before;
  mrpt::obs::CActionRobotMovement2D act;
  if (moving) {
    act.computeFromOdometry(CPose2D(delta), motionOptions());
    // MRPT 2.5.8's Thrun model leaves its motion samples at log-weight 0, and drawing from a
    // CPosePDFParticles assumes weights that sum to 1: every particle would get the first sample's motion.
    if (auto* samples = dynamic_cast<mrpt::poses::CPosePDFParticles*>(act.poseChange.get()))
      for (auto& s : samples->m_particles) s.log_w = -std::log(static_cast<double>(samples->m_particles.size()));
    mrpt::obs::CActionCollection acts;
    acts.insert(act);
    if (config_.use_optimal) before = particlePoses();
    particles_->clearParents();
    particles_->prediction_and_update(&acts, nullptr, pf_.m_options);
  }

  // 2. Correction: the likelihood field; the optimal filter tries N_aux motion samples per particle,
  //    keeps the best and weights by their mean.
  const size_t n = P.size();
  const bool optimal = config_.use_optimal && moving && config_.optimal_samples > 1;
  const auto& parents = particles_->parents();
  std::vector<double> prior(n), gain(n), aux;
  for (size_t i = 0; i < n; ++i) {
    prior[i] = P[i].log_w;
    double best = logLikelihood(obs, P[i].d, report);
    if (optimal) {
      const TPose2D& parent = before[parents.empty() ? i : parents[i]];
      aux.assign(1, best);
      CPose2D increment;
      for (int k = 1; k < config_.optimal_samples; ++k) {
        act.drawSingleSample(increment);  // a fresh draw from the motion model
        const TPose2D candidate = (CPose2D(parent) + increment).asTPose();
        const double l = logLikelihood(obs, candidate, report);
        aux.push_back(l);
        if (l > best) best = l, P[i].d = candidate;
      }
      gain[i] = logSumExp(aux) - std::log(static_cast<double>(aux.size()));
    } else {
      gain[i] = best;
    }
    P[i].log_w += gain[i];
  }

  // 3. Recovery (AMCL's w_slow / w_fast). The statistic is how well the best particle explains the
  //    scan, per beam (the geometric mean of its beam likelihoods), rather than AMCL's weighted mean
  //    likelihood: a product over beams swings by orders of magnitude from scan to scan (every turn on the
  //    spot spreads the set), which kept recovery injecting; the per-beam fit of the best hypothesis only
  //    drops when no hypothesis explains the scan any more (a kidnapping).
  const double log_prior_sum = logSumExp(prior);
  std::vector<double> posterior(n);
  for (size_t i = 0; i < n; ++i) posterior[i] = P[i].log_w;
  report->log_mean_likelihood = logSumExp(posterior) - log_prior_sum;
  const size_t beams = std::max<size_t>(1, obs.beams.size());
  const double best_fit = n ? *std::max_element(gain.begin(), gain.end()) : 0.0;
  if (moving) injection_.update(best_fit / (config_.laser_likelihood_power * beams));
  const double p_inject = moving ? injection_.injectionProbability() : 0.0;
  report->injection_probability = p_inject;
  if (p_inject > 0.0 && n > 0) {
    const size_t count = std::binomial_distribution<size_t>(n, p_inject)(rng_);
    std::vector<size_t> idx(n);
    std::iota(idx.begin(), idx.end(), 0);
    std::shuffle(idx.begin(), idx.end(), rng_);
    const auto fresh = drawGlobalPoses(count, scan, limits, report);
    const double log_mean_prior = log_prior_sum - std::log(static_cast<double>(n));
    for (size_t k = 0; k < fresh.size(); ++k) {
      P[idx[k]].d = fresh[k];
      P[idx[k]].log_w = log_mean_prior + logLikelihood(obs, fresh[k], report);
      prior[idx[k]] = log_mean_prior;
    }
    report->injected = fresh.size();
  }

  // 4. Intelligent filter: low-weight particles cross over with (or mutate past) high-weight ones.
  if (config_.use_intelligent) {
    std::vector<double> w(n);
    double max_log_w = -std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < n; ++i) max_log_w = std::max(max_log_w, P[i].log_w);
    for (size_t i = 0; i < n; ++i) w[i] = std::exp(P[i].log_w - max_log_w);
    const auto moves = intelligent_.propose(w, particlePoses(), rng_, [this](double x, double y) { return isFree(x, y); });
    for (const auto& m : moves) {
      P[m.index].d = m.pose;
      P[m.index].log_w = prior[m.index] + logLikelihood(obs, m.pose, report);
    }
    report->intelligent_moves = moves.size();
  }

  // 5. The places that still explain the scans (for the hand-off gate), fitted with the particles' likelihood.
  if (config_.places.enabled) {
    UpdateReport counted;
    report->place_evaluations += places_.update(
        delta, particlePoses(), particleLogWeights(), [&](const TPose2D& pose) { return logLikelihood(obs, pose, &counted); },
        [&](size_t back, const TPose2D& pose) { return logLikelihood(past_scans_.at(back - 1), pose, &counted); },
        past_scans_.size());
    past_scans_.push_front(current_);
    while (past_scans_.size() > static_cast<size_t>(std::max(0, config_.places.history))) past_scans_.pop_back();
  }

  particles_->normalizeWeights();
  if (!pf_.m_options.adaptiveSampleSize && particles_->ESS() < pf_.m_options.BETA)
    particles_->performResampling(pf_.m_options);
}

void GmclFilter::updateEstimate(const RangeScan& scan, const RangeLimits& limits) {
  const auto [cov, mean] = particles_->getCovarianceAndMean();
  estimate_.valid = true;
  estimate_.stamp = scan.stamp;
  estimate_.pose = mean.asTPose();
  estimate_.cov = cov;
  estimate_.particles = particles_->m_particles.size();
  // Match score: share of the used beams whose range the map reproduces at the estimate.
  const TPose2D laser = compose(estimate_.pose, scan.laser_pose);
  const size_t n = scan.ranges.size();
  const size_t stride = std::max<size_t>(1, (n + config_.laser_max_beams - 1) / config_.laser_max_beams);
  const double tolerance = 2.0 * config_.laser_sigma_hit;
  size_t used = 0, agree = 0, through = 0;
  for (size_t i = 0; i < n; i += stride) {
    const float r = scan.ranges[i];
    if (classifyBeam(r, limits.min, limits.max) != Beam::kHit) continue;
    ++used;
    const auto ray = caster_->cast(laser.x, laser.y, laser.phi + scan.angle(i), limits.max);
    agree += ray.hit() && std::abs(ray.range - r) <= tolerance;
    through += ray.hit() && r > ray.range + tolerance;
  }
  estimate_.match_score = used ? static_cast<double>(agree) / used : 0.0;
  estimate_.consistency = used ? 1.0 - static_cast<double>(through) / used : 0.0;
  PlaceSummary& s = estimate_.places;
  s.tracked = config_.places.enabled;
  s.count = places_.size();
  s.log_ratio = places_.logRatio();
  s.refuted = places_.refuted();
  s.at_best = !places_.places().empty() && places_.samePlace(estimate_.pose, places_.places().front().pose);
}

bool GmclFilter::followPlaces(UpdateReport* report) {
  // One place is left and the particles are not at it: they converged at a place the scans ruled out
  // (resampling dropped the right mode earlier), or they lost it after places were told apart. Half of them,
  // the lowest weights, are redrawn around the place that is left and weighted by the scan, as recovery's
  // injected particles are: where the scan agrees the filter follows, and the particles it has keep their
  // say. A filter that is still spread out while no place was told apart yet (the first updates of a
  // global localization) converges by itself.
  if (!config_.places.enabled || places_.size() != 1 || estimate_.places.at_best) return false;
  const double t = config_.handoff.cov_threshold;
  const bool converged = estimate_.cov(0, 0) < t && estimate_.cov(1, 1) < t && estimate_.cov(2, 2) < t;
  if (!converged && places_.refuted() == 0) return false;
  auto& p = particles_->m_particles;
  if (p.size() < 2) return false;
  mrpt::math::CMatrixDouble33 cov;
  cov.setZero();
  cov(0, 0) = cov(1, 1) = 0.25 * config_.places.separation_xy * 0.25 * config_.places.separation_xy;
  cov(2, 2) = 0.25 * config_.places.separation_yaw * 0.25 * config_.places.separation_yaw;
  const size_t n = p.size() / 2;
  const auto poses = drawGaussian(places_.places().front().pose, cov, n);
  std::vector<size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::partial_sort(order.begin(), order.begin() + poses.size(), order.end(),
                    [&](size_t a, size_t b) { return p[a].log_w < p[b].log_w; });
  for (size_t i = 0; i < poses.size(); ++i) p[order[i]].d = poses[i];
  // All weighted by this scan alone (as after a resampling, every prior is the same).
  for (auto& q : p) q.log_w = logLikelihood(current_, q.d, report);
  particles_->normalizeWeights();
  report->reseeded = true;
  return true;
}

UpdateReport GmclFilter::process(const TPose2D& odom, const RangeScan& scan, bool force) {
  UpdateReport report;
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = threadCpuSeconds();
  if (!grid_) {
    report.skipped = "no map yet";
    return report;
  }
  const RangeLimits limits = effectiveLimits(scan, config_.laser_min_range, config_.laser_max_range);
  report.skipped = validateScan(scan, limits);
  if (!report.skipped.empty()) return report;
  if (state_ == State::kUninitialized) {
    report.skipped = "no initial pose and no global localization requested yet";
    return report;
  }
  const size_t hits = countHits(scan, limits);
  const auto obs = toObservation(scan, limits, config_.laser_max_beams);
  if (!obs || hits < 3) {
    report.skipped = "only " + std::to_string(hits) + " of " + std::to_string(scan.ranges.size()) +
                     " beams are returns within [" + std::to_string(limits.min) + ", " + std::to_string(limits.max) +
                     ") m (the rest NaN, Inf, negative or out of range)";
    return report;
  }
  current_ = prepare(obs);
  try {
    if (config_.use_ser) ensureEnergyMap(scan, limits, &report);  // built once, at the first scan of a map
    if (state_ == State::kSpreadPending) {
      if (!spread(scan, limits, &report)) {
        report.skipped = "global localization impossible: the map has no free space";
        return report;
      }
      report.spread = true;
      step(TPose2D(), scan, limits, &report);
      state_ = State::kRunning;
      last_odom_ = odom;
      have_odom_ = true;
    } else {
      if (!have_odom_) {
        last_odom_ = odom;
        have_odom_ = true;
        force = true;
      }
      const TPose2D delta = (CPose2D(odom) - CPose2D(last_odom_)).asTPose();
      const bool moved = std::hypot(delta.x, delta.y) >= config_.update_min_d ||
                         std::abs(mrpt::math::wrapToPi(delta.phi)) >= config_.update_min_a;
      if (!moved && !force) return report;
      step(delta, scan, limits, &report);
      last_odom_ = odom;
    }
    updateEstimate(scan, limits);
    if (followPlaces(&report)) updateEstimate(scan, limits);
    report.updated = true;
  } catch (const std::exception& e) {
    // MRPT's exceptions carry a call stack; the log gets the message line only.
    std::string what = e.what();
    const size_t m = what.find("Message:");
    if (m != std::string::npos) what = what.substr(m + 9, what.find('\n', m) - m - 9);
    report.skipped = "filter step failed: " + what;
    report.updated = false;
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  report.cpu_seconds += threadCpuSeconds() - c0;
  return report;
}

}  // namespace gmcl_handoff
