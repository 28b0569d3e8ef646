// dockhil-telemetry-demo: publishes synthetic telemetry through the real Publisher at a fixed
// rate, for trying lcm-spy (tools/lcm-spy.sh), lcm-logger and tools/plot_log.py without the
// daemon or a rig. The loop sleeps to absolute CLOCK_MONOTONIC deadlines and reports each tick's
// real wake-up latency and compute time, stamps utime with the wall clock (CLOCK_REALTIME) at
// the wake-up and t_s with its own time; everything else is made up: the two spacecraft close
// at 5 cm/s, touch a spring of 2000 N/m at t = 1 s and rebound.

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "dockhil/telemetry/publisher.h"

namespace {

using dockhil::telemetry::copyText;
using dockhil::telemetry::Publisher;
using dockhil::telemetry::PublisherConfig;
using dockhil::telemetry::Severity;
using dockhil::telemetry::TelemetrySample;

std::int64_t nowNs(clockid_t clock = CLOCK_MONOTONIC) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

void sleepUntilNs(std::int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = t_ns / 1'000'000'000;
  ts.tv_nsec = t_ns % 1'000'000'000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: dockhil-telemetry-demo [--duration S] [--rate HZ] [--url URL] [--prefix P] [--log FILE]\n"
               "  publishes synthetic dockhil telemetry (all channels) for S seconds (default 3)\n"
               "  at HZ ticks per second (default 1000) on URL (default udpm://239.255.76.67:7667?ttl=0)\n"
               "  and writes every published message to the LCM log FILE (default: none)\n");
}

}  // namespace

