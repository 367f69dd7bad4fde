// Config itself: a file's keys and the command line's overrides, read by type and range, checked
// for keys nothing read, and listed. How values and ranges are written in messages is in
// config_text.cpp; which keys the kernel reads, in read_run_options.cpp.
#include "uavwarp/config.hpp"
#include "uavwarp/string_literal.hpp"

#include "config_text.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>
#include <toml.hpp>
#include <tuple>

namespace uavwarp {

namespace {

using detail::describe;
using detail::expectation;
using detail::format_double;
using detail::quoted_list;
using detail::render;
using detail::syntax_message;
using detail::trim;

bool bare_key_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
}

// "key", "section.key" or "section.subsection.key" (as [kernel.tuning]).
bool valid_key(std::string_view key) {
  auto part_ok = [](std::string_view p) {
    return !p.empty() && std::all_of(p.begin(), p.end(), bare_key_char);
  };
  for (int parts = 1; parts <= 3; ++parts) {
    const auto dot = key.find('.');
    if (dot == std::string_view::npos) return part_ok(key);
    if (!part_ok(key.substr(0, dot))) return false;
    key.remove_prefix(dot + 1);
  }
  return false;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

struct Config::Impl {
  struct Entry {
    toml::value value;
    std::string where;  // message prefix: "FILE:LINE" or the override as typed
    bool from_file = true;
    std::uint32_t line = 0, column = 0;
    std::size_t override_seq = 0;  // order among overrides, for check_unknown
    bool used = false;
  };
  struct Effective {
    std::string key;
    toml::value value;
    bool is_default;
  };

  std::string path;
  std::map<std::string, Entry, std::less<>> entries;
  std::vector<Effective> effective;  // first-read order
  std::size_t overrides = 0;

  std::string where_in_file(const toml::value& v) const {
    return path + ":" + std::to_string(v.location().line());
  }

  void add_from_file(const std::string& key, const toml::value& v) {
    Entry e{v, where_in_file(v), true, v.location().line(), v.location().column(), 0, false};
    entries.insert_or_assign(key, std::move(e));
  }

  // Keys of [section] and of [section.subsection] tables; anything deeper is an error.
  void flatten(const toml::value& root) {
    const toml::value* nested = nullptr;  // the first by line: tables iterate in no fixed order
    std::string nested_key;
    const auto add = [&](const std::string& key, const toml::value& v, bool deepest) {
      if (!v.is_table()) {
        add_from_file(key, v);
        return true;
      }
      if (deepest && (!nested || v.location().line() < nested->location().line())) {
        nested = &v;
        nested_key = key;
      }
      return false;
    };
    for (const auto& [name, v] : root.as_table()) {
      if (add(name, v, false)) continue;
      for (const auto& [sub, sv] : v.as_table()) {
        if (add(name + "." + sub, sv, false)) continue;
        for (const auto& [k, kv] : sv.as_table()) add(name + "." + sub + "." + k, kv, true);
      }
    }
    if (nested)
      throw ConfigError(where_in_file(*nested) + ": key '" + nested_key +
                        "': nested tables are not supported (at most [section.subsection])");
  }

  // Marks the key as read. A "section.key" whose section is a plain value is an error: the
  // read would otherwise silently fall back to its default.
  Entry* find(std::string_view key) {
    for (auto dot = key.find('.'); dot != std::string_view::npos; dot = key.find('.', dot + 1)) {
      if (auto s = entries.find(key.substr(0, dot)); s != entries.end()) {
        const std::string section(key.substr(0, dot));
        throw ConfigError(s->second.where + ": key '" + section + "': expected a [" + section +
                          "] section (a table), got " + describe(s->second.value));
      }
    }
    auto it = entries.find(key);
    if (it == entries.end()) return nullptr;
    it->second.used = true;
    return &it->second;
  }

  void record(std::string_view key, toml::value v, bool is_default) {
    for (auto& e : effective) {
      if (e.key == key) {
        e.value = std::move(v);
        e.is_default = is_default;
        return;
      }
    }
    effective.push_back({std::string(key), std::move(v), is_default});
  }

  [[noreturn]] static void fail(const Entry& e, std::string_view key, const std::string& what) {
    throw ConfigError(e.where + ": key '" + std::string(key) + "': " + what);
  }

  std::string element_where(const Entry& e, const toml::value& element) const {
    return e.from_file ? where_in_file(element) : e.where;
  }

  static std::int64_t to_int(std::string_view key, const toml::value& v, const std::string& where,
                             std::int64_t lo, std::int64_t hi) {
    const std::string prefix = where + ": key '" + std::string(key) + "': ";
    if (!v.is_integer()) throw ConfigError(prefix + "expected an integer, got " + describe(v));
    const std::int64_t x = v.as_integer();
    if (x < lo || x > hi)
      throw ConfigError(prefix + "expected " + expectation("an integer", lo, hi) + ", got " +
                        std::to_string(x));
    return x;
  }

  static double to_double(std::string_view key, const toml::value& v, const std::string& where,
                          double lo, double hi) {
    const std::string prefix = where + ": key '" + std::string(key) + "': ";
    double x;
    if (v.is_integer())
      x = static_cast<double>(v.as_integer());
    else if (v.is_floating())
      x = v.as_floating();
    else
      throw ConfigError(prefix + "expected a number, got " + describe(v));
    if (!(x >= lo && x <= hi))  // written so that nan is rejected too
      throw ConfigError(prefix + "expected " + expectation("a number", lo, hi) + ", got " +
                        format_double(x));
    return x;
  }

  const toml::array& to_array(const Entry& e, std::string_view key, std::size_t size,
                              const char* element) const {
    if (!e.value.is_array()) {
      const std::string n = size ? std::to_string(size) + " " : "";
      fail(e, key, "expected an array of " + n + element + ", got " + describe(e.value));
    }
    const auto& a = e.value.as_array();
    if (size != 0 && a.size() != size)
      fail(e, key,
           "expected an array of " + std::to_string(size) + " " + element + ", got " +
               std::to_string(a.size()) + " elements");
    return a;
  }
};

Config::Config() : impl_(std::make_unique<Impl>()) {}
Config::Config(Config&&) noexcept = default;
Config& Config::operator=(Config&&) noexcept = default;
Config::~Config() = default;

Config Config::parse(const std::string& text, const std::string& origin) {
  Config c;
  c.impl_->path = origin;
  std::istringstream is(text);
  toml::value root;
  try {
    root = toml::parse(is, origin);
  } catch (const toml::syntax_error& e) {
    throw ConfigError(syntax_message(origin, e));
  } catch (const std::exception& e) {
    throw ConfigError(origin + ": " + e.what());
  }
  c.impl_->flatten(root);
  return c;
}

Config Config::load(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw ConfigError(path + ": cannot open: " + std::strerror(errno));
  std::string text;
  char buf[65536];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
  const bool failed = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (failed) throw ConfigError(path + ": cannot read: " + std::strerror(err));
  return parse(text, path);
}

void Config::set(const std::string& assignment, const std::string& origin) {
  const auto eq = assignment.find('=');
  const std::string value_text = eq == std::string::npos ? "" : trim(assignment.substr(eq + 1));
  // "--set key=value" is shown whole; a dedicated flag is shown as the user typed it.
  const std::string where = origin == "--set" || eq == std::string::npos
                                ? origin + " " + assignment
                                : origin + " " + value_text;
  if (eq == std::string::npos)
    throw ConfigError(where + ": expected key=value (e.g. phold.remote=0.5)");
  const std::string key = trim(assignment.substr(0, eq));
  if (!valid_key(key))
    throw ConfigError(where + ": malformed key '" + key +
                      "' (expected 'key', 'section.key' or 'section.subsection.key')");

  toml::value v = value_text;
  try {
    std::istringstream is("x = " + value_text);
    const toml::value doc = toml::parse(is, origin);
    if (doc.as_table().size() == 1 && doc.as_table().count("x") == 1) v = doc.as_table().at("x");
  } catch (const std::exception&) {
    // Not a TOML value: taken as a bare word, so "--set uav.strategy=team" works unquoted.
  }
  if (v.is_table())
    throw ConfigError(where + ": key '" + key + "': a value cannot be a table; set section keys " +
                      "one at a time (--set section.key=value)");
  impl_->entries.insert_or_assign(key, Impl::Entry{v, where, false, 0, 0, ++impl_->overrides});
}

std::int64_t Config::get_int(std::string_view key, std::int64_t def, std::int64_t lo,
                             std::int64_t hi) {
  const Impl::Entry* e = impl_->find(key);
  const std::int64_t x = e ? impl_->to_int(key, e->value, e->where, lo, hi) : def;
  impl_->record(key, toml::value(x), e == nullptr);
  return x;
}

std::int64_t Config::get_power_of_two(std::string_view key, std::int64_t def, std::int64_t lo,
                                      std::int64_t hi) {
  const std::int64_t x = get_int(key, def, lo, hi);
  // Only a value given is checked: a default is the kernel's own, not the user's mistake.
  if (x <= 0 || (x & (x - 1)) != 0)
    if (const auto it = impl_->entries.find(key); it != impl_->entries.end())
      Impl::fail(it->second, key, "expected a power of two, got " + std::to_string(x));
  return x;
}

double Config::get_double(std::string_view key, double def, double lo, double hi) {
  const Impl::Entry* e = impl_->find(key);
  const double x = e ? impl_->to_double(key, e->value, e->where, lo, hi) : def;
  impl_->record(key, toml::value(x), e == nullptr);
  return x;
}

std::optional<double> Config::get_double_or_word(std::string_view key, std::string_view word,
                                                 double lo, double hi) {
  const Impl::Entry* e = impl_->find(key);
  if (!e || (e->value.is_string() && e->value.as_string().str == word)) {
    impl_->record(key, toml::value(std::string(word)), e == nullptr);
    return std::nullopt;
  }
  if (!e->value.is_integer() && !e->value.is_floating())
    Impl::fail(*e, key,
               "expected \"" + std::string(word) + "\" or " + expectation("a number", lo, hi) +
                   ", got " + describe(e->value));
  const double x = impl_->to_double(key, e->value, e->where, lo, hi);
  impl_->record(key, toml::value(x), false);
  return x;
}

bool Config::get_bool(std::string_view key, bool def) {
  const Impl::Entry* e = impl_->find(key);
  if (e && !e->value.is_boolean())
    Impl::fail(*e, key, "expected a boolean (true or false), got " + describe(e->value));
  const bool x = e ? e->value.as_boolean() : def;
  impl_->record(key, toml::value(x), e == nullptr);
  return x;
}

std::string Config::get_string(std::string_view key, std::string_view def,
                               std::vector<std::string_view> allowed) {
  const Impl::Entry* e = impl_->find(key);
  std::string x(def);
  if (e) {
    const std::string expected = allowed.empty() ? "a string" : "one of " + quoted_list(allowed);
    if (!e->value.is_string())
      Impl::fail(*e, key, "expected " + expected + ", got " + describe(e->value));
    x = e->value.as_string().str;
    if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), x) == allowed.end())
      Impl::fail(*e, key, "expected " + expected + ", got " + string_literal(x));
  }
  impl_->record(key, toml::value(x), e == nullptr);
  return x;
}

