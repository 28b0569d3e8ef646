// A small bridge for test_command_wire.py, which checks dockhil's command wire format and MAC
// against lcm-gen's Python types and Python's hmac module (code that is not dockhil's):
//   command_wire_tool decode KEYFILE RIG_ID CHANNEL   hex frames on stdin, one per line; one JSON
//                                                     line per frame on stdout: what decodeCommand()
//                                                     and one CommandVerifier (in memory) say
//   command_wire_tool sign KEYFILE RIG_ID CHANNEL COMMAND SENDER COUNTER UTIME
//                                                     the frame as dockhil command builds it, in hex
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "dockhil/exec/command_auth.h"
#include "dockhil/exec/command_wire.h"

namespace {

using namespace dockhil::exec;

std::string hex(const void* data, std::size_t n) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s;
  const auto* p = static_cast<const std::uint8_t*>(data);
  for (std::size_t i = 0; i < n; ++i) {
    s += kDigits[p[i] >> 4];
    s += kDigits[p[i] & 0xF];
  }
  return s;
}

bool unhex(const std::string& text, std::vector<std::uint8_t>& out) {
  auto value = [](char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  if (text.size() % 2 != 0) return false;
  out.clear();
  for (std::size_t i = 0; i < text.size(); i += 2) {
    const int hi = value(text[i]), lo = value(text[i + 1]);
    if (hi < 0 || lo < 0) return false;
    out.push_back(static_cast<std::uint8_t>(hi * 16 + lo));
  }
  return true;
}

// Details are printable ASCII (the verifier escapes message bytes); only '"' and '\' need care.
std::string jsonString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

int decode(const std::string& key_file, const std::string& rig, const std::string& channel) {
  CommandVerifierOptions o;
  o.scope = {rig, channel};
  CommandVerifier verifier(loadCommandKey(key_file), o);
  std::string line;
  std::vector<std::uint8_t> bytes;
  while (std::getline(std::cin, line)) {
    if (!unhex(line, bytes)) {
      std::fprintf(stderr, "command_wire_tool: not hex: %s\n", line.c_str());
      return 2;
    }
    CommandMessage m;
    const CommandDecodeStatus st = decodeCommand(bytes.data(), bytes.size(), m);
    if (!st.ok()) {
      const CommandVerdict v = verifier.refuse(st.reject, describe(st));
      std::cout << "{\"reject\": " << jsonString(toString(v.reject)) << ", \"detail\": " << jsonString(v.detail)
                << "}\n";
      continue;
    }
    const CommandVerdict v = verifier.verify(m, 0, 0);
    std::cout << "{\"reject\": " << jsonString(toString(v.reject)) << ", \"detail\": " << jsonString(v.detail)
              << ", \"utime\": " << m.utime << ", \"counter\": " << m.counter << ", \"command\": \""
              << hex(m.command_bytes.data(), m.command_size) << "\", \"sender\": \""
              << hex(m.sender_bytes.data(), m.sender_size) << "\", \"hmac\": \"" << hex(m.hmac.data(), m.hmac.size())
              << "\"}\n";
  }
  return 0;
}

int sign(char** a) {
  const CommandKey key = loadCommandKey(a[2]);
  CommandMessage m;
  if (!m.setText(a[5], a[6])) {
    std::fprintf(stderr, "command_wire_tool: command or sender too long\n");
    return 2;
  }
  m.counter = std::stoll(a[7]);
  m.utime = std::stoll(a[8]);
  m.hmac = signCommand(key, CommandScope{a[3], a[4]}, m.command(), m.sender(), m.counter, m.utime);
  const std::vector<std::uint8_t> bytes = encodeCommand(m);
  std::cout << hex(bytes.data(), bytes.size()) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string mode = argc > 1 ? argv[1] : "";
    if (mode == "decode" && argc == 5) return decode(argv[2], argv[3], argv[4]);
    if (mode == "sign" && argc == 9) return sign(argv);
    std::fprintf(stderr,
                 "usage: command_wire_tool decode KEYFILE RIG_ID CHANNEL < hex-lines\n"
                 "       command_wire_tool sign KEYFILE RIG_ID CHANNEL COMMAND SENDER COUNTER UTIME\n");
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "command_wire_tool: %s\n", e.what());
    return 3;
  }
}
