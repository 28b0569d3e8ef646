// dockhild's command thread over an in-process LCM (memq://): raw bytes reach the bounds-checked
// decoder and the verifier, undecodable, forged and replayed messages are refused with their
// reason while the thread goes on; an exception that escapes the handling (an injected throwing
// target) is caught on the command thread and reported as a thread failure (the daemon's quick
// stop); the queue age on the receiver's clock; the verifier built from the configuration's
// command keys (rig_id, state_dir, key file) and its errors. Nothing sleeps: the test waits on
// the verdicts it expects, with a generous deadline.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <future>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "command_listener.h"
#include "dockhil/config/rig_config.h"
#include "dockhil/exec/command_wire.h"
#include "thread_failure.h"

namespace dockhil::app {
namespace {

using exec::CommandReject;
using exec::CommandVerdict;
using Bytes = std::vector<std::uint8_t>;

constexpr auto kDeadline = std::chrono::seconds(20);
const exec::CommandScope kScope{"virtual-rig", "DOCKHIL_COMMAND"};
const std::string kKeyHex = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";

exec::CommandKey testKey() {
  Bytes k(32);
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<std::uint8_t>(i);
  return exec::CommandKey(k);
}

std::int64_t wallUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Bytes signedCommand(const std::string& word, std::int64_t counter, const exec::CommandScope& scope = kScope,
                    const std::string& sender = "console") {
  exec::CommandMessage m;
  EXPECT_TRUE(m.setText(word, sender));
  m.counter = counter;
  m.utime = 1700000000000000;
  m.hmac = exec::signCommand(testKey(), scope, word, sender, counter, m.utime);
  return exec::encodeCommand(m);
}

/// Records the verdicts (thread-safe) and lets the test wait for them.
class Recorder final : public CommandTarget {
 public:
  void accepted(const CommandVerdict& v) override {
    record(v);
    if (throw_on_accept) throw std::runtime_error("injected: the target refused an accepted command");
  }
  void rejected(const CommandVerdict& v) override { record(v); }
  bool waitFor(std::size_t n) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, kDeadline, [&] { return verdicts_.size() >= n; });
  }
  std::vector<CommandVerdict> verdicts() {
    std::lock_guard lock(mutex_);
    return verdicts_;
  }
  std::atomic<bool> throw_on_accept{false};

 private:
  void record(const CommandVerdict& v) {
    {
      std::lock_guard lock(mutex_);
      verdicts_.push_back(v);
    }
    cv_.notify_all();
  }
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<CommandVerdict> verdicts_;
};

class TempDir : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "dockhil_listener_XXXXXX";
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::unique_ptr<exec::CommandVerifier> verifier() {
    exec::CommandVerifierOptions o;
    o.scope = kScope;
    o.state_dir = dir_.string();
    o.max_age_us = kCommandMaxQueueAgeUs;
    return std::make_unique<exec::CommandVerifier>(testKey(), o);
  }
  std::filesystem::path dir_;
};

using CommandListenerTest = TempDir;

void publish(lcm::LCM& lcm, const Bytes& b) {
  ASSERT_EQ(lcm.publish(kScope.channel, b.data(), static_cast<unsigned int>(b.size())), 0);
}

