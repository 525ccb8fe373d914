#include "kiwi_controller/world/world_source.hpp"

#include <cmath>
#include <sstream>

namespace kiwi_controller {
namespace world {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
}  // namespace

LaserParams defaultMapLaser() {
  LaserParams laser;
  laser.range_min_m = 0.05;
  laser.range_max_m = 8.0;
  laser.mount_xy_m = Eigen::Vector2d::Zero();
  laser.mount_yaw_rad = 0.0;
  setLaserFieldOfView(laser, 360.0, kMapLaserIncrementDeg);
  return laser;
}

std::string setLaserFieldOfView(LaserParams& laser, double fov_deg, double increment_deg) {
  std::ostringstream error;
  if (!(fov_deg > 0.0 && fov_deg <= 360.0 + 1e-9)) {
    error << "fov_deg: must be in (0, 360] (got " << fov_deg << ")";
    return error.str();
  }
  const bool full = fov_deg >= 360.0 - 1e-9;
  // At least two beams: a sector's ends, or two beams around a full circle.
  if (!(increment_deg > 0.0 && increment_deg <= (full ? 180.0 : fov_deg))) {
    error << "increment_deg: must be in (0, " << (full ? 180.0 : fov_deg) << "] (got " << increment_deg << ")";
    return error.str();
  }
  const double fov = (full ? 360.0 : fov_deg) * kDegToRad;
  LaserParams out = laser;
  if (full) {
    out.beam_count = static_cast<int>(std::lround(360.0 / increment_deg));
    out.angle_min_rad = -kPi;
    out.angle_max_rad = kPi - fov / out.beam_count;
  } else {
    out.beam_count = static_cast<int>(std::lround(fov_deg / increment_deg)) + 1;
    out.angle_min_rad = -0.5 * fov;
    out.angle_max_rad = 0.5 * fov;
  }
  const std::string invalid = out.validate();
  if (!invalid.empty()) return invalid;
  laser = out;
  return {};
}

double laserFieldOfViewDeg(const LaserParams& laser) {
  const double span = laser.angle_max_rad - laser.angle_min_rad;
  // A full circle stops one increment short of closing it.
  const bool full = std::abs(span + laser.angleIncrement() - 2.0 * kPi) < 1e-6;
  return (full ? 2.0 * kPi : span) / kDegToRad;
}

std::string loadWorldOrMap(const std::string& path, LoadedWorld& out, double raster_resolution_m) {
  if (isMapServerYaml(path)) {
    LoadedWorld loaded;
    loaded.format = WorldFormat::kMapServer;
    const std::string error = loadMapServerYaml(path, loaded.map);
    if (!error.empty()) return error;
    loaded.file.world.setGrid(loaded.map);
    loaded.file.laser = defaultMapLaser();
    loaded.file.robot_radius_m = kMapRobotRadiusM;
    out = std::move(loaded);
    return {};
  }
  if (!(raster_resolution_m > 0.0)) return path + ": map resolution must be > 0";
  LoadedWorld loaded;
  loaded.format = WorldFormat::kWorldYaml;
  const std::string error = loadWorldFile(path, loaded.file);
  if (!error.empty()) return error;
  rasterize(loaded.file.world, raster_resolution_m, 0.0, loaded.map);
  out = std::move(loaded);
  return {};
}

}  // namespace world
}  // namespace kiwi_controller
