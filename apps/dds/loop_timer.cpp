#include "loop_timer.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>

#include "link.hpp"

namespace imavm::dds {

namespace {
timespec to_timespec(double t) {
  timespec ts{};
  ts.tv_sec = time_t(std::floor(t));
  ts.tv_nsec = long((t - std::floor(t)) * 1e9);
  if (ts.tv_nsec >= 1000000000L) {
    ts.tv_sec += 1;
    ts.tv_nsec -= 1000000000L;
  }
  return ts;
}
}  // namespace

double percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return double(v[k]);
}

PeriodStats::PeriodStats(double period_s, std::size_t capacity) : period_(period_s) {
  jitter_.reserve(capacity);
  latency_.reserve(capacity);
}

void PeriodStats::record(double now, double deadline) {
  if (last_wake_ >= 0) {
    const double T = now - last_wake_;
    period_sum_ += T;
    ++periods_;
    if (jitter_.size() < jitter_.capacity()) jitter_.push_back(float(std::abs(T - period_)));
  }
  if (latency_.size() < latency_.capacity()) latency_.push_back(float(std::max(0.0, now - deadline)));
  last_wake_ = now;
  ++iterations_;
}

LoopStats PeriodStats::stats() const {
  LoopStats s;
  s.iterations = iterations_;
  s.missed = missed_;
  s.period_nominal_s = period_;
  s.period_mean_s = periods_ ? period_sum_ / double(periods_) : 0.0;
  s.jitter_median_s = percentile(jitter_, 0.5);
  s.jitter_p99_s = percentile(jitter_, 0.99);
  s.jitter_max_s = jitter_.empty() ? 0.0 : double(*std::max_element(jitter_.begin(), jitter_.end()));
  s.latency_p99_s = percentile(latency_, 0.99);
  s.latency_max_s = latency_.empty() ? 0.0 : double(*std::max_element(latency_.begin(), latency_.end()));
  return s;
}

LoopTimer::LoopTimer(double period_s, std::size_t capacity, Overrun overrun)
    : period_(period_s), overrun_(overrun), stats_(period_s, capacity) {}

void LoopTimer::start() {
  t0_ = monotonic_now();
  next_ = t0_;
}

double LoopTimer::elapsed() const { return monotonic_now() - t0_; }

double LoopTimer::wait() {
  next_ += period_;
  double now = monotonic_now();
  if (overrun_ == Overrun::catch_up && now > next_ + period_) {
    stats_.add_missed(1);  // run this iteration now, without sleeping or recording a period
    return now - next_;
  }
  if (now > next_ + period_) {  // overran by more than a period: count it, realign
    const double behind = std::floor((now - next_) / period_);
    stats_.add_missed(long(behind));
    next_ += behind * period_;
  }
  const timespec ts = to_timespec(next_ - spin_);
  if (now < next_ - spin_) {
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
  }
  while ((now = monotonic_now()) < next_) {
  }
  stats_.record(now, next_);
  return std::max(0.0, now - next_);
}

sim::Json LoopStats::json() const {
  using sim::json_number;
  const double total = double(iterations + missed);
  sim::Json j;
  j["iterations"] = iterations;
  j["missed_deadlines"] = missed;
  j["missed_fraction"] = json_number(total > 0 ? double(missed) / total : 0.0);
  j["period_nominal_us"] = json_number(1e6 * period_nominal_s);
  j["period_mean_us"] = json_number(1e6 * period_mean_s);
  j["jitter_median_us"] = json_number(1e6 * jitter_median_s);
  j["jitter_p99_us"] = json_number(1e6 * jitter_p99_s);
  j["jitter_max_us"] = json_number(1e6 * jitter_max_s);
  j["latency_p99_us"] = json_number(1e6 * latency_p99_s);
  j["latency_max_us"] = json_number(1e6 * latency_max_s);
  return j;
}

bool enable_realtime(int priority, std::string* why) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    if (why) *why = std::string("mlockall: ") + std::strerror(errno);
    // not fatal on its own: try the scheduler anyway
  }
  sched_param sp{};
  sp.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
    if (why)
      *why = std::string("SCHED_FIFO priority ") + std::to_string(priority) + ": " + std::strerror(errno);
    return false;
  }
  return true;
}

void set_thread_priority(int priority) {
  if (sched_getscheduler(0) != SCHED_FIFO) return;
  sched_param sp{};
  sp.sched_priority = priority;
  sched_setscheduler(0, SCHED_FIFO, &sp);
}

}  // namespace imavm::dds
