#pragma once
/// @file error.h
/// The one exception family of dockhil, for configuration and start-up (never the tick path,
/// where faults are values). Every library's error derives from dockhil::Error, so a program's
/// main catches one type and maps it to its exit code: config::ConfigError (bad configuration
/// or flag value: exit 2), rig::RigError (a rig that cannot be brought up), io::CanError (a bus
/// that cannot be opened), exec::RealtimeError, exec::CommandKeyError, model::DynamicsError,
/// model::GeometryError (a URDF that is not a Stewart platform).

#include <stdexcept>

namespace dockhil {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace dockhil