std::string Config::require_string(std::string_view key, std::vector<std::string_view> allowed) {
  if (impl_->find(key) == nullptr) {
    throw ConfigError(impl_->path + ": missing key '" + std::string(key) + "'" +
                      (allowed.empty() ? "" : " (one of " + quoted_list(allowed) + ")"));
  }
  return get_string(key, "", std::move(allowed));
}

std::vector<std::int64_t> Config::get_int_array(std::string_view key, std::vector<std::int64_t> def,
                                                std::size_t size, std::int64_t lo,
                                                std::int64_t hi) {
  const Impl::Entry* e = impl_->find(key);
  std::vector<std::int64_t> x = std::move(def);
  if (e) {
    x.clear();
    const auto& a = impl_->to_array(*e, key, size, "integers");
    for (std::size_t i = 0; i < a.size(); ++i)
      x.push_back(impl_->to_int(std::string(key) + "[" + std::to_string(i) + "]", a[i],
                                impl_->element_where(*e, a[i]), lo, hi));
  }
  toml::array out(x.begin(), x.end());
  impl_->record(key, toml::value(std::move(out)), e == nullptr);
  return x;
}

std::vector<double> Config::get_double_array(std::string_view key, std::vector<double> def,
                                             std::size_t size, double lo, double hi) {
  const Impl::Entry* e = impl_->find(key);
  std::vector<double> x = std::move(def);
  if (e) {
    x.clear();
    const auto& a = impl_->to_array(*e, key, size, "numbers");
    for (std::size_t i = 0; i < a.size(); ++i)
      x.push_back(impl_->to_double(std::string(key) + "[" + std::to_string(i) + "]", a[i],
                                   impl_->element_where(*e, a[i]), lo, hi));
  }
  toml::array out(x.begin(), x.end());
  impl_->record(key, toml::value(std::move(out)), e == nullptr);
  return x;
}

