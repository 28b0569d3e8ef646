// Private, header-only: printf-style formatting into a std::string of the length the text needs,
// for the writers of files and messages whose fields are user-given (paths, case names): a fixed
// buffer would cut such a text short without a word (a calibrated YAML losing its compensation
// block behind a long include path).
#pragma once

#include <cstdarg>
#include <cstdio>
#include <string>

namespace dockhil::common {

/// The text `fmt` formats with the arguments, whole (std::vsnprintf sized by a first pass).
/// Not for the real-time tick: it allocates.
__attribute__((format(printf, 1, 2))) inline std::string formatText(const char* fmt, ...) {
  std::va_list ap;
  va_start(ap, fmt);
  std::va_list again;
  va_copy(again, ap);
  const int n = std::vsnprintf(nullptr, 0, fmt, ap);
  va_end(ap);
  std::string out;
  if (n > 0) {
    out.resize(static_cast<std::size_t>(n));
    std::vsnprintf(out.data(), out.size() + 1, fmt, again);
  }
  va_end(again);
  return out;
}

}  // namespace dockhil::common
