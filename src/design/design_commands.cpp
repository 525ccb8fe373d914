// kiwi_design plot / mesh / sweep. All geometry is computed here from the core (exact
// polytopes, ray casts); the Python script only draws the numbers it is handed.
#include "kiwi_controller/design/design_commands.hpp"

#include "kiwi_controller/core/design_metrics.hpp"
#include "kiwi_controller/core/limits.hpp"
#include "kiwi_controller/core/phase_space_mesh.hpp"
#include "kiwi_controller/core/polytope.hpp"
#include "kiwi_controller/common/json_writer.hpp"
#include "kiwi_controller/common/package_paths.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#ifndef KIWI_PYTHON_EXECUTABLE
#define KIWI_PYTHON_EXECUTABLE "/usr/bin/python3"
#endif

namespace kiwi_controller {

namespace {

constexpr int kExitFailure = 1;
constexpr DesignSpace kAllSpaces[] = {DesignSpace::kVelocity, DesignSpace::kSlip, DesignSpace::kTipOver,
                                      DesignSpace::kTorque, DesignSpace::kAllAcceleration};

double degrees(double radians) {
  double d = radians * 180.0 / M_PI;
  if (d < 0.0) d += 360.0;
  return d >= 360.0 ? d - 360.0 : d;
}

bool isAcceleration(DesignSpace space) { return space != DesignSpace::kVelocity; }

RobotModel withCog(const RobotModel& model, double cog_x_m, double cog_y_m, double cog_height_m) {
  RobotParams params = model.params;
  params.cog_m = Eigen::Vector3d(cog_x_m, cog_y_m, cog_height_m);
  RobotModelResult built = buildRobotModel(params);
  if (!built.ok()) throw cli::UsageError{built.error};
  return built.model;
}

std::string quoteForShell(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

std::filesystem::path makeOutputDirectory(cli::Arguments& args) {
  const std::filesystem::path dir = args.text("--out");
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error || !std::filesystem::is_directory(dir))
    throw cli::UsageError{"--out " + dir.string() + ": cannot create the directory" +
                          (error ? " (" + error.message() + ")" : "")};
  return dir;
}

void writeFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw cli::UsageError{path.string() + ": cannot write"};
}

// ---- Sections at ξ = 0 (Figs. 18, 20, 21, 44a) ----------------------------------------

struct SectionSummary {
  Polygon2 polygon;
  double min_mps2 = 0.0, min_direction_deg = 0.0;  ///< radius of the direction-independent circle
  double max_mps2 = 0.0, max_direction_deg = 0.0;
};

// The closest boundary point of the section is the radius of the largest origin-centred
// circle inside it: the direction-independent limit (the dashed circle of Fig. 44a).
SectionSummary summariseSection(const HalfSpaceSet& set) {
  SectionSummary s;
  s.polygon = sectionAtZeroAngular(set);
  const auto& v = s.polygon.vertices;
  if (v.size() < 3) return s;
  s.min_mps2 = kUnbounded;
  for (std::size_t k = 0; k < v.size(); ++k) {
    const Eigen::Vector2d a = v[k], b = v[(k + 1) % v.size()];
    const double t = std::clamp(-a.dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    const Eigen::Vector2d closest = a + t * (b - a);
    if (closest.norm() < s.min_mps2) {
      s.min_mps2 = closest.norm();
      s.min_direction_deg = degrees(std::atan2(closest.y(), closest.x()));
    }
    if (a.norm() > s.max_mps2) {
      s.max_mps2 = a.norm();
      s.max_direction_deg = degrees(std::atan2(a.y(), a.x()));
    }
  }
  return s;
}

JsonObject sectionJson(const SectionSummary& s) {
  std::vector<double> x, y;
  for (const auto& p : s.polygon.vertices) {
    x.push_back(p.x());
    y.push_back(p.y());
  }
  JsonObject o;
  o.numbers("x", x).numbers("y", y);
  o.number("min", s.min_mps2).number("min_dir_deg", s.min_direction_deg);
  o.number("max", s.max_mps2).number("max_dir_deg", s.max_direction_deg);
  return o;
}

// ---- Polar velocity limits at fixed ω (Fig. 12) ---------------------------------------

// Largest linear speed in each direction θ at angular velocity ω: the ray from (0, 0, ω)
// in φ_v, i.e. a ray from the origin in the set shifted by −ω along the angular axis.
JsonObject polarVelocityJson(const HalfSpaceSet& velocity, double omega_radps, double fraction) {
  HalfSpaceSet shifted = velocity;
  for (int j = 0; j < shifted.size; ++j) shifted.offset[j] -= shifted.normal[j].z() * omega_radps;
  std::vector<double> angles_deg;
  constexpr double kStepDeg = 0.5;
  for (int k = 0; k * kStepDeg < 360.0; ++k) angles_deg.push_back(k * kStepDeg);
  // The corners of the section polygon, so the hexagon's corners are drawn exactly.
  for (const auto& corner : sectionAtZeroAngular(shifted).vertices)
    angles_deg.push_back(degrees(std::atan2(corner.y(), corner.x())));
  std::sort(angles_deg.begin(), angles_deg.end());
  std::vector<double> speeds;
  for (double angle : angles_deg) {
    const double a = angle * M_PI / 180.0;
    const RayResult ray = castRay(shifted, Eigen::Vector3d(std::cos(a), std::sin(a), 0.0));
    speeds.push_back(ray.entered && std::isfinite(ray.scale) ? ray.scale : 0.0);
  }
  JsonObject o;
  o.number("omega", omega_radps).number("fraction", fraction).numbers("theta_deg", angles_deg).numbers("speed", speeds);
  return o;
}

// ---- Ψ_f(h) (Fig. 28, Thesis 3) -------------------------------------------------------

// Directions spread evenly over the unit sphere (Fibonacci lattice), for comparing the
// vector lengths of two spaces in the same directions (ε_max and R of Fig. 28).
std::vector<Eigen::Vector3d> sphereDirections(int count) {
  std::vector<Eigen::Vector3d> directions;
  const double golden_angle = M_PI * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < count; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / count;
    const double radius = std::sqrt(1.0 - z * z);
    directions.emplace_back(radius * std::cos(golden_angle * k), radius * std::sin(golden_angle * k), z);
  }
  return directions;
}

// Vector lengths of the slip space at rest in the normalised coordinates (x, y, s·ξ).
std::vector<double> slipVectorLengths(const RobotModel& model, double angular_scale,
                                      const std::vector<Eigen::Vector3d>& directions) {
  const HalfSpaceSet set = designSpaceSet(model, DesignSpace::kSlip);
  std::vector<double> lengths;
  for (const auto& d : directions)
    lengths.push_back(castRay(set, Eigen::Vector3d(d.x(), d.y(), d.z() / angular_scale)).scale);
  return lengths;
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ma += a[i] / n;
    mb += b[i] / n;
  }
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

// Ψ_f for h = 0, 0.1 r, …, 4.5 r (the thesis's grid, §4.9.3), each in the normalisation of
// the same robot's h = 0 slip space (as designReport does), with ε_max = the largest
// relative change of the vector length against h = 0 and R their correlation.
JsonObject psiVersusHeightJson(const RobotModel& model, double cog_x_m, double cog_y_m, const std::string& label) {
  const double r = model.base_radius_m;
  const RobotModel flat = withCog(model, cog_x_m, cog_y_m, 0.0);
  const double scale = accelerationAngularScale(flat);
  const std::vector<Eigen::Vector3d> directions = sphereDirections(2000);
  const std::vector<double> reference = slipVectorLengths(flat, scale, directions);
  std::vector<double> h_over_r, psi, eps_max, corr;
  constexpr int kLastStep = 45;  // 4.5 r in steps of 0.1 r
  for (int step = 0; step <= kLastStep; ++step) {
    const double h = 0.1 * step * r;
    const RobotModel m = withCog(model, cog_x_m, cog_y_m, h);
    h_over_r.push_back(0.1 * step);
    psi.push_back(slipSphericity(m, scale));
    const std::vector<double> lengths = slipVectorLengths(m, scale, directions);
    double worst = 0.0;
    for (std::size_t i = 0; i < lengths.size(); ++i)
      worst = std::max(worst, std::abs(lengths[i] - reference[i]) / reference[i]);
    eps_max.push_back(worst);
    corr.push_back(step == 0 ? 1.0 : correlation(lengths, reference));
  }
  JsonObject o;
  o.text("label", label).number("angular_scale", scale);
  o.numbers("h_over_r", h_over_r).numbers("psi", psi).numbers("eps_max", eps_max).numbers("correlation", corr);
  return o;
}

// ---- Meshes ---------------------------------------------------------------------------

double angularScaleOf(const RobotModel& model, DesignSpace space) {
  return isAcceleration(space) ? accelerationAngularScale(model) : velocityAngularScale(model);
}

struct SpaceMesh {
  Polytope polytope;
  TriangleMesh mesh;
};

SpaceMesh spaceMesh(const RobotModel& model, DesignSpace space, double angular_scale, int subdivisions) {
  SpaceMesh m;
  m.polytope = buildPolytope(designSpaceSet(model, space), Eigen::Vector3d(1.0, 1.0, angular_scale));
  m.mesh = buildPhaseSpaceMesh(m.polytope, subdivisions);
  return m;
}

JsonObject meshJson(const TriangleMesh& mesh) {
  std::vector<double> x, y, z;
  for (const auto& v : mesh.vertices) {
    x.push_back(v.x());
    y.push_back(v.y());
    z.push_back(v.z());
  }
  std::vector<int> triangles;
  for (const auto& t : mesh.triangles) triangles.insert(triangles.end(), t.begin(), t.end());
  JsonObject o;
  o.numbers("x", x).numbers("y", y).numbers("z", z).integers("triangles", triangles).numbers("distance", mesh.vertex_distance);
  return o;
}

void printProgress(int done, int total) {
  constexpr int kWidth = 40;
  const int filled = kWidth * done / total;
  std::fprintf(stderr, "\r[%s%s] %d/%d", std::string(filled, '#').c_str(), std::string(kWidth - filled, '.').c_str(),
               done, total);
  if (done == total) std::fputc('\n', stderr);
  std::fflush(stderr);
}

}  // namespace

