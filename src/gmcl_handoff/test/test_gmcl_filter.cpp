// The GMCL filter on synthetic runs through the original project's office (scans cast with ogm2pgbm's
// RayCaster, drifting odometry): convergence, tracking, kidnapping, each GMCL switch, bad input.
#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <tuple>

#include "gmcl_handoff/gmcl_filter.h"
#include "gmcl_handoff/simulation.h"
#include "test_support.h"

namespace gmcl_handoff {
namespace {

using mrpt::math::TPose2D;

class GmclFilterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    map_ = new bim_map_server::OccupancyMap(bim_map_server::loadMap(test::ogmEmptyYaml()));
    path_ = new std::vector<ogm2pgbm::Pose2D>(sim::coveragePath(*map_, 0.1));
  }
  static void TearDownTestSuite() {
    delete map_;
    delete path_;
  }

  static sim::Run run(size_t start, double duration, double kidnap_time = -1.0, uint64_t seed = 1) {
    sim::SimulationOptions o;
    o.start_index = start;
    o.duration = duration;
    o.kidnap_time = kidnap_time;
    o.seed = seed;
    o.odometry.seed = seed;
    return sim::simulate(*map_, *path_, o);
  }

  static GmclConfig config(uint32_t seed = 1) {
    GmclConfig c;
    c.seed = seed;
    c.energy.threads = 2;
    return c;
  }

  static TPose2D odom(const sim::Step& s) { return {s.odom.x, s.odom.y, s.odom.yaw}; }

  static double error(const GmclFilter& f, const sim::Step& s) {
    return std::hypot(f.estimate().pose.x - s.truth.x, f.estimate().pose.y - s.truth.y);
  }
  static double yawError(const GmclFilter& f, const sim::Step& s) {
    return std::abs(mrpt::math::wrapToPi(f.estimate().pose.phi - s.truth.yaw));
  }

  // Feeds steps [from, to) and returns the time of the first update within `tolerance` m of the truth
  // that stayed within it until `to` (infinity if none).
  static double feed(GmclFilter& f, const sim::Run& r, size_t from, size_t to, double tolerance = 0.5,
                     std::vector<UpdateReport>* reports = nullptr) {
    double since = std::numeric_limits<double>::infinity();
    for (size_t k = from; k < std::min(to, r.steps.size()); ++k) {
      const auto rep = f.process(odom(r.steps[k]), sim::toRangeScan(r, r.steps[k]));
      if (reports) reports->push_back(rep);
      if (!rep.updated) continue;
      const bool ok = error(f, r.steps[k]) < tolerance && yawError(f, r.steps[k]) < 0.2;
      if (ok && !std::isfinite(since)) since = r.steps[k].t;
      if (!ok) since = std::numeric_limits<double>::infinity();
    }
    return since;
  }

  // Share of particles whose laser pose has a map energy within the threshold of the scan's.
  static double shareInSer(const GmclFilter& f, const RangeScan& scan) {
    const EnergyMap& e = *f.energyMap();
    const double es = scanEnergy(scan, effectiveLimits(scan, -1, -1), e.yawStep());
    size_t in = 0;
    const auto poses = f.particlePoses();
    for (const auto& p : poses) {
      const TPose2D l = (mrpt::poses::CPose2D(p) + mrpt::poses::CPose2D(scan.laser_pose)).asTPose();
      const long c = e.nearestCandidate(l.x, l.y);
      if (c < 0) continue;
      const double d = e.energy(c, e.yawBin(l.phi)) - es;
      const double thr = f.config().ser_energy_threshold + 1e-6;
      in += d < thr && d > -thr - f.config().ser_clutter_margin;
    }
    return static_cast<double>(in) / poses.size();
  }

  static bim_map_server::OccupancyMap* map_;
  static std::vector<ogm2pgbm::Pose2D>* path_;
};

bim_map_server::OccupancyMap* GmclFilterTest::map_ = nullptr;
std::vector<ogm2pgbm::Pose2D>* GmclFilterTest::path_ = nullptr;

