#pragma once
/// @file plant_rig.h
/// The in-process rig: model::Plant (leg actuators, platform mechanics, contact device, F/T
/// sensor model) behind rig::RigInterface, in simulated time. It paces the loop: endCycle()
/// advances the plant by exactly one period, so a session on it is a deterministic batch
/// computation (the software-in-the-loop validation run, unit tests, benchmarks).
///
/// What a CAN rig does with frames it does here directly: activate() enables the drives at
/// once; write() hands the targets to the actuators at the current plant time (the drives latch
/// them at SYNC, and report the encoder reading they had then — whole counts of actuator.resolution_m — as a CiA 402 drive's TPDO on SYNC does); the sensor's stream restarts on startSensor(); the same rig::SensorSupervisor
/// applies staleness and saturation; each drive supervises its following error as a CiA 402
/// drive does (model::FollowingErrorCheck with actuator.following_error, the code the emulated
/// CANopen drives run): beyond the window for longer than the time out, the rig faults as a drive
/// raising EMCY 0x8611 (RigFaultKind::kDrive, value 0x8611) and holds. With a compliant mount
/// (contact.mount), a true contact force beyond the sensor's range (the mount's stability check's
/// assumption, PlatformMechanics::mountOverload()) faults the rig (RigFaultKind::kSensorSaturated,
/// the text naming it) and holds: the simulation is out of its validity. The plant's true state (plant()) is for tests and plots:
/// the executive never reads it.
///
/// Real-time safe after construction: read(), write(), endCycle() and the commands allocate
/// nothing and never throw.

#include <array>

#include "dockhil/model/following_error.h"
#include "dockhil/model/plant.h"
#include "dockhil/rig/rig.h"

namespace dockhil::sim {

struct PlantRigParams {
  model::PlantParams plant;
  double period_s = 1e-3;
  int stale_after_periods = 3;  ///< the sensor rule (can.sensor.stale_after_periods on a CAN rig)
};

/// See the file comment.
class PlantRig final : public rig::RigInterface {
 public:
  /// The platform starts at rest at start_top_in_base at plant time 0.
  PlantRig(const PlantRigParams& params, const model::StewartKinematics& kinematics,
           const model::Pose& start_top_in_base);

  void configure() override {}
  void activate(double t_s) override;
  void startSensor(double t_s) override;
  void quickStop() override;
  void reset(double t_s) override;
  void shutdown() override;
  const rig::RigInput& read(double t_s) override;
  void write(double t_s, const model::LegVector* targets_m) override;
  [[nodiscard]] bool pacesLoop() const override { return true; }
  bool endCycle() override;
  [[nodiscard]] const char* why() const override { return ""; }

  /// The plant's true state (ground truth for tests and plots, never for the executive).
  [[nodiscard]] const model::Plant& plant() const { return plant_; }
  /// Plant time, s (0 at construction).
  [[nodiscard]] double time() const { return plant_.time(); }

 private:
  void hold();

  PlantRigParams params_;
  model::Plant plant_;
  rig::SensorSupervisor supervisor_;
  rig::DrivePhase phase_ = rig::DrivePhase::kOff;
  bool streaming_ = false;
  bool have_counter_ = false;
  std::uint32_t last_counter_ = 0;
  std::uint32_t age_ = 0;
  model::LegVector pending_ = model::LegVector::Zero();
  bool have_pending_ = false;
  std::uint64_t cycles_ = 0;
  model::LegVector legs_at_sync_ = model::LegVector::Zero();  ///< the drives' position actual, sampled at the last SYNC
  rig::RigInput in_;
  std::array<model::FollowingErrorCheck, model::kNumLegs> fe_{};  ///< per drive, checked at each SYNC
  long overloads_seen_ = 0;  ///< the plant's mount overloads already turned into a fault
};

}  // namespace dockhil::sim
