/// @file stewart_urdf.cpp
/// Loads the Stewart platform geometry from a URDF tree plus the six loop closures.
///
/// URDF cannot express closed loops, so the platform is described as a tree (see
/// tools/gen_stewart_urdf.py): each leg is a chain base_link -revolute-> leg_u -revolute-> leg_cyl
/// -prismatic-> leg_rod -fixed-> leg_tip, and the top plate hangs off base_link by a floating joint
/// with fixed anchor links. The config names which tip meets which top anchor.
///
/// urdfdom keeps only the last parent of a link that is the child of two joints, which would turn a
/// wrongly written closed loop into a silently different mechanism. We therefore scan the XML text
/// ourselves (a tiny tag scanner: TinyXML2 is not installed and TinyXML 1 is not among our link
/// dependencies) for joints' <child> and <limit> elements before handing the text to urdfdom, and
/// cross-check the child names in urdfdom's joint map afterwards.
///
/// The floating joint's origin, when not identity, is used as the initial guess of the
/// forward-kinematics solve for the home (mid-stroke) pose; otherwise the guess is level, straight
/// above the base-anchor centroid at the mean mid-stroke leg length.

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <urdf_parser/urdf_parser.h>

#include "common/urdf_capture.h"

#include "dockhil/model/stewart.h"

namespace dockhil::model {

namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;
constexpr double kMinAnchorSeparationM = 1e-3;   // anchors closer than this are "the same"
constexpr double kMinAnchorSpreadM = 1e-3;       // distance of some anchor from the line of others
constexpr double kOffsetToleranceM = 1e-6;       // U-joint axes must meet; tip on the slide axis
constexpr double kMinAxisAngleRad = 1.0 * kDegree;        // revolute axes "not parallel"
constexpr double kAxisConsistencyRad = 1.0 * kDegree;     // prismatic axis vs a_i -> b_i at home
constexpr double kMaxHomeCondition = 1e4;

using Isometry = Eigen::Isometry3d;

/// What the text scan records about each top-level <joint>.
struct ScannedJoint {
  std::string name;
  std::string type;
  std::string parent;
  std::string child;
  bool has_limit = false;
  int line = 0;
};

/// Minimal, forgiving XML tag scanner: enough to find each <robot>-level <joint>'s name, type,
/// <parent link>, <child link>, and whether it has a <limit>. Comments, processing instructions
/// and declarations are skipped. Malformed input simply ends the scan; urdfdom reports the syntax
/// error later.
std::vector<ScannedJoint> scanJoints(const std::string& xml) {
  std::vector<ScannedJoint> joints;
  std::vector<std::string> stack;
  bool in_joint = false;
  std::size_t joint_depth = 0;
  ScannedJoint current;
  std::size_t pos = 0;
  std::size_t line_pos = 0;
  int line = 1;
  auto lineAt = [&](std::size_t at) {
    for (; line_pos < at; ++line_pos) {
      if (xml[line_pos] == '\n') ++line;
    }
    return line;
  };
  auto isNameChar = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == ':' || c == '-' || c == '.';
  };
  auto isSpace = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };

  while (true) {
    const std::size_t lt = xml.find('<', pos);
    if (lt == std::string::npos || lt + 1 >= xml.size()) break;
    if (xml.compare(lt, 4, "<!--") == 0) {
      const std::size_t end = xml.find("-->", lt + 4);
      if (end == std::string::npos) break;
      pos = end + 3;
      continue;
    }
    if (xml[lt + 1] == '?' || xml[lt + 1] == '!') {
      const std::size_t end = xml.find('>', lt);
      if (end == std::string::npos) break;
      pos = end + 1;
      continue;
    }
    std::size_t i = lt + 1;
    const bool closing = xml[i] == '/';
    if (closing) ++i;
    const std::size_t name_begin = i;
    while (i < xml.size() && isNameChar(xml[i])) ++i;
    const std::string tag = xml.substr(name_begin, i - name_begin);
    std::map<std::string, std::string> attrs;
    bool self_closing = false;
    bool complete = false;
    while (i < xml.size()) {
      while (i < xml.size() && isSpace(xml[i])) ++i;
      if (i >= xml.size()) break;
      if (xml[i] == '>') {
        complete = true;
        ++i;
        break;
      }
      if (xml[i] == '/') {
        self_closing = true;
        ++i;
        continue;
      }
      const std::size_t attr_begin = i;
      while (i < xml.size() && isNameChar(xml[i])) ++i;
      const std::string attr = xml.substr(attr_begin, i - attr_begin);
      while (i < xml.size() && isSpace(xml[i])) ++i;
      if (i >= xml.size() || xml[i] != '=' || attr.empty()) break;  // malformed
      ++i;
      while (i < xml.size() && isSpace(xml[i])) ++i;
      if (i >= xml.size() || (xml[i] != '"' && xml[i] != '\'')) break;
      const char quote = xml[i++];
      const std::size_t value_end = xml.find(quote, i);
      if (value_end == std::string::npos) break;
      attrs[attr] = xml.substr(i, value_end - i);
      i = value_end + 1;
    }
    if (!complete || tag.empty()) break;
    pos = i;

    if (closing) {
      if (!stack.empty()) stack.pop_back();
      if (in_joint && tag == "joint" && stack.size() == joint_depth) {
        joints.push_back(current);
        in_joint = false;
      }
      continue;
    }
    const std::string parent = stack.empty() ? std::string() : stack.back();
    if (!in_joint && tag == "joint" && parent == "robot") {
      current = ScannedJoint{};
      current.name = attrs["name"];
      current.type = attrs["type"];
      current.line = lineAt(lt);
      if (self_closing) {
        joints.push_back(current);
        continue;
      }
      in_joint = true;
      joint_depth = stack.size();
    } else if (in_joint && stack.size() == joint_depth + 1) {
      if (tag == "parent") current.parent = attrs["link"];
      if (tag == "child") current.child = attrs["link"];
      if (tag == "limit") current.has_limit = true;
    }
    if (!self_closing) stack.push_back(tag);
  }
  return joints;
}