std::vector<std::pair<std::string, double>> reportValues(const RobotModel& model, double v0) {
  const DesignReport r = designReport(model, v0);
  return {{"psi_velocity", r.psi_velocity},
          {"psi_acceleration_slip", r.psi_acceleration_slip},
          {"accel_min", r.accel.min_mps2},
          {"accel_min_dir_deg", r.accel.min_direction_deg},
          {"accel_max", r.accel.max_mps2},
          {"accel_max_dir_deg", r.accel.max_direction_deg},
          {"braking_distance", r.braking_distance_m},
          {"v0", v0},
          {"climb_angle_deg", r.climb_angle_deg},
          {"circular_path_marginal_distance", r.circular_path_marginal_distance_m},
          {"travel_time_ratio_1m", r.travel_time_ratio_1m > 0.0 ? r.travel_time_ratio_1m : NAN},
          {"velocity_angular_scale", r.velocity_angular_scale_m},
          {"acceleration_angular_scale", r.acceleration_angular_scale_m},
          {"velocity_space_volume", r.velocity_volume},
          {"velocity_space_area", r.velocity_area},
          {"slip_space_volume", r.slip_volume},
          {"slip_space_area", r.slip_area},
          {"usable_friction", model.params.usableFriction()}};
}

const char* designSpaceName(DesignSpace space) {
  switch (space) {
    case DesignSpace::kVelocity: return "velocity_space";
    case DesignSpace::kSlip: return "accel_slip";
    case DesignSpace::kTipOver: return "accel_tip_over";
    case DesignSpace::kTorque: return "accel_torque";
    case DesignSpace::kAllAcceleration: return "accel_all";
  }
  return "unknown";
}

