// libFuzzer harness: the platform URDF loader (model::loadStewartUrdf: the project's own tag
// scanner, then urdfdom, then the Stewart checks and the home-pose solve) on a file holding the
// fuzz input, with the reference configuration's six loop closures.
//
// Input: the URDF text. Allowed outcomes: a StewartGeometry, or model::GeometryError (the
// documented error). Anything else escaping is a finding. An accepted geometry must give finite
// kinematics at its home pose with every leg at mid-stroke (what the loader promises).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "dockhil/model/stewart.h"
#include "fuzz_support.h"

namespace {

std::array<dockhil::model::LoopClosure, dockhil::model::kNumLegs> referenceClosures() {
  std::array<dockhil::model::LoopClosure, dockhil::model::kNumLegs> c;
  for (int i = 0; i < dockhil::model::kNumLegs; ++i) {
    c[static_cast<std::size_t>(i)].leg_tip_link = "leg" + std::to_string(i + 1) + "_tip";
    c[static_cast<std::size_t>(i)].top_anchor_link = "top_anchor" + std::to_string(i + 1);
  }
  return c;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto closures = referenceClosures();
  const std::string path = dockhil::fuzz::TempDir::instance().write(
      "platform.urdf", std::string_view(reinterpret_cast<const char*>(data), size));
  dockhil::model::StewartGeometry g;
  try {
    g = dockhil::model::loadStewartUrdf(path, closures);
  } catch (const dockhil::model::GeometryError&) {
    return 0;
  }
  const dockhil::model::StewartKinematics kin(g);
  const dockhil::model::LegVector legs = kin.inverse(g.home_top_in_base);
  DOCKHIL_FUZZ_CHECK(legs.allFinite());
  for (int i = 0; i < dockhil::model::kNumLegs; ++i) {
    const auto& leg = g.legs[static_cast<std::size_t>(i)];
    DOCKHIL_FUZZ_CHECK(leg.min_length_m > 0.0 && leg.min_length_m < leg.max_length_m);
    const double mid = 0.5 * (leg.min_length_m + leg.max_length_m);
    DOCKHIL_FUZZ_CHECK(std::fabs(legs[i] - mid) <= 1e-6 * (1.0 + mid));
  }
  DOCKHIL_FUZZ_CHECK(kin.checkLegs(legs).ok());
  (void)kin.checkPose(g.home_top_in_base);
  (void)kin.jacobian(g.home_top_in_base);
  return 0;
}
