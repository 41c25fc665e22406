// The 3D world (Embree ray casting of triangles) and the LiDAR's imperfections in the run simulator.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numeric>

#include "ogm2pgbm/mesh_world.h"
#include "ogm2pgbm/run_simulator.h"

using namespace ogm2pgbm;

namespace {

// Triangles of a mesh under construction.
struct Builder {
  std::vector<double> v;
  std::vector<uint32_t> t;
  std::vector<Surface> s;

  // A vertical rectangle from (x0, y0) to (x1, y1) in plan, z0..z1.
  void wall(double x0, double y0, double x1, double y1, double z0, double z1, Surface kind = Surface::kOpaque) {
    const uint32_t b = static_cast<uint32_t>(v.size() / 3);
    v.insert(v.end(), {x0, y0, z0, x1, y1, z0, x1, y1, z1, x0, y0, z1});
    t.insert(t.end(), {b, b + 1, b + 2, b, b + 2, b + 3});
    s.insert(s.end(), {kind, kind});
  }
  // A closed box's four sides.
  void box(double x0, double y0, double x1, double y1, double z0, double z1) {
    wall(x0, y0, x1, y0, z0, z1);
    wall(x1, y0, x1, y1, z0, z1);
    wall(x1, y1, x0, y1, z0, z1);
    wall(x0, y1, x0, y0, z0, z1);
  }
  MeshWorld build() { return MeshWorld(v, t, s); }
};

// A room 10 m x 8 m, 3 m high, far from the origin (site coordinates: float precision must not suffer).
constexpr double kX0 = 5.0e4, kY0 = -3.0e4;
Builder room() {
  Builder b;
  b.box(kX0, kY0, kX0 + 10.0, kY0 + 8.0, 0.0, 3.0);
  return b;
}

// Distance from (x, y) inside the box along angle a to its walls.
double toBox(double x, double y, double a, double x0, double y0, double x1, double y1) {
  const double dx = std::cos(a), dy = std::sin(a);
  double best = INFINITY;
  if (dx > 1e-12) best = std::min(best, (x1 - x) / dx);
  if (dx < -1e-12) best = std::min(best, (x0 - x) / dx);
  if (dy > 1e-12) best = std::min(best, (y1 - y) / dy);
  if (dy < -1e-12) best = std::min(best, (y0 - y) / dy);
  return best;
}

double toWalls(double x, double y, double a) { return toBox(x, y, a, kX0, kY0, kX0 + 10.0, kY0 + 8.0); }

TimedTrajectory still(const Pose2D& p, double duration) {
  return TimedTrajectory({{0.0, p}, {duration, p}});
}

TimedTrajectory spin(const Pose2D& p, double w, double duration) {
  std::vector<TimedPose> s;
  for (int i = 0; i * 0.01 <= duration + 1e-9; ++i) s.push_back({i * 0.01, {p.x, p.y, std::remainder(p.yaw + w * i * 0.01, 2 * M_PI)}});
  return TimedTrajectory(s);
}

RunSimulatorConfig exact() {
  RunSimulatorConfig c;
  c.laser = LaserSpec::fromFieldOfView(1081, 270.0 * M_PI / 180.0, 0.02, 30.0);
  c.range_noise = 0.0;
  c.odometry.alpha1 = c.odometry.alpha2 = c.odometry.alpha3 = c.odometry.alpha4 = 0.0;
  c.laser_x = 0.0;
  c.laser_z = 1.0;
  return c;
}

}  // namespace

TEST(MeshWorld, CastsToTheTrianglesFirstSurfaceFarFromTheOrigin) {
  const MeshWorld w = room().build();
  EXPECT_EQ(w.triangleCount(), 8u);
  const double o[3] = {kX0 + 3.0, kY0 + 2.0, 1.0};
  for (double a = -M_PI; a < M_PI; a += 0.37) {
    const double d[3] = {std::cos(a), std::sin(a), 0.0};
    const MeshHit h = w.cast(o, d, 0.0, 100.0);
    ASSERT_TRUE(h.hit) << a;
    EXPECT_NEAR(h.range, toWalls(o[0], o[1], a), 1e-3) << a;  // float storage relative to the mesh's centre
    // The wall it meets: one of x = const (cos = |dx|) or y = const (cos = |dy|).
    const double tx = d[0] > 0 ? (kX0 + 10.0 - o[0]) / d[0] : (kX0 - o[0]) / d[0];
    const double ty = d[1] > 0 ? (kY0 + 8.0 - o[1]) / d[1] : (kY0 - o[1]) / d[1];
    EXPECT_NEAR(h.cos_incidence, std::abs(tx < ty ? d[0] : d[1]), 1e-4) << a;
  }
  // Nothing within the limit, or beyond the walls' top.
  const double d[3] = {1.0, 0.0, 0.0};
  EXPECT_FALSE(w.cast(o, d, 0.0, 5.0).hit);
  const double up[3] = {kX0 + 3.0, kY0 + 2.0, 3.5};
  EXPECT_FALSE(w.cast(up, d, 0.0, 100.0).hit);
  // t_near skips the first surface.
  Builder b = room();
  b.wall(kX0 + 5.0, kY0, kX0 + 5.0, kY0 + 8.0, 0.0, 3.0, Surface::kGlass);
  const MeshWorld g = b.build();
  const MeshHit pane = g.cast(o, d, 0.0, 100.0);
  EXPECT_NEAR(pane.range, 2.0, 1e-3);
  EXPECT_EQ(pane.surface, Surface::kGlass);
  EXPECT_EQ(g.count(Surface::kGlass), 2u);
  EXPECT_NEAR(g.cast(o, d, pane.range + 1e-4, 100.0).range, 7.0, 1e-3);
}

