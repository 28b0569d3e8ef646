#include "app_common.h"

#include "dockhil/contact/geometric_contact.h"

#include <cmath>
#include <cstring>
#include <cstdio>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <system_error>

// The install layout this was built for (src/app/CMakeLists.txt): the reference config at the
// install prefix, and the same directory relative to the installed executable's directory.
#ifndef DOCKHIL_INSTALLED_CONFIG
#error "DOCKHIL_INSTALLED_CONFIG (the installed reference config) must be defined by the build"
#endif
#ifndef DOCKHIL_BINDIR_TO_CONFIGDIR
#error "DOCKHIL_BINDIR_TO_CONFIGDIR (bindir -> the installed config directory) must be defined by the build"
#endif

namespace dockhil::app {

namespace fs = std::filesystem;

namespace {

constexpr const char* kConfigEnv = "DOCKHIL_CONFIG";

bool isFile(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

/// The directory of the running executable, or "" when /proc/self/exe cannot be read.
fs::path exeDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

}  // namespace

std::string toolScript(const char* env_var, const char* file) {
  if (const char* e = std::getenv(env_var)) return e;
  namespace fs = std::filesystem;
  for (const auto& place : defaultConfigPlaces()) {
    if (place.path.empty()) continue;
    // The checkout: config/../tools; installed: <datadir>/dockhil/config/../tools.
    const fs::path p = fs::path(place.path).parent_path() / ".." / "tools" / file;
    std::error_code ec;
    if (fs::exists(p, ec)) return p.lexically_normal().string();
  }
  return "";
}

std::string shellQuoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::vector<ConfigPlace> defaultConfigPlaces() {
  std::vector<ConfigPlace> places;
  const char* env = std::getenv(kConfigEnv);
  if (env != nullptr && *env != '\0')
    places.push_back({std::string("$") + kConfigEnv, env, ""});
  else
    places.push_back({std::string("$") + kConfigEnv, "", "not set"});

  const fs::path dir = exeDir();
  if (dir.empty()) {
    places.push_back({"build tree", "", "/proc/self/exe unreadable"});
    places.push_back({"installed", "", "/proc/self/exe unreadable"});
  } else {
    // A build tree has the marker beside its executables (one line: the checkout's config).
    const fs::path marker = dir / kBuildTreeMarker;
    std::ifstream in(marker);
    std::string line;
    if (in && std::getline(in, line) && !line.empty())
      places.push_back({"build tree", line, ""});
    else
      places.push_back({"build tree", "", "no " + marker.string()});
    places.push_back(
        {"installed", (dir / DOCKHIL_BINDIR_TO_CONFIGDIR / "validation.yaml").lexically_normal().string(), ""});
  }
  if (places.back().path != DOCKHIL_INSTALLED_CONFIG) places.push_back({"installed", DOCKHIL_INSTALLED_CONFIG, ""});
  return places;
}

std::string resolveConfig(const std::string& path) {
  if (!path.empty()) return path;
  const std::vector<ConfigPlace> places = defaultConfigPlaces();
  const ConfigPlace& env = places.front();
  if (!env.path.empty()) {
    if (isFile(env.path)) return env.path;
    throw config::ConfigError(std::string(kConfigEnv) + "=" + env.path +
                              ": no such file (unset it for the default lookup, or pass --config FILE)");
  }
  std::string tried;
  for (const ConfigPlace& p : places) {
    if (!p.path.empty() && isFile(p.path)) return p.path;
    tried += "\n  " + p.origin + ": " + (p.path.empty() ? p.note : p.path + " (no such file)");
  }
  throw config::ConfigError("no rig configuration found; looked at, in order:" + tried +
                            "\npass --config FILE or set " + kConfigEnv + " (see docs/install.md)");
}

std::string defaultConfigHelp(const std::string& indent) {
  const std::vector<ConfigPlace> places = defaultConfigPlaces();
  std::string used;
  std::string lines;
  for (const ConfigPlace& p : places) {
    std::string state;
    if (p.path.empty()) {
      state = "(" + p.note + ")";
    } else if (!used.empty()) {
      state = p.path;
    } else if (isFile(p.path)) {
      used = p.path;
      state = p.path + "  <- used";
    } else if (&p == &places.front()) {
      used = p.path;
      state = p.path + "  (no such file: an error)";
    } else {
      state = p.path + "  (no such file)";
    }
    std::string origin = p.origin;
    origin.resize(17, ' ');
    lines += indent + "  " + origin + state + "\n";
  }
  return indent + "Without --config, the first of these that exists (docs/install.md):\n" + lines +
         (used.empty() ? indent + "None exists here: pass --config FILE.\n" : "");
}

std::string flagValue(int& i, int argc, char** argv, const char* flag) {
  if (i + 1 >= argc) throw UsageError(std::string(flag) + " needs a value");
  return argv[++i];
}

bool rigFlag(const std::string& arg, int& i, int argc, char** argv, std::string& config,
             std::vector<std::string>& overrides) {
  if (arg == "--config") {
    config = flagValue(i, argc, argv, "--config");
    if (config.empty()) throw UsageError("--config needs a file name, not ''");
  } else if (arg == "--set") {
    overrides.push_back(flagValue(i, argc, argv, "--set"));
  } else {
    return false;
  }
  return true;
}

double parseSeconds(const std::string& flag, const std::string& text, bool allow_zero) {
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(x) || x < 0.0 || (!allow_zero && x == 0.0))
    throw UsageError(flag + " needs a " + (allow_zero ? "non-negative" : "positive") + " number of seconds, not '" +
                     text + "'");
  return x;
}

long parseWholeNumber(const std::string& flag, const std::string& text, long lo, long hi, const char* of) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (end == text.c_str() || *end != '\0' || v < lo || v > hi)
    throw UsageError(flag + " needs a whole number" + of + " from " + std::to_string(lo) + " to " + std::to_string(hi) +
                     ", not '" + text + "'");
  return v;
}

