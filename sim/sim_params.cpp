#include "imavm_sim/sim_params.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "imavm_sim/scenario.hpp"
#include "imavm_sim/schema_yaml.hpp"

namespace imavm::sim {

void SimParams::link() {
  // one knob per paper symbol: rho_0 of Eqs. (15) and (21) is the field's
  leader.modulation.rho_0 = leader.field.rho_0;
}

const std::vector<SimParams::StageSetting>& SimParams::stage_settings() {
  using P = SimParams;
  static const std::vector<StageSetting> list = {
      // the lead replaces the internal model of Eq. (45)
      {"smith", "k_assist", [](const P& p) { return p.leader.strategy.has(Stage::force_lead); },
       [](const P& p) { return p.smith.k_assist == 0.0; }, [](P& p) { p.smith.k_assist = 0.0; },
       "the force_lead stage sets it to 0 (the lead along the slave's filter replaces the predictor's "
       "model)"},
      {"smith", "k_escape", [](const P& p) { return p.leader.strategy.has(Stage::force_lead); },
       [](const P& p) { return p.smith.k_escape == 0.0; }, [](P& p) { p.smith.k_escape = 0.0; },
       "the force_lead stage sets it to 0 (the lead along the slave's filter replaces the predictor's "
       "model)"},
      {"lead", "share", [](const P& p) { return !p.leader.strategy.has(Stage::force_lead); },
       [](const P& p) { return p.lead.share == 0.0; }, [](P& p) { p.lead.share = 0.0; },
       "without the force_lead stage there is no lead: it is 0"},
      // without the passivity layer the port has the paper's damping injection (46)-(47) alone
      {"damping", "passivity_control",
       [](const P& p) { return !p.leader.strategy.has(Stage::passivity_layer); },
       [](const P& p) { return p.damping.passivity_control == PassivityControl::off; },
       [](P& p) { p.damping.passivity_control = PassivityControl::off; },
       "without the passivity_layer stage it is off (Eqs. (46)-(47) alone)"},
      {"damping", "force_scale",
       [](const P& p) { return !p.leader.strategy.has(Stage::force_scaled_damping); },
       [](const P& p) { return p.damping.force_scale == 0.0; }, [](P& p) { p.damping.force_scale = 0.0; },
       "without the force_scaled_damping stage it is 0 (Eq. (47) as printed)"},
  };
  return list;
}

void SimParams::finalize() {
  link();
  // the master's stages
  for (const StageSetting& st : stage_settings())
    if (st.applies(*this)) st.set(*this);
  // every robot runs the leader's shared blocks (strategy, field, linking, modulation, formation,
  // safety filter, period, APF gain, capacities), in one assignment
  static_cast<SharedControlParams<double>&>(follower) = leader;
  follower.tracker = tracker;
  leader.validate();
  tracker.validate();
  teleop.validate();
  master.validate();
  lead.validate();
  smith.validate();
  damping.validate();
  hand.validate();
}

namespace {

using schema_yaml::names_text;
using schema_yaml::NodeReader;
using schema_yaml::NodeWriter;
using schema_yaml::RelationChecker;

/// The shortest of %.10g .. %.17g that reads back as x, so that a file written from the defaults
/// loads as the defaults.
std::string number_text(double x) {
  char v[32];
  for (int digits = 10; digits <= 17; ++digits) {
    std::snprintf(v, sizeof v, "%.*g", digits, x);
    if (std::strtod(v, nullptr) == x) break;
  }
  return v;
}

std::string stage_text(Stage s) { return s == kPaperPipeline ? std::string() : stage_name(s); }

/// One row per user-facing field of a block: the visitor behind the YAML text and the docs page.
struct Row {
  std::string key, value, unit, allowed, stage, doc;
};

class RowCollector : public IgnoreFields {
 public:
  explicit RowCollector(std::vector<Row>& rows) : rows_(rows) {}
  template <typename T>
  void number(const char* name, const T& value, const char* unit, Bounds b, const char* doc,
              Stage st = kPaperPipeline) {
    std::string allowed = b.text();
    if constexpr (std::is_integral_v<T>) allowed = "integer in " + allowed;
    rows_.push_back({name, number_text(double(value)), unit, allowed, stage_text(st), doc});
  }
  void flag(const char* name, const bool& value, const char* doc, Stage st = kPaperPipeline) {
    rows_.push_back({name, value ? "true" : "false", "", "true | false", stage_text(st), doc});
  }
  template <typename E, std::size_t N>
  void choice(const char* name, const E& value, ChoiceNames<N> names, const char* doc,
              Stage st = kPaperPipeline) {
    rows_.push_back({name, names[std::size_t(value)], "", names_text(names), stage_text(st), doc});
  }
  /// A relation is part of the allowed values of the key it names.
  void require(bool, const char* name, const char* rule) {
    for (Row& r : rows_)
      if (r.key == name) r.allowed += "; " + std::string(rule);
  }

