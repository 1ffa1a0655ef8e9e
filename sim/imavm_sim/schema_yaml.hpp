#pragma once
/// @file schema_yaml.hpp
/// The field visitors of param_schema.hpp over YAML: a block's fields read from a mapping (each
/// value checked at its own file:line:column against its bounds) and written into one. The
/// parameter groups (sim_params.cpp) and the scenario's blocks (scenario.cpp) both use them.

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "imavm/param_schema.hpp"
#include "imavm_sim/sim_params.hpp"
#include "imavm_sim/yaml_reader.hpp"

namespace imavm::sim::schema_yaml {

template <std::size_t N>
std::string names_text(ChoiceNames<N> names) {
  std::string s;
  for (std::size_t k = 0; k < N; ++k) s += (k ? " | " : "") + std::string(names[k]);
  return s;
}

/// The visitor that writes a block's fields into a YAML mapping.
class NodeWriter : public IgnoreFields {
 public:
  explicit NodeWriter(YAML::Node n) : n_(n) {}
  template <typename T>
  void number(const char* name, const T& value, const char*, Bounds, const char*, Stage = kPaperPipeline) {
    n_[name] = value;
  }
  void flag(const char* name, const bool& value, const char*, Stage = kPaperPipeline) { n_[name] = value; }
  template <typename E, std::size_t N>
  void choice(const char* name, const E& value, ChoiceNames<N> names, const char*, Stage = kPaperPipeline) {
    n_[name] = names[std::size_t(value)];
  }

 private:
  YAML::Node n_;
};

/// The visitor that reads a block's fields from a YAML mapping, each checked at its own line.
class NodeReader : public IgnoreFields {
 public:
  NodeReader(const Reader& r, const YAML::Node& n, const std::string& path) : r_(r), n_(n), path_(path) {}
  template <typename T>
  void number(const char* name, T& value, const char* unit, Bounds b, const char*, Stage = kPaperPipeline) {
    known_.push_back(name);
    const YAML::Node x = n_[name];
    if (!x) return;
    const std::string p = Reader::join(path_, name);
    const double v = r_.number(x, p, b.lo, b.hi, b.lo_open, b.hi_open, unit);
    if constexpr (std::is_integral_v<T>) {
      if (v != std::floor(v)) r_.fail(x, p, "expected an integer, got '" + x.Scalar() + "'");
    }
    value = static_cast<T>(v);
  }
  void flag(const char* name, bool& value, const char*, Stage = kPaperPipeline) {
    known_.push_back(name);
    const YAML::Node x = n_[name];
    if (!x) return;
    const std::string p = Reader::join(path_, name);
    const std::string t = x.IsScalar() ? x.Scalar() : std::string();
    if (t == "true") {
      value = true;
    } else if (t == "false") {
      value = false;
    } else {
      r_.fail(x, p, "expected true or false" + (t.empty() ? std::string() : ", got '" + t + "'"));
    }
  }
  template <typename E, std::size_t N>
  void choice(const char* name, E& value, ChoiceNames<N> names, const char*, Stage = kPaperPipeline) {
    known_.push_back(name);
    const YAML::Node x = n_[name];
    if (!x) return;
    const std::string p = Reader::join(path_, name);
    const std::string t = x.IsScalar() ? x.Scalar() : std::string();
    for (std::size_t k = 0; k < N; ++k)
      if (t == names[k]) {
        value = static_cast<E>(k);
        return;
      }
    r_.fail(x, p, "'" + t + "' is not allowed (allowed: " + names_text(names) + ")");
  }

  /// Every key of the mapping is a field of the block; `group` non-empty: a parameter group's
  /// (the message points at config/params/default.yaml).
  void check_keys(const std::string& group) const {
    for (const auto& kv : n_) {
      const std::string k = kv.first.as<std::string>();
      if (std::find(known_.begin(), known_.end(), k) != known_.end()) continue;
      std::string list;
      for (const auto& a : known_) list += (list.empty() ? "" : ", ") + a;
      if (group.empty())
        r_.fail(kv.first, Reader::join(path_, k), "unknown key '" + k + "' (allowed: " + list + ")");
      r_.fail(kv.first, Reader::join(path_, k),
              "unknown parameter '" + group + "." + k + "' (allowed: " + list +
                  "; see config/params/default.yaml)");
    }
  }

 private:
  const Reader& r_;
  const YAML::Node& n_;
  std::string path_;
  std::vector<std::string> known_;
};

/// A relation that fails is reported at the key in the last source that sets it.
struct RelationChecker : IgnoreFields {
  const std::vector<ParamSource>& sources;
  const char* group_name = "";
  void locate_and_fail(const char* key, const char* rule) const {
    for (auto it = sources.rbegin(); it != sources.rend(); ++it) {
      const YAML::Node g = it->node.IsMap() ? it->node[group_name] : YAML::Node();
      if (!g || !g.IsMap()) continue;
      const std::string gp = Reader::join(it->path, group_name);
      if (const YAML::Node x = g[key]) {
        const std::string v = x.IsScalar() ? x.Scalar() : std::string("this value");
        it->reader->fail(x, Reader::join(gp, key), v + " is out of range (allowed: " + rule + ")");
      }
      it->reader->fail(g, gp,
                       "the values given break " + std::string(rule) + " (" + key + " is not set here)");
    }
    const ParamSource& last = sources.back();
    last.reader->fail(last.node, last.path,
                      std::string(group_name) + "." + key + ": the values given break " + rule);
  }
  void require(bool ok, const char* key, const char* rule) const {
    if (!ok) locate_and_fail(key, rule);
  }
  template <class P>
  void group(const char* name, const P& block, const char*) {
    group_name = name;
    P::fields(block, *this);
  }
};

/// Reads a block's fields from the mapping `n` at `path`, rejecting keys it does not declare.
template <class Block, class Fields>
void read_block(const Reader& r, const YAML::Node& n, const std::string& path, Block& b, Fields fields) {
  if (!n.IsMap()) r.fail(n, path, "expected a mapping");
  NodeReader nr(r, n, path);
  fields(b, nr);
  nr.check_keys("");
}

/// The block's fields as a YAML mapping.
template <class Block, class Fields>
YAML::Node write_block(const Block& b, Fields fields) {
  YAML::Node n(YAML::NodeType::Map);
  NodeWriter w(n);
  fields(b, w);
  return n;
}

}  // namespace imavm::sim::schema_yaml
