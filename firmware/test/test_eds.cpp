// The EDS file firmware/kiwi_servo.eds and the dictionary table of docs/can_protocol.md
// against the firmware's object dictionary table: the committed files are what the
// generator writes today, and an independent INI parse of the EDS agrees with the table
// object by object (index, subindex, type, access, default, PDO mapping), both ways.
#include <gtest/gtest.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "../tools/eds_writer.hpp"
#include "kiwi_servo/kiwi_od.h"

namespace {

#ifndef KIWI_FIRMWARE_SOURCE_DIR
#error "KIWI_FIRMWARE_SOURCE_DIR (the firmware/ folder) must be defined by the build"
#endif

// firmware/test, from the build's definition (__FILE__ is relative in some builds)
std::string here() { return std::string(KIWI_FIRMWARE_SOURCE_DIR) + "/test"; }

std::string readFile(const std::string &path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

using Ini = std::map<std::string, std::map<std::string, std::string>>;

Ini parseIni(const std::string &text) {
  Ini ini;
  std::istringstream in(text);
  std::string line, section;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == ';') continue;
    if (line[0] == '[') {
      section = line.substr(1, line.find(']') - 1);
      EXPECT_EQ(ini.count(section), 0u) << "section twice: " << section;
      ini[section];
      continue;
    }
    const size_t eq = line.find('=');
    EXPECT_NE(eq, std::string::npos) << line;
    ini[section][line.substr(0, eq)] = line.substr(eq + 1);
  }
  return ini;
}

// The raw value of an EDS DefaultValue, and whether it is node relative.
uint32_t parseDefault(const std::string &text, uint16_t type, bool *node_relative) {
  std::string v = text;
  *node_relative = v.rfind("$NODEID+", 0) == 0;
  if (*node_relative) v = v.substr(8);
  if (type == KIWI_OD_TYPE_REAL32) {
    const float x = std::strtof(v.c_str(), nullptr);
    uint32_t u;
    std::memcpy(&u, &x, 4);
    return u;
  }
  return static_cast<uint32_t>(std::strtoll(v.c_str(), nullptr, 0));
}

const char *expectedAccess(uint8_t a) {
  return a == KIWI_OD_RO ? "ro" : a == KIWI_OD_WO ? "wo" : a == KIWI_OD_RW ? "rw" : "const";
}

}  // namespace

TEST(EdsFile, CommittedFileIsTheGeneratedOne) {
  std::istringstream committed(readFile(here() + "/../kiwi_servo.eds")), generated(kiwi_eds::edsText());
  std::string a, b;
  int line = 0;
  for (;;) {
    const bool more_a = static_cast<bool>(std::getline(committed, a));
    const bool more_b = static_cast<bool>(std::getline(generated, b));
    ++line;
    if (!more_a && !more_b) break;
    ASSERT_TRUE(more_a == more_b && a == b)
        << "firmware/kiwi_servo.eds line " << line << ": '" << a << "', generated: '" << b
        << "'; regenerate with kiwi_servo_eds --eds firmware/kiwi_servo.eds (firmware/README.md)";
  }
  EXPECT_GT(line, 500);
}

