// Strict configuration loading: the reference file loads, and every class of error (unknown key,
// wrong type, missing key, out of range, bad choice, bad override, unreadable file, bad YAML,
// non-physical inertia) is refused with a message naming the file, line and key.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>
#include <unordered_map>

#include "dockhil/config/rig_config.h"

namespace dockhil::config {
namespace {

const std::string kRef = std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml";

std::string readFile(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Writes a variant of the reference config next to it (so the relative URDF path still resolves).
std::string writeVariant(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_config";
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(std::string(DOCKHIL_SOURCE_DIR) + "/config/stewart.urdf", dir / "stewart.urdf",
                             std::filesystem::copy_options::overwrite_existing);
  const auto path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

std::string replaceOnce(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << "test setup: '" << from << "' not in the reference config";
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

int lineOf(const std::string& text, const std::string& needle) {
  const auto pos = text.find(needle);
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

std::string errorOf(const std::string& path, const std::vector<std::string>& overrides = {}) {
  try {
    (void)loadRigConfig(path, overrides);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(RigConfig, ReferenceFileLoads) {
  const RigConfig c = loadRigConfig(kRef);
  EXPECT_DOUBLE_EQ(c.rate_hz, 1000.0);
  EXPECT_DOUBLE_EQ(c.period_s, 1e-3);
  EXPECT_DOUBLE_EQ(c.active.mass_kg, 300.0);
  EXPECT_DOUBLE_EQ(c.plant.contact.stiffness_N_per_m, 1e5);
  EXPECT_EQ(c.compensation.mode, model::CompensationMode::kLeadPredict);
  EXPECT_TRUE(c.transport_delay_auto);
  EXPECT_NEAR(c.compensation.transport_delay_s, c.compensation.platform.delay_s + c.compensation_sensor_delay_s, 1e-15);
  EXPECT_EQ(c.platform.closures[3].leg_tip_link, "leg4_tip");
  EXPECT_EQ(c.validation.sweep_kp.size(), 3u);
  // rpy (pi, 0, 0): P's z points along the top's -z.
  EXPECT_NEAR((c.plant.P_in_top.orientation * model::Vec3::UnitZ() + model::Vec3::UnitZ()).norm(), 0.0, 1e-12);
}

TEST(RigConfig, UnknownKeyIsNamedWithItsLine) {
  const std::string text = replaceOnce(readFile(kRef), "  damping_Ns_per_m: 0.0\n",
                                       "  damping_Ns_per_m: 0.0\n  stifness_N_per_m: 3.0\n");
  const std::string path = writeVariant("unknown.yaml", text);
  const std::string err = errorOf(path);
  EXPECT_NE(err.find(path + ":" + std::to_string(lineOf(text, "stifness")) + ":"), std::string::npos) << err;
  EXPECT_NE(err.find("contact.stifness_N_per_m"), std::string::npos) << err;
  EXPECT_NE(err.find("unknown key"), std::string::npos) << err;
}

// A rig file's compliant mount gets the stability check at the sensor's range with file:line:col
// at contact.mount.mass_kg (not a plant error later): a 1e-4 kg body on the 1e5 N/m linear
// contact at 0.1 ms, h sqrt(k / m) = 3.16 (and with the lever, the mount's own stiffness: 3.18);
// 20 substeps (0.16) are taken.
TEST(RigConfig, AnUnstableCompliantMountInARigFileIsRefusedAtItsMass) {
  std::string text = readFile(kRef);
  const std::size_t from = text.find("\ncontact:"), to = text.find("\nsensor:");
  ASSERT_NE(from, std::string::npos);
  ASSERT_NE(to, std::string::npos);
  const std::string mount =
      "  mount: {stiffness_N_per_m: [1000, 1000, 1000], stiffness_Nm_per_rad: [100, 100, 100],\n"
      "          mass_kg: 1.0e-4, inertia_kgm2: [0.05, 0.05, 0.05]SUBSTEPS}\n";
  const std::string geometric =
      "\ncontact:\n"
      "  model: geometric\n"
      "  law: {type: linear, stiffness_N_per_m: 1.0e5}\n"
      "  active: {name: face, shapes: [{name: plane, type: halfspace}]}\n"
      "  passive: {name: ball,\n"
      "            shapes: [{name: ball, type: sphere, radius_m: 0.05, pose: {position_m: [0, 0, 0.05]}}]}\n" +
      mount;
  text = text.substr(0, from) + geometric + text.substr(to);
  text = replaceOnce(text, "approach_ramp_s: 0.05", "approach_ramp_s: 0.0");
  const std::string bad = replaceOnce(text, "SUBSTEPS", "");
  const std::string path = writeVariant("mount_unstable.yaml", bad);
  const std::string err = errorOf(path);
  EXPECT_NE(err.find(path + ":" + std::to_string(lineOf(bad, "mass_kg: 1.0e-4")) + ":"), std::string::npos) << err;
  EXPECT_NE(err.find("contact.mount.mass_kg"), std::string::npos) << err;
  EXPECT_NE(err.find("h omega 3.17"), std::string::npos) << err;
  EXPECT_NO_THROW((void)loadRigConfig(writeVariant("mount_substeps.yaml", replaceOnce(text, "SUBSTEPS", ", substeps: 20"))));
}

// The dockhil F/T profile's int16 counts must carry the sensor's range: the reference's former
// 2000 counts per N m clip at 32767 / 2000 = 16.4 N m, below sensor.range_torque_Nm 200 N m; and
// 50 counts per N carry 655 N, below a 2000 N range. Refused at the count key, naming the range's
// key and line; 160 /N m (32000 counts at 200 N m) and 16 /N (32000 at 2000 N) are taken.
TEST(RigConfig, AnInt16CountScaleBelowTheSensorsRangeIsRefusedNamingBothKeys) {
  std::string text = replaceOnce(readFile(kRef), "counts_per_Nm: 160.0", "counts_per_Nm: 2000.0");
  std::string path = writeVariant("counts_torque.yaml", text);
  std::string err = errorOf(path);
  EXPECT_NE(err.find(path + ":" + std::to_string(lineOf(text, "counts_per_Nm: 2000.0")) + ":"), std::string::npos) << err;
  EXPECT_NE(err.find("can.sensor.counts_per_Nm"), std::string::npos) << err;
  EXPECT_NE(err.find("+-16.38 N m"), std::string::npos) << err;
  EXPECT_NE(err.find("range 200 N m"), std::string::npos) << err;
  EXPECT_NE(err.find(":" + std::to_string(lineOf(text, "range_torque_Nm")) + ":"), std::string::npos) << err;
  EXPECT_NE(err.find("sensor.range_torque_Nm"), std::string::npos) << err;
  // The force: 50 /N against a 2000 N range (from the command line), then 16 /N.
  err = errorOf(kRef, {"sensor.range_force_N=2000.0"});
  EXPECT_NE(err.find("can.sensor.counts_per_N:"), std::string::npos) << err;
  EXPECT_NE(err.find("+-655.3 N"), std::string::npos) << err;
  EXPECT_NE(err.find("range 2000 N"), std::string::npos) << err;
  EXPECT_EQ(errorOf(kRef, {"sensor.range_force_N=2000.0", "can.sensor.counts_per_N=16.0"}), "");
  // At the limit: 32767 / 200 = 163.835 counts per N m reads a 200 N m load as 32767 (saturation).
  EXPECT_NE(errorOf(kRef, {"can.sensor.counts_per_Nm=163.835"}).find("counts_per_Nm"), std::string::npos);
  EXPECT_EQ(errorOf(kRef, {"can.sensor.counts_per_Nm=163.8"}), "");
}

TEST(RigConfig, WrongTypeIsNamed) {
  const std::string text = replaceOnce(readFile(kRef), "stiffness_N_per_m: 1.0e5", "stiffness_N_per_m: stiff");
  const std::string err = errorOf(writeVariant("type.yaml", text));
  EXPECT_NE(err.find(":" + std::to_string(lineOf(text, "stiffness_N_per_m: stiff")) + ":"), std::string::npos) << err;
  EXPECT_NE(err.find("contact.stiffness_N_per_m: expected a number > 0, got 'stiff'"), std::string::npos) << err;
}

TEST(RigConfig, TheCompensatorIsNeverToldThePlantsDelays) {
  // transport_delay_s: auto comes from the compensator's own keys; the plant's may differ.
  const RigConfig c = loadRigConfig(kRef, {"actuator.delay_s=0.0045", "sensor.delay_s=0.002"});
  EXPECT_NEAR(c.compensation.transport_delay_s, 0.004, 1e-15) << "platform.delay_s 0.003 + sensor_delay_s 0.001";
  const RigConfig d = loadRigConfig(kRef, {"compensation.platform.delay_s=0.0035", "compensation.sensor_delay_s=0.0008"});
  EXPECT_NEAR(d.compensation.transport_delay_s, 0.0045, 1e-15) << "0.8 ms of latency: the sample of the tick before, 1 ms old";
  EXPECT_DOUBLE_EQ(d.plant.actuator.delay_s, 0.003) << "and the plant keeps its own";
  // The sensor's part is the age of the newest sample at a tick's read, whole loop periods
  // (model::sampledSensorDelay): 1.2 ms of latency is 2 ms at 1 kHz; 1 ms is 2 ms at 500 Hz.
  const RigConfig e = loadRigConfig(kRef, {"compensation.sensor_delay_s=0.0012"});
  EXPECT_NEAR(e.compensation.transport_delay_s, 0.003 + 0.002, 1e-15);
  const RigConfig f = loadRigConfig(kRef, {"loop.rate_hz=500", "sensor.sample_rate_hz=500"});
  EXPECT_NEAR(f.compensation.transport_delay_s, 0.003 + 0.002, 1e-15);
  // An explicit transport delay is taken as it is.
  const RigConfig g = loadRigConfig(kRef, {"loop.rate_hz=500", "compensation.transport_delay_s=0.0041"});
  EXPECT_DOUBLE_EQ(g.compensation.transport_delay_s, 0.0041);
}

TEST(RigConfig, MissingKeyIsNamed) {
  const std::string text = replaceOnce(readFile(kRef), "  delay_s: 0.001\n", "");
  const std::string err = errorOf(writeVariant("missing.yaml", text));
  EXPECT_NE(err.find("missing required key 'sensor.delay_s'"), std::string::npos) << err;
}

TEST(RigConfig, OutOfRangeIsNamedWithTheRange) {
  const std::string text = replaceOnce(readFile(kRef), "rate_hz: 1000", "rate_hz: 20000");
  const std::string err = errorOf(writeVariant("range.yaml", text));
  EXPECT_NE(err.find("loop.rate_hz: expected a number [100, 4000], got 20000"), std::string::npos) << err;
  const std::string text2 = replaceOnce(readFile(kRef), "mass_kg: 300.0", "mass_kg: -300.0");
  const std::string err2 = errorOf(writeVariant("mass.yaml", text2));
  EXPECT_NE(err2.find("spacecraft.active.mass_kg: expected a number > 0, got -300"), std::string::npos) << err2;
}

TEST(RigConfig, BadChoiceListsTheAllowedValues) {
  const std::string text = replaceOnce(readFile(kRef), "mode: unilateral", "mode: sideways");
  const std::string err = errorOf(writeVariant("choice.yaml", text));
  EXPECT_NE(err.find("contact.mode: expected one of {unilateral, bilateral}, got 'sideways'"), std::string::npos)
      << err;
  const std::string text2 = replaceOnce(readFile(kRef), "mode: lead+predict", "mode: smith");
  const std::string err2 = errorOf(writeVariant("choice2.yaml", text2));
  EXPECT_NE(err2.find("compensation.mode: expected one of {none, lead, predict, lead+predict}"), std::string::npos)
      << err2;
}

TEST(RigConfig, NonPhysicalInertiaIsRefused) {
  const std::string text = replaceOnce(readFile(kRef), "[[40.0, 0.0, 0.0], [0.0, 40.0, 0.0], [0.0, 0.0, 30.0]]",
                                       "[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 30.0]]");
  const std::string err = errorOf(writeVariant("inertia.yaml", text));
  EXPECT_NE(err.find("spacecraft.active.inertia_kgm2"), std::string::npos) << err;
  EXPECT_NE(err.find("triangle inequality"), std::string::npos) << err;
  const std::string text2 = replaceOnce(readFile(kRef), "[[40.0, 0.0, 0.0], [0.0, 40.0, 0.0], [0.0, 0.0, 30.0]]",
                                        "[[40.0, 5.0, 0.0], [0.0, 40.0, 0.0], [0.0, 0.0, 30.0]]");
  EXPECT_NE(errorOf(writeVariant("inertia2.yaml", text2)).find("symmetric"), std::string::npos);
}

TEST(RigConfig, OverridesApplyAndBadOnesAreNamed) {
  const RigConfig c = loadRigConfig(kRef, {"compensation.kp=0.8", "contact.mode=bilateral", "scenario.approach_ramp_s=0"});
  EXPECT_DOUBLE_EQ(c.compensation.kp, 0.8);
  EXPECT_EQ(c.plant.contact.mode, model::ContactMode::kBilateral);
  EXPECT_NE(errorOf(kRef, {"compensation.gain=2"}).find("has no key 'compensation.gain'"), std::string::npos);
  EXPECT_NE(errorOf(kRef, {"compensation.kp"}).find("expected key=value"), std::string::npos);
  EXPECT_NE(errorOf(kRef, {"compensation=3"}).find("is a section"), std::string::npos);
  const std::string err = errorOf(kRef, {"compensation.kp=-1"});
  EXPECT_NE(err.find("--set compensation.kp: expected a number (0, 10], got -1"), std::string::npos) << err;
}

TEST(RigConfig, TelemetryLogFileIsOptionalAndOverridable) {
  // The reference file names the key with "" (no log).
  const RigConfig ref = loadRigConfig(kRef);
  ASSERT_TRUE(ref.executive.present);
  EXPECT_EQ(ref.executive.telemetry.log_file, "");
  // --set gives a path, kept as written (relative to the working directory, not the config file).
  const RigConfig set = loadRigConfig(kRef, {"executive.telemetry.log_file=runs/latest/session.lcmlog"});
  EXPECT_EQ(set.executive.telemetry.log_file, "runs/latest/session.lcmlog");
  // Optional: a file without the key loads with no log.
  const std::string key_line = "    log_file: \"\"";
  const std::string text = readFile(kRef);
  const auto at = text.find(key_line);
  ASSERT_NE(at, std::string::npos) << "test setup: no log_file line in the reference config";
  const std::string without = text.substr(0, at) + text.substr(text.find('\n', at) + 1);
  const RigConfig none = loadRigConfig(writeVariant("nolog.yaml", without));
  EXPECT_EQ(none.executive.telemetry.log_file, "");
  EXPECT_EQ(none.executive.telemetry.stats_decimation, ref.executive.telemetry.stats_decimation);
  // A value that is not a string is named.
  const std::string list = replaceOnce(text, key_line, "    log_file: [a, b]");
  const std::string err = errorOf(writeVariant("loglist.yaml", list));
  EXPECT_NE(err.find("executive.telemetry.log_file: expected a string"), std::string::npos) << err;
  EXPECT_NE(err.find(":" + std::to_string(lineOf(list, "log_file: [a, b]")) + ":"), std::string::npos) << err;
}

TEST(RigConfig, UnreadableOrInvalidFiles) {
  EXPECT_NE(errorOf("/nonexistent/rig.yaml").find("/nonexistent/rig.yaml: cannot open"), std::string::npos);
  const std::string path = writeVariant("broken.yaml", "loop: {rate_hz: [1000\n");
  const std::string err = errorOf(path);
  EXPECT_NE(err.find(path + ":"), std::string::npos) << err;
  EXPECT_NE(err.find("not valid YAML"), std::string::npos) << err;
  EXPECT_NE(errorOf(writeVariant("list.yaml", "- 1\n- 2\n")).find("top level must be a mapping"), std::string::npos);
}

TEST(RigConfig, WrongClosureCountIsRefused) {
  const std::string text = replaceOnce(readFile(kRef), "    - {leg_tip_link: leg6_tip, top_anchor_link: top_anchor6}\n", "");
  const std::string err = errorOf(writeVariant("closures.yaml", text));
  EXPECT_NE(err.find("platform.loop_closures: expected 6 loop closures (one per leg), got 5"), std::string::npos) << err;
}

TEST(RigConfig, CanSectionLoadsAndEveryBusPassesTheLoadCheck) {
  const RigConfig c = loadRigConfig(kRef);
  ASSERT_TRUE(c.can.present);
  EXPECT_EQ(c.can.buses.size(), 6u);
  EXPECT_EQ(c.can.master.drives[3].node_id, 4);
  EXPECT_EQ(c.can.master.drives[3].port, 3);
  EXPECT_EQ(c.can.sensor_bus, 5);
  EXPECT_DOUBLE_EQ(c.can.master.cycle_s, 1e-3);
  for (const auto& in : busLoadInputs(c.can, c.rate_hz, c.plant.sensor.sample_rate_hz)) {
    EXPECT_LE(io::computeBusLoad(in).utilisation, 0.70) << in.bus;
  }
}

TEST(RigConfig, TwoDrivesOnOneClassicBusAtOneKilohertzAreRefusedWithTheNumbers) {
  const std::string text = replaceOnce(readFile(kRef), "{node_id: 2, bus: leg2,", "{node_id: 2, bus: leg1,");
  const std::string err = errorOf(writeVariant("busload.yaml", text));
  EXPECT_NE(err.find("leg1 (vcan0): worst-case bus load"), std::string::npos) << err;
  EXPECT_NE(err.find("exceeds the 70 % limit"), std::string::npos) << err;
  EXPECT_NE(err.find("lower loop.rate_hz"), std::string::npos) << err;
}

TEST(RigConfig, CanSectionErrorsNameTheKey) {
  const std::string text = replaceOnce(readFile(kRef), "{node_id: 3, bus: leg3,", "{node_id: 3, bus: leg9,");
  EXPECT_NE(errorOf(writeVariant("nobus.yaml", text)).find("can.drives[2].bus: no bus named 'leg9'"),
            std::string::npos);
  const std::string text2 = replaceOnce(readFile(kRef), "{node_id: 3, bus: leg3,", "{node_id: 2, bus: leg3,");
  EXPECT_NE(errorOf(writeVariant("dupnode.yaml", text2)).find("node id 2 is already used by drive 2"),
            std::string::npos);
}

// ---- CAN FD frames (can.buses[i].fd_frames) ------------------------------------------------------

/// The reference config with every bus CAN FD at 1 Mbit/s nominal and `data` bit/s in the data
/// phase, the cyclic frames as FD frames.
std::string fdVariant(double data) {
  std::string text = readFile(kRef);
  for (int i = 0; i < 6; ++i) {
    const std::string from = "interface: vcan" + std::to_string(i) + ", bitrate: 1000000, fd: false, data_bitrate: 0}";
    char to[160];
    std::snprintf(to, sizeof to, "interface: vcan%d, bitrate: 1000000, fd: true, data_bitrate: %.0f, fd_frames: true}", i,
                  data);
    text = replaceOnce(text, from, to);
  }
  return text;
}

TEST(RigConfig, FdFramesOnAClassicBusAreRefusedNamingTheKey) {
  const std::string text = replaceOnce(readFile(kRef), "interface: vcan2, bitrate: 1000000, fd: false, data_bitrate: 0}",
                                       "interface: vcan2, bitrate: 1000000, fd: false, data_bitrate: 0, fd_frames: true}");
  const std::string path = writeVariant("fd_on_classic.yaml", text);
  const std::string err = errorOf(path);
  EXPECT_NE(err.find("can.buses[2].fd_frames"), std::string::npos) << err;
  EXPECT_NE(err.find("classic (fd: false)"), std::string::npos) << err;
  EXPECT_NE(err.find(":" + std::to_string(lineOf(text, "interface: vcan2")) + ":"), std::string::npos) << err;
  // Optional: the reference buses have no fd_frames and nothing travels as FD.
  EXPECT_TRUE(fdFraming(loadRigConfig(kRef).can).empty());
}

TEST(RigConfig, FdFramingNamesTheCyclicFramesOfEachBus) {
  const RigConfig c = loadRigConfig(writeVariant("fd_all.yaml", fdVariant(5e6)));
  const std::vector<io::FdFraming> f = fdFraming(c.can);
  ASSERT_EQ(f.size(), 6u);
  // leg1: drive 1's RPDO1 (0x201) and TPDO1 (0x181), SYNC, the lockstep acknowledgement (0x6F0),
  // the heartbeats of drive 1 (0x701) and of the master (node 127: 0x77F), CiA 1301's FD frames.
  std::vector<std::uint32_t> leg1 = f[0].ids, leg6 = f[5].ids, leg3 = f[2].ids;
  std::sort(leg1.begin(), leg1.end());
  std::sort(leg3.begin(), leg3.end());
  std::sort(leg6.begin(), leg6.end());
  EXPECT_EQ(leg1, (std::vector<std::uint32_t>{0x080, 0x181, 0x201, 0x6F0, 0x701, 0x77F}));
  EXPECT_EQ(leg3, (std::vector<std::uint32_t>{0x080, 0x183, 0x203, 0x703, 0x77F}));
  // leg6: drive 6 and the dockhil F/T profile's frames A and B (data_base_id 0x001 and 0x002).
  EXPECT_EQ(leg6, (std::vector<std::uint32_t>{0x001, 0x002, 0x080, 0x186, 0x206, 0x706, 0x77F}));
  for (const auto& b : f) {
    EXPECT_TRUE(b.enabled);
    EXPECT_TRUE(b.brs);
  }
  // Without a data bit rate the frames are FD without bit-rate switch: longer than classic ones
  // (leg6 at 745 µs per tick, refused at 1 kHz), so at 500 Hz.
  EXPECT_FALSE(fdFraming(loadRigConfig(writeVariant("fd_nobrs.yaml", fdVariant(0)), {"loop.rate_hz=500"}).can)[0].brs);
  EXPECT_NE(errorOf(writeVariant("fd_nobrs.yaml", fdVariant(0))).find("enable CAN FD bit-rate switching"),
            std::string::npos);
}

TEST(RigConfig, FdBusLoadAgainstHandCountedIso11898Frames) {
  // Hand count (ISO 11898-1:2015), base identifier, BRS, 1 Mbit/s nominal, 5 Mbit/s data:
  //   arbitration SOF + 11 id + RRS + IDE + FDF + res + BRS = 17, worst-case stuff floor(16/4)
  //   = 4, ACK + ACK delimiter + 7 EOF + 3 IFS = 12: 33 nominal bits = 33 µs for every FD frame;
  //   data phase ESI + DLC = 5, 8n data, stuff floor((17 + 5 + 8n - 1)/4) - 4, stuff count 4,
  //   CRC17, 6 fixed stuff bits, CRC delimiter 1:
  //   n = 0 (SYNC): 5 + 1 + 4 + 17 + 6 + 1 = 34 bits = 6.8 µs      → 39.8 µs
  //   n = 6 (PDOs): 53 + 13 + 28 = 94 bits = 18.8 µs             → 51.8 µs
  //   n = 8 (F/T, ack): 69 + 17 + 28 = 114 bits = 22.8 µs        → 55.8 µs
  //   n = 1 (heartbeat, FD per CiA 1301): 13 + floor(29/4) - 4 = 3 + 28 = 44 bits = 8.8 µs → 41.8 µs
  //   (the classic heartbeat: 34 + 8 + 13 + floor(41/4) = 65 bits = 65 µs).
  // leg1: SYNC, RPDO, TPDO, 2 heartbeats (drive, master), ack: 39.8 + 103.6 + 83.6 + 55.8 µs;
  // leg6: SYNC, RPDO, TPDO, 2 heartbeats, 2 F/T frames:        39.8 + 103.6 + 83.6 + 111.6 µs.
  const RigConfig c = loadRigConfig(writeVariant("fd_load.yaml", fdVariant(5e6)));
  const auto inputs = busLoadInputs(c.can, 1000.0, 1000.0);
  ASSERT_EQ(inputs.size(), 6u);
  EXPECT_NEAR(io::computeBusLoad(inputs[0]).time_per_tick_us, 282.8, 1e-9);
  EXPECT_NEAR(io::computeBusLoad(inputs[2]).time_per_tick_us, 227.0, 1e-9);
  EXPECT_NEAR(io::computeBusLoad(inputs[5]).time_per_tick_us, 338.6, 1e-9);
  // The highest loop rate the config accepts is leg6's: 0.70 / 338.6 µs = 2067 Hz.
  EXPECT_NEAR(io::maxLoopRateHz(io::computeBusLoad(inputs[5]), 0.70), 0.70e6 / 338.6, 1e-6);
  EXPECT_EQ(errorOf(writeVariant("fd_2000.yaml", fdVariant(5e6)), {"loop.rate_hz=2000", "sensor.sample_rate_hz=2000"}), "");
  const std::string err = errorOf(writeVariant("fd_2100.yaml", fdVariant(5e6)), {"loop.rate_hz=2100"});
  EXPECT_NE(err.find("leg6 (vcan5): worst-case bus load"), std::string::npos) << err;
  EXPECT_NE(err.find("2067 Hz"), std::string::npos) << err;
  // The same buses with classic frames (fd: true but no fd_frames) are refused at 1100 Hz:
  // every cyclic frame is a classic one (leg6: 55 + 2×115 + 130 + 2×135 = 685 µs at 1250 Hz).
  std::string classic_frames = fdVariant(5e6);
  for (std::size_t p = classic_frames.find(", fd_frames: true"); p != std::string::npos;
       p = classic_frames.find(", fd_frames: true"))
    classic_frames.erase(p, std::string(", fd_frames: true").size());
  EXPECT_NE(errorOf(writeVariant("fd_noframes.yaml", classic_frames), {"loop.rate_hz=1100"}).find("leg6 (vcan5)"),
            std::string::npos);
}

TEST(RigConfig, RealtimeLatencyKeysAreOptionalAndChecked) {
  const RigConfig ref = loadRigConfig(kRef);
  EXPECT_EQ(ref.executive.realtime.cpu_dma_latency_us, -1);
  EXPECT_EQ(ref.executive.realtime.helper_cpu, -1);
  EXPECT_EQ(ref.executive.realtime.wake_ahead_us, 0);
  const std::string base = readFile(kRef);
  const std::string with = replaceOnce(base, "    prefault_stack_kib: 256",
                                       "    prefault_stack_kib: 256\n    cpu_dma_latency_us: 0\n    helper_cpu: 0\n"
                                       "    wake_ahead_us: 100");
  const RigConfig c = loadRigConfig(writeVariant("rt_keys.yaml", with));
  EXPECT_EQ(c.executive.realtime.cpu_dma_latency_us, 0);
  EXPECT_EQ(c.executive.realtime.helper_cpu, 0);
  EXPECT_EQ(c.executive.realtime.wake_ahead_us, 100);
  // The helper threads on the loop's own CPU defeat the purpose.
  const std::string same = replaceOnce(with, "    cpu: -1", "    cpu: 0");
  std::string err = errorOf(writeVariant("rt_same_cpu.yaml", same));
  EXPECT_NE(err.find("executive.realtime.helper_cpu: expected a CPU other than executive.realtime.cpu"),
            std::string::npos) << err;
  // Spinning half the period or more is refused (at 1 kHz: 500 us).
  err = errorOf(writeVariant("rt_spin.yaml", replaceOnce(with, "wake_ahead_us: 100", "wake_ahead_us: 500")));
  EXPECT_NE(err.find("executive.realtime.wake_ahead_us: expected less than half the loop period"), std::string::npos)
      << err;
  err = errorOf(writeVariant("rt_dma.yaml", replaceOnce(with, "cpu_dma_latency_us: 0", "cpu_dma_latency_us: -2")));
  EXPECT_NE(err.find("executive.realtime.cpu_dma_latency_us"), std::string::npos) << err;
}

std::string withoutLine(const std::string& text, const std::string& line_start) {
  const auto at = text.find(line_start);
  EXPECT_NE(at, std::string::npos) << "test setup: '" << line_start << "' not in the reference config";
  if (at == std::string::npos) return text;
  return text.substr(0, at) + text.substr(text.find('\n', at) + 1);
}

TEST(RigConfig, RunTimeIsBoundedBecauseItSizesTheDaemonsBuffers) {
  EXPECT_EQ(kMaxRunS, 3600.0);
  EXPECT_DOUBLE_EQ(loadRigConfig(kRef, {"executive.run_s=3600"}).executive.run_s, 3600.0);
  const std::string err = errorOf(kRef, {"executive.run_s=1e12"});
  EXPECT_NE(err.find("--set executive.run_s: expected a number [0, 3600] s"), std::string::npos) << err;
  EXPECT_NE(err.find("got 1e+12"), std::string::npos) << err;
  const std::string text = replaceOnce(readFile(kRef), "  run_s: 0.0", "  run_s: 3600.5");
  const std::string err2 = errorOf(writeVariant("run_s.yaml", text));
  EXPECT_NE(err2.find(":" + std::to_string(lineOf(text, "run_s: 3600.5")) + ":"), std::string::npos) << err2;
  EXPECT_NE(err2.find("executive.run_s: expected a number [0, 3600] s"), std::string::npos) << err2;
}

TEST(RigConfig, AYamlAliasThatContainsItselfOrExpandsToMillionsIsRefused) {
  // The fuzzer's finding (fuzz_rig_config, session 5): an alias inside the node it names made the
  // loader's walk over the document recurse until the stack overflowed.
  const std::string cyc = writeVariant("alias_cycle.yaml", "loop: &l {rcecraft: *l\n}\nspacecraft: *l\n");
  const std::string err = errorOf(cyc);
  EXPECT_NE(err.find("alias_cycle.yaml:1:"), std::string::npos) << err;
  EXPECT_NE(err.find("a YAML alias refers to a node that contains it (a cycle)"), std::string::npos) << err;
  // A shared subtree is no cycle: the reference with one section given again by alias loads the same.
  const std::string ref = readFile(kRef);
  ASSERT_NE(ref.find("\nloop:\n"), std::string::npos);
  const std::string shared = writeVariant("alias_shared.yaml", replaceOnce(ref, "\nloop:\n", "\nloop: &s\n") + "x_shared: *s\n");
  const std::string err_shared = errorOf(shared);
  EXPECT_EQ(err_shared.find("(a cycle)"), std::string::npos) << err_shared;  // refused for the unknown key only
  EXPECT_NE(err_shared.find("x_shared"), std::string::npos) << err_shared;
  // Ten levels of ten aliases each: 10^10 nodes expanded.
  std::string laughs = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 10; ++i) {
    laughs += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) laughs += std::string(k ? ", " : "") + "*a" + std::to_string(i - 1);
    laughs += "]\n";
  }
  const std::string err_laughs = errorOf(writeVariant("alias_laughs.yaml", laughs));
  EXPECT_NE(err_laughs.find("more than 200000 YAML nodes once the aliases are expanded"), std::string::npos) << err_laughs;
  // Deeper than 64 levels.
  const std::string deep = "loop: " + std::string(70, '[') + std::string(70, ']') + "\n";
  EXPECT_NE(errorOf(writeVariant("deep.yaml", deep)).find("nested deeper than 64 levels"), std::string::npos);
  // The same through --set.
  const std::string err_set = errorOf(kRef, {"loop=&l {a: *l}"});
  EXPECT_NE(err_set.find("--set loop=&l {a: *l}"), std::string::npos) << err_set;
  EXPECT_NE(err_set.find("(a cycle)"), std::string::npos) << err_set;
}

TEST(RigConfig, TareTimesAreBoundedBecauseSampleCountsDeriveFromThem) {
  EXPECT_EQ(kMaxTareS, 60.0);
  EXPECT_DOUBLE_EQ(loadRigConfig(kRef, {"validation.tare_s=60"}).validation.tare_s, 60.0);
  EXPECT_DOUBLE_EQ(loadRigConfig(kRef, {"executive.tare_s=60"}).executive.tare_s, 60.0);
  // 1e10 s at 1 kHz would be 5e12 samples: beyond an int (the unattended session's count).
  const std::string err = errorOf(kRef, {"validation.tare_s=1e10"});
  EXPECT_NE(err.find("--set validation.tare_s: expected a number [0, 60]"), std::string::npos) << err;
  const std::string err2 = errorOf(kRef, {"executive.tare_s=60.5"});
  EXPECT_NE(err2.find("--set executive.tare_s: expected a number (0, 60]"), std::string::npos) << err2;
  const std::string err3 = errorOf(kRef, {"executive.tare_s=0"});
  EXPECT_NE(err3.find("--set executive.tare_s: expected a number (0, 60]"), std::string::npos) << err3;
}

TEST(RigConfig, NoHeartbeatConsumerOnTheDrivesNeedsAnExplicitKey) {
  EXPECT_EQ(loadRigConfig(kRef).can.master.drive_consumer_ms, 150);
  const std::string err = errorOf(kRef, {"can.heartbeat.drive_consumer_ms=0"});
  EXPECT_NE(err.find("--set can.heartbeat.drive_consumer_ms: 0 switches off the drives' own stop"), std::string::npos)
      << err;
  EXPECT_NE(err.find("can.heartbeat.allow_no_consumer: true"), std::string::npos) << err;
  // --set both (the reference file names the key with false).
  const RigConfig set = loadRigConfig(kRef, {"can.heartbeat.allow_no_consumer=true", "can.heartbeat.drive_consumer_ms=0"});
  EXPECT_EQ(set.can.master.drive_consumer_ms, 0);
  // Allowing it does not force it: a consumer time is still used as given.
  EXPECT_EQ(loadRigConfig(kRef, {"can.heartbeat.allow_no_consumer=true"}).can.master.drive_consumer_ms, 150);
  // Optional, false by default: a file without the key refuses 0 too, at the line of the 0.
  const std::string text = withoutLine(readFile(kRef), "    allow_no_consumer:");
  const std::string consumer = "    drive_consumer_ms: 150";
  const std::string refused = replaceOnce(text, consumer, "    drive_consumer_ms: 0");
  const std::string err2 = errorOf(writeVariant("noconsumer_refused.yaml", refused));
  EXPECT_NE(err2.find(":" + std::to_string(lineOf(refused, "drive_consumer_ms: 0")) + ":"), std::string::npos) << err2;
  EXPECT_NE(err2.find("can.heartbeat.drive_consumer_ms: 0 switches off"), std::string::npos) << err2;
  EXPECT_EQ(loadRigConfig(writeVariant("noallow.yaml", text)).can.master.drive_consumer_ms, 150);
  const std::string err3 = errorOf(kRef, {"can.heartbeat.allow_no_consumer=sometimes"});
  EXPECT_NE(err3.find("can.heartbeat.allow_no_consumer: expected true or false"), std::string::npos) << err3;
}

TEST(RigConfig, SensorDisorderKeysAreOptionalWithDefaultsAndChecked) {
  const RigConfig ref = loadRigConfig(kRef);
  EXPECT_EQ(ref.can.sensor.disorder_limit, 4);
  EXPECT_EQ(ref.can.sensor.disorder_window_periods, 1000);
  const RigConfig set = loadRigConfig(kRef, {"can.sensor.disorder_limit=0", "can.sensor.disorder_window_periods=50"});
  EXPECT_EQ(set.can.sensor.disorder_limit, 0);
  EXPECT_EQ(set.can.sensor.disorder_window_periods, 50);
  const std::string without =
      withoutLine(withoutLine(readFile(kRef), "    disorder_limit:"), "    disorder_window_periods:");
  const RigConfig def = loadRigConfig(writeVariant("nodisorder.yaml", without));
  EXPECT_EQ(def.can.sensor.disorder_limit, io::FtProtocolConfig{}.disorder_limit);
  EXPECT_EQ(def.can.sensor.disorder_window_periods, io::FtProtocolConfig{}.disorder_window_periods);
  const std::string err = errorOf(kRef, {"can.sensor.disorder_limit=65"});
  EXPECT_NE(err.find("can.sensor.disorder_limit: expected an integer [0, 64], got 65"), std::string::npos) << err;
  const std::string err2 = errorOf(kRef, {"can.sensor.disorder_window_periods=0"});
  EXPECT_NE(err2.find("can.sensor.disorder_window_periods: expected an integer [1, 1000000], got 0"), std::string::npos)
      << err2;
}

TEST(RigConfig, LegJerkLimitIsOptionalWithTheMeasuredDefault) {
  EXPECT_DOUBLE_EQ(loadRigConfig(kRef).executive.safety.leg_jerk_mps3, 3.5e4);
  const RigConfig def = loadRigConfig(writeVariant("nojerk.yaml", withoutLine(readFile(kRef), "    leg_jerk_mps3:")));
  EXPECT_DOUBLE_EQ(def.executive.safety.leg_jerk_mps3, SafetyConfig{}.leg_jerk_mps3);
  EXPECT_DOUBLE_EQ(loadRigConfig(kRef, {"executive.safety.leg_jerk_mps3=1e4"}).executive.safety.leg_jerk_mps3, 1e4);
  const std::string err = errorOf(kRef, {"executive.safety.leg_jerk_mps3=0"});
  EXPECT_NE(err.find("executive.safety.leg_jerk_mps3: expected a number > 0, got 0"), std::string::npos) << err;
}

TEST(RigConfig, StopSeparationKeysAreOptionalOffAndChecked) {
  const RigConfig ref = loadRigConfig(kRef);
  EXPECT_EQ(ref.executive.motion.separation_m, 0.0);  // off: the stop is one move home
  EXPECT_EQ(ref.executive.motion.separation_speed_mps, 0.0);
  const std::string anchor = "    settle_s: 0.1\n";
  auto with = [&](const std::string& name, const std::string& keys) {
    return writeVariant(name, replaceOnce(readFile(kRef), anchor, anchor + keys));
  };
  const RigConfig on = loadRigConfig(with("sep.yaml", "    separation_m: 0.05\n    separation_speed_mps: 0.04\n"));
  EXPECT_DOUBLE_EQ(on.executive.motion.separation_m, 0.05);
  EXPECT_DOUBLE_EQ(on.executive.motion.separation_speed_mps, 0.04);
  struct Bad {
    const char* name;
    std::string keys, key, why;
  };
  const Bad bad[] = {
      {"sep_neg.yaml", "    separation_m: -0.01\n", "executive.motion.separation_m", "expected a number [0, 0.5], got -0.01"},
      {"sep_far.yaml", "    separation_m: 0.6\n", "executive.motion.separation_m", "got 0.6"},
      {"sep_v0.yaml", "    separation_m: 0.05\n    separation_speed_mps: 0.0\n", "executive.motion.separation_speed_mps",
       "got 0"},
      {"sep_vfast.yaml", "    separation_m: 0.05\n    separation_speed_mps: 1.5\n",
       "executive.motion.separation_speed_mps", "got 1.5"},
  };
  for (const Bad& b : bad) {
    const std::string path = with(b.name, b.keys);
    const std::string err = errorOf(path);
    const int line = lineOf(readFile(path), b.key == "executive.motion.separation_m" ? "separation_m:" : "separation_speed_mps:");
    EXPECT_NE(err.find(std::string(b.name) + ":" + std::to_string(line) + ":"), std::string::npos) << err;
    EXPECT_NE(err.find(b.key), std::string::npos) << err;
    EXPECT_NE(err.find(b.why), std::string::npos) << err;
  }
  // A speed without a separation loads (it acts once separation_m > 0: `--set
  // executive.motion.separation_m=0` turns the separation off in a file that has both).
  EXPECT_DOUBLE_EQ(loadRigConfig(with("sep_off.yaml", "    separation_m: 0.0\n    separation_speed_mps: 0.05\n"))
                       .executive.motion.separation_m,
                   0.0);
  // Above the configured leg velocity limit: refused naming both numbers.
  const std::string fast = writeVariant(
      "sep_leg.yaml", replaceOnce(replaceOnce(readFile(kRef), anchor, anchor + "    separation_m: 0.05\n    separation_speed_mps: 0.3\n"),
                                  "    leg_velocity_mps: 0.0", "    leg_velocity_mps: 0.2"));
  const std::string err = errorOf(fast);
  EXPECT_NE(err.find("executive.motion.separation_speed_mps"), std::string::npos) << err;
  EXPECT_NE(err.find("0.3 m/s is above executive.safety.leg_velocity_mps 0.2 m/s"), std::string::npos) << err;
  // With leg_velocity_mps 0 (the reference: the URDF's limit, 0.5 m/s in config/stewart.urdf's
  // header) the speed is checked once the URDF is read: the given speed, or max_speed_mps when
  // it is absent. 0.5 m/s itself loads.
  auto platformError = [&](const std::string& keys) {
    const RigConfig c = loadRigConfig(with("sep_urdf.yaml", keys));
    try {
      (void)loadPlatform(c);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(platformError("    separation_m: 0.05\n    separation_speed_mps: 0.5\n"), "");
  const std::string e1 = platformError("    separation_m: 0.05\n    separation_speed_mps: 0.6\n");
  EXPECT_NE(e1.find("executive.motion.separation_speed_mps 0.6 m/s (the separating stop's peak speed) is above the URDF's leg "
                    "velocity limit (executive.safety.leg_velocity_mps 0), 0.5 m/s"),
            std::string::npos)
      << e1;
  const std::string ref_text = readFile(kRef);
  ASSERT_NE(ref_text.find("    max_speed_mps: 0.02\n"), std::string::npos);
  const std::string fast_home = writeVariant(
      "sep_home.yaml", replaceOnce(replaceOnce(ref_text, anchor, anchor + "    separation_m: 0.05\n"), "    max_speed_mps: 0.02\n",
                                   "    max_speed_mps: 0.7\n"));
  std::string e2;
  try {
    (void)loadPlatform(loadRigConfig(fast_home));
  } catch (const ConfigError& e) {
    e2 = e.what();
  }
  EXPECT_NE(e2.find("executive.motion.max_speed_mps (separation_speed_mps absent) 0.7 m/s"), std::string::npos) << e2;
}

TEST(RigConfig, PredictorEstimatorBandwidthIsOptionalAndChecked) {
  EXPECT_DOUBLE_EQ(loadRigConfig(kRef).compensation.estimator_bandwidth_hz, 0.0);
  const RigConfig def =
      loadRigConfig(writeVariant("noest.yaml", withoutLine(readFile(kRef), "  estimator_bandwidth_hz:")));
  EXPECT_DOUBLE_EQ(def.compensation.estimator_bandwidth_hz, 0.0);
  EXPECT_DOUBLE_EQ(loadRigConfig(kRef, {"compensation.estimator_bandwidth_hz=30"}).compensation.estimator_bandwidth_hz,
                   30.0);
  // At 1 kHz the estimator must stay below 0.4 x Nyquist (200 Hz), like every filter frequency.
  const std::string err = errorOf(kRef, {"compensation.estimator_bandwidth_hz=200"});
  EXPECT_NE(err.find("compensation.estimator_bandwidth_hz"), std::string::npos) << err;
  EXPECT_NE(errorOf(kRef, {"compensation.estimator_bandwidth_hz=-1"}).find("compensation.estimator_bandwidth_hz"),
            std::string::npos);
}

TEST(RigConfig, ADirectoryIsNotAConfigurationFile) {
  const auto dir = std::filesystem::temp_directory_path() / "dockhil_test_config_dir";
  std::filesystem::create_directories(dir);
  const std::string err = errorOf(dir.string());
  EXPECT_NE(err.find(dir.string() + ": is a directory, expected a configuration file (YAML)"), std::string::npos)
      << err;
}

TEST(RigConfig, InitialStatesReproduceTheScenarioRelativeState) {
  RigConfig c = loadRigConfig(kRef, {"scenario.initial_twist_in_A.angular_radps=[0.01, -0.02, 0.03]",
                                     "scenario.initial_P_in_A.rpy_rad=[0.05, 0.0, -0.1]"});
  model::BodyState a, p;
  initialStates(c, a, p);
  // Recompute the relative state from the body states independently.
  const model::Pose A_in_I = model::Pose{a.position_m, a.attitude} * c.active.port_in_body;
  const model::Pose P_in_I = model::Pose{p.position_m, p.attitude} * c.passive.port_in_body;
  const model::Pose P_in_A = A_in_I.inverse() * P_in_I;
  EXPECT_LT((P_in_A.position_m - c.scenario.initial_P_in_A.position_m).norm(), 1e-12);
  EXPECT_LT(model::rotationVector(P_in_A.orientation * c.scenario.initial_P_in_A.orientation.conjugate()).norm(), 1e-12);
  const model::Vec3 w2_I = p.attitude * p.rate_radps;
  const model::Vec3 vP_I = p.velocity_mps + w2_I.cross(P_in_I.position_m - p.position_m);
  EXPECT_LT((A_in_I.orientation.conjugate() * vP_I - c.scenario.initial_twist_in_A.linear_mps).norm(), 1e-12);
  EXPECT_LT((A_in_I.orientation.conjugate() * w2_I - c.scenario.initial_twist_in_A.angular_radps).norm(), 1e-12);
}

}  // namespace
}  // namespace dockhil::config

namespace dockhil::config {
namespace {

TEST(RigConfig, RealisticPresetIncludesTheReferenceAndEveryEffectActs) {
  const RigConfig ref = loadRigConfig(kRef);
  EXPECT_FALSE(ref.plant.actuator.effects.any());
  EXPECT_EQ(ref.plant.sensor.mount_frequency_hz, 0.0);
  const RigConfig r = loadRigConfig(std::string(DOCKHIL_SOURCE_DIR) + "/config/presets/realistic.yaml");
  const auto& a = r.plant.actuator;
  EXPECT_DOUBLE_EQ(a.effects.resonance_hz, 45.0);
  EXPECT_DOUBLE_EQ(a.effects.coulomb_N, 2.0);
  EXPECT_DOUBLE_EQ(a.effects.backlash_m, 5e-6);
  EXPECT_DOUBLE_EQ(a.effects.payload_kg, 24.0);
  EXPECT_DOUBLE_EQ(a.spread.frequency_scale[1], 1.03);
  EXPECT_DOUBLE_EQ(r.plant.sensor.mount_frequency_hz, 150.0);
  // Everything it does not name is the reference's, the URDF found relative to the reference.
  EXPECT_EQ(r.plant.actuator.natural_frequency_hz, ref.plant.actuator.natural_frequency_hz);
  EXPECT_EQ(r.compensation.platform.natural_frequency_hz, ref.compensation.platform.natural_frequency_hz);
  EXPECT_EQ(r.platform.urdf_path, ref.platform.urdf_path);
  EXPECT_TRUE(r.validation.metrics_fit);
  // --set reaches keys of the included file too.
  const RigConfig s = loadRigConfig(std::string(DOCKHIL_SOURCE_DIR) + "/config/presets/realistic.yaml",
                                    {"actuator.delay_s=0.004", "actuator.backlash_m=0"});
  EXPECT_DOUBLE_EQ(s.plant.actuator.delay_s, 0.004);
  EXPECT_EQ(s.plant.actuator.effects.backlash_m, 0.0);
}

TEST(RigConfig, IncludeErrorsNameTheFileTheKeyCameFrom) {
  const std::string base = writeVariant("inc_base.yaml", replaceOnce(readFile(kRef), "  backlash_m: 0.0", "  backlash_m: -1.0"));
  const std::string over = writeVariant("inc_over.yaml", "include: inc_base.yaml\nactuator:\n  payload_kg: 3.0\n");
  std::string err = errorOf(over);
  EXPECT_NE(err.find("inc_base.yaml:"), std::string::npos) << err;
  EXPECT_NE(err.find("actuator.backlash_m"), std::string::npos) << err;
  const std::string ok = writeVariant("inc_base2.yaml", readFile(kRef));
  const std::string bad = writeVariant("inc_over2.yaml", "include: inc_base2.yaml\nactuator:\n  payload_kg: 3.0\n  moving_mass_kg: 25.0\n  nonsense: 1\n");
  err = errorOf(bad);
  EXPECT_NE(err.find("inc_over2.yaml:5:"), std::string::npos) << err;
  EXPECT_NE(err.find("unknown key"), std::string::npos) << err;
  // payload without the moving mass the servo was tuned for: refused, naming the key.
  const std::string nomass = writeVariant("inc_over3.yaml", "include: inc_base2.yaml\nactuator:\n  payload_kg: 3.0\n");
  err = errorOf(nomass);
  EXPECT_NE(err.find("moving_mass_kg"), std::string::npos) << err;
  const std::string cyc = writeVariant("inc_cycle.yaml", "include: inc_cycle.yaml\n");
  EXPECT_NE(errorOf(cyc).find("includes itself"), std::string::npos) << errorOf(cyc);
  const std::string missing = writeVariant("inc_missing.yaml", "include: nowhere.yaml\n");
  EXPECT_NE(errorOf(missing).find("inc_missing.yaml:1:"), std::string::npos) << errorOf(missing);
  const std::string six = writeVariant("inc_six.yaml", "include: inc_base2.yaml\nactuator:\n  per_leg:\n    natural_frequency_scale: [1, 1]\n    damping_scale: [1, 1, 1, 1, 1, 1]\n    delay_offset_s: [0, 0, 0, 0, 0, 0]\n");
  EXPECT_NE(errorOf(six).find("expected 6 numbers"), std::string::npos) << errorOf(six);
}

}  // namespace
}  // namespace dockhil::config

namespace dockhil::config {
namespace {

// actuator.following_error: the time out must be whole ms (CiA 402 0x6066), >= 1 ms, so the
// in-process drives and the emulated CANopen ones supervise the identical time; the window must
// be positive, finite and below the legs' stroke (0.5 m in config/stewart.urdf: limits ±0.25 m).
std::string withFollowingError(const std::string& block) {
  return replaceOnce(readFile(kRef), "  resolution_m: 1.0e-7          # one count of target/encoder\n",
                     "  resolution_m: 1.0e-7          # one count of target/encoder\n  following_error:\n" + block);
}

TEST(RigConfig, FollowingErrorTimeOutIsWholeMillisecondsAndTheWindowBelowTheStroke) {
  {
    const RigConfig cfg = loadRigConfig(writeVariant("fe_ok.yaml", withFollowingError("    window_m: 0.004\n    timeout_s: 0.021\n")));
    EXPECT_EQ(cfg.plant.actuator.following_error_window_m, 0.004);
    EXPECT_EQ(cfg.plant.actuator.following_error_timeout_s * 1e3, 21.0);  // exactly what 0x6066 gets
  }
  struct Bad {
    std::string block, key, what;
  };
  const std::vector<Bad> bad = {
      {"    window_m: 0.004\n    timeout_s: 0.0205\n", "timeout_s", "whole number of milliseconds"},
      {"    window_m: 0.004\n    timeout_s: 0.0004\n", "timeout_s", "expected a number [0.001, 65.535]"},
      {"    window_m: 0.004\n    timeout_s: 0.0\n", "timeout_s", "expected a number [0.001, 65.535]"},
      {"    window_m: 0.004\n    timeout_s: 65.536\n", "timeout_s", "expected a number [0.001, 65.535]"},
      {"    window_m: 0.004\n    timeout_s: .nan\n", "timeout_s", "expected a number"},
      {"    window_m: 0.0\n    timeout_s: 0.02\n", "window_m", "expected a number (0, 1]"},
      {"    window_m: .inf\n    timeout_s: 0.02\n", "window_m", "expected a number (0, 1]"},
      {"    window_m: 0.5\n    timeout_s: 0.02\n", "window_m", "below the legs' stroke 0.5"},
      {"    window_m: 0.004\n    timeout_s: 0.02\n    timout_ms: 20\n", "timout_ms", "unknown key"},
  };
  for (const Bad& b : bad) {
    const std::string text = withFollowingError(b.block);
    const std::string path = writeVariant("fe_bad.yaml", text);
    const std::string err = errorOf(path);
    const std::string needle = b.key + ":";
    const std::size_t at = text.find("following_error:\n");
    const int line = lineOf(text.substr(at), "    " + needle) + lineOf(text, "following_error:\n") - 1;
    EXPECT_NE(err.find(path + ":" + std::to_string(line) + ":"), std::string::npos) << b.block << " -> " << err;
    EXPECT_NE(err.find("actuator.following_error." + b.key), std::string::npos) << b.block << " -> " << err;
    EXPECT_NE(err.find(b.what), std::string::npos) << b.block << " -> " << err;
  }
}

// The rig-case fingerprint (io/rig_case.h) covers the rig's own hardware and nothing of the
// master's: a case that changes only the simulated spacecraft, the scenario or the compensation
// drives the same rig; one that changes the spring, an actuator or the sensor does not.
TEST(RigConfig, RigCaseFingerprintCoversTheRigsHardwareOnly) {
  const std::uint32_t ref = rigCaseFingerprint(loadRigConfig(kRef));
  EXPECT_EQ(rigCaseFingerprint(loadRigConfig(kRef)), ref);
  for (const char* master : {"spacecraft.passive.mass_kg=150", "scenario.initial_twist_in_A.linear_mps=[0,0,-0.02]",
                             "compensation.transport_delay_s=0.0035", "executive.safety.leg_accel_mps2=40"})
    EXPECT_EQ(rigCaseFingerprint(loadRigConfig(kRef, {master})), ref) << master;
  for (const char* rig : {"contact.stiffness_N_per_m=5e4", "contact.free_z_m=0.001", "actuator.moving_mass_kg=25",
                          "actuator.natural_frequency_hz=14", "sensor.noise_force_N=0.5", "sensor.seed=43"})
    EXPECT_NE(rigCaseFingerprint(loadRigConfig(kRef, {rig})), ref) << rig;
}

// Every part of the plant the rig runs is in the fingerprint: the geometric contact's mechanisms
// and law, the latch, the sensor's and the ports' mountings, the sub-step and the platform's URDF.
// Each mutation below changes one field of a reference config and must change the fingerprint.
TEST(RigConfig, RigCaseFingerprintCoversGeometryLatchMountingsAndUrdf) {
  RigConfig base = loadRigConfig(kRef);
  base.plant.contact_model = model::ContactModel::kGeometric;
  contact::ShapeSpec probe;
  probe.type = contact::ShapeType::kSphere;
  probe.radius_m = 0.02;
  base.plant.geometric.active.shapes = {probe};
  contact::ShapeSpec cone;
  cone.type = contact::ShapeType::kConeShell;
  cone.radius_m = 0.1;
  cone.throat_radius_m = 0.02;
  cone.length_m = 0.1;
  base.plant.geometric.passive.shapes = {cone};
  const std::uint32_t ref = rigCaseFingerprint(base);
  EXPECT_NE(ref, rigCaseFingerprint(loadRigConfig(kRef)));  // device vs geometric
  // The shapes' names and the diagnostic distance query do not move the plant.
  {
    RigConfig c = base;
    c.plant.geometric.active.shapes[0].name = "probe head";
    c.plant.geometric.distance_query = !c.plant.geometric.distance_query;
    EXPECT_EQ(rigCaseFingerprint(c), ref);
  }
  using Mut = std::pair<const char*, std::function<void(RigConfig&)>>;
  const std::vector<Mut> muts = {
      {"active sphere radius", [](RigConfig& c) { c.plant.geometric.active.shapes[0].radius_m = 0.021; }},
      {"active shape pose", [](RigConfig& c) { c.plant.geometric.active.shapes[0].pose.position_m.z() = 0.001; }},
      {"shape motion", [](RigConfig& c) { c.plant.geometric.active.shapes[0].motion.stroke_m = 0.01; }},
      {"cone throat", [](RigConfig& c) { c.plant.geometric.passive.shapes[0].throat_radius_m = 0.025; }},
      {"cone segments", [](RigConfig& c) { c.plant.geometric.passive.shapes[0].segments = 32; }},
      {"shape type", [](RigConfig& c) { c.plant.geometric.active.shapes[0].type = contact::ShapeType::kCapsule; }},
      {"extra shape", [](RigConfig& c) { c.plant.geometric.passive.shapes.push_back(c.plant.geometric.passive.shapes[0]); }},
      {"material E", [](RigConfig& c) { c.plant.geometric.passive.material.youngs_modulus_Pa = 200e9; }},
      {"series buffer", [](RigConfig& c) {
         auto& b = c.plant.geometric.active.buffer;
         b.enabled = true;
         b.stiffness_N_per_m = 1e4;
         b.mass_kg = 0.5;
         b.stroke_m = 0.05;
         b.shapes = {0};
       }},
      {"law", [](RigConfig& c) { c.plant.geometric.law.law = contact::NormalLaw::kLinear; }},
      {"law stiffness", [](RigConfig& c) { c.plant.geometric.law.stiffness = 1e6; }},
      {"friction", [](RigConfig& c) { c.plant.geometric.law.friction_mu = 0.2; }},
      {"merge angle", [](RigConfig& c) { c.plant.geometric.merge_angle_rad = 0.3; }},
      {"mount", [](RigConfig& c) {
         auto& m = c.plant.geometric.mount;
         m.enabled = true;
         m.stiffness_N_per_m = model::Vec3(1e4, 1e4, 1e4);
         m.stiffness_Nm_per_rad = model::Vec3(100, 100, 100);
         m.mass_kg = 1.0;
         m.inertia_kgm2 = model::Vec3(0.01, 0.01, 0.01);
       }},
      {"latch", [](RigConfig& c) {
         c.plant.latch.enabled = true;
         c.plant.latch.radius_m = 0.01;
         c.plant.latch.stiffness_N_per_m = 1e5;
         c.plant.latch.release_after_s = 1.0;
       }},
      {"S_in_A", [](RigConfig& c) { c.plant.sensor.S_in_A.position_m.z() = 0.05; }},
      {"S_in_A rotation",
       [](RigConfig& c) { c.plant.sensor.S_in_A.orientation = model::Quat(Eigen::AngleAxisd(0.1, model::Vec3::UnitZ())); }},
      {"A_in_base", [](RigConfig& c) { c.plant.A_in_base.position_m.x() = 0.001; }},
      {"P_in_top", [](RigConfig& c) { c.plant.P_in_top.position_m.y() = 0.001; }},
      {"substep", [](RigConfig& c) { c.plant.substep_s = 5e-5; }},
      {"urdf path (unreadable)", [](RigConfig& c) { c.platform.urdf_path = "/nonexistent/stewart.urdf"; }},
      {"closure", [](RigConfig& c) { std::swap(c.platform.closures[0], c.platform.closures[1]); }},
      {"mated_at_home", [](RigConfig& c) { c.platform.mated_at_home = !c.platform.mated_at_home; }},
  };
  for (const auto& [what, mut] : muts) {
    RigConfig c = base;
    mut(c);
    EXPECT_NE(rigCaseFingerprint(c), ref) << what;
  }
  // The compliant mount's parameters count only while it is on; once on, each does.
  {
    RigConfig off = base;
    off.plant.geometric.mount.mass_kg = 3.0;
    EXPECT_EQ(rigCaseFingerprint(off), ref);
    RigConfig on = base;
    muts[static_cast<std::size_t>(std::find_if(muts.begin(), muts.end(), [](const Mut& m) { return std::string(m.first) == "mount"; }) -
                                  muts.begin())]
        .second(on);
    const std::uint32_t mounted = rigCaseFingerprint(on);
    const std::vector<Mut> mount_muts = {
        {"frame", [](RigConfig& c) { c.plant.geometric.mount.frame_in_A.position_m.z() = 0.01; }},
        {"frame rotation", [](RigConfig& c) { c.plant.geometric.mount.frame_in_A.orientation = model::Quat(Eigen::AngleAxisd(0.1, model::Vec3::UnitX())); }},
        {"stiffness", [](RigConfig& c) { c.plant.geometric.mount.stiffness_N_per_m.y() = 2e4; }},
        {"rotational stiffness", [](RigConfig& c) { c.plant.geometric.mount.stiffness_Nm_per_rad.z() = 50; }},
        {"damping", [](RigConfig& c) { c.plant.geometric.mount.damping_Ns_per_m.x() = 5; }},
        {"rotational damping", [](RigConfig& c) { c.plant.geometric.mount.damping_Nms_per_rad.x() = 0.5; }},
        {"mass", [](RigConfig& c) { c.plant.geometric.mount.mass_kg = 2.0; }},
        {"inertia", [](RigConfig& c) { c.plant.geometric.mount.inertia_kgm2.z() = 0.015; }},
        {"substeps", [](RigConfig& c) { c.plant.geometric.mount.substeps = 2; }},
    };
    for (const auto& [what, mut] : mount_muts) {
      RigConfig c = on;
      mut(c);
      EXPECT_NE(rigCaseFingerprint(c), mounted) << "mount " << what;
    }
  }
  // The latch's parameters count only while it is on (an off latch is no hardware); once on, each does.
  {
    RigConfig off = base;
    off.plant.latch.radius_m = 0.5;
    EXPECT_EQ(rigCaseFingerprint(off), ref);
  }
  // The URDF by content: a copy under another path is the same platform, one edited byte is not.
  const std::string urdf = readFile(base.platform.urdf_path);
  const std::string copy = ::testing::TempDir() + "/fp_stewart_copy.urdf";
  const std::string edited = ::testing::TempDir() + "/fp_stewart_edited.urdf";
  {
    std::ofstream(copy, std::ios::binary) << urdf;
    std::string e = urdf;
    const std::size_t at = e.find_first_of("123456789");
    ASSERT_NE(at, std::string::npos);
    e[at] = e[at] == '9' ? '8' : static_cast<char>(e[at] + 1);
    std::ofstream(edited, std::ios::binary) << e;
  }
  RigConfig c = base;
  c.platform.urdf_path = copy;
  EXPECT_EQ(rigCaseFingerprint(c), ref);
  c.platform.urdf_path = edited;
  EXPECT_NE(rigCaseFingerprint(c), ref);
}

// The rig-case request and reply take can.lockstep_ack_id + 1 and + 2 (io/rig_case.h): the
// acknowledgement's id leaves room for both within 11 bits, and the F/T sensor on the
// acknowledgement's bus may use neither.
TEST(RigConfig, RigCaseIdsAreElevenBitAndReserved) {
  const std::string ref = readFile(kRef);
  const std::string text = replaceOnce(ref, "  lockstep_ack_id: 0x6F0", "  lockstep_ack_id: 0x7FE");
  const std::string path = writeVariant("ack_7fe.yaml", text);
  std::string err;
  try {
    (void)loadRigConfig(path);
  } catch (const ConfigError& e) {
    err = e.what();
  }
  EXPECT_NE(err.find(path + ":" + std::to_string(lineOf(text, "  lockstep_ack_id: 0x7FE")) + ":"), std::string::npos) << err;
  EXPECT_NE(err.find("can.lockstep_ack_id"), std::string::npos) << err;
  EXPECT_NE(err.find("at most 0x7FD"), std::string::npos) << err;
  EXPECT_EQ(loadRigConfig(writeVariant("ack_7fd.yaml", replaceOnce(ref, "  lockstep_ack_id: 0x6F0", "  lockstep_ack_id: 0x7FD")))
                .can.lockstep_ack_id,
            0x7FDu);
  // The sensor (leg6, command id 0x064) beside the acknowledgement on leg6 (0x6F0): 0x6F1, 0x6F2 refused.
  const std::string on6 = replaceOnce(ref, "  lockstep_ack_id: 0x6F0", "  lockstep_ack_id: 0x6F0\n  lockstep_ack_bus: leg6");
  for (const auto& [id, what] : std::vector<std::pair<std::string, std::string>>{
           {"0x6F1", "the rig-case request (can.lockstep_ack_id + 1)"}, {"0x6F2", "the rig-case reply (can.lockstep_ack_id + 2)"}}) {
    const std::string t = replaceOnce(on6, "    command_id: 0x064", "    command_id: " + id);
    const std::string pth = writeVariant("ack_sensor_" + id + ".yaml", t);
    std::string e;
    try {
      (void)loadRigConfig(pth);
    } catch (const ConfigError& x) {
      e = x.what();
    }
    EXPECT_NE(e.find(pth + ":"), std::string::npos) << e;
    EXPECT_NE(e.find("the F/T sensor's id " + id + " is also " + what + " on its bus"), std::string::npos) << e;
  }
  // 0x6F3 is free (at 500 Hz: leg6 with the acknowledgement added is too loaded at 1 kHz); and
  // on another bus than the acknowledgement's 0x6F1 is free too.
  EXPECT_NO_THROW((void)loadRigConfig(
      writeVariant("ack_sensor_6f3.yaml", replaceOnce(on6, "    command_id: 0x064", "    command_id: 0x6F3")), {"loop.rate_hz=500"}));
  EXPECT_NO_THROW((void)loadRigConfig(writeVariant("ack_sensor_other.yaml", replaceOnce(ref, "    command_id: 0x064", "    command_id: 0x6F1"))));
}

// The F/T sensor's ids may not be any id of CiA 301's predefined connection set on its bus (the
// rig hands a frame to the sensor driver first): in the reference the sensor is on leg6 with
// drive 6 (node 6), its command id 0x064. By hand from the table: TPDO2 of node 6 is 0x286, RPDO3
// 0x406, TPDO4 0x486; TIME 0x100; CiA 305's LSS 0x7E4 and 0x7E5 on a bus with a CANopen node.
TEST(RigConfig, TheSensorsIdsRefuseEveryPredefinedIdOfItsBus) {
  const std::string ref = readFile(kRef);
  for (const auto& [id, what] : std::vector<std::pair<std::string, std::string>>{
           {"0x286", "drive 6 (node 6) TPDO2"}, {"0x406", "drive 6 (node 6) RPDO3"}, {"0x486", "drive 6 (node 6) TPDO4"},
           {"0x100", "TIME"}, {"0x7E4", "LSS (CiA 305) slave response"}, {"0x7E5", "LSS (CiA 305) master request"}}) {
    const std::string t = replaceOnce(ref, "    command_id: 0x064", "    command_id: " + id);
    const std::string pth = writeVariant("sensor_cob_" + id + ".yaml", t);
    std::string e;
    try {
      (void)loadRigConfig(pth);
    } catch (const ConfigError& x) {
      e = x.what();
    }
    EXPECT_NE(e.find(pth + ":"), std::string::npos) << id << ": " << e;
    EXPECT_NE(e.find("the F/T sensor's id " + id + " is also " + what + " on its bus"), std::string::npos) << id << ": " << e;
  }
  // Node 5's TPDO2 (drive 5 is on leg5) is free on leg6.
  EXPECT_NO_THROW((void)loadRigConfig(writeVariant("sensor_cob_285.yaml", replaceOnce(ref, "    command_id: 0x064", "    command_id: 0x285"))));
}

// The lockstep acknowledgement and the rig-case request and reply (can.lockstep_ack_id, + 1, + 2)
// may not be an identifier of CiA 301's predefined connection set in use on the acknowledgement's
// bus. The colliding ids below are derived by hand from the table (platform-facts.md "CANopen
// CiA 402": NMT 000h, SYNC 080h, EMCY 080h + node, TPDO1..4 180h/280h/380h/480h + node,
// RPDO1..4 200h/300h/400h/500h + node, SDO 580h/600h + node, heartbeat 700h + node; TIME 100h
// from CiA 301) for the reference config: drive n = node n on bus legn, the acknowledgement on
// leg1, the master node 127 (7Fh).
TEST(RigConfig, AckAndRigCaseIdsRefuseTheAckBusCanopenIds) {
  const std::string ref = readFile(kRef);
  const std::string key = "  lockstep_ack_id: 0x6F0";
  struct Case {
    std::string ack;       // can.lockstep_ack_id
    std::string extra;     // lines added after it
    std::string ours;      // which of the three ids collides, and its value
    std::string theirs;    // the other user
    std::string bus;
  };
  const std::vector<Case> cases = {
      {"0x000", "", "the lockstep acknowledgement (can.lockstep_ack_id), id 0x000", "NMT", "leg1"},
      {"0x07F", "", "the rig-case request (can.lockstep_ack_id + 1), id 0x080", "SYNC", "leg1"},
      {"0x0FE", "", "the rig-case reply (can.lockstep_ack_id + 2), id 0x100", "TIME", "leg1"},
      {"0x081", "", "the lockstep acknowledgement (can.lockstep_ack_id), id 0x081", "drive 1 (node 1) EMCY", "leg1"},
      {"0x181", "", "the lockstep acknowledgement (can.lockstep_ack_id), id 0x181", "drive 1 (node 1) TPDO1", "leg1"},
      {"0x280", "", "the rig-case request (can.lockstep_ack_id + 1), id 0x281", "drive 1 (node 1) TPDO2", "leg1"},
      {"0x47F", "", "the rig-case reply (can.lockstep_ack_id + 2), id 0x481", "drive 1 (node 1) TPDO4", "leg1"},
      {"0x200", "", "the rig-case request (can.lockstep_ack_id + 1), id 0x201", "drive 1 (node 1) RPDO1", "leg1"},
      {"0x501", "", "the lockstep acknowledgement (can.lockstep_ack_id), id 0x501", "drive 1 (node 1) RPDO4", "leg1"},
      {"0x57F", "", "the rig-case reply (can.lockstep_ack_id + 2), id 0x581", "drive 1 (node 1) SDO reply", "leg1"},
      {"0x600", "", "the rig-case request (can.lockstep_ack_id + 1), id 0x601", "drive 1 (node 1) SDO request", "leg1"},
      {"0x6FF", "", "the rig-case reply (can.lockstep_ack_id + 2), id 0x701", "drive 1 (node 1) heartbeat", "leg1"},
      {"0x77D", "", "the rig-case reply (can.lockstep_ack_id + 2), id 0x77F", "the master's heartbeat (node 127)", "leg1"},
      // CiA 305 LSS on a bus with CANopen nodes: 0x7E5 master to slaves, 0x7E4 slaves to master.
      {"0x7E5", "", "the lockstep acknowledgement (can.lockstep_ack_id), id 0x7E5", "LSS (CiA 305) master request", "leg1"},
      {"0x7E3", "", "the rig-case request (can.lockstep_ack_id + 1), id 0x7E4", "LSS (CiA 305) slave response", "leg1"},
      // Drive 3 (node 3) and its bus: 0x383 is its TPDO3.
      {"0x382", "\n  lockstep_ack_bus: leg3", "the rig-case request (can.lockstep_ack_id + 1), id 0x383",
       "drive 3 (node 3) TPDO3", "leg3"},
  };
  for (const Case& k : cases) {
    const std::string text = replaceOnce(ref, key, "  lockstep_ack_id: " + k.ack + k.extra);
    const std::string path = writeVariant("ack_cob_" + k.ack + ".yaml", text);
    for (const char* clock : {"lockstep", "free"}) {  // the executive takes the ids in either clock
      const std::string e = errorOf(path, {std::string("can.clock=") + clock});
      const std::string at = path + ":" + std::to_string(lineOf(text, "  lockstep_ack_id: " + k.ack)) + ":";
      EXPECT_NE(e.find(at), std::string::npos) << k.ack << " " << clock << ": " << e;
      EXPECT_NE(e.find("can.lockstep_ack_id"), std::string::npos) << e;
      EXPECT_NE(e.find(k.ours + ", is also " + k.theirs + " on bus '" + k.bus + "'"), std::string::npos)
          << k.ack << " " << clock << ": " << e;
    }
  }
  // Another bus's node ids are free on leg1: 0x182..0x184 are nodes 2..4's TPDO1 (on leg2..leg4),
  // 0x77E the heartbeat of node 126 (no node); and an F/T sensor that is a CANopen node (0x30)
  // on the acknowledgement's bus brings its ids: 0x2B0 is its TPDO2.
  EXPECT_EQ(errorOf(writeVariant("ack_cob_free.yaml", replaceOnce(ref, key, "  lockstep_ack_id: 0x182"))), "");
  EXPECT_EQ(errorOf(writeVariant("ack_cob_77c.yaml", replaceOnce(ref, key, "  lockstep_ack_id: 0x77C"))), "");
  const std::size_t s0 = ref.find("  sensor:\n"), s1 = ref.find("    stale_after_periods:", s0);
  ASSERT_NE(s1, std::string::npos);
  std::string co = ref;
  co.replace(s0, s1 - s0, "  sensor:\n    bus: leg1\n    profile: canopen\n    canopen: {node_id: 0x30}\n");
  const std::string co_ok = writeVariant("ack_cob_sensor_ok.yaml", co);
  EXPECT_EQ(errorOf(co_ok, {"loop.rate_hz=500"}), "");
  const std::string co_text = replaceOnce(co, key, "  lockstep_ack_id: 0x2AF");
  const std::string e = errorOf(writeVariant("ack_cob_sensor.yaml", co_text), {"loop.rate_hz=500"});
  EXPECT_NE(e.find("the rig-case request (can.lockstep_ack_id + 1), id 0x2B0, is also the F/T sensor (node 48) TPDO2 "
                   "on bus 'leg1'"),
            std::string::npos)
      << e;
}

// rigCaseCollision finds keys that differ under one fingerprint: a collision found here by a
// birthday search with an FNV-1a written out from its definition (offset basis 2166136261,
// prime 16777619), independent of the code under test.
TEST(RigConfig, RigCaseCollisionIsFoundAndEqualKeysAreNone) {
  auto fnv = [](const std::string& k) {
    std::uint32_t h = 2166136261u;
    for (unsigned char ch : k) h = (h ^ ch) * 16777619u;
    return h;
  };
  std::unordered_map<std::uint32_t, std::string> seen;
  seen.reserve(1u << 18);
  std::string a, b;
  for (std::uint32_t i = 0; a.empty() && i < (1u << 22); ++i) {
    const std::string k = "key" + std::to_string(i);
    const auto [it, fresh] = seen.emplace(fnv(k), k);
    if (!fresh) {
      a = it->second;
      b = k;
    }
  }
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(rigCaseFingerprintOf(a), rigCaseFingerprintOf(b));
  EXPECT_EQ(rigCaseFingerprintOf(a), fnv(a));
  const auto hit = rigCaseCollision({"x", a, "y", b});
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->first, 1u);
  EXPECT_EQ(hit->second, 3u);
  EXPECT_FALSE(rigCaseCollision({a, "x", a}).has_value());  // equal keys: one rig, no collision
  const RigConfig ref = loadRigConfig(kRef);
  EXPECT_EQ(rigCaseFingerprintOf(rigCaseKey(ref)), rigCaseFingerprint(ref));
}

}  // namespace
}  // namespace dockhil::config
