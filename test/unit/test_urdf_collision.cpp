// The platform URDF's <collision> geometry as the interference check takes it
// (model::PlatformCollision): the legs' cylinders along the prismatic joint's axis whatever the
// link frames, their lengths against the capsule between the joint centres, and <collision> on
// links the check does not take (refused where the check takes sizes from the URDF, noted
// otherwise). The URDFs are written here, from the reference platform's figures
// (tools/gen_stewart_urdf.py), with the leg frames in either convention.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <utility>
#include <unistd.h>

#include <Eigen/Geometry>

#include "dockhil/config/rig_config.h"
#include "dockhil/exec/safety.h"
#include "dockhil/model/stewart.h"

namespace {

using namespace dockhil;
using model::Vec3;

constexpr double kPi = 3.14159265358979323846;
constexpr double kStroke = 0.25;

/// How the test's URDF writes its legs.
struct Variant {
  /// The leg links' frames turned so that the prismatic joint's axis is their x (the reference
  /// has it as z); the cylinders turned to match unless cylinders_along_z.
  bool x_frames = false;
  bool cylinders_along_z = false;
  /// Along the leg from the universal joint's centre, at zero slide, as offsets from the
  /// reference's: housing 0 .. L0 - stroke, rod L0 - 2 stroke .. L0.
  double housing_from = 0.0, housing_to = 0.0, rod_from = 0.0, rod_to = 0.0;
  std::string base_geometry = "<cylinder radius=\"1.05\" length=\"0.05\"/>";
  std::string extra;  ///< more links and joints
};

std::string num(double x) {
  std::ostringstream s;
  s << std::setprecision(17) << x;
  return s.str();
}
std::string vec(const Vec3& v) { return num(v.x()) + " " + num(v.y()) + " " + num(v.z()); }

/// URDF rpy (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation.
std::string rpy(const Eigen::Matrix3d& r) {
  const Vec3 ypr = r.eulerAngles(2, 1, 0);
  return num(ypr.z()) + " " + num(ypr.y()) + " " + num(ypr.x());
}

std::string cylinderLink(const std::string& name, double radius, double from, double to, bool x_axis, bool turned) {
  const double c = 0.5 * (from + to);
  const Vec3 origin = x_axis && turned ? Vec3(c, 0.0, 0.0) : Vec3(0.0, 0.0, c);
  return "  <link name=\"" + name + "\"><collision><origin xyz=\"" + vec(origin) + "\" rpy=\"0 " +
         (x_axis && turned ? num(kPi / 2.0) : std::string("0")) + " 0\"/><geometry><cylinder radius=\"" + num(radius) +
         "\" length=\"" + num(to - from) + "\"/></geometry></collision></link>\n";
}

/// The reference platform (base r 1 m, top r 0.6 m, 1.1 m home height, stroke +/- 0.25 m).
std::string platformUrdf(const Variant& v) {
  std::string out = "<?xml version=\"1.0\"?>\n<robot name=\"test_platform\">\n";
  out += "  <link name=\"base_link\"><collision><origin xyz=\"0 0 -0.025\"/><geometry>" + v.base_geometry +
         "</geometry></collision></link>\n";
  out += "  <link name=\"top_link\"><collision><origin xyz=\"0 0 -0.02\"/><geometry><cylinder radius=\"0.65\" "
         "length=\"0.04\"/></geometry></collision></link>\n";
  out += "  <joint name=\"top_floating\" type=\"floating\"><parent link=\"base_link\"/><child link=\"top_link\"/>"
         "<origin xyz=\"0 0 1.1\"/></joint>\n";
  const double base_deg[6] = {-12, 12, 108, 132, 228, 252};
  const double top_deg[6] = {-50, 50, 70, 170, 190, 290};
  for (int k = 0; k < 6; ++k) {
    const std::string i = std::to_string(k + 1);
    const double ab = base_deg[k] * kPi / 180.0, at = top_deg[k] * kPi / 180.0;
    const Vec3 a(std::cos(ab), std::sin(ab), 0.0);
    const Vec3 b(0.6 * std::cos(at), 0.6 * std::sin(at), 0.0);
    const Vec3 d = b + Vec3(0.0, 0.0, 1.1) - a;
    const double l0 = d.norm();
    const Vec3 n = d / l0;
    // z onto the leg (the generator's rpy (0, pitch, yaw)); x onto it: R0 Ry(-pi/2).
    const Eigen::Matrix3d r0 =
        (Eigen::AngleAxisd(std::atan2(n.y(), n.x()), Vec3::UnitZ()) * Eigen::AngleAxisd(std::acos(n.z()), Vec3::UnitY()))
            .toRotationMatrix();
    const Eigen::Matrix3d r = v.x_frames ? Eigen::Matrix3d(r0 * Eigen::AngleAxisd(-kPi / 2.0, Vec3::UnitY())) : r0;
    const Vec3 axis = v.x_frames ? Vec3::UnitX() : Vec3::UnitZ();
    const bool turned = !v.cylinders_along_z;
    out += "  <link name=\"top_anchor" + i + "\"/>\n  <joint name=\"top_anchor" + i +
           "_fixed\" type=\"fixed\"><parent link=\"top_link\"/><child link=\"top_anchor" + i + "\"/><origin xyz=\"" +
           vec(b) + "\"/></joint>\n";
    out += "  <link name=\"leg" + i + "_u\"/>\n";
    out += cylinderLink("leg" + i + "_cyl", 0.03, v.housing_from, l0 - kStroke + v.housing_to, v.x_frames, turned);
    out += cylinderLink("leg" + i + "_rod", 0.02, l0 - 2 * kStroke + v.rod_from, l0 + v.rod_to, v.x_frames, turned);
    out += "  <link name=\"leg" + i + "_tip\"/>\n";
    const std::string lim = "<limit lower=\"-0.785\" upper=\"0.785\" effort=\"0\" velocity=\"2\"/>";
    out += "  <joint name=\"leg" + i + "_u1\" type=\"revolute\"><parent link=\"base_link\"/><child link=\"leg" + i +
           "_u\"/><origin xyz=\"" + vec(a) + "\" rpy=\"" + rpy(r) + "\"/><axis xyz=\"" +
           (v.x_frames ? "0 0 1" : "1 0 0") + "\"/>" + lim + "</joint>\n";
    out += "  <joint name=\"leg" + i + "_u2\" type=\"revolute\"><parent link=\"leg" + i + "_u\"/><child link=\"leg" + i +
           "_cyl\"/><origin xyz=\"0 0 0\"/><axis xyz=\"0 1 0\"/>" + lim + "</joint>\n";
    out += "  <joint name=\"leg" + i + "_slide\" type=\"prismatic\"><parent link=\"leg" + i + "_cyl\"/><child link=\"leg" +
           i + "_rod\"/><origin xyz=\"0 0 0\"/><axis xyz=\"" + vec(axis) +
           "\"/><limit lower=\"-0.25\" upper=\"0.25\" effort=\"20000\" velocity=\"0.5\"/></joint>\n";
    out += "  <joint name=\"leg" + i + "_tip_fixed\" type=\"fixed\"><parent link=\"leg" + i + "_rod\"/><child link=\"leg" +
           i + "_tip\"/><origin xyz=\"" + vec(l0 * axis) + "\"/></joint>\n";
  }
  return out + v.extra + "</robot>\n";
}

std::filesystem::path tmpDir() {
  const auto dir = std::filesystem::temp_directory_path() / ("dockhil_urdf_collision_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

std::string write(const std::string& name, const std::string& text) {
  const auto p = tmpDir() / name;
  std::ofstream(p) << text;
  return p.string();
}

std::array<model::LoopClosure, model::kNumLegs> closures() {
  std::array<model::LoopClosure, model::kNumLegs> c;
  for (int k = 0; k < model::kNumLegs; ++k)
    c[static_cast<std::size_t>(k)] = {"leg" + std::to_string(k + 1) + "_tip", "top_anchor" + std::to_string(k + 1)};
  return c;
}

model::StewartGeometry load(const std::string& name, const Variant& v) {
  return model::loadStewartUrdf(write(name + ".urdf", platformUrdf(v)), closures());
}

/// The reference rig (config/validation.yaml) on a URDF, with an interference block (or none).
std::string rig(const std::string& name, const std::string& urdf_text, const std::string& interference) {
  std::ifstream in(std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const std::string urdf_key = "urdf: stewart.urdf", anchor = "    overrun_fault_streak: 10\n";
  EXPECT_NE(text.find(urdf_key), std::string::npos);
  EXPECT_NE(text.find(anchor), std::string::npos);
  text.replace(text.find(urdf_key), urdf_key.size(), "urdf: " + write(name + ".urdf", urdf_text));
  text.replace(text.find(anchor), anchor.size(), anchor + interference);
  return write(name + ".yaml", text);
}

/// "" when the rig and its platform load; the ConfigError's text otherwise.
std::string rigError(const std::string& path, std::string* note = nullptr) {
  try {
    const config::RigConfig cfg = config::loadRigConfig(path);
    const model::StewartGeometry g = config::loadPlatform(cfg);
    if (note != nullptr) *note = config::uncheckedCollisionNote(cfg, g);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

class UrdfCollision : public ::testing::Test {
 protected:
  void TearDown() override { std::filesystem::remove_all(tmpDir()); }
};

TEST_F(UrdfCollision, TheTestsUrdfIsTheShippedPlatform) {
  // The generator's figures written here give the shipped URDF's platform and collision sizes.
  const model::StewartGeometry mine = load("reference", Variant{});
  const model::StewartGeometry shipped =
      model::loadStewartUrdf(std::string(DOCKHIL_SOURCE_DIR) + "/config/stewart.urdf", closures());
  for (std::size_t i = 0; i < model::kNumLegs; ++i) {
    EXPECT_LT((mine.legs[i].base_anchor_m - shipped.legs[i].base_anchor_m).norm(), 1e-9);
    EXPECT_LT((mine.legs[i].top_anchor_m - shipped.legs[i].top_anchor_m).norm(), 1e-9);
    EXPECT_NEAR(mine.legs[i].min_length_m, shipped.legs[i].min_length_m, 1e-9);
  }
  EXPECT_EQ(mine.collision.legs_error, "");
  EXPECT_EQ(mine.collision.leg_radius_m, 0.03);
  EXPECT_EQ(shipped.collision.legs_error, "");
  EXPECT_TRUE(shipped.collision.unchecked_links.empty());
  EXPECT_EQ(model::uncheckedCollision(shipped.collision), "");
}

TEST_F(UrdfCollision, ALegsCylindersLieAlongItsPrismaticJointsAxisNotItsLinksZ) {
  const model::StewartGeometry ref = load("z_frames", Variant{});
  // Leg frames turned so that the slide is their x, the cylinders turned to match: the same
  // platform and the same collision geometry (the review's case 1: it had been refused).
  Variant x;
  x.x_frames = true;
  const model::StewartGeometry turned = load("x_frames", x);
  EXPECT_EQ(turned.collision.legs_error, "");
  EXPECT_EQ(turned.collision.leg_radius_m, 0.03);
  EXPECT_LT((turned.home_top_in_base.position_m - ref.home_top_in_base.position_m).norm(), 1e-9);
  for (std::size_t i = 0; i < model::kNumLegs; ++i)
    EXPECT_LT((turned.legs[i].base_anchor_m - ref.legs[i].base_anchor_m).norm(), 1e-9);
  // The same frames with the cylinders left along the links' z: across the leg, refused (the
  // review's case 2: it had been taken, the link's z being checked instead of the slide).
  x.cylinders_along_z = true;
  const model::StewartGeometry across = load("x_frames_z_cylinders", x);
  const std::string& e = across.collision.legs_error;
  EXPECT_TRUE(has(e, "link 'leg1_cyl'")) << e;
  EXPECT_TRUE(has(e, "on the leg's axis (the <axis> of its prismatic joint 'leg1_slide'")) << e;
  EXPECT_EQ(across.collision.leg_radius_m, 0.0);
  // The platform itself loads either way (only the check that takes the size refuses it).
  EXPECT_LT((across.home_top_in_base.position_m - ref.home_top_in_base.position_m).norm(), 1e-9);
}

TEST_F(UrdfCollision, ALegsCylindersLieInsideTheCapsuleBetweenItsJointCentres) {
  // The capsule's radius R is the legs' largest, the housings' 0.03 m; a cylinder of radius r past
  // a joint centre by e has its far rim hypot(e, r) from that centre, inside the capsule's
  // hemispherical end while that is <= R (+ the 1 mm tolerance: 0.031 m).
  const double tol = model::kLegSpanToleranceM;
  EXPECT_EQ(load("ref", Variant{}).collision.legs_error, "");
  const auto error = [&](const std::string& name, Variant v) { return load(name, v).collision.legs_error; };
  // Within the tolerance either way: taken.
  Variant v;
  v.housing_to = 0.5 * tol;
  v.rod_to = -0.5 * tol;
  v.housing_from = 0.5 * tol;
  EXPECT_EQ(error("within", v), "");
  // The housing (r = R = 0.03) past the shortest leg's tip: 7.5 mm is inside (hypot 0.030923 m),
  // 8.1 mm outside (hypot 0.031074 m > 0.031); 50 mm far outside (its rim 0.0583 m out).
  v = Variant{};
  v.housing_to = 0.0075;
  EXPECT_EQ(error("housing_7_5mm", v), "");
  v.housing_to = 0.0081;
  std::string e = error("housing_8_1mm", v);
  EXPECT_TRUE(has(e, "link 'leg1_cyl': <collision> cylinder reaches 0.0081 m beyond the spherical joint's centre of the shortest leg")) << e;
  EXPECT_TRUE(has(e, "its rim 0.031074")) << e;
  EXPECT_TRUE(has(e, "inside the capsule between its joint centres that the interference check takes (radius 0.03 m")) << e;
  v.housing_to = 0.05;
  e = error("long_housing", v);
  EXPECT_TRUE(has(e, "link 'leg1_cyl': <collision> cylinder reaches 0.05")) << e;
  EXPECT_TRUE(has(e, "its rim 0.0583095 m from that centre")) << e;
  // The housing behind the universal joint (40 mm, a trunnion mount's rear end): rim 0.05 m out.
  v = Variant{};
  v.housing_from = -0.04;
  e = error("rear_housing", v);
  EXPECT_TRUE(has(e, "link 'leg1_cyl': <collision> cylinder reaches 0.04 m behind the universal joint's centre, its rim 0.05 m")) << e;
  // ... 7.5 mm behind: inside the end.
  v.housing_from = -0.0075;
  EXPECT_EQ(error("rear_housing_7_5mm", v), "");
  // The rod (r = 0.02) past its tip: 20 mm is inside (hypot 0.028284 < R, the review's case: it
  // had been refused), 23 mm too (0.030480), 25 mm outside (0.032016).
  v = Variant{};
  v.rod_from = v.rod_to = 0.02;
  EXPECT_EQ(error("rod_20mm", v), "");
  EXPECT_EQ(load("rod_20mm_radius", v).collision.leg_radius_m, 0.03);
  v.rod_from = v.rod_to = 0.023;
  EXPECT_EQ(error("rod_23mm", v), "");
  v.rod_from = v.rod_to = 0.025;
  e = error("rod_25mm", v);
  EXPECT_TRUE(has(e, "link 'leg1_rod': <collision> cylinder reaches 0.025 m beyond the spherical joint's centre, its rim 0.0320156")) << e;
  // A rod so long that it passes the universal joint at the shortest leg: from 0.2 m at zero
  // slide, 0.05 m behind at the lower limit (-0.25), rim hypot(0.05, 0.02) = 0.0538516 m.
  v = Variant{};
  const double l0 = load("l0", Variant{}).legs[0].min_length_m + kStroke;
  v.rod_from = 0.2 - (l0 - 2 * kStroke);
  e = error("rod_behind", v);
  EXPECT_TRUE(has(e, "link 'leg1_rod'")) << e;
  EXPECT_TRUE(has(e, "behind the universal joint's centre with joint 'leg1_slide' at its lower limit, its rim 0.0538516")) << e;
  // A leg partly without cylinders (a short housing, a rod short of the tip) is taken: the
  // capsule covers the whole leg, more than the URDF says is there (conservative).
  v = Variant{};
  v.housing_to = 0.6 - (l0 - kStroke);
  EXPECT_EQ(error("gap", v), "");
  EXPECT_EQ(load("gap_radius", v).collision.leg_radius_m, 0.03);
  v = Variant{};
  v.rod_to = -0.03;
  EXPECT_EQ(error("short_rod", v), "");
  // Through a rig: refused at the key that takes the legs' radius; taken with the key given,
  // with the note that the URDF's leg geometry is not checked.
  v = Variant{};
  v.housing_to = 0.05;
  const std::string text = platformUrdf(v);
  e = rigError(rig("span_rig", text, "    interference: {min_clearance_m: 0.02}\n"));
  EXPECT_TRUE(has(e, "executive.safety.interference.leg_radius_m: not given")) << e;
  EXPECT_TRUE(has(e, "link 'leg1_cyl': <collision> cylinder reaches 0.05")) << e;
  std::string note;
  EXPECT_EQ(rigError(rig("span_rig_keyed", text, "    interference: {min_clearance_m: 0.02, leg_radius_m: 0.03}\n"), &note), "");
  EXPECT_TRUE(has(note, "the interference check sizes the legs by executive.safety.interference.leg_radius_m and does not check "
                        "the platform URDF's <collision> there")) << note;
  EXPECT_TRUE(has(note, "link 'leg1_cyl': <collision> cylinder reaches 0.05")) << note;
  EXPECT_EQ(rigError(rig("span_rig_off", text, ""), &note), "");
  EXPECT_EQ(note, "");  // no check, nothing sized by a key
}

TEST_F(UrdfCollision, CollisionOnLinksTheCheckDoesNotTakeIsRefusedWhereItTakesSizesAndNotedOtherwise) {
  // A bracket on the top plate and a collision on a top anchor: the check takes neither.
  Variant v;
  v.extra =
      "  <link name=\"bracket\"><collision><origin xyz=\"0 0 0.05\"/><geometry><box size=\"0.1 0.1 0.1\"/></geometry>"
      "</collision></link>\n"
      "  <joint name=\"bracket_fixed\" type=\"fixed\"><parent link=\"top_link\"/><child link=\"bracket\"/>"
      "<origin xyz=\"0.3 0 0\"/></joint>\n";
  std::string text = platformUrdf(v);
  const std::string anchor3 = "<link name=\"top_anchor3\"/>";
  ASSERT_TRUE(has(text, anchor3));
  text.replace(text.find(anchor3), anchor3.size(),
               "<link name=\"top_anchor3\"><collision><geometry><sphere radius=\"0.02\"/></geometry></collision></link>");
  const std::string urdf = write("bracket.urdf", text);
  const model::StewartGeometry g = model::loadStewartUrdf(urdf, closures());
  ASSERT_EQ(g.collision.unchecked_links.size(), 2u);
  EXPECT_EQ(g.collision.unchecked_links[0], "bracket");
  EXPECT_EQ(g.collision.unchecked_links[1], "top_anchor3");
  EXPECT_EQ(g.collision.legs_error, "");  // the legs and plates themselves are fine
  const std::string what = model::uncheckedCollision(g.collision);
  EXPECT_TRUE(has(what, urdf + ": links 'bracket', 'top_anchor3' have <collision> that the interference check does not take"))
      << what;
  EXPECT_TRUE(has(what, "it takes those of 'base_link', 'top_link' and each leg's prismatic-joint links ('leg1_cyl', "
                        "'leg1_rod', ..., 'leg6_cyl', 'leg6_rod')"))
      << what;
  EXPECT_EQ(model::uncheckedCollision(g.collision, {"bracket", "top_anchor3"}), "");
  // An interference check that takes its sizes from this URDF: refused, naming the links.
  std::string note;
  std::string e = rigError(rig("from_urdf", text, "    interference: {min_clearance_m: 0.02}\n"));
  EXPECT_TRUE(has(e, "executive.safety.interference: takes sizes from the platform URDF's <collision>")) << e;
  EXPECT_TRUE(has(e, "links 'bracket', 'top_anchor3' have <collision> that the interference check does not take")) << e;
  // One size from it is enough to rely on it.
  e = rigError(rig("one_from_urdf", text,
                   "    interference: {min_clearance_m: 0.02, leg_radius_m: 0.03, top_plate: {radius_m: 0.65, thickness_m: 0.04},\n"
                   "                   base_plate: {radius_m: 1.05}}\n"));
  EXPECT_TRUE(has(e, "links 'bracket', 'top_anchor3'")) << e;
  // Every size given: the URDF's geometry is not relied on; it loads, with the note.
  e = rigError(rig("keyed", text,
                   "    interference: {min_clearance_m: 0.02, leg_radius_m: 0.03, top_plate: {radius_m: 0.65, thickness_m: 0.04},\n"
                   "                   base_plate: {radius_m: 1.05, thickness_m: 0.05}}\n"),
               &note);
  EXPECT_EQ(e, "");
  EXPECT_TRUE(has(note, "links 'bracket', 'top_anchor3' have <collision>")) << note;
  EXPECT_FALSE(has(note, "no interference check is configured")) << note;
  // No check at all (dockhil validate's reference): it loads, with the note saying so.
  EXPECT_EQ(rigError(rig("nocheck", text, ""), &note), "");
  EXPECT_TRUE(has(note, "links 'bracket', 'top_anchor3' have <collision>")) << note;
  EXPECT_TRUE(has(note, "no interference check is configured (executive.safety.interference)")) << note;
  // The bracket read as an interference frame part, from this very URDF or another: it moves
  // with the top (its chain to base_link passes the floating joint), not a fixed frame part.
  for (const bool same : {true, false}) {
    const std::string frame_urdf = same ? (tmpDir() / "framed.urdf").string() : urdf;  // rig() writes framed.urdf
    const std::string rig_file = rig("framed", text, "    interference: {min_clearance_m: 0.02, frame: {urdf: " + frame_urdf + ", link: bracket}}\n");
    e = rigError(rig_file);
    EXPECT_TRUE(has(e, rig_file + ":")) << e;
    EXPECT_TRUE(has(e, "executive.safety.interference.frame.urdf: ")) << e;
    EXPECT_TRUE(has(e, "link 'bracket' moves with joint 'top_floating' (floating, from link 'base_link') below 'base_link': not a "
                       "fixed part of the rig")) << e;
  }
  // The reference URDF: nothing to say.
  EXPECT_EQ(rigError(rig("reference", platformUrdf(Variant{}), ""), &note), "");
  EXPECT_EQ(note, "");
  // A CAD mesh on base_link (a used link it cannot take) still loads without a check.
  Variant mesh;
  mesh.base_geometry = "<mesh filename=\"base.stl\"/>";
  EXPECT_EQ(rigError(rig("mesh_base", platformUrdf(mesh), ""), &note), "");
  EXPECT_EQ(note, "");
  e = rigError(rig("mesh_base_check", platformUrdf(mesh), "    interference: {min_clearance_m: 0.02}\n"));
  EXPECT_TRUE(has(e, "base_plate")) << e;
  EXPECT_TRUE(has(e, "link 'base_link': <collision> is a mesh")) << e;
}

/// The smallest clearance of the interference check (the rig's sizes and frame parts) with the
/// platform at its home pose, and its two parts' names.
std::string homeClearance(const std::string& rig_path, double* clearance) {
  const config::RigConfig cfg = config::loadRigConfig(rig_path);
  const model::StewartGeometry g = config::loadPlatform(cfg);
  exec::InterferenceConfig ic = exec::interferenceSizes(cfg.executive.safety);
  for (const auto& shape : cfg.executive.safety.frame_shapes) ic.parts.push_back({"frame." + shape.name, shape, false, false});
  exec::InterferenceCheck check(ic, g);
  const exec::InterferenceCheck::Result r = check.check(g.home_top_in_base);
  *clearance = r.clearance_m;
  return std::string(check.name(r.part_a)) + " " + check.name(r.part_b);
}

TEST_F(UrdfCollision, AFramePartReadFromAUrdfIsPosedByItsFixedJointsAndALinkThatMovesIsRefused) {
  // A column beside leg 1 (its middle about (0.68, -0.33, 0.55)), two fixed joints from
  // base_link: a mount at (0.82, -0.33, 0) turned 90 deg about z, the column 0.08 m along the
  // mount's -y, i.e. at (0.90, -0.33, 0) in the base frame; its box 0.02 x 0.06 x 0.3 m centred
  // 0.5 m up, turned with the mount: 0.06 m along the base's x, 0.02 m along its y.
  Variant v;
  v.extra =
      "  <link name=\"mount\"/>\n"
      "  <joint name=\"mount_fixed\" type=\"fixed\"><parent link=\"base_link\"/><child link=\"mount\"/>"
      "<origin xyz=\"0.82 -0.33 0\" rpy=\"0 0 " + num(kPi / 2.0) + "\"/></joint>\n"
      "  <link name=\"column\"><collision><origin xyz=\"0 0 0.5\"/><geometry><box size=\"0.02 0.06 0.3\"/></geometry>"
      "</collision></link>\n"
      "  <joint name=\"column_fixed\" type=\"fixed\"><parent link=\"mount\"/><child link=\"column\"/>"
      "<origin xyz=\"0 -0.08 0\"/></joint>\n";
  const std::string text = platformUrdf(v);
  const std::string urdf = (tmpDir() / "column.urdf").string();  // the rig's platform URDF (rig() writes it)
  const std::string framed = rig("column", text, "    interference: {min_clearance_m: 0.0, frame: {urdf: " + urdf + ", link: column}}\n");
  // The same column as a hand-placed shape in the base frame.
  const std::string placed = rig("column_placed", platformUrdf(Variant{}),
                                 "    interference: {min_clearance_m: 0.0, frame: {shapes: [{name: column_0, type: box, "
                                 "size_m: [0.06, 0.02, 0.3], pose: {position_m: [0.90, -0.33, 0.5]}}]}}\n");
  const config::RigConfig cfg = config::loadRigConfig(framed);
  ASSERT_EQ(cfg.executive.safety.frame_shapes.size(), 1u);
  const model::Pose& pose = cfg.executive.safety.frame_shapes[0].pose;
  EXPECT_LT((pose.position_m - Vec3(0.90, -0.33, 0.5)).norm(), 1e-12) << pose.position_m.transpose();
  EXPECT_LT((pose.orientation * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-12);
  EXPECT_LT((pose.orientation * Vec3::UnitZ() - Vec3::UnitZ()).norm(), 1e-12);
  double d_framed = -1.0, d_placed = -2.0;
  const std::string parts_framed = homeClearance(framed, &d_framed);
  const std::string parts_placed = homeClearance(placed, &d_placed);
  EXPECT_EQ(parts_framed, "leg1 frame.column_0");
  EXPECT_EQ(parts_placed, parts_framed);
  EXPECT_NEAR(d_framed, d_placed, 1e-9);
  // By hand: leg 1 from (cos -12 deg, sin -12 deg, 0) to 0.6 (cos -50 deg, sin -50 deg) + 1.1 z
  // (the home pose), the box's distance from that segment minimised over 400001 points of it,
  // less the 0.03 m radius: 0.050742 m (0.060863 m with the box not turned by the mount; not
  // the column at the base frame's origin, the old reading, some 0.75 m from every leg).
  EXPECT_NEAR(d_framed, 0.050742, 2e-6);
  // Counted as checked: the URDF's sizes taken, no note.
  std::string note = "?";
  EXPECT_EQ(rigError(framed, &note), "");
  EXPECT_EQ(note, "");
  // A link below a joint that moves is refused at frame.urdf, naming the link and the joint: a
  // leg's clamp (prismatic leg1_slide), the top plate itself (floating).
  v.extra += "  <link name=\"leg1_clamp\"><collision><geometry><sphere radius=\"0.04\"/></geometry></collision></link>\n"
             "  <joint name=\"leg1_clamp_fixed\" type=\"fixed\"><parent link=\"leg1_rod\"/><child link=\"leg1_clamp\"/></joint>\n";
  const std::string clamped = platformUrdf(v);
  for (const auto& [link, joint] : {std::pair<std::string, std::string>{"leg1_clamp", "'leg1_slide' (prismatic, from link 'leg1_cyl')"},
                                    std::pair<std::string, std::string>{"top_link", "'top_floating' (floating, from link 'base_link')"}}) {
    const std::string rig_file = rig("moving_" + link, clamped, "    interference: {min_clearance_m: 0.0, leg_radius_m: 0.03, frame: {urdf: " +
                                                                 (tmpDir() / ("moving_" + link + ".urdf")).string() + ", link: " + link + "}}\n");
    const std::string e = rigError(rig_file);
    EXPECT_TRUE(has(e, rig_file + ":")) << e;
    EXPECT_TRUE(has(e, "executive.safety.interference.frame.urdf: ")) << e;
    EXPECT_TRUE(has(e, "link '" + link + "' moves with joint " + joint + " below 'base_link': not a fixed part of the rig")) << e;
  }
  // Another URDF (the rig's frame): posed up to its root.
  const std::string frame_urdf = write("frame.urdf",
                                       "<?xml version=\"1.0\"?>\n<robot name=\"frame\">\n  <link name=\"floor\"/>\n"
                                       "  <link name=\"post\"><collision><origin xyz=\"0 0 0.5\"/><geometry><box size=\"0.06 0.02 0.3\"/>"
                                       "</geometry></collision></link>\n"
                                       "  <joint name=\"post_fixed\" type=\"fixed\"><parent link=\"floor\"/><child link=\"post\"/>"
                                       "<origin xyz=\"0.90 -0.33 0\"/></joint>\n</robot>\n");
  const std::string other = rig("column_other", platformUrdf(Variant{}),
                                "    interference: {min_clearance_m: 0.0, frame: {urdf: " + frame_urdf + ", link: post}}\n");
  double d_other = -3.0;
  EXPECT_EQ(homeClearance(other, &d_other), "leg1 frame.post_0");
  EXPECT_NEAR(d_other, d_placed, 1e-9);
}

// The pose of a frame part is base <- mount <- column <- collision origin, in that order, each
// with its own rotation and an offset off every axis: composed here with Eigen from the URDF's
// rpy (R = Rz(yaw) Ry(pitch) Rx(roll)), and any other order of the products (or a dropped rpy)
// gives a pose at least a millimetre or a milliradian away.
TEST_F(UrdfCollision, AFramePartsPoseIsTheProductOfItsJointsAndCollisionOriginInThatOrder) {
  const auto rpy = [](double r, double p, double y) {
    return Eigen::Matrix3d((Eigen::AngleAxisd(y, Vec3::UnitZ()) * Eigen::AngleAxisd(p, Vec3::UnitY()) *
                            Eigen::AngleAxisd(r, Vec3::UnitX())).toRotationMatrix());
  };
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity(), joint = Eigen::Isometry3d::Identity(),
                    origin = Eigen::Isometry3d::Identity();
  mount.linear() = rpy(0.1, 0.0, kPi / 2.0);
  mount.translation() = Vec3(0.82, -0.33, 0.0);
  joint.linear() = rpy(0.0, 0.2, 0.3);
  joint.translation() = Vec3(0.0, -0.08, 0.02);
  origin.linear() = rpy(0.3, -0.1, 0.2);
  origin.translation() = Vec3(0.01, 0.02, 0.5);
  const Eigen::Isometry3d expected = mount * joint * origin;
  // The test's power: the other orders are far from it.
  for (const Eigen::Isometry3d& wrong : {Eigen::Isometry3d(mount * origin * joint), Eigen::Isometry3d(joint * mount * origin),
                                         Eigen::Isometry3d(origin * joint * mount)}) {
    ASSERT_GT((wrong.translation() - expected.translation()).norm() +
                  Eigen::AngleAxisd(Eigen::Matrix3d(wrong.linear().transpose() * expected.linear())).angle(),
              1e-3);
  }
  Variant v;
  v.extra = "  <link name=\"mount\"/>\n"
            "  <joint name=\"mount_fixed\" type=\"fixed\"><parent link=\"base_link\"/><child link=\"mount\"/>"
            "<origin xyz=\"0.82 -0.33 0\" rpy=\"0.1 0 " + num(kPi / 2.0) + "\"/></joint>\n"
            "  <link name=\"column\"><collision><origin xyz=\"0.01 0.02 0.5\" rpy=\"0.3 -0.1 0.2\"/>"
            "<geometry><box size=\"0.02 0.06 0.3\"/></geometry></collision></link>\n"
            "  <joint name=\"column_fixed\" type=\"fixed\"><parent link=\"mount\"/><child link=\"column\"/>"
            "<origin xyz=\"0 -0.08 0.02\" rpy=\"0 0.2 0.3\"/></joint>\n";
  const std::string urdf = (tmpDir() / "tilted.urdf").string();  // rig() writes it
  const config::RigConfig cfg = config::loadRigConfig(
      rig("tilted", platformUrdf(v), "    interference: {min_clearance_m: 0.0, frame: {urdf: " + urdf + ", link: column}}\n"));
  ASSERT_EQ(cfg.executive.safety.frame_shapes.size(), 1u);
  const model::Pose& pose = cfg.executive.safety.frame_shapes[0].pose;
  EXPECT_LT((pose.position_m - expected.translation()).norm(), 1e-12) << pose.position_m.transpose();
  EXPECT_LT((pose.orientation.toRotationMatrix() - expected.linear()).norm(), 1e-12);
}

TEST_F(UrdfCollision, GeometryOnAPartSizedByAKeyThatTheCheckDoesNotTakeIsNoted) {
  // A second <collision> on top_link (a 0.2 m box bracket): with the top plate from the URDF
  // refused; with top_plate given, the run is allowed and the note says the bracket is unchecked.
  std::string text = platformUrdf(Variant{});
  const std::string top = "length=\"0.04\"/></geometry></collision>";
  ASSERT_TRUE(has(text, top));
  text.replace(text.find(top), top.size(),
               top + "<collision><origin xyz=\"0.3 0 0.1\"/><geometry><box size=\"0.2 0.2 0.2\"/></geometry></collision>");
  std::string e = rigError(rig("top_two", text, "    interference: {min_clearance_m: 0.02}\n"));
  EXPECT_TRUE(has(e, "link 'top_link' has 2 <collision> elements")) << e;
  std::string note;
  e = rigError(rig("top_two_keyed", text, "    interference: {min_clearance_m: 0.02, top_plate: {radius_m: 0.65, thickness_m: 0.04}}\n"), &note);
  EXPECT_EQ(e, "");
  EXPECT_TRUE(has(note, "the interference check sizes the top plate by executive.safety.interference.top_plate and does not check the "
                        "platform URDF's <collision> there, which it cannot take (")) << note;
  EXPECT_TRUE(has(note, "top_two_keyed.urdf: link 'top_link' has 2 <collision> elements")) << note;
  EXPECT_FALSE(has(note, "legs")) << note;
  // Without a check nothing is sized by a key (and nothing is checked): no such note.
  EXPECT_EQ(rigError(rig("top_two_off", text, ""), &note), "");
  EXPECT_EQ(note, "");
  // A key smaller than the URDF's part: the URDF's geometry beyond it is unchecked, noted; the
  // URDF's own sizes as keys (the seed-000 scenarios'): nothing to say.
  const std::string ref = platformUrdf(Variant{});
  EXPECT_EQ(rigError(rig("thin_legs", ref, "    interference: {min_clearance_m: 0.02, leg_radius_m: 0.02, base_plate: {thickness_m: 0.04}}\n"), &note), "");
  EXPECT_TRUE(has(note, "thin_legs.urdf: the interference check takes the legs' radius as executive.safety.interference.leg_radius_m = "
                        "0.02 m, less than the URDF's <collision> (0.03 m): the URDF's geometry beyond it is not checked")) << note;
  EXPECT_TRUE(has(note, "the base plate's thickness as executive.safety.interference.base_plate.thickness_m = 0.04 m, less than the "
                        "URDF's <collision> (0.05 m)")) << note;
  EXPECT_FALSE(has(note, "top plate")) << note;
  EXPECT_EQ(rigError(rig("same_keys", ref,
                         "    interference: {min_clearance_m: 0.02, leg_radius_m: 0.03, top_plate: {radius_m: 0.65, thickness_m: 0.04},\n"
                         "                   base_plate: {radius_m: 1.05, thickness_m: 0.05}}\n"),
                     &note),
            "");
  EXPECT_EQ(note, "");
  // An opening the check cuts into the URDF's solid top plate (seed 001's socket): noted, with
  // the plate's radius from the URDF.
  EXPECT_EQ(rigError(rig("opening", ref, "    interference: {min_clearance_m: 0.02, top_plate: {opening_radius_m: 0.06}}\n"), &note), "");
  EXPECT_TRUE(has(note, "opening.urdf: the interference check cuts a central opening of "
                        "executive.safety.interference.top_plate.opening_radius_m = 0.06 m into the top plate, which the URDF's "
                        "<collision> (a solid cylinder of radius 0.65 m) does not have: the URDF's geometry inside the opening is "
                        "not checked")) << note;
}

}  // namespace
