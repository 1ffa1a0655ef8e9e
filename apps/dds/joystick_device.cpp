#include "joystick_device.hpp"

#include <fcntl.h>
#include <linux/joystick.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace imavm::dds {

JoystickDevice::JoystickDevice(const JoystickParams& p, double max_displacement)
    : p_(p), max_disp_(max_displacement) {
  fd_ = ::open(p_.path.c_str(), O_RDONLY | O_NONBLOCK);
  if (fd_ < 0)
    throw std::runtime_error("cannot open the joystick " + p_.path + ": " + std::strerror(errno) +
                             " (is a gamepad plugged in? try --device js:/dev/input/js1)");
}

JoystickDevice::~JoystickDevice() {
  if (fd_ >= 0) ::close(fd_);
}

sim::DeviceSample JoystickDevice::read(double t) {
  js_event e{};
  while (fd_ >= 0) {
    const ssize_t n = ::read(fd_, &e, sizeof e);
    if (n == ssize_t(sizeof e)) {
      if ((e.type & ~JS_EVENT_INIT) == JS_EVENT_AXIS) {
        const double v = double(e.value) / 32767.0;
        if (e.number == p_.axis_long) axis_[0] = -v;
        if (e.number == p_.axis_lat) axis_[1] = -v;
      }
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) break;
    // 0 (end of a pipe) or ENODEV: unplugged. Hold the handle at rest from now on.
    ::close(fd_);
    fd_ = -1;
    axis_[0] = axis_[1] = 0;
  }
  sim::V2 x;
  for (int i = 0; i < 2; ++i) {
    const double a = std::abs(axis_[i]) < p_.dead_zone ? 0.0 : axis_[i];
    x(i) = std::clamp(a, -1.0, 1.0) * max_disp_;
  }
  if (last_t_ >= 0 && t > last_t_) {
    const double dt = t - last_t_;
    const double k = dt / (p_.velocity_tau + dt);
    xdot_ += k * ((x - x_) / dt - xdot_);
  }
  last_t_ = t;
  x_ = x;
  sim::DeviceSample s;
  s.x = x_;
  s.xdot = xdot_;
  return s;
}

void JoystickDevice::command(const sim::V2& F, const sim::V2&, double) { F_ = F; }

}  // namespace imavm::dds