LoadedRig loadRig(const std::string& path, const std::vector<std::string>& overrides) {
  LoadedRig r;
  r.cfg = config::loadRigConfig(resolveConfig(path), overrides);
  r.geometry = config::loadPlatform(r.cfg);
  config::resolveMounting(r.cfg, r.geometry);
  r.kin = std::make_unique<model::StewartKinematics>(r.geometry);
  return r;
}

std::vector<std::string> startupNotes(const config::RigConfig& cfg, const model::StewartGeometry& geometry,
                                      bool contact_here) {
  std::vector<std::string> notes;
  if (std::string n = config::uncheckedCollisionNote(cfg, geometry); !n.empty()) notes.push_back(std::move(n));
  if (contact_here && cfg.plant.contact_model == model::ContactModel::kGeometric) {
    const contact::GeometricContact probe(cfg.plant.geometric);
    if (std::string n = contact::allocationNote(probe); !n.empty()) notes.push_back(std::move(n));
  }
  return notes;
}

void printStartupNotes(const char* prog, const config::RigConfig& cfg, const model::StewartGeometry& geometry,
                       bool contact_here, const std::string& which) {
  for (const std::string& n : startupNotes(cfg, geometry, contact_here)) {
    std::fprintf(stderr, "%s: note%s: %s\n", prog, which.empty() ? "" : (" (" + which + ")").c_str(), n.c_str());
  }
}

