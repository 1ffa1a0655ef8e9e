#pragma once
/// @file channel.hpp
/// One direction of the communication channel of Eq. (12), y(t) = u(t - T(t)), as the simulator and
/// the benchmarks emulate it: a time-varying delay
///   T(t) = T_0 + A sin(2 pi t / P) + jitter u,   u ~ U[0, 1) drawn per read,
/// and independent loss of each sample sent. The paper bounds T(t) and needs dT/dt < 1; the line
/// below (delay_line.hpp) holds its last output rather than run backwards, so a jitter that would
/// reorder samples delivers them in order.
///
/// The channel owns its random stream (seeded once), so two channels never share draws. Storage is
/// allocated at construction; send() and receive() never allocate.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <random>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"
#include "imavm/teleop/delay_line.hpp"

namespace imavm {

/// Eq. (12)'s delay law at time t [s] with a uniform draw u in [0, 1): T_0 + A sin(2 pi t / P) +
/// jitter u.
template <typename S>
S channel_delay_at(S T0, S A, S P, S jitter, S t, S u) {
  return T0 + (A > S(0) ? A * std::sin(S(2) * pi<S>() * t / P) : S(0)) + jitter * u;
}

template <typename S = double>
struct ChannelParams {
  S delay = S(0.05);     ///< T_0, the mean one-way delay [s], >= 0.
  S amplitude = S(0.0);  ///< A, amplitude of the slow variation [s], in [0, delay].
  S period = S(10.0);    ///< P, period of the variation [s], > 0.
  S jitter = S(0.0);     ///< Width of the uniform jitter added per read [s], >= 0.
  S loss = S(0.0);       ///< Probability that a sample is lost, in [0, 1].

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("delay", s.delay, "s", at_least(0), "T_0, the mean one-way delay");
    v.number("amplitude", s.amplitude, "s", at_least(0), "A, amplitude of the slow variation");
    v.number("period", s.period, "s", above(0), "P, period of the variation");
    v.number("jitter", s.jitter, "s", at_least(0), "width of the uniform jitter added per read");
    v.number("loss", s.loss, "", closed(0, 1), "probability that a sample is lost");
    v.require(s.amplitude <= s.delay, "amplitude", "amplitude <= delay");
  }
  void validate() const { validate_fields(*this, "ChannelParams"); }
  /// T(t) with the draw u.
  S delay_at(S t, S u) const { return channel_delay_at(delay, amplitude, period, jitter, t, u); }
  /// The longest delay the law can give [s].
  S max_delay() const { return delay + amplitude + jitter; }
};

template <typename T, typename S = double>
class Channel {
 public:
  /// `sample_period`: the shortest time between two send() calls [s], > 0 (sizes the line).
  Channel(const ChannelParams<S>& p, S sample_period, std::uint64_t seed)
      : p_((p.validate(), p)),
        line_(static_cast<std::size_t>((p.max_delay() + S(0.1)) / positive(sample_period)) + 16),
        rng_(seed) {}

  void reset(std::uint64_t seed) {
    line_.reset();
    rng_.seed(seed);
    stamp_ = -std::numeric_limits<S>::infinity();
    fresh_ = false;
  }

  /// Offers the sample taken at time t; it is lost with probability `loss`. Returns whether it was
  /// sent.
  bool send(S t, const T& value) {
    if (p_.loss > S(0) && unif_(rng_) < p_.loss) return false;
    return line_.push(t, value);
  }

  /// The newest sample due at time t (sent at or before t - T(t)), held when none is newer.
  const T& receive(S t) {
    const S before = stamp_;
    const T& v = line_.read(t, p_.delay_at(t, unif_(rng_)), &stamp_);
    fresh_ = stamp_ > before;
    return v;
  }
  /// Whether the last receive() delivered a sample newer than the one before (a held sample is
  /// not fresh): what a receiver takes in once, when it arrives.
  bool fresh() const { return fresh_; }
  /// Whether receive() has delivered any sample yet.
  bool has_sample() const { return stamp_ > -std::numeric_limits<S>::infinity(); }
  /// Send time of the sample the last receive() returned [s] (-inf before the first).
  S stamp() const { return stamp_; }
  const ChannelParams<S>& params() const { return p_; }

 private:
  static S positive(S dt) {
    check_positive("Channel", "sample_period", dt, "s");
    return dt;
  }
  ChannelParams<S> p_;
  DelayLine<T, S> line_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<S> unif_{S(0), S(1)};
  S stamp_ = -std::numeric_limits<S>::infinity();
  bool fresh_ = false;
};

}  // namespace imavm
