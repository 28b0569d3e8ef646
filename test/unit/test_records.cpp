// The plain telemetry records (records.h) on their own: built against dockhil::records only, so
// the header needs neither LCM nor the generated types; texts truncate safely; defaults are the
// documented ones.
#include <gtest/gtest.h>

#include <string>
#include <type_traits>

#include "dockhil/telemetry/records.h"

namespace dockhil::telemetry {
namespace {

static_assert(std::is_trivially_copyable_v<TelemetrySample>);
static_assert(std::is_trivially_copyable_v<TelemetryEvent>);
static_assert(std::is_standard_layout_v<TelemetrySample>);

TEST(Records, CopyTextTruncatesAndTerminates) {
  std::array<char, 8> t{};
  t.fill('x');
  copyText(t, "running");  // 7 characters: fits exactly
  EXPECT_EQ(textView(t), "running");
  EXPECT_EQ(t[7], '\0');
  copyText(t, "a much longer state name");
  EXPECT_EQ(textView(t), "a much ");
  EXPECT_EQ(t[7], '\0');
  copyText(t, "");
  EXPECT_EQ(textView(t), "");
}

TEST(Records, TextViewStopsAtTheEndWithoutTerminator) {
  std::array<char, 4> t{'a', 'b', 'c', 'd'};
  EXPECT_EQ(textView(t), "abcd");
}

TEST(Records, DefaultsAreNeutral) {
  const TelemetrySample s;
  EXPECT_EQ(s.utime_us, 0);
  EXPECT_EQ(s.tick, 0);
  EXPECT_EQ(s.t_s, 0.0);
  EXPECT_EQ(textView(s.state.fault_cause), "");
  EXPECT_EQ(s.spacecraft.active.attitude_wxyz, (std::array<double, 4>{1, 0, 0, 0}));
  EXPECT_EQ(s.spacecraft.rel_quat_wxyz, (std::array<double, 4>{1, 0, 0, 0}));
  EXPECT_EQ(s.platform.comp_quat_wxyz, (std::array<double, 4>{1, 0, 0, 0}));
  EXPECT_EQ(s.loop.wakeup_latency_us, 0.0);
  const TelemetryEvent e;
  EXPECT_EQ(e.n_values, 0u);
  EXPECT_EQ(e.severity, Severity::kInfo);
  EXPECT_EQ(e.values.size(), kMaxEventValues);
}

}  // namespace
}  // namespace dockhil::telemetry
