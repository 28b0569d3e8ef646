#include "dockhil/exec/loop_timing.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dockhil::exec {

int DurationHistogram::binOf(double us) {
  if (!(us >= 0.0)) return 0;  // NaN or negative: counted as 0
  if (us < kLinearUs) return static_cast<int>(us);
  if (!(us < kTopUs)) return kBins;  // overflow (and +inf)
  int e = 0;
  const double m = std::frexp(us, &e);  // us = m 2^e, m in [0.5, 1): the octave [2^(e-1), 2^e)
  const int octave = e - 1 - 11;        // kLinearUs = 2^11
  int sub = static_cast<int>((2.0 * m - 1.0) * kSubBins);
  sub = std::min(sub, kSubBins - 1);
  return kLinearUs + octave * kSubBins + sub;
}

double DurationHistogram::upperEdgeUs(int bin) {
  if (bin < kLinearUs) return static_cast<double>(bin + 1);
  if (bin >= kBins) return std::numeric_limits<double>::infinity();
  const int octave = (bin - kLinearUs) / kSubBins;
  const int sub = (bin - kLinearUs) % kSubBins;
  return std::ldexp(1.0 + static_cast<double>(sub + 1) / kSubBins, 11 + octave);
}

void DurationHistogram::record(double us) {
  // NaN or negative: binOf counts it in bin 0, and it is never a maximum.
  ++bins_[static_cast<std::size_t>(binOf(us))];
  ++count_;
  if (us > max_us_) max_us_ = us;
}

void DurationHistogram::reset() {
  bins_.fill(0);
  count_ = 0;
  max_us_ = 0.0;
}

double DurationHistogram::percentile(double q) const {
  if (count_ == 0) return 0.0;
  const auto target = std::max<std::uint64_t>(static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_))), 1);
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen >= target) return std::min(upperEdgeUs(static_cast<int>(i)), max_us_);
  }
  return max_us_;
}

}  // namespace dockhil::exec
