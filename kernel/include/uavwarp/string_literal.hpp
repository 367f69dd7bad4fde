// String literals for the files the kernel and the models write (stats.json, a model's
// summary.json, the listing of `uavwarp validate`). One literal serves both formats: quotes,
// backslashes and control characters are escaped, and so is DEL, which TOML forbids raw, so the
// result is valid JSON (RFC 8259) and a valid TOML basic string.
#pragma once

#include <string>
#include <string_view>

namespace uavwarp {

// s between double quotes, escaped.
std::string string_literal(std::string_view s);

// v as a TOML float: the shortest text that reads back as v, with ".0" when it would otherwise
// read as an integer ("1.0", "0.1", "1e+300", "inf", "nan").
std::string float_literal(double v);

}  // namespace uavwarp
