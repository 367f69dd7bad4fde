// Human-edited TOML configuration: typed reads with ranges, overrides from the command line,
// errors that name the file, line and key, and a listing of every effective value.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "uavwarp/run.hpp"

namespace uavwarp {

// Bad configuration or usage. what() is the full message ("configs/x.toml:12: key 'phold.remote':
// expected a number in [0, 1], got 1.5"). The CLI exits with code 2.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Config {
 public:
  // Reads and parses a TOML file (throws ConfigError naming the file and line).
  static Config load(const std::string& path);
  // A config from TOML text (tests); `origin` names it in messages.
  static Config parse(const std::string& text, const std::string& origin);

  Config(Config&&) noexcept;
  Config& operator=(Config&&) noexcept;
  ~Config();

  // "section.key=value": value parsed as a TOML value, a bare word taken as a string.
  // `origin` names the flag in messages ("--set", "--threads").
  void set(const std::string& assignment, const std::string& origin = "--set");

  // Typed reads of dotted keys ("phold.actors", "model"). Each marks the key as known and records
  // the effective value for listing(). Wrong type or out-of-range: ConfigError with file:line.
  std::int64_t get_int(std::string_view key, std::int64_t def, std::int64_t lo, std::int64_t hi);
  double get_double(std::string_view key, double def, double lo, double hi);
  // An integer in [lo, hi] that is a power of two.
  std::int64_t get_power_of_two(std::string_view key, std::int64_t def, std::int64_t lo,
                                std::int64_t hi);
  // A number in [lo, hi], or `word` (also when the key is absent, the default): nullopt.
  std::optional<double> get_double_or_word(std::string_view key, std::string_view word, double lo,
                                           double hi);
  bool get_bool(std::string_view key, bool def);
  std::string get_string(std::string_view key, std::string_view def,
                         std::vector<std::string_view> allowed = {});
  // A key with no default: missing is an error.
  std::string require_string(std::string_view key, std::vector<std::string_view> allowed = {});
  std::vector<std::int64_t> get_int_array(std::string_view key, std::vector<std::int64_t> def,
                                          std::size_t size, std::int64_t lo, std::int64_t hi);
  std::vector<double> get_double_array(std::string_view key, std::vector<double> def,
                                       std::size_t size, double lo, double hi);
  bool has(std::string_view key) const;

  // After every read: a key in the file or an override that nothing read is an error
  // (a misspelled key never becomes a silent default).
  void check_unknown() const;

  // Every effective value as TOML, sections in first-read order; defaults marked "# default".
  std::string listing() const;
  const std::string& path() const;

 private:
  Config();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads [run] and [kernel] into RunOptions.
RunOptions read_run_options(Config& config);

}  // namespace uavwarp
