// Google Benchmark of the hot path: the full limiter step (all reserves, three wheels)
// and the pieces it is made of. Run: bash scripts/bench.sh (docs/benchmarks.md).
#include "kiwi_controller/common/package_paths.hpp"
#include "kiwi_controller/core/limiter.hpp"
#include "kiwi_controller/core/mass_properties.hpp"
#include "kiwi_controller/core/robot_config.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"
#include "kiwi_controller/common/cli_help.hpp"
#include "support/serial_arm.hpp"

#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>

using namespace kiwi_controller;

namespace {

// The robot of config/ethon.yaml (the package's, as installed), loaded the way kiwi_design
// loads it.
RobotModel ethon() {
  FlatConfig flat;
  const std::string error = loadYamlFlatConfig(packageDataPath("config/ethon.yaml").string(), flat);
  const RobotConfigResult config = parseRobotConfig(flat);
  if (!error.empty() || !config.ok()) {
    std::fprintf(stderr, "core_bench: %s%s\n", error.c_str(), config.error.c_str());
    std::exit(2);
  }
  return buildRobotModel(config.params).model;
}

void runSteps(benchmark::State& state, const Twist& requested, const Twist& measured) {
  const RobotModel model = ethon();
  LimiterWorkspace workspace(model);
  LimiterInput in;
  in.requested_twist = requested;
  in.measured_twist = measured;
  in.dt_s = 0.001;
  LimiterOutput out;
  for (auto _ : state) {
    limiterStep(model, in, workspace, out);
    benchmark::DoNotOptimize(out.limited_twist.data());
    benchmark::ClobberMemory();
  }
}

void BM_LimiterStep_Scaled(benchmark::State& state) { runSteps(state, Twist(0.6, -0.3, 0.5), Twist(0.1, 0.1, 0.0)); }
void BM_LimiterStep_Feasible(benchmark::State& state) { runSteps(state, Twist(0.2005, 0, 0), Twist(0.2, 0, 0)); }
void BM_LimiterStep_Projected(benchmark::State& state) { runSteps(state, Twist(1.0, 0, 1.6), Twist(1.0, 0, 1.6)); }

void BM_AccelerationSpace(benchmark::State& state) {
  const RobotModel model = ethon();
  HalfSpaceSet set;
  for (auto _ : state) {
    buildAccelerationSpace(model, Twist(0.3, 0.1, 0.2), model.params.usableFriction(), AccelerationSets{}, set);
    benchmark::DoNotOptimize(set.offset.data());
  }
}

void BM_Reserve(benchmark::State& state) {
  const RobotModel model = ethon();
  HalfSpaceSet set;
  buildAccelerationSpace(model, Twist(0.3, 0.1, 0.2), model.params.usableFriction(), AccelerationSets{}, set);
  const Twist rate(2.0, -1.0, 3.0);
  for (auto _ : state) {
    RayResult r = castRay(set, rate);
    benchmark::DoNotOptimize(r);
  }
}

// The whole robot's mass properties for a base and a 10-link revolute arm (11 links), the
// joints moving between calls: target <= 20 us (docs/mass_properties.md).
void BM_MassProperties_Arm10(benchmark::State& state) {
  const KinematicTree tree = kiwi_test::serialArm(10);
  MassPropertiesWorkspace workspace(tree);
  std::vector<double> q(tree.joint_names.size(), 0.0);
  RigidBody whole;
  double t = 0.0;
  for (auto _ : state) {
    t += 1e-3;
    for (std::size_t j = 0; j < q.size(); ++j) q[j] = t * static_cast<double>(j + 1);
    computeMassProperties(tree, q, workspace, whole);
    benchmark::DoNotOptimize(whole.inertia_about_com_kgm2.data());
    benchmark::ClobberMemory();
  }
}

// The same with the joint_states message applied first (names looked up each time).
void BM_MassProperties_Arm10_JointStates(benchmark::State& state) {
  const KinematicTree tree = kiwi_test::serialArm(10);
  MassPropertiesWorkspace workspace(tree);
  const std::vector<std::string> names = tree.joint_names;
  std::vector<double> positions(names.size(), 0.0), q(names.size(), 0.0);
  RigidBody whole;
  double t = 0.0;
  for (auto _ : state) {
    t += 1e-3;
    for (std::size_t j = 0; j < positions.size(); ++j) positions[j] = t * static_cast<double>(j + 1);
    applyJointStates(tree, names, positions, q);
    computeMassProperties(tree, q, workspace, whole);
    benchmark::DoNotOptimize(whole.inertia_about_com_kgm2.data());
    benchmark::ClobberMemory();
  }
}

}  // namespace

BENCHMARK(BM_LimiterStep_Feasible);
BENCHMARK(BM_LimiterStep_Scaled);
BENCHMARK(BM_LimiterStep_Projected);
BENCHMARK(BM_AccelerationSpace);
BENCHMARK(BM_Reserve);
BENCHMARK(BM_MassProperties_Arm10);
BENCHMARK(BM_MassProperties_Arm10_JointStates);

// BENCHMARK_MAIN with the package's --help / -h: this usage, then Google Benchmark's flags.
int main(int argc, char** argv) {
  if (cli::printHelpIfAsked(argc, argv,
                            "usage: kiwi_core_bench [Google Benchmark flags, below]\n"
                            "  The limiter step and its pieces on config/ethon.yaml, and the mass properties of a\n"
                            "  base with a 10-link arm, ns per call\n"
                            "  (README \"Benchmarks\", docs/performance.md, scripts/bench.sh).\n")) {
    char help[] = "--help";
    char* help_argv[] = {argv[0], help};
    int help_argc = 2;
    benchmark::Initialize(&help_argc, help_argv);  // prints its flags and exits 0
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