bool Config::has(std::string_view key) const {
  return impl_->entries.count(key) != 0;
}

void Config::check_unknown() const {
  std::vector<std::pair<std::string, const Impl::Entry*>> unknown;
  for (const auto& [key, e] : impl_->entries)
    if (!e.used) unknown.emplace_back(key, &e);
  if (unknown.empty()) return;
  // File keys by position, then overrides in the order given.
  std::sort(unknown.begin(), unknown.end(), [](const auto& a, const auto& b) {
    const auto rank = [](const Impl::Entry& e) {
      return std::tuple(!e.from_file, e.line, e.column, e.override_seq);
    };
    return rank(*a.second) < rank(*b.second);
  });
  std::string msg;
  for (const auto& [key, e] : unknown) {
    if (!msg.empty()) msg += "\n";
    msg += e->where + ": unknown key '" + key + "'";
    const Impl::Effective* best = nullptr;
    std::size_t best_d = 3;  // suggest only near misses
    for (const auto& known : impl_->effective) {
      const std::size_t d = edit_distance(key, known.key);
      if (d < best_d) best_d = d, best = &known;
    }
    if (best) msg += " (did you mean '" + best->key + "'?)";
  }
  throw ConfigError(msg);
}

std::string Config::listing() const {
  const auto line = [](const Impl::Effective& e, std::string_view name) {
    return std::string(name) + " = " + render(e.value) + (e.is_default ? "  # default" : "") + "\n";
  };
  // TOML puts top-level keys before the first [section] header, whatever the read order.
  std::string out;
  std::vector<std::string> sections;
  // A key's section is everything before its last dot ("kernel.tuning" for
  // "kernel.tuning.burst").
  const auto section_of = [](const std::string& key) {
    const auto dot = key.rfind('.');
    return dot == std::string::npos ? std::string() : key.substr(0, dot);
  };
  for (const auto& e : impl_->effective) {
    const std::string s = section_of(e.key);
    if (s.empty()) {
      out += line(e, e.key);
      continue;
    }
    if (std::find(sections.begin(), sections.end(), s) == sections.end()) sections.push_back(s);
  }
  for (const auto& s : sections) {
    out += (out.empty() ? "[" : "\n[") + s + "]\n";
    for (const auto& e : impl_->effective)
      if (section_of(e.key) == s) out += line(e, std::string_view(e.key).substr(s.size() + 1));
  }
  return out;
}

const std::string& Config::path() const {
  return impl_->path;
}

}  // namespace uavwarp
