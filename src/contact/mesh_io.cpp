// Start-up code: triangle files (STL, OBJ), the generated cone shell, URDF <collision> elements.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include "common/urdf_capture.h"

#include "dockhil/contact/geometric_contact.h"

namespace dockhil::contact {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Merges identical vertices so that the BVH sees a connected surface.
class VertexIndex {
 public:
  explicit VertexIndex(TriangleMesh& m) : m_(m) {}
  int add(const Vec3& v) {
    const auto key = std::make_tuple(v.x(), v.y(), v.z());
    auto it = index_.find(key);
    if (it != index_.end()) return it->second;
    const int i = static_cast<int>(m_.vertices.size());
    m_.vertices.push_back(v);
    index_.emplace(key, i);
    return i;
  }

 private:
  TriangleMesh& m_;
  std::map<std::tuple<double, double, double>, int> index_;
};

TriangleMesh loadStl(const std::string& path, double scale) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ContactError("cannot open mesh file '" + path + "'");
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  TriangleMesh m;
  VertexIndex vi(m);
  // Binary STL: 80-byte header, uint32 count, 50 bytes per triangle. An ASCII file starts with
  // "solid" but so do some binary ones: the size decides.
  if (bytes.size() >= 84) {
    std::uint32_t n = 0;
    std::memcpy(&n, bytes.data() + 80, 4);
    if (bytes.size() == 84 + 50ull * n && n > 0) {
      for (std::uint32_t t = 0; t < n; ++t) {
        const char* rec = bytes.data() + 84 + 50ull * t + 12;
        std::array<int, 3> tri{};
        for (int k = 0; k < 3; ++k) {
          float xyz[3];
          std::memcpy(xyz, rec + 12 * k, 12);
          tri[static_cast<std::size_t>(k)] = vi.add(Vec3(xyz[0], xyz[1], xyz[2]) * scale);
        }
        m.triangles.push_back(tri);
      }
      return m;
    }
  }
  std::istringstream in(bytes);
  std::string word;
  std::array<int, 3> tri{};
  int k = 0;
  while (in >> word) {
    if (word != "vertex") continue;
    double x, y, z;
    if (!(in >> x >> y >> z)) throw ContactError("mesh file '" + path + "': bad vertex line");
    tri[static_cast<std::size_t>(k++)] = vi.add(Vec3(x, y, z) * scale);
    if (k == 3) {
      m.triangles.push_back(tri);
      k = 0;
    }
  }
  if (m.triangles.empty()) throw ContactError("mesh file '" + path + "': no triangles (neither binary nor ASCII STL)");
  return m;
}

TriangleMesh loadObj(const std::string& path, double scale) {
  std::ifstream f(path);
  if (!f) throw ContactError("cannot open mesh file '" + path + "'");
  TriangleMesh m;
  std::string line;
  int lineno = 0;
  while (std::getline(f, line)) {
    ++lineno;
    std::istringstream in(line);
    std::string tag;
    if (!(in >> tag)) continue;
    if (tag == "v") {
      double x, y, z;
      if (!(in >> x >> y >> z)) throw ContactError("mesh file '" + path + "':" + std::to_string(lineno) + ": bad vertex");
      m.vertices.emplace_back(x * scale, y * scale, z * scale);
    } else if (tag == "f") {
      std::vector<int> idx;
      std::string item;
      while (in >> item) {
        const long v = std::strtol(item.c_str(), nullptr, 10);  // "v", "v/t", "v//n", "v/t/n"
        const long n = static_cast<long>(m.vertices.size());
        const long i = v < 0 ? n + v : v - 1;
        if (v == 0 || i < 0 || i >= n)
          throw ContactError("mesh file '" + path + "':" + std::to_string(lineno) + ": face index out of range");
        idx.push_back(static_cast<int>(i));
      }
      if (idx.size() < 3) throw ContactError("mesh file '" + path + "':" + std::to_string(lineno) + ": face with fewer than 3 vertices");
      for (std::size_t k = 1; k + 1 < idx.size(); ++k) m.triangles.push_back({idx[0], idx[k], idx[k + 1]});
    }
  }
  if (m.triangles.empty()) throw ContactError("mesh file '" + path + "': no faces");
  return m;
}

}  // namespace

