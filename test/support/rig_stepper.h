#pragma once
// Test support: drives a rig through the rig interface period by period, as the loop runner does,
// without an executive (boot to Operation Enabled, the stream start, one period with targets).
#include "dockhil/rig/rig.h"

namespace dockhil::testing {

struct RigStepper {
  rig::RigInterface& rig;
  double period_s;
  double t = 0.0;

  /// One period: read (false on a rig fault), write the targets (nullptr: hold), end the period.
  bool step(const model::LegVector* targets) {
    t += period_s;
    const rig::RigInput& in = rig.read(t);
    if (in.fault.active()) return false;
    rig.write(t, targets);
    return rig.endCycle();
  }
  /// Handshake, boot to Operation Enabled (holding the legs where they are), stream start.
  bool boot() {
    rig.configure();
    rig.activate(t);
    for (int k = 0; k < 5000; ++k) {
      if (!step(nullptr)) return false;
      if (rig.read(t).drives == rig::DrivePhase::kOperational) {
        rig.startSensor(t);
        return true;
      }
    }
    return false;
  }
  /// The rig's latched fault, if any.
  [[nodiscard]] const char* why() { return rig.read(t).fault.text; }
};

}  // namespace dockhil::testing