TEST_F(GmclFilterTest, GlobalLocalizationConvergesToTheTruePose) {
  for (const size_t start : {0u, 700u}) {
    const sim::Run r = run(start, 40.0);
    GmclFilter f(config());
    f.setMap(*map_);
    f.requestGlobalLocalization();
    std::vector<UpdateReport> reports;
    const double since = feed(f, r, 0, r.steps.size(), 0.3, &reports);
    EXPECT_LT(since - r.steps.front().t, 25.0) << "start " << start;
    EXPECT_LT(error(f, r.steps.back()), 0.3);
    EXPECT_LT(f.estimate().cov(0, 0), 0.05);
    EXPECT_LT(f.estimate().cov(1, 1), 0.05);
    EXPECT_LT(f.estimate().cov(2, 2), 0.05);
    EXPECT_GT(f.estimate().match_score, 0.8);
    EXPECT_TRUE(reports.front().spread);
    EXPECT_GT(reports.front().ser_size, 0u);
  }
}

TEST_F(GmclFilterTest, TracksFromAnInitialPose) {
  const sim::Run r = run(300, 20.0);
  GmclConfig c = config();
  c.use_ser = c.use_optimal = c.use_intelligent = false;  // the AMCL-like baseline
  GmclFilter f(c);
  f.setMap(*map_);
  const auto& s0 = r.steps.front().truth;
  mrpt::math::CMatrixDouble33 cov;
  cov.setZero();
  cov(0, 0) = cov(1, 1) = 0.25;
  cov(2, 2) = 0.07;
  f.initializeAround({s0.x + 0.3, s0.y - 0.2, s0.yaw + 0.1}, cov);
  const double since = feed(f, r, 0, r.steps.size(), 0.2);
  EXPECT_LT(since - r.steps.front().t, 8.0);
  EXPECT_LT(error(f, r.steps.back()), 0.2);
}

TEST_F(GmclFilterTest, RecoversFromAKidnappingOnItsOwn) {
  const sim::Run r = run(0, 75.0, 30.0);
  ASSERT_LT(r.kidnap_step, r.steps.size());
  GmclFilter f(config());
  f.setMap(*map_);
  f.requestGlobalLocalization();
  std::vector<UpdateReport> reports;
  ASSERT_TRUE(std::isfinite(feed(f, r, 0, r.kidnap_step, 0.3)));
  const double since = feed(f, r, r.kidnap_step, r.steps.size(), 0.5, &reports);
  EXPECT_LT(since - r.steps[r.kidnap_step].t, 30.0);
  size_t injected = 0;
  for (const auto& rep : reports) injected += rep.injected;
  EXPECT_GT(injected, 0u);
}

TEST_F(GmclFilterTest, SerSwitchDecidesWhereTheGlobalSpreadGoes) {
  const sim::Run r = run(100, 1.0);
  const RangeScan scan = sim::toRangeScan(r, r.steps.front());
  for (const bool use_ser : {true, false}) {
    GmclConfig c = config();
    c.use_ser = use_ser;
    c.use_intelligent = false;  // keep the spread as drawn
    GmclFilter f(c);
    f.setMap(*map_);
    f.requestGlobalLocalization();
    const UpdateReport rep = f.process(odom(r.steps.front()), scan);
    ASSERT_TRUE(rep.updated) << rep.skipped;
    EXPECT_TRUE(rep.spread);
    EXPECT_EQ(f.particlePoses().size(), static_cast<size_t>(c.spread_particles));
    if (use_ser) {
      EXPECT_GT(rep.ser_size, 0u);
      EXPECT_GT(shareInSer(f, scan), 0.99);
    } else {
      GmclConfig probe = config();
      GmclFilter g(probe);  // only for its energy map
      g.setMap(*map_);
      g.requestGlobalLocalization();
      g.process(odom(r.steps.front()), scan);
      // Uniform free space: most particles have energies unlike the scan's (shareInSer needs g's map).
      const EnergyMap& e = *g.energyMap();
      const double es = scanEnergy(scan, effectiveLimits(scan, -1, -1), e.yawStep());
      size_t in = 0, n = 0;
      for (const auto& p : f.particlePoses()) {
        const TPose2D l = (mrpt::poses::CPose2D(p) + mrpt::poses::CPose2D(scan.laser_pose)).asTPose();
        const long cand = e.nearestCandidate(l.x, l.y);
        if (cand < 0) continue;
        ++n;
        in += std::abs(e.energy(cand, e.yawBin(l.phi)) - es) < 0.05;
      }
      EXPECT_LT(static_cast<double>(in) / n, 0.6);
    }
  }
}

