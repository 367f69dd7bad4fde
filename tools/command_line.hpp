// The one command-line parser of every subcommand (run, validate, sweep, compare, view): CLI11,
// with uavwarp's wording for the mistakes people make most (an unknown option, a missing value,
// a missing argument), each naming the flag and pointing at the subcommand's --help.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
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

// PREFIX/share/uavwarp for an installed program (PREFIX/bin/NAME), where `cmake --install` puts
// the viewer's assets and compare's plotting script.
std::filesystem::path installed_data_dir();

// `built_in` when it exists (this build's source tree), else the same relative path under
// installed_data_dir().
std::filesystem::path data_path(const std::filesystem::path& built_in,
                                const std::filesystem::path& relative);

}  // namespace uwcli
