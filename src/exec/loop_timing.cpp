#include "dockhil/exec/loop_timing.h"

#include <algorithm>
#include <cmath>

namespace dockhil::exec {

void DurationHistogram::record(double us) {
  if (!(us >= 0.0)) us = 0.0;  // NaN or negative: count as 0
  const auto bin = static_cast<std::size_t>(std::min<double>(std::floor(us), kBins));
  ++bins_[bin];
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
  const auto target = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen >= std::max<std::uint64_t>(target, 1)) return i < static_cast<std::size_t>(kBins) ? static_cast<double>(i + 1) : max_us_;
  }
  return max_us_;
}

}  // namespace dockhil::exec
