#pragma once
/// @file param_schema.hpp
/// Every Params struct declares each of its fields once, with its name, unit, allowed values, a
/// one-line doc and the stage that uses it, in a static `fields()` function:
///
///   template <class Self, class V>
///   static void fields(Self& s, V& v) {
///     v.number("eta", s.eta, "N m^2", above(0), "eta, repulsion gain (Table 1)");
///     v.flag("tail_effect", s.tail_effect, "damp the normal component also when moving away");
///     v.choice("passivity_control", s.passivity_control, kPassivityControlNames, "...",
///     Stage::passivity_layer); v.internal("rho_0", s.rho_0, "m", above(0), "set from field.rho_0 by the
///     program"); v.require(s.lambda_long >= s.lambda_lat, "lambda_long", "lambda_long >= lambda_lat");
///   }
///
/// `Self` is the struct or the const struct, so one declaration serves visitors that read and
/// visitors that write. A visitor is any type with the five members above (number, flag, choice,
/// internal, require). From this one declaration come validate() (validate_fields() below), and in
/// the simulator the YAML loader (errors at the key's own file:line:column), `--print-params`,
/// config/params/default.yaml, the resolved scenario.yaml and docs/parameters.md.
///
/// `internal` fields are set by the program (from another key, the URDF or the rates), validated
/// but neither read from nor written to parameter files. `require` states a relation between
/// fields that a fixed range cannot (checked after every field of the file is read).

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>

#include "imavm/control/strategy.hpp"
#include "imavm/error.hpp"

namespace imavm {

/// The values a number may take: an interval, each end open or closed.
struct Bounds {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = true;
  bool hi_open = true;

  /// NaN is never inside; an infinity only at a closed infinite end.
  constexpr bool contains(double x) const {
    return x == x && (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  }
  /// "(0, inf)", "[0, 1]", ...
  std::string text() const {
    std::ostringstream os;
    os << (lo_open ? '(' : '[') << lo << ", " << hi << (hi_open ? ')' : ']');
    return os.str();
  }
};

namespace bounds {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr Bounds above(double lo) { return {lo, kInf, true, true}; }                 ///< (lo, inf)
constexpr Bounds at_least(double lo) { return {lo, kInf, false, true}; }             ///< [lo, inf)
constexpr Bounds closed(double lo, double hi) { return {lo, hi, false, false}; }     ///< [lo, hi]
constexpr Bounds open(double lo, double hi) { return {lo, hi, true, true}; }         ///< (lo, hi)
constexpr Bounds left_open(double lo, double hi) { return {lo, hi, true, false}; }   ///< (lo, hi]
constexpr Bounds right_open(double lo, double hi) { return {lo, hi, false, true}; }  ///< [lo, hi)
constexpr Bounds finite() { return {}; }                                             ///< any finite value
}  // namespace bounds

/// The stage a parameter belongs to; Stage::count_ stands for the paper's pipeline (no stage).
constexpr Stage kPaperPipeline = Stage::count_;

/// Names of an enum's values 0, 1, ... as files spell them.
template <std::size_t N>
using ChoiceNames = const char* const (&)[N];

/// A visitor's default for each kind of field: nothing. A visitor derives from it and declares the
/// members it acts on (a member it declares hides the base's of that name).
struct IgnoreFields {
  template <typename T>
  void number(const char*, const T&, const char*, Bounds, const char*, Stage = kPaperPipeline) {}
  template <typename T>
  void internal(const char*, const T&, const char*, Bounds, const char*) {}
  void flag(const char*, const bool&, const char*, Stage = kPaperPipeline) {}
  template <typename E, std::size_t N>
  void choice(const char*, const E&, ChoiceNames<N>, const char*, Stage = kPaperPipeline) {}
  void require(bool, const char*, const char*) {}
};

namespace detail {

/// The visitor behind validate_fields(): every number, internal field and choice within its
/// bounds, every relation true; the first violation throws imavm::Error naming owner.field.
class FieldValidator {
 public:
  explicit FieldValidator(const char* owner) : owner_(owner) {}

  template <typename T>
  void number(const char* name, const T& value, const char* unit, Bounds b, const char*,
              Stage = kPaperPipeline) const {
    static_assert(std::is_arithmetic_v<T>, "a number field is arithmetic");
    if (b.contains(static_cast<double>(value))) return;
    std::ostringstream os;
    os << owner_ << '.' << name << " = " << value << " is out of range: allowed " << b.text();
    if (unit[0] != '\0') os << ' ' << unit;
    throw Error(os.str());
  }
  template <typename T>
  void internal(const char* name, const T& value, const char* unit, Bounds b, const char* doc) const {
    number(name, value, unit, b, doc);
  }
  void flag(const char*, const bool&, const char*, Stage = kPaperPipeline) const {}
  template <typename E, std::size_t N>
  void choice(const char* name, const E& value, ChoiceNames<N> names, const char*,
              Stage = kPaperPipeline) const {
    const auto i = static_cast<long>(value);
    if (i >= 0 && i < long(N)) return;
    std::string allowed;
    for (std::size_t k = 0; k < N; ++k) allowed += (k ? " | " : "") + std::string(names[k]);
    throw Error(std::string(owner_) + '.' + name + " = " + std::to_string(i) + " is out of range: allowed " +
                allowed);
  }
  void require(bool ok, const char* name, const char* rule) const {
    if (!ok) throw Error(std::string(owner_) + '.' + name + " is out of range: allowed " + rule);
  }

 private:
  const char* owner_;
};

}  // namespace detail

/// Checks every field P::fields() declares (bounds, choices, relations); throws imavm::Error
/// naming `owner`.field, the value and the range allowed.
template <typename P>
void validate_fields(const P& p, const char* owner) {
  detail::FieldValidator v(owner);
  P::fields(p, v);
}

}  // namespace imavm