TEST(EdsFile, EveryObjectAgreesWithTheTable) {
  const Ini ini = parseIni(readFile(here() + "/../kiwi_servo.eds"));
  uint16_t n = 0;
  const kiwi_od_entry_t *t = kiwi_od_table(&n);
  std::set<std::string> object_sections;
  std::set<uint16_t> indices;
  for (uint16_t i = 0; i < n; ++i) {
    const kiwi_od_entry_t &e = t[i];
    char name[16];
    if (e.object_type == KIWI_OD_OBJECT_VAR) {
      std::snprintf(name, sizeof name, "%04X", e.index);
    } else {
      std::snprintf(name, sizeof name, "%04X", e.index);
      if (e.subindex == 0) {  // the array/record header
        ASSERT_EQ(ini.count(name), 1u) << name;
        EXPECT_EQ(std::strtol(ini.at(name).at("ObjectType").c_str(), nullptr, 0), e.object_type) << name;
        object_sections.insert(name);
      }
      std::snprintf(name, sizeof name, "%04Xsub%X", e.index, e.subindex);
    }
    indices.insert(e.index);
    object_sections.insert(name);
    ASSERT_EQ(ini.count(name), 1u) << "no section [" << name << "]";
    const auto &s = ini.at(name);
    EXPECT_EQ(std::strtol(s.at("DataType").c_str(), nullptr, 0), e.data_type) << name;
    EXPECT_EQ(s.at("AccessType"), expectedAccess(e.access)) << name;
    EXPECT_EQ(s.at("PDOMapping"), (e.flags & (KIWI_OD_FLAG_RPDO | KIWI_OD_FLAG_TPDO)) ? "1" : "0") << name;
    if (e.data_type == KIWI_OD_TYPE_VISIBLE_STRING) {
      EXPECT_EQ(s.at("DefaultValue"), e.text) << name;
    } else {
      bool node_relative = false;
      const uint32_t size_mask = kiwi_od_type_size(e.data_type) == 4 ? 0xFFFFFFFFu
                                 : (1u << (8 * kiwi_od_type_size(e.data_type))) - 1u;
      EXPECT_EQ(parseDefault(s.at("DefaultValue"), e.data_type, &node_relative) & size_mask,
                e.default_value & size_mask)
          << name;
      EXPECT_EQ(node_relative, (e.flags & KIWI_OD_FLAG_NODE_ID) != 0) << name;
    }
    EXPECT_EQ(s.count("LowLimit"), (e.flags & KIWI_OD_FLAG_RANGE) ? 1u : 0u) << name;
  }
  // no object in the EDS that the firmware does not have
  for (const auto &section : ini) {
    const std::string &name = section.first;
    if (name.size() >= 4 && std::isxdigit(static_cast<unsigned char>(name[0])) &&
        std::isxdigit(static_cast<unsigned char>(name[3])) && name.find("Objects") == std::string::npos &&
        name != "FileInfo" && name != "DeviceInfo" && name != "DummyUsage") {
      EXPECT_EQ(object_sections.count(name), 1u) << "EDS section [" << name << "] is not in the table";
    }
  }
  // each index listed exactly once in the object lists
  std::multiset<uint16_t> listed;
  for (const char *list : {"MandatoryObjects", "OptionalObjects", "ManufacturerObjects"}) {
    const auto &s = ini.at(list);
    const long count = std::strtol(s.at("SupportedObjects").c_str(), nullptr, 0);
    EXPECT_EQ(static_cast<size_t>(count) + 1, s.size()) << list;
    for (long k = 1; k <= count; ++k)
      listed.insert(static_cast<uint16_t>(std::strtol(s.at(std::to_string(k)).c_str(), nullptr, 0)));
  }
  EXPECT_EQ(listed.size(), indices.size());
  for (uint16_t index : indices) EXPECT_EQ(listed.count(index), 1u) << std::hex << index;
  EXPECT_EQ(ini.at("MandatoryObjects").at("SupportedObjects"), "3");
  EXPECT_EQ(std::strtoul(ini.at("DeviceInfo").at("VendorNumber").c_str(), nullptr, 0), 0x4B495749u);
}

TEST(EdsFile, DocsTableIsTheGeneratedOne) {
  const std::string doc = readFile(here() + "/../../docs/can_protocol.md");
  const size_t begin = doc.find(kiwi_eds::kTableBegin);
  ASSERT_NE(begin, std::string::npos) << "docs/can_protocol.md lacks the od-table markers";
  const size_t end = doc.find(kiwi_eds::kTableEnd, begin);
  ASSERT_NE(end, std::string::npos);
  EXPECT_EQ(doc.substr(begin, end + std::strlen(kiwi_eds::kTableEnd) - begin), kiwi_eds::markdownTable())
      << "regenerate: kiwi_servo_eds --markdown docs/can_protocol.md";
}

TEST(EdsFile, ReplaceTableNeedsBothMarkers) {
  std::string text = "a\n" + std::string(kiwi_eds::kTableBegin) + "\nold\n" + kiwi_eds::kTableEnd + "\nb\n";
  ASSERT_TRUE(kiwi_eds::replaceTable(text, "NEW"));
  EXPECT_EQ(text, "a\nNEW\nb\n");
  std::string no_end = std::string("x ") + kiwi_eds::kTableBegin;
  EXPECT_FALSE(kiwi_eds::replaceTable(no_end, "NEW"));
  EXPECT_EQ(no_end, std::string("x ") + kiwi_eds::kTableBegin);
}
