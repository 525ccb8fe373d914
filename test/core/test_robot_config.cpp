#include "kiwi_controller/core/robot_config.hpp"
#include "kiwi_controller/robot_yaml/yaml_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

using namespace kiwi_controller;

namespace {

const char* const kEthonYaml = R"(
robot:
  layout: kiwi
  base_radius: 0.30
  first_wheel_angle_deg: 90
  wheel_radius: 0.05
  max_wheel_speed: 1.0
  mass: 37.0
  inertia_z: 20.0
  cog: [-0.02, 0.02, 0.35]
  friction_coefficient: 0.26
  friction_safety: 0.58
  gravity: 9.81
  motor: {voltage: 24.0, speed_constant: 0.2, armature_resistance: 1.5, gear_ratio: 1.0, current_limit: 6.0, rated_torque: 1.2}
)";

RobotConfigResult parseText(const std::string& text) {
  FlatConfig flat;
  const std::string error = parseYamlFlatConfig(text, "test.yaml", flat);
  if (!error.empty()) {
    RobotConfigResult r;
    r.error = error;
    return r;
  }
  return parseRobotConfig(flat);
}

// The Ethon YAML with one line replaced (or removed when `replacement` is empty).
std::string withLine(const std::string& key_prefix, const std::string& replacement) {
  std::string text = kEthonYaml;
  const std::size_t at = text.find("  " + key_prefix);
  EXPECT_NE(at, std::string::npos) << key_prefix;
  const std::size_t end = text.find('\n', at);
  text.replace(at, end - at, replacement);
  return text;
}

}  // namespace

TEST(RobotConfig, EthonParses) {
  const RobotConfigResult r = parseText(kEthonYaml);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.params.wheels.size(), 3u);
  EXPECT_NEAR(r.params.wheels[0].contact_m.x(), 0.0, 1e-15);
  EXPECT_NEAR(r.params.wheels[0].contact_m.y(), 0.30, 1e-15);
  EXPECT_NEAR(r.params.wheels[0].drive_direction.x(), 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(r.params.cog_m.z(), 0.35);
  EXPECT_DOUBLE_EQ(r.params.usableFriction(), 0.26 * 0.58);
  EXPECT_DOUBLE_EQ(r.params.motor.current_limit_A, 6.0);
}

TEST(RobotConfig, DefaultsAreNoted) {
  std::string text = withLine("friction_safety", "");
  text = text.substr(0, text.find("  gravity")) + text.substr(text.find("  motor"));
  const RobotConfigResult r = parseText(text);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_DOUBLE_EQ(r.params.friction_safety, 0.58);
  EXPECT_DOUBLE_EQ(r.params.gravity_mps2, 9.81);
  ASSERT_EQ(r.notes.size(), 2u);
  EXPECT_NE(r.notes[0].find("robot.friction_safety"), std::string::npos);
}

struct BadCase {
  const char* name;
  const char* line_key;     // which line to replace
  const char* replacement;  // the new line ("" removes it)
  const char* expected;     // the error must contain this
};

class RobotConfigBad : public ::testing::TestWithParam<BadCase> {};

TEST_P(RobotConfigBad, NamesTheField) {
  const BadCase& c = GetParam();
  const RobotConfigResult r = parseText(withLine(c.line_key, c.replacement));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find(c.expected), std::string::npos) << r.error;
  EXPECT_EQ(r.error.find('\n'), std::string::npos) << "one line";
}

