#include "kiwi_controller/core/limits.hpp"
#include "test_robots.hpp"

#include <cmath>

using namespace kiwi_test;

namespace {

struct Forces {
  Eigen::Vector3d drive, load;
};

Forces forcesAt(const RobotModel& model, const Twist& twist, const Twist& rate) {
  Forces f;
  wheelForces(model, cogAcceleration(model, twist, rate), f.drive, f.load);
  return f;
}

}  // namespace

TEST(Reserves, SlipReserveLandsOnTheFrictionBoundary) {
  std::mt19937_64 rng(3);
  for (int k = 0; k < 3000; ++k) {
    const RobotModel model = buildOrDie(randomThreeWheelRobot(rng));
    const double mu = model.params.usableFriction();
    const Twist twist = randomTwist(rng, 0.5, model.base_radius_m);
    const Twist rate = randomTwist(rng, 5.0, model.base_radius_m);
    HalfSpaceSet set;
    AccelerationSets slip_only;
    slip_only.tip_over = slip_only.torque = false;
    buildAccelerationSpace(model, twist, mu, slip_only, set);
    const RayResult ray = castRay(set, rate);
    if (!ray.entered || !std::isfinite(ray.scale)) continue;
    const Forces f = forcesAt(model, twist, ray.scale * rate);
    // Some wheel uses exactly μ·load; none uses more.
    double worst = -1e300;
    for (int i = 0; i < 3; ++i) worst = std::max(worst, std::abs(f.drive(i)) - mu * f.load(i));
    const double scale = mu * model.params.mass_kg * model.params.gravity_mps2;
    ASSERT_NEAR(worst / scale, 0.0, 1e-9) << k;
  }
}

TEST(Reserves, TipOverReserveIsThesisEquation50) {
  const RobotModel model = buildOrDie(ethonParams(true));
  HalfSpaceSet set;
  const AccelerationRows rows =
      buildAccelerationSpace(model, Twist::Zero(), model.params.usableFriction(), AccelerationSets{}, set);
  // Wheel 1 at (0, r) unloads when a_y reaches g r / (2h).
  const RayResult ray = castRay(set, Twist(0, 1, 0), rows.tip_begin, rows.tip_end);
  EXPECT_NEAR(ray.scale, 9.81 * 0.30 / (2 * 0.35), 1e-9);
  EXPECT_EQ(set.tag[ray.binding_row].kind, ConstraintKind::kTipOver);
  EXPECT_EQ(set.tag[ray.binding_row].wheel, 0);
  // Loads do not depend on ξ: a pure angular rate never tips the robot.
  EXPECT_EQ(castRay(set, Twist(0, 0, 1), rows.tip_begin, rows.tip_end).scale, kUnbounded);
}

TEST(Reserves, TorqueReserveAtSpeed) {
  RobotParams p = ethonParams(true);
  p.motor.current_limit_A = 0.0;
  const RobotModel model = buildOrDie(p);
  HalfSpaceSet set;
  // Driving at 1 m/s along x: rim speeds (1, −0.5, −0.5).
  const Twist twist(1.0, 0.0, 0.0);
  const AccelerationRows rows = buildAccelerationSpace(model, twist, p.usableFriction(), AccelerationSets{}, set);
  const Twist rate(1.0, 0.0, 0.0);
  const RayResult ray = castRay(set, rate, rows.torque_begin, rows.torque_end);
  // Wheel 1 needs F = (2/3)·m·a and has (24 − 4)·0.2/1.5/0.05 = 53.33 N at 1 m/s.
  const double f_needed = 2.0 / 3.0 * p.mass_kg;
  EXPECT_NEAR(ray.scale, (20.0 * 0.2 / 1.5 / 0.05) / f_needed, 1e-9);
  EXPECT_EQ(set.tag[ray.binding_row].kind, ConstraintKind::kTorqueDrive);
  EXPECT_EQ(set.tag[ray.binding_row].wheel, 0);
}

TEST(Reserves, ThesisFrictionReserveIsExactOnlyWithoutLoadTransfer) {
  RobotParams flat = ethonParams(true);
  flat.cog_m.z() = 0.0;
  const RobotModel flat_model = buildOrDie(flat);
  const RobotModel tall_model = buildOrDie(ethonParams(true));
  std::mt19937_64 rng(5);
  double largest_ratio = 1.0, smallest_ratio = 1.0;
  for (int k = 0; k < 2000; ++k) {
    const Twist rate = randomTwist(rng, 1.0, 0.3);
    for (const RobotModel* model : {&flat_model, &tall_model}) {
      const double mu = model->params.usableFriction();
      HalfSpaceSet set;
      AccelerationSets slip_only;
      slip_only.tip_over = slip_only.torque = false;
      buildAccelerationSpace(*model, Twist::Zero(), mu, slip_only, set);
      const double exact = castRay(set, rate).scale;
      const double thesis = thesisFrictionReserve(*model, rate, mu);
      if (model == &flat_model) {
        ASSERT_NEAR(thesis / exact, 1.0, 1e-9);
      } else {
        largest_ratio = std::max(largest_ratio, thesis / exact);
        smallest_ratio = std::min(smallest_ratio, thesis / exact);
      }
    }
  }
  // With h = 0.35 m the printed σ_f misses the boundary both ways for small requests.
  EXPECT_GT(largest_ratio, 1.05);
  EXPECT_LT(smallest_ratio, 0.95);
}

