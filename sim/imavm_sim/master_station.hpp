#pragma once
/// @file master_station.hpp
/// The simulator's side of the master: the scenario's operator (a script or the goal seeker) holding
/// a simulated device of the impedance model (10), and the core's MasterStation (master_station.hpp
/// in imavm/) built from the simulator's parameters. imavm_sim and imavm_master run the same
/// station, so both give the same master behaviour.

#include <cstdint>
#include <functional>
#include <random>

#include "imavm/haptics/master_device.hpp"
#include "imavm/haptics/master_station.hpp"
#include "imavm/haptics/teleop_mapping.hpp"
#include "imavm_sim/link.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

using DeviceSample = imavm::DeviceSample<double>;
using HapticDevice = imavm::HapticDevice<double>;
using MasterStation = imavm::MasterStation<double>;

/// The master station's parameters from the simulator's: the mapping, the device model, the Smith
/// predictor and the damping injection; `fade_s` as MasterStationParams.
MasterStationParams<double> master_station_params(const SimParams& sp, double fade_s = 0.1);

/// The operator of a scenario (a script or a goal seeker) as the device's hand: intent in the
/// leader's body frame [v_long, v_lat].
class OperatorModel {
 public:
  OperatorModel(const OperatorSpec& spec, std::uint64_t seed);
  /// `felt_B`: the force the hand feels now [N].
  V2 intent(double t, const Pose2<double>& leader, const V2& felt_B);

 private:
  OperatorSpec spec_;
  std::mt19937_64 rng_;
  double next_decision_ = 0;
  V2 held_ = V2::Zero();
};

/// The scenario's operator holding a simulated device of the impedance model (10): the hand is a
/// spring-damper pulling the handle to the displacement that maps to the intent. The operator
/// steers by the leader pose of the last feedback that reached the master (the scenario's start
/// before the first).
class VirtualDevice final : public HapticDevice {
 public:
  /// With `intent` (not null, and set), the intent comes from it instead of the scenario's operator.
  VirtualDevice(const Scenario& sc, const SimParams& sp, const std::function<V2(double)>* intent = nullptr);
  const char* name() const override { return "virtual"; }
  DeviceSample read(double t) override;
  void observe(const Feedback& fb) override;
  void command(const V2& F, const V2& b, double dt) override;
  V2 position() const override { return device_.x(); }
  V2 velocity() const override { return device_.xdot(); }
  V2 force() const override { return device_.f_m(); }

 private:
  SimParams sp_;
  OperatorModel op_;
  TeleopMapping<double> mapping_;
  MasterDevice<double> device_;
  V2 f_h_ = V2::Zero();
  Pose2<double> leader_seen_;
  const std::function<V2(double)>* intent_ = nullptr;
};

}  // namespace imavm::sim