TEST(MeshWorld, RejectsInconsistentMeshes) {
  EXPECT_THROW(MeshWorld({0, 0, 0, 1, 0, 0, 0, 1}, {0, 1, 2}, {Surface::kOpaque}), std::invalid_argument);
  EXPECT_THROW(MeshWorld({0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 1, 3}, {Surface::kOpaque}), std::invalid_argument);
  EXPECT_THROW(MeshWorld({0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 1, 2}, {}), std::invalid_argument);
  EXPECT_THROW(MeshWorld({0, 0, NAN, 1, 0, 0, 0, 1, 0}, {0, 1, 2}, {Surface::kOpaque}), std::invalid_argument);
}

namespace {

std::string writePly(const std::string& name, const std::string& header, const std::vector<char>& body) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream f(path, std::ios::binary);
  f << header;
  f.write(body.data(), static_cast<std::streamsize>(body.size()));
  return path;
}

template <class T>
void put(std::vector<char>* b, T v) {
  const char* p = reinterpret_cast<const char*>(&v);
  b->insert(b->end(), p, p + sizeof(T));
}

std::vector<char> triangleBody(bool with_surface, int count = 3) {
  std::vector<char> b;
  for (double xyz : {0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 4.0, 0.0}) put(&b, static_cast<float>(xyz));
  put<uint8_t>(&b, static_cast<uint8_t>(count));
  for (int i = 0; i < count; ++i) put<int32_t>(&b, i % 3);
  if (with_surface) put<uint8_t>(&b, 1);
  return b;
}

const char* kHeader =
    "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nproperty uchar surface\nend_header\n";

}  // namespace

TEST(MeshWorld, LoadsBinaryPlyWithSurfaceKinds) {
  const MeshWorld w = MeshWorld::loadPly(writePly("ok.ply", kHeader, triangleBody(true)));
  EXPECT_EQ(w.triangleCount(), 1u);
  EXPECT_EQ(w.count(Surface::kGlass), 1u);
  const double o[3] = {1.0, 1.0, 1.0}, d[3] = {0.0, 0.0, -1.0};
  EXPECT_NEAR(w.cast(o, d, 0.0, 10.0).range, 1.0, 1e-6);
}

