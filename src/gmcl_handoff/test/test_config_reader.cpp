// GmclConfig from name=value pairs: the one parameter table of the nodelet and the offline tools.
#include <gtest/gtest.h>

#include "gmcl_handoff/config_reader.h"

namespace gmcl_handoff {
namespace {

TEST(ConfigReader, ReadsNamedValuesAndKeepsTheRest) {
  std::vector<std::string> errors;
  KeyValueSource s({{"max_particles", "3000"}, {"laser_model_type", "likelihood_field"}, {"use_ser", "false"},
                    {"laser_sigma_hit", "0.1"}, {"initial_pose_x", "2.5"}},
                   [&](const std::string& m) { errors.push_back(m); });
  GmclConfig c;
  const bool global = readGmclConfig(s, &c, [&](const std::string& m) { errors.push_back(m); });
  EXPECT_TRUE(errors.empty());
  EXPECT_EQ(c.max_particles, 3000);
  EXPECT_EQ(c.laser_model_type, LaserModel::kLikelihoodField);
  EXPECT_FALSE(c.use_ser);
  EXPECT_DOUBLE_EQ(c.laser_sigma_hit, 0.1);
  EXPECT_DOUBLE_EQ(c.initial_pose_x, 2.5);
  EXPECT_FALSE(global);  // an initial pose is given
  EXPECT_EQ(c.min_particles, GmclConfig().min_particles);
  EXPECT_TRUE(s.unused().empty());
}

TEST(ConfigReader, ReportsBadValuesAndUnknownNames) {
  std::vector<std::string> errors;
  auto note = [&](const std::string& m) { errors.push_back(m); };
  KeyValueSource s({{"max_particles", "many"}, {"laser_model_type", "sonar"}, {"kld_err", "-1"}, {"max_partcles", "9"}},
                   note);
  GmclConfig c;
  EXPECT_TRUE(readGmclConfig(s, &c, note));  // no initial pose: global localization
  ASSERT_EQ(errors.size(), 3u);
  auto reported = [&](const std::string& what) {
    for (const auto& e : errors)
      if (e.find(what) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(reported("max_particles = 'many' is not an integer"));
  EXPECT_TRUE(reported("laser_model_type 'sonar' is neither 'beam' nor 'likelihood_field'"));
  EXPECT_TRUE(reported("parameter kld_err = -1 is outside"));
  EXPECT_EQ(c.max_particles, GmclConfig().max_particles);
  EXPECT_EQ(c.laser_model_type, GmclConfig().laser_model_type);
  EXPECT_DOUBLE_EQ(c.kld_err, GmclConfig().kld_err);
  EXPECT_EQ(s.unused(), std::vector<std::string>{"max_partcles"});
}

}  // namespace
}  // namespace gmcl_handoff
