#pragma once
/// @file joystick_device.hpp
/// A gamepad as the master device, through the Linux joystick API (/dev/input/jsN, linux/joystick.h).
/// The left stick is the handle: up = +x (longitudinal), left = +y (lateral), full deflection =
/// the device's max displacement, so the mapping (8) and everything after it is the same as for a
/// haptic device. A gamepad has no force feedback: command() records the force the operator would
/// feel (it is logged and sent) but renders nothing, and the hand force is unknown (zero), so the
/// passivity observer measures only the device side.

#include <string>

#include "imavm_sim/master_station.hpp"

namespace imavm::dds {

struct JoystickParams {
  std::string path = "/dev/input/js0";
  int axis_long = 1;           ///< axis for x (inverted: stick up is negative on most pads)
  int axis_lat = 0;            ///< axis for y (inverted: stick left is negative)
  double dead_zone = 0.05;     ///< fraction of full deflection, Eq. (7)
  double velocity_tau = 0.02;  ///< low-pass of the finite-difference velocity [s]
};

class JoystickDevice final : public sim::HapticDevice {
 public:
  /// Opens `p.path` non-blocking. Throws std::runtime_error naming the path and the reason.
  JoystickDevice(const JoystickParams& p, double max_displacement);
  ~JoystickDevice() override;
  JoystickDevice(const JoystickDevice&) = delete;
  JoystickDevice& operator=(const JoystickDevice&) = delete;

  const char* name() const override { return "joystick"; }
  sim::DeviceSample read(double t) override;
  void command(const sim::V2& F, const sim::V2& b, double dt) override;
  sim::V2 position() const override { return x_; }
  sim::V2 velocity() const override { return xdot_; }
  sim::V2 force() const override { return F_; }
  /// False once the device was unplugged (read() then holds the handle at zero).
  bool connected() const { return fd_ >= 0; }

 private:
  JoystickParams p_;
  double max_disp_;
  int fd_ = -1;
  double axis_[2] = {0, 0};
  sim::V2 x_ = sim::V2::Zero(), xdot_ = sim::V2::Zero(), F_ = sim::V2::Zero();
  double last_t_ = -1;
};

}  // namespace imavm::dds
