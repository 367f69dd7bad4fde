// Configuration values as text: how a TOML value is written in the listing and named in a
// message, the range a message says a key must lie in, and toml11's syntax errors reworded to
// name the file and line first, like every other configuration error. Used by config.cpp and
// read_run_options.cpp.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <toml.hpp>
#include <vector>

namespace uavwarp::detail {

// A lower bound of denorm_min means "strictly positive"; messages show it as an open interval.
inline constexpr double kPositive = std::numeric_limits<double>::denorm_min();

// Shortest text that reads back as the same double ("0.1", "1e+300", "inf").
std::string format_double(double v);
// v as TOML, as the listing writes it.
std::string render(const toml::value& v);
// v with its type, for "got ..." in messages: "an integer 3", "a string \"x\"", "a table".
std::string describe(const toml::value& v);
// "an integer in [1, 64]", "a number >= 0", "a number in (0, 1e+300]"; a bound at the type's
// limit (or infinity) is left out.
std::string expectation(const char* what, std::int64_t lo, std::int64_t hi);
std::string expectation(const char* what, double lo, double hi);
// "\"a\", \"b\", \"c\"".
std::string quoted_list(const std::vector<std::string_view>& words);
// s without leading and trailing blanks and tabs.
std::string trim(std::string_view s);
// "[error] toml::parse_x: what\n --> f\n ..." becomes "ORIGIN:LINE: TOML syntax error: what\n ...".
std::string syntax_message(const std::string& origin, const toml::syntax_error& e);

}  // namespace uavwarp::detail
