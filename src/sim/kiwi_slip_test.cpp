// kiwi_slip_test: the thesis's wheel-slip test (§5.5.1) in the simulator, compared with
// the core's acceleration space like thesis Tables I–II.
//
//   kiwi_slip_test [--config config/ethon.yaml] [--sim config/sim.yaml] [--step-deg 3]
//                  [--angular-accel 0.4] [--csv slip_test.csv] [--threads 2] [--markdown FILE]
//
// Prints the statistics as markdown and writes one CSV row per (plane, direction). With
// --markdown the same report, with the command that produced it and the headline figures
// for README.md (scripts/update_readme_figures.sh), goes to FILE (docs/slip_test.md).
#include "kiwi_controller/common/string_printf.hpp"
#include "kiwi_controller/common/package_paths.hpp"
#include "kiwi_controller/sim/slip_test.hpp"
#include "kiwi_controller/sim/tool_config.hpp"
#include "kiwi_controller/common/cli_help.hpp"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

using namespace kiwi_controller;

namespace {

const char* const kUsage =
    "usage: kiwi_slip_test [--config ROBOT.yaml] [--sim SIM.yaml] [--step-deg DEG] [--angular-accel RAD_S2]\n"
    "                      [--csv FILE] [--threads N] [--markdown FILE]\n"
    "  The thesis's wheel-slip test (§5.5.1) in the simulator, compared with the core's\n"
    "  acceleration space: statistics as markdown on stdout, one CSV row per (plane, direction).\n"
    "  Defaults: config/ethon.yaml, the simulator's defaults, 3°, 0.4 rad/s², slip_test.csv,\n"
    "  2 threads. More in docs/simulator.md \"Slip test\".\n";

int usage(const char* why) {
  std::fprintf(stderr, "kiwi_slip_test: %s\n%s", why, kUsage);
  return 2;
}

std::string formatStat(double v, int digits) {
  if (std::isnan(v)) return "n.a.";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}


}  // namespace