 private:
  std::vector<Row>& rows_;
};

struct Group {
  std::string name, doc;
  std::vector<Row> rows;
};

struct GroupCollector {
  std::vector<Group> out;
  template <class P>
  void group(const char* name, const P& block, const char* doc) {
    out.push_back({name, doc, {}});
    RowCollector rc(out.back().rows);
    P::fields(block, rc);
  }
};

std::vector<Group> collect(const SimParams& s) {
  GroupCollector v;
  SimParams::groups(s, v);
  return v.out;
}

/// Reads each group's mapping with a NodeReader.
struct GroupReader {
  const Reader& r;
  const YAML::Node& n;
  const std::string& path;
  std::vector<std::string> names{};
  template <class P>
  void group(const char* name, P& block, const char*) {
    names.push_back(name);
    const YAML::Node g = n[name];
    if (!g) return;
    const std::string p = Reader::join(path, name);
    if (!g.IsMap())
      r.fail(g, p, "expected a mapping of the group's parameters (see config/params/default.yaml)");
    NodeReader nr(r, g, p);
    P::fields(block, nr);
    nr.check_keys(name);
  }
};

/// Writes each group's mapping with a NodeWriter.
struct GroupWriter {
  YAML::Node& n;
  template <class P>
  void group(const char* name, const P& block, const char*) {
    YAML::Node g(YAML::NodeType::Map);
    NodeWriter w(g);
    P::fields(block, w);
    n[name] = g;
  }
};

}  // namespace

void read_params(const Reader& r, const YAML::Node& n, const std::string& path, SimParams& s) {
  if (!n.IsMap()) r.fail(n, path, "expected a mapping of parameter groups (see config/params/default.yaml)");
  GroupReader v{r, n, path};
  SimParams::groups(s, v);
  for (const auto& kv : n) {
    const std::string k = kv.first.as<std::string>();
    if (std::find(v.names.begin(), v.names.end(), k) != v.names.end()) continue;
    std::string list;
    for (const auto& a : v.names) list += (list.empty() ? "" : ", ") + a;
    r.fail(kv.first, Reader::join(path, k), "unknown parameter group '" + k + "' (allowed: " + list + ")");
  }
}

void check_params(const std::vector<ParamSource>& sources, SimParams& s) {
  s.link();
  RelationChecker c{{}, sources};
  if (sources.empty()) return;
  SimParams::groups(static_cast<const SimParams&>(s), c);
}

std::string default_params_yaml() {
  const SimParams s;
  std::ostringstream o;
  o << "# imavm parameters: the built-in defaults (the paper's Tables 1-2 where it gives values).\n"
       "# A scenario's `params:` overrides any of these keys, e.g. params: {field: {eta: 1.5}}.\n"
       "# Each key: its meaning (and the stage that uses it, where one does) above it; its unit and\n"
       "# allowed values after it. docs/parameters.md has the same as tables.\n"
       "# Generated: imavm_sim --print-params > config/params/default.yaml\n";
  for (const Group& g : collect(s)) {
    o << "\n# " << g.doc << "\n" << g.name << ":\n";
    for (const Row& r : g.rows) {
      o << "  # " << (r.stage.empty() ? "" : "(" + r.stage + ") ") << r.doc << "\n";
      o << "  " << r.key << ": " << r.value << "  # " << (r.unit.empty() ? "" : r.unit + ", ") << r.allowed
        << "\n";
    }
  }
  return o.str();
}

/// A Markdown table cell: a '|' of the text ("true | false") escaped so it does not split the cell.
static std::string cell(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out;
}

std::string params_markdown() {
  const SimParams s;
  std::ostringstream o;
  o << "# Parameters\n\n"
       "Every parameter a scenario's `params:` (or `--set params.GROUP.KEY=VALUE`) can set, with its\n"
       "default, unit, allowed values and the stage that uses it (docs/stages.md); a blank stage is the\n"
       "paper's pipeline. Each Params struct declares its fields once (`fields()`, param_schema.hpp);\n"
       "this page, config/params/default.yaml, the loader's checks and the resolved scenario.yaml all\n"
       "come from that declaration. Generated: `imavm_sim --print-params-doc > docs/parameters.md`.\n";
  for (const Group& g : collect(s)) {
    o << "\n## `" << g.name << "`: " << g.doc << "\n\n";
    o << "| key | default | unit | allowed | stage | meaning |\n|---|---|---|---|---|---|\n";
    for (const Row& r : g.rows)
      o << "| `" << g.name << '.' << r.key << "` | " << r.value << " | " << r.unit << " | " << cell(r.allowed)
        << " | " << r.stage << " | " << cell(r.doc) << " |\n";
  }
  // the scenario's own blocks of plain values (ScenarioBlocks), declared the same way
  o << "\n# Scenario blocks\n\n"
       "The blocks of plain values at a scenario's top level (docs/scenarios.md has the structured\n"
       "keys), declared in `ScenarioBlocks` (scenario.hpp) and read, checked and written from there.\n";
  const Scenario sc;
  auto block = [&o](const char* name, const char* doc, auto fields) {
    std::vector<Row> rows;
    RowCollector rc(rows);
    fields(rc);
    o << "\n## `" << name << "`: " << doc
      << "\n\n| key | default | unit | allowed | meaning |\n|---|---|---|---|---|\n";
    for (const Row& r : rows)
      o << "| `" << name << '.' << r.key << "` | " << r.value << " | " << r.unit << " | " << cell(r.allowed)
        << " | " << cell(r.doc) << " |\n";
  };
  block("channel", "the two directions of the channel of Eq. (12), T(t) = T0 + A sin(2 pi t / P) + jitter u",
        [&](RowCollector& v) { ScenarioBlocks::channel(sc, v); });
  block("disturbance", "what the plant meets that the controllers do not model",
        [&](RowCollector& v) { ScenarioBlocks::disturbance(sc, v); });
  block("rates", "the loop rates", [&](RowCollector& v) { ScenarioBlocks::rates(sc, v); });
  block("sensors.lidar", "every robot's 2-D LiDAR, at its centre, the FOV centred on the body x axis",
        [&](RowCollector& v) { ScenarioBlocks::lidar(sc, v); });
  block("sensors.odometry", "the pose and velocity the controllers read (the metrics use the truth)",
        [&](RowCollector& v) { ScenarioBlocks::odometry(sc, v); });
  return o.str();
}

YAML::Node params_node(const SimParams& s) {
  YAML::Node n(YAML::NodeType::Map);
  GroupWriter v{n};
  SimParams::groups(s, v);
  return n;
}

}  // namespace imavm::sim
