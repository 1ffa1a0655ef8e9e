// param_schema.hpp: every Params struct's validate() comes from its fields() declaration. For
// every declared number (and internal) field of every struct, a value just outside either end of
// its bounds, or NaN, makes validate() throw an imavm::Error naming Owner.field; the defaults
// validate; a choice outside its names and a broken relation throw too.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

#include "imavm/imavm.hpp"

namespace imavm {
namespace {

/// Sets the target-th number or internal field outside its bounds (or to NaN), and records its name.
class Perturber : public IgnoreFields {
 public:
  enum class Where { below, above, nan };
  Perturber(int target, Where where) : target_(target), where_(where) {}

  template <typename T>
  void number(const char* name, T& value, const char*, Bounds b, const char*, Stage = kPaperPipeline) {
    perturb(name, value, b);
  }
  template <typename T>
  void internal(const char* name, T& value, const char*, Bounds b, const char*) {
    perturb(name, value, b);
  }

  int count() const { return index_; }
  bool applied() const { return applied_; }
  const std::string& name() const { return name_; }

 private:
  template <typename T>
  void perturb(const char* name, T& value, Bounds b) {
    if (index_++ != target_) return;
    name_ = name;
    double x = std::numeric_limits<double>::quiet_NaN();
    if (where_ == Where::below) {
      if (!std::isfinite(b.lo)) return;
      x = b.lo_open ? b.lo : b.lo - 1.0;
    } else if (where_ == Where::above) {
      if (!std::isfinite(b.hi)) return;
      x = b.hi_open ? b.hi : b.hi + 1.0;
    }
    if constexpr (std::is_integral_v<T>) {
      if (!std::isfinite(x) || x < double(std::numeric_limits<T>::lowest()) ||
          x > double(std::numeric_limits<T>::max()))
        return;  // not representable in the field's type: nothing to check
    }
    value = static_cast<T>(x);
    applied_ = true;
  }

  int target_;
  Where where_;
  int index_ = 0;
  bool applied_ = false;
  std::string name_;
};

/// Every field of P out of its bounds throws from `validate` with "owner.field" in the message.
template <typename P, typename Validate>
int check_every_field(const char* owner, Validate validate) {
  P defaults{};
  EXPECT_NO_THROW(validate(defaults)) << owner << " defaults";
  Perturber counter(-1, Perturber::Where::nan);
  P::fields(defaults, counter);
  int checked = 0;
  for (int i = 0; i < counter.count(); ++i)
    for (const auto where : {Perturber::Where::below, Perturber::Where::above, Perturber::Where::nan}) {
      P p{};
      Perturber v(i, where);
      P::fields(p, v);
      if (!v.applied()) continue;
      try {
        validate(p);
        ADD_FAILURE() << owner << "." << v.name() << " out of bounds was accepted";
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(std::string(owner) + "." + v.name() + " "), std::string::npos)
            << e.what();
      }
      ++checked;
    }
  EXPECT_GT(checked, 0) << owner;
  return checked;
}

template <typename P>
int check_fields(const char* owner) {
  return check_every_field<P>(owner, [](const P& p) { p.validate(); });
}

TEST(ParamSchema, EveryFieldOutOfBoundsIsRefusedByValidate) {
  int n = 0;
  n += check_fields<AnisotropicFieldParams<double>>("AnisotropicFieldParams");
  n += check_fields<VirtualLinkingParams<double>>("VirtualLinkingParams");
  n += check_fields<ModulationParams<double>>("ModulationParams");
  n += check_fields<DeadlockParams<double>>("DeadlockParams");
  n += check_fields<EscapeParams<double>>("EscapeParams");
  n += check_fields<ArbitrationParams<double>>("ArbitrationParams");
  n += check_fields<HapticFeedbackParams<double>>("HapticFeedbackParams");
  n += check_fields<FormationParams<double>>("FormationParams");
  n += check_every_field<SafetyFilterParams<double>>(
      "SafetyFilterParams", [](const SafetyFilterParams<double>& p) { p.validate(0.05); });
  n += check_fields<ObstacleMemoryParams<double>>("ObstacleMemoryParams");
  n += check_fields<AnftsmcParams<double>>("AnftsmcParams");
  n += check_fields<VelocityTrackerParams<double>>("VelocityTrackerParams");
  n += check_fields<TrackingDifferentiatorParams<double>>("TrackingDifferentiatorParams");
  n += check_fields<TeleopMappingParams<double>>("TeleopMappingParams");
  n += check_fields<MasterDeviceParams<double>>("MasterDeviceParams");
  n += check_fields<ForceLeadParams<double>>("ForceLeadParams");
  n += check_fields<SmithPredictorParams<double>>("SmithPredictorParams");
  n += check_fields<DampingInjectionParams<double>>("DampingInjectionParams");
  n += check_fields<MecanumParams<double>>("MecanumParams");
  n += check_fields<ChannelParams<double>>("ChannelParams");
  n += check_fields<TimeDomainPassivityParams<double>>("TimeDomainPassivityParams");
  n += check_fields<MasterStationParams<double>>("MasterStationParams");
  EXPECT_GE(n, 250);
}

// The same declaration serves float.
TEST(ParamSchema, FloatParamsValidateTheSameWay) {
  check_fields<AnisotropicFieldParams<float>>("AnisotropicFieldParams");
  check_fields<ModulationParams<float>>("ModulationParams");
}

TEST(ParamSchema, RelationsAndChoicesAreChecked) {
  AnisotropicFieldParams<double> f;
  f.lambda_lat = f.lambda_long + 0.1;  // both within their bounds
  EXPECT_THROW(f.validate(), Error);
  ArbitrationParams<double> a;
  a.w1 = 0.5;
  try {
    a.validate();
    ADD_FAILURE() << "weights summing to 1.2 were accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("w1 + w2 + w3 = 1"), std::string::npos) << e.what();
  }
  AnftsmcParams<double> t;
  t.p = t.q;
  EXPECT_THROW(t.validate(), Error);
  ModulationParams<double> m;
  m.initial_k_chi = 0;
  EXPECT_THROW(m.validate(), Error);
  DampingInjectionParams<double> d;
  d.passivity_control = static_cast<PassivityControl>(7);
  try {
    d.validate();
    ADD_FAILURE() << "passivity_control 7 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("allowed off | energy_tank | tdpa"), std::string::npos) << e.what();
  }
}

TEST(ParamSchema, BoundsContainAndPrint) {
  using namespace bounds;
  EXPECT_TRUE(above(0).contains(1e-300));
  EXPECT_FALSE(above(0).contains(0));
  EXPECT_TRUE(at_least(0).contains(0));
  EXPECT_FALSE(at_least(0).contains(std::numeric_limits<double>::infinity()));
  EXPECT_FALSE(closed(0, 1).contains(std::nan("")));
  EXPECT_TRUE(closed(0, 1).contains(1));
  EXPECT_FALSE(right_open(0, 1).contains(1));
  EXPECT_FALSE(left_open(0, 1).contains(0));
  EXPECT_EQ(above(0).text(), "(0, inf)");
  EXPECT_EQ(right_open(0, 1).text(), "[0, 1)");
  EXPECT_EQ(left_open(0, 2).text(), "(0, 2]");
}

}  // namespace
}  // namespace imavm
