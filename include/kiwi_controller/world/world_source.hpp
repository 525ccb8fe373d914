// A world the simulator and the benchmark can run in, from either kind of file: a world YAML
// (shapes, world_yaml.hpp) or a map_server map (map_server_yaml.hpp). ROS-free.
#pragma once

#include "kiwi_controller/world/map_server_yaml.hpp"
#include "kiwi_controller/world/occupancy_grid.hpp"
#include "kiwi_controller/world/world_yaml.hpp"

#include <string>

namespace kiwi_controller {
namespace world {

/// A map carries no robot: its footprint radius [m] unless the user gives one.
constexpr double kMapRobotRadiusM = 0.35;
/// Cell size [m] of the map rasterised from a world YAML's shapes.
constexpr double kWorldRasterResolutionM = 0.05;
/// Beam spacing [deg] of a map's default laser.
constexpr double kMapLaserIncrementDeg = 0.5;

/// The laser a map_server map gets (a map carries none): beams 0.5° apart over 360°,
/// 0.05–8 m, noise and seed as LaserParams' defaults, mounted at base_link's centre.
LaserParams defaultMapLaser();

/// Field of view `fov_deg` (0, 360] centred on the laser's x axis, beams `increment_deg`
/// apart: 360° gets 360/increment beams from −180° (the last one increment short of +180°,
/// as world YAMLs do), a sector round(fov/increment) + 1 beams from −fov/2 to +fov/2. Range,
/// noise, seed and mount are kept. Empty on success, else one line naming the argument
/// ("fov_deg: must be in (0, 360] (got 400)", "increment_deg: ..."); `laser` is then unchanged.
std::string setLaserFieldOfView(LaserParams& laser, double fov_deg, double increment_deg);

/// The field of view [deg] the laser covers (a full circle: 360).
double laserFieldOfViewDeg(const LaserParams& laser);

enum class WorldFormat { kWorldYaml, kMapServer };

struct LoadedWorld {
  WorldFormat format = WorldFormat::kWorldYaml;
  /// The world to simulate (the shapes, or the map as its grid layer: World::setGrid), its
  /// laser (a map: defaultMapLaser()) and footprint (a map: kMapRobotRadiusM).
  WorldFile file;
  /// The map to publish and plan on: the map_server map itself, or the world's shapes
  /// rasterised (rasterize, margin 0) at `raster_resolution_m`.
  OccupancyGrid map;
};

/// Loads `path`: a map_server YAML when it has a top-level `image` key (or another of
/// map_server's keys: isMapServerYaml), else a world YAML.
/// Empty on success, else one line naming the file and the field.
std::string loadWorldOrMap(const std::string& path, LoadedWorld& out,
                           double raster_resolution_m = kWorldRasterResolutionM);

}  // namespace world
}  // namespace kiwi_controller