TEST(Reserves, ThesisFrictionReserveOvershootsAndFallsShort) {
  const RobotModel model = buildOrDie(ethonParams(true));
  const double mu = model.params.usableFriction(), g = 9.81, r = 0.30, h = 0.35;
  HalfSpaceSet set;
  AccelerationSets slip_only;
  slip_only.tip_over = slip_only.torque = false;
  buildAccelerationSpace(model, Twist::Zero(), mu, slip_only, set);
  // Along ±y wheels 2 and 3 slip when a/√3 = μ (r g ± h a) / (3r) (drive a m/√3, load
  // m (r g ± h a)/(3r)): the exact boundary, by hand.
  const double boundary_forward = mu * g / 3 / (1 / std::sqrt(3.0) - mu * h / (3 * r));
  const double boundary_backward = mu * g / 3 / (1 / std::sqrt(3.0) + mu * h / (3 * r));
  const Twist forward(0.0, 4.0, 0.0), backward(0.0, -5.0, 0.0);
  EXPECT_NEAR(castRay(set, forward).scale * 4.0, boundary_forward, 1e-9);
  EXPECT_NEAR(castRay(set, backward).scale * 5.0, boundary_backward, 1e-9);
  // Eq. (39) evaluates μ_required at the request, where the loads differ from those at
  // the boundary: 33 % too far forward, 55 % short backward.
  const double over = thesisFrictionReserve(model, forward, mu) / castRay(set, forward).scale;
  const double short_of = thesisFrictionReserve(model, backward, mu) / castRay(set, backward).scale;
  EXPECT_GT(over, 1.3);
  EXPECT_LT(short_of, 0.5);
}

TEST(Reserves, ZeroRateOutsideWhenCorneringTooFast) {
  const RobotModel model = buildOrDie(ethonParams());
  HalfSpaceSet set;
  // 1.3 m/s on a 1.2 m radius needs ~1.4 m/s² sideways; μ_safe g ≈ 1.48 minus load
  // transfer leaves less than that in some direction: at 2 m/s it is surely outside.
  buildAccelerationSpace(model, Twist(2.0, 0.0, 2.0 / 1.2), model.params.usableFriction(), AccelerationSets{}, set);
  EXPECT_FALSE(set.contains(Twist::Zero()));
  buildAccelerationSpace(model, Twist(0.3, 0.0, 0.0), model.params.usableFriction(), AccelerationSets{}, set);
  EXPECT_TRUE(set.contains(Twist::Zero()));
}

TEST(Reserves, TurningReserveEndsWhereTheZeroRateLeavesTheSet) {
  std::mt19937_64 rng(17);
  int bounded = 0;
  for (int k = 0; k < 3000; ++k) {
    const RobotModel model = buildOrDie(randomThreeWheelRobot(rng));
    const double mu = model.params.usableFriction();
    const Twist twist = randomTwist(rng, 2.0, model.base_radius_m);
    ConstraintTag tag;
    const double s = turningReserve(model, twist, mu, &tag);
    if (!std::isfinite(s)) continue;
    ++bounded;
    HalfSpaceSet set;
    // Just inside: the zero rate is feasible; just outside: it is not.
    buildAccelerationSpace(model, (1 - 1e-6) * s * twist, mu, AccelerationSets{}, set);
    ASSERT_TRUE(set.contains(Twist::Zero())) << k;
    buildAccelerationSpace(model, (1 + 1e-6) * s * twist, mu, AccelerationSets{}, set);
    ASSERT_FALSE(set.contains(Twist::Zero())) << k;
    // …and the binding limit is the row that fails.
    buildAccelerationSpace(model, s * twist, mu, AccelerationSets{}, set);
    double worst = kUnbounded;
    ConstraintTag worst_tag;
    for (int j = 0; j < set.size; ++j)
      if (set.offset[j] < worst) {
        worst = set.offset[j];
        worst_tag = set.tag[j];
      }
    ASSERT_EQ(worst_tag.wheel, tag.wheel) << k;
  }
  EXPECT_GT(bounded, 2000);
}

TEST(Reserves, TurningReserveOfEthon) {
  const RobotModel model = buildOrDie(ethonParams(true));
  const double mu = model.params.usableFriction();
  // Straight driving needs no turning force; only the motors' no-load speed (6 m/s) ends it.
  EXPECT_NEAR(turningReserve(model, Twist(1.0, 0.0, 0.0), mu), 6.0 / 1.0, 1e-9);
  // 1 m/s at 1.6 rad/s needs 1.6 m/s² sideways (CoG at the centre): more than friction
  // gives, so the reserve is below 1; at the reserve the zero rate touches the boundary.
  const double s = turningReserve(model, Twist(1.0, 0.0, 1.6), mu);
  EXPECT_LT(s, 1.0);
  EXPECT_GT(s, 0.5);
}
