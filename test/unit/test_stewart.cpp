/// @file test_stewart.cpp
/// Stewart platform kinematics and URDF loader. Every check compares against a reference that does
/// not share code with the implementation: anchors re-derived from the platform's published
/// formulas, law-of-cosines leg lengths, finite differences, Fichter's singularity, an SVD of a
/// finite-difference Jacobian, and a malloc/operator-new counter.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <new>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <Eigen/Eigenvalues>

#include "dockhil/model/stewart.h"
#include "support/alloc_counter.h"

namespace dockhil::model {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// ---------------------------------------------------------------------------------------------
// Independent reference: the published platform numbers (tools/gen_stewart_urdf.py), written out
// by hand here rather than read back from the generator or the URDF.
// ---------------------------------------------------------------------------------------------
constexpr double kBaseRadius = 1.0;
constexpr double kTopRadius = 0.6;
constexpr double kHomeHeight = 1.1;
constexpr double kStroke = 0.25;
constexpr double kMaxVelocity = 0.5;
// Leg i: base anchor angle / top anchor angle (deg). Base pairs at 0/120/240 +-12, top pairs at
// 60/180/300 +-10, legs crossing over.
constexpr std::array<double, kNumLegs> kBaseAngleDeg = {-12.0, 12.0, 108.0, 132.0, 228.0, 252.0};
constexpr std::array<double, kNumLegs> kTopAngleDeg = {-50.0, 50.0, 70.0, 170.0, 190.0, 290.0};

Vec3 refBaseAnchor(int i) {
  const double a = kBaseAngleDeg[static_cast<std::size_t>(i)] * kDeg;
  return {kBaseRadius * std::cos(a), kBaseRadius * std::sin(a), 0.0};
}
Vec3 refTopAnchor(int i) {
  const double a = kTopAngleDeg[static_cast<std::size_t>(i)] * kDeg;
  return {kTopRadius * std::cos(a), kTopRadius * std::sin(a), 0.0};
}
/// Law of cosines: every leg spans 38 deg of azimuth between radius 1 and 0.6, plus height h;
/// a yaw of the top by theta changes the span to 38 -/+ theta (odd/even legs).
double refLegLength(double height, double span_deg) {
  const double horizontal2 = kBaseRadius * kBaseRadius + kTopRadius * kTopRadius -
                             2.0 * kBaseRadius * kTopRadius * std::cos(span_deg * kDeg);
  return std::sqrt(horizontal2 + height * height);
}
const double kRefHomeLength = refLegLength(kHomeHeight, 38.0);
const double kRefMinLength = kRefHomeLength - kStroke;
const double kRefMaxLength = kRefHomeLength + kStroke;

/// Reference IK written independently of the implementation (rotation matrix from AngleAxis).
LegVector refLengths(const Vec3& p, const Mat3& R) {
  LegVector l;
  for (int i = 0; i < kNumLegs; ++i) l(i) = (p + R * refTopAnchor(i) - refBaseAnchor(i)).norm();
  return l;
}
Mat3 rotationFromVector(const Vec3& w) {
  const double angle = w.norm();
  if (angle == 0.0) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

const std::string kSourceDir = DOCKHIL_SOURCE_DIR;
const std::string kReferenceUrdf = kSourceDir + "/config/stewart.urdf";

std::array<LoopClosure, kNumLegs> referenceClosures() {
  std::array<LoopClosure, kNumLegs> c;
  for (int i = 0; i < kNumLegs; ++i) {
    c[static_cast<std::size_t>(i)] = {"leg" + std::to_string(i + 1) + "_tip", "top_anchor" + std::to_string(i + 1)};
  }
  return c;
}

const StewartGeometry& referenceGeometry() {
  static const StewartGeometry g = loadStewartUrdf(kReferenceUrdf, referenceClosures());
  return g;
}

Pose makePose(const Vec3& p, const Vec3& rotation_vector, const Pose& about) {
  Pose pose;
  pose.position_m = about.position_m + p;
  pose.orientation = (Quat(rotationFromVector(rotation_vector)) * about.orientation).normalized();
  return pose;
}

/// Uniform sample in the unit ball (rejection).
Vec3 sampleBall(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  while (true) {
    const Vec3 v(u(rng), u(rng), u(rng));
    if (v.squaredNorm() <= 1.0) return v;
  }
}

/// The tested workspace: |translation| <= 0.1 m and rotation angle <= 10 deg about any axis,
/// around home. (The box corner of 0.1 m on all three axes combined with 10 deg on all three
/// axes needs ~0.30 m of stroke and lies outside the +-0.25 m legs.)
Pose sampleWorkspace(std::mt19937& rng, const Pose& home) {
  const Vec3 t = 0.1 * sampleBall(rng);
  const Vec3 r = 10.0 * kDeg * sampleBall(rng);
  return makePose(t, r, home);
}

/// The reference anchors with unlimited stroke, so that only the singularity check can fire.
StewartGeometry unlimitedStroke(StewartGeometry g) {
  for (LegGeometry& leg : g.legs) {
    leg.min_length_m = 0.0;
    leg.max_length_m = 100.0;
  }
  return g;
}

// ===================================== URDF loader ===========================================

TEST(StewartUrdf, ReferenceLoadsWithPublishedNumbers) {
  const StewartGeometry& g = referenceGeometry();
  EXPECT_EQ(g.base_frame, "base_link");
  EXPECT_EQ(g.top_frame, "top_link");
  for (int i = 0; i < kNumLegs; ++i) {
    SCOPED_TRACE("leg " + std::to_string(i + 1));
    const LegGeometry& leg = g.legs[static_cast<std::size_t>(i)];
    EXPECT_EQ(leg.name, "leg" + std::to_string(i + 1));
    EXPECT_LT((leg.base_anchor_m - refBaseAnchor(i)).norm(), 1e-9);
    EXPECT_LT((leg.top_anchor_m - refTopAnchor(i)).norm(), 1e-9);
    EXPECT_NEAR(leg.min_length_m, kRefMinLength, 1e-9);
    EXPECT_NEAR(leg.max_length_m, kRefMaxLength, 1e-9);
    EXPECT_DOUBLE_EQ(leg.max_velocity_mps, kMaxVelocity);
  }
  // Home: level, straight above the base centre at the published height, every leg mid-stroke.
  EXPECT_LT((g.home_top_in_base.position_m - Vec3(0, 0, kHomeHeight)).norm(), 1e-9);
  EXPECT_LT(g.home_top_in_base.orientation.angularDistance(Quat::Identity()), 1e-9);
  const StewartKinematics k(g);
  const LegVector home_lengths = k.inverse(g.home_top_in_base);
  for (int i = 0; i < kNumLegs; ++i) EXPECT_NEAR(home_lengths(i), kRefHomeLength, 1e-9) << "leg " << i + 1;
  EXPECT_LT(k.conditionNumber(g.home_top_in_base), 10.0);
}

TEST(StewartUrdf, GeneratorOutputIsUpToDate) {
  if (std::system("python3 --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "python3 not available";
  const std::string cmd = "python3 '" + kSourceDir + "/tools/gen_stewart_urdf.py' --check -o '" + kReferenceUrdf +
                          "' > /dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << "config/stewart.urdf differs from tools/gen_stewart_urdf.py output";
}

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string writeTemp(const std::string& name, const std::string& text) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                     ("dockhil_test_stewart_" + std::to_string(::getpid()) + "_" + name + ".urdf");
  std::ofstream(path) << text;
  return path.string();
}

/// Locates `<element ...` inside the joint block named `joint`; returns npos when absent.
std::size_t findInJoint(const std::string& text, const std::string& joint, const std::string& element) {
  const std::size_t j = text.find("<joint name=\"" + joint + "\"");
  if (j == std::string::npos) return std::string::npos;
  const std::size_t end = text.find("</joint>", j);
  const std::size_t e = element == "joint" ? j : text.find("<" + element + " ", j);
  return e < end ? e : std::string::npos;
}

/// Replaces attribute `attr` of the first `<element>` inside joint `joint`.
std::string setAttr(std::string text, const std::string& joint, const std::string& element, const std::string& attr,
                    const std::string& value) {
  const std::size_t e = findInJoint(text, joint, element);
  if (e == std::string::npos) {
    ADD_FAILURE() << "no <" << element << "> in joint " << joint;
    return text;
  }
  const std::size_t a = text.find(" " + attr + "=\"", e);
  if (a == std::string::npos || a > text.find('>', e)) {
    ADD_FAILURE() << "no " << attr << " on <" << element << "> in joint " << joint;
    return text;
  }
  const std::size_t vb = a + attr.size() + 3;
  text.replace(vb, text.find('"', vb) - vb, value);
  return text;
}

std::string getAttr(const std::string& text, const std::string& joint, const std::string& element,
                    const std::string& attr) {
  const std::size_t e = findInJoint(text, joint, element);
  if (e == std::string::npos) return {};
  const std::size_t a = text.find(" " + attr + "=\"", e);
  const std::size_t vb = a + attr.size() + 3;
  return text.substr(vb, text.find('"', vb) - vb);
}

std::string removeElement(std::string text, const std::string& joint, const std::string& element) {
  const std::size_t e = findInJoint(text, joint, element);
  if (e == std::string::npos) {
    ADD_FAILURE() << "no <" << element << "> in joint " << joint;
    return text;
  }
  text.erase(e, text.find("/>", e) + 2 - e);
  return text;
}

std::string insertBeforeRobotEnd(std::string text, const std::string& xml) {
  text.insert(text.rfind("</robot>"), xml);
  return text;
}

struct BadCase {
  std::string name;
  std::function<std::string(const std::string&)> edit_text;
  std::function<void(std::array<LoopClosure, kNumLegs>&)> edit_closures;
  std::vector<std::string> expected_in_message;
};

TEST(StewartUrdf, RejectsInvalidPlatformsNamingTheCulprit) {
  const std::string good = readFile(kReferenceUrdf);
  ASSERT_FALSE(good.empty());
  const auto keep = [](const std::string& t) { return t; };
  const auto same_closures = [](std::array<LoopClosure, kNumLegs>&) {};
  std::vector<BadCase> cases = {
      {"two_parents",
       [](const std::string& t) {
         return insertBeforeRobotEnd(t, "  <joint name=\"bogus_closure\" type=\"fixed\">\n"
                                        "    <parent link=\"top_anchor1\"/>\n    <child link=\"leg1_tip\"/>\n"
                                        "  </joint>\n");
       },
       same_closures,
       {"leg1_tip", "two parents", "bogus_closure", "leg1_tip_fixed", "(line "}},
      {"two_parents_odd_quoting",
       [](const std::string& t) {
         return insertBeforeRobotEnd(t, "  <joint type='fixed' name='bogus2'>\n  <parent link='top_link' />\n"
                                        "  <child   link = 'leg4_rod' /></joint>\n");
       },
       same_closures,
       {"leg4_rod", "two parents", "bogus2"}},
      {"self_parented_link",  // found by test/fuzz/fuzz_urdf: urdfdom leaks such a file's links
       [](const std::string& t) {
         return insertBeforeRobotEnd(t, "  <link name=\"loose\"/>\n  <joint name=\"self\" type=\"fixed\">\n"
                                        "    <parent link=\"loose\"/>\n    <child link=\"loose\"/>\n  </joint>\n");
       },
       same_closures,
       {"self", "loose", "own ancestor", "(line "}},
      {"loop_of_joints",
       [](const std::string& t) {
         return insertBeforeRobotEnd(t, "  <link name=\"x\"/><link name=\"y\"/>\n"
                                        "  <joint name=\"x_to_y\" type=\"fixed\"><parent link=\"x\"/><child link=\"y\"/></joint>\n"
                                        "  <joint name=\"y_to_x\" type=\"fixed\"><parent link=\"y\"/><child link=\"x\"/></joint>\n");
       },
       same_closures,
       {"x_to_y", "own ancestor"}},
      {"missing_limit", [](const std::string& t) { return removeElement(t, "leg3_slide", "limit"); }, same_closures,
       {"leg3_slide", "<limit"}},
      {"zero_velocity", [](const std::string& t) { return setAttr(t, "leg1_slide", "limit", "velocity", "0"); },
       same_closures, {"leg1_slide", "velocity"}},
      {"lower_above_upper", [](const std::string& t) { return setAttr(t, "leg2_slide", "limit", "lower", "0.3"); },
       same_closures, {"leg2_slide", "lower"}},
      {"prismatic_replaced_by_revolute",
       [](const std::string& t) { return setAttr(t, "leg2_slide", "joint", "type", "revolute"); }, same_closures,
       {"leg2_slide", "revolute", "expected prismatic"}},
      {"revolute_replaced_by_fixed",
       [](const std::string& t) {
         return removeElement(setAttr(t, "leg6_u2", "joint", "type", "fixed"), "leg6_u2", "limit");
       },
       same_closures, {"leg6_u2", "fixed", "expected revolute"}},
      {"parallel_ujoint_axes", [](const std::string& t) { return setAttr(t, "leg5_u2", "axis", "xyz", "1 0 0"); },
       same_closures, {"leg5_u1", "leg5_u2", "parallel"}},
      {"ujoint_axes_do_not_meet",
       [](const std::string& t) { return setAttr(t, "leg1_u2", "origin", "xyz", "0.01 0 0"); }, same_closures,
       {"leg1_u2"}},
      {"tip_off_prismatic_axis",
       [](const std::string& t) {
         return setAttr(t, "leg3_tip_fixed", "origin", "xyz",
                        "0.02 0 " + getAttr(t, "leg3_tip_fixed", "origin", "xyz").substr(4));
       },
       same_closures, {"leg3_tip_fixed", "prismatic axis"}},
      {"duplicate_base_anchors",
       [](const std::string& t) {
         return setAttr(t, "leg4_u1", "origin", "xyz", getAttr(t, "leg3_u1", "origin", "xyz"));
       },
       same_closures, {"leg3_u1", "leg4_u1", "coincide"}},
      {"duplicate_top_anchors",
       [](const std::string& t) {
         return setAttr(t, "top_anchor6_fixed", "origin", "xyz", getAttr(t, "top_anchor5_fixed", "origin", "xyz"));
       },
       same_closures, {"top_anchor5", "top_anchor6", "coincide"}},
      {"collinear_base_anchors",
       [](const std::string& t) {
         std::string out = t;
         for (int i = 1; i <= kNumLegs; ++i) {
           out = setAttr(out, "leg" + std::to_string(i) + "_u1", "origin", "xyz", "0." + std::to_string(i) + " 0 0");
         }
         return out;
       },
       same_closures, {"collinear", "base"}},
      {"orientation_inconsistent_with_anchors",
       [](const std::string& t) {
         const std::string rpy = getAttr(t, "leg6_u1", "origin", "rpy");
         const double yaw = std::stod(rpy.substr(rpy.rfind(' ') + 1));
         return setAttr(t, "leg6_u1", "origin", "rpy", rpy.substr(0, rpy.rfind(' ') + 1) + std::to_string(yaw + 0.1));
       },
       same_closures, {"leg6_u1", "deg"}},
      {"top_not_floating",
       [](const std::string& t) { return setAttr(t, "top_floating", "joint", "type", "fixed"); }, same_closures,
       {"top_link", "top_floating", "floating"}},
      {"floating_origin_guesses_mirrored_assembly",  // the guess is used: FK lands below the base
       [](const std::string& t) { return setAttr(t, "top_floating", "origin", "xyz", "0 0 -1.1"); }, same_closures,
       {"top_link", "below the base"}},
      {"no_base_link",
       [](const std::string& t) {
         std::string out = t;
         for (std::size_t p = out.find("base_link"); p != std::string::npos; p = out.find("base_link", p)) {
           out.replace(p, 9, "ground");
         }
         return out;
       },
       same_closures, {"base_link", "not found"}},
      {"closure_unknown_link", keep,
       [](std::array<LoopClosure, kNumLegs>& c) { c[2].top_anchor_link = "top_anchor9"; },
       {"top_anchor9", "closure 3"}},
      {"closure_link_used_twice", keep, [](std::array<LoopClosure, kNumLegs>& c) { c[5].leg_tip_link = "leg1_tip"; },
       {"leg1_tip", "more than one"}},
      {"closure_tip_is_not_a_leg_end", keep,
       [](std::array<LoopClosure, kNumLegs>& c) { c[1].leg_tip_link = "leg2_rod"; }, {"leg2_rod", "joints"}},
      {"unparseable", [](const std::string& t) { return t.substr(0, t.size() / 2); }, same_closures, {"urdfdom"}},
  };
  for (const BadCase& bad : cases) {
    SCOPED_TRACE(bad.name);
    const std::string path = writeTemp(bad.name, bad.edit_text(good));
    auto closures = referenceClosures();
    bad.edit_closures(closures);
    try {
      (void)loadStewartUrdf(path, closures);
      ADD_FAILURE() << "accepted an invalid platform";
    } catch (const GeometryError& e) {
      const std::string msg = e.what();
      ASSERT_EQ(msg.rfind(path + ": ", 0), 0u) << "message must start with the file name: " << msg;
      const std::string body = msg.substr(path.size());  // the path alone must not satisfy the checks
      for (const std::string& s : bad.expected_in_message) {
        EXPECT_NE(body.find(s), std::string::npos) << "'" << s << "' in: " << msg;
      }
    }
    std::filesystem::remove(path);
  }
}

// The fuzz finding (test/fuzz/fuzz_urdf; docs/fuzzing.md F3), well-formed: a fixed joint whose
// parent is its child. urdfdom refuses the file but leaks its links (LeakSanitizer); the loader
// refuses it before urdfdom parses, naming the joint.
TEST(StewartUrdf, SelfParentedLinkIsRefusedBeforeUrdfdomParses) {
  const std::string path = writeTemp("fuzz_self_parent",
                                     "<robot name=\"r\"><link name=\"leg2_tip\"/><joint name=\"j\" type=\"fixed\">"
                                     "<parent link=\"leg2_tip\"/><child link=\"leg2_tip\"/></joint></robot>\n");
  try {
    (void)loadStewartUrdf(path, referenceClosures());
    ADD_FAILURE() << "accepted a self-parented link";
  } catch (const GeometryError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("joint 'j' (line 1) closes a loop: link 'leg2_tip' is its own ancestor"), std::string::npos)
        << msg;
    EXPECT_EQ(msg.find("urdfdom"), std::string::npos) << "refused by urdfdom, not before it: " << msg;
  }
  std::filesystem::remove(path);
}

TEST(StewartUrdf, MissingFileIsNamed) {
  const std::string path = "/nonexistent/dockhil/stewart.urdf";
  try {
    (void)loadStewartUrdf(path, referenceClosures());
    ADD_FAILURE() << "accepted a missing file";
  } catch (const GeometryError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(StewartUrdf, CommentsAndZeroFloatingOriginAreHandled) {
  // A child tag inside a comment is not a second parent; with the floating origin at zero the
  // loader must still find the same home pose from its own guess.
  std::string text = readFile(kReferenceUrdf);
  text = insertBeforeRobotEnd(
      text, "  <!-- a > b; old: <joint name=\"x\" type=\"fixed\"><child link=\"leg1_tip\"/></joint> -->\n");
  text = setAttr(text, "top_floating", "origin", "xyz", "0 0 0");
  const std::string path = writeTemp("comment_zero_origin", text);
  const StewartGeometry g = loadStewartUrdf(path, referenceClosures());
  std::filesystem::remove(path);
  EXPECT_LT((g.home_top_in_base.position_m - Vec3(0, 0, kHomeHeight)).norm(), 1e-9);
  EXPECT_LT(g.home_top_in_base.orientation.angularDistance(Quat::Identity()), 1e-9);
}

TEST(StewartUrdf, ClosureOrderDefinesLegOrder) {
  // Legs follow the closures, so reversing them reverses the anchors.
  auto closures = referenceClosures();
  std::reverse(closures.begin(), closures.end());
  const StewartGeometry g = loadStewartUrdf(kReferenceUrdf, closures);
  for (int i = 0; i < kNumLegs; ++i) {
    EXPECT_LT((g.legs[static_cast<std::size_t>(i)].base_anchor_m - refBaseAnchor(kNumLegs - 1 - i)).norm(), 1e-9);
    EXPECT_EQ(g.legs[static_cast<std::size_t>(i)].name, "leg" + std::to_string(kNumLegs - i));
  }
}

// ===================================== Kinematics ============================================

TEST(StewartKinematics, InverseMatchesLawOfCosines) {
  const StewartKinematics k(referenceGeometry());
  for (const double h : {0.9, 1.1, 1.3}) {
    const LegVector l = k.inverse(makePose(Vec3(0, 0, h), Vec3::Zero(), Pose::identity()));
    for (int i = 0; i < kNumLegs; ++i) EXPECT_NEAR(l(i), refLegLength(h, 38.0), 1e-12) << "h=" << h << " leg " << i;
  }
  // Yaw by +theta: odd-numbered legs (index 0, 2, 4) span 38 - theta, even-numbered 38 + theta.
  for (const double theta : {-15.0, 5.0, 20.0}) {
    const LegVector l = k.inverse(makePose(Vec3(0, 0, kHomeHeight), Vec3(0, 0, theta * kDeg), Pose::identity()));
    for (int i = 0; i < kNumLegs; ++i) {
      const double span = i % 2 == 0 ? 38.0 - theta : 38.0 + theta;
      EXPECT_NEAR(l(i), refLegLength(kHomeHeight, span), 1e-12) << "theta=" << theta << " leg " << i;
    }
  }
  // Hand number for the home length: sqrt(1 + 0.36 - 1.2 cos 38deg + 1.21).
  EXPECT_NEAR(k.inverse(referenceGeometry().home_top_in_base)(0), 1.2745144548714, 1e-10);
}

TEST(StewartKinematics, JacobianMatchesFiniteDifferences) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  std::mt19937 rng(7);
  constexpr double h = 1e-6;
  double worst = 0.0;
  for (int n = 0; n < 300; ++n) {
    const Pose pose = sampleWorkspace(rng, g.home_top_in_base);
    const Mat3 R = pose.orientation.toRotationMatrix();
    Mat6 fd;
    for (int c = 0; c < 3; ++c) {
      const Vec3 e = Vec3::Unit(c) * h;
      fd.col(c) = (refLengths(pose.position_m + e, R) - refLengths(pose.position_m - e, R)) / (2 * h);
      // w is a base-frame angular displacement: R -> exp(w) R.
      fd.col(3 + c) = (refLengths(pose.position_m, rotationFromVector(e) * R) -
                       refLengths(pose.position_m, rotationFromVector(-e) * R)) / (2 * h);
    }
    worst = std::max(worst, (k.jacobian(pose) - fd).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-7);
}

TEST(StewartKinematics, ConditionNumberMatchesEigenvaluesOfFiniteDifferenceJacobian) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  std::mt19937 rng(11);
  for (int n = 0; n < 20; ++n) {
    const Pose pose = sampleWorkspace(rng, g.home_top_in_base);
    const Mat3 R = pose.orientation.toRotationMatrix();
    Mat6 fd;
    constexpr double h = 1e-6;
    for (int c = 0; c < 3; ++c) {
      const Vec3 e = Vec3::Unit(c) * h;
      fd.col(c) = (refLengths(pose.position_m + e, R) - refLengths(pose.position_m - e, R)) / (2 * h);
      fd.col(3 + c) = (refLengths(pose.position_m, rotationFromVector(e) * R) -
                       refLengths(pose.position_m, rotationFromVector(-e) * R)) / (2 * h);
    }
    const Eigen::SelfAdjointEigenSolver<Mat6> eig(fd.transpose() * fd);
    const double ref = std::sqrt(eig.eigenvalues().maxCoeff() / eig.eigenvalues().minCoeff());
    EXPECT_NEAR(k.conditionNumber(pose), ref, 1e-5 * ref);
  }
}

TEST(StewartKinematics, InverseRatesMatchFiniteDifferencesAlongAMovingPose) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  // p(t) and R(t) = Rz(alpha(t)) Rx(beta(t)); base-frame angular velocity
  // w = alpha' z + Rz(alpha) (beta' x).
  const auto position = [&](double t) {
    return Vec3(0.05 * std::sin(1.3 * t), 0.04 * std::cos(0.7 * t), kHomeHeight + 0.03 * std::sin(2.0 * t));
  };
  const auto velocity = [](double t) {
    return Vec3(0.065 * std::cos(1.3 * t), -0.028 * std::sin(0.7 * t), 0.06 * std::cos(2.0 * t));
  };
  const auto alpha = [](double t) { return 0.1 * std::sin(0.9 * t); };
  const auto beta = [](double t) { return 0.12 * std::sin(1.7 * t); };
  const auto rotation = [&](double t) {
    return Mat3(Eigen::AngleAxisd(alpha(t), Vec3::UnitZ()) * Eigen::AngleAxisd(beta(t), Vec3::UnitX()));
  };
  constexpr double h = 1e-5;
  for (double t = 0.0; t < 6.0; t += 0.37) {
    const double alpha_dot = 0.09 * std::cos(0.9 * t);
    const double beta_dot = 0.204 * std::cos(1.7 * t);
    Twist twist;
    twist.linear_mps = velocity(t);
    twist.angular_radps =
        alpha_dot * Vec3::UnitZ() + Eigen::AngleAxisd(alpha(t), Vec3::UnitZ()) * (beta_dot * Vec3::UnitX());
    const Pose pose{position(t), Quat(rotation(t))};
    const LegVector fd =
        (refLengths(position(t + h), rotation(t + h)) - refLengths(position(t - h), rotation(t - h))) / (2 * h);
    const LegVector rates = k.inverseRates(pose, twist);
    EXPECT_LT((rates - fd).cwiseAbs().maxCoeff(), 1e-8) << "t=" << t;
    Vec6 xi;
    xi << twist.linear_mps, twist.angular_radps;
    EXPECT_LT((k.jacobian(pose) * xi - rates).cwiseAbs().maxCoeff(), 1e-14) << "t=" << t;
  }
}

TEST(StewartKinematics, ForwardInvertsInverseOverTheWorkspace) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  std::mt19937 rng(12345);
  double worst_pos = 0.0;
  double worst_rot = 0.0;
  int worst_iterations = 0;
  int failures = 0;
  for (int n = 0; n < 10000; ++n) {
    const Pose truth = sampleWorkspace(rng, g.home_top_in_base);
    ASSERT_TRUE(k.checkPose(truth).ok()) << "workspace sample outside the platform limits: n=" << n;
    const LegVector lengths = refLengths(truth.position_m, truth.orientation.toRotationMatrix());
    const FkResult fk = k.forward(lengths, g.home_top_in_base);
    if (!fk.converged) ++failures;
    worst_pos = std::max(worst_pos, (fk.top_in_base.position_m - truth.position_m).norm());
    worst_rot = std::max(worst_rot, fk.top_in_base.orientation.angularDistance(truth.orientation));
    worst_iterations = std::max(worst_iterations, fk.iterations);
    EXPECT_LT(fk.residual_m, FkOptions{}.tolerance_m);
  }
  EXPECT_EQ(failures, 0);
  EXPECT_LE(worst_pos, 1e-9);
  EXPECT_LE(worst_rot, 1e-9);
  EXPECT_LE(worst_iterations, 10);
  RecordProperty("worst_fk_iterations", worst_iterations);
}

TEST(StewartKinematics, ForwardWarmStartAndFailureModes) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  // Warm start from the previous solution (a 1 kHz tick at the leg speed limit): few iterations.
  const Pose a = makePose(Vec3(0.02, -0.01, 0.03), Vec3(0.01, 0.02, -0.03), g.home_top_in_base);
  const Pose b = makePose(Vec3(0.0005, 0.0, -0.0003), Vec3(0.0, 0.0004, 0.0), a);
  const FkResult warm = k.forward(k.inverse(b), a);
  EXPECT_TRUE(warm.converged);
  EXPECT_LE(warm.iterations, 3);
  EXPECT_LT((warm.top_in_base.position_m - b.position_m).norm(), 1e-10);
  // Already at the solution: zero iterations.
  const FkResult exact = k.forward(k.inverse(g.home_top_in_base), g.home_top_in_base);
  EXPECT_TRUE(exact.converged);
  EXPECT_EQ(exact.iterations, 0);
  // Non-finite input: not converged, no NaN pose invented.
  LegVector bad = k.inverse(g.home_top_in_base);
  bad(3) = std::nan("");
  const FkResult nan_fk = k.forward(bad, g.home_top_in_base);
  EXPECT_FALSE(nan_fk.converged);
  EXPECT_TRUE(allFinite(nan_fk.top_in_base));
  // Unreachable lengths (top anchors cannot all sit 1 cm from the base anchors): gives up.
  FkOptions opts;
  opts.max_iterations = 20;
  const FkResult unreachable = k.forward(LegVector::Constant(0.01), g.home_top_in_base, opts);
  EXPECT_FALSE(unreachable.converged);
  EXPECT_LE(unreachable.iterations, 20);
  EXPECT_GT(unreachable.residual_m, 1e-6);
}