INSTANTIATE_TEST_SUITE_P(
    Fields, RobotConfigBad,
    ::testing::Values(
        BadCase{"NegativeMass", "mass", "  mass: -1", "robot.mass: must be a finite number > 0 (got -1)"},
        BadCase{"ZeroMass", "mass", "  mass: 0", "robot.mass: must be"},
        BadCase{"MissingMass", "mass", "", "robot.mass: missing"},
        BadCase{"TextMass", "mass", "  mass: heavy", "robot.mass: expected a number, got 'heavy'"},
        BadCase{"NanMass", "mass", "  mass: .nan", "robot.mass"},
        BadCase{"ListMass", "mass", "  mass: [1, 2]", "robot.mass: expected a number, got a list"},
        BadCase{"ZeroInertia", "inertia_z", "  inertia_z: 0", "robot.inertia_z"},
        BadCase{"NegativeMu", "friction_coefficient", "  friction_coefficient: -0.2", "robot.friction_coefficient"},
        BadCase{"ZeroMu", "friction_coefficient", "  friction_coefficient: 0", "robot.friction_coefficient"},
        BadCase{"SafetyAboveOne", "friction_safety", "  friction_safety: 1.5", "robot.friction_safety: must be in (0, 1]"},
        BadCase{"CogOutside", "cog", "  cog: [0.0, -0.5, 0.35]", "robot.cog: (0, -0.5) lies outside the wheels' support polygon"},
        BadCase{"CogShort", "cog", "  cog: [0.0, 0.0]", "robot.cog: expected a list of 3 numbers"},
        BadCase{"NegativeHeight", "cog", "  cog: [0.0, 0.0, -0.1]", "robot.cog: height z must be >= 0"},
        BadCase{"ZeroBaseRadius", "base_radius", "  base_radius: 0", "robot.base_radius: must be a finite number > 0"},
        BadCase{"NegativeBaseRadius", "base_radius", "  base_radius: -0.3", "robot.base_radius: must be a finite number > 0"},
        BadCase{"ZeroWheelRadius", "wheel_radius", "  wheel_radius: 0", "robot.wheel_radius"},
        BadCase{"NegativeSpeed", "max_wheel_speed", "  max_wheel_speed: -1", "robot.max_wheel_speed"},
        BadCase{"UnknownKey", "gravity", "  gravityy: 9.81", "robot.gravityy: unknown key"},
        BadCase{"BadLayout", "layout", "  layout: square", "robot.layout: must be 'kiwi' or 'custom'"},
        BadCase{"BadMotor", "motor", "  motor: {voltage: 24.0, speed_constant: 0, armature_resistance: 1.5}",
                "robot.motor.speed_constant"},
        BadCase{"MissingMotor", "motor", "", "robot.motor.voltage: missing"},
        BadCase{"NegativeCurrentLimit", "motor",
                "  motor: {voltage: 24.0, speed_constant: 0.2, armature_resistance: 1.5, current_limit: -1}",
                "robot.motor.current_limit"},
        BadCase{"BadYaml", "mass", "  mass: [1, 2", "test.yaml:"}),
    [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });

TEST(RobotConfig, CustomLayoutSingularKinematics) {
  // All three wheels drive radially: no rotation is possible.
  const std::string yaml = std::string(R"(
robot:
  layout: custom
  wheels:
    - {x: 0.3, y: 0.0, drive_angle_deg: 0}
    - {x: -0.15, y: 0.26, drive_angle_deg: 120}
    - {x: -0.15, y: -0.26, drive_angle_deg: 240}
  wheel_radius: 0.05
  max_wheel_speed: 1.0
  mass: 37.0
  inertia_z: 20.0
  cog: [0, 0, 0.35]
  friction_coefficient: 0.26
  motor: {voltage: 24.0, speed_constant: 0.2, armature_resistance: 1.5}
)");
  const RobotConfigResult r = parseText(yaml);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("robot.wheels: singular kinematics"), std::string::npos) << r.error;
}

TEST(RobotConfig, SetNumericKeyForSweeps) {
  FlatConfig flat;
  ASSERT_EQ(parseYamlFlatConfig(kEthonYaml, "test.yaml", flat), "");
  EXPECT_EQ(setNumericKey(flat, "cog.z", 0.7), "");
  EXPECT_EQ(setNumericKey(flat, "motor.voltage", 36.0), "");
  const RobotConfigResult r = parseRobotConfig(flat);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_DOUBLE_EQ(r.params.cog_m.z(), 0.7);
  EXPECT_DOUBLE_EQ(r.params.motor.voltage_V, 36.0);
  EXPECT_NE(setNumericKey(flat, "layout", 1.0), "");
  EXPECT_NE(setNumericKey(flat, "nonexistent", 1.0), "");
}
