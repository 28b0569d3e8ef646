#include "dockhil/config/contact_config.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

namespace dockhil::config {
namespace {
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}
}  // namespace

namespace {

using contact::ShapeSpec;
using contact::ShapeType;

std::string resolve(const std::string& base_dir, const std::string& file) {
  return std::filesystem::path(file).is_absolute() ? file : (std::filesystem::path(base_dir) / file).string();
}

ShapeSpec readShape(Reader s, const std::string& base_dir, const std::string& curvature_unused) {
  ShapeSpec out;
  out.name = s.string("name");
  const std::string type = s.choice("type", {"sphere", "box", "cylinder", "cone", "capsule", "halfspace", "mesh", "cone_shell"});
  if (s.has("pose")) out.pose = s.pose("pose");
  if (type == "sphere") {
    out.type = ShapeType::kSphere;
    out.radius_m = s.number("radius_m", Range::positive());
  } else if (type == "box") {
    out.type = ShapeType::kBox;
    out.box_size_m = s.vec3("size_m", Range::positive());
  } else if (type == "cylinder" || type == "cone" || type == "capsule") {
    out.type = type == "cylinder" ? ShapeType::kCylinder : type == "cone" ? ShapeType::kCone : ShapeType::kCapsule;
    out.radius_m = s.number("radius_m", Range::positive());
    out.length_m = s.number("length_m", Range::positive());
  } else if (type == "halfspace") {
    out.type = ShapeType::kHalfspace;
    if (s.has("extent")) {  // optional: its bounded disc for the interference check
      Reader x = s.child("extent");
      out.extent_radius_m = x.number("radius_m", Range::positive());
      out.extent_thickness_m = x.number("thickness_m", Range::positive());
      x.finish();
    }
  } else if (type == "mesh") {
    out.type = ShapeType::kMesh;
    out.mesh_file = resolve(base_dir, s.string("file"));
    out.mesh_scale = s.numberOr("scale", 1.0, Range::positive());
  } else {
    out.type = ShapeType::kConeShell;
    out.radius_m = s.number("radius_m", Range::positive());
    out.throat_radius_m = s.number("throat_radius_m", Range::positive());
    out.length_m = s.number("length_m", Range::positive());
    out.segments = static_cast<int>(s.has("segments") ? s.integer("segments", Range::closed(8, 4096)) : 64);
  }
  // Acts only through Hertz's K from the radii (seed 000 eq. 13), as the material does.
  if (!curvature_unused.empty() && s.has("curvature_radius_m"))
    s.fail("curvature_radius_m", "not used by " + curvature_unused + ": remove it");
  out.curvature_radius_m = s.numberOr("curvature_radius_m", 0.0, Range::nonNegative());
  if (s.has("motion")) {
    Reader m = s.child("motion");
    out.motion.velocity_mps = m.vec3("velocity_mps");
    out.motion.start_s = m.number("start_s", Range::nonNegative());
    out.motion.stroke_m = m.number("stroke_m", Range::nonNegative());
    m.finish();
  }
  s.finish();
  return out;
}

}  // namespace

std::vector<ShapeSpec> readShapes(Reader& r, const std::string& base_dir, const std::string& curvature_unused,
                                  const std::string* fixed_to) {
  std::vector<ShapeSpec> out;
  if (r.has("urdf")) {
    const std::string urdf = resolve(base_dir, r.string("urdf"));
    const std::string link = r.string("link");
    try {
      out = fixed_to != nullptr ? contact::loadUrdfFixedCollision(urdf, link, *fixed_to) : contact::loadUrdfCollision(urdf, link);
    } catch (const contact::ContactError& e) {
      r.fail("urdf", e.what());
    }
  }
  if (r.has("shapes")) {
    for (auto& s : r.sequenceOfMaps("shapes")) out.push_back(readShape(s, base_dir, curvature_unused));
  }
  if (out.empty()) r.fail("", "no shapes (give shapes, or urdf and link)");
  return out;
}