// FkTracker: warm starts along a trajectory give the cold start's pose (both against the pose
// the trajectory was made from), far jumps still converge, and the bookkeeping is right.
TEST(FkTracker, WarmStartMatchesColdStartAlongATrajectory) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  FkTracker warm(k);
  FkTracker cold(k);
  // 4 s at 1 kHz: slow docking motion first, then fast (0.1 m/s, 0.5 rad/s: the leg speed limit).
  double worst_diff_pos = 0.0, worst_diff_rot = 0.0, worst_truth = 0.0;
  int warm_steps = 0, cold_iterations = 0;
  long slow_factorisations = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const double t = 1e-3 * i;
    const double a = i < n / 2 ? 0.01 : 0.1;
    const Pose truth = makePose(Vec3(a * std::sin(1.1 * t), -a * std::sin(0.8 * t), 0.5 * a * std::sin(2.0 * t)),
                                Vec3(5 * a * std::sin(0.9 * t), 3 * a * std::sin(1.4 * t), -4 * a * std::sin(0.6 * t)),
                                g.home_top_in_base);
    const LegVector L = refLengths(truth.position_m, truth.orientation.toRotationMatrix());
    const FkResult w = warm.solve(L);
    const FkResult c = cold.solveCold(L);
    ASSERT_TRUE(w.converged) << "t=" << t;
    ASSERT_TRUE(c.converged) << "t=" << t;
    EXPECT_LT(w.residual_m, FkOptions{}.tolerance_m);
    worst_diff_pos = std::max(worst_diff_pos, (w.top_in_base.position_m - c.top_in_base.position_m).norm());
    worst_diff_rot = std::max(worst_diff_rot, w.top_in_base.orientation.angularDistance(c.top_in_base.orientation));
    worst_truth = std::max({worst_truth, (w.top_in_base.position_m - truth.position_m).norm(),
                            w.top_in_base.orientation.angularDistance(truth.orientation)});
    warm_steps += w.iterations;
    cold_iterations += c.iterations;
    if (i == n / 2 - 1) slow_factorisations = warm.factorisations();
  }
  EXPECT_LE(worst_diff_pos, 1e-11);
  EXPECT_LE(worst_diff_rot, 1e-11);
  EXPECT_LE(worst_truth, 1e-10);
  // At docking speeds the warm start does its work without refactorising the Jacobian on most
  // ticks (a count, not a time).
  EXPECT_LT(slow_factorisations, n / 2 / 10);
  EXPECT_TRUE(warm.warm());
  std::printf("[ info     ] FK over %d ticks: warm %.2f steps per solve, %.3f factorisations per solve (slow half "
              "%.3f), cold %.2f iterations; warm-cold %.1e m %.1e rad\n",
              n, double(warm_steps) / n, double(warm.factorisations()) / n, double(slow_factorisations) / (n / 2),
              double(cold_iterations) / n, worst_diff_pos, worst_diff_rot);
}

