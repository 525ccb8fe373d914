// map_server maps: cells expected from the pixels the test writes (classes worked out by hand
// from map_server's rule), every bad field refused with the field named, the shipped
// warehouse against MRPT's own map_server reader.
#include "kiwi_controller/world/map_server_yaml.hpp"
#include "kiwi_controller/world/world_source.hpp"

#include <gtest/gtest.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <png.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace kiwi_controller::world;

namespace {

constexpr std::int8_t kOcc = 100, kFree = 0, kUnk = -1;

std::string tempDir() {
  static std::string dir;
  if (dir.empty()) {
    char pattern[] = "/tmp/kiwi_map_test_XXXXXX";
    dir = mkdtemp(pattern);
  }
  return dir;
}

// The test's files go away with it.
class TempDirCleanup : public ::testing::Environment {
 public:
  void TearDown() override { std::filesystem::remove_all(tempDir()); }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new TempDirCleanup);

std::string writeFile(const std::string& name, const std::string& bytes) {
  const std::string path = tempDir() + "/" + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// A binary PGM (P5) of the given rows (row 0 = top).
std::string pgm(const std::vector<std::vector<int>>& rows, int maxval = 255) {
  std::string s = "P5\n# test\n" + std::to_string(rows[0].size()) + " " + std::to_string(rows.size()) + "\n" +
                  std::to_string(maxval) + "\n";
  for (const auto& r : rows)
    for (int v : r) s.push_back(static_cast<char>(v));
  return s;
}

// A PNG written with libpng: `samples` row-major, `channels` per pixel, 8 or 16 bits
// (16-bit samples big-endian as PNG stores them), or 1-bit grey packed by libpng.
void writePng(const std::string& path, int width, int height, int color_type, int bit_depth,
              const std::vector<int>& samples) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_init_io(png, f);
  png_set_IHDR(png, info, width, height, bit_depth, color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  if (color_type == PNG_COLOR_TYPE_PALETTE) {
    png_color palette[2] = {{0, 0, 0}, {255, 255, 255}};
    png_set_PLTE(png, info, palette, 2);
  }
  png_write_info(png, info);
  if (bit_depth < 8) png_set_packing(png);
  const int channels = static_cast<int>(samples.size()) / (width * height);
  const int bytes_per_sample = bit_depth == 16 ? 2 : 1;
  std::vector<png_byte> row(static_cast<std::size_t>(width) * channels * bytes_per_sample);
  for (int y = 0; y < height; ++y) {
    for (int k = 0; k < width * channels; ++k) {
      const int v = samples[static_cast<std::size_t>(y) * width * channels + k];
      if (bit_depth == 16) {
        row[2 * k] = static_cast<png_byte>(v >> 8);
        row[2 * k + 1] = static_cast<png_byte>(v & 0xFF);
      } else {
        row[k] = static_cast<png_byte>(v);
      }
    }
    png_write_row(png, row.data());
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
}

std::string mapYaml(const std::string& image, const std::string& extra = "", const std::string& negate = "0",
                    const std::string& mode = "") {
  return "image: " + image + "\nresolution: 0.1\norigin: [-1.0, 2.0, 0.0]\nnegate: " + negate +
         "\noccupied_thresh: 0.65\nfree_thresh: 0.196\n" + (mode.empty() ? "" : "mode: " + mode + "\n") + extra;
}

OccupancyGrid load(const std::string& yaml_name, const std::string& yaml_text) {
  OccupancyGrid g;
  const std::string error = loadMapServerYaml(writeFile(yaml_name, yaml_text), g);
  EXPECT_EQ(error, "");
  return g;
}

// Expected cells of a one-row image: cell i of grid row 0.
void expectRow(const OccupancyGrid& g, const std::vector<int>& expected, const std::string& what) {
  ASSERT_EQ(g.height, 1) << what;
  ASSERT_EQ(g.width, static_cast<int>(expected.size())) << what;
  for (int i = 0; i < g.width; ++i) EXPECT_EQ(int(g.at(i, 0)), expected[i]) << what << ", pixel " << i;
}

}  // namespace

// Grey levels and their classes under occupied 0.65 / free 0.196, by hand:
// p = (255 − v)/255: 0 → 1.0 occ; 60 → 0.765 occ; 128 → 0.498 unknown; 200 → 0.216 unknown;
// 205 → 0.19608 unknown (just above free); 210 → 0.176 free; 254 → 0.004 free; 30 → 0.882 occ.
// Negated, p = v/255: 0 → free; 30 → 0.118 free; 60 → 0.235 unknown; 128 → 0.502 unknown;
// 205 → 0.804 occ; 254 → occ.
TEST(MapServerLoader, PgmTrinaryAndNegate) {
  writeFile("grey.pgm", pgm({{0, 60, 128, 200, 205, 210, 254, 30}}));
  expectRow(load("grey.yaml", mapYaml("grey.pgm")), {kOcc, kOcc, kUnk, kUnk, kUnk, kFree, kFree, kOcc}, "plain");
  expectRow(load("grey_neg.yaml", mapYaml("grey.pgm", "", "1")), {kFree, kUnk, kUnk, kOcc, kOcc, kOcc, kOcc, kFree},
            "negate");
  expectRow(load("grey_negtrue.yaml", mapYaml("grey.pgm", "", "true")),
            {kFree, kUnk, kUnk, kOcc, kOcc, kOcc, kOcc, kFree}, "negate: true");
}

TEST(MapServerLoader, ImageTopIsMapTopAndMetadata) {
  // 3 × 2 pixels: only the top-left pixel black, only the bottom-right one grey.
  writeFile("corner.pgm", pgm({{0, 254, 254}, {254, 254, 128}}));
  const OccupancyGrid g = load("corner.yaml", mapYaml("corner.pgm"));
  ASSERT_EQ(g.width, 3);
  ASSERT_EQ(g.height, 2);
  EXPECT_DOUBLE_EQ(g.resolution_m, 0.1);
  EXPECT_DOUBLE_EQ(g.origin.x(), -1.0);
  EXPECT_DOUBLE_EQ(g.origin.y(), 2.0);
  EXPECT_DOUBLE_EQ(g.origin.z(), 0.0);
  EXPECT_EQ(g.at(0, 1), kOcc);  // grid row 1 = image row 0 (the top)
  EXPECT_EQ(g.at(2, 0), kUnk);
  int occupied = 0, unknown = 0;
  for (auto c : g.cells) { occupied += c == kOcc; unknown += c == kUnk; }
  EXPECT_EQ(occupied, 1);
  EXPECT_EQ(unknown, 1);
}

TEST(MapServerLoader, ThresholdsMoveTheClasses) {
  writeFile("thr.pgm", pgm({{0, 60, 128, 200, 254}}));
  // occupied 0.9, free 0.5: p 1.0 occ, 0.765 unknown, 0.498 free, 0.216 free, 0.004 free.
  const std::string y = "image: thr.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.9\nfree_thresh: 0.5\n";
  expectRow(load("thr.yaml", y), {kOcc, kUnk, kFree, kFree, kFree}, "0.9/0.5");
}

TEST(MapServerLoader, AsciiPgmWithSmallMaxvalScalesAsSdlImage) {
  // maxval 15: v·255/15 (integer): 0 → 0 occ, 8 → 136 (p 0.467) unknown, 13 → 221 (p 0.133) free, 15 → 255 free.
  writeFile("ascii.pgm", "P2\n# comment line\n4 1\n# another\n15\n0 8\n13 15\n");
  expectRow(load("ascii.yaml", mapYaml("ascii.pgm")), {kOcc, kUnk, kFree, kFree}, "P2 maxval 15");
}

TEST(MapServerLoader, ScaleAndRawModes) {
  writeFile("modes.pgm", pgm({{0, 128, 205, 254, 7, 200}}));
  // scale: 128 → 1 + 98·(0.498039 − 0.196)/0.454 = 66.198 → 66; 205 → 1 + 98·0.0000784/0.454 → 1;
  // 200: p 0.215686 → 1 + 98·0.019686/0.454 = 5.249 → 5; 7 → p 0.9725 occ.
  expectRow(load("scale.yaml", mapYaml("modes.pgm", "", "0", "scale")), {kOcc, 66, 1, kFree, kOcc, 5}, "scale");
  // raw: the grey byte itself as int8: 200 → −56, 254 → −2, 205 → −51.
  expectRow(load("raw.yaml", mapYaml("modes.pgm", "", "0", "raw")), {0, -128, -51, -2, 7, -56}, "raw");
  // raw, negated: 255 − v: 0 → 255 (−1), 128 → 127, 205 → 50, 254 → 1, 7 → 248 (−8), 200 → 55.
  expectRow(load("raw_neg.yaml", mapYaml("modes.pgm", "", "1", "raw")), {-1, 127, 50, 1, -8, 55}, "raw negate");
}

TEST(MapServerLoader, PngGreyRgbRgba) {
  writePng(tempDir() + "/grey.png", 5, 1, PNG_COLOR_TYPE_GRAY, 8, {0, 60, 128, 210, 254});
  expectRow(load("pgrey.yaml", mapYaml("grey.png")), {kOcc, kOcc, kUnk, kFree, kFree}, "PNG grey");
  // RGB means: (255,0,0) 85 → p 0.667 occ; (0,255,255) 170 → 0.333 unknown; (250,250,252) free;
  // (10,20,30) occ.
  writePng(tempDir() + "/rgb.png", 4, 1, PNG_COLOR_TYPE_RGB, 8, {255, 0, 0, 0, 255, 255, 250, 250, 252, 10, 20, 30});
  expectRow(load("prgb.yaml", mapYaml("rgb.png")), {kOcc, kUnk, kFree, kOcc}, "PNG RGB");
  // RGBA, trinary: alpha is averaged in: (254,254,254,0) → 190.5, p 0.253 unknown;
  // (254,254,254,255) free; (0,0,0,255) → 63.75, p 0.75 occ; (128,128,128,255) → 159.75,
  // p 0.373 unknown; (128,128,128,0) → 96, p 0.624 unknown.
  const std::vector<int> rgba = {254, 254, 254, 0, 254, 254, 254, 255, 0, 0, 0, 255, 128, 128, 128, 255, 128, 128, 128, 0};
  writePng(tempDir() + "/rgba.png", 5, 1, PNG_COLOR_TYPE_RGBA, 8, rgba);
  expectRow(load("prgba.yaml", mapYaml("rgba.png")), {kUnk, kFree, kOcc, kUnk, kUnk}, "PNG RGBA trinary");
  // RGBA, scale: alpha left out of the mean; alpha 0 makes an in-between pixel unknown:
  // 254 free, 254 free, 0 occ, 128 → 66, 128 with alpha 0 → unknown.
  expectRow(load("prgba_s.yaml", mapYaml("rgba.png", "", "0", "scale")), {kFree, kFree, kOcc, 66, kUnk}, "PNG RGBA scale");
  // RGB, scale: map_server takes the last channel (blue) for alpha: (200,184,0) mean 128 → unknown;
  // (128,128,128) → 66; (0,0,0) occupied before alpha is looked at.
  writePng(tempDir() + "/rgb_s.png", 3, 1, PNG_COLOR_TYPE_RGB, 8, {200, 184, 0, 128, 128, 128, 0, 0, 0});
  expectRow(load("prgb_s.yaml", mapYaml("rgb_s.png", "", "0", "scale")), {kUnk, 66, kOcc}, "PNG RGB scale");
}

TEST(MapServerLoader, PngGreyAlphaSixteenBitAndOneBit) {
  // Grey+alpha is read as RGBA (g, g, g, a): (254, 0) unknown, (254, 255) free, (0, 255) occupied.
  writePng(tempDir() + "/ga.png", 3, 1, PNG_COLOR_TYPE_GRAY_ALPHA, 8, {254, 0, 254, 255, 0, 255});
  expectRow(load("pga.yaml", mapYaml("ga.png")), {kUnk, kFree, kOcc}, "PNG grey+alpha");
  // 16-bit: the high byte: 0xFE12 → 254 free, 0x0101 → 1 occupied, 0x8000 → 128 unknown.
  writePng(tempDir() + "/g16.png", 3, 1, PNG_COLOR_TYPE_GRAY, 16, {0xFE12, 0x0101, 0x8000});
  expectRow(load("pg16.yaml", mapYaml("g16.png")), {kFree, kOcc, kUnk}, "PNG 16-bit grey");
  // 1-bit: 0 → black, 1 → white.
  writePng(tempDir() + "/g1.png", 4, 1, PNG_COLOR_TYPE_GRAY, 1, {0, 1, 1, 0});
  expectRow(load("pg1.yaml", mapYaml("g1.png")), {kOcc, kFree, kFree, kOcc}, "PNG 1-bit grey");
}

// One case per field: the message is one line, starts with the YAML's path and names the field.
TEST(MapServerLoader, EveryBadFieldRefusedWithItsName) {
  writeFile("ok.pgm", pgm({{0, 254}}));
  writeFile("p16.pgm", "P5\n2 1\n65535\n\x01\x02\x03\x04");
  writeFile("short.pgm", "P5\n4 4\n255\nab");
  writeFile("text.txt", "hello, not an image\n");
  writeFile("p1.pbm", "P1\n2 1\n0 1\n");
  writePng(tempDir() + "/pal.png", 2, 1, PNG_COLOR_TYPE_PALETTE, 8, {0, 1});
  const std::string good_tail = "\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  const std::string all = "image: ok.pgm" + good_tail;
  auto without = [&](const std::string& key) {
    std::string out;
    std::istringstream in(all);
    for (std::string line; std::getline(in, line);)
      if (line.rfind(key + ":", 0) != 0) out += line + "\n";
    return out;
  };
  auto with = [&](const std::string& key, const std::string& value) {
    return without(key) + key + ": " + value + "\n";
  };
  struct Case {
    const char* name;
    std::string yaml;
    std::string field;   // what the message must contain
  };
  const std::vector<Case> cases = {
      {"missing_image", without("image"), "'image' missing"},
      {"missing_resolution", without("resolution"), "'resolution' missing"},
      {"missing_origin", without("origin"), "'origin' missing"},
      {"missing_negate", without("negate"), "'negate' missing"},
      {"missing_occupied", without("occupied_thresh"), "'occupied_thresh' missing"},
      {"missing_free", without("free_thresh"), "'free_thresh' missing"},
      {"unknown_key", all + "resoluton: 0.05\n", "'resoluton': unknown key"},
      {"resolution_zero", with("resolution", "0"), "'resolution' must be > 0"},
      {"resolution_negative", with("resolution", "-0.05"), "'resolution' must be > 0"},
      {"resolution_text", with("resolution", "fine"), "'resolution' must be a number"},
      {"resolution_nan", with("resolution", ".nan"), "'resolution' must be a number"},
      {"origin_two", with("origin", "[0, 0]"), "'origin' must be [x, y, yaw]"},
      {"origin_text", with("origin", "[0, a, 0]"), "'origin' must be [x, y, yaw]"},
      {"origin_scalar", with("origin", "3"), "'origin' must be [x, y, yaw]"},
      {"negate_two", with("negate", "2"), "'negate' must be 0 or 1"},
      {"negate_text", with("negate", "maybe"), "'negate' must be 0 or 1"},
      {"occupied_above_one", with("occupied_thresh", "1.5"), "'occupied_thresh' must be in [0, 1]"},
      {"occupied_negative", with("occupied_thresh", "-0.1"), "'occupied_thresh' must be in [0, 1]"},
      {"occupied_text", with("occupied_thresh", "high"), "'occupied_thresh' must be a number"},
      {"free_negative", with("free_thresh", "-0.1"), "'free_thresh' must be in [0, 1]"},
      {"free_above_one", with("free_thresh", "1.2"), "'free_thresh' must be in [0, 1]"},
      {"free_not_below_occupied", with("free_thresh", "0.65"), "'free_thresh' must be below 'occupied_thresh'"},
      {"mode_unknown", all + "mode: fancy\n", "'mode' must be trinary, scale or raw"},
      {"image_empty", with("image", "''"), "'image' must be a file name"},
      {"image_absent_file", with("image", "nowhere.pgm"), "'image' " + tempDir() + "/nowhere.pgm: cannot open"},
      {"image_not_an_image", with("image", "text.txt"), "'image' " + tempDir() + "/text.txt: unsupported image type"},
      {"image_pbm", with("image", "p1.pbm"), "'image' " + tempDir() + "/p1.pbm: PBM"},
      {"image_16bit_pgm", with("image", "p16.pgm"), "'image' " + tempDir() + "/p16.pgm: 16-bit"},
      {"image_truncated", with("image", "short.pgm"), "'image' " + tempDir() + "/short.pgm: netpbm data truncated"},
      {"image_palette_png", with("image", "pal.png"), "'image' " + tempDir() + "/pal.png: palette PNG"},
      {"yaml_syntax", all + "origin: [0, 0\n", ":"},
      {"not_a_map", "- 1\n- 2\n", "not a map_server YAML"},
  };
  for (const Case& c : cases) {
    const std::string path = writeFile(std::string("bad_") + c.name + ".yaml", c.yaml);
    OccupancyGrid g;
    const std::string error = loadMapServerYaml(path, g);
    EXPECT_EQ(error.rfind(path + ":", 0), 0u) << c.name << ": " << error;
    EXPECT_NE(error.find(c.field), std::string::npos) << c.name << ": " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << c.name << ": " << error;
  }
  // The good file itself loads (the table's cases differ from it in one field each).
  OccupancyGrid g;
  EXPECT_EQ(loadMapServerYaml(writeFile("bad_none.yaml", all), g), "");
  OccupancyGrid missing;
  EXPECT_EQ(loadMapServerYaml(tempDir() + "/no_such.yaml", missing), tempDir() + "/no_such.yaml: cannot open");
}

TEST(MapServerLoader, AbsoluteImagePathAndYawKept) {
  writeFile("abs.pgm", pgm({{0, 254}}));
  const std::string y = "image: " + tempDir() + "/abs.pgm\nresolution: 0.25\norigin: [1.5, -2.5, 0.5236]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  const OccupancyGrid g = load("abs.yaml", y);
  EXPECT_DOUBLE_EQ(g.origin.z(), 0.5236);
  EXPECT_DOUBLE_EQ(g.resolution_m, 0.25);
  EXPECT_EQ(g.at(0, 0), kOcc);
}

TEST(MapServerLoader, DetectsMapServerYamlByItsImageKey) {
  writeFile("det.pgm", pgm({{254}}));
  EXPECT_TRUE(isMapServerYaml(writeFile("det.yaml", mapYaml("det.pgm"))));
  EXPECT_FALSE(isMapServerYaml(std::string(KIWI_SOURCE_DIR) + "/config/demo_world.yaml"));
  EXPECT_FALSE(isMapServerYaml(tempDir() + "/absent.yaml"));
  EXPECT_TRUE(isMapServerYaml(std::string(KIWI_SOURCE_DIR) + "/worlds/warehouse.yaml"));
  // A map that lost its image is still a map, refused for the missing key (not read as a
  // world YAML with unknown keys).
  const std::string no_image = writeFile("no_image.yaml", "resolution: 0.05\norigin: [0, 0, 0]\n");
  EXPECT_TRUE(isMapServerYaml(no_image));
  LoadedWorld w;
  EXPECT_EQ(loadWorldOrMap(no_image, w), no_image + ": 'image' missing");
}

// The shipped warehouse: size as make_warehouse.py writes it, and cell for cell what MRPT's
// own map_server reader (COccupancyGridMap2D::loadFromROSMapServerYAML) makes of it.
TEST(MapServerLoader, WarehouseLoadsAndAgreesWithMrpt) {
  const std::string path = std::string(KIWI_SOURCE_DIR) + "/worlds/warehouse.yaml";
  OccupancyGrid g;
  ASSERT_EQ(loadMapServerYaml(path, g), "");
  EXPECT_EQ(g.width, 420);
  EXPECT_EQ(g.height, 300);
  EXPECT_DOUBLE_EQ(g.resolution_m, 0.05);
  EXPECT_DOUBLE_EQ(g.origin.x(), -3.5);
  EXPECT_DOUBLE_EQ(g.origin.y(), -7.5);
  int counts[3] = {0, 0, 0};
  for (auto c : g.cells) ++counts[c == kFree ? 0 : c == kOcc ? 1 : 2];
  EXPECT_GT(counts[0], 80000);  // most of the 20 × 14 m building is free
  EXPECT_GT(counts[1], 15000);
  EXPECT_GT(counts[2], 12000);  // the margin and the unmapped office
  EXPECT_EQ(counts[0] + counts[1] + counts[2], 420 * 300);

  mrpt::maps::COccupancyGridMap2D mrpt_map;
  ASSERT_TRUE(mrpt_map.loadFromROSMapServerYAML(path));
  ASSERT_EQ(static_cast<int>(mrpt_map.getSizeX()), g.width);
  ASSERT_EQ(static_cast<int>(mrpt_map.getSizeY()), g.height);
  EXPECT_NEAR(mrpt_map.getXMin(), g.origin.x(), 1e-6);
  EXPECT_NEAR(mrpt_map.getYMin(), g.origin.y(), 1e-6);
  int disagree = 0;
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      const float p_free = mrpt_map.getCell(x, y);  // MRPT: 1 free, 0 occupied, 0.5 unknown
      const int mrpt_class = p_free > 0.75f ? kFree : p_free < 0.25f ? kOcc : kUnk;
      disagree += mrpt_class != g.at(x, y);
    }
  }
  EXPECT_EQ(disagree, 0);
}

