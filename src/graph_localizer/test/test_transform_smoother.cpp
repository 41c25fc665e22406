#include <gtest/gtest.h>

#include "graph_localizer/transform_smoother.h"

using namespace graph_localizer;

TEST(TransformSmoother, StartsWhereItIsToldAndConvergesAtTheBoundedRate) {
  TransformSmootherOptions o;
  o.max_translation_rate = 0.2;
  o.max_rotation_rate = 0.1;
  TransformSmoother s(o);
  const Pose2 odom(5.0, 3.0, 1.0);
  // Another localizer published map->odom = identity; ours says the robot is 0.3 m further along x.
  s.reset(Pose2());
  const Pose2 target(5.3, 3.0, 1.0);
  Pose2 prev_robot = s.current() * odom;
  int steps = 0;
  for (; steps < 200; ++steps) {
    const Pose2 robot = s.step(target, odom, 0.025) * odom;
    EXPECT_LE(robot.distanceTo(prev_robot), 0.2 * 0.025 + 1e-9);  // no jump: at most 5 mm per 25 ms step
    prev_robot = robot;
    if (robot.distanceTo(target) < 1e-9) break;
  }
  EXPECT_EQ(steps, 59);  // 0.3 m at 5 mm per step
  // Rotation is about the robot: the robot does not swing although odom's origin is 5.8 m away.
  const Pose2 turned(5.3, 3.0, 1.05);
  const Pose2 r1 = s.step(turned, odom, 0.025) * odom;
  EXPECT_NEAR(r1.x, 5.3, 1e-9);
  EXPECT_NEAR(r1.y, 3.0, 1e-9);
  EXPECT_NEAR(r1.yaw, 1.0025, 1e-9);
}

TEST(TransformSmoother, JumpsWhenCleared) {
  TransformSmoother s;
  const Pose2 odom(1.0, 0.0, 0.0);
  EXPECT_FALSE(s.initialized());
  const Pose2 m = s.step(Pose2(4.0, 2.0, 0.5), odom, 0.025);
  EXPECT_NEAR((m * odom).distanceTo(Pose2(4.0, 2.0, 0.5)), 0.0, 1e-12);
}