TEST_F(GmclFilterTest, OptimalSwitchTriesNAuxMotionSamplesPerParticle) {
  const sim::Run r = run(200, 3.0);
  double mean_best[2] = {0, 0};
  for (const bool optimal : {false, true}) {
    GmclConfig c = config(5);
    c.use_optimal = optimal;
    c.use_intelligent = false;
    c.recovery_alpha_slow = c.recovery_alpha_fast = 0.0;
    c.odom_alpha1 = c.odom_alpha2 = c.odom_alpha3 = c.odom_alpha4 = 0.6;  // wide motion noise
    GmclFilter f(c);
    f.setMap(*map_);
    const auto& s0 = r.steps.front().truth;
    mrpt::math::CMatrixDouble33 cov;
    cov.setZero();
    cov(0, 0) = cov(1, 1) = 0.01;
    cov(2, 2) = 0.005;
    f.initializeAround({s0.x, s0.y, s0.yaw}, cov);
    f.process(odom(r.steps[0]), sim::toRangeScan(r, r.steps[0]));  // first scan: no motion
    size_t k = 1;
    UpdateReport rep;
    for (; k < r.steps.size() && !rep.updated; ++k) rep = f.process(odom(r.steps[k]), sim::toRangeScan(r, r.steps[k]));
    ASSERT_TRUE(rep.updated);
    const size_t n = f.particlePoses().size();
    EXPECT_EQ(rep.likelihood_evaluations, optimal ? n * c.optimal_samples : n);
    // Keeping the best of N_aux samples leaves the particles nearer the truth.
    double sum = 0;
    for (const auto& p : f.particlePoses()) sum += std::hypot(p.x - r.steps[k - 1].truth.x, p.y - r.steps[k - 1].truth.y);
    mean_best[optimal] = sum / n;
  }
  EXPECT_LT(mean_best[1], 0.8 * mean_best[0]);
}

TEST_F(GmclFilterTest, IntelligentSwitchMovesLowWeightParticles) {
  const sim::Run r = run(400, 1.0);
  for (const bool intelligent : {false, true}) {
    GmclConfig c = config();
    c.use_intelligent = intelligent;
    GmclFilter f(c);
    f.setMap(*map_);
    f.requestGlobalLocalization();
    const UpdateReport rep = f.process(odom(r.steps.front()), sim::toRangeScan(r, r.steps.front()));
    ASSERT_TRUE(rep.updated);
    if (intelligent) {
      // A third of the low-weight particles, less the moves into walls; after a global spread almost all
      // particles are below the mean weight.
      EXPECT_GT(rep.intelligent_moves, static_cast<size_t>(0.2 * c.spread_particles));
      EXPECT_LE(rep.intelligent_moves, static_cast<size_t>(c.spread_particles / 3 + 1));
    } else {
      EXPECT_EQ(rep.intelligent_moves, 0u);
    }
  }
}

TEST_F(GmclFilterTest, RecoverySwitchInjectsOnlyWhenEnabled) {
  const sim::Run r = run(0, 45.0, 20.0);
  for (const bool recovery : {false, true}) {
    GmclConfig c = config();
    if (!recovery) c.recovery_alpha_slow = c.recovery_alpha_fast = 0.0;
    GmclFilter f(c);
    f.setMap(*map_);
    f.requestGlobalLocalization();
    std::vector<UpdateReport> reports;
    feed(f, r, 0, r.steps.size(), 0.5, &reports);
    size_t injected = 0;
    for (const auto& rep : reports) injected += rep.injected;
    if (recovery) EXPECT_GT(injected, 0u);
    else EXPECT_EQ(injected, 0u);
  }
}

