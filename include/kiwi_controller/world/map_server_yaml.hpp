// Maps in ROS map_server's format (a YAML file beside an image), read without ROS.
//
//   image: warehouse.pgm      # relative to the YAML's folder, or absolute
//   resolution: 0.05          # [m/pixel], > 0
//   origin: [x, y, yaw]       # [m, m, rad]: pose of the lower-left pixel's outer corner
//   negate: 0                 # 0/1 (or false/true): 1 = white is occupied
//   occupied_thresh: 0.65     # p > this → 100
//   free_thresh: 0.196        # p < this → 0; else −1 (unknown)
//   mode: trinary             # optional: trinary (default), scale, raw
//
// The pixels become cells as map_server (navigation, noetic) turns them: the mean of the
// channels c̄ (in scale and raw mode without the alpha channel), c̄ ← 255 − c̄ when negate,
// p = (255 − c̄)/255; p > occupied_thresh → 100, p < free_thresh → 0, else −1 (trinary),
// or (scale) 1 + 98·(p − free)/(occupied − free) truncated, −1 when the last channel is 0
// (map_server reads it as alpha even in an RGB image); raw: the byte c̄ itself (truncated,
// stored as int8 as map_server does). Image row 0 is the map's top; grid row 0 its bottom.
//
// Images: PGM/PPM (P2, P5, P3, P6; maxval ≤ 255, scaled to 0–255 as SDL_image does) and PNG
// (grey of 1–8 bits, grey+alpha read as RGBA, RGB, RGBA; 16-bit channels keep their high
// byte; a tRNS chunk is ignored — all as SDL_image, which map_server loads with). Refused:
// palette PNGs (map_server would take palette indices for grey levels), other types.
//
// Stricter than map_server: unknown keys, thresholds outside [0, 1], free ≥ occupied,
// a non-finite number are refused.
#pragma once

#include "kiwi_controller/world/occupancy_grid.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace kiwi_controller {
namespace world {

enum class MapMode { kTrinary, kScale, kRaw };

struct MapServerYaml {
  std::string image_path;       ///< resolved against the YAML's folder
  double resolution_m = 0.05;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< x [m], y [m], yaw [rad]
  bool negate = false;
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;
  MapMode mode = MapMode::kTrinary;
};

/// Pixels as SDL_image hands them to map_server: row 0 = the image's top row, `channels`
/// bytes per pixel interleaved (1 grey, 3 RGB, 4 RGBA).
struct MapImage {
  int width = 0;
  int height = 0;
  int channels = 1;
  bool has_alpha = false;  ///< the 4th channel is alpha (RGBA, or grey+alpha expanded)
  std::vector<std::uint8_t> pixels;
};

/// Loads the map: empty string on success, else one line naming the file and the field,
/// e.g. "maps/a.yaml: 'resolution' must be > 0". `out` is complete only on success.
std::string loadMapServerYaml(const std::string& yaml_path, OccupancyGrid& out);

/// The YAML alone (`source_name` for messages, `yaml_dir` resolves a relative image path).
std::string parseMapServerYaml(const std::string& text, const std::string& source_name,
                               const std::string& yaml_dir, MapServerYaml& out);

/// Reads a PGM/PPM or PNG file (told apart by its first bytes). Empty on success, else the
/// reason (without the file's name).
std::string readMapImage(const std::string& image_path, MapImage& out);

/// The cells of `image` under `params` (map_server's rule above), origin and resolution set.
void mapImageToGrid(const MapImage& image, const MapServerYaml& params, OccupancyGrid& out);

/// True when the file is a YAML map with a top-level `image` key — or any other key of
/// map_server's (resolution, origin, …; a world YAML has none of them), so that a map
/// missing its image is refused as a map. False otherwise, including unreadable files.
bool isMapServerYaml(const std::string& yaml_path);

/// Writes `grid` as a map_server map: `yaml_path` and beside it an 8-bit PGM of the same name
/// (trinary as map_server's map_saver: occupied (≥ 65) black 0, free (≤ 19.6) white 254,
/// else 205 unknown; occupied_thresh 0.65, free_thresh 0.196). Loading it back gives the
/// same cells as trinary values. Empty on success, else one line naming the file.
std::string writeMapServerYaml(const OccupancyGrid& grid, const std::string& yaml_path);

}  // namespace world
}  // namespace kiwi_controller
