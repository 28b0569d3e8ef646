// libFuzzer harness: the command key file loader (exec::loadCommandKey) on a file (mode 0600)
// holding the fuzz input.
//
// Input: the file's bytes. Allowed outcomes: a CommandKey, or exec::CommandKeyError (the
// documented error). The result is compared with an independent reading of the format in
// include/dockhil/exec/command_auth.h: hex digits, whitespace (space, tab, CR, LF) and '#'
// comments to the end of the line, whole bytes, at least 32 of them, at most 64 KiB of file.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "dockhil/exec/command_auth.h"
#include "fuzz_support.h"

namespace {

std::optional<std::vector<std::uint8_t>> referenceParse(std::string_view text) {
  if (text.size() > 64 * 1024) return std::nullopt;
  std::vector<std::uint8_t> bytes;
  std::vector<int> digits;
  bool comment = false;
  for (const char c : text) {
    if (c == '\n') {
      comment = false;
    } else if (comment) {
      continue;
    } else if (c == '#') {
      comment = true;
    } else if (c >= '0' && c <= '9') {
      digits.push_back(c - '0');
    } else if (c >= 'a' && c <= 'f') {
      digits.push_back(c - 'a' + 10);
    } else if (c >= 'A' && c <= 'F') {
      digits.push_back(c - 'A' + 10);
    } else if (c != ' ' && c != '\t' && c != '\r') {
      return std::nullopt;
    }
  }
  if (digits.size() % 2 != 0 || digits.size() < 2 * dockhil::exec::kMinCommandKeyBytes) return std::nullopt;
  for (std::size_t i = 0; i < digits.size(); i += 2) {
    bytes.push_back(static_cast<std::uint8_t>(digits[i] * 16 + digits[i + 1]));
  }
  return bytes;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string path = dockhil::fuzz::TempDir::instance().write("cmd.key", text, 0600);
  const auto expected = referenceParse(text);
  try {
    const dockhil::exec::CommandKey key = dockhil::exec::loadCommandKey(path);
    DOCKHIL_FUZZ_CHECK(expected.has_value());
    const auto got = key.bytes();
    DOCKHIL_FUZZ_CHECK(got.size() == expected->size() && std::equal(got.begin(), got.end(), expected->begin()));
  } catch (const dockhil::exec::CommandKeyError& e) {
    DOCKHIL_FUZZ_CHECK(!expected.has_value());
    DOCKHIL_FUZZ_CHECK(std::string_view(e.what()).substr(0, path.size()) == path);  // names the file
  }
  return 0;
}
