#pragma once
/// @file urdf_capture.h
/// Private to the targets that parse URDF files with urdfdom (dockhil_kinematics: the platform;
/// dockhil_contact: mechanism and frame shapes). urdfdom reports through console_bridge and may
/// still return a model after an error: a `<collision>` it cannot read (e.g. a cylinder without
/// its radius) is dropped from its link with an error message only. parseUrdfCapturing() parses
/// with a handler that collects the messages, so that the caller can refuse such a file naming
/// urdfdom's own words instead of silently losing the element. Not real-time safe (start-up only);
/// the handler swap is process-wide, so URDFs are not parsed concurrently.

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <exception>
#include <string>

namespace dockhil::urdf_capture {

/// Collects urdfdom's console messages (warnings and errors) during one parse.
class CaptureHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char* /*filename*/, int /*line*/) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!text_.empty()) text_ += "; ";
      text_ += text;
    }
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) errors_ = true;
  }
  [[nodiscard]] const std::string& text() const { return text_; }
  /// urdfdom logged an error (it may still have returned a model).
  [[nodiscard]] bool errors() const { return errors_; }

 private:
  std::string text_;
  bool errors_ = false;
};

/// The result of one capturing parse: the model (null when urdfdom returned none or threw), its
/// messages and whether one was an error, and the text of an exception urdfdom threw.
struct Parsed {
  urdf::ModelInterfaceSharedPtr model;
  std::string messages;
  bool errors = false;
  std::string exception_text;
};

/// urdf::parseURDF(xml) with urdfdom's messages captured (and the previous handler restored).
inline Parsed parseUrdfCapturing(const std::string& xml) {
  Parsed p;
  CaptureHandler capture;
  console_bridge::OutputHandler* previous = console_bridge::getOutputHandler();
  console_bridge::useOutputHandler(&capture);
  try {
    p.model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    p.exception_text = e.what();
    p.model.reset();
  }
  console_bridge::useOutputHandler(previous);
  p.messages = capture.text();
  p.errors = capture.errors();
  return p;
}

}  // namespace dockhil::urdf_capture
