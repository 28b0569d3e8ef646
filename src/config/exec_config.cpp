#include "dockhil/config/exec_config.h"

#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>

#include "dockhil/config/contact_config.h"
#include "dockhil/contact/interference_standin.h"
#include "dockhil/config/yaml_reader.h"

namespace dockhil::config {

namespace {
// The interference check takes bounded primitives only (exec/interference.h): its distance
// queries are FCL's closed forms and GJK, allocation-free.
// A primitive, or a shape with a conservative primitive stand-in (contact/interference_standin.h).
bool interferenceShape(const contact::ShapeSpec& s) { return contact::interferenceCheckable(s); }
}  // namespace

void readInterference(Reader i, const std::string& base_dir, const contact::GeometricContactParams* geometric,
                      const PlatformCollisionSource& platform, SafetyConfig& p) {
  // The whole check from this block (a scenario's replaces the rig's).
  const SafetyConfig defaults;
  p.frame_shapes.clear();
  p.frame_platform_links.clear();
  p.interference_mechanisms = false;
  p.top_plate_opening_radius_m = defaults.top_plate_opening_radius_m;
  p.interference = true;
  p.min_clearance_m = i.number("min_clearance_m", Range::nonNegative());
  // A size the block leaves out: the URDF's collision geometry of that part (loaded once).
  std::optional<model::PlatformCollision> urdf;
  const auto size = [&](Reader& r, const std::string& key, double model::PlatformCollision::*field,
                        std::string model::PlatformCollision::*error, const std::string& part) {
    if (r.has(key)) return r.number(key, Range::positive());
    if (!urdf) urdf = platform.load ? platform.load() : model::PlatformCollision{};
    const double v = (*urdf).*field;
    if (const std::string& why = (*urdf).*error; !why.empty()) {
      r.fail(key, "not given, and the platform URDF's <collision> for " + part + " cannot be taken: " + why + "; give " + key +
                      " or mend the URDF (docs/safety.md)");
    }
    if (!(v > 0.0)) {
      r.fail(key, "not given, and the platform URDF" + (platform.urdf_path.empty() ? std::string() : " (" + platform.urdf_path + ")") +
                      " has no <collision> for " + part + ": give " + key + " or the URDF's collision geometry (docs/safety.md)");
    }
    return v;
  };
  p.leg_radius_m = size(i, "leg_radius_m", &model::PlatformCollision::leg_radius_m, &model::PlatformCollision::legs_error,
                        "the legs (cylinders on their prismatic joints' links)");
  const auto plate = [&](const std::string& key, double model::PlatformCollision::*radius, double model::PlatformCollision::*thickness,
                         std::string model::PlatformCollision::*error, const std::string& link, double* r_out, double* t_out) {
    if (!i.has(key)) {  // the whole plate from the URDF
      (void)size(i, key, radius, error, "the " + key + " (a cylinder on " + link + ")");
      *r_out = (*urdf).*radius;
      *t_out = (*urdf).*thickness;
      return;
    }
    Reader t = i.child(key);
    *r_out = size(t, "radius_m", radius, error, "the " + key + " (a cylinder on " + link + ")");
    *t_out = size(t, "thickness_m", thickness, error, "the " + key + " (a cylinder on " + link + ")");
    if (key == "top_plate" && t.has("opening_radius_m")) {
      p.top_plate_opening_radius_m = t.number("opening_radius_m", Range::nonNegative());
      if (!(p.top_plate_opening_radius_m < *r_out))
        t.fail("opening_radius_m", "expected opening_radius_m < radius_m (an opening inside the plate)");
    }
    t.finish();
  };
  plate("top_plate", &model::PlatformCollision::top_plate_radius_m, &model::PlatformCollision::top_plate_thickness_m,
        &model::PlatformCollision::top_plate_error, "the top link", &p.top_plate_radius_m, &p.top_plate_thickness_m);
  plate("base_plate", &model::PlatformCollision::base_plate_radius_m, &model::PlatformCollision::base_plate_thickness_m,
        &model::PlatformCollision::base_plate_error, "the base link", &p.base_plate_radius_m, &p.base_plate_thickness_m);
  if (i.has("frame")) {
    Reader f = i.child("frame");
    // A link of a URDF is a fixed part posed in the base frame by its fixed joints up to the
    // URDF's root, or to base_link in the platform URDF (a link that moves, the top's or a leg's,
    // is refused: loadUrdfFixedCollision).
    bool platform_urdf = false;
    if (f.has("urdf") && !platform.urdf_path.empty()) {
      const std::string file = f.string("urdf");
      const std::filesystem::path at = std::filesystem::path(file).is_absolute() ? std::filesystem::path(file)
                                                                                   : std::filesystem::path(base_dir) / file;
      std::error_code e1, e2;
      const auto a = std::filesystem::weakly_canonical(at, e1);
      const auto b = std::filesystem::weakly_canonical(platform.urdf_path, e2);
      platform_urdf = !e1 && !e2 && a == b;
    }
    const std::string fixed_to = platform_urdf ? model::StewartGeometry{}.base_frame : std::string();
    p.frame_shapes = readShapes(f, base_dir, "the interference check (a frame part's distance, no contact law)", &fixed_to);
    if (platform_urdf) p.frame_platform_links.push_back(f.string("link"));
    for (const auto& shape : p.frame_shapes) {
      if (!interferenceShape(shape)) {
        f.fail("", "shape '" + shape.name + "' is a " + contact::toString(shape.type) +
                       ": the interference check takes sphere, box, cylinder, cone and capsule shapes, cone shells (a conservative hull) and halfspaces with an extent");
      }
    }
    f.finish();
  }
  if (i.has("mechanisms")) {
    p.interference_mechanisms = i.boolean("mechanisms");
    if (p.interference_mechanisms) {
      if (geometric == nullptr) i.fail("mechanisms", "expected contact.model: geometric (the mechanisms' shapes)");
      for (const contact::MechanismSpec* m : {&geometric->active, &geometric->passive}) {
        for (const auto& shape : m->shapes) {
          if (!interferenceShape(shape)) {
            i.fail("mechanisms", "shape '" + m->name + "." + shape.name + "' is a " + contact::toString(shape.type) +
                                     ": the interference check takes sphere, box, cylinder, cone and capsule shapes, cone shells (a conservative hull) and halfspaces with an extent");
          }
        }
      }
    }
  }
  // A size from the URDF: the URDF is the rig's collision geometry, and a <collision> the check
  // does not take (a bracket's) would be a part left unchecked.
  if (urdf) {
    if (const std::string unchecked = model::uncheckedCollision(*urdf, p.frame_platform_links); !unchecked.empty()) {
      i.fail("", "takes sizes from the platform URDF's <collision>, and " + unchecked +
                     ": remove that <collision>, check the part as said, or give every size here (docs/safety.md)");
    }
  }
  i.finish();
}

ExecConfig readExecConfig(Reader e, const std::string& base_dir, const contact::GeometricContactParams* geometric,
                          const PlatformCollisionSource& platform) {
  ExecConfig out;
  out.present = true;
  {
    Reader r = e.child("realtime");
    out.realtime.enforce = r.boolean("enforce");
    out.realtime.lock_memory = r.boolean("lock_memory");
    out.realtime.priority = static_cast<int>(r.integer("priority", Range::closed(0, 99)));
    out.realtime.cpu = static_cast<int>(r.integer("cpu", Range::closed(-1, 1023)));
    out.realtime.prefault_stack_kib = static_cast<int>(r.integer("prefault_stack_kib", Range::closed(0, 65536)));
    if (r.has("cpu_dma_latency_us"))
      out.realtime.cpu_dma_latency_us = static_cast<int>(r.integer("cpu_dma_latency_us", Range::closed(-1, 2000000000)));
    if (r.has("wake_ahead_us"))
      out.realtime.wake_ahead_us = static_cast<int>(r.integer("wake_ahead_us", Range::closed(0, 5000)));
    if (r.has("helper_cpu")) {
      out.realtime.helper_cpu = static_cast<int>(r.integer("helper_cpu", Range::closed(-1, 1023)));
      if (out.realtime.helper_cpu >= 0 && out.realtime.helper_cpu == out.realtime.cpu)
        r.fail("helper_cpu", "expected a CPU other than executive.realtime.cpu (the loop's)");
    }
    r.finish();
  }
  {
    Reader s = e.child("safety");
    auto& p = out.safety;
    p.force_warn_N = s.number("force_warn_N", Range::positive());
    p.force_stop_N = s.number("force_stop_N", Range::positive());
    if (p.force_warn_N > p.force_stop_N) s.fail("force_warn_N", "expected force_warn_N <= force_stop_N");
    p.torque_warn_Nm = s.number("torque_warn_Nm", Range::positive());
    p.torque_stop_Nm = s.number("torque_stop_Nm", Range::positive());
    if (p.torque_warn_Nm > p.torque_stop_Nm) s.fail("torque_warn_Nm", "expected torque_warn_Nm <= torque_stop_Nm");
    p.leg_velocity_mps = s.number("leg_velocity_mps", Range::nonNegative());
    p.leg_accel_mps2 = s.number("leg_accel_mps2", Range::positive());
    p.leg_jerk_mps3 = s.numberOr("leg_jerk_mps3", p.leg_jerk_mps3, Range::positive());
    p.stroke_margin_m = s.number("stroke_margin_m", Range::nonNegative());
    p.energy_growth_rel = s.number("energy_growth_rel", Range::positive());
    p.energy_floor_J = s.number("energy_floor_J", Range::positive());
    p.contact_threshold_N = s.number("contact_threshold_N", Range::positive());
    p.overrun_fault_streak = static_cast<int>(s.integer("overrun_fault_streak", Range::closed(1, 100000)));
    if (s.has("interference")) readInterference(s.child("interference"), base_dir, geometric, platform, p);
    s.finish();
  }
  {
    Reader m = e.child("motion");
    out.motion.max_speed_mps = m.number("max_speed_mps", Range::positive());
    out.motion.max_rate_radps = m.number("max_rate_radps", Range::positive());
    out.motion.min_duration_s = m.number("min_duration_s", Range::nonNegative());
    out.motion.settle_s = m.number("settle_s", Range::nonNegative());
    // Optional: the separation before a stop's return home (exec::Executive, docs/executive.md).
    out.motion.separation_m = m.numberOr("separation_m", 0.0, Range::closed(0.0, 0.5));
    if (m.has("separation_speed_mps")) {
      out.motion.separation_speed_mps = m.number("separation_speed_mps", Range{0.0, 1.0, true, false});
      const double v_leg = out.safety.leg_velocity_mps;
      if (v_leg > 0.0 && out.motion.separation_speed_mps > v_leg) {
        char why[160];
        std::snprintf(why, sizeof why, "the separation's peak speed %g m/s is above executive.safety.leg_velocity_mps %g m/s",
                      out.motion.separation_speed_mps, v_leg);
        m.fail("separation_speed_mps", why);
      }
    }
    m.finish();
  }
  {
    Reader t = e.child("telemetry");
    out.telemetry.url = t.string("url");
    out.telemetry.channel_prefix = t.string("channel_prefix");
    out.telemetry.decimation = static_cast<int>(t.integer("decimation", Range::closed(1, 100000)));
    out.telemetry.stats_decimation = static_cast<int>(t.integer("stats_decimation", Range::closed(1, 100000)));
    if (t.has("log_file")) out.telemetry.log_file = t.string("log_file");
    t.finish();
  }
  {
    Reader c = e.child("commands");
    out.commands.key_file = c.string("key_file");
    out.commands.channel = c.string("channel");
    if (out.commands.channel.empty()) c.fail("channel", "expected a channel name");
    out.commands.auto_arm = c.boolean("auto_arm");
    out.commands.auto_start = c.boolean("auto_start");
    if (c.has("rig_id")) out.commands.rig_id = c.string("rig_id");
    if (c.has("state_dir")) out.commands.state_dir = c.string("state_dir");
    if (!out.commands.key_file.empty() && out.commands.rig_id.empty())
      c.fail("rig_id", "expected this rig's id (bound into every command's MAC) when key_file is set");
    for (const char ch : out.commands.rig_id) {
      if (static_cast<unsigned char>(ch) < 0x20 || static_cast<unsigned char>(ch) > 0x7E)
        c.fail("rig_id", "expected printable ASCII (0x20..0x7E)");
    }
    if (out.commands.rig_id.size() > 64) c.fail("rig_id", "expected at most 64 bytes");
    c.finish();
  }
  out.tare_s = e.number("tare_s", Range{0.0, kMaxTareS, true, false});  // (0, 60] s
  out.tare_min_samples = static_cast<int>(e.integer("tare_min_samples", Range::closed(1, 1000000)));
  out.run_s = e.number("run_s", Range::nonNegative());
  if (out.run_s > kMaxRunS) {
    std::ostringstream what;
    what << "expected a number [0, " << kMaxRunS << "] s (0: scenario.duration_s; the daemon keeps the run's "
         << "signals in memory, 2 values per tick), got " << out.run_s;
    e.fail("run_s", what.str());
  }
  out.exit_when_done = e.boolean("exit_when_done");
  out.summary_file = e.string("summary_file");
  if (e.has("can_log_file")) out.can_log_file = e.string("can_log_file");
  e.finish();
  return out;
}

}  // namespace dockhil::config