TEST_F(CommandListenerTest, RefusesWhatCannotBeDecodedOrTrustedAndKeepsListening) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  Recorder target;
  ThreadFailure failure;
  CommandListener listener("memq://", kScope.channel, verifier(), target, &failure, &lcm);
  ASSERT_TRUE(listener.active());
  listener.start();

  const Bytes valid = signedCommand("arm", 1);
  Bytes killer(valid.begin(), valid.begin() + 28);
  for (std::size_t i = 24; i < 28; ++i) killer[i] = 0;  // command length 0: the generated decoder throws here
  Bytes wrong_fingerprint = valid;
  wrong_fingerprint[0] ^= 0x40;
  const Bytes truncated(valid.begin(), valid.begin() + 40);
  Bytes trailing = valid;
  trailing.push_back(0);
  Bytes bad_mac = signedCommand("start", 2);
  bad_mac.back() ^= 1;
  const Bytes other_rig = signedCommand("start", 2, {"rig-b", kScope.channel});
  const Bytes other_channel = signedCommand("start", 2, {kScope.rig_id, "DOCKHIL_COMMAND_B"});

  const std::pair<const Bytes*, CommandReject> sequence[] = {
      {&killer, CommandReject::kBadStringLength}, {&wrong_fingerprint, CommandReject::kBadFingerprint},
      {&truncated, CommandReject::kTruncated},    {&trailing, CommandReject::kTrailingBytes},
      {&valid, CommandReject::kNone},             {&valid, CommandReject::kReplay},
      {&bad_mac, CommandReject::kBadMac},         {&other_rig, CommandReject::kBadMac},
      {&other_channel, CommandReject::kBadMac},
  };
  for (const auto& [bytes, reason] : sequence) publish(lcm, *bytes);
  ASSERT_TRUE(target.waitFor(std::size(sequence))) << target.verdicts().size() << " verdicts";
  std::vector<CommandVerdict> got = target.verdicts();
  for (std::size_t i = 0; i < std::size(sequence); ++i) {
    EXPECT_EQ(got[i].reject, sequence[i].second) << "message " << i << ": " << got[i].detail;
  }
  EXPECT_NE(got[0].detail.find("bad_string_length: command length prefix 0 at byte 24 of a 28-byte message"),
            std::string::npos)
      << got[0].detail;
  EXPECT_EQ(got[4].kind, exec::CommandKind::kArm);

  // Still listening: the next valid command is taken.
  publish(lcm, signedCommand("start", 2));
  ASSERT_TRUE(target.waitFor(std::size(sequence) + 1));
  EXPECT_TRUE(target.verdicts().back().accepted()) << target.verdicts().back().detail;
  listener.stop();
  EXPECT_FALSE(failure.failed()) << failure.cause();
  const exec::CommandVerifierStats& st = listener.verifier()->stats();
  EXPECT_EQ(st.accepted, 2u);
  EXPECT_EQ(st.count(CommandReject::kBadMac), 3u);
  EXPECT_EQ(st.rejected(), 8u);
  EXPECT_EQ(listener.verifier()->lastAcceptedCounter("console"), 2);
}

// An exception that escapes the handling of a message (here the target throws) must not unwind
// through LCM's C dispatch: it is carried to the command thread, which reports it as the
// thread's failure (the daemon: quick stop, exit 6) and ends.
TEST_F(CommandListenerTest, AnExceptionFromTheHandlerIsReportedAsTheCommandThreadsFailure) {
  lcm::LCM lcm("memq://");
  Recorder target;
  target.throw_on_accept = true;
  std::promise<void> stopped;
  std::atomic<int> stops{0};
  ThreadFailure failure([&] {
    if (stops.fetch_add(1) == 0) stopped.set_value();
  });
  CommandListener listener("memq://", kScope.channel, verifier(), target, &failure, &lcm);
  listener.start();
  publish(lcm, signedCommand("arm", 1));
  ASSERT_EQ(stopped.get_future().wait_for(kDeadline), std::future_status::ready) << "no thread failure reported";
  EXPECT_TRUE(failure.failed());
  EXPECT_EQ(failure.cause(), "command listener thread: injected: the target refused an accepted command");
  listener.stop();  // the thread has ended: joins at once
  EXPECT_EQ(stops.load(), 1);
  ASSERT_EQ(target.verdicts().size(), 1u);
  EXPECT_TRUE(target.verdicts()[0].accepted());
}

// The queue age is measured on the receiver's clock from LCM's reception stamp: a command that
// waited longer than kCommandMaxQueueAgeUs is stale, a stop is taken anyway; the sender's utime
// plays no part.
TEST_F(CommandListenerTest, ACommandThatWaitedTooLongSinceItsReceptionIsStale) {
  Recorder target;
  CommandListener listener("memq://", kScope.channel, verifier(), target, nullptr);
  const Bytes arm = signedCommand("arm", 1);
  const std::int64_t long_ago = wallUs() - kCommandMaxQueueAgeUs - 1'000'000;
  CommandVerdict v = listener.handleBytes(arm.data(), arm.size(), long_ago);
  EXPECT_EQ(v.reject, CommandReject::kStale) << v.detail;
  v = listener.handleBytes(arm.data(), arm.size(), wallUs());
  EXPECT_TRUE(v.accepted()) << v.detail;
  const Bytes stop = signedCommand("stop", 2);
  v = listener.handleBytes(stop.data(), stop.size(), long_ago);
  EXPECT_TRUE(v.accepted()) << v.detail;
  const Bytes tare = signedCommand("tare", 3);
  v = listener.handleBytes(tare.data(), tare.size(), 0);  // no reception stamp: not stale
  EXPECT_TRUE(v.accepted()) << v.detail;
  EXPECT_EQ(target.verdicts().size(), 4u);
  EXPECT_EQ(listener.handleBytes(nullptr, 0, 0).reject, CommandReject::kTruncated);
}

