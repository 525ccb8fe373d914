// kiwi_slip_route: the slip detector's and friction estimate's measurements on the lockstep
// stack (docs/estimation.md, "Measured"):
//   route     the patch route (μ 0.12 patch, configured μ from the robot YAML) with the
//             estimate on and off: slip time, detection delay, distance slipping, recovery,
//             odometry error with and without the IMU term
//   hour      random driving on a uniform dry floor for --duration s: false detections and
//             the time the limits were lowered without cause
//   wheel     one wheel's amplifier over-current while turning: pose error with / without IMU
//
//   kiwi_slip_route [--config ROBOT.yaml ...] [--sim SIM.yaml] [--csv FILE] [--markdown FILE]
//                   [--duration S] [--only route|hour|wheel]
// Each --config is measured in turn; the README's figures are the first robot's, the others'
// are labelled with their file's name.
#include "kiwi_controller/common/string_printf.hpp"
#include "kiwi_controller/common/cli_help.hpp"
#include "kiwi_controller/common/package_paths.hpp"
#include "kiwi_controller/sim/tool_config.hpp"
#include "kiwi_controller/sim/slip_route.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

using namespace kiwi_controller;

namespace {

const char* const kUsage =
    "usage: kiwi_slip_route [--config ROBOT.yaml ...] [--sim SIM.yaml] [--csv FILE] [--markdown FILE]\n"
    "                       [--duration S] [--only route|hour|wheel]\n"
    "  The slip detector's measurements on the lockstep stack (simulated time, seeded):\n"
    "  the patch route (mu 0.12) with the friction estimate on and off, an hour (--duration,\n"
    "  default 3600 s) of random driving on a dry floor, one wheel's amplifier faulted while\n"
    "  turning. Prints the figures; --csv writes the route's samples (estimate on) for\n"
    "  scripts/slip_plot.py; --markdown writes the report (docs/estimation_measured.md).\n"
    "  --config again: the same measurements on each robot in turn (the CSV is the first's).\n"
    "  Defaults: config/ethon.yaml, config/sim.yaml. More in docs/estimation.md.\n";

int usage(const std::string& why) {
  std::fprintf(stderr, "kiwi_slip_route: %s\n%s", why.c_str(), kUsage);
  return 2;
}


double wallNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string delays(const sim::SlipRunResult& r) {
  std::string s;
  for (double d : r.detection_delays_s) s += (s.empty() ? "" : ", ") + stringPrintf("%.3f", d);
  return s.empty() ? "none" : s;
}

}  // namespace