TEST(FkTracker, FarJumpsStillConverge) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  FkTracker fk(k);
  std::mt19937 rng(2024);
  int chord_only = 0;
  for (int n = 0; n < 2000; ++n) {
    // Alternate between the far corners of the workspace sample and its neighbourhood.
    const Pose truth = sampleWorkspace(rng, g.home_top_in_base);
    const LegVector L = refLengths(truth.position_m, truth.orientation.toRotationMatrix());
    const long f0 = fk.factorisations();
    const FkResult r = fk.solve(L);
    ASSERT_TRUE(r.converged) << "n=" << n;
    EXPECT_LT((r.top_in_base.position_m - truth.position_m).norm(), 1e-9) << "n=" << n;
    EXPECT_LT(r.top_in_base.orientation.angularDistance(truth.orientation), 1e-9) << "n=" << n;
    if (fk.factorisations() == f0) ++chord_only;
  }
  EXPECT_LT(chord_only, 2000);  // the jumps did take the Newton path
  // A jump from one edge of the workspace to the other in one call.
  fk.reset(makePose(Vec3(0.1, 0.0, 0.0), Vec3(0, 0, 10 * kDeg), g.home_top_in_base));
  const Pose other = makePose(Vec3(-0.08, 0.05, -0.05), Vec3(5 * kDeg, -5 * kDeg, -10 * kDeg), g.home_top_in_base);
  const FkResult far = fk.solve(refLengths(other.position_m, other.orientation.toRotationMatrix()));
  ASSERT_TRUE(far.converged);
  EXPECT_LT((far.top_in_base.position_m - other.position_m).norm(), 1e-9);
}

