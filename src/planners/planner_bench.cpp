// ROS-free planner benchmark: DWA and ND (MRPT) × three kinds of limits over goal sequences in
// a world (a world YAML or a map_server map), each goal reached along the global planner's
// path with obstacle memory — what the planner nodes do — on a kinematic robot or on the
// simulator's physics, with each leg's time set against its time-optimal traversal.
//
// Limits: (a) phase — φ_v and φ_a(q) of the robot at its safe μ; (b) worst — a constant
// direction-independent prism at the worst direction (fits inside the phase spaces);
// (c) average — the prism at the mean over directions (leaves them).
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/common/json_writer.hpp"
#include "kiwi_controller/common/package_paths.hpp"
#include "kiwi_controller/core/robot_config.hpp"
#include "kiwi_controller/planners/dwa_planner.hpp"
#include "kiwi_controller/planners/kinematic_robot.hpp"
#include "kiwi_controller/planners/navigation_session.hpp"
#include "kiwi_controller/planners/nd_navigator.hpp"
#include "kiwi_controller/planners/physics_episode_robot.hpp"
#include "kiwi_controller/planners/time_optimal_path.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"
#include "kiwi_controller/world/world_source.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

using namespace kiwi_controller;
using namespace kiwi_controller::planners;

namespace {

struct Options {
  std::string robot = packageDataPath("config/ethon.yaml").string();
  std::string world = packageDataPath("config/demo_world.yaml").string();
  std::string sim = packageDataPath("config/sim.yaml").string();
  int sequences = 20;
  int goals = 3;
  unsigned seed = 1;
  std::string planner = "all";
  std::string plant = "kinematic";
  std::string limits = "all";    // or one mode: phase, worst, average
  double nd_margin = -1.0;       // < 0: NdParams' default
  bool nd_direction_ramps = NdParams().direction_ramps;
  double laser_fov_deg = -1.0;   // < 0: the world's laser
  double robot_radius_m = -1.0;  // < 0: the world's (a map: 0.35 m)
  double goal_timeout_s = 60.0;
  bool global_path = true;
  bool memory = true;
  bool yardstick = true;
  bool yardstick_fit = false;          // fit the raw poses instead of the period schedule
  double yardstick_smoothing_m = 0.0;  // its width (0: chosen from the samples)
  bool mrpt_time_log = false;
  std::string json;
};

const char* const kUsage =
    "usage: kiwi_planner_bench [--robot F] [--world F] [--sequences N] [--goals N] [--seed S]\n"
    "                          [--planner dwa|nd|all] [--limits phase|worst|average|all] [--plant kinematic|physics] [--laser-fov-deg D]\n"
    "                          [--robot-radius R] [--goal-timeout S] [--json FILE] [--no-global-path]\n"
    "                          [--no-memory] [--no-yardstick] [--yardstick-smoothing M] [--nd-margin M] [--nd-direction-ramps] [--sim F] [--mrpt-time-log]\n"
    "  DWA and ND (MRPT) x three kinds of limits (phase spaces, constant worst, constant average)\n"
    "  over goal sequences drawn between points the global planner connects; each goal reached\n"
    "  along the global path with obstacle memory, as the planner nodes do. Prints a markdown table\n"
    "  per planner; --json writes {\"planners\": {\"dwa\": {\"phase\": M, ...}, ...}}.\n"
    "  --world: a world YAML or a map_server YAML (default config/demo_world.yaml).\n"
    "  --limits M: only that kind of limits (a spot check; \"vs worst\" needs all).\n"
    "  --laser-fov-deg D: a laser of 0.5 deg beams over D deg centred forward (else the world's,\n"
    "    thinned to 180 beams; a map's: 0.5 deg over 360, 8 m, at the centre).\n"
    "  --robot-radius R: the footprint (else the world's robot_radius, a map's 0.35 m).\n"
    "  --plant physics: the simulator's physics (firmware amplifiers, motors, slip, load transfer,\n"
    "    the node's controller with its limiter and force budget; --sim F its parameters).\n"
    "  --nd-direction-ramps: ND's PTG paths each ramp in their own time (nd/direction_ramps).\n"
    "  --no-yardstick: skip the time-optimal traversal of each leg (actual / optimal). It is that\n"
    "    of the continuous schedule the leg's control periods stand for, from the twist the leg\n"
    "    starts with to at most the one it ends with: on the kinematic robot a lower bound of the\n"
    "    leg's time to ~0.3 % (more in phase mode on legs that turn fast; time_optimal_path.hpp);\n"
    "    --yardstick-smoothing M: instead, a local cubic fit of width M [m] (0: chosen from the\n"
    "    samples) to the raw poses, from rest to rest (each period's kink slows it down).\n"
    "  Defaults: config/ethon.yaml, 20 sequences of 3 goals, seed 1, all planners, kinematic,\n"
    "  60 s per goal. More in docs/planners.md \"Benchmark\".\n";

bool parseArgs(int argc, char** argv, Options& o, std::string& error) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&](std::string& out) {
      if (i + 1 >= argc) return false;
      out = argv[++i];
      return true;
    };
    auto number = [&](double& out) {
      std::string v;
      if (!next(v)) return false;
      char* end = nullptr;
      out = std::strtod(v.c_str(), &end);
      return end != v.c_str() && *end == '\0' && std::isfinite(out);
    };
    std::string v;
    double x = 0.0;
    if (a == "--robot" && next(v)) o.robot = v;
    else if (a == "--world" && next(v)) o.world = v;
    else if (a == "--sim" && next(v)) o.sim = v;
    else if (a == "--sequences" && number(x)) o.sequences = static_cast<int>(x);
    else if (a == "--goals" && number(x)) o.goals = static_cast<int>(x);
    else if (a == "--seed" && number(x)) o.seed = static_cast<unsigned>(x);
    else if (a == "--planner" && next(v)) o.planner = v;
    else if (a == "--plant" && next(v)) o.plant = v;
    else if (a == "--limits" && next(v)) o.limits = v;
    else if (a == "--nd-margin" && number(x)) o.nd_margin = x;
    else if (a == "--nd-direction-ramps") o.nd_direction_ramps = true;
    else if (a == "--laser-fov-deg" && number(x)) o.laser_fov_deg = x;
    else if (a == "--robot-radius" && number(x)) o.robot_radius_m = x;
    else if (a == "--goal-timeout" && number(x)) o.goal_timeout_s = x;
    else if (a == "--json" && next(v)) o.json = v;
    else if (a == "--no-global-path") o.global_path = false;
    else if (a == "--no-memory") o.memory = false;
    else if (a == "--no-yardstick") o.yardstick = false;
    else if (a == "--yardstick-smoothing" && number(x)) {
      o.yardstick_fit = true;
      o.yardstick_smoothing_m = x;
    }
    else if (a == "--mrpt-time-log") o.mrpt_time_log = true;
    else {
      error = "unknown option or bad value: " + a;
      return false;
    }
  }
  if (o.sequences <= 0 || o.goals <= 0) error = "--sequences and --goals must be > 0";
  else if (o.planner != "all" && o.planner != "dwa" && o.planner != "nd") error = "--planner: dwa, nd or all";
  else if (o.plant != "kinematic" && o.plant != "physics") error = "--plant: kinematic or physics";
  else if (o.limits != "all" && o.limits != "phase" && o.limits != "worst" && o.limits != "average")
    error = "--limits: phase, worst, average or all";
  else if (o.laser_fov_deg >= 0.0 && !(o.laser_fov_deg > 0.0 && o.laser_fov_deg <= 360.0))
    error = "--laser-fov-deg: must be in (0, 360]";
  else if (o.robot_radius_m >= 0.0 && !(o.robot_radius_m > 0.0)) error = "--robot-radius: must be > 0";
  else if (!(o.goal_timeout_s > 0.0)) error = "--goal-timeout: must be > 0";
  return error.empty();
}

