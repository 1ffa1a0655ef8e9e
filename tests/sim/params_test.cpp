// The parameter schema as the simulator reads and writes it: every declared field is read from
// YAML, checked against its declared bounds at its own file:line:column, written back unchanged,
// and listed in config/params/default.yaml and docs/parameters.md (both generated and checked
// here against the code).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "imavm_sim/input_error.hpp"
#include "imavm_sim/sim_params.hpp"
#include "sim/sim_fixture.hpp"
#include "test_files.hpp"

using namespace imavm;
using namespace imavm::sim;

namespace {

using imavm::test::kSource;

/// One declared number field: group, key, bounds and whether it holds an integer.
struct FieldInfo {
  std::string group, key;
  Bounds bounds;
  bool integral;
};

struct FieldLister : IgnoreFields {
  std::string group;
  std::vector<FieldInfo>* out;
  template <typename T>
  void number(const char* name, const T&, const char*, Bounds b, const char*, Stage = kPaperPipeline) {
    out->push_back({group, name, b, std::is_integral_v<T>});
  }
  void require(bool, const char*, const char*) {}
};

struct GroupLister {
  std::vector<FieldInfo> fields;
  std::vector<std::string> groups;
  template <class P>
  void group(const char* name, const P& block, const char*) {
    groups.push_back(name);
    FieldLister l{{}, name, &fields};
    P::fields(block, l);
  }
};

GroupLister list_fields() {
  GroupLister g;
  SimParams::groups(static_cast<const SimParams&>(SimParams{}), g);
  return g;
}

/// Parses `yaml` as a parameter file named bad.yaml and reads it into a fresh SimParams; the
/// InputError's message, or "" when it loads.
std::string read_error(const std::string& yaml, SimParams* out = nullptr) {
  const Reader r{"bad.yaml"};
  const YAML::Node n = YAML::Load(yaml);
  SimParams s;
  try {
    read_params(r, n, "", s);
    check_params({{&r, n, ""}}, s);
  } catch (const InputError& e) {
    return e.what();
  }
  if (out) *out = s;
  return "";
}

std::string emit(const YAML::Node& n) {
  YAML::Emitter e;
  e << n;
  return e.c_str();
}

/// A value outside b, written so that YAML reads it back as that value.
std::string outside(const Bounds& b, bool below) {
  std::ostringstream os;
  os.precision(17);
  if (below) {
    os << (b.lo_open ? b.lo : b.lo - 1.0);
  } else {
    os << (b.hi_open ? b.hi : b.hi + 1.0);
  }
  return os.str();
}

}  // namespace

// Every number field of every group, set just outside each finite end of its bounds in a file, is
// reported at the value's own line and column with its key and range; nothing is half-applied to
// the caller (read_error builds a fresh SimParams).
TEST(Params, EveryFieldOutOfItsBoundsIsReportedAtItsOwnLine) {
  const GroupLister all = list_fields();
  ASSERT_GE(all.fields.size(), 100u);
  int checked = 0;
  for (const FieldInfo& f : all.fields)
    for (const bool below : {true, false}) {
      const double end = below ? f.bounds.lo : f.bounds.hi;
      if (!std::isfinite(end)) continue;
      const std::string v = outside(f.bounds, below);
      // two lines of padding, so the value sits at line 3, column 5 + key + 2
      const std::string yaml = "# padding\n" + f.group + ":\n  " + f.key + ": " + v + "\n";
      const std::string msg = read_error(yaml);
      const std::string where = "bad.yaml:3:" + std::to_string(3 + f.key.size() + 2) + ": ";
      const std::string expected =
          where + f.group + "." + f.key + ": " + v + " is out of range (allowed: " + f.bounds.text();
      EXPECT_NE(msg.find(expected), std::string::npos) << "got: " << msg << "\nexpected: " << expected;
      ++checked;
    }
  EXPECT_GE(checked, 100);
}

// Seeded sweep: every field, set alone to random values within its bounds, is read back exactly
// (params_node) or, where a relation with another field breaks, refused at that field's line.
TEST(Params, RandomValuesWithinBoundsRoundTrip) {
  const GroupLister all = list_fields();
  std::mt19937_64 rng(20261223);
  int loaded = 0, relations = 0;
  for (const FieldInfo& f : all.fields)
    for (int k = 0; k < 20; ++k) {
      const double lo = std::isfinite(f.bounds.lo) ? f.bounds.lo : -1e3;
      const double hi = std::isfinite(f.bounds.hi) ? f.bounds.hi : lo + 10.0;
      double x = std::uniform_real_distribution<double>(lo, hi)(rng);
      if (f.integral) x = std::round(x);
      if (!f.bounds.contains(x)) continue;
      std::ostringstream v;
      v.precision(17);
      v << x;
      SimParams s;
      const std::string msg = read_error(f.group + ":\n  " + f.key + ": " + v.str() + "\n", &s);
      if (!msg.empty()) {
        // only a relation may refuse a value within the bounds: at the key it names, or, when
        // that key keeps its default (a relation across groups, e.g. field.rho_0 and
        // modulation.r_safe), at the group or the file that holds the value
        const bool at_key = msg.find(f.group + "." + f.key + ": " + v.str() +
                                     " is out of range (allowed: ") != std::string::npos;
        const bool at_group = msg.find(": the values given break ") != std::string::npos;
        EXPECT_TRUE(at_key || at_group) << msg;
        EXPECT_EQ(msg.find("bad.yaml:"), 0u) << msg;
        ++relations;
        continue;
      }
      const YAML::Node n = params_node(s);
      EXPECT_EQ(n[f.group][f.key].as<double>(), x) << f.group << "." << f.key;
      ++loaded;
    }
  EXPECT_GE(loaded, 1500);
  EXPECT_GT(relations, 0);  // the sweep reaches the relations (e.g. lambda_lat above lambda_long)
}

