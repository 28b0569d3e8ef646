#pragma once
/// @file fuzz_support.h
/// What the libFuzzer harnesses of test/fuzz share: a byte reader over the fuzz input, CAN
/// frames built from raw SocketCAN bytes exactly as io::SocketCanPort::receive() builds them,
/// temporary files for the loaders that take a path, and a check that turns a broken invariant
/// into a crash libFuzzer reports. See docs/fuzzing.md.

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <string_view>

#include "dockhil/io/can_port.h"

/// A broken invariant: print it and abort, which libFuzzer reports as a crash (with the input).
#define DOCKHIL_FUZZ_CHECK(cond)                                                                  \
  do {                                                                                            \
    if (!(cond)) {                                                                                \
      std::fprintf(stderr, "fuzz invariant violated at %s:%d: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                               \
    }                                                                                             \
  } while (false)

namespace dockhil::fuzz {

/// Reads the fuzz input front to back; past the end every read gives zeros (so a harness never
/// needs to check sizes and short inputs still mean something).
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  [[nodiscard]] bool empty() const { return pos_ >= size_; }
  [[nodiscard]] std::size_t remaining() const { return size_ - pos_; }

  std::uint8_t u8() { return pos_ < size_ ? data_[pos_++] : 0; }
  std::uint16_t u16() { return static_cast<std::uint16_t>(u8() | (u8() << 8)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(u16()) | (static_cast<std::uint32_t>(u16()) << 16); }
  std::uint64_t u64() { return static_cast<std::uint64_t>(u32()) | (static_cast<std::uint64_t>(u32()) << 32); }
  std::int64_t i64() { return static_cast<std::int64_t>(u64()); }
  /// Any double bit pattern (NaN, infinities, subnormals included).
  double f64() {
    const std::uint64_t bits = u64();
    double d = 0.0;
    std::memcpy(&d, &bits, sizeof d);
    return d;
  }
  /// Copies up to n bytes into out (zero-filled where the input ended); returns the bytes read.
  std::size_t bytes(std::uint8_t* out, std::size_t n) {
    const std::size_t k = std::min(n, remaining());
    if (k > 0) std::memcpy(out, data_ + pos_, k);
    std::memset(out + k, 0, n - k);
    pos_ += k;
    return k;
  }
  /// A string of up to max_len bytes (length byte first).
  std::string string(std::size_t max_len) {
    const std::size_t n = std::min<std::size_t>(u8() % (max_len + 1), remaining());
    std::string s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return s;
  }
  /// Everything not read yet.
  std::string_view rest() {
    const std::string_view v(reinterpret_cast<const char*>(data_ + pos_), remaining());
    pos_ = size_;
    return v;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

// SocketCAN's id flags and limits (linux/can.h), spelled out so that the harnesses do not need
// the kernel headers.
inline constexpr std::uint32_t kCanEffFlag = 0x80000000U;
inline constexpr std::uint32_t kCanRtrFlag = 0x40000000U;
inline constexpr std::uint32_t kCanErrFlag = 0x20000000U;
inline constexpr std::uint32_t kCanSffMask = 0x000007FFU;
inline constexpr std::uint32_t kCanEffMask = 0x1FFFFFFFU;
inline constexpr std::uint32_t kCanErrMask = 0x1FFFFFFFU;
inline constexpr std::uint8_t kCanFdBrs = 0x01;

/// A frame as io::SocketCanPort::receive() delivers it for a raw struct can(fd)_frame: the flag
/// bits of can_id become extended/rtr/error, the id is masked, len is capped at 8 (classic) or
/// 64 (FD) and the data beyond len is zero. Same rules as src/io/can_port.cpp.
inline io::CanFrame frameFromSocket(std::uint32_t can_id, std::uint8_t len, std::uint8_t flags,
                                    std::span<const std::uint8_t, 64> data, bool is_fd, std::int64_t t_ns) {
  io::CanFrame f;
  f.error = (can_id & kCanErrFlag) != 0;
  f.extended = !f.error && (can_id & kCanEffFlag) != 0;
  f.rtr = !f.error && !is_fd && (can_id & kCanRtrFlag) != 0;
  f.id = f.error ? (can_id & kCanErrMask) : f.extended ? (can_id & kCanEffMask) : (can_id & kCanSffMask);
  f.fd = is_fd;
  f.brs = is_fd && (flags & kCanFdBrs) != 0;
  f.len = std::min<std::uint8_t>(len, is_fd ? 64 : 8);
  std::copy_n(data.begin(), f.len, f.data.begin());
  f.timestamp_ns = t_ns;
  return f;
}

/// Reads one frame in a compact form of the socket bytes: a header byte (bit 0: CAN FD, bit 1:
/// BRS), can_id (u32, with SocketCAN's flag bits), len (u8), then len data bytes (capped as the
/// socket caps them).
inline io::CanFrame readSocketFrame(ByteReader& in, std::int64_t t_ns = 0) {
  const std::uint8_t header = in.u8();
  const std::uint32_t can_id = in.u32();
  const std::uint8_t len = in.u8();
  const bool is_fd = (header & 0x01) != 0;
  std::uint8_t data[64];
  in.bytes(data, std::min<std::size_t>(len, is_fd ? 64 : 8));
  std::fill(data + std::min<std::size_t>(len, is_fd ? 64 : 8), data + 64, std::uint8_t{0});
  return frameFromSocket(can_id, len, (header & 0x02) ? kCanFdBrs : 0, std::span<const std::uint8_t, 64>(data, 64),
                         is_fd, t_ns);
}

/// Reads a classic data frame on a given 11-bit id (most of the time) or with the flags and the
/// length from the input: for protocols whose decoders only look at a small id range, so that the
/// fuzzer spends its time inside them. Layout: flags byte (bit 0 extended, bit 1 RTR, bit 2 FD,
/// bit 3 error: each taken only when bit 7 is set as well), len (u8), data.
inline io::CanFrame readFrameOnId(ByteReader& in, std::uint32_t id, std::int64_t t_ns = 0) {
  const std::uint8_t flags = in.u8();
  const bool odd = (flags & 0x80) != 0;
  std::uint32_t can_id = id & kCanSffMask;
  if (odd && (flags & 0x01)) can_id = (id & kCanEffMask) | kCanEffFlag;
  if (odd && (flags & 0x02)) can_id |= kCanRtrFlag;
  if (odd && (flags & 0x08)) can_id = (id & kCanErrMask) | kCanErrFlag;
  const bool is_fd = odd && (flags & 0x04);
  const std::uint8_t len = in.u8();
  std::uint8_t data[64];
  in.bytes(data, std::min<std::size_t>(len, is_fd ? 64 : 8));
  std::fill(data + std::min<std::size_t>(len, is_fd ? 64 : 8), data + 64, std::uint8_t{0});
  return frameFromSocket(can_id, len, 0, std::span<const std::uint8_t, 64>(data, 64), is_fd, t_ns);
}

/// A private directory for the loaders that take a file name: made once per process under
/// $TMPDIR (default /tmp), removed at exit.
class TempDir {
 public:
  static TempDir& instance() {
    static TempDir dir;
    return dir;
  }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

  /// Writes bytes to name inside the directory with the given mode; returns the full path.
  std::string write(const std::string& name, std::string_view bytes, mode_t mode = 0600) {
    const std::filesystem::path p = path_ / name;
    {
      std::ofstream out(p, std::ios::binary | std::ios::trunc);
      out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
      if (!out) {
        std::fprintf(stderr, "fuzz: cannot write %s\n", p.c_str());
        std::abort();
      }
    }
    ::chmod(p.c_str(), mode);
    return p.string();
  }

  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

 private:
  TempDir() {
    const char* tmp = std::getenv("TMPDIR");
    std::string templ = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/dockhil-fuzz.XXXXXX";
    if (::mkdtemp(templ.data()) == nullptr) {
      std::perror("fuzz: mkdtemp");
      std::abort();
    }
    path_ = templ;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }

  std::filesystem::path path_;
};

}  // namespace dockhil::fuzz