int main(int argc, char** argv) {
  double duration_s = 3.0;
  double rate_hz = 1000.0;
  PublisherConfig config;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--help" || arg == "-h") {
      usage(stdout);
      return 0;
    } else if (arg == "--duration" && has_value) {
      duration_s = std::atof(argv[++i]);
    } else if (arg == "--rate" && has_value) {
      rate_hz = std::atof(argv[++i]);
    } else if (arg == "--url" && has_value) {
      config.lcm_url = argv[++i];
    } else if (arg == "--prefix" && has_value) {
      config.channel_prefix = argv[++i];
    } else if (arg == "--log" && has_value) {
      config.log_path = argv[++i];
    } else {
      usage(stderr);
      return 2;
    }
  }
  if (!(duration_s > 0.0) || !(rate_hz > 0.0) || rate_hz > 20000.0) {
    std::fprintf(stderr, "dockhil-telemetry-demo: need --duration > 0 and 0 < --rate <= 20000\n");
    return 2;
  }

  try {
    const double period_s = 1.0 / rate_hz;
    config.loop_every = static_cast<std::int64_t>(std::lround(rate_hz / 10.0));  // 10 Hz loop stats
    if (config.loop_every < 1) config.loop_every = 1;
    Publisher publisher(config);
    publisher.start();

    constexpr double kStiffness_N_per_m = 2000.0, kDamping_Ns_per_m = 4.0, kMass_kg = 200.0;
    double gap_m = 0.05, gap_rate_mps = -0.05;  // passive port ahead of the active one along +z
    bool in_contact = false;
    std::int64_t overruns = 0, consecutive = 0;

    const auto ticks = static_cast<std::int64_t>(duration_s * rate_hz);
    const auto period_ns = static_cast<std::int64_t>(period_s * 1e9);
    const std::int64_t start_ns = nowNs() + period_ns;
    TelemetrySample s;
    for (std::int64_t k = 0; k < ticks; ++k) {
      const std::int64_t deadline_ns = start_ns + k * period_ns;
      sleepUntilNs(deadline_ns);
      const std::int64_t wake_ns = nowNs();
      const std::int64_t wall_us = nowNs(CLOCK_REALTIME) / 1000;
      const double t = static_cast<double>(k) * period_s;

      // Relative motion along the docking axis with a unilateral spring-damper contact.
      const double force_N =
          gap_m < 0.0 ? std::max(0.0, -kStiffness_N_per_m * gap_m - kDamping_Ns_per_m * gap_rate_mps) : 0.0;
      gap_rate_mps += force_N / kMass_kg * period_s;
      gap_m += gap_rate_mps * period_s;
      if ((force_N > 0.0) != in_contact) {
        in_contact = force_N > 0.0;
        const double values[] = {t, gap_m, gap_rate_mps};
        publisher.submitEvent(wall_us, k, t, Severity::kInfo, in_contact ? "contact_begin" : "contact_end",
                              in_contact ? "contact: gap < 0" : "contact released", "running", values);
      }

      s.utime_us = wall_us;
      s.tick = k;
      s.t_s = t;
      copyText(s.state.name, k < static_cast<std::int64_t>(0.2 * rate_hz) ? "armed" : "running");
      s.state.armed = true;
      s.state.run_time_s = t;
      s.spacecraft.t_s = t + period_s;
      s.spacecraft.active.position_m = {0.0, 0.0, 0.0};
      s.spacecraft.passive.position_m = {0.0, 0.0, 1.0 + gap_m};
      s.spacecraft.passive.velocity_mps = {0.0, 0.0, gap_rate_mps};
      s.spacecraft.rel_position_m = {0.001 * std::sin(t), 0.0, gap_m};
      s.spacecraft.rel_linear_mps = {0.001 * std::cos(t), 0.0, gap_rate_mps};
      s.wrench.force_N = {0.0, 0.0, -force_N};  // the passive mechanism pushes A back along -z
      s.wrench.torque_Nm = {0.0, 0.001 * force_N, 0.0};
      s.wrench.raw_force_N = {0.3, -0.2, -force_N + 1.5};  // + a constant sensor bias
      s.wrench.raw_torque_Nm = {0.01, 0.001 * force_N, 0.0};
      s.wrench.sensor_counter = k % 256;
      s.wrench.saturated = force_N > 800.0;
      const double z_top = 0.9 + gap_m;
      s.platform.cmd_position_m = {0.0, 0.0, z_top};
      s.platform.comp_position_m = {0.0, 0.0, z_top + 0.002 * gap_rate_mps};  // a bit of lead
      for (std::size_t i = 0; i < 6; ++i) {
        const double wobble_m = 0.002 * std::sin(t + static_cast<double>(i));
        s.platform.leg_target_m[i] = 1.1 + 0.8 * gap_m + wobble_m;
        s.platform.leg_actual_m[i] = 1.1 + 0.8 * (gap_m - 2e-3 * gap_rate_mps) + wobble_m;  // lags
        s.platform.statusword[i] = 0x1237;
      }

      const std::int64_t late_ns = wake_ns - deadline_ns;
      if (late_ns > period_ns) {
        ++overruns;
        ++consecutive;
      } else {
        consecutive = 0;
      }
      s.loop.period_s = period_s;
      s.loop.wakeup_latency_us = static_cast<double>(late_ns) * 1e-3;
      s.loop.overruns = overruns;
      s.loop.consecutive_overruns = consecutive;
      s.loop.ticks = k + 1;
      s.loop.compute_us = static_cast<double>(nowNs() - wake_ns) * 1e-3;
      publisher.submit(s);
    }
    publisher.stop();
    const auto st = publisher.stats();
    std::printf("dockhil-telemetry-demo: %lld ticks, %llu samples dropped, %llu events, %lld overruns, "
                "%llu publish errors, %llu log errors\n",
                static_cast<long long>(ticks), static_cast<unsigned long long>(st.samples_dropped),
                static_cast<unsigned long long>(st.events_submitted), static_cast<long long>(overruns),
                static_cast<unsigned long long>(st.publish_errors), static_cast<unsigned long long>(st.log_errors));
    return st.log_errors == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dockhil-telemetry-demo: %s\n", e.what());
    return 3;
  }
}
