// Random teleop soak of the simulated Ethon (firmware amplifiers, motors, a rigid body whose
// wheels slip) driven by the node's ROS-free master + DriveController in lockstep on the
// simulator's clock: piecewise-constant twists up to 1.5 m/s and 3 rad/s at 50 Hz, bursts
// at 1 kHz, NaN / Inf / 1e30 commands, silences past the timeout. Seeded; the same seed
// with force_limits off prints the old behaviour's slip beside it.
#include "fault_rig.hpp"

#include <cstdio>
#include <random>
#include <utility>
#include <vector>

using namespace kiwi_faults;
using kiwi_controller::master::DriveControllerConfig;

namespace {

struct SoakResult {
  long slip_samples = 0;   ///< control cycles (100 Hz, as sim/wheel_slip) with a wheel slipping
  long slip_steps = 0;     ///< physics steps (1 kHz) with a wheel slipping
  long lifted_steps = 0;   ///< physics steps with a wheel off the floor
  long samples = 0;
  long rejected = 0;       ///< commands the node's gate refused
  long unguaranteed = 0;   ///< cycles whose clamp was only the hull of 0 and the plan
  double worst_grip = 0;   ///< largest |F_i| / (μ N_i) while sticking
};

SoakResult soak(bool force_limits, std::uint64_t seed, double seconds, double min_hold_s, double max_hold_s) {
  DriveControllerConfig drive = FaultRig::driveConfig();
  drive.force_limits = force_limits;
  FaultRig rig(drive);
  SoakResult r;
  EXPECT_GT(rig.runUntil([&] { return rig.master_.allOperational(); }, 2.0), 0.0);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Twist twist = Twist::Zero();
  double hold_until = 0.0, silent_until = 0.0, burst_until = 0.0, next_publish = 0.0;
  const double mu = rig.model_.params.friction_coefficient;
  const double end = rig.now() + seconds;
  while (rig.now() < end) {
    const double now = rig.now();
    if (now >= hold_until) {
      hold_until = now + min_hold_s + (max_hold_s - min_hold_s) * u(rng);
      const double pick = u(rng);
      const double speed = 1.5 * std::sqrt(u(rng)), heading = 2.0 * M_PI * u(rng);
      twist = Twist(speed * std::cos(heading), speed * std::sin(heading), 3.0 * (2.0 * u(rng) - 1.0));
      if (pick < 0.05) {
        twist[static_cast<int>(3 * u(rng)) % 3] = pick < 0.02 ? NAN : pick < 0.035 ? INFINITY : 1e30;
      } else if (pick < 0.10) {
        silent_until = now + 0.6 + 0.9 * u(rng);  // past the 0.5 s timeout
      } else if (pick < 0.15) {
        burst_until = now + 0.2;
      }
    }
    const bool publish = now >= silent_until && (now >= burst_until ? now >= next_publish - 1e-9 : true);
    if (publish) {
      if (now >= next_publish - 1e-9) next_publish = now + 0.02;
      if (rig.controller_.rejectCommand(twist) == nullptr) rig.slot_.write(twist, now);
      else ++r.rejected;
    }
    const bool cycle = rig.robot_->timeNs() % 10000000 == 0;
    rig.step();
    if (cycle && !rig.controller_.result().force_budget.guaranteed && force_limits) ++r.unguaranteed;
    const sim::ContactReport& c = rig.robot_->plant().contacts();
    const auto& contact = rig.robot_->plant().state().contact;
    bool slipping = false, lifted = false;
    for (int i = 0; i < 3; ++i) {
      slipping |= c.slipping[i];
      lifted |= contact[i] == sim::WheelContact::kLifted;
      if (!c.slipping[i] && c.load_N[i] > 0)
        r.worst_grip = std::max(r.worst_grip, std::abs(c.drive_force_N[i]) / (mu * c.load_N[i]));
    }
    r.slip_steps += slipping;
    r.lifted_steps += lifted;
    if (cycle) {
      ++r.samples;
      r.slip_samples += slipping;
    }
  }
  return r;
}

void print(const char* name, const SoakResult& on, const SoakResult& off) {
  std::printf("%s: force limits on: %ld slipping samples of %ld (%ld ms of slip), worst grip %.3f mu, %ld cycles unguaranteed; "
              "off (same seed): %ld slipping samples (%ld ms), worst grip %.3f mu; %ld / %ld commands rejected\n",
              name, on.slip_samples, on.samples, on.slip_steps, on.worst_grip, on.unguaranteed, off.slip_samples,
              off.slip_steps, off.worst_grip, on.rejected, off.rejected);
}

}  // namespace

TEST(Soak, RandomTeleopNeverSlipsOrTips) {
  // Five seeds of 300 s each: 1500 s of driving at the limits.
  long slip_on = 0, slip_off = 0, samples = 0;
  double worst_on = 0.0;
  for (std::uint64_t seed : {7u, 8u, 9u, 10u, 11u}) {
    const SoakResult on = soak(true, seed, 300.0, 0.2, 2.0);
    const SoakResult off = soak(false, seed, 300.0, 0.2, 2.0);
    char name[32];
    std::snprintf(name, sizeof name, "soak 300 s seed %d", static_cast<int>(seed));
    print(name, on, off);
    EXPECT_GT(on.rejected, 0);
    EXPECT_EQ(on.slip_steps, 0) << "seed " << seed;
    EXPECT_EQ(on.lifted_steps, 0) << "seed " << seed;
    EXPECT_EQ(off.lifted_steps, 0) << "seed " << seed;
    EXPECT_EQ(on.unguaranteed, 0) << "seed " << seed;
    slip_on += on.slip_samples;
    slip_off += off.slip_samples;
    samples += on.samples;
    worst_on = std::max(worst_on, on.worst_grip);
  }
  std::printf("SOAK: %ld s of random teleop: %ld slipping samples with force limits, %ld without; worst grip %.3f mu\n",
              samples / 100, slip_on, slip_off, worst_on);
  EXPECT_GE(samples, 150000);
  // The clamp's stated bound: every wheel within 0.9 μ of its load while it grips.
  EXPECT_LE(worst_on, 0.9);
}

