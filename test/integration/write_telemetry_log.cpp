// Test fixture for tools/log_check.py (test/integration/test_log_check.py): writes a complete
// telemetry log through the real Publisher (memq://, PublisherConfig::log_path) and copies of it
// with messages deliberately removed, using LCM's own log reader and writer.
//
//   write_telemetry_log OUTDIR
//
// OUTDIR/complete.lcmlog     500 ticks and 10 events, every message of every channel
// OUTDIR/gap_wrench17.lcmlog the same without the 18th message (index 17) on DOCKHIL_WRENCH
// OUTDIR/gap_first.lcmlog    the same without the first message on DOCKHIL_PLATFORM
// OUTDIR/published.json      the publisher's own count of messages per channel
// Messages are removed by their position on the channel, not by their seq, so the test does
// not rely on the seq layout that log_check.py decodes.

#include <cstdio>
#include <exception>
#include <fstream>
#include <stdexcept>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "dockhil/telemetry/publisher.h"

namespace {

using namespace dockhil::telemetry;

/// Copies `from` to `to` without the message at position `index` on `channel`.
void copyWithout(const std::string& from, const std::string& to, const std::string& channel, int index) {
  lcm::LogFile in(from, "r");
  lcm::LogFile out(to, "w");
  if (!in.good() || !out.good()) throw std::runtime_error("cannot open " + from + " or " + to);
  int seen = 0;
  while (const lcm::LogEvent* e = in.readNextEvent()) {
    if (e->channel == channel && seen++ == index) continue;
    lcm::LogEvent copy = *e;
    if (out.writeEvent(&copy) != 0) throw std::runtime_error("cannot write " + to);
  }
  if (seen <= index) throw std::runtime_error("no message " + std::to_string(index) + " on " + channel);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: write_telemetry_log OUTDIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  try {
    lcm::LCM lcm("memq://");
    PublisherConfig c;
    c.lcm_url = "memq://";
    c.state_every = 100;
    c.spacecraft_every = 10;
    c.wrench_every = 1;
    c.platform_every = 1;
    c.loop_every = 100;
    c.log_path = dir + "/complete.lcmlog";
    PublisherStats st;
    {
      Publisher pub(c, lcm);
      for (std::int64_t t = 0; t < 500; ++t) {
        TelemetrySample s;
        s.utime_us = 1'760'000'000'000'000 + t * 1000;
        s.tick = t;
        s.t_s = static_cast<double>(t) * 1e-3;
        copyText(s.state.name, "running");
        s.loop.wakeup_latency_us = static_cast<double>(t % 50);
        s.loop.compute_us = 10.0;
        s.loop.ticks = t + 1;
        pub.submit(s);
        if (t % 50 == 0) pub.submitEvent(s.utime_us, t, s.t_s, Severity::kInfo, "mark", "every 50 ticks", "running");
        if (t % 100 == 99) pub.processPending();
      }
      pub.processPending();
      pub.stop();
      st = pub.stats();
    }
    if (st.log_errors != 0 || st.logged != st.published) throw std::runtime_error("the publisher's log is incomplete");
    copyWithout(c.log_path, dir + "/gap_wrench17.lcmlog", "DOCKHIL_WRENCH", 17);
    copyWithout(c.log_path, dir + "/gap_first.lcmlog", "DOCKHIL_PLATFORM", 0);

    std::ofstream json(dir + "/published.json");
    json << "{";
    for (std::size_t i = 0; i < kPublishedChannels; ++i) {
      json << (i ? ", " : "") << "\"DOCKHIL_" << channelSuffix(static_cast<Channel>(i)) << "\": " << st.published[i];
    }
    json << "}\n";
    if (!json) throw std::runtime_error("cannot write " + dir + "/published.json");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "write_telemetry_log: %s\n", e.what());
    return 1;
  }
}
