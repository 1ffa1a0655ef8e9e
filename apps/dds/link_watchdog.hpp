#pragma once
/// @file link_watchdog.hpp
/// The link watchdog of both executables (docs/equations.md, 36): checked every tick with the time
/// since the peer was last heard, it trips when that silence exceeds the timeout and clears on the
/// first tick it does not. imavm_slave brakes the formation while it is tripped, imavm_master fades
/// the force feedback out. The first trips are recorded for the stats file; check() never
/// allocates (the record is reserved at construction) and prints nothing (the caller reports).

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "imavm_sim/json_out.hpp"

namespace imavm::dds {

class LinkWatchdog {
 public:
  struct Trip {
    double t;                     ///< the caller's time of the trip [s]
    double silence_s;             ///< silence that tripped it (> the timeout) [s]
    double restored_t = -1;       ///< when the peer was heard again; -1: never
    double stopped_after_s = -1;  ///< imavm_slave: from the trip until every robot was at rest
  };
  enum class Event { none, tripped, restored };

  explicit LinkWatchdog(double timeout_s, std::size_t capacity = 64) : timeout_(timeout_s) {
    trips_.reserve(capacity);
  }

  /// One tick at time t with `silence` [s] since the peer was last heard.
  Event check(double t, double silence) {
    if (!tripped_ && silence > timeout_) {
      tripped_ = true;
      ++count_;
      if (trips_.size() < trips_.capacity()) trips_.push_back(Trip{t, silence});
      return Event::tripped;
    }
    if (tripped_ && silence <= timeout_) {
      tripped_ = false;
      if (Trip* c = current_record()) c->restored_t = t;
      return Event::restored;
    }
    return Event::none;
  }

  bool tripped() const { return tripped_; }
  double timeout() const { return timeout_; }
  long trip_count() const { return count_; }
  /// The record of the latest trip, or nullptr when it was beyond the recorded ones.
  Trip* current_record() { return long(trips_.size()) == count_ && count_ > 0 ? &trips_.back() : nullptr; }

  /// The recorded trips as a JSON array (times to 1 us); `stopped` adds stopped_after_s.
  sim::Json trips_json(bool stopped) const {
    auto us = [](double v) { return sim::json_number(std::round(v * 1e6) / 1e6, 15); };
    sim::Json js = sim::Json::array();
    for (const Trip& r : trips_) {
      sim::Json t;
      t["t"] = us(r.t);
      t["silence_s"] = us(r.silence_s);
      if (stopped) t["stopped_after_s"] = us(r.stopped_after_s);
      t["restored_t"] = us(r.restored_t);
      js.push_back(std::move(t));
    }
    return js;
  }

 private:
  double timeout_;
  std::vector<Trip> trips_;
  long count_ = 0;  // all trips; the first trips_.capacity() are recorded
  bool tripped_ = false;
};

}  // namespace imavm::dds