HalfSpaceSet designSpaceSet(const RobotModel& model, DesignSpace space) {
  HalfSpaceSet set;
  if (space == DesignSpace::kVelocity) {
    buildVelocitySpace(model, set);
    return set;
  }
  AccelerationSets sets;
  sets.slip = space == DesignSpace::kSlip || space == DesignSpace::kAllAcceleration;
  sets.tip_over = space == DesignSpace::kTipOver || space == DesignSpace::kAllAcceleration;
  sets.torque = space == DesignSpace::kTorque || space == DesignSpace::kAllAcceleration;
  buildAccelerationSpace(model, Twist::Zero(), model.params.usableFriction(), sets, set);
  if (space != DesignSpace::kTipOver) return set;
  const Polytope slip = buildPolytope(designSpaceSet(model, DesignSpace::kSlip));
  return clipAngular(set, maxAbsAngular(slip));
}

namespace cli {

int runPlot(Arguments& args) {
  args.rejectUnknown({"--config", "--out", "--script", "--python"});
  const RobotModel model = loadModel(args);
  const std::filesystem::path dir = makeOutputDirectory(args);
  const double r = model.base_radius_m;
  const Eigen::Vector3d cog = model.params.cog_m;

  JsonObject robot;
  robot.text("config", args.text("--config"))
      .number("base_radius", r)
      .numbers("cog", {cog.x(), cog.y(), cog.z()})
      .number("mass", model.params.mass_kg)
      .number("inertia_z", model.params.inertia_z_kgm2)
      .number("usable_friction", model.params.usableFriction());

  JsonObject sections;
  for (DesignSpace space : {DesignSpace::kSlip, DesignSpace::kTipOver, DesignSpace::kTorque, DesignSpace::kAllAcceleration})
    sections.object(designSpaceName(space), sectionJson(summariseSection(designSpaceSet(model, space))));

  std::vector<JsonObject> slip_vs_h;
  for (double h_over_r : {0.0, 0.5, 1.0, 2.0, 3.0, cog.z() / r}) {
    JsonObject o = sectionJson(summariseSection(designSpaceSet(withCog(model, cog.x(), cog.y(), h_over_r * r), DesignSpace::kSlip)));
    o.number("h_over_r", h_over_r).boolean("is_config", h_over_r == cog.z() / r);
    slip_vs_h.push_back(o);
  }

  HalfSpaceSet velocity;
  buildVelocitySpace(model, velocity);
  const double omega_max = castRay(velocity, Eigen::Vector3d(0, 0, 1)).scale;
  const double omega_min = castRay(velocity, Eigen::Vector3d(0, 0, -1)).scale;
  std::vector<JsonObject> polar;
  for (double fraction : {0.0, 0.25, 0.5, 0.75, 1.0, -0.25, -0.5, -0.75})
    polar.push_back(polarVelocityJson(velocity, fraction >= 0 ? fraction * omega_max : fraction * omega_min, fraction));

  std::vector<JsonObject> psi_series{
      psiVersusHeightJson(model, cog.x(), cog.y(), "CoG offset as configured"),
      psiVersusHeightJson(model, 0.0, 0.0, "CoG on the centre (thesis)")};

  JsonObject meshes;
  constexpr int kShadingSubdivisions = 8;  // smooth distance shading across the large faces
  for (DesignSpace space : kAllSpaces)
    meshes.object(designSpaceName(space),
                  meshJson(spaceMesh(model, space, angularScaleOf(model, space), kShadingSubdivisions).mesh));

  JsonObject data;
  data.object("robot", robot)
      .number("velocity_angular_scale", velocityAngularScale(model))
      .number("acceleration_angular_scale", accelerationAngularScale(model))
      .number("omega_max", omega_max)
      .number("psi_cube", std::cbrt(M_PI / 6.0))
      .object("sections", sections)
      .objects("slip_sections_vs_h", slip_vs_h)
      .objects("velocity_polar", polar)
      .objects("psi_vs_h", psi_series)
      .object("meshes", meshes);
  const std::filesystem::path data_path = dir / "plot_data.json";
  writeFile(data_path, data.str() + "\n");

  // The script installed next to this executable (in the devel space, catkin's relay to the
  // source file), unless --script or $KIWI_DESIGN_PLOT_SCRIPT names another.
  const char* env_script = std::getenv("KIWI_DESIGN_PLOT_SCRIPT");
  const std::string script = args.has("--script") ? args.text("--script")
                             : env_script         ? std::string(env_script)
                                                  : (executableDir() / "kiwi_design_plot.py").string();
  const std::string python = args.has("--python") ? args.text("--python") : std::string(KIWI_PYTHON_EXECUTABLE);
  if (!std::filesystem::exists(script)) {
    const std::string source = args.has("--script") ? "--script " : env_script ? "$KIWI_DESIGN_PLOT_SCRIPT " : "plot script ";
    throw UsageError{source + script + ": no such file"};
  }
  const std::string command = quoteForShell(python) + " " + quoteForShell(script) + " " +
                              quoteForShell(data_path.string()) + " " + quoteForShell(dir.string());
  const int status = std::system(command.c_str());
  if (status != 0) {
    std::cerr << "kiwi_design: plotting failed (" << command << " exited with status " << status << ")\n";
    return kExitFailure;
  }
  return 0;
}

int runMesh(Arguments& args) {
  args.rejectUnknown({"--config", "--out", "--units", "--format"});
  const RobotModel model = loadModel(args);
  const std::string units = args.has("--units") ? args.text("--units") : "normalised";
  if (units != "normalised" && units != "si") throw UsageError{"--units: expected normalised or si, got '" + units + "'"};
  const std::string format = args.has("--format") ? args.text("--format") : "both";
  if (format != "stl" && format != "ply" && format != "both")
    throw UsageError{"--format: expected stl, ply or both, got '" + format + "'"};
  const std::filesystem::path dir = makeOutputDirectory(args);

  JsonObject out;
  out.text("units", units);
  for (DesignSpace space : kAllSpaces) {
    const double scale = units == "si" ? 1.0 : angularScaleOf(model, space);
    const SpaceMesh m = spaceMesh(model, space, scale, 1);
    const std::string name = designSpaceName(space);
    const std::string linear = isAcceleration(space) ? "m/s^2" : "m/s";
    const std::string angular = isAcceleration(space) ? "rad/s^2" : "rad/s";
    const std::string axes = isAcceleration(space) ? "(dvx/dt, dvy/dt, xi)" : "(vx, vy, omega)";
    const std::string coordinates =
        units == "si" ? "SI " + axes + " [" + linear + ", " + linear + ", " + angular + "]"
                      : "Psi-normalised " + axes + " with the angular axis times s = " + JsonObject::formatNumber(scale) +
                            " m [" + linear + ", " + linear + ", " + linear + "]";
    const std::string at_rest = space == DesignSpace::kTipOver
                                    ? "at rest; xi cut at the slip space's largest |xi|"
                                    : (isAcceleration(space) ? "at rest" : "constant");
    char volume_text[160];
    std::snprintf(volume_text, sizeof volume_text, "volume %.17g area %.17g", m.polytope.volume, m.polytope.surface_area);
    const std::vector<std::string> comments{"kiwi_controller " + name + " (" + at_rest + ")",
                                            "coordinates " + coordinates, "frame base_link; outward normals",
                                            volume_text};
    JsonObject o;
    o.number("volume", m.polytope.volume)
        .number("area", m.polytope.surface_area)
        .number("angular_scale", scale)
        .number("triangles", static_cast<double>(m.mesh.triangles.size()))
        .boolean("closed", meshIsClosed(m.mesh));
    if (format != "ply") {
      const std::filesystem::path file = dir / (name + ".stl");
      writeFile(file, meshToStl(m.mesh, name, comments[1] + "; " + comments[3]));
      o.text("stl", file.string());
    }
    if (format != "stl") {
      const std::filesystem::path file = dir / (name + ".ply");
      writeFile(file, meshToPly(m.mesh, comments));
      o.text("ply", file.string());
    }
    out.object(name, o);
  }
  std::cout << out.str() << "\n";
  return 0;
}

int runSweep(Arguments& args) {
  args.rejectUnknown({"--config", "--param", "--from", "--to", "--steps", "--v0"});
  const std::string path = args.text("--config");
  const FlatConfig base = loadFlatConfig(path);
  const std::string key = args.text("--param");
  const double from = args.numbers("--from", 1)[0];
  const double to = args.numbers("--to", 1)[0];
  const double steps_value = args.numbers("--steps", 1)[0];
  if (steps_value < 2 || steps_value != std::floor(steps_value) || steps_value > 1e6)
    throw UsageError{"--steps: must be an integer from 2 to 1000000 (got " + JsonObject::formatNumber(steps_value) + ")"};
  const int steps = static_cast<int>(steps_value);
  const double v0 = args.has("--v0") ? args.numbers("--v0", 1)[0] : 1.0;
  if (v0 < 0.0) throw UsageError{"--v0: must be >= 0"};

  // Every point is validated before anything is printed, so a bad range leaves stdout empty.
  std::vector<double> values;
  std::vector<RobotModel> models;
  for (int i = 0; i < steps; ++i) {
    const double value = i + 1 == steps ? to : from + (to - from) * i / (steps - 1);
    FlatConfig flat = base;
    const std::string error = setNumericKey(flat, key, value);
    if (!error.empty()) throw UsageError{error};
    try {
      models.push_back(modelFromFlatConfig(flat, path));
    } catch (const UsageError& e) {
      throw UsageError{"--param " + key + " = " + JsonObject::formatNumber(value) + ": " + e.message};
    }
    values.push_back(value);
  }

  const bool show_progress = isatty(STDERR_FILENO) != 0;
  std::ostringstream table;
  for (int i = 0; i < steps; ++i) {
    const auto row = reportValues(models[i], v0);
    if (i == 0) {
      table << key;
      for (const auto& kv : row) table << "," << kv.first;
      table << "\n";
    }
    // The swept value exactly (it round-trips), in as few digits as that takes.
    char buffer[32];
    for (int digits = 15; digits <= 17; ++digits) {
      std::snprintf(buffer, sizeof buffer, "%.*g", digits, values[i]);
      if (std::strtod(buffer, nullptr) == values[i]) break;
    }
    table << buffer;
    for (const auto& kv : row) table << "," << (std::isfinite(kv.second) ? JsonObject::formatNumber(kv.second) : "");
    table << "\n";
    if (show_progress) printProgress(i + 1, steps);
  }
  std::cout << table.str();
  return 0;
}

}  // namespace cli
}  // namespace kiwi_controller
