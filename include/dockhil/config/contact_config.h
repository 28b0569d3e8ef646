#pragma once
/// @file contact_config.h
/// The `contact:` keys of the geometric contact model (`contact.model: geometric`): the contact
/// law and the two mechanisms, each inline, in a mechanism file (YAML, `file:`) or from a URDF
/// link's `<collision>` elements (`urdf:`, `link:`). docs/configuration.md and docs/scenarios.md
/// list the keys. Strict like every reader: errors name the file, line and key; the geometry is
/// built once here so that a missing mesh or an impossible law is a configuration error.

#include <string>
#include <vector>

#include "dockhil/config/yaml_reader.h"
#include "dockhil/contact/geometric_contact.h"

namespace dockhil::config {

/// Reads the geometric contact from a `contact:` mapping whose `model` key was read already.
/// Relative file names resolve against `base_dir` (the directory of the file holding the keys).
/// `substep_s` is the plant's sub-step (one evaluation each): an active series buffer that is
/// unstable at it (contact::seriesBufferStability) is refused at its `buffer` keys.
[[nodiscard]] contact::GeometricContactParams readGeometricContact(Reader& contact, const std::string& base_dir,
                                                                 double substep_s);

/// Reads the shapes of a mapping with optional `urdf` + `link` (the link's `<collision>`
/// elements) and `shapes` (inline, as a mechanism's); at least one shape. Other keys are left to
/// the caller. `curvature_unused` non-empty: a shape's `curvature_radius_m` does not act there
/// (it acts only through Hertz's K from the radii) and is refused, the text naming what ignores it.
/// `fixed_to` non-null: the link is a fixed part posed in the frame of link *fixed_to ("" for the
/// URDF's root) by its fixed joints, refused at `urdf` if it hangs off a moving joint
/// (contact::loadUrdfFixedCollision); null: posed in the link's own frame (a mechanism's body).
[[nodiscard]] std::vector<contact::ShapeSpec> readShapes(Reader& r, const std::string& base_dir,
                                                         const std::string& curvature_unused = {},
                                                         const std::string* fixed_to = nullptr);

/// Whether the contact law reads the mechanisms' `material`: only a hertz or hunt_crossley law
/// without a `stiffness` does (K from the two materials, seed 000 eq. 13).
struct MaterialUse {
  bool required = true;
  std::string law;  ///< the law as the errors name it, with where its `type` key is
};

/// Reads one mechanism mapping (`name`, `material`, `shapes` | `file` | `urdf` + `link`).
/// `material` is required when `use.required` and refused otherwise (a key that would not act),
/// both errors at the mechanism's file:line:col naming the key and the law.
/// `buffer_at`, when given, receives where the `buffer` mapping's mass_kg key is (file:line:col: key).
[[nodiscard]] contact::MechanismSpec readMechanism(Reader r, const std::string& base_dir, const MaterialUse& use,
                                                   std::string* buffer_at = nullptr);

}  // namespace dockhil::config