TEST(FkTracker, ColdStartsAndFailuresKeepTheLastSolution) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  FkTracker fk(k);
  EXPECT_FALSE(fk.warm());
  const Pose a = makePose(Vec3(0.02, -0.01, 0.03), Vec3(0.01, 0.02, -0.03), g.home_top_in_base);
  const LegVector La = k.inverse(a);
  // The first solve is a cold start: the same as forward() from home.
  const FkResult first = fk.solve(La);
  const FkResult ref = k.forward(La, g.home_top_in_base);
  ASSERT_TRUE(first.converged);
  EXPECT_EQ(first.iterations, ref.iterations);
  EXPECT_LT((first.top_in_base.position_m - ref.top_in_base.position_m).norm(), 1e-15);
  EXPECT_TRUE(fk.warm());
  // Already at the solution: no step.
  EXPECT_EQ(fk.solve(La).iterations, 0);
  // Non-finite lengths: not converged, the last solution stays.
  LegVector bad = La;
  bad(2) = std::nan("");
  const FkResult nan_fk = fk.solve(bad);
  EXPECT_FALSE(nan_fk.converged);
  EXPECT_TRUE(allFinite(nan_fk.top_in_base));
  EXPECT_LT((fk.last().position_m - a.position_m).norm(), 1e-10);
  // Unreachable lengths: gives up (bounded work) and keeps the last solution.
  const FkResult unreachable = fk.solve(LegVector::Constant(0.01));
  EXPECT_FALSE(unreachable.converged);
  EXPECT_LE(unreachable.iterations, FkOptions{}.max_iterations + 10);
  EXPECT_LT((fk.last().position_m - a.position_m).norm(), 1e-10);
  // forget(): cold again; reset(): warm from the given pose.
  fk.forget();
  EXPECT_FALSE(fk.warm());
  EXPECT_EQ(fk.solve(La).iterations, ref.iterations);
  fk.reset(a);
  EXPECT_TRUE(fk.warm());
  EXPECT_EQ(fk.solve(La).iterations, 0);
}

