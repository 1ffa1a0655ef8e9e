#pragma once
/// @file delay_line.hpp
/// The communication channel of Eq. (12): y(t) = u(t - T(t)) with a time-varying bounded delay
/// 0 <= T(t) <= T_max. Storage is allocated once at construction; push() and read() never
/// allocate.
///
/// Causality (dT/dt < 1 in the paper): the stamp of the returned sample never decreases, so a
/// delay that shrinks faster than time passes cannot make the delayed signal run backwards; the
/// line holds the last output instead (no reordering).

#include <cstddef>
#include <limits>
#include <type_traits>
#include <vector>

#include "imavm/error.hpp"

namespace imavm {

namespace detail {
/// A zero of T: T::Zero() for Eigen types (whose default constructor leaves them uninitialised),
/// T{} otherwise.
template <typename T, typename = void>
struct zero_value {
  static T get() { return T{}; }
};
template <typename T>
struct zero_value<T, std::void_t<decltype(T::Zero())>> {
  static T get() { return T::Zero(); }
};
}  // namespace detail

template <typename T, typename S = double>
class DelayLine {
 public:
  /// `capacity`: samples kept (>= T_max / sample period + 1). `initial`: output before the first
  /// sample has aged enough.
  explicit DelayLine(std::size_t capacity, const T& initial = detail::zero_value<T>::get())
      : buf_(capacity), initial_(initial), last_out_(initial) {
    if (capacity < 2)
      throw Error("DelayLine capacity = " + std::to_string(capacity) + " is out of range: allowed [2, inf)");
  }

  void reset() {
    head_ = 0;
    size_ = 0;
    last_stamp_ = -std::numeric_limits<S>::infinity();
    last_out_ = initial_;
  }

  /// Appends a sample stamped t (stamps must not decrease; an older stamp is dropped and false
  /// returned). When full, the oldest sample is overwritten.
  bool push(S t, const T& value) {
    if (size_ > 0 && t < buf_[index(size_ - 1)].t) return false;
    if (size_ == buf_.size()) {
      head_ = (head_ + 1) % buf_.size();
      --size_;
    }
    buf_[index(size_)] = Entry{t, value};
    ++size_;
    return true;
  }

  /// Value at time t seen through delay T: the newest sample stamped <= t - T, or the last output
  /// when that would go back in time. `stamp_out` receives the stamp of the returned sample
  /// (-inf before any sample arrived).
  const T& read(S t, S delay, S* stamp_out = nullptr) {
    const S target = t - delay + S(1e-9);  // 1 ns: a sample stamped exactly at t - T is due
    // binary search over the ring for the newest stamp <= target
    std::size_t lo = 0, hi = size_;
    while (lo < hi) {
      const std::size_t mid = (lo + hi) / 2;
      if (buf_[index(mid)].t <= target)
        lo = mid + 1;
      else
        hi = mid;
    }
    if (lo > 0) {
      const Entry& e = buf_[index(lo - 1)];
      if (e.t >= last_stamp_) {
        last_stamp_ = e.t;
        last_out_ = e.value;
      }
    }
    if (stamp_out) *stamp_out = last_stamp_;
    return last_out_;
  }

  std::size_t size() const { return size_; }
  std::size_t capacity() const { return buf_.size(); }

 private:
  struct Entry {
    S t = S(0);
    T value = detail::zero_value<T>::get();
  };
  std::size_t index(std::size_t i) const { return (head_ + i) % buf_.size(); }

  std::vector<Entry> buf_;
  std::size_t head_ = 0, size_ = 0;
  T initial_;
  T last_out_;
  S last_stamp_ = -std::numeric_limits<S>::infinity();
};

}  // namespace imavm