Isometry toIsometry(const urdf::Pose& pose) {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
  double w = 1.0;
  pose.rotation.getQuaternion(x, y, z, w);
  Isometry t = Isometry::Identity();
  t.linear() = Quat(w, x, y, z).normalized().toRotationMatrix();
  t.translation() = Vec3(pose.position.x, pose.position.y, pose.position.z);
  return t;
}

Vec3 toVec(const urdf::Vector3& v) { return {v.x, v.y, v.z}; }

const char* typeName(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "unknown";
  }
}

std::string fmtVec(const Vec3& v) {
  std::ostringstream s;
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

/// Builds GeometryErrors prefixed with the file name.
class Reporter {
 public:
  explicit Reporter(std::string path) : path_(std::move(path)) {}
  [[noreturn]] void fail(const std::string& what) const { throw GeometryError(path_ + ": " + what); }

 private:
  std::string path_;
};

/// One leg's chain as read from the URDF, in base -> tip order.
struct LegChain {
  std::array<urdf::JointConstSharedPtr, 4> joints;  // u1, u2, slide, tip_fixed
};

/// Walks from the tip up to base_link; insists on exactly four joints R, R, P, F.
LegChain walkLegChain(const urdf::ModelInterface& model, const std::string& tip, const std::string& base,
                      const Reporter& rep) {
  std::vector<urdf::JointConstSharedPtr> up;  // tip -> base order
  std::string link_name = tip;
  while (link_name != base) {
    const urdf::LinkConstSharedPtr link = model.getLink(link_name);
    if (!link || !link->parent_joint) {
      rep.fail("leg tip link '" + tip + "' is not connected to '" + base + "' (chain ends at link '" + link_name +
               "'); expected base_link -revolute-> -revolute-> -prismatic-> -fixed-> tip");
    }
    up.push_back(link->parent_joint);
    if (up.size() > 4) {
      rep.fail("leg chain from '" + base + "' to tip link '" + tip +
               "' has more than 4 joints; expected exactly revolute, revolute, prismatic, fixed (U-P-S)");
    }
    link_name = link->parent_joint->parent_link_name;
  }
  if (up.size() != 4) {
    rep.fail("leg chain from '" + base + "' to tip link '" + tip + "' has " + std::to_string(up.size()) +
             " joints; expected exactly revolute, revolute, prismatic, fixed (U-P-S)");
  }
  LegChain chain;
  for (std::size_t k = 0; k < 4; ++k) chain.joints[k] = up[3 - k];
  static constexpr std::array<const char*, 4> kExpected = {"revolute", "revolute", "prismatic", "fixed"};
  for (std::size_t k = 0; k < 4; ++k) {
    const int type = chain.joints[k]->type;
    const bool ok = k < 2 ? (type == urdf::Joint::REVOLUTE || type == urdf::Joint::CONTINUOUS)
                          : (k == 2 ? type == urdf::Joint::PRISMATIC : type == urdf::Joint::FIXED);
    if (!ok) {
      std::string seq;
      for (const auto& j : chain.joints) {
        seq += std::string(seq.empty() ? "" : ", ") + typeName(j->type) + " " + j->name;
      }
      rep.fail("joint '" + chain.joints[k]->name + "' (joint " + std::to_string(k + 1) + " of the leg chain to '" +
               tip + "') is " + typeName(type) + ", expected " + kExpected[k] +
               "; chain is [" + seq + "], expected revolute, revolute, prismatic, fixed (U-P-S)");
    }
  }
  return chain;
}

/// Pose of an anchor link in the top frame, composing fixed joints up to the top link.
Vec3 topAnchorPoint(const urdf::ModelInterface& model, const std::string& anchor, const std::string& top,
                    const Reporter& rep) {
  Isometry t = Isometry::Identity();
  std::string link_name = anchor;
  int depth = 0;
  while (link_name != top) {
    const urdf::LinkConstSharedPtr link = model.getLink(link_name);
    if (!link || !link->parent_joint) {
      rep.fail("top anchor link '" + anchor + "' is not attached to '" + top +
               "'; expected fixed joint(s) from '" + top + "'");
    }
    const urdf::JointConstSharedPtr& j = link->parent_joint;
    if (j->type != urdf::Joint::FIXED) {
      rep.fail("top anchor link '" + anchor + "' hangs off joint '" + j->name + "' of type " + typeName(j->type) +
               "; expected only fixed joints up to '" + top + "'");
    }
    if (++depth > 64) rep.fail("top anchor link '" + anchor + "': fixed-joint chain too deep");
    t = toIsometry(j->parent_to_joint_origin_transform) * t;
    link_name = j->parent_link_name;
  }
  return t.translation();
}

/// Checks that the points are pairwise > 1 mm apart and not all on one line.
void checkAnchorSet(const std::array<Vec3, kNumLegs>& pts, const std::array<std::string, kNumLegs>& names,
                    const char* what, const Reporter& rep) {
  for (int i = 0; i < kNumLegs; ++i) {
    for (int j = i + 1; j < kNumLegs; ++j) {
      const double d = (pts[static_cast<std::size_t>(i)] - pts[static_cast<std::size_t>(j)]).norm();
      if (!(d > kMinAnchorSeparationM)) {
        std::ostringstream s;
        s << what << " anchors of '" << names[static_cast<std::size_t>(i)] << "' and '"
          << names[static_cast<std::size_t>(j)] << "' coincide (" << d << " m apart at "
          << fmtVec(pts[static_cast<std::size_t>(j)]) << "); expected distinct anchors more than "
          << kMinAnchorSeparationM << " m apart";
        rep.fail(s.str());
      }
    }
  }
  double best = 0.0;
  for (const Vec3& p : pts) {
    for (const Vec3& q : pts) {
      const double base_len = (q - p).norm();
      if (base_len <= 0.0) continue;
      for (const Vec3& r : pts) best = std::max(best, (q - p).cross(r - p).norm() / base_len);
    }
  }
  if (!(best > kMinAnchorSpreadM)) {
    rep.fail(std::string(what) + " anchors (" + names[0] + " ... " + names[kNumLegs - 1] +
             ") are collinear; expected at least three non-collinear anchors");
  }
}


const char* geometryName(int type) {
  switch (type) {
    case urdf::Geometry::SPHERE: return "sphere";
    case urdf::Geometry::BOX: return "box";
    case urdf::Geometry::CYLINDER: return "cylinder";
    case urdf::Geometry::MESH: return "mesh";
    default: return "unknown geometry";
  }
}

/// A `<collision>` of `link` that is a cylinder of positive, finite radius and length; refused
/// otherwise, naming the link and `what` it must be.
const urdf::Cylinder& cylinderOf(const urdf::Link& link, const urdf::Collision& c, const std::string& what,
                                 const Reporter& rep) {
  if (!c.geometry) rep.fail("link '" + link.name + "': <collision> without geometry; expected " + what);
  if (c.geometry->type != urdf::Geometry::CYLINDER) {
    rep.fail("link '" + link.name + "': <collision> is a " + geometryName(c.geometry->type) + "; expected " + what);
  }
  const auto& cyl = static_cast<const urdf::Cylinder&>(*c.geometry);
  if (!(cyl.radius > 0.0) || !(cyl.length > 0.0) || !std::isfinite(cyl.radius) || !std::isfinite(cyl.length)) {
    std::ostringstream s;
    s << "link '" << link.name << "': <collision> cylinder radius " << cyl.radius << " length " << cyl.length
      << "; expected " << what << " with radius and length > 0";
    rep.fail(s.str());
  }
  return cyl;
}

/// A `<collision>` cylinder of `link` whose axis is the link's z (origin on it, rotation keeping
/// z up to sign); refused otherwise, naming the link and `what` it must be.
const urdf::Cylinder& axialCylinder(const urdf::Link& link, const urdf::Collision& c, const std::string& what,
                                    const Reporter& rep) {
  const urdf::Cylinder& cyl = cylinderOf(link, c, what, rep);
  const Isometry t = toIsometry(c.origin);
  const Vec3 z = t.linear() * Vec3::UnitZ();
  if (std::abs(t.translation().x()) > kOffsetToleranceM || std::abs(t.translation().y()) > kOffsetToleranceM ||
      std::abs(std::abs(z.z()) - 1.0) > 1e-9) {
    rep.fail("link '" + link.name + "': <collision> cylinder at " + fmtVec(t.translation()) + " with axis " + fmtVec(z) +
             "; expected " + what);
  }
  return cyl;
}

/// Where a leg cylinder lies along its leg: from .. to (m) from the universal joint's centre along
/// the prismatic axis, at zero joint values; `moves` for the prismatic joint's child (the rod).
struct LegSpan {
  double from = 0.0, to = 0.0;
  bool moves = false;
  std::string link;
  double radius = 0.0;
};

/// A `<collision>` cylinder of a leg link (`link_in_base`: its frame at zero joint values) whose
/// axis is the leg's: the prismatic joint's axis `axis` (unit, base) through the universal
/// joint's centre `a` (base), whatever the link's own frame. Refused otherwise, naming the link.
LegSpan legCylinder(const urdf::Link& link, const urdf::Collision& c, const Isometry& link_in_base, const Vec3& a,
                    const Vec3& axis, const std::string& slide, const Reporter& rep) {
  const std::string what = "cylinders on the leg's axis (the <axis> of its prismatic joint '" + slide +
                           "', through the universal joint's centre)";
  const urdf::Cylinder& cyl = cylinderOf(link, c, what, rep);
  const Isometry t = link_in_base * toIsometry(c.origin);
  const Vec3 d = t.linear() * Vec3::UnitZ();
  const Vec3 r = t.translation() - a;
  const double along = r.dot(axis);
  if ((r - along * axis).norm() > kOffsetToleranceM || std::abs(std::abs(d.dot(axis)) - 1.0) > 1e-9) {
    const Isometry origin = toIsometry(c.origin);
    rep.fail("link '" + link.name + "': <collision> cylinder at " + fmtVec(origin.translation()) + " with axis " +
             fmtVec(origin.linear() * Vec3::UnitZ()) + " in the link's frame, " + fmtVec(r - along * axis) +
             " off the leg's axis and along " + fmtVec(d) + " in the base frame, where the leg's axis is " + fmtVec(axis) +
             "; expected " + what);
  }
  return {along - 0.5 * cyl.length, along + 0.5 * cyl.length, false, link.name, cyl.radius};
}

std::string fmtNum(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

/// The leg's cylinders against the capsule between its joint centres (the interference check's,
/// of radius `capsule_r`, the legs' largest): `l0` the tip's distance at zero slide,
/// `lower`/`upper` the slide's limits. A cylinder past a joint centre by e at some point of the
/// stroke stays inside the capsule's hemispherical end while its rim, at hypot(e, r) from that
/// centre, does; farther out (beyond kLegSpanToleranceM) that part of the leg would go unchecked
/// and the leg is refused, naming the link. A leg partly without cylinders is not refused: the
/// capsule covers it whole, more than the URDF says is there.
void checkLegSpans(const std::vector<LegSpan>& spans, double l0, double lower, double capsule_r, const std::string& slide,
                   const Reporter& rep) {
  const double tol = kLegSpanToleranceM;
  const std::string expected = "; expected the leg's cylinders inside the capsule between its joint centres that the "
                               "interference check takes (radius " + fmtNum(capsule_r) + " m, the legs' largest), within " +
                               fmtNum(tol) + " m";
  for (const LegSpan& s : spans) {
    // The housing's ends stay, the rod's move with the slide: their worst over the stroke.
    const double behind = -(s.from + (s.moves ? lower : 0.0));
    // The tip: the rod's moves with it, the housing's nearest at the shortest leg.
    const double beyond = s.to - (s.moves ? l0 : l0 + lower);
    const std::string spans_text = " (it spans " + fmtNum(s.from) + " .. " + fmtNum(s.to) + " m along the leg at zero slide, radius " +
                                   fmtNum(s.radius) + " m)";
    if (behind > 0.0 && std::hypot(behind, s.radius) > capsule_r + tol) {
      rep.fail("link '" + s.link + "': <collision> cylinder reaches " + fmtNum(behind) + " m behind the universal joint's centre" +
               (s.moves ? " with joint '" + slide + "' at its lower limit" : std::string()) + ", its rim " +
               fmtNum(std::hypot(behind, s.radius)) + " m from that centre" + spans_text + expected);
    }
    if (beyond > 0.0 && std::hypot(beyond, s.radius) > capsule_r + tol) {
      rep.fail("link '" + s.link + "': <collision> cylinder reaches " + fmtNum(beyond) + " m beyond the spherical joint's centre" +
               (s.moves ? std::string() : " of the shortest leg (" + fmtNum(l0 + lower) + " m, joint '" + slide + "' at its lower limit)") +
               ", its rim " + fmtNum(std::hypot(beyond, s.radius)) + " m from that centre" + spans_text + expected);
    }
  }
}

/// A plate link's collision (PlatformCollision): none, or one cylinder under the frame's origin.
void readPlate(const urdf::Link& link, double* radius, double* thickness, const Reporter& rep) {
  if (link.collision_array.empty()) return;
  const std::string what = "one cylinder with axis z and origin (0, 0, -length/2): the plate under the frame's z = 0";
  if (link.collision_array.size() != 1) {
    rep.fail("link '" + link.name + "' has " + std::to_string(link.collision_array.size()) + " <collision> elements; expected " + what);
  }
  const urdf::Collision& c = *link.collision_array.front();
  const urdf::Cylinder& cyl = axialCylinder(link, c, what, rep);
  if (std::abs(c.origin.position.z + 0.5 * cyl.length) > kOffsetToleranceM) {
    std::ostringstream s;
    s << "link '" << link.name << "': <collision> cylinder origin z " << c.origin.position.z << " for length " << cyl.length
      << "; expected " << what;
    rep.fail(s.str());
  }
  *radius = cyl.radius;
  *thickness = cyl.length;
}
}  // namespace

StewartGeometry loadStewartUrdf(const std::string& urdf_path, const std::array<LoopClosure, kNumLegs>& closures) {
  const Reporter rep(urdf_path);
  StewartGeometry geometry;
  const std::string& base = geometry.base_frame;
  const std::string& top = geometry.top_frame;

  // --- Read and pre-scan the text (two parents, missing limits) ------------------------------
  std::ifstream in(urdf_path, std::ios::binary);
  if (!in) rep.fail("cannot open URDF file; expected a readable file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string xml = buffer.str();

  const std::vector<ScannedJoint> scanned = scanJoints(xml);
  std::map<std::string, const ScannedJoint*> parent_of;
  for (const ScannedJoint& j : scanned) {
    if (!j.child.empty()) {
      const auto [it, inserted] = parent_of.emplace(j.child, &j);
      if (!inserted) {
        rep.fail("link '" + j.child + "' has two parents: joint '" + it->second->name + "' (line " +
                 std::to_string(it->second->line) + ") and joint '" + j.name + "' (line " + std::to_string(j.line) +
                 "); expected a tree (every link the child of at most one joint; name loop closures in "
                 "the config instead)");
      }
    }
    if ((j.type == "revolute" || j.type == "prismatic") && !j.has_limit) {
      rep.fail("joint '" + j.name + "' (" + j.type + ", line " + std::to_string(j.line) +
               ") has no <limit>; expected <limit lower=... upper=... effort=... velocity=...>");
    }
  }
  // A joint whose child is its own ancestor (parent == child, or a loop of joints) is not a tree.
  // urdfdom refuses such a file too ("no root link"), but leaks the links of the loop (they hold
  // each other by shared_ptr; found by test/fuzz/fuzz_urdf), so refuse it before parsing.
  for (const ScannedJoint& j : scanned) {
    if (j.child.empty() || j.parent.empty()) continue;
    std::string link = j.parent;
    for (std::size_t step = 0; step <= scanned.size(); ++step) {
      if (link == j.child) {
        rep.fail("joint '" + j.name + "' (line " + std::to_string(j.line) + ") closes a loop: link '" + j.child +
                 "' is its own ancestor; expected a tree (name loop closures in the config instead)");
      }
      const auto up = parent_of.find(link);
      if (up == parent_of.end() || up->second->parent.empty()) break;
      link = up->second->parent;
    }
  }

  // --- Parse with urdfdom, capturing its diagnostics ------------------------------------------
  urdf::ModelInterfaceSharedPtr model;
  {
    const urdf_capture::Parsed parsed = urdf_capture::parseUrdfCapturing(xml);
    model = parsed.model;
    if (!model) {
      std::string why = parsed.messages;
      if (!parsed.exception_text.empty()) why += (why.empty() ? "" : "; ") + parsed.exception_text;
      rep.fail("urdfdom could not parse the file (" + (why.empty() ? std::string("no details") : why) +
               "); expected a valid URDF tree");
    }
    if (parsed.errors) {
      rep.fail("urdfdom reported errors and dropped what it could not read (" + parsed.messages +
               "); expected a URDF it reads whole");
    }
  }
  // Same two-parent check on urdfdom's own joint map (robust to anything the scanner missed).
  {
    std::map<std::string, std::string> child_of;
    for (const auto& [name, joint] : model->joints_) {
      const auto [it, inserted] = child_of.emplace(joint->child_link_name, name);
      if (!inserted) {
        rep.fail("link '" + joint->child_link_name + "' has two parents: joints '" + it->second + "' and '" + name +
                 "'; expected a tree");
      }
    }
  }

  // --- Base and top ---------------------------------------------------------------------------
  if (!model->getLink(base)) rep.fail("link '" + base + "' not found; expected the platform base link");
  const urdf::LinkConstSharedPtr top_link = model->getLink(top);
  if (!top_link) rep.fail("link '" + top + "' not found; expected the moving top-plate link");
  if (!top_link->parent_joint || top_link->parent_joint->type != urdf::Joint::FLOATING ||
      top_link->parent_joint->parent_link_name != base) {
    const std::string got = top_link->parent_joint ? ("joint '" + top_link->parent_joint->name + "' (" +
                                                      typeName(top_link->parent_joint->type) + ") from '" +
                                                      top_link->parent_joint->parent_link_name + "'")
                                                   : std::string("no parent joint");
    rep.fail("link '" + top + "' is attached by " + got + "; expected a floating joint from '" + base + "'");
  }

  // --- Closures ---------------------------------------------------------------------------------
  {
    std::set<std::string> used;
    for (std::size_t i = 0; i < closures.size(); ++i) {
      const LoopClosure& c = closures[i];
      for (const std::string* name : {&c.leg_tip_link, &c.top_anchor_link}) {
        const char* role = name == &c.leg_tip_link ? "leg_tip_link" : "top_anchor_link";
        if (name->empty()) {
          rep.fail("closure " + std::to_string(i + 1) + ": " + role + " is empty; expected a link name");
        }
        if (!model->getLink(*name)) {
          rep.fail("closure " + std::to_string(i + 1) + ": " + role + " '" + *name +
                   "' is not a link of the URDF; expected an existing link");
        }
        if (*name == base || *name == top) {
          rep.fail("closure " + std::to_string(i + 1) + ": " + role + " '" + *name +
                   "' is the base or top link; expected a leg tip / top anchor link");
        }
        if (!used.insert(*name).second) {
          rep.fail("closure " + std::to_string(i + 1) + ": link '" + *name +
                   "' is used by more than one closure; expected six distinct tips and six distinct anchors");
        }
      }
    }
  }

  // --- Legs -------------------------------------------------------------------------------------
  std::array<Vec3, kNumLegs> base_anchors;
  std::array<Vec3, kNumLegs> top_anchors;
  std::array<Vec3, kNumLegs> slide_axes;  // prismatic axis in base at zero joint values
  std::array<std::string, kNumLegs> u1_names;
  std::array<std::string, kNumLegs> anchor_names;
  std::set<std::string> used_joints;
  std::vector<std::string> legs_with_collision;  // per leg: its cylinder link if it has <collision>, else ""
  struct LegSpans {  // per leg: its cylinders, checked against the capsule of the legs' largest radius
    std::vector<LegSpan> spans;
    double l0 = 0.0, lower = 0.0;
    std::string slide;
  };
  std::array<LegSpans, kNumLegs> leg_spans;
  std::set<std::string> checked_links = {base, top};  // whose <collision> the interference check takes
  std::string first_leg_links, last_leg_links;
  for (std::size_t i = 0; i < kNumLegs; ++i) {
    const LoopClosure& c = closures[i];
    const LegChain chain = walkLegChain(*model, c.leg_tip_link, base, rep);
    for (const auto& j : chain.joints) {
      if (!used_joints.insert(j->name).second) {
        rep.fail("joint '" + j->name + "' belongs to more than one leg chain; expected six separate legs");
      }
    }
    const urdf::Joint& u1 = *chain.joints[0];
    const urdf::Joint& u2 = *chain.joints[1];
    const urdf::Joint& slide = *chain.joints[2];
    const urdf::Joint& tip = *chain.joints[3];

    // Frames at zero joint values: a joint's frame is its child's frame.
    const Isometry t_u = toIsometry(u1.parent_to_joint_origin_transform);
    const Isometry t_cyl = t_u * toIsometry(u2.parent_to_joint_origin_transform);
    const Isometry t_rod = t_cyl * toIsometry(slide.parent_to_joint_origin_transform);
    const Isometry t_tip = t_rod * toIsometry(tip.parent_to_joint_origin_transform);

    const Vec3 a = t_u.translation();
    if (!a.allFinite() || !t_tip.matrix().allFinite()) {
      rep.fail("leg chain to '" + c.leg_tip_link + "' has non-finite joint origins; expected finite numbers");
    }
    if ((t_cyl.translation() - a).norm() > kOffsetToleranceM) {
      rep.fail("joint '" + u2.name + "' origin is offset " + fmtVec(t_cyl.translation() - a) + " from joint '" +
               u1.name + "'; expected the two universal-joint axes to meet at the base anchor (zero xyz)");
    }
    const Vec3 ax1_raw = toVec(u1.axis);
    const Vec3 ax2_raw = toVec(u2.axis);
    const Vec3 axp_raw = toVec(slide.axis);
    const std::array<std::pair<const urdf::Joint*, Vec3>, 3> raw_axes = {
        {{&u1, ax1_raw}, {&u2, ax2_raw}, {&slide, axp_raw}}};
    for (const auto& [joint, axis] : raw_axes) {
      if (!axis.allFinite() || !(axis.norm() > 1e-9)) {
        rep.fail("joint '" + joint->name + "' has a zero or non-finite axis; expected a unit axis");
      }
    }
    const Vec3 ax1 = t_u.linear() * ax1_raw.normalized();
    const Vec3 ax2 = t_cyl.linear() * ax2_raw.normalized();
    const Vec3 axp = t_rod.linear() * axp_raw.normalized();
    if (ax1.cross(ax2).norm() < std::sin(kMinAxisAngleRad)) {
      rep.fail("joints '" + u1.name + "' and '" + u2.name + "' have parallel axes " + fmtVec(ax1) + " and " +
               fmtVec(ax2) + "; expected two non-parallel revolute axes (universal joint)");
    }

    const Vec3 tip0 = t_tip.translation() - a;
    const double l0 = tip0.norm();
    if (!(l0 > kOffsetToleranceM) || tip0.cross(axp).norm() > kOffsetToleranceM || tip0.dot(axp) <= 0.0) {
      rep.fail("joint '" + tip.name + "' puts the tip at " + fmtVec(tip0) + " from the base anchor; expected it on the "
               "positive prismatic axis of '" + slide.name + "' " + fmtVec(axp));
    }
    if (!slide.limits) rep.fail("joint '" + slide.name + "' has no <limit>; expected lower/upper/velocity");
    const urdf::JointLimits& lim = *slide.limits;
    if (!std::isfinite(lim.lower) || !std::isfinite(lim.upper) || !(lim.lower < lim.upper)) {
      std::ostringstream s;
      s << "joint '" << slide.name << "' limit lower=" << lim.lower << " upper=" << lim.upper
        << "; expected finite lower < upper (stroke about the home length)";
      rep.fail(s.str());
    }
    if (!(lim.velocity > 0.0) || !std::isfinite(lim.velocity)) {
      std::ostringstream s;
      s << "joint '" << slide.name << "' limit velocity=" << lim.velocity << "; expected a finite velocity > 0";
      rep.fail(s.str());
    }
    if (!(l0 + lim.lower > 0.0)) {
      std::ostringstream s;
      s << "joint '" << slide.name << "' lower limit " << lim.lower << " with home length " << l0
        << " gives a non-positive minimum leg length; expected min length > 0";
      rep.fail(s.str());
    }

    // The leg's collision geometry (PlatformCollision): cylinders on the leg's axis (the prismatic
    // joint's <axis>, whatever the links' frames), on the prismatic joint's two links only,
    // between the joint centres. What cannot be taken is noted (legs_error), not refused: only an
    // interference check that takes the legs' radius from the URDF needs it.
    try {
      for (const std::string* name : {&u1.child_link_name, &tip.child_link_name}) {
        const urdf::LinkConstSharedPtr l = model->getLink(*name);
        if (l && !l->collision_array.empty()) {
          rep.fail("link '" + *name + "' has <collision>; expected a leg's collision geometry on the links of its prismatic "
                   "joint '" + slide.name + "' ('" + slide.parent_link_name + "', '" + slide.child_link_name + "')");
        }
      }
      std::vector<LegSpan> spans;
      double radius = 0.0;
      for (const bool rod : {false, true}) {
        const std::string& name = rod ? slide.child_link_name : slide.parent_link_name;
        const urdf::LinkConstSharedPtr l = model->getLink(name);
        for (const auto& col : l->collision_array) {
          spans.push_back(legCylinder(*l, *col, rod ? t_rod : t_cyl, a, axp, slide.name, rep));
          spans.back().moves = rod;
          radius = std::max(radius, static_cast<const urdf::Cylinder&>(*col->geometry).radius);
        }
      }
      leg_spans[i] = {std::move(spans), l0, lim.lower, slide.name};
      geometry.collision.leg_radius_m = std::max(geometry.collision.leg_radius_m, radius);
      legs_with_collision.push_back(leg_spans[i].spans.empty() ? std::string() : slide.parent_link_name);
    } catch (const GeometryError& e) {
      if (geometry.collision.legs_error.empty()) geometry.collision.legs_error = e.what();
      legs_with_collision.push_back(slide.parent_link_name);  // counted as with: the error says why
    }
    checked_links.insert(slide.parent_link_name);
    checked_links.insert(slide.child_link_name);
    if (i == 0) first_leg_links = "'" + slide.parent_link_name + "', '" + slide.child_link_name + "'";
    if (i + 1 == kNumLegs) last_leg_links = "'" + slide.parent_link_name + "', '" + slide.child_link_name + "'";

    LegGeometry& leg = geometry.legs[i];
    const std::string& tip_name = c.leg_tip_link;
    leg.name = tip_name.size() > 4 && tip_name.compare(tip_name.size() - 4, 4, "_tip") == 0
                   ? tip_name.substr(0, tip_name.size() - 4)
                   : "leg" + std::to_string(i + 1);
    leg.base_anchor_m = a;
    leg.top_anchor_m = topAnchorPoint(*model, c.top_anchor_link, top, rep);
    if (!leg.top_anchor_m.allFinite()) {
      rep.fail("top anchor link '" + c.top_anchor_link + "' has a non-finite origin; expected finite numbers");
    }
    leg.min_length_m = l0 + lim.lower;
    leg.max_length_m = l0 + lim.upper;
    leg.max_velocity_mps = lim.velocity;

    base_anchors[i] = a;
    top_anchors[i] = leg.top_anchor_m;
    slide_axes[i] = axp;
    u1_names[i] = u1.name;
    anchor_names[i] = c.top_anchor_link;
  }
  checkAnchorSet(base_anchors, u1_names, "base", rep);
  checkAnchorSet(top_anchors, anchor_names, "top", rep);
  // The legs' collision geometry: all six legs or none.
  PlatformCollision& pc = geometry.collision;
  for (std::size_t i = 0; i < kNumLegs && pc.legs_error.empty(); ++i) {
    try {
      checkLegSpans(leg_spans[i].spans, leg_spans[i].l0, leg_spans[i].lower, pc.leg_radius_m, leg_spans[i].slide, rep);
    } catch (const GeometryError& e) {
      pc.legs_error = e.what();
    }
  }
  for (std::size_t i = 0; i < kNumLegs && pc.legs_error.empty(); ++i) {
    if (pc.leg_radius_m > 0.0 && legs_with_collision[i].empty()) {
      const auto with = std::find_if(legs_with_collision.begin(), legs_with_collision.end(), [](const std::string& n) { return !n.empty(); });
      pc.legs_error = urdf_path + ": leg chain to '" + closures[i].leg_tip_link + "' has no <collision> while '" + *with +
                      "' has; expected the collision geometry of all six legs or of none";
    }
  }
  if (!pc.legs_error.empty()) pc.leg_radius_m = 0.0;
  const auto plate = [&](const urdf::Link& link, double* radius, double* thickness, std::string* error) {
    try {
      readPlate(link, radius, thickness, rep);
    } catch (const GeometryError& e) {
      *error = e.what();
      *radius = *thickness = 0.0;
    }
  };
  plate(*model->getLink(base), &pc.base_plate_radius_m, &pc.base_plate_thickness_m, &pc.base_plate_error);
  plate(*top_link, &pc.top_plate_radius_m, &pc.top_plate_thickness_m, &pc.top_plate_error);
  // <collision> elsewhere (a bracket, a top anchor, a leg's universal-joint or tip link): no part
  // of the check takes it, which the check's configuration refuses or notes (uncheckedCollision).
  pc.urdf_path = urdf_path;
  pc.checked_links = "'" + base + "', '" + top + "' and each leg's prismatic-joint links (" + first_leg_links + ", ..., " +
                     last_leg_links + ")";
  for (const auto& [name, link] : model->links_) {
    if (link && !link->collision_array.empty() && checked_links.count(name) == 0) pc.unchecked_links.push_back(name);
  }

  // --- Home pose: every leg at mid-stroke --------------------------------------------------------
  LegVector mid;
  Vec3 centroid = Vec3::Zero();
  for (int i = 0; i < kNumLegs; ++i) {
    const LegGeometry& leg = geometry.legs[static_cast<std::size_t>(i)];
    mid(i) = 0.5 * (leg.min_length_m + leg.max_length_m);
    centroid += leg.base_anchor_m / kNumLegs;
  }
  Pose guess;
  const Isometry t_float = toIsometry(top_link->parent_joint->parent_to_joint_origin_transform);
  if (!t_float.isApprox(Isometry::Identity(), 1e-12)) {
    guess.position_m = t_float.translation();
    guess.orientation = Quat(t_float.linear());
  } else {
    guess.position_m = centroid + Vec3(0.0, 0.0, mid.mean());
  }
  const StewartKinematics solver(geometry);
  FkOptions options;
  options.max_iterations = 100;
  const FkResult home = solver.forward(mid, guess, options);
  if (!home.converged) {
    std::ostringstream s;
    s << "cannot assemble the platform with every leg at mid-stroke (FK residual " << home.residual_m
      << " m after " << home.iterations << " iterations from guess " << fmtVec(guess.position_m)
      << "); expected leg lengths reachable by the anchors";
    rep.fail(s.str());
  }
  if (!(home.top_in_base.position_m.z() > centroid.z())) {
    rep.fail("mid-stroke pose " + fmtVec(home.top_in_base.position_m) + " has '" + top +
             "' below the base anchors; expected the top above the base (check the floating joint origin)");
  }
  const double cond = solver.conditionNumber(home.top_in_base);
  if (!(cond < kMaxHomeCondition)) {
    std::ostringstream s;
    s << "home (mid-stroke) pose is singular (Jacobian condition number " << cond << "); expected < "
      << kMaxHomeCondition;
    rep.fail(s.str());
  }
  // The URDF's joint orientation must agree with the anchors: at home with zero revolute angles the
  // prismatic axis should point from a_i to b_i.
  for (std::size_t i = 0; i < kNumLegs; ++i) {
    const Vec3 leg_dir = (home.top_in_base * top_anchors[i] - base_anchors[i]).normalized();
    const double angle = std::atan2(leg_dir.cross(slide_axes[i]).norm(), leg_dir.dot(slide_axes[i]));
    if (!(angle <= kAxisConsistencyRad)) {
      std::ostringstream s;
      s << "joint '" << u1_names[i] << "' orients the prismatic axis of leg '" << geometry.legs[i].name << "' along "
        << fmtVec(slide_axes[i]) << ", " << angle / kDegree << " deg away from the home leg direction "
        << fmtVec(leg_dir) << " (base anchor -> top anchor '" << anchor_names[i] << "'); expected within "
        << kAxisConsistencyRad / kDegree << " deg";
      rep.fail(s.str());
    }
  }
  geometry.home_top_in_base = home.top_in_base;
  return geometry;
}

std::string uncheckedCollision(const PlatformCollision& pc, const std::vector<std::string>& also_checked) {
  std::string names;
  std::size_t n = 0;
  for (const std::string& link : pc.unchecked_links) {
    if (std::find(also_checked.begin(), also_checked.end(), link) != also_checked.end()) continue;
    names += (names.empty() ? "'" : ", '") + link + "'";
    ++n;
  }
  if (n == 0) return {};
  return pc.urdf_path + ": link" + (n == 1 ? " " : "s ") + names + (n == 1 ? " has" : " have") +
         " <collision> that the interference check does not take (it takes those of " + pc.checked_links +
         "; a fixed part of the rig goes in interference.frame, a part on the top in a mechanism)";
}

}  // namespace dockhil::model
