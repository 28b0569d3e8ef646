// dockhil command: signs an operator command with the HMAC key and publishes it on LCM.
#include "command_sender.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "app_common.h"
#include "dockhil/exec/command_auth.h"
#include "dockhil/exec/command_wire.h"

namespace dockhil::app {

namespace {

constexpr const char* kCounterHeader = "dockhil-command-counter 1";

std::string errnoText() { return std::strerror(errno); }

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  [[nodiscard]] int get() const { return fd_; }

 private:
  int fd_;
};

// mkdir -p for the directories above `path` (mode 0700 for the ones it makes).
void makeParents(const std::string& path) {
  for (std::size_t at = path.find('/', 1); at != std::string::npos; at = path.find('/', at + 1)) {
    const std::string dir = path.substr(0, at);
    if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) {
      throw std::runtime_error(dir + ": cannot create the directory of the command counter file: " + errnoText());
    }
  }
}

std::optional<std::int64_t> readCounter(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    if (errno == ENOENT) return std::nullopt;
    throw std::runtime_error(path + ": cannot open the command counter file: " + errnoText());
  }
  Fd closer(fd);
  char buf[256];
  std::size_t total = 0;
  for (;;) {
    const ssize_t n = ::read(fd, buf + total, sizeof buf - total);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(path + ": cannot read the command counter file: " + errnoText());
    }
    if (n == 0) break;
    total += static_cast<std::size_t>(n);
    if (total == sizeof buf) break;
  }
  const std::string_view text(buf, total);
  const std::string header = std::string(kCounterHeader) + "\n";
  const auto corrupt = [&](const std::string& what) {
    return std::runtime_error(path + ": corrupt command counter file: " + what +
                              " (expected '" + kCounterHeader +
                              "' and one decimal counter line; fix it, or pass --counter N above the "
                              "daemon's last accepted counter)");
  };
  if (text.substr(0, header.size()) != header) throw corrupt("the first line is not '" + std::string(kCounterHeader) + "'");
  std::string_view line = text.substr(header.size());
  if (line.empty() || line.back() != '\n') throw corrupt("the counter line is missing or does not end in a newline");
  line.remove_suffix(1);
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(line.data(), line.data() + line.size(), value);
  if (ec != std::errc() || end != line.data() + line.size() || line.empty()) {
    throw corrupt("'" + std::string(line.substr(0, 40)) + "' is not a decimal int64");
  }
  return value;
}

std::int64_t wallUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

std::string defaultCounterFile() {
  const char* xdg = std::getenv("XDG_STATE_HOME");
  if (xdg != nullptr && xdg[0] == '/') return std::string(xdg) + "/dockhil/command-counter";
  const char* home = std::getenv("HOME");
  if (home != nullptr && home[0] != '\0') return std::string(home) + "/.local/state/dockhil/command-counter";
  throw std::runtime_error("neither XDG_STATE_HOME nor HOME is set: give the command counter file with --counter-file FILE");
}

std::int64_t nextCommandCounter(const std::string& path, std::optional<std::int64_t> explicit_counter) {
  makeParents(path);
  const std::string lock_path = path + ".lock";
  Fd lock(::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600));
  if (lock.get() < 0) throw std::runtime_error(lock_path + ": cannot open the counter lock file: " + errnoText());
  while (::flock(lock.get(), LOCK_EX) != 0) {
    if (errno != EINTR) throw std::runtime_error(lock_path + ": cannot lock: " + errnoText());
  }
  const std::optional<std::int64_t> stored = readCounter(path);
  std::int64_t counter = 0;
  if (explicit_counter) {
    counter = *explicit_counter;
  } else if (stored) {
    if (*stored == std::numeric_limits<std::int64_t>::max()) {
      throw std::runtime_error(path + ": the command counter is at its maximum; the daemon accepts no larger one");
    }
    counter = *stored + 1;
  } else {
    counter = std::max<std::int64_t>(1, wallUs());
  }
  const std::int64_t keep = stored ? std::max(*stored, counter) : counter;
  try {
    exec::writeFileAtomically(path, std::string(kCounterHeader) + "\n" + std::to_string(keep) + "\n");
  } catch (const exec::CommandStateError& e) {
    throw std::runtime_error(std::string("command counter file: ") + e.what());
  }
  return counter;  // the lock is released when `lock` closes
}

int sendCommand(const CommandRequest& r) {
  if (!exec::parseCommandKind(r.command)) {
    throw UsageError("unknown command '" + r.command + "': expected arm, start, stop, reset or tare");
  }
  if (r.rig_id.empty()) throw UsageError("command needs --rig-id ID (the daemon's executive.commands.rig_id)");
  if (const std::string p = exec::rigIdProblem(r.rig_id); !p.empty()) throw UsageError("--rig-id " + p);
  if (const std::string p = exec::channelProblem(r.channel); !p.empty()) throw UsageError("--channel " + p);
  for (std::size_t i = 0; i < r.sender.size(); ++i) {
    const auto c = static_cast<unsigned char>(r.sender[i]);
    if (c < 0x20 || c > 0x7E) throw UsageError("--sender has a non-printable byte at offset " + std::to_string(i));
  }
  if (r.sender.empty() || r.sender.size() > exec::kMaxCommandSenderBytes) {
    throw UsageError("--sender must be 1.." + std::to_string(exec::kMaxCommandSenderBytes) + " bytes");
  }
  if (r.repeat < 1) throw UsageError("--repeat must be >= 1");

  const exec::CommandKey key = exec::loadCommandKey(r.key_file);
  const std::string counter_file = r.counter_file.empty() ? defaultCounterFile() : r.counter_file;
  exec::CommandMessage msg;
  msg.utime = wallUs();  // informational: signed and logged, never compared with the daemon's clock
  msg.counter = nextCommandCounter(counter_file, r.counter);
  (void)msg.setText(r.command, r.sender);  // both checked above
  const exec::CommandScope scope{r.rig_id, r.channel};
  msg.hmac = exec::signCommand(key, scope, r.command, r.sender, msg.counter, msg.utime);
  if (r.corrupt_mac) msg.hmac[0] ^= 0x01;
  const std::vector<std::uint8_t> bytes = exec::encodeCommand(msg);

  lcm::LCM lcm(r.url);
  if (!lcm.good()) throw std::runtime_error("LCM: cannot open " + r.url);
  for (int i = 0; i < r.repeat; ++i) {
    if (lcm.publish(r.channel, bytes.data(), static_cast<unsigned int>(bytes.size())) != 0) {
      throw std::runtime_error("LCM: publish on " + r.channel + " failed");
    }
  }
  std::printf("dockhil command: sent '%s' from '%s' to rig '%s', counter %lld, on %s%s\n", r.command.c_str(),
              r.sender.c_str(), r.rig_id.c_str(), static_cast<long long>(msg.counter), r.channel.c_str(),
              r.corrupt_mac ? " (MAC corrupted)" : "");
  return 0;
}

}  // namespace dockhil::app
