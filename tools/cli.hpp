// The one command-line parser of every subcommand (run, validate, sweep, compare, view): CLI11,
// with uavwarp's wording for the mistakes people make most (an unknown option, a missing value,
// a missing argument), each naming the flag and pointing at the subcommand's --help.
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <stdexcept>
#include <string>

namespace uwcli {

// A bad command line: exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Parses argv (argv[0] is the subcommand's name) into app, which is named "uavwarp SUBCOMMAND".
// Returns nothing when the command is to run; 0 after printing the help; otherwise throws
// UsageError with the message, ending in
// "(see 'uavwarp SUBCOMMAND --help')".
std::optional<int> parse(CLI::App& app, int argc, char** argv);

// Throws UsageError naming the flag when a path option was given as the empty string.
void require_path(const std::string& value, const std::string& flag, const CLI::App& app);

// " (see 'uavwarp SUBCOMMAND --help')" for the app named "uavwarp SUBCOMMAND".
std::string see_help(const CLI::App& app);

}  // namespace uwcli