TEST(ThreadFailureTest, TheFirstReportWinsAndStopsOnce) {
  int stops = 0;
  ThreadFailure failure([&] { ++stops; });
  EXPECT_FALSE(failure.failed());
  EXPECT_EQ(failure.cause(), "");
  runGuarded(&failure, "event printer", [] { throw 42; });
  runGuarded(&failure, "telemetry publisher", [] { throw std::logic_error("second"); });
  runGuarded(&failure, "command listener", [] {});
  EXPECT_TRUE(failure.failed());
  EXPECT_EQ(failure.cause(), "event printer thread: unknown exception (not a std::exception)");
  EXPECT_EQ(stops, 1);
  runGuarded(nullptr, "orphan", [] { throw std::runtime_error("printed only"); });  // no failure object: no crash
}

// ---- the configuration's command keys ------------------------------------------------------

class CommandConfig : public TempDir {
 protected:
  std::string keyFile() {
    const std::string path = (dir_ / "cmd.key").string();
    std::ofstream(path) << kKeyHex << "\n";
    ::chmod(path.c_str(), 0600);
    return path;
  }
  config::RigConfig load(std::vector<std::string> overrides) {
    return config::loadRigConfig(std::string(DOCKHIL_SOURCE_DIR) + "/config/validation.yaml", overrides);
  }
};

TEST_F(CommandConfig, TheReferenceNamesTheRigAndTheStateDirectory) {
  const config::RigConfig ref = load({});
  EXPECT_EQ(ref.executive.commands.rig_id, "virtual-rig");
  EXPECT_EQ(ref.executive.commands.state_dir, "/var/lib/dockhil");
  EXPECT_EQ(ref.executive.commands.key_file, "");
  EXPECT_EQ(makeCommandVerifier(ref), nullptr);  // no key: commands over LCM are off
}

TEST_F(CommandConfig, MakesTheVerifierFromTheCommandKeys) {
  const config::RigConfig cfg = load({"executive.commands.key_file=" + keyFile(), "executive.commands.state_dir=" + dir_.string(),
                                      "executive.commands.rig_id=rig-7", "executive.commands.channel=OPS_CMD"});
  const auto v = makeCommandVerifier(cfg);
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(v->options().scope.rig_id, "rig-7");
  EXPECT_EQ(v->options().scope.channel, "OPS_CMD");
  EXPECT_EQ(v->statePath(), (dir_ / "command-counters").string());
  EXPECT_EQ(v->options().max_age_us, kCommandMaxQueueAgeUs);
}

template <class E>
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "(no error)";
}

TEST_F(CommandConfig, BadCommandKeysAreClearErrors) {
  const std::string key = "executive.commands.key_file=" + keyFile();
  const std::string state = "executive.commands.state_dir=" + dir_.string();
  std::string e = errorOf<config::ConfigError>([&] { (void)load({key, state, "executive.commands.rig_id=\"\""}); });
  EXPECT_NE(e.find("executive.commands.rig_id"), std::string::npos) << e;
  EXPECT_NE(e.find("when key_file is set"), std::string::npos) << e;
  e = errorOf<config::ConfigError>([&] { (void)load({key, state, "executive.commands.rig_id=" + std::string(65, 'r')}); });
  EXPECT_NE(e.find("executive.commands.rig_id: expected at most 64 bytes"), std::string::npos) << e;
  e = errorOf<config::ConfigError>(
      [&] { (void)makeCommandVerifier(load({key, "executive.commands.state_dir=\"\""})); });
  EXPECT_NE(e.find("executive.commands.state_dir: expected a directory"), std::string::npos) << e;
  const std::string absent = (dir_ / "absent").string();
  e = errorOf<exec::CommandStateError>(
      [&] { (void)makeCommandVerifier(load({key, "executive.commands.state_dir=" + absent})); });
  EXPECT_NE(e.find(absent + ": command state directory: No such file or directory"), std::string::npos) << e;
  std::ofstream(dir_ / "command-counters") << "garbage\n";
  e = errorOf<exec::CommandStateError>([&] { (void)makeCommandVerifier(load({key, state})); });
  EXPECT_NE(e.find((dir_ / "command-counters").string() + ":1: corrupt command counter file"), std::string::npos) << e;
  ::chmod((dir_ / "cmd.key").c_str(), 0644);
  e = errorOf<config::ConfigError>([&] { (void)makeCommandVerifier(load({key, state})); });
  EXPECT_NE(e.find("executive.commands.key_file: "), std::string::npos) << e;
  EXPECT_NE(e.find("mode 0644"), std::string::npos) << e;
}

}  // namespace
}  // namespace dockhil::app
