// ROS-free planner benchmark: DWA and ND (MRPT) × three kinds of limits over fixed goal
// sequences in the demo world, on a kinematic robot whose commanded rates are checked
// against the TRUE-μ slip space.
//
//   kiwi_planner_bench [--robot config/ethon.yaml] [--world config/demo_world.yaml]
//                      [--sequences 20] [--goals 3] [--seed 1] [--planner dwa|nd|all]
//                      [--nd-margin M] [--mrpt-time-log]
//
// Limits: (a) phase — φ_v and φ_a(q) of the robot at its safe μ; (b) worst — a constant
// direction-independent prism at the worst direction (fits inside the phase spaces);
// (c) average — the prism at the mean over directions (leaves them).
#include "kiwi_controller/common/package_paths.hpp"
#include "kiwi_controller/core/robot_config.hpp"
#include "kiwi_controller/planners/dwa_planner.hpp"
#include "kiwi_controller/planners/kinematic_robot.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/world/world_yaml.hpp"
#include "kiwi_controller/planners/nd_navigator.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

using namespace kiwi_controller;
using namespace kiwi_controller::planners;

namespace {

struct Options {
  std::string robot = packageDataPath("config/ethon.yaml").string();
  std::string world = packageDataPath("config/demo_world.yaml").string();
  int sequences = 20;
  int goals = 3;
  unsigned seed = 1;
  std::string planner = "all";
  double nd_margin = -1.0;  // < 0: NdParams' default
  bool mrpt_time_log = false;
};

const char* const kUsage =
    "usage: kiwi_planner_bench [--robot F] [--world F] [--sequences N] [--goals N] [--seed S]\n"
    "                          [--planner dwa|nd|all] [--nd-margin M] [--mrpt-time-log]\n"
    "  DWA and ND (MRPT) x three kinds of limits (phase spaces, constant worst, constant average)\n"
    "  over fixed goal sequences in the demo world, on a kinematic robot; prints a markdown\n"
    "  table per planner. Defaults: config/ethon.yaml, config/demo_world.yaml, 20 sequences of\n"
    "  3 goals, seed 1, all planners, the ND safety margin of NdParams. --mrpt-time-log: MRPT's\n"
    "  time-logger reports (off by default). More in docs/planners.md \"Benchmark\".\n";

bool parseArgs(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&](std::string& out) {
      if (i + 1 >= argc) return false;
      out = argv[++i];
      return true;
    };
    std::string v;
    if (a == "--robot" && next(v)) o.robot = v;
    else if (a == "--world" && next(v)) o.world = v;
    else if (a == "--sequences" && next(v)) o.sequences = std::atoi(v.c_str());
    else if (a == "--goals" && next(v)) o.goals = std::atoi(v.c_str());
    else if (a == "--seed" && next(v)) o.seed = static_cast<unsigned>(std::atoi(v.c_str()));
    else if (a == "--planner" && next(v)) o.planner = v;
    else if (a == "--nd-margin" && next(v)) o.nd_margin = std::atof(v.c_str());
    else if (a == "--mrpt-time-log") o.mrpt_time_log = true;
    else {
      std::fputs(kUsage, stderr);
      return false;
    }
  }
  return o.sequences > 0 && o.goals > 0;
}

struct Sequence {
  Pose2 start;
  std::vector<Pose2> goals;
};

/// Fixed sequences: free points (clearance ≥ footprint + 0.3 m) at least 1.5 m apart.
std::vector<Sequence> makeSequences(const world::World& w, double radius, int count, int goals, unsigned seed) {
  std::mt19937 rng(seed);
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const auto& shape : w.shapes()) {
    for (const auto& p : shape.points) {
      x0 = std::min(x0, p.x()); y0 = std::min(y0, p.y());
      x1 = std::max(x1, p.x()); y1 = std::max(y1, p.y());
    }
  }
  std::uniform_real_distribution<double> ux(x0, x1), uy(y0, y1);
  auto freePoint = [&](const Eigen::Vector2d& away_from, bool check_distance) {
    for (;;) {
      const Eigen::Vector2d p(ux(rng), uy(rng));
      if (w.clearance(p) < radius + 0.3) continue;
      if (check_distance && (p - away_from).norm() < 1.5) continue;
      return p;
    }
  };
  std::vector<Sequence> out;
  for (int s = 0; s < count; ++s) {
    Sequence seq;
    const Eigen::Vector2d start = freePoint(Eigen::Vector2d::Zero(), false);
    seq.start = Pose2(start.x(), start.y(), 0.0);
    Eigen::Vector2d last = start;
    for (int g = 0; g < goals; ++g) {
      last = freePoint(last, true);
      seq.goals.emplace_back(last.x(), last.y(), 0.0);
    }
    out.push_back(seq);
  }
  return out;
}