contact::MechanismSpec readMechanism(Reader r, const std::string& base_dir, const MaterialUse& use, std::string* buffer_at) {
  if (r.has("file")) {
    const std::string file = resolve(base_dir, r.string("file"));
    r.finish();
    auto doc = std::make_shared<const Document>(loadDocument(file));
    return readMechanism(Reader::root(doc), std::filesystem::path(file).parent_path().string(), use, buffer_at);
  }
  contact::MechanismSpec m;
  m.name = r.string("name");
  // The material acts only through Hertz's K from eq. 13: required there, refused elsewhere.
  if (use.required) {
    if (!r.has("material")) {
      r.fail("material", "missing: " + use.law +
                             " takes Hertz's K from the two mechanisms' materials (seed 000 eq. 13); give material "
                             "{youngs_modulus_Pa, poisson_ratio}, or the law's stiffness");
    }
    Reader mat = r.child("material");
    m.material.youngs_modulus_Pa = mat.number("youngs_modulus_Pa", Range::positive());
    m.material.poisson_ratio = mat.number("poisson_ratio", Range{-1.0, 0.5, true, true});
    mat.finish();
  } else if (r.has("material")) {
    r.fail("material", "not used by " + use.law +
                           " (only a hertz or hunt_crossley law without a stiffness takes K from the materials): remove it");
  }
  m.shapes = readShapes(r, base_dir,
                        use.required ? std::string()
                                     : use.law + " (only a hertz or hunt_crossley law without a stiffness takes K from the radii)");
  if (r.has("buffer")) {
    // A compliant element in series between shapes and the body (contact::SeriesBuffer).
    Reader b = r.child("buffer");
    contact::SeriesBuffer& buf = m.buffer;
    buf.enabled = true;
    buf.axis = b.has("axis") ? b.vec3("axis") : model::Vec3::UnitZ();
    if (!(buf.axis.norm() > 0.0)) b.fail("axis", "expected a non-zero direction");
    buf.stiffness_N_per_m = b.number("stiffness_N_per_m", Range::positive());
    buf.damping_Ns_per_m = b.numberOr("damping_Ns_per_m", 0.0, Range::nonNegative());
    buf.mass_kg = b.number("mass_kg", Range::positive());
    if (buffer_at != nullptr) *buffer_at = b.locate("mass_kg");
    buf.stroke_m = b.number("stroke_m", Range::positive());
    for (const std::string& name : b.strings("shapes")) {
      const auto it = std::find_if(m.shapes.begin(), m.shapes.end(), [&](const ShapeSpec& s) { return s.name == name; });
      if (it == m.shapes.end()) b.fail("shapes", "no shape named '" + name + "' in mechanism '" + m.name + "'");
      const int index = static_cast<int>(it - m.shapes.begin());
      if (std::find(buf.shapes.begin(), buf.shapes.end(), index) != buf.shapes.end())
        b.fail("shapes", "shape '" + name + "' named twice");
      buf.shapes.push_back(index);
    }
    if (buf.shapes.empty()) b.fail("shapes", "expected at least one shape carried by the buffer");
    // The buffer's line: through the first carried shape's origin unless given.
    buf.anchor_m = b.has("anchor_m") ? b.vec3("anchor_m") : m.shapes[static_cast<std::size_t>(buf.shapes.front())].pose.position_m;
    b.finish();
  }
  r.finish();
  return m;
}

