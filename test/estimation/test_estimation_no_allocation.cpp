// No heap allocation per IMU sample or per estimator update, nor per DriveCycle cycle with
// samples queued and friction settings changing.
#include "kiwi_controller/estimation/slip_estimator.hpp"
#include "estimation/imu_synth.hpp"
#include "support/count_allocations.hpp"
#include "support/ethon.hpp"

#include <gtest/gtest.h>

namespace kiwi_test {
namespace {

using namespace kiwi_controller;
using namespace kiwi_controller::estimation;

TEST(EstimationNoAllocation, PerSampleAndPerUpdate) {
  const RobotModel model = ethonModel();
  FrictionSettings fs;
  fs.friction_coefficient = 0.26;
  fs.friction_safety = 0.58;
  fs.recovery_rate_per_s = 0.02;
  SlipEstimator est(model, EstimatorConfig{}, fs);
  ImuRing<64> ring;
  std::mt19937_64 rng(1);
  ImuNoise noise;
  std::vector<ImuSample> samples;
  for (int k = 0; k < 2000; ++k)
    samples.push_back(imuAt(k * 0.005, Twist(0.3, 0.0, 0.2), 0.0, Eigen::Vector2d(0.0, 0.06), Eigen::Vector3d(0.1, 0, 0.2),
                            noise, rng));
  const long n = allocationsDuring([&] {
    for (int k = 0; k < 2000; ++k) {
      ring.push(samples[k]);
      ImuSample s;
      while (ring.pop(s)) est.addSample(s, k * 0.005);
      // A slip in the middle, so every branch runs.
      const Twist enc = k > 800 && k < 900 ? Twist(0.5, 0.0, 0.2) : Twist(0.3, 0.0, 0.2);
      if (k % 2) est.update(k * 0.005, enc, true);
      if (k == 1500) est.setSettings(fs);
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_GE(est.status().detections, 1u);
  EXPECT_EQ(est.status().samples_used, 2000u);
}

}  // namespace
}  // namespace kiwi_test