TEST(MeshWorld, RejectsBadPlyFilesNamingThem) {
  const auto message = [](const std::string& path) {
    try {
      MeshWorld::loadPly(path);
    } catch (const MeshLoadError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("/nonexistent/world.ply").find("/nonexistent/world.ply: cannot open"), std::string::npos);
  const std::string truncated = writePly("truncated.ply", kHeader, std::vector<char>(10, 0));
  EXPECT_NE(message(truncated).find("truncated"), std::string::npos);
  EXPECT_NE(message(writePly("ascii.ply", "ply\nformat ascii 1.0\nend_header\n", {})).find("not supported"),
            std::string::npos);
  EXPECT_NE(message(writePly("quad.ply", kHeader, triangleBody(true, 4))).find("only triangles"), std::string::npos);
  EXPECT_NE(message(writePly("text.ply", "solid cube\n", {})).find("not a PLY file"), std::string::npos);
}

TEST(RunSimulatorMesh, NoiseFreeScansAreTheMeshSeenFromTheTrueLaserPose) {
  const MeshWorld w = room().build();
  RunSimulatorConfig c = exact();
  c.noise_free = true;
  c.laser_x = 0.2;
  const Pose2D start{kX0 + 4.0, kY0 + 3.0, 0.4};
  const SimulatedRun run = RunSimulator(w, c).simulate(still(start, 1.0));
  ASSERT_FALSE(run.scans.empty());
  const double lx = start.x + 0.2 * std::cos(start.yaw), ly = start.y + 0.2 * std::sin(start.yaw);
  for (size_t k = 0; k < run.scans[0].size(); ++k)
    EXPECT_NEAR(run.scans[0][k], toWalls(lx, ly, start.yaw + c.laser.angle(static_cast<int>(k))), 2e-3) << k;
}

TEST(RunSimulatorMesh, TheSweepMeasuresEachBeamWhereTheLaserIsThen) {
  const MeshWorld w = room().build();
  RunSimulatorConfig c = exact();
  c.noise_free = true;
  c.lidar.sweep = true;
  const double dt = beamTimeIncrement(c);
  EXPECT_NEAR(dt, 0.025 / 1440.0, 1e-12);  // 0.25 deg of a full turn in 25 ms
  const Pose2D start{kX0 + 5.0, kY0 + 4.0, 0.0};
  const double w_rad = 1.2;
  const TimedTrajectory traj = spin(start, w_rad, 1.0);
  const SimulatedRun run = RunSimulator(w, c).simulate(traj);
  size_t moved = 0;
  for (size_t i = 0; i < run.scan_times.size(); i += 7) {
    for (int k = 0; k < c.laser.num_beams; k += 20) {
      const Pose2D p = traj.at(run.scan_times[i] + k * dt);
      EXPECT_NEAR(run.scans[i][k], toWalls(p.x, p.y, p.yaw + c.laser.angle(k)), 2e-3);
      const Pose2D p0 = traj.at(run.scan_times[i]);
      moved += std::abs(run.scans[i][k] - toWalls(p0.x, p0.y, p0.yaw + c.laser.angle(k))) > 0.01;
    }
  }
  EXPECT_GT(moved, 50u);  // the skew is real: an instantaneous cast differs
  c.lidar.sweep = false;
  EXPECT_EQ(beamTimeIncrement(c), 0.0);
}

TEST(RunSimulatorMesh, MixedPixelsAppearAtDepthEdgesAtTheConfiguredRate) {
  Builder b = room();
  // Pillars in front of the far wall: many depth edges.
  for (int i = 0; i < 8; ++i) b.box(kX0 + 7.0, kY0 + 0.5 + i * 0.9, kX0 + 7.2, kY0 + 0.8 + i * 0.9, 0.0, 3.0);
  const MeshWorld w = b.build();
  RunSimulatorConfig c = exact();
  const Pose2D start{kX0 + 2.0, kY0 + 4.0, 0.0};
  for (double p : {0.0, 0.3, 0.7}) {
    c.lidar.mixed_pixel_probability = p;
    c.lidar.mixed_pixel_min_gap = 0.1;
    const SimulatedRun run = RunSimulator(w, c).simulate(still(start, 4.0));
    RunSimulatorConfig ideal = c;
    ideal.noise_free = true;
    const std::vector<float> clean = RunSimulator(w, ideal).castScan(start, {});
    size_t edges = 0, mixed = 0;
    for (const auto& s : run.scans) {
      for (size_t k = 0; k + 1 < clean.size(); ++k) {
        const double near = std::min(clean[k], clean[k + 1]), far = std::max(clean[k], clean[k + 1]);
        if (far - near <= 0.1) continue;
        ++edges;
        // One of the pair reads between the two surfaces.
        const auto between = [&](float r) { return r > near + 1e-3 && r < far - 1e-3; };
        mixed += between(s[k]) || between(s[k + 1]);
      }
    }
    ASSERT_GT(edges, 1000u);
    EXPECT_NEAR(static_cast<double>(mixed) / edges, p, 0.04) << "p = " << p;
  }
}

TEST(RunSimulatorMesh, GlassReturnsHeadOnMoreOftenThanObliquelyAndNeverWhenIdeal) {
  Builder b = room();
  b.wall(kX0 + 3.0, kY0, kX0 + 3.0, kY0 + 8.0, 0.0, 3.0, Surface::kGlass);
  const MeshWorld w = b.build();
  RunSimulatorConfig c = hokuyoUst10lxRun();
  c.range_noise = 0.0;
  c.lidar.mixed_pixel_probability = 0.0;
  c.lidar.sweep = false;
  c.laser_x = 0.0;
  c.laser_z = 1.0;
  const Pose2D start{kX0 + 1.0, kY0 + 4.0, 0.0};
  const SimulatedRun run = RunSimulator(w, c).simulate(still(start, 5.0));
  size_t head_on = 0, head_on_pane = 0, oblique = 0, oblique_pane = 0;
  for (const auto& s : run.scans) {
    for (int k = 0; k < c.laser.num_beams; ++k) {
      const double a = c.laser.angle(k);
      if (std::cos(a) <= 0.05) continue;
      const double pane = 2.0 / std::cos(a);
      if (std::abs(a) < 0.05) {
        ++head_on;
        head_on_pane += std::abs(s[k] - pane) < 1e-3;
      } else if (std::abs(a) > 0.9 && std::abs(a) < 1.1) {  // about 57 deg: cos^8 = 0.007
        ++oblique;
        oblique_pane += std::abs(s[k] - pane) < 1e-3;
      }
    }
  }
  ASSERT_GT(head_on, 500u);
  ASSERT_GT(oblique, 5000u);
  const double lobe = std::pow(std::cos(0.025), 8.0);
  EXPECT_NEAR(static_cast<double>(head_on_pane) / head_on, 0.05 + 0.75 * lobe, 0.05);
  EXPECT_NEAR(static_cast<double>(oblique_pane) / oblique, 0.05 + 0.75 * std::pow(std::cos(1.0), 8.0), 0.02);
  c.noise_free = true;
  const std::vector<float> ideal = RunSimulator(w, c).castScan(start, {});
  EXPECT_NEAR(ideal[540], 2.0, 1e-3);  // an ideal range finder sees the pane
}

TEST(RunSimulatorMesh, GrazingBeamsDropOutAsConfiguredAndNoReturnReadsAsTheDriverSays) {
  const MeshWorld w = room().build();
  RunSimulatorConfig c = exact();
  c.lidar.grazing_dropout_start_deg = 75.0;
  c.lidar.no_return = NoReturn::kBelowRangeMin;
  // Close to the south wall, looking along it: its beams meet it at every angle.
  const Pose2D start{kX0 + 1.0, kY0 + 0.3, 0.0};
  const SimulatedRun run = RunSimulator(w, c).simulate(still(start, 5.0));
  size_t graze = 0, dropped = 0, steep = 0, steep_dropped = 0;
  for (const auto& s : run.scans) {
    for (int k = 0; k < c.laser.num_beams; ++k) {
      const double a = c.laser.angle(k);
      if (std::sin(a) >= -0.01) continue;  // beams towards the south wall only
      const double incidence = std::acos(std::abs(std::sin(a))) * 180.0 / M_PI;
      const bool gone = s[k] < c.laser.range_min;
      if (gone) EXPECT_FLOAT_EQ(s[k], 0.001f);
      if (incidence > 80.0 && incidence < 85.0) ++graze, dropped += gone;
      if (incidence < 70.0) ++steep, steep_dropped += gone;
    }
  }
  ASSERT_GT(graze, 500u);
  EXPECT_NEAR(static_cast<double>(dropped) / graze, 0.5, 0.06);  // (82.5 - 75) / 15
  EXPECT_EQ(steep_dropped, 0u);
  c.lidar.grazing_dropout_start_deg = 90.0;
  const SimulatedRun off = RunSimulator(w, c).simulate(still(start, 1.0));
  for (const auto& s : off.scans)
    for (float r : s) EXPECT_GE(r, c.laser.range_min);
  // Into the open (no walls): NaN, +Inf or the code, as configured.
  Builder open;
  open.wall(kX0, kY0, kX0 + 1.0, kY0, 0.0, 3.0);
  const MeshWorld none = open.build();
  for (NoReturn n : {NoReturn::kNaN, NoReturn::kInfinity}) {
    c.lidar.no_return = n;
    const SimulatedRun r = RunSimulator(none, c).simulate(still({kX0 + 0.5, kY0 + 5.0, M_PI / 2}, 0.5));
    EXPECT_TRUE(n == NoReturn::kNaN ? std::isnan(r.scans[0][540]) : std::isinf(r.scans[0][540]));
  }
}

TEST(RunSimulatorMesh, ReturnsFadeBeyondTheRatedRange) {
  Builder b;
  b.box(kX0, kY0, kX0 + 40.0, kY0 + 2.0, 0.0, 3.0);  // a 40 m corridor
  const MeshWorld w = b.build();
  RunSimulatorConfig c = exact();
  c.lidar.rated_range = 10.0;
  c.lidar.detection_range = 25.0;
  const Pose2D start{kX0 + 0.5, kY0 + 1.0, 0.0};
  const SimulatedRun run = RunSimulator(w, c).simulate(still(start, 10.0));
  size_t far = 0, far_seen = 0, beyond_seen = 0;
  for (const auto& s : run.scans)
    for (int k = 0; k < c.laser.num_beams; ++k) {
      const double r = toBox(start.x, start.y, c.laser.angle(k), kX0, kY0, kX0 + 40.0, kY0 + 2.0);
      const bool seen = std::isfinite(s[k]) && s[k] >= c.laser.range_min;
      if (r > 25.0) beyond_seen += seen;
      if (r > 16.0 && r < 19.0) ++far, far_seen += seen;
    }
  ASSERT_GT(far, 100u);
  EXPECT_NEAR(static_cast<double>(far_seen) / far, 1.0 - (17.5 - 10.0) / 15.0, 0.08);
  EXPECT_EQ(beyond_seen, 0u);
}