// checkPose's shortcut (the bound ||J||_F ||J^-1||_F) gives the verdict of the exact condition
// number at every threshold, and the one-pass overload the same leg lengths as inverse().
TEST(StewartKinematics, CheckPoseBoundAgreesWithTheExactConditionNumber) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  std::mt19937 rng(77);
  int singular = 0;
  for (int n = 0; n < 500; ++n) {
    const Pose pose = sampleWorkspace(rng, g.home_top_in_base);
    const double cond = k.conditionNumber(pose);
    for (const double factor : {0.5, 0.99, 1.01, 2.0, 6.0, 7.0}) {
      const double limit = factor * cond;
      LegVector legs;
      const LimitViolation v = k.checkPose(pose, limit, legs);
      EXPECT_EQ(legs, k.inverse(pose));
      if (cond <= limit) {
        EXPECT_TRUE(v.ok()) << "cond " << cond << " limit " << limit;
      } else {
        ++singular;
        EXPECT_EQ(v.kind, LimitKind::kSingular);
        EXPECT_DOUBLE_EQ(v.value, cond);
        EXPECT_DOUBLE_EQ(v.limit, limit);
      }
      EXPECT_EQ(v.kind, k.checkPose(pose, limit).kind);
    }
  }
  EXPECT_EQ(singular, 2 * 500);
  Pose nan_pose = g.home_top_in_base;
  nan_pose.position_m.x() = std::nan("");
  LegVector legs;
  EXPECT_EQ(k.checkPose(nan_pose, 1e3, legs).kind, LimitKind::kNonFinite);
  EXPECT_FALSE(legs.allFinite());
}

