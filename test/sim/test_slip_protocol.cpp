// The thesis's slip test (§5.5.1), reduced to every 30°, in the simulator with the real
// firmware; compared with the core's slip space (true μ, at rest).
#include "kiwi_controller/sim/slip_test.hpp"
#include "sim_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace kiwi_controller {
namespace {

TEST(SimSlipTest, NoSlipBelowAndSlipAboveTheModelThreshold) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  const sim::SimParams sim = sim::slipTestSimParams(model, sim::SimParams());
  const sim::SlipProtocol protocol;
  const double limit = sim::modelSlipThreshold(model, 0.0, 0.0);
  const sim::SlipTrialResult below = sim::runSlipTrial(model, sim, 0.0, 0.6 * limit, 0.0, protocol);
  ASSERT_TRUE(below.enabled);
  EXPECT_FALSE(below.slipped) << below.stop_error_m;
  EXPECT_FALSE(below.plant_reported_slip);
  EXPECT_LT(below.stop_error_m, 1e-3);
  const sim::SlipTrialResult above = sim::runSlipTrial(model, sim, 0.0, 1.4 * limit, 0.0, protocol);
  EXPECT_TRUE(above.slipped) << above.stop_error_m;
  EXPECT_TRUE(above.plant_reported_slip);
}

TEST(SimSlipTest, ReducedThesisProtocolMatchesTheCoreBetterThanAConstant) {
  const RobotModel model = sim_test::buildModel(sim_test::ethonParams());
  const sim::SimParams sim = sim::slipTestSimParams(model, sim::SimParams());
  sim::SlipProtocol protocol;
  protocol.bisection_steps = 8;  // 15 mm/s² resolution
  for (double xi : {0.0, 0.4}) {
    std::vector<sim::SlipRow> rows;
    for (int deg = 0; deg < 360; deg += 30) {
      sim::SlipRow row;
      row.direction_deg = deg;
      row.measured_mps2 = sim::measureSlipThreshold(model, sim, deg * M_PI / 180.0, xi, protocol);
      row.model_mps2 = sim::modelSlipThreshold(model, deg * M_PI / 180.0, xi);
      rows.push_back(row);
    }
    const sim::SlipStatistics s = sim::slipStatistics(rows);
    std::printf("xi = %.1f: core MAD %.4f m/s^2 (%.2f %%), r = %.4f; constant %.3f: MAD %.4f (%.2f %%)\n", xi,
                s.core_mad_mps2, s.core_mad_percent, s.core_correlation, s.constant_mps2,
                s.constant_mad_mps2, s.constant_mad_percent);
    SCOPED_TRACE(xi);
    EXPECT_LT(s.core_mad_percent, 5.0);
    EXPECT_LT(s.core_mad_percent, 0.5 * s.constant_mad_percent);
    EXPECT_GT(s.core_correlation, 0.95);
  }
}

}  // namespace
}  // namespace kiwi_controller