struct Sequence {
  Pose2 start;
  std::vector<Pose2> goals;
};

/// Sequences of free points (clearance ≥ footprint + 0.3 m) at least 1.5 m apart, each
/// leg connected by the global planner (when there is one).
std::vector<Sequence> makeSequences(const world::World& w, const world::OccupancyGrid& map, GlobalPlanner* planner,
                                    double radius, int count, int goals, unsigned seed) {
  std::mt19937 rng(seed);
  // The map's extent (its four corners in map).
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const Eigen::Vector2d& g : {Eigen::Vector2d(0, 0), Eigen::Vector2d(map.width, 0),
                                   Eigen::Vector2d(0, map.height), Eigen::Vector2d(map.width, map.height)}) {
    const Eigen::Vector2d p = map.toMap(g);
    x0 = std::min(x0, p.x()); y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x()); y1 = std::max(y1, p.y());
  }
  std::uniform_real_distribution<double> ux(x0, x1), uy(y0, y1);
  GlobalPath path;
  auto freePoint = [&](const Eigen::Vector2d* from) {
    for (int attempt = 0; attempt < 100000; ++attempt) {
      const Eigen::Vector2d p(ux(rng), uy(rng));
      if (w.clearance(p) < radius + 0.3) continue;
      if (from && (p - *from).norm() < 1.5) continue;
      if (from && planner && !planner->plan(*from, p, path)) continue;
      return p;
    }
    std::fprintf(stderr, "kiwi_planner_bench: no free, connected point found in the world\n");
    std::exit(1);
  };
  std::vector<Sequence> out;
  for (int s = 0; s < count; ++s) {
    Sequence seq;
    const Eigen::Vector2d start = freePoint(nullptr);
    seq.start = Pose2(start.x(), start.y(), 0.0);
    Eigen::Vector2d last = start;
    for (int g = 0; g < goals; ++g) {
      last = freePoint(&last);
      seq.goals.emplace_back(last.x(), last.y(), 0.0);
    }
    out.push_back(seq);
  }
  return out;
}