int main(int argc, char** argv) {
  if (cli::printHelpIfAsked(argc, argv, kUsage)) return 0;
  std::string config_path = packageDataPath("config/ethon.yaml").string(), sim_path, csv_path = "slip_test.csv",
              markdown_path;
  std::string command = "kiwi_slip_test";
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  double step_deg = 3.0, plane_xi = 0.4;
  int threads = 2;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i + 1 >= argc) return usage(("missing value after " + arg).c_str());
    const std::string value = argv[++i];
    char* end = nullptr;
    if (arg == "--config") config_path = value;
    else if (arg == "--sim") sim_path = value;
    else if (arg == "--csv") csv_path = value;
    else if (arg == "--markdown") markdown_path = value;
    else if (arg == "--step-deg") { step_deg = std::strtod(value.c_str(), &end); if (*end || !(step_deg > 0.0 && step_deg <= 180.0)) return usage("--step-deg: must be in (0, 180]"); }
    else if (arg == "--angular-accel") { plane_xi = std::strtod(value.c_str(), &end); if (*end || !std::isfinite(plane_xi)) return usage("--angular-accel: must be a number"); }
    else if (arg == "--threads") { threads = std::atoi(value.c_str()); if (threads < 1 || threads > 64) return usage("--threads: must be in 1..64"); }
    else return usage(("unknown option " + arg).c_str());
  }
  RobotModel model;
  sim::SimParams loaded;
  const std::string error = sim::loadRobotAndSim(config_path, sim_path, model, loaded);
  if (!error.empty()) { std::fprintf(stderr, "kiwi_slip_test: %s\n", error.c_str()); return 1; }
  const sim::SimParams sim = sim::slipTestSimParams(model, loaded);
  const sim::SlipProtocol protocol;

  const int directions = static_cast<int>(std::lround(360.0 / step_deg));
  const double planes[2] = {0.0, plane_xi};
  std::vector<sim::SlipRow> rows[2];
  for (auto& r : rows) r.resize(directions);
  std::atomic<int> next{0};
  auto worker = [&]() {
    for (int job; (job = next.fetch_add(1)) < 2 * directions;) {
      const int plane = job / directions, k = job % directions;
      const double deg = k * step_deg, rad = deg * M_PI / 180.0;
      sim::SlipRow& row = rows[plane][k];
      row.direction_deg = deg;
      row.measured_mps2 = sim::measureSlipThreshold(model, sim, rad, planes[plane], protocol);
      row.model_mps2 = sim::modelSlipThreshold(model, rad, planes[plane]);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();

  std::ofstream csv(csv_path);
  if (!csv) { std::fprintf(stderr, "kiwi_slip_test: %s: cannot write\n", csv_path.c_str()); return 1; }
  csv << "angular_accel_rad_s2,direction_deg,measured_threshold_mps2,model_threshold_mps2\n";
  for (int p = 0; p < 2; ++p)
    for (const auto& r : rows[p])
      csv << planes[p] << ',' << r.direction_deg << ',' << r.measured_mps2 << ',' << r.model_mps2 << '\n';

  // The table is printed; with --markdown it is also written with its command and the
  // figures README.md quotes (one `<!-- figure: what | value -->` line each).
  const double resolution_mps2 =
      (protocol.accel_max_mps2 - protocol.accel_min_mps2) / std::pow(2.0, protocol.bisection_steps);
  std::string table = stringPrintf(
      "Slip test (thesis §5.5.1) in the simulator: %s, %d directions (%.3g° apart), true mu = %.3g, bisection "
      "resolution %.2g m/s², slip = stop error > %.3g m\n\n",
      config_path.c_str(), directions, step_deg, model.params.friction_coefficient, resolution_mps2,
      protocol.error_threshold_m);
  table += "| angular accel. [rad/s²] | model | MAD [m/s²] | MAD [%] | linear correlation [-] |\n|---|---|---|---|---|\n";
  sim::SlipStatistics stats[2];
  for (int p = 0; p < 2; ++p) {
    const sim::SlipStatistics& st = stats[p] = sim::slipStatistics(rows[p]);
    table += stringPrintf("| %g | direction-independent (%.3f m/s²) | %s | %s | %s |\n", planes[p], st.constant_mps2,
                    formatStat(st.constant_mad_mps2, 4).c_str(), formatStat(st.constant_mad_percent, 2).c_str(),
                    formatStat(st.constant_correlation, 4).c_str());
    table += stringPrintf("| %g | core slip space (true mu, at rest) | %s | %s | %s |\n", planes[p],
                    formatStat(st.core_mad_mps2, 4).c_str(), formatStat(st.core_mad_percent, 2).c_str(),
                    formatStat(st.core_correlation, 4).c_str());
  }
  std::printf("%s\nCSV: %s\n", table.c_str(), csv_path.c_str());
  if (!markdown_path.empty()) {
    std::ofstream md(markdown_path);
    md << "# Slip test in the simulator\n\n"
       << "Generated by `" << command << "` (the protocol: docs/simulator.md, *Slip test*).\n\n"
       << table << "\n"
       << stringPrintf("<!-- figure: Slip threshold, core slip space vs the simulator's slip test, MAD at 0 / %g rad/s² "
                 "angular acceleration | %s %% / %s %% (direction-independent model: %s %% / %s %%) -->\n",
                 plane_xi, formatStat(stats[0].core_mad_percent, 2).c_str(),
                 formatStat(stats[1].core_mad_percent, 2).c_str(), formatStat(stats[0].constant_mad_percent, 2).c_str(),
                 formatStat(stats[1].constant_mad_percent, 2).c_str());
    if (!md) {
      std::fprintf(stderr, "kiwi_slip_test: %s: cannot write\n", markdown_path.c_str());
      return 1;
    }
  }
  return 0;
}
