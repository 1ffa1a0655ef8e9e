#pragma once
/// @file yaml_reader.hpp
/// Strict reading of YAML input files (scenarios, parameter files, campaigns): every error is an
/// InputError naming file:line:column, the key path, what was found and what is allowed.

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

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

/// Limits of every YAML input file.
struct YamlLimits {
  std::uintmax_t max_bytes = 4u << 20;  ///< file size [bytes] (4 MiB: a scenario is a few kB)
  std::size_t max_nodes = 200000;       ///< nodes visited with aliases expanded (a scenario: < 10^4)
  int max_depth = 64;                   ///< nesting
};

namespace detail {
inline std::string mark_of(const std::string& file, const YAML::Mark& m) {
  return file + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
}
/// Counts the parser's events and stops it past a budget. yaml-cpp 0.7 can loop on some malformed
/// input (a 283-byte file found by the loader's fuzzer made it allocate nodes without end), so the
/// file is parsed once with this handler, which builds nothing, before it is loaded.
class EventBudget : public YAML::EventHandler {
 public:
  EventBudget(const std::string& file, std::size_t budget) : file_(file), left_(budget) {}
  void OnDocumentStart(const YAML::Mark& m) override { spend(m); }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t) override { spend(m); }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t) override { spend(m); }
  void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t, const std::string&) override {
    spend(m);
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    spend(m);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    spend(m);
  }
  void OnMapEnd() override {}

 private:
  void spend(const YAML::Mark& m) {
    if (left_-- == 0)
      throw InputError(mark_of(file_, m) +
                       ": more YAML events than a scenario can hold (the parser did not " +
                       "converge on this input: malformed YAML)");
  }
  std::string file_;
  std::size_t left_;
};

/// Walks the tree with aliases expanded: keys must be scalars and unique within their mapping,
/// nesting and the expanded size stay within the limits.
inline void check_tree(const std::string& file, const YAML::Node& n, int depth, std::size_t& visited,
                       const YamlLimits& lim) {
  if (++visited > lim.max_nodes)
    throw InputError(mark_of(file, n.Mark()) + ": more than " + std::to_string(lim.max_nodes) +
                     " YAML nodes with aliases expanded (an alias bomb, or not a scenario)");
  if (depth > lim.max_depth)
    throw InputError(mark_of(file, n.Mark()) + ": nested deeper than " + std::to_string(lim.max_depth) +
                     " levels");
  if (n.IsSequence()) {
    for (const auto& e : n) check_tree(file, e, depth + 1, visited, lim);
  } else if (n.IsMap()) {
    std::vector<std::pair<std::string, YAML::Mark>> seen;
    for (const auto& kv : n) {
      if (!kv.first.IsScalar())
        throw InputError(mark_of(file, kv.first.Mark()) + ": a key must be a plain name, not a " +
                         (kv.first.IsMap()        ? "mapping"
                          : kv.first.IsSequence() ? "list"
                                                  : "null"));
      const std::string& k = kv.first.Scalar();
      for (const auto& [name, mark] : seen)
        if (name == k)
          throw InputError(mark_of(file, kv.first.Mark()) + ": duplicate key '" + k + "' (first at line " +
                           std::to_string(mark.line + 1) + ")");
      seen.emplace_back(k, kv.first.Mark());
      check_tree(file, kv.second, depth + 1, visited, lim);
    }
  }
}
}  // namespace detail

/// Reads one YAML document from `path`: a regular file of at most max_bytes, one document, keys
/// unique plain names, bounded nesting and alias expansion. Every failure is an InputError with
/// file:line:column.
inline YAML::Node load_file(const std::string& path, const YamlLimits& lim = {}) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) throw InputError(path + ": no such file");
  if (!std::filesystem::is_regular_file(st))
    throw InputError(
        path + ": not a regular file (" +
        std::string(std::filesystem::is_directory(st) ? "a directory" : "a device, FIFO or socket") +
        "); give a YAML file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path + ": cannot read the file (" + ec.message() + ")");
  if (size > lim.max_bytes)
    throw InputError(path + ": " + std::to_string(size) +
                     " bytes is too large for a YAML input (allowed: at most " +
                     std::to_string(lim.max_bytes) + " bytes)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read the file");
  std::string text(static_cast<std::size_t>(size), '\0');
  in.read(text.data(), std::streamsize(size));
  if (!in && !in.eof()) throw InputError(path + ": cannot read the file");
  text.resize(static_cast<std::size_t>(in.gcount()));
  std::vector<YAML::Node> docs;
  try {
    {
      std::istringstream probe(text);
      YAML::Parser parser(probe);
      detail::EventBudget budget(path, lim.max_nodes);
      while (parser.HandleNextDocument(budget)) {
      }
    }
    docs = YAML::LoadAll(text);
  } catch (const YAML::Exception& e) {
    throw InputError(detail::mark_of(path, e.mark) + ": malformed YAML: " + e.msg);
  }
  if (docs.size() > 1)
    throw InputError(detail::mark_of(path, docs[1].Mark()) +
                     ": a second YAML document ('---'); the file must hold exactly one");
  if (docs.empty()) return YAML::Node();
  std::size_t visited = 0;
  detail::check_tree(path, docs[0], 0, visited, lim);
  return docs[0];
}

}  // namespace imavm::sim
