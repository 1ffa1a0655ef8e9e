#pragma once
/// @file sample_check.hpp
/// Every sample the link receives is checked on arrival, on the DDS listener thread, before it can
/// reach a mailbox: a sample that fails is dropped and counted by reason, never an exit.
///
///  - non_finite: any floating-point field NaN or infinite;
///  - out_of_range: a field outside what the protocol can mean (the limits below, by the Bound the
///    codec declares for each field, codec.hpp);
///  - seq_back: a sequence number that does not increase (commands, state) or decreases (feedback,
///    whose content repeats between control steps);
///  - stamp_back: a stamp older than the last accepted one;
///  - foreign_writer: a writer other than the one the session is bound to.
///
/// Binding: without DDS Security nothing says who may publish on a topic, so the first writer whose
/// sample passes the other checks binds the session, and every other writer's samples are ignored
/// and counted (a second master, an echo of an old session, a program on the same domain). It
/// guards against the accidental and the late, not against an attacker who writes first: that is
/// what authenticated participants are for.
///
/// The checks never allocate or throw. Counters are atomics: the listener writes, the loop reads.

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

#include "codec.hpp"
#include "imavm_link.h"
#include "imavm_sim/json_out.hpp"

namespace imavm::dds {

enum class Reject : std::uint8_t { none = 0, non_finite, out_of_range, seq_back, stamp_back, foreign_writer };
constexpr int kRejectKinds = 6;
inline const char* reject_name(Reject r) {
  switch (r) {
    case Reject::none:
      return "accepted";
    case Reject::non_finite:
      return "non_finite";
    case Reject::out_of_range:
      return "out_of_range";
    case Reject::seq_back:
      return "seq_back";
    case Reject::stamp_back:
      return "stamp_back";
    case Reject::foreign_writer:
      return "foreign_writer";
  }
  return "?";
}

/// Counts of rejected samples by reason (index 0 counts the accepted ones).
class RejectCounts {
 public:
  void add(Reject r) { n_[int(r)].fetch_add(1, std::memory_order_relaxed); }
  std::uint64_t get(Reject r) const { return n_[int(r)].load(std::memory_order_relaxed); }
  std::uint64_t rejected() const {
    std::uint64_t s = 0;
    for (int k = 1; k < kRejectKinds; ++k) s += n_[k].load(std::memory_order_relaxed);
    return s;
  }

 private:
  std::atomic<std::uint64_t> n_[kRejectKinds] = {};
};

/// The limits of the protocol's fields (imavm_link.idl).
struct SampleLimits {
  double max_stamp = 1e7;   ///< [s] (115 days): stamps are seconds of a session
  double max_speed = 10.0;  ///< |v_s|, |intent| [m/s]: beyond any Mecanum robot's
  double max_force = 1e3;   ///< |f_m|, |F_final|, |F_avoid|, |F_guide| [N]
  double max_rtt = 60.0;    ///< [s]
};

namespace detail {

/// Every floating-point field the codec declares is finite.
struct FiniteFields {
  bool ok = true;
  void operator()(const char*, const double* x, int n, Bound) {
    for (int k = 0; k < n; ++k) ok = ok && std::isfinite(x[k]);
  }
  void mode(const char*, std::int32_t) {}
};

/// Every field the codec declares is within what the protocol can mean (its Bound).
struct FieldsInRange {
  const SampleLimits& l;
  bool ok = true;
  void operator()(const char*, const double* x, int n, Bound b) {
    const double norm = n == 2 ? std::hypot(x[0], x[1]) : std::abs(x[0]);
    switch (b) {
      case Bound::stamp:
        ok = ok && x[0] >= 0 && x[0] <= l.max_stamp;
        break;
      case Bound::echo_stamp:
        ok = ok && x[0] <= l.max_stamp;
        break;
      case Bound::speed:
        ok = ok && norm <= l.max_speed;
        break;
      case Bound::force:
        ok = ok && norm <= l.max_force;
        break;
      case Bound::rtt:
        ok = ok && x[0] >= 0 && x[0] <= l.max_rtt;
        break;
      case Bound::clock:
      case Bound::any:
        break;
    }
  }
  void mode(const char*, std::int32_t m) { ok = ok && (m == 0 || m == 1); }
};

/// non_finite before out_of_range, whatever the field.
template <class Msg>
Reject field_verdict(const Msg& m, const SampleLimits& l) {
  FiniteFields fin;
  fields(m, fin);
  if (!fin.ok) return Reject::non_finite;
  FieldsInRange range{l};
  fields(m, range);
  return range.ok ? Reject::none : Reject::out_of_range;
}

}  // namespace detail

/// Binds to the first valid writer; seq and stamp must not go back.
class SessionGuard {
 public:
  /// `seq_strict`: the sequence must increase (true) or may repeat (false).
  explicit SessionGuard(bool seq_strict) : strict_(seq_strict) {}
  /// Checked first: a foreign writer's sample is counted as foreign whatever else is wrong with it.
  bool foreign(std::uint64_t writer) const { return bound_ && writer != writer_; }
  Reject order(std::uint64_t seq, double stamp) const {
    if (bound_ && (strict_ ? seq <= seq_ : seq < seq_)) return Reject::seq_back;
    if (bound_ && stamp < stamp_) return Reject::stamp_back;
    return Reject::none;
  }
  void accept(std::uint64_t writer, std::uint64_t seq, double stamp) {
    bound_ = true;
    writer_ = writer;
    seq_ = seq;
    stamp_ = stamp;
  }
  bool bound() const { return bound_; }
  std::uint64_t writer() const { return writer_; }