int main(int argc, char** argv) {
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;
  std::vector<std::string> config_paths;
  std::string sim_path = packageDataPath("config/sim.yaml").string(), csv_path, markdown_path, only;
  double duration_s = 3600.0;
  std::string command = "kiwi_slip_route";
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i + 1 >= argc) return usage("missing value after " + arg);
    const std::string value = argv[++i];
    char* end = nullptr;
    if (arg == "--config") config_paths.push_back(value);
    else if (arg == "--sim") sim_path = value;
    else if (arg == "--csv") csv_path = value;
    else if (arg == "--markdown") markdown_path = value;
    else if (arg == "--only") {
      only = value;
      if (only != "route" && only != "hour" && only != "wheel") return usage("--only: route, hour or wheel (got " + value + ")");
    } else if (arg == "--duration") {
      duration_s = std::strtod(value.c_str(), &end);
      if (*end || !(duration_s >= 10.0 && duration_s <= 86400.0)) return usage("--duration: must be within 10..86400 s");
    } else return usage("unknown option " + arg);
  }
  if (config_paths.empty()) config_paths.push_back(packageDataPath("config/ethon.yaml").string());
  std::string report;
  auto print = [&](const std::string& s) {
    std::fputs(s.c_str(), stdout);
    report += s;
  };
  for (std::size_t robot = 0; robot < config_paths.size(); ++robot) {
    const std::string& config_path = config_paths[robot];
    // Headings and figure labels name the robot when there are several; the first robot's
    // figures keep their plain labels (README's table).
    const std::string robot_name = std::filesystem::path(config_path).stem().string();
    const std::string heading = config_paths.size() > 1 ? ": " + robot_name : "";
    const std::string figure_label = robot == 0 ? "" : " (" + robot_name + ")";
    RobotModel model;
    sim::SimParams sim;
    const std::string error = sim::loadRobotAndSim(config_path, sim_path, model, sim);
    if (!error.empty()) { std::fprintf(stderr, "kiwi_slip_route: %s\n", error.c_str()); return 1; }
    sim.imu.enabled = true;  // the measurements are of the IMU-based detector
    const double mu = model.params.friction_coefficient;

    if (only.empty() || only == "route") {
      sim::SimParams patch = sim;
      patch.friction_regions = {sim::patchRegion(0.12)};
      sim::SlipRunResult runs[2];
      for (int on = 1; on >= 0; --on) {
        sim::SlipRunConfig c;
        c.route = sim::patchRoute(sim::patchRouteHoldS(mu, 0.12, c.friction_recovery_rate_per_s));
        c.friction_estimation = on == 1;
        runs[on] = sim::runSlipRoute(model, patch, c);
        if (!runs[on].error.empty()) { std::fprintf(stderr, "kiwi_slip_route: %s\n", runs[on].error.c_str()); return 1; }
      }
      print(stringPrintf("## Patch route%s\n\nThe route of `sim::patchRoute` (0.8 m/s along x, a turn to (0.5, 0.5) m/s at 0.6 rad/s on the "
                   "patch, on at 0.8 m/s, stop, held %.1f s: `sim::patchRouteHoldS`) across x 1.5..3.0 m with mu 0.12; "
                   "`%s`: configured mu %.2f, friction_safety %.2f (usable %.3f), recovery %.2f /s.\n\n",
                   heading.c_str(), sim::patchRouteHoldS(mu, 0.12, 0.02), config_path.c_str(), mu,
                   model.params.friction_safety, model.params.usableFriction(), 0.02));
      print("| friction estimate | slip time [s] | slip episodes | distance slipping [m] | detection delays [s] | "
            "min mu in use | mu in use at end | recovered to 95 % after exit [s] | odometry error, IMU term [m] / [rad] | "
            "encoder-only [m] / [rad] | tip-over |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
      for (int on = 1; on >= 0; --on) {
        const sim::SlipRunResult& r = runs[on];
        print(stringPrintf("| %s | %.3f | %d | %.3f | %s | %.3f | %.3f | %s | %.3f / %.4f | %.3f / %.4f | %s |\n",
                     on ? "on" : "off", r.slip_time_s, r.slip_episodes, r.slip_distance_m, delays(r).c_str(),
                     r.min_friction_in_use, r.friction_in_use_at_end,
                     r.recovered_at_s >= 0 ? stringPrintf("%.2f", r.recovered_at_s - r.last_patch_exit_s).c_str() : "not",
                     r.odom_error_m, r.odom_yaw_error_rad, r.encoder_error_m, r.encoder_yaw_error_rad,
                     r.tipped_over ? "yes" : "no"));
      }
      const double excess = sim::patchExcessAcceleration(model, 0.12);
      const sim::SlipRunConfig defaults;
      const double bound = sim::slipTimeBoundPerEntry(defaults.estimator, 1.0 / defaults.drive.control_rate_hz,
                                                      1.0 / sim.imu.rate_hz, excess);
      print(stringPrintf("\nPatch entries: %d. Bound on the slip time per entry (`sim::slipTimeBoundPerEntry`: persistence + "
                   "t_fill + one control period + one IMU period + slip_release_s, t_fill for the lightest wheel asked for "
                   "the dry floor's usable mu on mu 0.12, %.4f m/s^2): %.3f s.\n\n",
                   runs[1].patch_entries, excess, bound));
      if (!csv_path.empty() && robot == 0) {
        std::ofstream csv(csv_path);
        csv << sim::samplesCsv(runs[1].samples);
        if (!csv) { std::fprintf(stderr, "kiwi_slip_route: %s: cannot write\n", csv_path.c_str()); return 1; }
        std::printf("CSV (estimate on): %s\n\n", csv_path.c_str());
      }
      report += stringPrintf("<!-- figure: Slip on the mu 0.12 patch route, friction estimate on / off%s | %.3f s / %.3f s -->\n",
                       figure_label.c_str(), runs[1].slip_time_s, runs[0].slip_time_s);
      report += stringPrintf("<!-- figure: Slip detection delay on the patch route (worst)%s | %.3f s -->\n\n",
                       figure_label.c_str(), runs[1].max_detection_delay_s);
    }

    if (only.empty() || only == "hour") {
      sim::SlipRunConfig c;
      c.route = sim::randomTwists(1, duration_s, 1.0, 2.0);
      c.record = false;
      const double wall0 = wallNow();
      const sim::SlipRunResult r = sim::runSlipRoute(model, sim, c);
      const double wall = wallNow() - wall0;
      if (!r.error.empty()) { std::fprintf(stderr, "kiwi_slip_route: %s\n", r.error.c_str()); return 1; }
      print(stringPrintf("## False alarms%s\n\n%.0f s of random driving (`sim::randomTwists` seed 1: |v| <= 1 m/s, |omega| <= 2 rad/s, "
                   "held 0.5-3 s, every fifth a stop) on a uniform floor of mu %.2f, the IMU's noise and bias (seed %llu): "
                   "%.0f m driven, wall time %.1f s.\n\n",
                   heading.c_str(), r.duration_s, mu, static_cast<unsigned long long>(sim.imu.seed), r.distance_m, wall));
      print("| detections | false detections | true slip time [s] | limits lowered [s] | lowered without cause [s] | IMU samples used / refused |\n|---|---|---|---|---|---|\n");
      print(stringPrintf("| %d | %d | %.3f | %.2f | %.2f | %llu / %llu |\n\n", r.detections, r.false_detections, r.slip_time_s,
                   r.lowered_time_s, r.lowered_without_cause_s, static_cast<unsigned long long>(r.imu_samples_used),
                   static_cast<unsigned long long>(r.imu_samples_refused)));
      report += stringPrintf("<!-- figure: Slip detector false alarms in %.0f s of random driving on a dry floor%s | %d (limits lowered "
                       "without cause %.2f s) -->\n\n",
                       r.duration_s, figure_label.c_str(), r.false_detections, r.lowered_without_cause_s);
    }

    if (only.empty() || only == "wheel") {
      print("## One wheel unpowered while turning" + heading + "\n\nAt t = 2 s of (0.4, 0.2) m/s, 1.2 rad/s, wheel 1's amplifier: over-current "
            "(its bridge opens, its encoder keeps reporting), an encoder fault, a power loss of 1.2 s (`restart`: bridge open, "
            "no feedback at all: the motion that turns only that wheel is invisible to the other two encoders); after 0.5 s "
            "the command stops, 1 s later the robot drives the same twist 1.5 s more and stops. Pose error 4 s after that, "
            "against the ground truth.\n\n"
            "| fault | odometry error, IMU term [m] / [rad] | encoder-only [m] / [rad] | distance [m] |\n|---|---|---|---|\n");
      for (const char* fault : {"overcurrent wheel=1 duration=0.5", "encoder wheel=1 duration=1.5",
                                "restart wheel=1 off=1.2"}) {
        sim::SlipRunConfig c;
        c.route = {{Twist(0.4, 0.2, 1.2), 2.0 + 0.5}, {Twist::Zero(), 1.0}, {Twist(0.4, 0.2, 1.2), 1.5}, {Twist::Zero(), 4.0}};
        c.fault = fault;
        c.fault_at_s = 2.0;
        c.record = false;
        const sim::SlipRunResult r = sim::runSlipRoute(model, sim, c);
        if (!r.error.empty()) { std::fprintf(stderr, "kiwi_slip_route: %s\n", r.error.c_str()); return 1; }
        print(stringPrintf("| `%s` | %.3f / %.4f | %.3f / %.4f | %.2f |\n", fault, r.odom_error_m, r.odom_yaw_error_rad,
                     r.encoder_error_m, r.encoder_yaw_error_rad, r.distance_m));
      }
      print("\n");
    }

  }

  if (!markdown_path.empty()) {
    std::ofstream md(markdown_path);
    md << "# Slip detector and friction estimate: measured\n\nGenerated by `" << command
       << "` (the lockstep stack, simulated time, seeded; what each figure means and the tests that bound "
          "them: docs/estimation.md, *Measured on the stack*).\n\n"
       << report;
    if (!md) { std::fprintf(stderr, "kiwi_slip_route: %s: cannot write\n", markdown_path.c_str()); return 1; }
  }
  return 0;
}
