// Running the uavwarp binary from a test through the shell: quoting, and reading back what it
// wrote (the CLI and compare tests).
#pragma once

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace uwcli {

struct Result {
  int code = -1;
  std::string out, err;
};

inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Appends ` 'word'` (written as appends: g++ 12 warns falsely on "literal" + std::string&&).
inline void append_word(std::string& cmd, const std::string& word) {
  cmd += " '";
  for (char c : word) {
    if (c == '\'')
      cmd += "'\\''";
    else
      cmd += c;
  }
  cmd += '\'';
}

}  // namespace uwcli