TEST(Soak, FastSteppedTeleopNeverSlips) {
  const SoakResult on = soak(true, 11, 150.0, 0.2, 0.5);
  const SoakResult off = soak(false, 11, 150.0, 0.2, 0.5);
  print("fast-stepped 150 s", on, off);
  EXPECT_EQ(on.slip_steps, 0);
  EXPECT_EQ(on.lifted_steps, 0);
}

namespace {

struct StepResponse {
  double rise_s = -1.0;         ///< body speed 10 → 90 % of the step
  double overshoot = 0.0;       ///< beyond the step, fraction of it
  double peak_tracking_mps = 0; ///< largest |rim reference − measured rim speed| while ramping
  double peak_grip = 0;         ///< largest |F| / (μ N) of a gripping wheel
  long slip_steps = 0;
};

// A cmd_vel step from rest to `twist` (published at 50 Hz), 2 s, ground truth of the plant.
StepResponse stepResponse(bool force_limits, const Twist& twist) {
  DriveControllerConfig drive = FaultRig::driveConfig();
  drive.force_limits = force_limits;
  FaultRig rig(drive);
  StepResponse s;
  EXPECT_GT(rig.runUntil([&] { return rig.master_.allOperational(); }, 2.0), 0.0);
  rig.command(twist);
  const double t0 = rig.now(), mu = rig.model_.params.friction_coefficient;
  std::vector<std::pair<double, double>> speeds;  // (t, |v|) of the plant
  while (rig.now() < t0 + 2.5) {
    const bool cycle = rig.robot_->timeNs() % 10000000 == 0;
    rig.step();
    speeds.emplace_back(rig.now(), rig.speed());
    const sim::ContactReport& c = rig.robot_->plant().contacts();
    for (int i = 0; i < 3; ++i) {
      s.slip_steps += c.slipping[i];
      if (!c.slipping[i] && c.load_N[i] > 0) s.peak_grip = std::max(s.peak_grip, std::abs(c.drive_force_N[i]) / (mu * c.load_N[i]));
      if (cycle && rig.master_.wheel(i).has_tpdo1)
        s.peak_tracking_mps = std::max(s.peak_tracking_mps, std::abs(rig.master_.wheel(i).reference_rim_speed_mps -
                                                                     rig.master_.wheel(i).rim_speed_mps));
    }
  }
  // The step's end value: the twist the limiter lets the robot hold (a turning request may
  // be scaled into the holdable set), the plant's speed over the last 0.3 s.
  double v = 0.0;
  int n = 0;
  for (const auto& p : speeds)
    if (p.first > t0 + 2.2) v += p.second, ++n;
  v /= n;
  double t10 = -1.0;
  for (const auto& p : speeds) {
    if (t10 < 0 && p.second >= 0.1 * v) t10 = p.first;
    if (s.rise_s < 0 && p.second >= 0.9 * v) s.rise_s = p.first - t10;
    s.overshoot = std::max(s.overshoot, p.second / v - 1.0);
  }
  return s;
}

}  // namespace

TEST(StepResponse, TheFeedForwardTracksTighterAndTheClampKeepsTheGrip) {
  for (const Twist& twist : {Twist(0.8, 0.0, 0.0), Twist(-0.4, 0.6, 1.5)}) {
    const StepResponse on = stepResponse(true, twist), off = stepResponse(false, twist);
    std::printf("step to (%.1f, %.1f, %.1f): rise %.3f / %.3f s, overshoot %.1f / %.1f %%, peak rim tracking error %.4f / %.4f m/s, "
                "peak grip %.3f / %.3f mu, slip %ld / %ld ms (force budget / old behaviour)\n",
                twist.x(), twist.y(), twist.z(), on.rise_s, off.rise_s, 100 * on.overshoot, 100 * off.overshoot,
                on.peak_tracking_mps, off.peak_tracking_mps, on.peak_grip, off.peak_grip, on.slip_steps, off.slip_steps);
    EXPECT_GT(on.rise_s, 0.0);
    // The ramp is the limiter's: the budget changes neither its time nor its overshoot much …
    EXPECT_NEAR(on.rise_s, off.rise_s, 0.1 * off.rise_s);
    EXPECT_LE(on.overshoot, off.overshoot + 0.005);
    EXPECT_LT(on.overshoot, 0.05);
    // … the feed-forward leaves the loop only the residual to correct …
    EXPECT_LT(on.peak_tracking_mps, off.peak_tracking_mps);
    // … and no wheel passes the clamp's 0.9 μ.
    EXPECT_LE(on.peak_grip, 0.9);
    EXPECT_EQ(on.slip_steps, 0);
  }
}
