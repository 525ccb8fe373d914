#include "kiwi_controller/world/map_server_yaml.hpp"

#include <png.h>
#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace kiwi_controller {
namespace world {

namespace {

const char* const kKnownKeys[] = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"};

std::string quoted(const std::string& key) { return "'" + key + "'"; }

bool readFiniteNumber(const YAML::Node& node, double& out) {
  if (!node.IsScalar()) return false;
  try {
    out = node.as<double>();
  } catch (const YAML::Exception&) {
    return false;
  }
  return std::isfinite(out);
}

// ---- PGM / PPM (netpbm) ----

// The header's next integer, skipping whitespace and '#' comments; -1 at a malformed token.
long readPnmNumber(std::istream& in) {
  int c = in.get();
  for (;;) {
    while (c != EOF && std::isspace(c)) c = in.get();
    if (c != '#') break;
    while (c != EOF && c != '\n' && c != '\r') c = in.get();
  }
  if (c == EOF || !std::isdigit(c)) return -1;
  long v = 0;
  while (c != EOF && std::isdigit(c)) {
    v = v * 10 + (c - '0');
    if (v > 1000000000L) return -1;
    c = in.get();
  }
  // One whitespace byte ends the token (after maxval it is the last byte before binary data).
  if (c != EOF && !std::isspace(c)) return -1;
  return v;
}

std::string readPnm(std::istream& in, MapImage& out) {
  char magic[2] = {0, 0};
  in.read(magic, 2);
  const char kind = magic[1];
  const bool ascii = kind == '2' || kind == '3';
  const int channels = (kind == '3' || kind == '6') ? 3 : 1;
  const long width = readPnmNumber(in), height = readPnmNumber(in), maxval = readPnmNumber(in);
  if (width <= 0 || height <= 0) return "bad netpbm header (width, height)";
  if (width > 65536 || height > 65536 || width * height > (1L << 28)) return "image too large";
  if (maxval <= 0) return "bad netpbm header (maxval)";
  if (maxval > 255) return "16-bit netpbm image (maxval " + std::to_string(maxval) + "): 8-bit only";
  out.width = static_cast<int>(width);
  out.height = static_cast<int>(height);
  out.channels = channels;
  out.has_alpha = false;
  const std::size_t n = static_cast<std::size_t>(width) * height * channels;
  out.pixels.assign(n, 0);
  if (ascii) {
    for (std::size_t i = 0; i < n; ++i) {
      const long v = readPnmNumber(in);
      if (v < 0) return "netpbm data truncated or malformed";
      if (v > maxval) return "netpbm sample above maxval";
      out.pixels[i] = static_cast<std::uint8_t>(v);
    }
  } else {
    in.read(reinterpret_cast<char*>(out.pixels.data()), static_cast<std::streamsize>(n));
    if (static_cast<std::size_t>(in.gcount()) != n) return "netpbm data truncated";
    for (std::size_t i = 0; i < n; ++i)
      if (out.pixels[i] > maxval) return "netpbm sample above maxval";
  }
  if (maxval < 255)  // SDL_image scales to the full range with this integer rule
    for (auto& p : out.pixels) p = static_cast<std::uint8_t>(p * 255 / maxval);
  return {};
}

// ---- PNG (libpng) ----

struct PngErrorState {
  std::jmp_buf jump;
  char message[200];
};

void pngError(png_structp png, png_const_charp msg) {
  auto* state = static_cast<PngErrorState*>(png_get_error_ptr(png));
  std::snprintf(state->message, sizeof state->message, "%s", msg);
  std::longjmp(state->jump, 1);
}

void pngWarning(png_structp, png_const_charp) {}

// Decodes with the conversions SDL_image makes before map_server sees the pixels. Only
// trivially destructible locals live across setjmp (longjmp skips destructors).
std::string readPng(std::FILE* file, MapImage& out) {
  PngErrorState state;
  state.message[0] = '\0';
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state, pngError, pngWarning);
  if (!png) return "libpng: out of memory";
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return "libpng: out of memory";
  }
  std::vector<png_bytep>* rows = new std::vector<png_bytep>();
  const char* refusal = nullptr;
  if (setjmp(state.jump)) {
    png_destroy_read_struct(&png, &info, nullptr);
    delete rows;
    return std::string("PNG: ") + state.message;
  }
  png_init_io(png, file);
  png_read_info(png, info);
  const png_uint_32 width = png_get_image_width(png, info);
  const png_uint_32 height = png_get_image_height(png, info);
  const int color_type = png_get_color_type(png, info);
  const int bit_depth = png_get_bit_depth(png, info);
  if (color_type == PNG_COLOR_TYPE_PALETTE)
    refusal = "palette PNG: save it as 8-bit grey or RGB (map_server would read palette indices as grey)";
  else if (width == 0 || height == 0 || width > 65536 || height > 65536 || std::uint64_t(width) * height > (1ULL << 28))
    refusal = "PNG too large or empty";
  if (refusal) {
    png_destroy_read_struct(&png, &info, nullptr);
    delete rows;
    return refusal;
  }
  if (bit_depth == 16) png_set_strip_16(png);
  if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (color_type == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(png);
  png_read_update_info(png, info);
  const int channels = png_get_channels(png, info);
  out.width = static_cast<int>(width);
  out.height = static_cast<int>(height);
  out.channels = channels;
  out.has_alpha = (color_type & PNG_COLOR_MASK_ALPHA) != 0;
  out.pixels.assign(static_cast<std::size_t>(width) * height * channels, 0);
  if (png_get_rowbytes(png, info) != static_cast<std::size_t>(width) * channels) png_error(png, "unexpected row size");
  rows->resize(height);
  for (png_uint_32 y = 0; y < height; ++y) (*rows)[y] = out.pixels.data() + static_cast<std::size_t>(y) * width * channels;
  png_read_image(png, rows->data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  delete rows;
  return {};
}

std::string directoryOf(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

}  // namespace

std::string readMapImage(const std::string& image_path, MapImage& out) {
  out = MapImage{};
  std::FILE* file = std::fopen(image_path.c_str(), "rb");
  if (!file) return std::string("cannot open (") + std::strerror(errno) + ")";
  unsigned char head[8] = {0};
  const std::size_t got = std::fread(head, 1, 8, file);
  std::string error;
  if (got == 8 && png_sig_cmp(head, 0, 8) == 0) {
    std::rewind(file);
    error = readPng(file, out);
    std::fclose(file);
  } else {
    std::fclose(file);
    if (got >= 2 && head[0] == 'P' && (head[1] == '2' || head[1] == '3' || head[1] == '5' || head[1] == '6')) {
      std::ifstream in(image_path, std::ios::binary);
      error = readPnm(in, out);
    } else if (got >= 2 && head[0] == 'P' && (head[1] == '1' || head[1] == '4')) {
      error = "PBM (bitmap) image: save it as PGM or PNG";
    } else {
      error = "unsupported image type (PGM or PNG)";
    }
  }
  if (!error.empty()) out = MapImage{};
  return error;
}

void mapImageToGrid(const MapImage& image, const MapServerYaml& params, OccupancyGrid& out) {
  out.width = image.width;
  out.height = image.height;
  out.resolution_m = params.resolution_m;
  out.origin = params.origin;
  out.cells.assign(static_cast<std::size_t>(image.width) * image.height, OccupancyGrid::kUnknown);
  const int n = image.channels;
  // map_server averages the alpha channel in with the colours in trinary mode only.
  const int averaged = (params.mode == MapMode::kTrinary || !image.has_alpha) ? n : n - 1;
  for (int j = 0; j < image.height; ++j) {
    for (int i = 0; i < image.width; ++i) {
      const std::uint8_t* p = image.pixels.data() + (static_cast<std::size_t>(j) * image.width + i) * n;
      int sum = 0;
      for (int k = 0; k < averaged; ++k) sum += p[k];
      double mean = sum / static_cast<double>(averaged);
      const int alpha = n == 1 ? 1 : p[n - 1];
      if (params.negate) mean = 255.0 - mean;
      std::int8_t& cell = out.at(i, image.height - 1 - j);
      if (params.mode == MapMode::kRaw) {
        cell = static_cast<std::int8_t>(static_cast<unsigned char>(mean));
        continue;
      }
      const double occ = (255.0 - mean) / 255.0;
      if (occ > params.occupied_thresh) cell = OccupancyGrid::kOccupied;
      else if (occ < params.free_thresh) cell = OccupancyGrid::kFree;
      else if (params.mode == MapMode::kTrinary || alpha < 1) cell = OccupancyGrid::kUnknown;
      else {
        const double ratio = (occ - params.free_thresh) / (params.occupied_thresh - params.free_thresh);
        cell = static_cast<std::int8_t>(static_cast<unsigned char>(1.0 + 98.0 * ratio));
      }
    }
  }
}

std::string parseMapServerYaml(const std::string& text, const std::string& source_name, const std::string& yaml_dir,
                               MapServerYaml& out) {
  const std::string prefix = source_name + ": ";
  YAML::Node loaded;
  try {
    loaded = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return source_name + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg;
  }
  const YAML::Node& root = loaded;  // const: looking a key up must not add it
  if (!root.IsMap()) return prefix + "not a map_server YAML (needs image, resolution, origin, negate, occupied_thresh, free_thresh)";
  for (const auto& entry : root) {
    const std::string key = entry.first.Scalar();
    bool known = false;
    for (const char* k : kKnownKeys) known = known || key == k;
    if (!known)
      return prefix + quoted(key) +
             ": unknown key (known: image, resolution, origin, negate, occupied_thresh, free_thresh, mode)";
  }
  for (const char* k : kKnownKeys)
    if (std::string(k) != "mode" && !root[k]) return prefix + quoted(k) + " missing";

  MapServerYaml m;
  if (!readFiniteNumber(root["resolution"], m.resolution_m)) return prefix + "'resolution' must be a number";
  if (!(m.resolution_m > 0.0)) return prefix + "'resolution' must be > 0";

  const YAML::Node origin = root["origin"];
  if (!origin.IsSequence() || origin.size() != 3) return prefix + "'origin' must be [x, y, yaw]";
  for (std::size_t i = 0; i < 3; ++i)
    if (!readFiniteNumber(origin[i], m.origin[static_cast<int>(i)])) return prefix + "'origin' must be [x, y, yaw] (numbers)";

  const YAML::Node negate = root["negate"];
  const std::string nv = negate.IsScalar() ? negate.Scalar() : "";
  if (nv == "0" || nv == "false") m.negate = false;
  else if (nv == "1" || nv == "true") m.negate = true;
  else return prefix + "'negate' must be 0 or 1";

  if (!readFiniteNumber(root["occupied_thresh"], m.occupied_thresh)) return prefix + "'occupied_thresh' must be a number";
  if (!(m.occupied_thresh >= 0.0 && m.occupied_thresh <= 1.0)) return prefix + "'occupied_thresh' must be in [0, 1]";
  if (!readFiniteNumber(root["free_thresh"], m.free_thresh)) return prefix + "'free_thresh' must be a number";
  if (!(m.free_thresh >= 0.0 && m.free_thresh <= 1.0)) return prefix + "'free_thresh' must be in [0, 1]";
  if (!(m.free_thresh < m.occupied_thresh)) return prefix + "'free_thresh' must be below 'occupied_thresh'";

  if (root["mode"]) {
    const std::string mode = root["mode"].IsScalar() ? root["mode"].Scalar() : "";
    if (mode == "trinary") m.mode = MapMode::kTrinary;
    else if (mode == "scale") m.mode = MapMode::kScale;
    else if (mode == "raw") m.mode = MapMode::kRaw;
    else return prefix + "'mode' must be trinary, scale or raw";
  }

  const YAML::Node image = root["image"];
  if (!image.IsScalar() || image.Scalar().empty()) return prefix + "'image' must be a file name";
  m.image_path = image.Scalar()[0] == '/' ? image.Scalar() : yaml_dir + "/" + image.Scalar();
  out = m;
  return {};
}

std::string loadMapServerYaml(const std::string& yaml_path, OccupancyGrid& out) {
  std::ifstream in(yaml_path);
  if (!in) return yaml_path + ": cannot open";
  std::ostringstream text;
  text << in.rdbuf();
  MapServerYaml params;
  std::string error = parseMapServerYaml(text.str(), yaml_path, directoryOf(yaml_path), params);
  if (!error.empty()) return error;
  MapImage image;
  error = readMapImage(params.image_path, image);
  if (!error.empty()) return yaml_path + ": 'image' " + params.image_path + ": " + error;
  mapImageToGrid(image, params, out);
  return {};
}

bool isMapServerYaml(const std::string& yaml_path) {
  try {
    const YAML::Node loaded = YAML::LoadFile(yaml_path);
    const YAML::Node& root = loaded;
    if (!root.IsMap()) return false;
    // Any of map_server's own keys (a world YAML has none): a map missing its `image` is
    // still read as a map, and refused for that.
    for (const char* k : kKnownKeys)
      if (root[k]) return true;
    return false;
  } catch (const YAML::Exception&) {
    return false;
  }
}

std::string writeMapServerYaml(const OccupancyGrid& grid, const std::string& yaml_path) {
  if (grid.empty() || grid.cells.size() != static_cast<std::size_t>(grid.width) * grid.height)
    return yaml_path + ": the grid is empty or its cells do not match its size";
  const std::string stem = yaml_path.size() > 5 && yaml_path.compare(yaml_path.size() - 5, 5, ".yaml") == 0
                               ? yaml_path.substr(0, yaml_path.size() - 5) : yaml_path;
  const std::string image_path = stem + ".pgm";
  const std::string image_name = image_path.substr(image_path.find_last_of('/') + 1);
  std::FILE* f = std::fopen(image_path.c_str(), "wb");
  if (!f) return image_path + ": cannot write";
  std::fprintf(f, "P5\n# kiwi_controller map (trinary)\n%d %d\n255\n", grid.width, grid.height);
  std::vector<unsigned char> row(static_cast<std::size_t>(grid.width));
  for (int y = grid.height - 1; y >= 0; --y) {  // image row 0 is the map's top
    for (int x = 0; x < grid.width; ++x) {
      const int v = grid.at(x, y);
      row[static_cast<std::size_t>(x)] = v < 0 ? 205 : v >= 65 ? 0 : v <= 19 ? 254 : 205;
    }
    std::fwrite(row.data(), 1, row.size(), f);
  }
  const bool image_ok = std::fclose(f) == 0;
  if (!image_ok) return image_path + ": write failed";
  std::FILE* y = std::fopen(yaml_path.c_str(), "w");
  if (!y) return yaml_path + ": cannot write";
  std::fprintf(y, "image: %s\nresolution: %.9g\norigin: [%.9g, %.9g, %.9g]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
               image_name.c_str(), grid.resolution_m, grid.origin.x(), grid.origin.y(), grid.origin.z());
  if (std::fclose(y) != 0) return yaml_path + ": write failed";
  return {};
}

}  // namespace world
}  // namespace kiwi_controller