/// The cached bound (ConditionCache, Weyl's inequality) gives the verdict of the exact condition
/// number (an SVD, the independent reference) along a docking-speed trajectory and across jumps,
/// at limits just above and below it, and does spare the inversion along the trajectory.
TEST(StewartKinematics, TheCachedConditionBoundGivesTheExactVerdict) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  const std::array<double, 6> factors{0.5, 0.99, 1.01, 2.0, 6.0, 100.0};
  std::array<ConditionCache, 6> caches;
  int singular = 0, in_stroke = 0;
  const auto checkAll = [&](const Pose& pose, const char* where, int i) {
    const double cond = k.conditionNumber(pose);
    const LimitViolation stroke = k.checkLegs(k.inverse(pose));
    in_stroke += stroke.ok() ? 1 : 0;
    for (std::size_t f = 0; f < factors.size(); ++f) {
      const double limit = factors[f] * cond;
      LegVector legs;
      const LimitViolation v = k.checkPose(pose, limit, legs, caches[f]);
      ASSERT_EQ(legs, k.inverse(pose)) << where << " " << i;
      if (!stroke.ok()) {  // the stroke is checked first
        ASSERT_EQ(v.kind, stroke.kind) << where << " " << i;
      } else if (cond <= limit) {
        ASSERT_TRUE(v.ok()) << where << " " << i << ": cond " << cond << " limit " << limit;
      } else {
        ++singular;
        ASSERT_EQ(v.kind, LimitKind::kSingular) << where << " " << i;
        ASSERT_DOUBLE_EQ(v.value, cond);
      }
    }
  };
  // 4 s at 1 kHz along the FkTracker test's trajectory (slow, then at the leg speed limit).
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const double t = 1e-3 * i;
    const double a = i < n / 2 ? 0.01 : 0.1;
    checkAll(makePose(Vec3(a * std::sin(1.1 * t), -a * std::sin(0.8 * t), 0.5 * a * std::sin(2.0 * t)),
                      Vec3(5 * a * std::sin(0.9 * t), 3 * a * std::sin(1.4 * t), -4 * a * std::sin(0.6 * t)),
                      g.home_top_in_base),
             "trajectory", i);
  }
  EXPECT_GE(in_stroke, n / 2);  // the slow half at least
  EXPECT_EQ(singular, 2 * in_stroke);
  // With the limit 100 times the exact value (the shipped max_condition is 100; cond is a few
  // here) nearly every verdict along the trajectory comes from the cache.
  const auto checked = static_cast<std::uint64_t>(in_stroke);
  EXPECT_EQ(caches[5].reuses + caches[5].refreshes, checked);
  EXPECT_GE(caches[5].reuses, checked - checked / 100);
  // Just above the exact value the cache can prove nothing: every verdict is the inversion's or
  // the SVD's, never a wrong "ok" from a stale bound.
  EXPECT_EQ(caches[2].reuses, 0u);
  // Jumps across the workspace (the cache far from the pose), and the Fichter singularity
  // (yaw 90 deg, unlimited stroke) after a well-conditioned pose with a generous limit cached.
  std::mt19937 rng(78);
  singular = in_stroke = 0;
  for (int i = 0; i < 500; ++i) checkAll(sampleWorkspace(rng, g.home_top_in_base), "jump", i);
  EXPECT_EQ(singular, 2 * in_stroke);
  const StewartKinematics kw(unlimitedStroke(g));
  ConditionCache cache;
  LegVector legs;
  for (int deg = 0; deg <= 90; ++deg) {
    const Pose pose = makePose(Vec3(0, 0, 1.1), Vec3(0, 0, deg * kDeg), Pose::identity());
    const double cond = kw.conditionNumber(pose);
    const LimitViolation v = kw.checkPose(pose, 1e3, legs, cache);
    EXPECT_EQ(v.ok(), cond <= 1e3) << "yaw " << deg << " deg: cond " << cond;
  }
  EXPECT_GT(cache.reuses, 0u);
}

