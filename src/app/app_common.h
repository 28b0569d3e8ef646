#pragma once
// What the three programs (dockhil, dockhil-vrig, dockhild) share: argument helpers, loading a
// rig (config, URDF, mounting, kinematics), opening its SocketCAN buses, and the guarded main
// that turns exceptions into the documented exit codes (2 usage/configuration, 3 runtime).
#include <cstdio>
#include <exception>
#include <memory>
#include <fstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "dockhil/config/rig_config.h"
#include "dockhil/io/can_port.h"
#include "dockhil/io/can_record.h"
#include "dockhil/model/stewart.h"


namespace dockhil::app {

inline constexpr int kExitUsageOrConfig = 2;
inline constexpr int kExitRuntime = 3;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// argv[i + 1] for a flag that needs a value (advances i); UsageError naming the flag otherwise.
std::string flagValue(int& i, int argc, char** argv, const char* flag);
/// Handles the flags every program takes, --config FILE (not empty) and --set KEY=VALUE; false
/// for others.
bool rigFlag(const std::string& arg, int& i, int argc, char** argv, std::string& config,
             std::vector<std::string>& overrides);
/// A number of seconds (> 0, or >= 0 with allow_zero); UsageError naming the flag otherwise.
double parseSeconds(const std::string& flag, const std::string& text, bool allow_zero = false);
/// A whole number in [lo, hi]; UsageError "FLAG needs a whole number<of> from LO to HI, not 'TEXT'"
/// otherwise (`of`: e.g. " of runs").
long parseWholeNumber(const std::string& flag, const std::string& text, long lo, long hi, const char* of = "");

/// The places a program looks for its rig configuration when --config is not given, in order
/// (docs/install.md): $DOCKHIL_CONFIG when set; in a build tree, the checkout's
/// config/validation.yaml, named by the file kBuildTreeMarker beside the executable; the reference
/// installed beside the executable (<exe dir>/<bindir -> datadir>/dockhil/config/validation.yaml);
/// the reference at the install prefix this was built for. The executable is /proc/self/exe.
struct ConfigPlace {
  std::string origin;  ///< e.g. "$DOCKHIL_CONFIG", "build tree", "installed"
  std::string path;    ///< empty when the place does not apply (e.g. $DOCKHIL_CONFIG unset)
  std::string note;    ///< why it does not apply, or ""
};
inline constexpr const char* kBuildTreeMarker = "dockhil-build-tree-config.txt";
std::vector<ConfigPlace> defaultConfigPlaces();
/// The configuration file to load: `path` itself unless it is "";
/// otherwise $DOCKHIL_CONFIG when set (it must exist), else the first of defaultConfigPlaces()
/// that exists. config::ConfigError (exit 2) naming every place tried when there is none.
std::string resolveConfig(const std::string& path);
/// --help text for the default of --config: the places in order, which one is used now. Each
/// line starts with `indent`.
std::string defaultConfigHelp(const std::string& indent);
/// A Python tool of tools/ (e.g. "plot_scenario.py"): $env_var when set, else the checkout's
/// (beside the build tree's config) or the installed one; "" when none exists.
std::string toolScript(const char* env_var, const char* file);
/// `s` quoted for /bin/sh.
std::string shellQuoted(const std::string& s);

/// A configuration with its platform resolved.
/// An output file (--json) written whole or not at all: open() creates PATH.partial (an
/// unwritable place is a UsageError before any run), write() appends, commit() flushes, closes
/// and renames it to PATH. Until commit() an existing PATH is left as it was, and the destructor
/// removes the .partial: an error before the end (a bad configuration, a run that throws) never
/// leaves a truncated or half-written PATH. No-op throughout when the path is empty.
class OutputFile {
 public:
  OutputFile(std::string path, std::string flag) : path_(std::move(path)), flag_(std::move(flag)) {}
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  void open();                           ///< throws UsageError naming the flag and the path
  void write(const std::string& text);   ///< throws std::runtime_error on a failed write
  void commit();                         ///< throws std::runtime_error on a failed close or rename
  [[nodiscard]] bool empty() const { return path_.empty(); }
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  std::string path_, flag_;
  std::ofstream out_;
  bool opened_ = false, committed_ = false;
};

struct LoadedRig {
  config::RigConfig cfg;
  model::StewartGeometry geometry;
  std::unique_ptr<model::StewartKinematics> kin;
};
/// Loads resolveConfig(path) (so "" means the default lookup).
LoadedRig loadRig(const std::string& path, const std::vector<std::string>& overrides);

/// The start-up notes of a run, in order: the platform URDF's <collision> that the interference
/// check does not take (config::uncheckedCollisionNote) and, when `contact_here` (the run builds
/// the plant, so its contact, in this process), a geometric contact whose query allocates in the
/// plant's step (contact::allocationNote). Empty when there is nothing to say.
[[nodiscard]] std::vector<std::string> startupNotes(const config::RigConfig& cfg, const model::StewartGeometry& geometry,
                                                    bool contact_here);
/// Prints startupNotes() on stderr, one line each: "PROG: note: TEXT" ("PROG: note (WHICH): TEXT"
/// with `which`). Call it once per loaded configuration, at start-up.
void printStartupNotes(const char* prog, const config::RigConfig& cfg, const model::StewartGeometry& geometry,
                       bool contact_here, const std::string& which = "");

/// The KEY=VALUE overrides of one `--case KEY=VALUE[;KEY=VALUE...]` (dockhil calibrate, dockhil-vrig).
[[nodiscard]] std::vector<std::string> splitCase(const std::string& spec);

/// The SocketCAN ports of cfg.can.buses, in order (ports[i] and sockets[i] are bus i).
struct Buses {
  std::vector<std::unique_ptr<io::SocketCanPort>> sockets;
  std::vector<io::CanPort*> ports;
  std::vector<io::SocketCanPort*> raw;
};
/// Opens every bus; std::runtime_error naming the bus and pointing at tools/with-vcan.sh.
Buses openBuses(const config::RigConfig& cfg);

/// The CAN record (docs/can.md "The bus record"): opens `path` before any bus is opened, so that
/// a bad path is exit 2 naming `what` (the flag, e.g. "--can-log", or the key): UsageError for a
/// flag, config::ConfigError when `from_config`. nullptr for "".
std::unique_ptr<io::CanRecorder> openCanRecord(const std::string& path, const std::string& what,
                                               bool from_config = false);
/// Puts every port of `buses` behind the record (buses.ports[i] becomes its recording port).
void recordBuses(io::CanRecorder& record, Buses& buses);
/// After stop(): a warning on stderr for each way the record is incomplete (frames lost, the
/// file's write error, the writer thread's exception), then (unless quiet) one line on stdout.
/// True when the record is complete.
bool reportCanRecord(const io::CanRecorder& record, const char* prog, bool quiet);

/// Runs body() and maps exceptions to exit codes with "prog: ..." messages on stderr.
template <class Body>
int guardedMain(const char* prog, Body&& body) {
  try {
    return body();
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s: %s\n(see %s --help)\n", prog, e.what(), prog);
    return kExitUsageOrConfig;
  } catch (const config::ConfigError& e) {
    std::fprintf(stderr, "%s: configuration error: %s\n", prog, e.what());
    return kExitUsageOrConfig;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", prog, e.what());
    return kExitRuntime;
  }
}

}  // namespace dockhil::app
