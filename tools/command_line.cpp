#include "command_line.hpp"

#include <cstdio>
#include <string_view>

namespace uwcli {
namespace {

bool ends_with(std::string_view s, std::string_view tail) {
  return s.size() >= tail.size() && s.substr(s.size() - tail.size()) == tail;
}

// CLI11's message, in the words the rest of uavwarp uses (and its tests and users rely on).
std::string describe(const CLI::ParseError& e, const CLI::App& app) {
  const std::string msg = e.what();
  if (dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr) {
    const auto rest = app.remaining();
    if (!rest.empty()) {
      const std::string& x = rest.front();
      return (x.size() > 1 && x[0] == '-' ? "unknown option '" : "unexpected argument '") + x + "'";
    }
  }
  // "--reps: 1 required TEXT missing": the option was last on the line.
  if (dynamic_cast<const CLI::ArgumentMismatch*>(&e) != nullptr && ends_with(msg, " missing")) {
    if (const auto colon = msg.find(':'); colon != std::string::npos)
      return "option '" + msg.substr(0, colon) + "' needs a value";
  }
  if (dynamic_cast<const CLI::RequiredError*>(&e) != nullptr && ends_with(msg, " is required"))
    return "missing " + msg.substr(0, msg.size() - std::string_view(" is required").size());
  return msg;
}

}  // namespace

std::string see_help(const CLI::App& app) {
  return " (see '" + app.get_name() + " --help')";
}

std::optional<int> parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    throw UsageError(describe(e, app) + see_help(app));
  }
  return std::nullopt;
}

void require_path(const std::string& value, const std::string& flag, const CLI::App& app) {
  if (value.empty())
    throw UsageError("option '" + flag + "' needs a non-empty path" + see_help(app));
}

std::filesystem::path installed_data_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  return exe.parent_path().parent_path() / "share" / "uavwarp";
}

std::filesystem::path data_path(const std::filesystem::path& built_in,
                                const std::filesystem::path& relative) {
  std::error_code ec;
  if (std::filesystem::exists(built_in, ec)) return built_in;
  const auto installed = installed_data_dir() / relative;
  return std::filesystem::exists(installed, ec) ? installed : built_in;
}

}  // namespace uwcli