/// A cache planted where Weyl's inequality is tight: J_r = J + delta u6 v6^T with delta = s5 - s6
/// (J's SVD), so sigma_min(J_r) = s5 exactly and sigma_min(J) = s5 - ||J - J_r|| = s6. The bound
/// then proves nothing below cond(J): at a limit just below it the pose must be refused. A bound
/// that counted the drift only in part (e.g. half of ||J - J_r||) would pass these poses.
TEST(StewartKinematics, ACacheWhereWeylIsTightNeverPassesAPoseAboveTheLimit) {
  // Poses approaching the Fichter singularity (yaw towards 90 deg, unlimited stroke), where the
  // smallest singular value falls away from the others: there s5 >> s6 and the case bites.
  const StewartKinematics k(unlimitedStroke(referenceGeometry()));
  std::mt19937 rng(79);
  std::uniform_real_distribution<double> yaw_deg(60.0, 89.9), height(0.9, 1.4), small(-0.02, 0.02);
  int discriminating = 0;
  for (int i = 0; i < 500; ++i) {
    const Pose pose = makePose(Vec3(small(rng), small(rng), height(rng)),
                               Vec3(small(rng), small(rng), yaw_deg(rng) * kDeg), Pose::identity());
    const Mat6 J = k.jacobian(pose);
    const Eigen::JacobiSVD<Mat6> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const auto& sv = svd.singularValues();  // descending
    const double s1 = sv(0), s5 = sv(4), s6 = sv(5);
    const double delta = s5 - s6;
    ConditionCache cache;
    cache.jacobian = J + delta * svd.matrixU().col(5) * svd.matrixV().col(5).transpose();
    cache.sigma_min_lower = s5 * (1.0 - 1e-13);  // a lower bound of sigma_min(J_r) = s5
    const double cond = s1 / s6;
    const double limit = 0.99 * cond;
    // Half the drift would prove ||J||_F / ((s5 + s6) / 2) <= limit for this pose.
    if (J.norm() / (0.5 * (s5 + s6)) < limit) ++discriminating;
    LegVector legs;
    const LimitViolation v = k.checkPose(pose, limit, legs, cache);
    ASSERT_EQ(v.kind, LimitKind::kSingular) << "pose " << i << ": cond " << cond << " limit " << limit;
    EXPECT_NEAR(v.value, cond, 1e-9 * cond);
    EXPECT_EQ(cache.reuses, 0u);
  }
  EXPECT_GE(discriminating, 50);  // the case has teeth
}

/// First violation by the independent reference, in the documented order (leg index order;
/// min length before max length).
LimitViolation refFirstViolation(const LegVector& l) {
  for (int i = 0; i < kNumLegs; ++i) {
    if (l(i) < kRefMinLength) return {LimitKind::kMinLength, i, l(i), kRefMinLength};
    if (l(i) > kRefMaxLength) return {LimitKind::kMaxLength, i, l(i), kRefMaxLength};
  }
  return {};
}

TEST(StewartKinematics, PoseBeyondStrokeNamesTheFirstViolatingLeg) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  struct Direction {
    Vec3 linear;
    Vec3 angular;
  };
  const std::vector<Direction> directions = {
      {Vec3::UnitZ(), Vec3::Zero()},        {-Vec3::UnitZ(), Vec3::Zero()},
      {Vec3::UnitX(), Vec3::Zero()},        {-Vec3::UnitY(), Vec3::Zero()},
      {Vec3::Zero(), Vec3::UnitZ()},        {Vec3::Zero(), -Vec3::UnitZ()},
      {Vec3::Zero(), Vec3::UnitX()},        {Vec3::Zero(), -Vec3::UnitY()},
      {Vec3(0.3, -0.5, 0.2), Vec3(0.2, 0.1, -0.4)}, {Vec3(-0.6, 0.1, -0.3), Vec3(-0.3, 0.5, 0.2)},
  };
  std::set<int> legs_seen;
  std::set<LimitKind> kinds_seen;
  for (std::size_t d = 0; d < directions.size(); ++d) {
    SCOPED_TRACE("direction " + std::to_string(d));
    LimitViolation expected;
    Pose pose;
    double s = 0.0;
    for (; s < 2.0 && expected.ok(); s += 1e-3) {
      pose = makePose(s * directions[d].linear, s * directions[d].angular, g.home_top_in_base);
      expected = refFirstViolation(refLengths(pose.position_m, pose.orientation.toRotationMatrix()));
    }
    ASSERT_FALSE(expected.ok());
    const LimitViolation got = k.checkPose(pose);
    EXPECT_EQ(got.kind, expected.kind) << toString(got.kind) << " vs " << toString(expected.kind);
    EXPECT_EQ(got.leg, expected.leg);
    EXPECT_NEAR(got.value, expected.value, 1e-9);
    EXPECT_NEAR(got.limit, expected.limit, 1e-9);
    legs_seen.insert(expected.leg);
    kinds_seen.insert(expected.kind);
    // One step back the pose is inside the workspace.
    const Pose inside = makePose((s - 2e-3) * directions[d].linear, (s - 2e-3) * directions[d].angular,
                                 g.home_top_in_base);
    EXPECT_TRUE(k.checkPose(inside).ok()) << toString(k.checkPose(inside).kind);
  }
  // The directions exercise both limit kinds and more than the first leg.
  EXPECT_EQ(kinds_seen.size(), 2u);
  EXPECT_GE(legs_seen.size(), 3u);
}

TEST(StewartKinematics, WorkspaceCoversTranslationAndRotationBoxes) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  // Every corner of the pure-translation box (+-0.1 m per axis) and of the pure-rotation box
  // (+-10 deg per axis) is reachable and well conditioned.
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 sgn((corner & 1) ? 1.0 : -1.0, (corner & 2) ? 1.0 : -1.0, (corner & 4) ? 1.0 : -1.0);
    const LimitViolation t = k.checkPose(makePose(0.1 * sgn, Vec3::Zero(), g.home_top_in_base), 20.0);
    EXPECT_TRUE(t.ok()) << "translation corner " << corner << ": " << toString(t.kind) << " leg " << t.leg;
    const LimitViolation r = k.checkPose(makePose(Vec3::Zero(), 10.0 * kDeg * sgn, g.home_top_in_base), 20.0);
    EXPECT_TRUE(r.ok()) << "rotation corner " << corner << ": " << toString(r.kind) << " leg " << r.leg;
  }
}

