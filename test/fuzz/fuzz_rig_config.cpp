// libFuzzer harness: the rig configuration (config::loadRigConfig) on a YAML file built from the
// fuzz input, with --set overrides, and then the start-up every program does with a loaded
// configuration (the platform URDF, the kinematics, the model of the first tick, the plant).
//
// Input: the YAML text, then optionally NUL-separated --set strings ("key.sub=value"): the text
// before the first NUL byte is the file, each later NUL-terminated piece one override. The file
// is written beside a copy of the reference config/stewart.urdf, so `urdf: stewart.urdf` works.
//
// Allowed outcomes: a RigConfig, or config::ConfigError (the documented error: file, line, key).
// Anything else leaving loadRigConfig, or anything but ConfigError leaving the start-up of a
// configuration that loadRigConfig accepted, escapes to libFuzzer as a crash: a finding.
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "dockhil/config/rig_config.h"
#include "dockhil/model/plant.h"
#include "dockhil/model/stewart.h"
#include "fuzz_support.h"

namespace {

std::string g_config_path;

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "fuzz_rig_config: cannot read %s\n", path.c_str());
    std::abort();
  }
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  auto& dir = dockhil::fuzz::TempDir::instance();
  dir.write("stewart.urdf", readFile(std::string(DOCKHIL_SOURCE_DIR) + "/config/stewart.urdf"));
  g_config_path = (dir.path() / "rig.yaml").string();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::size_t nul = input.find('\0');
  std::vector<std::string> overrides;
  if (nul != std::string_view::npos) {
    std::string_view rest = input.substr(nul + 1);
    while (!rest.empty() && overrides.size() < 8) {
      const std::size_t end = rest.find('\0');
      overrides.emplace_back(rest.substr(0, end));
      if (end == std::string_view::npos) break;
      rest = rest.substr(end + 1);
    }
  }
  dockhil::fuzz::TempDir::instance().write("rig.yaml", input.substr(0, nul));

  dockhil::config::RigConfig cfg;
  try {
    cfg = dockhil::config::loadRigConfig(g_config_path, overrides);
  } catch (const dockhil::config::ConfigError&) {
    return 0;  // refused with the documented error
  }

  // Accepted: the start-up of dockhil validate / dockhild (src/app/app_common.cpp loadRig, then
  // the model and the plant). The URDF may still be refused (ConfigError); nothing else may fail.
  dockhil::model::StewartGeometry geometry;
  try {
    geometry = dockhil::config::loadPlatform(cfg);
  } catch (const dockhil::config::ConfigError&) {
    return 0;
  }
  dockhil::config::resolveMounting(cfg, geometry);
  const dockhil::model::StewartKinematics kinematics(geometry);
  const dockhil::model::Pose start = dockhil::config::scenarioStartPose(cfg, kinematics);
  dockhil::model::Plant plant(cfg.plant, kinematics);
  plant.reset(0.0, start);
  return 0;
}