TEST(WorldSource, MapGetsTheGridTheDefaultLaserAndFootprint) {
  LoadedWorld w;
  ASSERT_EQ(loadWorldOrMap(std::string(KIWI_SOURCE_DIR) + "/worlds/warehouse.yaml", w), "");
  EXPECT_EQ(w.format, WorldFormat::kMapServer);
  ASSERT_NE(w.file.world.grid(), nullptr);
  EXPECT_EQ(w.file.world.grid()->width, 420);
  EXPECT_EQ(w.map.cells, w.file.world.grid()->cells);
  EXPECT_EQ(w.file.laser.beam_count, 720);
  EXPECT_NEAR(w.file.laser.angleIncrement(), 0.5 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(w.file.laser.angle_min_rad, -M_PI, 1e-12);
  EXPECT_NEAR(w.file.laser.range_max_m, 8.0, 0.0);
  EXPECT_EQ(w.file.laser.mount_xy_m, Eigen::Vector2d::Zero());
  EXPECT_NEAR(laserFieldOfViewDeg(w.file.laser), 360.0, 1e-9);
  EXPECT_DOUBLE_EQ(w.file.robot_radius_m, kMapRobotRadiusM);
}

TEST(WorldSource, WorldYamlGetsItsShapesRasterised) {
  LoadedWorld w;
  ASSERT_EQ(loadWorldOrMap(std::string(KIWI_SOURCE_DIR) + "/config/demo_world.yaml", w), "");
  EXPECT_EQ(w.format, WorldFormat::kWorldYaml);
  EXPECT_EQ(w.file.world.grid(), nullptr);
  EXPECT_DOUBLE_EQ(w.map.resolution_m, 0.05);
  // The room's walls run 0..10 × 0..8 (0.1 m thick): the raster covers them and a cell more.
  EXPECT_LE(w.map.origin.x(), -0.1);
  EXPECT_GE(w.map.origin.x() + w.map.width * 0.05, 10.1);
  int cx, cy;
  ASSERT_TRUE(w.map.cellOf({5.0, 0.0}, cx, cy));   // on the south wall
  EXPECT_EQ(w.map.at(cx, cy), kOcc);
  ASSERT_TRUE(w.map.cellOf({2.0, 2.0}, cx, cy));   // open floor
  EXPECT_EQ(w.map.at(cx, cy), kFree);
}

TEST(WorldSource, EveryShippedWorldLoadsWithItsOriginFree) {
  for (const char* name : {"office.yaml", "warehouse.yaml", "maze.yaml"}) {
    LoadedWorld w;
    const std::string path = std::string(KIWI_SOURCE_DIR) + "/worlds/" + name;
    ASSERT_EQ(loadWorldOrMap(path, w), "") << name;
    EXPECT_GT(w.file.world.clearance({0.0, 0.0}), w.file.robot_radius_m + 0.2) << name;
    EXPECT_FALSE(w.map.empty()) << name;
  }
}

TEST(WorldSource, LaserFieldOfView) {
  LaserParams l = defaultMapLaser();
  ASSERT_EQ(setLaserFieldOfView(l, 270.0, 0.5), "");
  EXPECT_EQ(l.beam_count, 541);
  EXPECT_NEAR(l.angle_min_rad, -0.75 * M_PI, 1e-12);
  EXPECT_NEAR(l.angle_max_rad, 0.75 * M_PI, 1e-12);
  EXPECT_NEAR(l.angleIncrement(), 0.5 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(laserFieldOfViewDeg(l), 270.0, 1e-9);
  EXPECT_DOUBLE_EQ(l.range_max_m, 8.0);
  ASSERT_EQ(setLaserFieldOfView(l, 360.0, 1.0), "");
  EXPECT_EQ(l.beam_count, 360);
  EXPECT_NEAR(l.angle_max_rad, M_PI - M_PI / 180.0, 1e-12);
  EXPECT_NEAR(laserFieldOfViewDeg(l), 360.0, 1e-9);
  const LaserParams before = l;
  EXPECT_NE(setLaserFieldOfView(l, 400.0, 0.5).find("fov_deg"), std::string::npos);
  EXPECT_NE(setLaserFieldOfView(l, 0.0, 0.5).find("fov_deg"), std::string::npos);
  EXPECT_NE(setLaserFieldOfView(l, 90.0, 0.0).find("increment_deg"), std::string::npos);
  EXPECT_EQ(l.beam_count, before.beam_count);  // unchanged on error
}

// writeMapServerYaml → loadMapServerYaml gives the same cells (as trinary values), origin and
// resolution, on a random grid with a rotated origin; the PGM's first row is the map's top.
TEST(MapServerWrite, RoundTripKeepsEveryCell) {
  OccupancyGrid g;
  g.width = 37;
  g.height = 23;
  g.resolution_m = 0.07;
  g.origin = Eigen::Vector3d(-1.25, 3.5, 0.3);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> pick(0, 2);
  for (int i = 0; i < g.width * g.height; ++i) g.cells.push_back(pick(rng) == 0 ? kOcc : pick(rng) == 0 ? kUnk : kFree);
  const std::string yaml = tempDir() + "/written.yaml";
  ASSERT_EQ(writeMapServerYaml(g, yaml), "");
  OccupancyGrid back;
  ASSERT_EQ(loadMapServerYaml(yaml, back), "");
  EXPECT_EQ(back.width, 37);
  EXPECT_EQ(back.height, 23);
  EXPECT_NEAR(back.resolution_m, 0.07, 1e-12);
  EXPECT_NEAR((back.origin - g.origin).norm(), 0.0, 1e-9);
  int differ = 0;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) differ += back.at(x, y) != g.at(x, y);
  EXPECT_EQ(differ, 0);
  // The image's first byte after the header is cell (0, height − 1), the map's top-left.
  std::ifstream pgm(tempDir() + "/written.pgm", std::ios::binary);
  std::string magic, comment;
  int w = 0, h = 0, maxval = 0;
  pgm >> magic;
  pgm.ignore(1);
  std::getline(pgm, comment);
  pgm >> w >> h >> maxval;
  pgm.ignore(1);
  const int first = pgm.get();
  EXPECT_EQ(magic, "P5");
  EXPECT_EQ(first, g.at(0, g.height - 1) == kOcc ? 0 : g.at(0, g.height - 1) == kFree ? 254 : 205);
  EXPECT_NE(writeMapServerYaml(OccupancyGrid{}, tempDir() + "/empty.yaml"), "");
}