TEST_F(GmclFilterTest, SkipsBadScansWithAReasonAndKeepsWorking) {
  const sim::Run r = run(500, 5.0);
  GmclFilter f(config());
  f.setMap(*map_);
  f.requestGlobalLocalization();
  RangeScan scan = sim::toRangeScan(r, r.steps.front());
  const TPose2D o = odom(r.steps.front());
  RangeScan bad = scan;
  bad.ranges.assign(bad.ranges.size(), std::numeric_limits<float>::quiet_NaN());
  EXPECT_FALSE(f.process(o, bad).skipped.empty());
  bad.ranges.assign(bad.ranges.size(), std::numeric_limits<float>::infinity());
  EXPECT_FALSE(f.process(o, bad).skipped.empty());
  bad.ranges.clear();
  EXPECT_FALSE(f.process(o, bad).skipped.empty());
  bad = scan;
  for (size_t i = 0; i < bad.ranges.size(); i += 2) bad.ranges[i] = (i % 4) ? -1.0f : -std::numeric_limits<float>::infinity();
  const UpdateReport half = f.process(o, bad);  // half the beams broken: still usable
  EXPECT_TRUE(half.updated) << half.skipped;
  EXPECT_TRUE(std::isfinite(f.estimate().pose.x));
  EXPECT_TRUE(std::isfinite(feed(f, r, 1, r.steps.size(), 1e9)));
}

TEST_F(GmclFilterTest, GlobalLocalizationOnAMapWithoutFreeSpaceIsSkipped) {
  bim_map_server::OccupancyMap solid(100, 100, 0.05, 0, 0, bim_map_server::kOccupied);
  for (const bool use_ser : {true, false}) {
    GmclConfig c = config();
    c.use_ser = use_ser;
    GmclFilter f(c);
    f.setMap(solid);
    f.requestGlobalLocalization();
    const sim::Run r = run(0, 1.0);
    const UpdateReport rep = f.process(odom(r.steps.front()), sim::toRangeScan(r, r.steps.front()));
    EXPECT_FALSE(rep.updated);
    EXPECT_NE(rep.skipped.find("no free space"), std::string::npos) << rep.skipped;
    EXPECT_EQ(f.state(), GmclFilter::State::kSpreadPending);
  }
}

TEST_F(GmclFilterTest, RejectsUnusableMaps) {
  GmclFilter f(config());
  EXPECT_THROW(f.setMap(bim_map_server::OccupancyMap()), std::invalid_argument);
  bim_map_server::OccupancyMap rotated(10, 10, 0.05, 0, 0, 0);
  rotated.origin_yaw = 0.3;
  EXPECT_THROW(f.setMap(rotated), std::invalid_argument);
  EXPECT_FALSE(f.hasMap());
  const sim::Run r = run(0, 1.0);
  EXPECT_EQ(f.process(odom(r.steps.front()), sim::toRangeScan(r, r.steps.front())).skipped, "no map yet");
}

// A BIM has no furniture. In the bench's furnished world of the FZK-Haus ground floor (S2, seed 1: cabinets,
// beds and shelves hide about 60 % of the walls at laser height), the likelihood field prefers poses that lay
// furniture faces onto the BIM's walls; the beam model, which explains short returns and penalizes returns
// beyond a wall, keeps the true pose best far more often. The world is bench S2 of seed 1 with the 60 s test
// route, made from maps/ (rasterized by area coverage since issue 18: 36 of 120 poses vs 2; of the first 40 it
// was 8 vs 1, too few poses to tell the models apart reliably; 400 poses: 113 vs 11).
TEST(LaserModel, BeamModelPrefersTheTruePoseInAFurnishedWorldMoreOftenThanTheLikelihoodField) {
  const auto map = bim_map_server::loadMap(std::string(WORKSPACE_MAPS_DIR) + "/AC20-FZK-Haus/AC20-FZK-Haus_Erdgeschoss.yaml");
  const auto world = bim_map_server::loadMap(std::string(TEST_DATA_DIR) + "/fzk_erdgeschoss_s2_world.yaml");
  const ogm2pgbm::RayCaster world_caster(world);
  const auto spec = test::ust10lx();
  // Free poses of the world with 0.3 m clearance to everything in it.
  auto clear = [&](double x, double y) {
    for (double dx = -0.3; dx <= 0.31; dx += 0.05)
      for (double dy = -0.3; dy <= 0.31; dy += 0.05) {
        int cx, cy;
        if (!world.worldToCell(x + dx, y + dy, &cx, &cy) || !world_caster.isFree(cx, cy)) return false;
      }
    return true;
  };
  std::uniform_real_distribution<double> ux(world.origin_x, world.origin_x + world.width * world.resolution),
      uy(world.origin_y, world.origin_y + world.height * world.resolution), uyaw(-M_PI, M_PI);
  // Both models on the same beams: the default 30 (AMCL's laser_max_beams) and 60.
  for (const int beams : {30, 60}) {
    GmclConfig beam, field;
    beam.laser_model_type = LaserModel::kBeam;
    field.laser_model_type = LaserModel::kLikelihoodField;
    beam.laser_max_beams = field.laser_max_beams = beams;
    GmclFilter fb(beam), ff(field);
    fb.setMap(map);
    ff.setMap(map);
    std::mt19937 rng(7);
    int poses = 0, best[2] = {0, 0};
    while (poses < 120) {  // 120: on 40 the margin hung on one pose
      const double x = ux(rng), y = uy(rng), yaw = uyaw(rng);
      if (!clear(x, y)) continue;
      ++poses;
      const RangeScan scan = test::castScan(world_caster, x, y, yaw, spec);
      GmclFilter* filters[2] = {&fb, &ff};
      for (int k = 0; k < 2; ++k) {
        const double at_truth = filters[k]->scanLogLikelihood(scan, TPose2D(x, y, yaw));
        double elsewhere = -std::numeric_limits<double>::infinity();
        for (double dx = -0.5; dx <= 0.51; dx += 0.1)
          for (double dy = -0.5; dy <= 0.51; dy += 0.1)
            for (double da : {-0.1, 0.0, 0.1}) {
              if (std::hypot(dx, dy) < 0.15 && da == 0.0) continue;  // the truth's neighbourhood
              elsewhere = std::max(elsewhere, filters[k]->scanLogLikelihood(scan, TPose2D(x + dx, y + dy, yaw + da)));
            }
        best[k] += at_truth > elsewhere;
      }
    }
    std::printf("%d beams: true pose best of a +-0.5 m, +-0.1 rad grid in %d poses: beam model %d, likelihood field %d\n",
                beams, poses, best[0], best[1]);
    // Fewer beams tell neighbouring poses apart less often, with either model.
    EXPECT_GE(best[0], best[1] + poses / (beams >= 60 ? 5 : 8)) << beams << " beams";
  }
}

