// Running the uavwarp binary from a test through the shell: quoting, and reading back what it
// wrote (the CLI and compare tests).
#pragma once

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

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

// A process started in the background, to be signalled or killed: its pid.
struct Started {
  pid_t pid = -1;
};

// Starts `bin args...` with its output in dir/stdout and dir/stderr and no input.
inline Started start_process(const char* bin, const std::vector<std::string>& args,
                             const std::filesystem::path& dir) {
  std::vector<char*> argv;
  std::string program = bin;
  argv.push_back(program.data());
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const std::string out = (dir / "stdout").string(), err = (dir / "stderr").string();
  const pid_t pid = ::fork();
  if (pid != 0) return {pid};
  ::dup2(::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), 1);
  ::dup2(::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), 2);
  ::dup2(::open("/dev/null", O_RDONLY), 0);
  ::execv(program.c_str(), argv.data());
  ::_exit(127);
}

// Its exit code, 128 + the signal when one ended it.
inline int wait_code(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace uwcli
