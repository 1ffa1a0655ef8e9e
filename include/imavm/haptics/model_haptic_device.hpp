#pragma once
/// @file model_haptic_device.hpp
/// The impedance model of Eq. (10) as a HapticDevice, held by a hand force the caller sets: a
/// master station without hardware (a benchmark, a test, a dry run of a master process). read()
/// reports the model's state and the hand force; command() steps the model with it. Neither
/// allocates nor throws.

#include "imavm/haptics/haptic_device.hpp"
#include "imavm/haptics/master_device.hpp"

namespace imavm {

template <typename S = double>
class ModelHapticDevice final : public HapticDevice<S> {
 public:
  explicit ModelHapticDevice(const MasterDeviceParams<S>& p = {}) : device_(p) {}

  /// The force the hand exerts on the handle from now on [N].
  void set_hand_force(const Vec2<S>& f_h) { f_h_ = f_h; }

  const char* name() const override { return "model"; }
  DeviceSample<S> read(S) override {
    DeviceSample<S> s;
    s.x = device_.x();
    s.xdot = device_.xdot();
    s.f_h = f_h_;
    return s;
  }
  void command(const Vec2<S>& F, const Vec2<S>& b, S dt) override { device_.step(f_h_, F, b, dt); }
  Vec2<S> position() const override { return device_.x(); }
  Vec2<S> velocity() const override { return device_.xdot(); }
  Vec2<S> force() const override { return device_.f_m(); }
  const MasterDevice<S>& model() const { return device_; }

 private:
  MasterDevice<S> device_;
  Vec2<S> f_h_ = Vec2<S>::Zero();
};

}  // namespace imavm
