// AMCL's w_slow / w_fast recovery in log space.
#include <gtest/gtest.h>

#include "gmcl_handoff/random_injection.h"

namespace gmcl_handoff {
namespace {

TEST(RandomInjection, NeverInjectsWhileTheLikelihoodIsSteady) {
  RandomInjection r(0.001, 0.1);
  for (int i = 0; i < 200; ++i) {
    r.update(-120.0);
    EXPECT_EQ(r.injectionProbability(), 0.0) << i;
  }
}

TEST(RandomInjection, InjectsWhenTheLikelihoodDropsAndStopsAfterReset) {
  RandomInjection r(0.001, 0.1);
  for (int i = 0; i < 5000; ++i) r.update(-100.0);  // w_slow needs ~1 / alpha_slow updates to settle
  for (int i = 0; i < 10; ++i) r.update(-110.0);  // a likelihood e^-10 times lower: lost
  EXPECT_GT(r.injectionProbability(), 0.5);
  r.reset();
  r.update(-110.0);
  EXPECT_EQ(r.injectionProbability(), 0.0);
}

TEST(RandomInjection, DisabledByZeroAlphas) {
  RandomInjection r(0.0, 0.0);
  EXPECT_FALSE(r.enabled());
  r.update(-1.0);
  r.update(-100.0);
  EXPECT_EQ(r.injectionProbability(), 0.0);
}

}  // namespace
}  // namespace gmcl_handoff
