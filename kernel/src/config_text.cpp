#include "config_text.hpp"

#include <charconv>
#include <cmath>
#include <sstream>
#include <type_traits>

#include "uavwarp/string_literal.hpp"

namespace uavwarp::detail {

namespace {

template <class T>
std::string format_number(T v) {
  if constexpr (std::is_floating_point_v<T>)
    return format_double(v);
  else
    return std::to_string(v);
}

template <class T>
std::string expectation_of(const char* what, T lo, T hi) {
  using L = std::numeric_limits<T>;
  constexpr T kLowest = L::has_infinity ? -L::infinity() : L::lowest();
  constexpr T kHighest = L::has_infinity ? L::infinity() : L::max();
  const bool open_lo = std::is_floating_point_v<T> && lo == T(kPositive);
  std::string w = what;
  if (lo == kLowest && hi == kHighest) return w;
  if (hi == kHighest) return w + (open_lo ? " > 0" : " >= " + format_number(lo));
  if (lo == kLowest) return w + " <= " + format_number(hi);
  return w + " in " + (open_lo ? "(0" : "[" + format_number(lo)) + ", " + format_number(hi) + "]";
}

}  // namespace

std::string format_double(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string render(const toml::value& v) {
  switch (v.type()) {
    case toml::value_t::boolean:
      return v.as_boolean() ? "true" : "false";
    case toml::value_t::integer:
      return std::to_string(v.as_integer());
    case toml::value_t::floating:
      return float_literal(v.as_floating());
    case toml::value_t::string:
      return string_literal(v.as_string().str);
    case toml::value_t::array: {
      std::string o = "[";
      for (const auto& e : v.as_array()) o += (o.size() > 1 ? ", " : "") + render(e);
      return o + "]";
    }
    default: {
      std::ostringstream os;
      os << v;
      return os.str();
    }
  }
}

std::string describe(const toml::value& v) {
  switch (v.type()) {
    case toml::value_t::boolean:
      return "a boolean " + render(v);
    case toml::value_t::integer:
      return "an integer " + render(v);
    case toml::value_t::floating:
      return "a floating-point number " + format_double(v.as_floating());
    case toml::value_t::string:
      return "a string " + render(v);
    case toml::value_t::array:
      return "an array";
    case toml::value_t::table:
      return "a table";
    default:
      return "a date/time";
  }
}

std::string expectation(const char* what, std::int64_t lo, std::int64_t hi) {
  return expectation_of(what, lo, hi);
}

std::string expectation(const char* what, double lo, double hi) {
  return expectation_of(what, lo, hi);
}

std::string quoted_list(const std::vector<std::string_view>& words) {
  std::string o;
  for (auto w : words) o += (o.empty() ? "" : ", ") + string_literal(w);
  return o;
}

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string_view::npos) return {};
  return std::string(s.substr(b, s.find_last_not_of(" \t") - b + 1));
}

std::string syntax_message(const std::string& origin, const toml::syntax_error& e) {
  std::string msg = e.what();
  const auto nl = msg.find('\n');
  std::string first = msg.substr(0, nl);
  std::string rest = nl == std::string::npos ? "" : msg.substr(nl);
  if (first.rfind("[error] ", 0) == 0) first.erase(0, 8);
  if (first.rfind("toml::", 0) == 0) {
    const auto colon = first.find(": ");
    first = colon == std::string::npos ? "" : first.substr(colon + 2);
  }
  first = trim(first);
  return origin + ":" + std::to_string(e.location().line()) + ": TOML syntax error" +
         (first.empty() ? "" : ": " + first) + rest;
}

}  // namespace uavwarp::detail