// The defaults written out and read back are the defaults, field for field; so is any
// params_node() of a perturbed set.
TEST(Params, WrittenDefaultsReadBackAsTheDefaults) {
  SimParams s;
  ASSERT_EQ(read_error(default_params_yaml(), &s), "");
  EXPECT_EQ(emit(params_node(s)), emit(params_node(SimParams{})));
  SimParams t;
  t.leader.field.eta = 1.25;
  t.damping.passivity_control = PassivityControl::tdpa;
  t.leader.modulation.tail_effect = true;
  t.follower.memory.capacity = 77;
  SimParams u;
  ASSERT_EQ(read_error(emit(params_node(t)), &u), "");
  EXPECT_EQ(emit(params_node(u)), emit(params_node(t)));
}

struct BadParam {
  const char* name;
  const char* yaml;
  const char* message;
};

TEST(Params, BadKeysAndValuesNameTheirPlace) {
  const BadParam cases[] = {
      {"unknown_group", "fieldd: {eta: 1}\n",
       "bad.yaml:1:1: fieldd: unknown parameter group 'fieldd' (allowed: field, linking, modulation"},
      {"unknown_key", "field:\n  etta: 2\n",
       "bad.yaml:2:3: field.etta: unknown parameter 'field.etta' (allowed: eta, rho_0"},
      {"internal_key", "modulation: {rho_0: 1.0}\n",
       "modulation.rho_0: unknown parameter 'modulation.rho_0'"},
      {"not_a_number", "field: {eta: strong}\n", "bad.yaml:1:14: field.eta: expected a number, got 'strong'"},
      {"fractional_integer", "anftsmc: {p: 2.5}\n",
       "bad.yaml:1:14: anftsmc.p: expected an integer, got '2.5'"},
      {"bad_choice", "damping: {passivity_control: 1}\n",
       "bad.yaml:1:30: damping.passivity_control: '1' is not allowed (allowed: off | energy_tank | tdpa)"},
      {"bad_flag", "modulation: {tail_effect: yes}\n",
       "bad.yaml:1:27: modulation.tail_effect: expected true or false, got 'yes'"},
      {"group_not_a_map", "field: 2\n", "bad.yaml:1:8: field: expected a mapping of the group's parameters"},
      {"relation_at_its_key", "modulation:\n  kappa_t: 0.5\n  r_safe: 5.0\n",
       "bad.yaml:3:11: modulation.r_safe: 5.0 is out of range (allowed: r_safe < field.rho_0)"},
      {"relation_set_elsewhere", "field:\n  lambda_lat: 2.0\n",
       "bad.yaml:2:3: field: the values given break lambda_long >= lambda_lat (lambda_long is not set here)"},
      {"weights", "arbitration: {w1: 0.5}\n", "arbitration: the values given break w1 + w2 + w3 = 1"},
  };
  for (const BadParam& c : cases) {
    const std::string msg = read_error(c.yaml);
    EXPECT_NE(msg.find(c.message), std::string::npos) << c.name << ": got\n"
                                                      << msg << "\nexpected\n"
                                                      << c.message;
  }
}

// The shipped files are what the code generates (a stale file fails here).
TEST(Params, ShippedFilesAreGeneratedFromTheSchema) {
  EXPECT_EQ(imavm::test::slurp(kSource + "/config/params/default.yaml"), default_params_yaml())
      << "regenerate: imavm_sim --print-params > config/params/default.yaml";
  EXPECT_EQ(imavm::test::slurp(kSource + "/docs/parameters.md"), params_markdown())
      << "regenerate: imavm_sim --print-params-doc > docs/parameters.md";
}

// Every group and every user-facing field is in both generated files.
TEST(Params, EveryFieldIsDocumented) {
  const GroupLister all = list_fields();
  const std::string md = params_markdown(), yaml = default_params_yaml();
  for (const FieldInfo& f : all.fields) {
    EXPECT_NE(md.find("| `" + f.group + "." + f.key + "` |"), std::string::npos) << f.key;
    EXPECT_NE(yaml.find("\n  " + f.key + ": "), std::string::npos) << f.key;
  }
  for (const std::string& g : all.groups) EXPECT_NE(yaml.find("\n" + g + ":\n"), std::string::npos) << g;
}
