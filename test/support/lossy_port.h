#pragma once
// Test support: a CanPort in front of another one that loses chosen outgoing frames on their way
// to the bus. Tests use it to take a node's frames off the bus from the outside (e.g. the
// master's heartbeat, to make the drives' heartbeat consumers fire) instead of a fault-injection
// hook in production code. Allocation-free; single-threaded.
#include <algorithm>
#include <array>
#include <cstdint>
#include <string_view>

#include "dockhil/io/can_port.h"

namespace dockhil::testing {

class LossyPort final : public io::CanPort {
 public:
  explicit LossyPort(io::CanPort& inner) : inner_(inner) {}

  /// While `lose` is true, data frames sent with this 11-bit id never reach the bus; send() still
  /// reports success (the sender cannot tell, as with a frame lost on the wire). Up to 8 ids.
  void loseTx(std::uint32_t id, bool lose) {
    const auto end = ids_.begin() + count_;
    const auto it = std::find(ids_.begin(), end, id);
    if (lose && it == end && count_ < static_cast<int>(ids_.size())) {
      ids_[static_cast<std::size_t>(count_++)] = id;
    } else if (!lose && it != end) {
      *it = ids_[static_cast<std::size_t>(--count_)];
    }
  }
  /// Frames lost so far.
  [[nodiscard]] std::uint64_t lost() const { return lost_; }

  bool receive(io::CanFrame& out) override { return inner_.receive(out); }
  bool send(const io::CanFrame& frame) override {
    if (losing(frame)) {
      ++lost_;
      return true;
    }
    return inner_.send(frame);
  }
  [[nodiscard]] const io::CanStats& stats() const override { return inner_.stats(); }
  [[nodiscard]] std::string_view name() const override { return inner_.name(); }

 private:
  [[nodiscard]] bool losing(const io::CanFrame& frame) const {
    const auto end = ids_.begin() + count_;
    return !frame.extended && !frame.error && std::find(ids_.begin(), end, frame.id) != end;
  }

  io::CanPort& inner_;
  std::array<std::uint32_t, 8> ids_{};
  int count_ = 0;
  std::uint64_t lost_ = 0;
};

}  // namespace dockhil::testing
