#include "dockhil/exec/command_wire.h"

#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "dockhil_lcm/command_t.hpp"

namespace dockhil::exec {

namespace {

std::uint64_t bigEndian(const std::uint8_t* p, std::size_t n) noexcept {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}

/// Reads fields front to back; every read checks the bytes left first.
class Cursor {
 public:
  Cursor(const std::uint8_t* data, std::size_t size) noexcept : data_(data), size_(size) {}
  [[nodiscard]] std::size_t pos() const noexcept { return pos_; }
  [[nodiscard]] std::size_t left() const noexcept { return size_ - pos_; }
  [[nodiscard]] const std::uint8_t* here() const noexcept { return data_ + pos_; }
  void skip(std::size_t n) noexcept { pos_ += n; }
  bool int64(std::int64_t& out) noexcept {
    if (left() < 8) return false;
    out = static_cast<std::int64_t>(bigEndian(here(), 8));
    pos_ += 8;
    return true;
  }
  bool int32(std::int32_t& out) noexcept {
    if (left() < 4) return false;
    out = static_cast<std::int32_t>(static_cast<std::uint32_t>(bigEndian(here(), 4)));
    pos_ += 4;
    return true;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

CommandDecodeStatus fail(CommandReject reject, const char* field, std::size_t offset, std::size_t size,
                         std::int64_t value = 0) noexcept {
  CommandDecodeStatus s;
  s.reject = reject;
  s.field = field;
  s.offset = offset;
  s.size = size;
  s.value = value;
  return s;
}

// One LCM string: int32 length (content + NUL), the content, the NUL.
CommandDecodeStatus readString(Cursor& c, const char* field, std::size_t max_content, char* out,
                               std::size_t& out_size, std::size_t size) noexcept {
  const std::size_t at = c.pos();
  std::int32_t len = 0;
  if (!c.int32(len)) return fail(CommandReject::kTruncated, field, at, size);
  if (len < 1 || static_cast<std::int64_t>(len) > static_cast<std::int64_t>(max_content) + 1) {
    return fail(CommandReject::kBadStringLength, field, at, size, len);
  }
  const auto n = static_cast<std::size_t>(len);
  if (c.left() < n) return fail(CommandReject::kTruncated, field, at, size, len);
  const std::uint8_t* p = c.here();
  if (p[n - 1] != 0) return fail(CommandReject::kBadString, field, at, size, -1);
  const void* nul = std::memchr(p, 0, n - 1);
  if (nul != nullptr) {
    return fail(CommandReject::kBadString, field, at, size, static_cast<const std::uint8_t*>(nul) - p);
  }
  std::memcpy(out, p, n - 1);
  out_size = n - 1;
  c.skip(n);
  return {};
}

}  // namespace

std::int64_t commandFingerprint() noexcept { return dockhil_lcm::command_t::getHash(); }

CommandDecodeStatus decodeCommand(const void* data, std::size_t size, CommandMessage& out) noexcept {
  if (data == nullptr && size != 0) return fail(CommandReject::kTruncated, "fingerprint", 0, size);
  Cursor c(static_cast<const std::uint8_t*>(data), size);
  std::int64_t fingerprint = 0;
  if (!c.int64(fingerprint)) return fail(CommandReject::kTruncated, "fingerprint", 0, size);
  if (fingerprint != commandFingerprint()) return fail(CommandReject::kBadFingerprint, "fingerprint", 0, size, fingerprint);
  CommandMessage m;
  if (!c.int64(m.utime)) return fail(CommandReject::kTruncated, "utime", c.pos(), size);
  if (!c.int64(m.counter)) return fail(CommandReject::kTruncated, "counter", c.pos(), size);
  CommandDecodeStatus s =
      readString(c, "command", kMaxCommandWordBytes, m.command_bytes.data(), m.command_size, size);
  if (!s.ok()) return s;
  s = readString(c, "sender", kMaxCommandSenderBytes, m.sender_bytes.data(), m.sender_size, size);
  if (!s.ok()) return s;
  if (c.left() < m.hmac.size()) return fail(CommandReject::kTruncated, "hmac", c.pos(), size);
  std::memcpy(m.hmac.data(), c.here(), m.hmac.size());
  c.skip(m.hmac.size());
  if (c.left() != 0) return fail(CommandReject::kTrailingBytes, "", c.pos(), size, static_cast<std::int64_t>(c.left()));
  out = m;
  CommandDecodeStatus done;
  done.size = size;
  return done;
}

std::string describe(const CommandDecodeStatus& s) {
  char buf[256];
  const std::string what = toString(s.reject);
  switch (s.reject) {
    case CommandReject::kNone:
      std::snprintf(buf, sizeof buf, "decoded a %zu-byte command", s.size);
      break;
    case CommandReject::kBadFingerprint:
      std::snprintf(buf, sizeof buf, "%s: fingerprint 0x%016llx is not command_t's 0x%016llx (%zu-byte message)",
                    what.c_str(), static_cast<unsigned long long>(s.value),
                    static_cast<unsigned long long>(commandFingerprint()), s.size);
      break;
    case CommandReject::kTruncated:
      std::snprintf(buf, sizeof buf, "%s: a %zu-byte message ends inside the %s field at byte %zu", what.c_str(),
                    s.size, s.field, s.offset);
      break;
    case CommandReject::kBadStringLength: {
      const std::size_t limit =
          std::strcmp(s.field, "command") == 0 ? kMaxCommandWordBytes + 1 : kMaxCommandSenderBytes + 1;
      std::snprintf(buf, sizeof buf, "%s: %s length prefix %lld at byte %zu of a %zu-byte message (expected 1..%zu)",
                    what.c_str(), s.field, static_cast<long long>(s.value), s.offset, s.size, limit);
      break;
    }
    case CommandReject::kBadString:
      if (s.value < 0) {
        std::snprintf(buf, sizeof buf, "%s: %s at byte %zu does not end in a NUL", what.c_str(), s.field, s.offset);
      } else {
        std::snprintf(buf, sizeof buf, "%s: %s at byte %zu has a NUL at index %lld, before its end", what.c_str(),
                      s.field, s.offset, static_cast<long long>(s.value));
      }
      break;
    case CommandReject::kTrailingBytes:
      std::snprintf(buf, sizeof buf, "%s: %lld byte(s) after the hmac at byte %zu of a %zu-byte message", what.c_str(),
                    static_cast<long long>(s.value), s.offset, s.size);
      break;
    default:
      std::snprintf(buf, sizeof buf, "%s", what.c_str());
      break;
  }
  return buf;
}

std::vector<std::uint8_t> encodeCommand(const CommandMessage& message) {
  dockhil_lcm::command_t msg;
  msg.utime = message.utime;
  msg.counter = message.counter;
  msg.command = std::string(message.command());
  msg.sender = std::string(message.sender());
  for (std::size_t i = 0; i < message.hmac.size(); ++i) msg.hmac[i] = static_cast<std::int8_t>(message.hmac[i]);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(msg.getEncodedSize()));
  if (msg.encode(out.data(), 0, static_cast<int>(out.size())) != static_cast<int>(out.size())) {
    throw std::runtime_error("command_t: LCM encode failed");
  }
  return out;
}

}  // namespace dockhil::exec