struct Totals {
  int sequences_done = 0;
  int goals_reached = 0;
  int goals_total = 0;
  double time_s = 0.0;          // over sequences every mode of this planner completed
  double slip_time_s = 0.0;
  double unsafe_time_s = 0.0;
  double outside_velocity_s = 0.0;
  int collisions = 0;
  double peak_rim_speed = 0.0;
};

}  // namespace

int main(int argc, char** argv) {
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;
  Options opt;
  if (!parseArgs(argc, argv, opt)) return 2;

  FlatConfig flat;
  std::string error = loadYamlFlatConfig(opt.robot, flat);
  if (!error.empty()) { std::fprintf(stderr, "%s\n", error.c_str()); return 1; }
  const RobotConfigResult rc = parseRobotConfig(flat);
  if (!rc.ok()) { std::fprintf(stderr, "%s: %s\n", opt.robot.c_str(), rc.error.c_str()); return 1; }
  const RobotModelResult mr = buildRobotModel(rc.params);
  if (!mr.ok()) { std::fprintf(stderr, "%s\n", mr.error.c_str()); return 1; }
  const RobotModel& model = mr.model;

  world::WorldFile wf;
  error = world::loadWorldFile(opt.world, wf);
  if (!error.empty()) { std::fprintf(stderr, "%s\n", error.c_str()); return 1; }
  // Fewer beams than the demo's laser keep the benchmark fast; noise stays on, seeded.
  world::LaserParams laser_params = wf.laser;
  const double increment = wf.laser.angleIncrement();
  const bool full_circle = std::abs(wf.laser.angle_max_rad - wf.laser.angle_min_rad + increment - 2.0 * 3.14159265358979) < 1e-6;
  laser_params.beam_count = 180;
  if (full_circle) laser_params.angle_max_rad = laser_params.angle_min_rad + 2.0 * 3.14159265358979 * 179.0 / 180.0;

  const std::vector<Sequence> sequences = makeSequences(wf.world, wf.robot_radius_m, opt.sequences, opt.goals, opt.seed);

  std::vector<std::string> planners;
  if (opt.planner == "all" || opt.planner == "dwa") planners.push_back("dwa");
  if (opt.planner == "all" || opt.planner == "nd") planners.push_back("nd");
  const LimitMode modes[3] = {LimitMode::kPhaseSpace, LimitMode::kConstantWorst, LimitMode::kConstantAverage};

  EpisodeConfig ecfg;
  ecfg.robot_radius_m = wf.robot_radius_m;
  ecfg.true_friction = model.params.friction_coefficient;
  ecfg.safe_friction = model.params.usableFriction();

  std::printf("kiwi_planner_bench: %d sequences × %d goals, seed %u, robot %s, world %s\n", opt.sequences,
              opt.goals, opt.seed, opt.robot.c_str(), opt.world.c_str());
  for (const std::string& planner : planners) {
    std::map<int, std::vector<EpisodeResult>> results;
    for (int m = 0; m < 3; ++m) {
      LimitsConfig lc;
      lc.mode = modes[m];
      lc.friction = model.params.usableFriction();
      const LimitsProvider provider(model, lc);
      if (m > 0) {
        const ConstantLimits& c = provider.constantLimits();
        std::printf("  %-7s limits: |v| <= %.3f m/s, |w| <= %.3f rad/s, |a| <= %.3f m/s^2, |xi| <= %.3f rad/s^2\n",
                    limitModeName(modes[m]), c.linear_speed_mps, c.angular_speed_radps, c.linear_accel_mps2,
                    c.angular_accel_radps2);
      }
      for (std::size_t s = 0; s < sequences.size(); ++s) {
        world::LaserParams lp = laser_params;
        lp.seed = opt.seed + static_cast<unsigned>(s);
        world::LaserSimulator laser(lp);
        if (planner == "dwa") {
          DwaParams dp;
          dp.robot_radius_m = wf.robot_radius_m;
          DwaPlanner dwa(dp);
          results[m].push_back(runEpisode(model, provider, wf.world, laser, ecfg, sequences[s].start,
                                          sequences[s].goals, dwaPlannerStep(dwa), dp.goal_tolerance_m));
        }
        else {
          NdParams np;
          np.robot_radius_m = wf.robot_radius_m;
          if (opt.nd_margin >= 0.0) np.safety_margin_m = opt.nd_margin;
          np.mrpt_time_log = opt.mrpt_time_log;
          NdPlannerStep nd(model, np);
          results[m].push_back(runEpisode(model, provider, wf.world, laser, ecfg, sequences[s].start,
                                          sequences[s].goals, nd.step(), np.goal_tolerance_m));
        }
      }
    }
    // Times are compared over the sequences that every mode completed.
    std::vector<bool> all_done(sequences.size(), true);
    for (int m = 0; m < 3; ++m)
      for (std::size_t s = 0; s < sequences.size(); ++s)
        all_done[s] = all_done[s] && results[m][s].failure.empty();
    int common = 0;
    for (bool b : all_done) common += b ? 1 : 0;
    Totals totals[3];
    for (int m = 0; m < 3; ++m) {
      for (std::size_t s = 0; s < sequences.size(); ++s) {
        const EpisodeResult& r = results[m][s];
        Totals& t = totals[m];
        t.sequences_done += r.failure.empty() ? 1 : 0;
        t.goals_reached += r.goals_reached;
        t.goals_total += r.goals_total;
        if (all_done[s]) t.time_s += r.time_s;
        t.slip_time_s += r.slip_time_s;
        t.unsafe_time_s += r.unsafe_time_s;
        t.outside_velocity_s += r.outside_velocity_time_s;
        t.collisions += r.collisions;
        t.peak_rim_speed = std::max(t.peak_rim_speed, r.peak_rim_speed_mps);
      }
    }
    std::printf("\nplanner %s (times over the %d sequences all three modes completed)\n", planner.c_str(), common);
    std::printf("| limits  | sequences done | goals | time to goals [s] | vs worst | slip time [s] | outside safe-mu [s] | outside phi_v [s] | collisions | peak rim speed [m/s] |\n");
    std::printf("|---------|----------------|-------|-------------------|----------|---------------|---------------------|-------------------|------------|----------------------|\n");
    for (int m = 0; m < 3; ++m) {
      const Totals& t = totals[m];
      const double ratio = totals[1].time_s > 0.0 ? t.time_s / totals[1].time_s : 0.0;
      std::printf("| %-7s | %7d / %-4zu | %2d/%-2d | %17.1f | %7.1f%% | %13.2f | %19.2f | %17.2f | %10d | %20.3f |\n",
                  limitModeName(modes[m]), t.sequences_done, sequences.size(), t.goals_reached, t.goals_total,
                  t.time_s, 100.0 * ratio, t.slip_time_s, t.unsafe_time_s, t.outside_velocity_s, t.collisions,
                  t.peak_rim_speed);
    }
    for (int m = 0; m < 3; ++m)
      for (std::size_t s = 0; s < sequences.size(); ++s)
      {
        const EpisodeResult& r = results[m][s];
        if (!r.failure.empty())
          std::printf("  %s/%s sequence %zu: %s\n", planner.c_str(), limitModeName(modes[m]), s, r.failure.c_str());
        if (r.collisions > 0)
          std::printf("  %s/%s sequence %zu: %d collision(s), first at (%.2f, %.2f) m with twist (%.2f, %.2f, %.2f)\n",
                      planner.c_str(), limitModeName(modes[m]), s, r.collisions, r.first_collision_pose.x(),
                      r.first_collision_pose.y(), r.first_collision_twist.x(), r.first_collision_twist.y(),
                      r.first_collision_twist.z());
      }
  }
  return 0;
}