 private:
  bool strict_;
  bool bound_ = false;
  std::uint64_t writer_ = 0, seq_ = 0;
  double stamp_ = 0;
};

/// imavm/operator_command, on the slave.
class CommandCheck {
 public:
  explicit CommandCheck(const SampleLimits& l = {}) : l_(l) {}
  Reject check(const imavm_msgs_OperatorCommand& c, std::uint64_t writer) {
    const Reject r = verdict(c, writer);
    counts_.add(r);
    if (r == Reject::none) guard_.accept(writer, c.seq, c.stamp);
    return r;
  }
  const RejectCounts& counts() const { return counts_; }
  bool bound() const { return guard_.bound(); }

 private:
  Reject verdict(const imavm_msgs_OperatorCommand& c, std::uint64_t writer) const {
    if (guard_.foreign(writer)) return Reject::foreign_writer;
    if (const Reject r = detail::field_verdict(c, l_); r != Reject::none) return r;
    return guard_.order(c.seq, c.stamp);
  }
  SampleLimits l_;
  SessionGuard guard_{true};
  RejectCounts counts_;
};

/// imavm/feedback, on the master. The content repeats between control steps, so seq may repeat.
class FeedbackCheck {
 public:
  explicit FeedbackCheck(const SampleLimits& l = {}) : l_(l) {}
  Reject check(const imavm_msgs_EnvironmentFeedback& f, std::uint64_t writer) {
    const Reject r = verdict(f, writer);
    counts_.add(r);
    if (r == Reject::none) guard_.accept(writer, f.seq, f.stamp);
    return r;
  }
  const RejectCounts& counts() const { return counts_; }

 private:
  Reject verdict(const imavm_msgs_EnvironmentFeedback& f, std::uint64_t writer) const {
    if (guard_.foreign(writer)) return Reject::foreign_writer;
    if (const Reject r = detail::field_verdict(f, l_); r != Reject::none) return r;
    return guard_.order(f.seq, f.stamp);
  }
  SampleLimits l_;
  SessionGuard guard_{false};
  RejectCounts counts_;
};

/// imavm/formation_state, on the master.
class StateCheck {
 public:
  explicit StateCheck(const SampleLimits& l = {}) : l_(l) {}
  Reject check(const imavm_msgs_FormationState& s, std::uint64_t writer) {
    const Reject r = verdict(s, writer);
    counts_.add(r);
    if (r == Reject::none) guard_.accept(writer, s.seq, s.t);
    return r;
  }
  const RejectCounts& counts() const { return counts_; }

 private:
  Reject verdict(const imavm_msgs_FormationState& s, std::uint64_t writer) const {
    if (guard_.foreign(writer)) return Reject::foreign_writer;
    if (s.robot_count < 1 || s.robot_count > imavm_msgs_MAX_ROBOTS) return Reject::out_of_range;
    if (const Reject r = detail::field_verdict(s, l_); r != Reject::none) return r;
    return guard_.order(s.seq, s.t);
  }
  SampleLimits l_;
  SessionGuard guard_{true};
  RejectCounts counts_;
};

/// The counts as a JSON object, {"accepted": n, "non_finite": n, ...} (for the stats files).
inline sim::Json reject_json(const RejectCounts& c) {
  sim::Json j;
  for (int k = 0; k < kRejectKinds; ++k) j[reject_name(Reject(k))] = c.get(Reject(k));
  return j;
}

/// Warns on stderr at most once a second while samples are being rejected, with the counts since
/// the last warning by reason.
class RejectWarner {
 public:
  RejectWarner(const char* program, const char* what) : program_(program), what_(what) {}
  void poll(const RejectCounts& c, double now) {
    if (now - last_ < 1.0) return;
    last_ = now;
    std::uint64_t d[kRejectKinds], total = 0;
    for (int k = 1; k < kRejectKinds; ++k) {
      d[k] = c.get(Reject(k)) - seen_[k];
      seen_[k] += d[k];
      total += d[k];
    }
    if (total == 0) return;
    std::fprintf(stderr,
                 "%s: ignored %llu %s in the last second (non-finite %llu, out of range %llu, seq back %llu, "
                 "stamp back %llu, foreign writer %llu)\n",
                 program_, (unsigned long long)total, what_, (unsigned long long)d[1],
                 (unsigned long long)d[2], (unsigned long long)d[3], (unsigned long long)d[4],
                 (unsigned long long)d[5]);
  }

 private:
  const char* program_;
  const char* what_;
  double last_ = -1e300;
  std::uint64_t seen_[kRejectKinds] = {};
};

}  // namespace imavm::dds
