#pragma once
/// @file process_temp_dir.h
/// A test process's own temporary directory, <temp>/<prefix><pid>: made on first use, removed
/// with everything in it when the process ends (a static object's destructor), so that a test
/// run leaves nothing behind in /tmp.

#include <filesystem>
#include <string>
#include <system_error>

#include <unistd.h>

namespace dockhil::testsupport {

class ProcessTempDir {
 public:
  explicit ProcessTempDir(const std::string& prefix)
      : path_(std::filesystem::temp_directory_path() / (prefix + std::to_string(::getpid()))) {}
  ProcessTempDir(const ProcessTempDir&) = delete;
  ProcessTempDir& operator=(const ProcessTempDir&) = delete;
  ~ProcessTempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  /// The directory (or its sub-directory `sub`), created if missing.
  [[nodiscard]] std::filesystem::path get(const std::string& sub = "") const {
    const std::filesystem::path d = sub.empty() ? path_ : path_ / sub;
    std::filesystem::create_directories(d);
    return d;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace dockhil::testsupport