TEST(StewartKinematics, CheckLegsOrderAndKinds) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  const LegVector home = k.inverse(g.home_top_in_base);
  EXPECT_TRUE(k.checkLegs(home).ok());
  LegVector rates = LegVector::Zero();
  EXPECT_TRUE(k.checkLegs(home, &rates).ok());

  rates(3) = -0.6;
  LimitViolation v = k.checkLegs(home, &rates);
  EXPECT_EQ(v.kind, LimitKind::kVelocity);
  EXPECT_EQ(v.leg, 3);
  EXPECT_DOUBLE_EQ(v.value, -0.6);
  EXPECT_DOUBLE_EQ(v.limit, -kMaxVelocity);
  EXPECT_TRUE(k.checkLegs(home).ok()) << "rates are only checked when given";

  LegVector lengths = home;
  lengths(5) = kRefMaxLength + 0.01;  // a later leg's length does not mask leg 3's rate
  EXPECT_EQ(k.checkLegs(lengths, &rates).leg, 3);
  lengths(3) = kRefMinLength - 0.01;  // on the same leg the length is reported first
  v = k.checkLegs(lengths, &rates);
  EXPECT_EQ(v.kind, LimitKind::kMinLength);
  EXPECT_EQ(v.leg, 3);
  EXPECT_NEAR(v.limit, kRefMinLength, 1e-9);
  lengths(1) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(k.checkLegs(lengths, &rates).kind, LimitKind::kNonFinite);
  EXPECT_EQ(k.checkLegs(lengths, &rates).leg, 1);
  rates(0) = std::nan("");
  EXPECT_EQ(k.checkLegs(home, &rates).kind, LimitKind::kNonFinite);
  EXPECT_EQ(k.checkLegs(home, &rates).leg, 0);

  Pose nan_pose = g.home_top_in_base;
  nan_pose.position_m.x() = std::nan("");
  EXPECT_EQ(k.checkPose(nan_pose).kind, LimitKind::kNonFinite);
  Pose zero_q = g.home_top_in_base;
  zero_q.orientation.coeffs().setZero();
  EXPECT_EQ(k.checkPose(zero_q).kind, LimitKind::kNonFinite);

  EXPECT_STREQ(toString(LimitKind::kNone), "none");
  EXPECT_STREQ(toString(LimitKind::kMinLength), "min_length");
  EXPECT_STREQ(toString(LimitKind::kMaxLength), "max_length");
  EXPECT_STREQ(toString(LimitKind::kVelocity), "velocity");
  EXPECT_STREQ(toString(LimitKind::kSingular), "singular");
  EXPECT_STREQ(toString(LimitKind::kNonFinite), "non_finite");
}

TEST(StewartKinematics, SingularPosesAreDetected) {
  // Same anchors with unlimited stroke so only the singularity check can fire.
  const StewartKinematics k(unlimitedStroke(referenceGeometry()));
  // Fichter (1986): a 6-6 platform with semi-regular hexagons is singular when the top is turned
  // by +-90 deg about the vertical axis, at any height.
  for (const double h : {0.9, 1.1, 1.4}) {
    for (const double yaw : {90.0, -90.0}) {
      const Pose pose = makePose(Vec3(0, 0, h), Vec3(0, 0, yaw * kDeg), Pose::identity());
      EXPECT_GT(k.conditionNumber(pose), 1e8) << "h=" << h << " yaw=" << yaw;
      const LimitViolation v = k.checkPose(pose);
      EXPECT_EQ(v.kind, LimitKind::kSingular);
      EXPECT_EQ(v.leg, -1);
      EXPECT_GT(v.value, 1e8);
      EXPECT_DOUBLE_EQ(v.limit, 1e3);
    }
    // 10 deg short of it the platform is still well conditioned: the check discriminates.
    const Pose near = makePose(Vec3(0, 0, h), Vec3(0, 0, 80.0 * kDeg), Pose::identity());
    EXPECT_LT(k.conditionNumber(near), 1e2);
    EXPECT_TRUE(k.checkPose(near).ok());
    // The threshold is the caller's: the same pose fails a tighter limit, reporting its value.
    const double cond = k.conditionNumber(near);
    const LimitViolation tight = k.checkPose(near, 0.5 * cond);
    EXPECT_EQ(tight.kind, LimitKind::kSingular);
    EXPECT_DOUBLE_EQ(tight.value, cond);
    EXPECT_DOUBLE_EQ(tight.limit, 0.5 * cond);
    EXPECT_TRUE(k.checkPose(near, 1.01 * cond).ok());
  }
  // Squashed flat (top in the base plane): every leg is horizontal, so no leg can resist a
  // vertical motion and the v_z column of J vanishes.
  const Pose flat = makePose(Vec3(0, 0, 0), Vec3::Zero(), Pose::identity());
  EXPECT_LT(k.jacobian(flat).col(2).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_GT(k.conditionNumber(flat), 1e12);
  EXPECT_EQ(k.checkPose(flat).kind, LimitKind::kSingular);
}

TEST(StewartKinematics, PerTickMethodsDoNotAllocate) {
  const StewartGeometry& g = referenceGeometry();
  const StewartKinematics k(g);
  std::mt19937 rng(99);
  std::vector<Pose> poses(200);
  std::vector<LegVector> lengths(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    poses[i] = sampleWorkspace(rng, g.home_top_in_base);
    lengths[i] = k.inverse(poses[i]);
  }
  Twist twist;
  twist.linear_mps = Vec3(0.1, -0.05, 0.02);
  twist.angular_radps = Vec3(0.01, 0.02, -0.03);
  FkTracker tracker(k);
  ConditionCache condition_cache;
  LegVector lengths_scratch;

  // Positive control: the counter sees both operator new and (when interposed) raw malloc.
  {
    testsupport::AllocationCounter probe_allocations;
    { const std::vector<int> probe(16, 1); }
    void* (*volatile raw_malloc)(std::size_t) = &std::malloc;
    std::free(raw_malloc(64));
    probe_allocations.stop();
    ASSERT_GE(probe_allocations.count(), testsupport::countsMalloc() ? 2 : 1);
  }

  double sink = 0.0;
  testsupport::AllocationCounter allocations;
  for (int rep = 0; rep < 5; ++rep) {
    for (std::size_t i = 0; i < poses.size(); ++i) {
      sink += k.inverse(poses[i]).sum();
      const LegVector rates = k.inverseRates(poses[i], twist);
      sink += rates.sum();
      sink += k.jacobian(poses[i]).sum();
      sink += k.conditionNumber(poses[i]);
      const FkResult fk = k.forward(lengths[i], g.home_top_in_base);
      sink += fk.residual_m;
      sink += static_cast<double>(k.checkLegs(lengths[i], &rates).leg);
      sink += static_cast<double>(k.checkPose(poses[i]).leg);
      sink += static_cast<double>(k.checkPose(poses[i], 100.0, lengths_scratch, condition_cache).leg);
      LegVector legs;
      sink += static_cast<double>(k.checkPose(poses[i], 1e3, legs).leg) + legs.sum();
      sink += tracker.solve(lengths[i]).residual_m + tracker.solveCold(lengths[i]).residual_m;
    }
  }
  allocations.stop();
  EXPECT_EQ(allocations.count(), 0);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace dockhil::model