struct Totals {
  int sequences = 0, sequences_done = 0;
  int goals = 0, goals_with_path = 0, goals_reached = 0;
  int collisions = 0, replans = 0;
  double time_s = 0.0;            // over the sequences every mode of this planner completed
  double slip_time_s = 0.0, unsafe_time_s = 0.0, outside_velocity_s = 0.0;
  double peak_rim_speed = 0.0, min_clearance_m = 1e9;
  double leg_time_s = 0.0, leg_optimal_s = 0.0;  // reached legs with a feasible optimum
  double worst_leg_ratio = 0.0;
  int legs_compared = 0;
};

JsonObject toJson(const Totals& t, double time_vs_worst) {
  JsonObject o;
  o.number("sequences", t.sequences)
      .number("sequences_done", t.sequences_done)
      .number("goals", t.goals)
      .number("goals_with_path", t.goals_with_path)
      .number("goals_reached", t.goals_reached)
      .number("collisions", t.collisions)
      .number("slip_time_s", t.slip_time_s)
      .number("time_s", t.time_s)
      .number("time_vs_worst", time_vs_worst)
      .number("time_vs_optimal", t.leg_optimal_s > 0.0 ? t.leg_time_s / t.leg_optimal_s : NAN)
      .number("worst_leg_vs_optimal", t.legs_compared ? t.worst_leg_ratio : NAN)
      .number("legs_compared", t.legs_compared)
      .number("min_clearance_m", t.min_clearance_m)
      .number("replans", t.replans)
      .number("unsafe_time_s", t.unsafe_time_s)
      .number("outside_velocity_time_s", t.outside_velocity_s)
      .number("peak_rim_speed_mps", t.peak_rim_speed);
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;
  Options opt;
  std::string error;
  if (!parseArgs(argc, argv, opt, error)) {
    std::fprintf(stderr, "kiwi_planner_bench: %s (--help for the usage)\n", error.c_str());
    return 2;
  }

  FlatConfig flat;
  error = loadYamlFlatConfig(opt.robot, flat);
  if (!error.empty()) { std::fprintf(stderr, "%s\n", error.c_str()); return 1; }
  const RobotConfigResult rc = parseRobotConfig(flat);
  if (!rc.ok()) { std::fprintf(stderr, "%s: %s\n", opt.robot.c_str(), rc.error.c_str()); return 1; }
  const RobotModelResult mr = buildRobotModel(rc.params);
  if (!mr.ok()) { std::fprintf(stderr, "%s\n", mr.error.c_str()); return 1; }
  const RobotModel& model = mr.model;

  sim::SimParams sim_params;
  if (opt.plant == "physics") {
    FlatConfig sim_flat;
    error = loadYamlFlatConfig(opt.sim, sim_flat);
    if (!error.empty()) { std::fprintf(stderr, "%s\n", error.c_str()); return 1; }
    const sim::SimParamsResult sp = sim::parseSimParams(sim_flat);
    if (!sp.ok()) { std::fprintf(stderr, "%s: %s\n", opt.sim.c_str(), sp.error.c_str()); return 1; }
    sim_params = sp.params;
  }

  world::LoadedWorld loaded;
  error = world::loadWorldOrMap(opt.world, loaded);
  if (!error.empty()) { std::fprintf(stderr, "%s\n", error.c_str()); return 1; }
  const world::World& world = loaded.file.world;
  const double radius = opt.robot_radius_m > 0.0 ? opt.robot_radius_m : loaded.file.robot_radius_m;
  world::LaserParams laser_params = loaded.file.laser;
  if (opt.laser_fov_deg > 0.0) {
    error = world::setLaserFieldOfView(laser_params, opt.laser_fov_deg, world::kMapLaserIncrementDeg);
    if (!error.empty()) { std::fprintf(stderr, "--laser-fov-deg: %s\n", error.c_str()); return 1; }
  } else if (loaded.format == world::WorldFormat::kWorldYaml && laser_params.beam_count > 180) {
    // A world YAML's laser is thinned to 180 beams over its field of view (speed); noise stays on.
    error = world::setLaserFieldOfView(laser_params, world::laserFieldOfViewDeg(laser_params),
                                       world::laserFieldOfViewDeg(laser_params) / 180.0);
    if (!error.empty()) { std::fprintf(stderr, "laser: %s\n", error.c_str()); return 1; }
  }

  NavigationParams nav_params;
  // The global path's clearance (globalPathRadius); the inflation cost keeps it farther
  // where there is room.
  nav_params.global.robot_radius_m = globalPathRadius(radius, DwaParams().safety_margin_m);
  nav_params.global.inflation_radius_m = std::max(nav_params.global.inflation_radius_m, radius + 0.25);
  nav_params.use_memory = opt.memory;
  nav_params.obstacle_range_m = laser_params.range_max_m;
  error = validate(nav_params);
  if (!error.empty()) { std::fprintf(stderr, "navigation: %s\n", error.c_str()); return 1; }
  GlobalPlanner sequence_planner(nav_params.global);
  if (opt.global_path) {
    error = sequence_planner.setMap(loaded.map);
    if (!error.empty()) { std::fprintf(stderr, "%s: %s\n", opt.world.c_str(), error.c_str()); return 1; }
  }
  const std::vector<Sequence> sequences = makeSequences(world, loaded.map, opt.global_path ? &sequence_planner : nullptr,
                                                        radius, opt.sequences, opt.goals, opt.seed);

  std::vector<std::string> planners;
  if (opt.planner == "all" || opt.planner == "dwa") planners.push_back("dwa");
  if (opt.planner == "all" || opt.planner == "nd") planners.push_back("nd");
  const LimitMode modes[3] = {LimitMode::kPhaseSpace, LimitMode::kConstantWorst, LimitMode::kConstantAverage};
  bool run_mode[3];
  for (int m = 0; m < 3; ++m) run_mode[m] = opt.limits == "all" || opt.limits == limitModeName(modes[m]);

  EpisodeConfig ecfg;
  ecfg.robot_radius_m = radius;
  ecfg.true_friction = model.params.friction_coefficient;
  ecfg.safe_friction = model.params.usableFriction();
  ecfg.goal_timeout_s = opt.goal_timeout_s;
  master::DriveControllerConfig drive;
  drive.control_rate_hz = 100.0;  // the node's default

  std::printf("kiwi_planner_bench: %d sequences x %d goals, seed %u, robot %s, world %s, plant %s, laser %.0f deg "
              "(%d beams), footprint %.2f m, global path %s, obstacle memory %s\n",
              opt.sequences, opt.goals, opt.seed, opt.robot.c_str(), opt.world.c_str(), opt.plant.c_str(),
              world::laserFieldOfViewDeg(laser_params), laser_params.beam_count, radius, opt.global_path ? "on" : "off",
              opt.memory ? "on" : "off");
  JsonObject json_planners;
  for (const std::string& planner : planners) {
    std::map<int, std::vector<EpisodeResult>> results;
    std::map<int, std::vector<double>> optimal_leg_s;  // per mode, flattened reached legs (NaN: infeasible)
    for (int m = 0; m < 3; ++m) {
      if (!run_mode[m]) continue;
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
        std::unique_ptr<NavigationSession> nav;
        if (opt.global_path || opt.memory) {
          nav = std::make_unique<NavigationSession>(nav_params);
          if (opt.global_path) nav->setMap(loaded.map);
        }
        EpisodeConfig cfg = ecfg;
        cfg.navigation = nav.get();
        std::unique_ptr<EpisodeRobot> robot;
        if (opt.plant == "physics") robot = std::make_unique<PhysicsEpisodeRobot>(model, sim_params, drive);
        else robot = std::make_unique<KinematicEpisodeRobot>(model, ecfg.true_friction);
        if (planner == "dwa") {
          DwaParams dp;
          dp.robot_radius_m = radius;
          DwaPlanner dwa(dp);
          results[m].push_back(runEpisode(model, provider, world, laser, cfg, *robot, sequences[s].start,
                                          sequences[s].goals, dwaPlannerStep(dwa), dp.goal_tolerance_m));
        } else {
          NdParams np;
          np.robot_radius_m = radius;
          if (opt.nd_margin >= 0.0) np.safety_margin_m = opt.nd_margin;
          np.direction_ramps = opt.nd_direction_ramps;
          np.mrpt_time_log = opt.mrpt_time_log;
          NdPlannerStep nd(model, np);
          results[m].push_back(runEpisode(model, provider, world, laser, cfg, *robot, sequences[s].start,
                                          sequences[s].goals, nd.step(), np.goal_tolerance_m));
        }
        if (opt.yardstick) {
          // An episode starts at rest; each leg with the twist the previous one ended with.
          Twist before = Twist::Zero();
          for (const std::vector<Pose2>& leg : results[m].back().goal_paths) {
            TimeOptimalParams tp;
            tp.smoothing_m = opt.yardstick_smoothing_m;
            const TimeOptimalResult topt =
                opt.yardstick_fit ? timeOptimalTraversal(leg, provider, tp)
                                  : timeOptimalTraversalOfPeriods(leg, before, cfg.control_period_s, provider, tp);
            optimal_leg_s[m].push_back(topt.feasible ? topt.time_s : NAN);
            if (leg.size() >= 2) before = periodTwist(leg[leg.size() - 2], leg.back(), cfg.control_period_s);
          }
        }
      }
    }
    // Times are compared over the sequences that every mode completed.
    std::vector<bool> all_done(sequences.size(), true);
    for (int m = 0; m < 3; ++m)
      for (std::size_t s = 0; s < sequences.size() && run_mode[m]; ++s)
        all_done[s] = all_done[s] && results[m][s].failure.empty() && results[m][s].goals_without_path == 0;
    int common = 0;
    for (bool b : all_done) common += b ? 1 : 0;
    Totals totals[3];
    for (int m = 0; m < 3; ++m) {
      Totals& t = totals[m];
      std::size_t leg_index = 0;
      for (std::size_t s = 0; s < sequences.size() && run_mode[m]; ++s) {
        const EpisodeResult& r = results[m][s];
        ++t.sequences;
        t.sequences_done += r.failure.empty() && r.goals_without_path == 0 ? 1 : 0;
        t.goals += r.goals_total;
        t.goals_with_path += r.goals_total - r.goals_without_path;
        t.goals_reached += r.goals_reached;
        if (all_done[s]) t.time_s += r.time_s;
        t.slip_time_s += r.slip_time_s;
        t.unsafe_time_s += r.unsafe_time_s;
        t.outside_velocity_s += r.outside_velocity_time_s;
        t.collisions += r.collisions;
        t.replans += r.replans;
        t.peak_rim_speed = std::max(t.peak_rim_speed, r.peak_rim_speed_mps);
        t.min_clearance_m = std::min(t.min_clearance_m, r.min_clearance_m);
        if (!opt.yardstick) continue;
        for (std::size_t g = 0; g < r.goal_paths.size(); ++g, ++leg_index) {
          const double optimal = optimal_leg_s[m][leg_index];
          if (!(optimal > 0.0)) continue;
          t.leg_time_s += r.goal_times_s[g];
          t.leg_optimal_s += optimal;
          t.worst_leg_ratio = std::max(t.worst_leg_ratio, r.goal_times_s[g] / optimal);
          ++t.legs_compared;
        }
      }
    }
    std::printf("\nplanner %s (times over the %d sequences every mode run completed)\n", planner.c_str(), common);
    std::printf("| limits  | sequences done | goals reached / with path | time to goals [s] | vs worst | vs optimal | slip time [s] | outside safe-mu [s] | outside phi_v [s] | collisions | min clearance [m] | peak rim speed [m/s] |\n");
    std::printf("|---------|----------------|---------------------------|-------------------|----------|------------|---------------|---------------------|-------------------|------------|-------------------|----------------------|\n");
    JsonObject json_modes;
    for (int m = 0; m < 3; ++m) {
      if (!run_mode[m]) continue;
      const Totals& t = totals[m];
      const double ratio = totals[1].time_s > 0.0 ? t.time_s / totals[1].time_s : NAN;
      const double vs_optimal = t.leg_optimal_s > 0.0 ? t.leg_time_s / t.leg_optimal_s : NAN;
      std::printf("| %-7s | %7d / %-4d | %11d / %-11d | %17.1f | %7.1f%% | %10.3f | %13.2f | %19.2f | %17.2f | %10d | %17.3f | %20.3f |\n",
                  limitModeName(modes[m]), t.sequences_done, t.sequences, t.goals_reached, t.goals_with_path, t.time_s,
                  100.0 * ratio, vs_optimal, t.slip_time_s, t.unsafe_time_s, t.outside_velocity_s, t.collisions,
                  t.min_clearance_m, t.peak_rim_speed);
      json_modes.object(limitModeName(modes[m]), toJson(t, ratio));
    }
    json_planners.object(planner, json_modes);
    for (int m = 0; m < 3; ++m)
      for (std::size_t s = 0; s < sequences.size() && run_mode[m]; ++s) {
        const EpisodeResult& r = results[m][s];
        if (!r.failure.empty())
          std::printf("  %s/%s sequence %zu: %s\n", planner.c_str(), limitModeName(modes[m]), s, r.failure.c_str());
        if (r.goals_without_path > 0)
          std::printf("  %s/%s sequence %zu: %d goal(s) without a path from where the robot was\n", planner.c_str(),
                      limitModeName(modes[m]), s, r.goals_without_path);
        if (r.collisions > 0)
          std::printf("  %s/%s sequence %zu: %d collision(s), first at (%.2f, %.2f) m with twist (%.2f, %.2f, %.2f)\n",
                      planner.c_str(), limitModeName(modes[m]), s, r.collisions, r.first_collision_pose.x(),
                      r.first_collision_pose.y(), r.first_collision_twist.x(), r.first_collision_twist.y(),
                      r.first_collision_twist.z());
      }
  }
  if (!opt.json.empty()) {
    JsonObject root;
    root.object("planners", json_planners);
    std::ofstream f(opt.json);
    f << root.str() << "\n";
    if (!f) {
      std::fprintf(stderr, "kiwi_planner_bench: cannot write %s\n", opt.json.c_str());
      return 1;
    }
  }
  return 0;
}