TriangleMesh loadMesh(const std::string& path, double scale) {
  const std::string ext = lower(std::filesystem::path(path).extension().string());
  if (ext == ".stl") return loadStl(path, scale);
  if (ext == ".obj") return loadObj(path, scale);
  throw ContactError("mesh file '" + path + "': unsupported format (expected .stl or .obj)");
}

TriangleMesh coneShellMesh(double R, double r, double h, int n) {
  TriangleMesh m;
  for (int ring = 0; ring < 2; ++ring) {
    const double rad = ring == 0 ? R : r, z = ring == 0 ? 0.0 : h;
    for (int i = 0; i < n; ++i) {
      const double a = 2.0 * M_PI * i / n;
      m.vertices.emplace_back(rad * std::cos(a), rad * std::sin(a), z);
    }
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    m.triangles.push_back({i, j, n + j});
    m.triangles.push_back({i, n + j, n + i});
  }
  return m;
}

namespace {

/// The URDF's model, whole (urdfdom's diagnostics captured); throws ContactError.
urdf::ModelInterfaceSharedPtr parseUrdfFile(const std::string& urdf_path) {
  std::ifstream f(urdf_path);
  if (!f) throw ContactError("cannot open URDF '" + urdf_path + "'");
  const std::string xml((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  // Captured: urdfdom drops a <collision> it cannot read (a cylinder without its radius) with an
  // error message only, and a frame or mechanism part would vanish from the check unseen.
  const urdf_capture::Parsed parsed = urdf_capture::parseUrdfCapturing(xml);
  const urdf::ModelInterfaceSharedPtr& model = parsed.model;
  if (!model) {
    throw ContactError("URDF '" + urdf_path + "' does not parse" +
                       (parsed.messages.empty() && parsed.exception_text.empty() ? std::string()
                                                                                 : " (" + parsed.messages + parsed.exception_text + ")"));
  }
  if (parsed.errors)
    throw ContactError("URDF '" + urdf_path + "': urdfdom reported errors and dropped what it could not read (" + parsed.messages +
                       "); expected a URDF it reads whole");
  return model;
}

/// The <collision> elements of `link_name` in `model`, posed in the link's frame.
std::vector<ShapeSpec> collisionShapes(const urdf::ModelInterface& model, const std::string& urdf_path,
                                       const std::string& link_name) {
  urdf::LinkConstSharedPtr link = model.getLink(link_name);
  if (!link) throw ContactError("URDF '" + urdf_path + "': no link '" + link_name + "'");
  if (link->collision_array.empty()) throw ContactError("URDF '" + urdf_path + "': link '" + link_name + "' has no <collision>");
  const std::filesystem::path dir = std::filesystem::path(urdf_path).parent_path();
  std::vector<ShapeSpec> out;
  int k = 0;
  for (const auto& c : link->collision_array) {
    ShapeSpec s;
    s.name = c->name.empty() ? link_name + "_" + std::to_string(k) : c->name;
    ++k;
    const urdf::Pose& o = c->origin;
    s.pose.position_m = Vec3(o.position.x, o.position.y, o.position.z);
    s.pose.orientation = model::Quat(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z).normalized();
    if (!c->geometry) throw ContactError("URDF '" + urdf_path + "': link '" + link_name + "': <collision> without geometry");
    switch (c->geometry->type) {
      case urdf::Geometry::SPHERE:
        s.type = ShapeType::kSphere;
        s.radius_m = std::static_pointer_cast<urdf::Sphere>(c->geometry)->radius;
        break;
      case urdf::Geometry::BOX: {
        const auto b = std::static_pointer_cast<urdf::Box>(c->geometry);
        s.type = ShapeType::kBox;
        s.box_size_m = Vec3(b->dim.x, b->dim.y, b->dim.z);
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto cy = std::static_pointer_cast<urdf::Cylinder>(c->geometry);
        s.type = ShapeType::kCylinder;
        s.radius_m = cy->radius;
        s.length_m = cy->length;
        break;
      }
      case urdf::Geometry::MESH: {
        const auto me = std::static_pointer_cast<urdf::Mesh>(c->geometry);
        s.type = ShapeType::kMesh;
        std::string file = me->filename;
        if (file.rfind("file://", 0) == 0) file = file.substr(7);
        if (file.rfind("package://", 0) == 0)
          throw ContactError("URDF '" + urdf_path + "': mesh '" + file + "': package:// paths are not resolved; use a relative path");
        s.mesh_file = std::filesystem::path(file).is_absolute() ? file : (dir / file).string();
        if (!(me->scale.x == me->scale.y && me->scale.y == me->scale.z))
          throw ContactError("URDF '" + urdf_path + "': mesh '" + file + "': only uniform scale is supported");
        s.mesh_scale = me->scale.x;
        break;
      }
      default: throw ContactError("URDF '" + urdf_path + "': link '" + link_name + "': unsupported collision geometry");
    }
    out.push_back(s);
  }
  return out;
}

const char* jointTypeName(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "unknown";
  }
}

}  // namespace

std::vector<ShapeSpec> loadUrdfCollision(const std::string& urdf_path, const std::string& link_name) {
  const urdf::ModelInterfaceSharedPtr model = parseUrdfFile(urdf_path);
  return collisionShapes(*model, urdf_path, link_name);
}

std::vector<ShapeSpec> loadUrdfFixedCollision(const std::string& urdf_path, const std::string& link_name,
                                              const std::string& root) {
  const urdf::ModelInterfaceSharedPtr model = parseUrdfFile(urdf_path);
  std::vector<ShapeSpec> out = collisionShapes(*model, urdf_path, link_name);
  const std::string top = root.empty() ? (model->getRoot() ? model->getRoot()->name : std::string()) : root;
  if (!model->getLink(top)) throw ContactError("URDF '" + urdf_path + "': no link '" + top + "' (the frame the part is posed in)");
  // link_in_top: the fixed joints' origins composed from the link up to `top` (a fixed joint's
  // child frame is its origin in the parent's frame).
  model::Pose link_in_top;
  std::string at = link_name;
  for (std::size_t depth = 0; at != top; ++depth) {
    const urdf::LinkConstSharedPtr l = model->getLink(at);
    const urdf::JointConstSharedPtr j = l ? l->parent_joint : nullptr;
    if (!j || depth > model->links_.size()) {
      throw ContactError("URDF '" + urdf_path + "': link '" + link_name + "' is not below link '" + top + "' (its chain ends at '" +
                         at + "'); expected a link fixed to '" + top + "'");
    }
    if (j->type != urdf::Joint::FIXED) {
      throw ContactError("URDF '" + urdf_path + "': link '" + link_name + "' moves with joint '" + j->name + "' (" +
                         jointTypeName(j->type) + ", from link '" + j->parent_link_name + "') below '" + top +
                         "': not a fixed part of the rig; expected only fixed joints from '" + top + "' to '" + link_name + "'");
    }
    const urdf::Pose& o = j->parent_to_joint_origin_transform;
    const model::Pose joint_in_parent{Vec3(o.position.x, o.position.y, o.position.z),
                                      model::Quat(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z).normalized()};
    link_in_top = joint_in_parent * link_in_top;
    at = j->parent_link_name;
  }
  for (ShapeSpec& s : out) s.pose = link_in_top * s.pose;
  return out;
}

}  // namespace dockhil::contact