Buses openBuses(const config::RigConfig& cfg) {
  Buses b;
  for (const auto& bus : cfg.can.buses) {
    io::SocketCanOptions so;
    so.enable_fd = bus.fd;
    try {
      b.sockets.push_back(std::make_unique<io::SocketCanPort>(bus.interface, so));
    } catch (const io::CanError& e) {
      throw std::runtime_error("cannot open bus " + bus.name + ": " + e.what() +
                               " (no SocketCAN here? run under tools/with-vcan.sh; see docs/vcan.md)");
    }
    if (bus.fd_frames && !b.sockets.back()->fdEnabled())
      throw std::runtime_error("cannot use bus " + bus.name + ": can.buses fd_frames is true but interface " +
                               bus.interface + " does not carry CAN FD frames (its MTU is not 72; for vcan: "
                               "ip link set " + bus.interface + " mtu 72, or tools/with-vcan.sh --fd)");
    b.ports.push_back(b.sockets.back().get());
    b.raw.push_back(b.sockets.back().get());
  }
  return b;
}

std::unique_ptr<io::CanRecorder> openCanRecord(const std::string& path, const std::string& what, bool from_config) {
  if (path.empty()) return nullptr;
  try {
    return std::make_unique<io::CanRecorder>(path);
  } catch (const io::CanRecordError& e) {
    if (from_config) throw config::ConfigError(what + ": " + e.what());
    throw UsageError(what + ": " + e.what());
  }
}

void recordBuses(io::CanRecorder& record, Buses& buses) {
  for (io::CanPort*& port : buses.ports) port = &record.wrap(*port);
}

bool reportCanRecord(const io::CanRecorder& record, const char* prog, bool quiet) {
  bool complete = true;
  if (record.dropped() > 0) {
    std::fprintf(stderr, "%s: warning: CAN record '%s' is incomplete: %llu frames lost (ring full)\n", prog,
                 record.path().c_str(), static_cast<unsigned long long>(record.dropped()));
    complete = false;
  }
  if (!record.writeError().empty()) {
    std::fprintf(stderr, "%s: warning: CAN record incomplete: %s\n", prog, record.writeError().c_str());
    complete = false;
  }
  if (record.writerFailed()) {
    std::fprintf(stderr, "%s: warning: CAN record '%s' ends early: %s\n", prog, record.path().c_str(),
                 record.writerError().c_str());
    complete = false;
  }
  if (!quiet)
    std::printf("%s: CAN record '%s': %llu frames, %llu lost%s\n", prog, record.path().c_str(),
                static_cast<unsigned long long>(record.written()), static_cast<unsigned long long>(record.dropped()),
                complete ? "" : " (incomplete)");
  return complete;
}

std::vector<std::string> splitCase(const std::string& spec) {
  std::vector<std::string> out;
  std::size_t from = 0;
  while (from <= spec.size()) {
    const std::size_t cut = spec.find(';', from);
    const std::string part = spec.substr(from, cut == std::string::npos ? std::string::npos : cut - from);
    if (!part.empty()) out.push_back(part);
    if (cut == std::string::npos) break;
    from = cut + 1;
  }
  return out;
}


OutputFile::~OutputFile() {
  if (opened_ && !committed_) {
    out_.close();
    std::remove((path_ + ".partial").c_str());
  }
}

void OutputFile::open() {
  if (path_.empty()) return;
  const std::string partial = path_ + ".partial";
  out_.open(partial);
  if (!out_) throw UsageError("cannot write " + flag_ + " file '" + path_ + "': " + std::strerror(errno));
  opened_ = true;
}

void OutputFile::write(const std::string& text) {
  if (path_.empty()) return;
  if (!(out_ << text).flush()) throw std::runtime_error("cannot write " + flag_ + " file '" + path_ + ".partial'");
}

void OutputFile::commit() {
  if (path_.empty() || committed_) return;
  out_.close();
  if (!out_) throw std::runtime_error("cannot write " + flag_ + " file '" + path_ + ".partial'");
  std::error_code ec;
  std::filesystem::rename(path_ + ".partial", path_, ec);
  if (ec) throw std::runtime_error("cannot rename '" + path_ + ".partial' to the " + flag_ + " file '" + path_ + "': " + ec.message());
  committed_ = true;
}
}  // namespace dockhil::app
