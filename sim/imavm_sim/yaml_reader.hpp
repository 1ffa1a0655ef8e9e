#pragma once
/// @file yaml_reader.hpp
/// Strict reading of YAML input files (scenarios, parameter files, campaigns): every error is an
/// InputError naming file:line:column, the key path, what was found and what is allowed.

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>

#include "imavm/common.hpp"
#include "imavm_sim/input_error.hpp"

namespace imavm::sim {

using V2 = Vec2<double>;

/// Reads nodes of one file, reporting errors with file:line:column and the key path.
struct Reader {
  std::string file;

  std::string where(const YAML::Node& n) const {
    const YAML::Mark m = n.Mark();
    if (m.line < 0) return file + ": (from --set)";
    return file + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
  }
  [[noreturn]] void fail(const YAML::Node& n, const std::string& path, const std::string& msg) const {
    throw InputError(where(n) + ": " + (path.empty() ? std::string("(top level)") : path) + ": " + msg);
  }

  void map(const YAML::Node& n, const std::string& path, std::initializer_list<const char*> allowed) const {
    if (!n.IsMap()) fail(n, path, "expected a mapping");
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      if (std::find_if(allowed.begin(), allowed.end(), [&](const char* a) { return k == a; }) ==
          allowed.end()) {
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        fail(kv.first, join(path, k), "unknown key '" + k + "' (allowed: " + list + ")");
      }
    }
  }
  static std::string join(const std::string& a, const std::string& b) { return a.empty() ? b : a + "." + b; }

  double number(const YAML::Node& n, const std::string& path, double lo, double hi, bool lo_open,
                bool hi_open, const std::string& unit = "") const {
    if (!n.IsScalar()) fail(n, path, "expected a number");
    double v = 0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, path, "expected a number, got '" + n.Scalar() + "'");
    }
    const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    if (!ok) {
      std::ostringstream os;
      os << n.Scalar() << " is out of range (allowed: " << (lo_open ? "(" : "[") << lo << ", " << hi
         << (hi_open ? ")" : "]") << (unit.empty() ? "" : " " + unit) << ")";
      fail(n, path, os.str());
    }
    return v;
  }
  long integer(const YAML::Node& n, const std::string& path, long lo, long hi) const {
    const double v = number(n, path, double(lo), double(hi), false, false);
    if (v != std::floor(v)) fail(n, path, "expected an integer, got '" + n.Scalar() + "'");
    return long(v);
  }
  V2 vec2(const YAML::Node& n, const std::string& path, double bound = 1e4) const {
    if (!n.IsSequence() || n.size() != 2) fail(n, path, "expected [x, y] (two numbers)");
    return V2(number(n[0], path + "[0]", -bound, bound, false, false),
              number(n[1], path + "[1]", -bound, bound, false, false));
  }
  std::string text(const YAML::Node& n, const std::string& path) const {
    if (!n.IsScalar()) fail(n, path, "expected a string");
    return n.Scalar();
  }
  std::string choice(const YAML::Node& n, const std::string& path,
                     std::initializer_list<const char*> allowed) const {
    const std::string s = text(n, path);
    for (const char* a : allowed)
      if (s == a) return s;
    std::string list;
    for (const char* a : allowed) list += (list.empty() ? "" : " | ") + std::string(a);
    fail(n, path, "'" + s + "' is not allowed (allowed: " + list + ")");
  }
};

inline YAML::Node load_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read the file");
  try {
    return YAML::Load(in);
  } catch (const YAML::ParserException& e) {
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) +
                     ": malformed YAML: " + e.msg);
  }
}

}  // namespace imavm::sim
