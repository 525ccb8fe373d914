// kiwi_servo_eds: writes the amplifier's EDS (CiA 306) and the documentation's object
// dictionary table from the firmware's table (firmware/src/kiwi_od.c).
// Usage: kiwi_servo_eds [--eds FILE] [--markdown FILE]...
//   --eds FILE       write the EDS to FILE (firmware/kiwi_servo.eds); without it, to stdout
//   --markdown FILE  replace the table between the od-table markers in FILE
// Exit codes: 0 done, 1 a file could not be read/written or has no markers, 2 bad usage.
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "eds_writer.hpp"

int main(int argc, char **argv) {
  std::string eds_path;
  std::vector<std::string> markdown;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if ((arg == "--eds" || arg == "--markdown") && i + 1 < argc) {
      (arg == "--eds" ? eds_path : (markdown.emplace_back(), markdown.back())) = argv[++i];
    } else if (arg == "-h" || arg == "--help") {
      std::cout << "usage: kiwi_servo_eds [--eds FILE] [--markdown FILE]...\n";
      return 0;
    } else {
      std::cerr << "kiwi_servo_eds: unknown or incomplete argument '" << arg << "'\n";
      return 2;
    }
  }
  const std::string eds = kiwi_eds::edsText();
  if (eds_path.empty()) {
    std::cout << eds;
  } else {
    std::ofstream out(eds_path, std::ios::binary);
    if (!(out << eds)) {
      std::cerr << "kiwi_servo_eds: cannot write " << eds_path << "\n";
      return 1;
    }
  }
  for (const auto &path : markdown) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream buffer;
    buffer << in.rdbuf();
    std::string text = buffer.str();
    if (!in || !kiwi_eds::replaceTable(text, kiwi_eds::markdownTable())) {
      std::cerr << "kiwi_servo_eds: " << path << " is unreadable or lacks the markers '" << kiwi_eds::kTableBegin
                << "' ... '" << kiwi_eds::kTableEnd << "'\n";
      return 1;
    }
    std::ofstream out(path, std::ios::binary);
    if (!(out << text)) {
      std::cerr << "kiwi_servo_eds: cannot write " << path << "\n";
      return 1;
    }
  }
  return 0;
}