// ifc2ogm may shift a map's grid by a sub-cell phase; MRPT's grid lies on multiples of its resolution. The
// likelihood field of such a map is the likelihood field of the same map moved: a pose's likelihood in the
// shifted map equals that of the pose moved back in the unshifted one, for both laser models.
TEST(LaserModel, AMapOffTheResolutionsMultiplesScoresAsTheSameMapMoved) {
  const auto map = bim_map_server::loadMap(std::string(WORKSPACE_MAPS_DIR) + "/AC20-FZK-Haus/AC20-FZK-Haus_Erdgeschoss.yaml");
  auto moved = map;
  const double dx = 0.0173, dy = -0.031;
  moved.origin_x += dx;
  moved.origin_y += dy;
  const ogm2pgbm::RayCaster caster(map);
  const auto spec = test::ust10lx();
  for (const LaserModel model : {LaserModel::kLikelihoodField, LaserModel::kBeam}) {
    GmclConfig c;
    c.laser_model_type = model;
    GmclFilter a(c), b(c);
    a.setMap(map);
    ASSERT_NO_THROW(b.setMap(moved));
    int compared = 0;
    for (const auto& [x, y, yaw] : {std::tuple{4.0, 3.0, 0.3}, std::tuple{7.5, 5.2, -2.0}, std::tuple{2.2, 8.0, 1.4}}) {
      int cx, cy;
      if (!map.worldToCell(x, y, &cx, &cy) || !caster.isFree(cx, cy)) continue;
      RangeScan scan = test::castScan(caster, x, y, yaw, spec);
      // End points 1 cm in front of the walls: a cast onto the raster ends on cell boundaries, where the last bit
      // of a coordinate decides the cell.
      for (float& r : scan.ranges)
        if (std::isfinite(r) && r > 0.1f) r -= 0.01f;
      const double la = a.scanLogLikelihood(scan, TPose2D(x, y, yaw));
      const double lb = b.scanLogLikelihood(scan, TPose2D(x + dx, y + dy, yaw));
      ASSERT_TRUE(std::isfinite(la));
      EXPECT_NEAR(lb, la, 1e-6 * std::max(1.0, std::abs(la))) << static_cast<int>(model) << " at " << x << ", " << y;
      ++compared;
    }
    EXPECT_GE(compared, 2);
  }
}

}  // namespace
}  // namespace gmcl_handoff
