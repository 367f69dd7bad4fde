// Running the uavwarp binary from a test through the shell: quoting, and reading back what it
// wrote (the CLI and compare tests).
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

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

// Runs `prefix words...` through the shell with no input, its output in dir/stdout and
// dir/stderr; returns the exit code (128 + signal when killed) and what it printed.
inline Result run_command(std::string prefix, const std::vector<std::string>& words,
                          const std::filesystem::path& dir) {
  std::string cmd = std::move(prefix);
  for (const auto& w : words) append_word(cmd, w);
  cmd += " >";
  append_word(cmd, (dir / "stdout").string());
  cmd += " 2>";
  append_word(cmd, (dir / "stderr").string());
  cmd += " </dev/null";
  const int status = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = read_file(dir / "stdout");
  r.err = read_file(dir / "stderr");
  return r;
}

}  // namespace uwcli
