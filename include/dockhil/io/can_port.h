#pragma once
/// @file can_port.h
/// The CAN boundary of dockhil: a small, allocation-free, non-blocking port interface that the
/// executive and the virtual rig both talk through, with two implementations — SocketCAN raw
/// sockets (real and virtual `vcan` interfaces) and an in-memory bus for unit tests.
///
/// Every method marked real-time safe neither allocates, locks nor blocks: receive() returns
/// false when nothing is pending; send() returns false (and counts a drop) when the transmit
/// queue is full (ENOBUFS/EAGAIN on SocketCAN) instead of waiting.

#include "dockhil/error.h"
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace dockhil::io {

/// One classic CAN or CAN FD frame.
struct CanFrame {
  std::uint32_t id = 0;        ///< 11-bit (or 29-bit when extended) identifier, no flag bits
  bool extended = false;
  bool rtr = false;
  bool fd = false;             ///< CAN FD frame (up to 64 data bytes)
  bool brs = false;            ///< CAN FD bit-rate switch
  bool error = false;          ///< a SocketCAN error frame (id holds the CAN_ERR_* class bits)
  std::uint8_t len = 0;        ///< data length in bytes (0..8 classic, 0..64 FD)
  std::array<std::uint8_t, 64> data{};
  std::int64_t timestamp_ns = 0;  ///< receive time (kernel timestamp when available), CLOCK_REALTIME ns
};

/// Bus conditions surfaced from error frames.
enum class CanErrorKind { kNone, kBusOff, kErrorPassive, kErrorWarning, kRestarted, kRxOverflow, kTxTimeout,
                          kProtocol, kNoAck, kOther };

/// Name of an error kind, e.g. "bus-off".
[[nodiscard]] const char* toString(CanErrorKind kind);

/// Decodes a SocketCAN error frame (frame.error == true) into its most severe condition.
[[nodiscard]] CanErrorKind decodeErrorFrame(const CanFrame& frame);

/// Counters of one port since it was opened.
struct CanStats {
  std::uint64_t rx_frames = 0;
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_dropped = 0;    ///< send() refused: queue full
  std::uint64_t error_frames = 0;
  std::uint64_t rx_overflows = 0;  ///< frames the kernel dropped before we read them (SO_RXQ_OVFL)
};

/// Thrown when a port cannot be opened or configured; the message names the interface and the
/// failing call with its errno text (e.g. "vcan0: socket(AF_CAN): Address family not supported").
class CanError : public dockhil::Error {
 public:
  using dockhil::Error::Error;
};

/// Non-blocking CAN port.
class CanPort {
 public:
  virtual ~CanPort() = default;
  /// Next pending frame (data or error frame); false when none is pending. Real-time safe.
  virtual bool receive(CanFrame& out) = 0;
  /// Queues a frame; false when the transmit queue is full (counted in tx_dropped). Real-time safe.
  virtual bool send(const CanFrame& frame) = 0;
  [[nodiscard]] virtual const CanStats& stats() const = 0;
  [[nodiscard]] virtual std::string_view name() const = 0;
};

/// Receive filter: a frame passes when (frame.id & mask) == (id & mask).
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
};

struct SocketCanOptions {
  std::vector<CanFilter> filters;  ///< empty = receive everything
  bool enable_fd = false;          ///< request CAN_RAW_FD_FRAMES (fails clearly if unsupported)
  bool receive_errors = true;      ///< subscribe to all error classes (CAN_ERR_MASK)
  bool receive_own = false;        ///< deliver our own transmitted frames back (CAN_RAW_RECV_OWN_MSGS)
  int rcvbuf_bytes = 0;            ///< 0 = kernel default
  int sndbuf_bytes = 0;
};

/// SocketCAN raw socket bound to one interface, O_NONBLOCK. Construction is not real-time safe.
class SocketCanPort final : public CanPort {
 public:
  SocketCanPort(const std::string& interface, const SocketCanOptions& options = {});
  ~SocketCanPort() override;
  SocketCanPort(const SocketCanPort&) = delete;
  SocketCanPort& operator=(const SocketCanPort&) = delete;

  bool receive(CanFrame& out) override;
  bool send(const CanFrame& frame) override;
  [[nodiscard]] const CanStats& stats() const override { return stats_; }
  [[nodiscard]] std::string_view name() const override { return name_; }
  [[nodiscard]] int fd() const { return fd_; }
  /// True when the kernel accepted CAN FD frames on this socket.
  [[nodiscard]] bool fdEnabled() const { return fd_enabled_; }

  /// Whether this kernel supports AF_CAN at all (false on hosts built without CONFIG_CAN).
  static bool kernelSupportsCan();

 private:
  std::string name_;
  int fd_ = -1;
  bool fd_enabled_ = false;
  CanStats stats_;
};

/// An in-memory CAN bus for unit tests: every frame sent on one of its ports is delivered to
/// every other port (and to the sender too when that port asked for its own frames). Fixed
/// capacity per port; single-threaded; allocation-free after construction.
class MemoryCanBus {
 public:
  explicit MemoryCanBus(std::size_t queue_capacity = 4096);
  ~MemoryCanBus();
  MemoryCanBus(const MemoryCanBus&) = delete;
  MemoryCanBus& operator=(const MemoryCanBus&) = delete;

  /// Creates a port attached to this bus (not real-time safe). The bus owns it.
  CanPort& addPort(const std::string& name, bool receive_own = false);
  /// Injects a frame as if it came from an external node (tests: malformed frames, error frames).
  void inject(const CanFrame& frame);
  /// Timestamp given to frames sent from now on (tests step time explicitly).
  void setTime(std::int64_t t_ns) { now_ns_ = t_ns; }

 private:
  class Port;
  friend class Port;
  void deliver(const Port* from, const CanFrame& frame);

  std::size_t capacity_;
  std::int64_t now_ns_ = 0;
  std::vector<Port*> ports_;
};

/// Bytes helpers for protocol code (little-endian CANopen, big-endian sensor protocols).
inline void putU16Le(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v & 0xFF);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void putI32Le(std::uint8_t* p, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((u >> (8 * i)) & 0xFF);
}
inline void putU32Le(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF);
}
inline std::uint16_t getU16Le(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t getU32Le(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
inline std::int32_t getI32Le(const std::uint8_t* p) { return static_cast<std::int32_t>(getU32Le(p)); }
inline std::int16_t getI16Be(const std::uint8_t* p) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>((p[0] << 8) | p[1]));
}
inline void putI16Be(std::uint8_t* p, std::int16_t v) {
  const auto u = static_cast<std::uint16_t>(v);
  p[0] = static_cast<std::uint8_t>(u >> 8);
  p[1] = static_cast<std::uint8_t>(u & 0xFF);
}

}  // namespace dockhil::io