contact::GeometricContactParams readGeometricContact(Reader& c, const std::string& base_dir, double substep_s) {
  contact::GeometricContactParams p;
  MaterialUse material;
  {
    Reader l = c.child("law");
    const std::string type = l.choice("type", {"linear", "hertz", "hunt_crossley"});
    p.law.law = type == "linear" ? contact::NormalLaw::kLinear
                : type == "hertz" ? contact::NormalLaw::kHertz
                                  : contact::NormalLaw::kHuntCrossley;
    if (p.law.law == contact::NormalLaw::kLinear) {
      p.law.stiffness = l.number("stiffness_N_per_m", Range::positive());
      p.law.damping_Ns_per_m = l.numberOr("damping_Ns_per_m", 0.0, Range::nonNegative());
    } else {
      // 0 or absent: K from the two materials and the shapes' radii (seed 000 eq. 13).
      p.law.stiffness = l.numberOr("stiffness", 0.0, Range::nonNegative());
      p.law.exponent = l.numberOr("exponent", 1.5, Range::closed(1.0, 3.0));
      if (p.law.law == contact::NormalLaw::kHertz) {
        p.law.damping_Ns_per_m = l.numberOr("damping_Ns_per_m", 0.0, Range::nonNegative());
      } else {
        p.law.hc_alpha_s_per_m = l.number("alpha_s_per_m", Range::nonNegative());
      }
    }
    p.law.friction_mu = l.numberOr("friction_mu", 0.0, Range::nonNegative());
    p.law.friction_v_eps_mps = l.numberOr("friction_v_eps_mps", 1e-3, Range::positive());
    material.required = p.law.law != contact::NormalLaw::kLinear && !(p.law.stiffness > 0.0);
    material.law = "the " + type + " law" + (p.law.law != contact::NormalLaw::kLinear && !material.required ? " with a stiffness" : "") +
                   " (" + l.locate("type") + ")";
    l.finish();
  }
  std::string buffer_at;
  p.active = readMechanism(c.child("active"), base_dir, material, &buffer_at);
  p.passive = readMechanism(c.child("passive"), base_dir, material);
  // The buffer's moving part on the contact spring, pushed explicitly once per sub-step.
  if (const contact::SeriesBufferStability st = contact::seriesBufferStability(p, substep_s); !st.stable()) {
    throw ConfigError(buffer_at + ": the series buffer is unstable at the plant's sub-step h = " + num(substep_s) +
                      " s: h sqrt(k_contact / buffer.mass_kg) = " + num(st.h_omega) + " (must be < 2) with k_contact " +
                      num(st.contact_stiffness_N_per_m) + " N/m (" + st.active_shape + " on " + st.passive_shape +
                      "; Hertz: the tangent stiffness where the contact force is buffer.stiffness_N_per_m x buffer.stroke_m)" +
                      " and buffer.mass_kg " + num(p.active.buffer.mass_kg) +
                      " kg: raise buffer.mass_kg or soften the contact law");
  }
  if (c.has("mount")) {
    // The active mechanism's six-axis compliant mount on the F/T sensor (contact::CompliantMount).
    Reader m = c.child("mount");
    contact::CompliantMountParams& mp = p.mount;
    mp.enabled = true;
    if (m.has("frame")) mp.frame_in_A = m.pose("frame");
    mp.stiffness_N_per_m = m.vec3("stiffness_N_per_m", Range::positive());
    mp.stiffness_Nm_per_rad = m.vec3("stiffness_Nm_per_rad", Range::positive());
    mp.damping_Ns_per_m = m.has("damping_Ns_per_m") ? m.vec3("damping_Ns_per_m", Range::nonNegative()) : model::Vec3::Zero();
    mp.damping_Nms_per_rad =
        m.has("damping_Nms_per_rad") ? m.vec3("damping_Nms_per_rad", Range::nonNegative()) : model::Vec3::Zero();
    mp.mass_kg = m.number("mass_kg", Range::positive());
    mp.inertia_kgm2 = m.vec3("inertia_kgm2", Range::positive());
    mp.substeps = m.has("substeps") ? static_cast<int>(m.integer("substeps", Range::closed(1, 1000))) : 1;
    try {
      const contact::CompliantMount check(mp);
    } catch (const contact::ContactError& e) {
      m.fail("inertia_kgm2", e.what());
    }
    m.finish();
  }
  p.merge_angle_rad = c.numberOr("merge_angle_rad", p.merge_angle_rad, Range::closed(0.0, 1.5));
  p.distance_query = c.has("distance_query") ? c.boolean("distance_query") : true;
  try {
    const contact::GeometricContact probe(p);  // meshes load, laws check, K exists for every pair
  } catch (const contact::ContactError& e) {
    c.fail("", e.what());
  }
  return p;
}

}  // namespace dockhil::config
