#include "dockhil/config/can_config.h"

#include <cmath>
#include <vector>
#include <cstdio>
#include <utility>
#include <filesystem>

#include "dockhil/config/yaml_reader.h"
#include "dockhil/io/canopen.h"
#include "dockhil/io/eds.h"
#include "dockhil/io/rig_case.h"

namespace dockhil::config {

namespace {

constexpr const char* kProfiles[] = {"dockhil", "robotous_rft", "ati_netcan", "canopen"};

io::FtProfile profileOf(const std::string& name) {
  if (name == "robotous_rft") return io::FtProfile::kRobotousRft;
  if (name == "ati_netcan") return io::FtProfile::kAtiNetCan;
  if (name == "canopen") return io::FtProfile::kCanopen;
  return io::FtProfile::kDockhil;
}

std::uint32_t canId(Reader& r, const std::string& key, std::uint32_t fallback) {
  return r.has(key) ? static_cast<std::uint32_t>(r.integer(key, Range::closed(0, 0x7FF))) : fallback;
}

void readRft(Reader r, io::RftConfig& rft) {
  rft.command_id = canId(r, "command_id", rft.command_id);
  rft.response_id_1 = canId(r, "response_id_1", rft.response_id_1);
  rft.response_id_2 = canId(r, "response_id_2", rft.response_id_2);
  rft.force_divider = r.numberOr("force_divider", rft.force_divider, Range::positive());
  rft.torque_divider = r.numberOr("torque_divider", rft.torque_divider, Range::positive());
  if (r.has("output_rate_hz")) {
    const double hz = r.number("output_rate_hz", Range::positive());
    rft.output_rate_code = io::rftRateCode(hz);
    if (rft.output_rate_code == 0xFF)
      r.fail("output_rate_hz", "expected one of the RFT output rates 10, 20, 50, 100, 200, 300, 500, 1000 Hz");
  }
  r.finish();
}

void readAti(Reader r, io::AtiConfig& ati) {
  if (r.has("base_id")) ati.base_id = static_cast<std::uint8_t>(r.integer("base_id", Range::closed(0, 0x7F)));
  if (r.has("calibration")) ati.calibration = static_cast<std::uint8_t>(r.integer("calibration", Range::closed(0, 15)));
  r.finish();
}

io::CanopenFtEntry readEntry(Reader r, bool axis) {
  io::CanopenFtEntry e;
  e.pdo = static_cast<std::uint8_t>(r.integer("pdo", Range::closed(1, 4)));
  e.offset = static_cast<std::uint8_t>(r.integer("offset", Range::closed(0, 7)));
  if (axis) {
    e.size = r.choice("type", {"int16", "int32"}) == "int16" ? 2 : 4;
    e.counts_per_unit = r.number("counts_per_unit", Range::positive());
  } else {
    e.size = 1;
  }
  r.finish();
  return e;
}

void readCanopen(Reader r, io::CanopenFtConfig& co) {
  co.node_id = static_cast<std::uint8_t>(r.integer("node_id", Range::closed(1, 127)));
  if (r.has("map")) {
    Reader m = r.child("map");
    static constexpr const char* kAxes[6] = {"fx", "fy", "fz", "tx", "ty", "tz"};
    for (std::size_t i = 0; i < 6; ++i) co.axes[i] = readEntry(m.child(kAxes[i]), true);
    co.has_counter = m.has("counter");
    if (co.has_counter) co.counter = readEntry(m.child("counter"), false);
    co.has_status = m.has("status");
    if (co.has_status) co.status = readEntry(m.child("status"), false);
    m.finish();
  }
  if (r.has("counter_restarts_on_start")) {
    co.counter_restarts_on_start = r.boolean("counter_restarts_on_start");
    if (co.counter_restarts_on_start && !co.has_counter)
      r.fail("counter_restarts_on_start", "needs a counter in the map (without one the driver numbers the samples itself)");
  }
  r.finish();
}

/// A path of the file relative to the configuration's directory; one given with --set (the key or
/// a section above it) stays relative to the working directory, as for platform.urdf.
std::string configPath(const Reader& r, const std::string& key, const std::string& value) {
  if (std::filesystem::path(value).is_absolute()) return value;
  const std::string full = r.path().empty() ? key : r.path() + "." + key;
  const auto& overridden = r.document().overridden;
  for (std::size_t cut = full.find_first_of(".[");; cut = full.find_first_of(".[", cut + 1)) {
    if (overridden.count(cut == std::string::npos ? full : full.substr(0, cut))) return value;
    if (cut == std::string::npos) break;
  }
  // The file that gave the key (an included file's key: that file's directory).
  return (std::filesystem::path(r.document().fileOf(full)).parent_path() / value).string();
}

}  // namespace

using IdUsers = std::vector<std::pair<std::uint32_t, std::string>>;

/// The ids of CiA 301's predefined connection set on `bus`: NMT, SYNC and TIME; per drive on it
/// its EMCY, TPDO1..4, RPDO1..4 (only PDO1 is configured, but a real drive may send its default
/// TPDO2..4), SDO reply and request, heartbeat; with a drive, the master's heartbeat; the same
/// node ids of a CANopen F/T sensor on it when `with_canopen_sensor`; and, with any CANopen node,
/// CiA 305's LSS ids (0x7E5 master request, 0x7E4 slave response: dockhil sends no LSS, a service
/// tool on the bus may, and every LSS slave answers).
static IdUsers predefinedIds(const CanConfig& out, int bus, bool with_canopen_sensor) {
  IdUsers used = {{io::kCobNmt, "NMT"}, {io::kCobSync, "SYNC"}, {0x100, "TIME"}};
  auto node = [&](unsigned n, const std::string& who) {
    for (const auto& [base, what] : std::initializer_list<std::pair<std::uint32_t, const char*>>{
             {io::kCobEmcyBase, "EMCY"},
             {0x180, "TPDO1"}, {0x280, "TPDO2"}, {0x380, "TPDO3"}, {0x480, "TPDO4"},
             {0x200, "RPDO1"}, {0x300, "RPDO2"}, {0x400, "RPDO3"}, {0x500, "RPDO4"},
             {io::kCobSdoResponseBase, "SDO reply"}, {io::kCobSdoRequestBase, "SDO request"},
             {io::kCobHeartbeatBase, "heartbeat"}})
      used.emplace_back(base + n, who + what);
  };
  bool drives = false;
  for (std::size_t i = 0; i < out.master.drives.size(); ++i) {
    const auto& d = out.master.drives[i];
    if (d.port != bus) continue;
    drives = true;
    node(d.node_id, "drive " + std::to_string(i + 1) + " (node " + std::to_string(d.node_id) + ") ");
  }
  // The master's boot-up and heartbeat go on every bus with a drive.
  if (drives)
    used.emplace_back(io::kCobHeartbeatBase + out.master.master_node_id,
                      "the master's heartbeat (node " + std::to_string(out.master.master_node_id) + ")");
  const bool canopen_sensor =
      with_canopen_sensor && out.sensor.profile == io::FtProfile::kCanopen && out.sensor_bus == bus;
  if (canopen_sensor)
    node(out.sensor.canopen.node_id, "the F/T sensor (node " + std::to_string(out.sensor.canopen.node_id) + ") ");
  if (drives || canopen_sensor) {
    used.emplace_back(0x7E5, "LSS (CiA 305) master request");
    used.emplace_back(0x7E4, "LSS (CiA 305) slave response");
  }
  return used;
}

/// The F/T sensor's CAN ids on its bus must not be any id the master or a drive on that bus uses
/// or the bus carries (predefinedIds: the rig hands a frame to the sensor driver first, so a shared
/// id would swallow a drive's frame and show up as a misleading timeout), nor the lockstep
/// acknowledgement and the rig-case frames on its bus.
static void checkSensorIds(Reader& c, const CanConfig& out) {
  if (out.sensor.profile == io::FtProfile::kCanopen) return;  // a CANopen node: its node id is checked above
  IdUsers used = predefinedIds(out, out.sensor_bus, false);
  used.emplace_back(io::kCobHeartbeatBase + out.master.master_node_id, "the master's heartbeat");
  if (out.ack_bus == out.sensor_bus) {
    used.emplace_back(out.lockstep_ack_id, "the lockstep acknowledgement");
    // The rig-case handshake's frames (io/rig_case.h) on the acknowledgement's bus.
    used.emplace_back(out.lockstep_ack_id + io::kRigCaseRequestOffset, "the rig-case request (can.lockstep_ack_id + 1)");
    used.emplace_back(out.lockstep_ack_id + io::kRigCaseReplyOffset, "the rig-case reply (can.lockstep_ack_id + 2)");
  }
  std::vector<std::uint32_t> mine;
  switch (out.sensor.profile) {
    case io::FtProfile::kDockhil:
      mine.push_back(out.sensor.command_id);
      for (std::uint32_t k = 0; k < io::kFtIdBlockSize; ++k) mine.push_back(out.sensor.data_base_id + k);
      break;
    case io::FtProfile::kRobotousRft:
      mine = {out.sensor.rft.command_id, out.sensor.rft.response_id_1, out.sensor.rft.response_id_2};
      break;
    case io::FtProfile::kAtiNetCan:
      for (std::uint32_t op = 0; op < 16; ++op) mine.push_back((static_cast<std::uint32_t>(out.sensor.ati.base_id) << 4) | op);
      break;
    case io::FtProfile::kCanopen: break;
  }
  for (const std::uint32_t id : mine)
    for (const auto& [uid, what] : used)
      if (id == uid) {
        char hex[16];
        std::snprintf(hex, sizeof hex, "0x%03X", static_cast<unsigned>(id));
        c.fail("sensor", std::string("the F/T sensor's id ") + hex + " is also " + what + " on its bus");
      }
}

/// The lockstep acknowledgement and the rig-case request and reply (io/rig_case.h) on the
/// acknowledgement's bus must not be an id of CiA 301's predefined connection set on that bus
/// (predefinedIds, a CANopen F/T sensor's included): the executive takes a frame of the
/// acknowledgement's id on that bus as an acknowledgement in either clock, and the handshake's
/// frames as the handshake's.
static void checkAckIds(Reader& c, const CanConfig& out) {
  const IdUsers used = predefinedIds(out, out.ack_bus, true);
  const std::pair<std::uint32_t, const char*> mine[] = {
      {out.lockstep_ack_id, "the lockstep acknowledgement (can.lockstep_ack_id)"},
      {out.lockstep_ack_id + io::kRigCaseRequestOffset, "the rig-case request (can.lockstep_ack_id + 1)"},
      {out.lockstep_ack_id + io::kRigCaseReplyOffset, "the rig-case reply (can.lockstep_ack_id + 2)"}};
  const std::string bus = out.buses[static_cast<std::size_t>(out.ack_bus)].name;
  for (const auto& [id, what] : mine)
    for (const auto& [uid, user] : used)
      if (id == uid) {
        char hex[16];
        std::snprintf(hex, sizeof hex, "0x%03X", static_cast<unsigned>(id));
        c.fail("lockstep_ack_id", std::string(what) + ", id " + hex + ", is also " + user + " on bus '" + bus +
                                      "' (the acknowledgement's bus; CiA 301 predefined connection set)");
      }
}

template <typename BusIndex>
static void readSensorImpl(Reader& c, CanConfig& out, BusIndex&& busIndex) {
  Reader s = c.child("sensor");
  out.sensor_bus = busIndex(s, "bus");
  const std::string profile =
      s.has("profile") ? s.choice("profile", {kProfiles[0], kProfiles[1], kProfiles[2], kProfiles[3]}) : "dockhil";
  out.sensor.profile = profileOf(profile);
  const bool dockhil = out.sensor.profile == io::FtProfile::kDockhil;
  // Each profile's own keys: the others' must be absent (a key that would not act).
  for (const char* key : {"command_id", "data_base_id", "counts_per_N", "counts_per_Nm"})
    if (!dockhil && s.has(key)) s.fail(key, "only for profile dockhil (this sensor is " + profile + ")");
  const std::pair<const char*, io::FtProfile> sections[] = {{"rft", io::FtProfile::kRobotousRft},
                                                            {"ati", io::FtProfile::kAtiNetCan},
                                                            {"canopen", io::FtProfile::kCanopen}};
  for (const auto& [key, p] : sections)
    if (s.has(key) && out.sensor.profile != p)
      s.fail(key, std::string("only for profile ") + io::toString(p) + " (this sensor is " + profile + ")");
  switch (out.sensor.profile) {
    case io::FtProfile::kDockhil:
      out.sensor.command_id = static_cast<std::uint32_t>(s.integer("command_id", Range::closed(0, 0x7FF)));
      out.sensor.data_base_id = static_cast<std::uint32_t>(s.integer("data_base_id", Range::closed(0, 0x7FF)));
      out.sensor.counts_per_N = s.number("counts_per_N", Range::positive());
      out.sensor.counts_per_Nm = s.number("counts_per_Nm", Range::positive());
      break;
    case io::FtProfile::kRobotousRft:
      if (s.has("rft")) readRft(s.child("rft"), out.sensor.rft);
      break;
    case io::FtProfile::kAtiNetCan:
      if (s.has("ati")) readAti(s.child("ati"), out.sensor.ati);
      break;
    case io::FtProfile::kCanopen:
      if (!s.has("canopen")) s.fail("canopen", "profile canopen needs can.sensor.canopen.node_id (and optionally its map)");
      readCanopen(s.child("canopen"), out.sensor.canopen);
      break;
  }
  out.sensor.stale_after_periods = static_cast<int>(s.integer("stale_after_periods", Range::closed(0, 1000)));
  if (s.has("disorder_limit"))
    out.sensor.disorder_limit = static_cast<int>(s.integer("disorder_limit", Range::closed(0, io::kFtMaxDisorderLimit)));
  if (s.has("disorder_window_periods"))
    out.sensor.disorder_window_periods =
        static_cast<int>(s.integer("disorder_window_periods", Range::closed(1, io::kFtMaxDisorderWindow)));
  s.finish();
  try {
    io::validate(out.sensor);
  } catch (const io::FtConfigError& e) {
    c.fail("sensor", e.what());
  }
  if (out.sensor.profile == io::FtProfile::kCanopen) {
    for (std::size_t i = 0; i < out.master.drives.size(); ++i)
      if (out.master.drives[i].node_id == out.sensor.canopen.node_id)
        c.fail("sensor", "can.sensor.canopen.node_id " + std::to_string(out.sensor.canopen.node_id) +
                             " is drive " + std::to_string(i + 1) + "'s node id");
    if (out.sensor.canopen.node_id == out.master.master_node_id)
      c.fail("sensor", "can.sensor.canopen.node_id is the master's node id");
  }
}

CanConfig readCanConfig(Reader c, double period_s) {
  CanConfig out;
  out.present = true;
  out.clock = c.choice("clock", {"lockstep", "free"}) == "lockstep" ? RigClock::kLockstep : RigClock::kFree;
  out.bus_load_limit = c.number("bus_load_limit", Range{0.0, 1.0, true, false});
  for (Reader b : c.sequenceOfMaps("buses")) {
    CanBusConfig bus;
    bus.name = b.string("name");
    bus.interface = b.string("interface");
    bus.bitrate = b.number("bitrate", Range{10e3, 1e6, false, false});
    bus.fd = b.boolean("fd");
    bus.data_bitrate = b.number("data_bitrate", Range::closed(0.0, 8e6));
    if (bus.fd && bus.data_bitrate > 0.0 && bus.data_bitrate < bus.bitrate) {
      b.fail("data_bitrate", "expected a data bit rate >= the nominal bit rate (or 0)");
    }
    if (b.has("fd_frames")) {
      bus.fd_frames = b.boolean("fd_frames");
      if (bus.fd_frames && !bus.fd)
        b.fail("fd_frames", "CAN FD frames on bus '" + bus.name + "', which is classic (fd: false); set fd: true "
                            "(and a data_bitrate for bit-rate switching) or fd_frames: false");
    }
    for (const auto& other : out.buses) {
      if (other.name == bus.name) b.fail("name", "bus name '" + bus.name + "' is used twice");
      if (other.interface == bus.interface) b.fail("interface", "interface '" + bus.interface + "' is used twice");
    }
    b.finish();
    out.buses.push_back(bus);
  }
  if (out.buses.empty()) c.fail("buses", "expected at least one bus");
  auto busIndex = [&](Reader& r, const std::string& key) {
    const std::string name = r.string(key);
    for (std::size_t i = 0; i < out.buses.size(); ++i) {
      if (out.buses[i].name == name) return static_cast<int>(i);
    }
    r.fail(key, "no bus named '" + name + "' in can.buses");
  };

  auto drives = c.sequenceOfMaps("drives");
  if (drives.size() != model::kNumLegs) {
    c.fail("drives", "expected 6 drives (leg 1 to leg 6, in order), got " + std::to_string(drives.size()));
  }
  for (std::size_t i = 0; i < drives.size(); ++i) {
    Reader& d = drives[i];
    auto& md = out.master.drives[i];
    md.node_id = static_cast<std::uint8_t>(d.integer("node_id", Range::closed(1, 127)));
    md.port = busIndex(d, "bus");
    // counts_per_m, or (with the drive's EDS/DCF) screw_lead_m and the file's factor group.
    const bool has_counts = d.has("counts_per_m"), has_lead = d.has("screw_lead_m");
    if (has_counts && has_lead) d.fail("screw_lead_m", "give counts_per_m or screw_lead_m (with eds), not both");
    if (has_counts) md.scaling.counts_per_m = d.number("counts_per_m", Range{io::kMinCountsPerM, io::kMaxCountsPerM, false, false});
    const double lead_m = has_lead ? d.number("screw_lead_m", Range{0.0, 1.0, true, false}) : 0.0;
    if (d.has("eds")) {
      const std::string path = configPath(d, "eds", d.string("eds"));
      // The consumer rule is decided below with the heartbeat section; check the file for it
      // whenever the reference setting (a consumer) is asked for.
      const bool need_consumer =
          !(c.has("heartbeat") && c.child("heartbeat").has("drive_consumer_ms") &&
            c.child("heartbeat").integer("drive_consumer_ms") == 0);
      try {
        const io::EdsFile eds = io::EdsFile::load(path);
        const io::EdsDrive ed = io::driveFromEds(eds, md.node_id, need_consumer, lead_m);
        md.profile = ed.profile;
        if (has_lead) md.scaling.counts_per_m = ed.counts_per_m;
        out.drive_eds[i] = path;
      } catch (const io::EdsError& e) {
        d.fail("eds", e.what());
      }
    } else if (has_lead) {
      d.fail("screw_lead_m", "needs eds (the drive's EDS/DCF gives the counts per revolution); or give counts_per_m");
    }
    if (!has_counts && !has_lead) d.fail("", "missing required key 'counts_per_m' (or eds with screw_lead_m)");
    md.scaling.offset_m = d.number("offset_m", Range{-io::kMaxScalingOffsetM, io::kMaxScalingOffsetM, false, false});
    md.scaling.sign = static_cast<int>(d.integer("sign", Range::closed(-1, 1)));
    if (md.scaling.sign == 0) d.fail("sign", "expected +1 or -1");
    for (std::size_t j = 0; j < i; ++j) {
      if (out.master.drives[j].node_id == md.node_id) {
        d.fail("node_id", "node id " + std::to_string(md.node_id) + " is already used by drive " + std::to_string(j + 1));
      }
    }
    d.finish();
  }
  out.ack_bus = out.master.drives[0].port;
  if (c.has("lockstep_ack_bus")) out.ack_bus = busIndex(c, "lockstep_ack_bus");
  out.master.master_node_id = static_cast<std::uint8_t>(c.integer("master_node_id", Range::closed(1, 127)));
  out.master.cycle_s = period_s;
  {
    Reader h = c.child("heartbeat");
    out.master.drive_heartbeat_ms = static_cast<std::uint16_t>(h.integer("drive_ms", Range::closed(1, 65535)));
    out.master.master_heartbeat_ms = static_cast<std::uint16_t>(h.integer("master_ms", Range::closed(0, 65535)));
    out.master.drive_consumer_ms = static_cast<std::uint16_t>(h.integer("drive_consumer_ms", Range::closed(0, 65535)));
    out.master.heartbeat_loss_factor = static_cast<int>(h.integer("loss_factor", Range::closed(2, 100)));
    // Without a consumer a drive keeps following its last target when the master dies: only an
    // explicit key may switch that off.
    const bool allow_no_consumer = h.has("allow_no_consumer") && h.boolean("allow_no_consumer");
    if (out.master.drive_consumer_ms == 0 && !allow_no_consumer) {
      h.fail("drive_consumer_ms",
             "0 switches off the drives' own stop when the master goes quiet (a crashed daemon would leave "
             "them enabled); give a time above can.heartbeat.master_ms, or set "
             "can.heartbeat.allow_no_consumer: true to run without it");
    }
    h.finish();
  }
  {
    Reader t = c.child("timeouts");
    out.master.bootup_timeout_s = t.number("bootup_s", Range::positive());
    out.master.sdo_timeout_s = t.number("sdo_s", Range::positive());
    out.master.start_timeout_s = t.number("start_s", Range::positive());
    out.master.state_timeout_s = t.number("state_s", Range::positive());
    out.master.tpdo_timeout_s = t.number("tpdo_s", Range::nonNegative());
    if (t.has("operational_s")) out.operational_timeout_s = t.number("operational_s", Range{0.0, 3600.0, true, false});
    t.finish();
  }
  readSensorImpl(c, out, busIndex);
  out.lockstep_ack_id = static_cast<std::uint32_t>(c.integer("lockstep_ack_id", Range::closed(0, 0x7FF)));
  // The rig-case request and reply take the next two ids (io/rig_case.h): all three 11-bit.
  if (out.lockstep_ack_id + io::kRigCaseReplyOffset > 0x7FF)
    c.fail("lockstep_ack_id", "must be at most 0x7FD: the rig-case request and reply use can.lockstep_ack_id + 1 and + 2, "
                              "11-bit identifiers");
  checkSensorIds(c, out);
  checkAckIds(c, out);
  c.finish();
  return out;
}

std::vector<io::FdFraming> fdFraming(const CanConfig& can) {
  std::vector<io::FdFraming> out;
  bool any = false;
  for (const auto& bus : can.buses) any = any || bus.fd_frames;
  if (!any) return out;
  out.resize(can.buses.size());
  for (std::size_t b = 0; b < can.buses.size(); ++b) {
    const auto& bus = can.buses[b];
    io::FdFraming& f = out[b];
    if (!bus.fd_frames) continue;
    f.enabled = true;
    f.brs = bus.data_bitrate > 0.0;
    bool drives = false;
    for (const auto& d : can.master.drives) {
      if (d.port != static_cast<int>(b)) continue;
      drives = true;
      f.ids.push_back(io::kCobRpdo1Base + d.node_id);
      f.ids.push_back(io::kCobTpdo1Base + d.node_id);
    }
    if (drives) f.ids.push_back(io::kCobSync);
    // Heartbeats (and the boot-up, the same identifier): CiA 1301 (CANopen FD) maps every error
    // control protocol to one CAN FD data frame, 700h + the producer's node id, the same 1 byte.
    for (const auto& d : can.master.drives) {
      if (d.port == static_cast<int>(b)) f.ids.push_back(io::kCobHeartbeatBase + d.node_id);
    }
    if (drives && can.master.master_heartbeat_ms > 0) f.ids.push_back(io::kCobHeartbeatBase + can.master.master_node_id);
    if (can.sensor_bus == static_cast<int>(b) && can.sensor.profile == io::FtProfile::kDockhil) {
      f.ids.push_back(can.sensor.data_base_id);
      f.ids.push_back(can.sensor.data_base_id + 1);
    }
    if (can.clock == RigClock::kLockstep && can.ack_bus == static_cast<int>(b)) f.ids.push_back(can.lockstep_ack_id);
  }
  return out;
}

std::vector<io::BusLoadInput> busLoadInputs(const CanConfig& can, double loop_rate_hz, double sensor_rate_hz) {
  std::vector<io::BusLoadInput> out;
  for (std::size_t b = 0; b < can.buses.size(); ++b) {
    const auto& bus = can.buses[b];
    // The frames fdFraming() puts in CAN FD frames on this bus (BRS with a data bit rate).
    const bool fdf = bus.fd_frames;
    const bool brs = fdf && bus.data_bitrate > 0.0;
    io::BusLoadInput in;
    in.bus = bus.name + " (" + bus.interface + ")";
    in.nominal_bitrate = bus.bitrate;
    in.data_bitrate = bus.data_bitrate;
    in.fd = bus.fd;
    in.loop_rate_hz = loop_rate_hz;
    int drives = 0;
    for (const auto& d : can.master.drives) drives += d.port == static_cast<int>(b) ? 1 : 0;
    if (drives > 0) {
      in.frames_per_tick.push_back({"SYNC", can.master.sync_counter_overflow > 0 ? 1 : 0, false, fdf, brs, 1});
      in.frames_per_tick.push_back({"RPDO", 6, false, fdf, brs, drives});
      in.frames_per_tick.push_back({"TPDO", 6, false, fdf, brs, drives});
      // Worst case: every heartbeat on the bus falls into the same tick (drives and master).
      // CAN FD frames with fd_frames (CiA 1301), like fdFraming().
      in.frames_per_tick.push_back({"heartbeat", 1, false, fdf, brs, drives + (can.master.master_heartbeat_ms ? 1 : 0)});
    }
    if (can.sensor_bus == static_cast<int>(b)) {
      const auto& sc = can.sensor;
      switch (sc.profile) {
        case io::FtProfile::kDockhil: {
          const int samples = static_cast<int>(std::ceil(sensor_rate_hz / loop_rate_hz - 1e-9));
          in.frames_per_tick.push_back({"F/T", 8, false, fdf, brs, 2 * std::max(samples, 1)});
          break;
        }
        case io::FtProfile::kRobotousRft: {
          // Two 8-byte response frames per output sample, at the sensor's output rate.
          const double rate = std::min(io::rftRateHz(sc.rft.output_rate_code), sensor_rate_hz);
          const int samples = static_cast<int>(std::ceil(rate / loop_rate_hz - 1e-9));
          in.frames_per_tick.push_back({"F/T (RFT)", 8, false, false, false, 2 * std::max(samples, 1)});
          break;
        }
        case io::FtProfile::kAtiNetCan:
          // One gauge request (DLC 0) and its two answers (8 and 6 bytes) per tick.
          in.frames_per_tick.push_back({"F/T request (ATI)", 0, false, false, false, 1});
          in.frames_per_tick.push_back({"F/T gauges 1 (ATI)", 8, false, false, false, 1});
          in.frames_per_tick.push_back({"F/T gauges 2 (ATI)", 6, false, false, false, 1});
          break;
        case io::FtProfile::kCanopen:
          // Each mapped TPDO once per SYNC (one SYNC per tick).
          for (int p = 1; p <= 4; ++p) {
            const int len = io::canopenFtPdoLength(sc.canopen, p);
            if (len > 0) in.frames_per_tick.push_back({"F/T TPDO" + std::to_string(p), len, false, false, false, 1});
          }
          break;
      }
    }
    if (can.clock == RigClock::kLockstep && can.ack_bus == static_cast<int>(b)) {
      in.frames_per_tick.push_back({"lockstep ack", 8, false, fdf, brs, 1});
    }
    if (!in.frames_per_tick.empty()) out.push_back(in);
  }
  return out;
}

}  // namespace dockhil::config
