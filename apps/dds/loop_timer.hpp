#pragma once
/// @file loop_timer.hpp
/// A periodic loop on absolute-time sleeps (clock_nanosleep TIMER_ABSTIME on CLOCK_MONOTONIC), so
/// the period does not drift with the work done in it, and the statistics a real-time loop is
/// judged by: mean period, period jitter |T_k - T| (median, p99, max), wake-up latency and missed
/// deadlines (an iteration that woke more than one period late; the loop then realigns to the next
/// deadline instead of running a burst).

#include <cstddef>
#include <string>
#include <vector>

#include "imavm_sim/json_out.hpp"

namespace imavm::dds {

struct LoopStats {
  long iterations = 0;
  long missed = 0;
  double period_nominal_s = 0;
  double period_mean_s = 0;
  double jitter_median_s = 0, jitter_p99_s = 0, jitter_max_s = 0;  ///< |T_k - T|
  double latency_p99_s = 0, latency_max_s = 0;                     ///< wake-up after the deadline
  /// {"iterations": ..., ...} with the figures in microseconds.
  sim::Json json() const;
};

/// Records the wake-up times of a periodic activity against its deadlines.
class PeriodStats {
 public:
  /// `capacity`: samples kept for the percentiles (preallocated; later ones still count in the
  /// iteration count and the mean).
  PeriodStats(double period_s, std::size_t capacity);
  /// One iteration that woke at `now` for the deadline `deadline` [s].
  void record(double now, double deadline);
  void add_missed(long n) { missed_ += n; }
  LoopStats stats() const;

 private:
  double period_;
  double last_wake_ = -1;
  long iterations_ = 0, missed_ = 0, periods_ = 0;
  double period_sum_ = 0;
  std::vector<float> jitter_, latency_;
};

class LoopTimer {
 public:
  /// How a late loop recovers. skip: the missed deadlines are dropped (a haptic loop must not
  /// burst). catch_up: the late iterations run back to back until the loop is on time again (a
  /// simulation paced to the wall clock must not lose time); each counts as missed.
  enum class Overrun { skip, catch_up };
  /// `capacity`: as for PeriodStats.
  LoopTimer(double period_s, std::size_t capacity, Overrun overrun = Overrun::skip);
  /// Sleep until `spin_s` before each deadline, then busy-wait to it. Timer wake-ups on a virtual
  /// machine come up to a scheduler tick late; spinning the tail of the period removes that at the
  /// cost of spin_s / period of a core. 0 (default): sleep only.
  void set_spin(double spin_s) { spin_ = spin_s; }
  /// Starts the clock: the first deadline is one period from now.
  void start();
  /// Sleeps until the next deadline and records the iteration. Returns the wake-up latency [s].
  double wait();
  /// Seconds since start() on CLOCK_MONOTONIC.
  double elapsed() const;
  /// The CLOCK_MONOTONIC time of start() [s].
  double start_time() const { return t0_; }
  double period() const { return period_; }
  LoopStats stats() const { return stats_.stats(); }

 private:
  double period_;
  Overrun overrun_;
  double spin_ = 0;
  double t0_ = 0, next_ = 0;
  PeriodStats stats_;
};

/// A LoopTimer as the teleoperation loop's clock (run_teleop, imavm/teleop/loop.hpp).
/// `simulated`: tick k is at k periods (a simulation paced to the wall clock: its time never jumps,
/// a late tick is caught up); otherwise tick k is at the seconds since start() (a haptic loop on the
/// wall clock).
class TeleopClock {
 public:
  TeleopClock(LoopTimer& timer, bool simulated) : timer_(timer), simulated_(simulated) {}
  double time(long k) const { return simulated_ ? double(k) * timer_.period() : timer_.elapsed(); }
  double period() const { return timer_.period(); }
  void wait() { timer_.wait(); }

 private:
  LoopTimer& timer_;
  bool simulated_;
};

/// Locks memory and switches the calling thread to SCHED_FIFO at `priority`. Returns false with
/// the reason in `why` when not permitted (the loop then runs at normal priority).
bool enable_realtime(int priority, std::string* why);

/// Changes the calling thread's SCHED_FIFO priority (no effect when it is not SCHED_FIFO).
void set_thread_priority(int priority);

/// The given percentile (0..1) of `v` (copied, nth_element); 0 for an empty vector.
double percentile(std::vector<float> v, double q);

}  // namespace imavm::dds
