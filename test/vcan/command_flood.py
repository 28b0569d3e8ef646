#!/usr/bin/env python3
"""Floods the daemon's command channel with forged and malformed commands during a run (the
flood case of test/vcan/daemon_faults_e2e.sh).

    command_flood.py --types DIR --key FILE --rig-id ID --out FILE [--url URL]
                     [--channel DOCKHIL_COMMAND] [--count N] [--valid] [--while-pid PID] [--go-file F]
                     [--stop-file F] [--ready-file F]

With --valid, first one validly signed `tare` (HMAC-SHA256 by Python's hmac over the canonical
bytes of lcmtypes/command_t.lcm; the daemon accepts it and ignores it while running), then its
exact bytes again as replays. Then N messages cycling through these kinds:

  bad_mac      a well-formed arm/start/stop with 32 random MAC bytes
  other_key    signed right, but with another key
  other_rig    signed with the key for another rig id
  replay       the valid message's bytes again (only with --valid)
  truncated    a signed message cut short
  len_zero     the 28-byte message with a string length of 0 (it killed LCM 1.3.1's decoder)
  len_int_min  a string length of INT32_MIN (a 2 GiB over-read in the generated decoder)
  trailing     a signed message with bytes after it
  junk         random bytes, no fingerprint

--go-file F waits (up to 2 min) for F to exist before the first message, so that the flood
starts without Python's start-up time. --stop-file F stops it once F exists (the daemon left
running, and still counts what is in flight); --while-pid PID once that process is gone (the daemon ended).
--ready-file F is written once the first message has gone out: a caller can start the daemon
into a flood already under way (nothing then depends on how fast a loaded guest starts Python). Writes
{"sent": N_total, "by_kind": {...}, "valid": 0|1} to --out when done. Pacing: one
message every --interval s (default 4 ms: 250 a second, where an operator sends one; faster
only slows the software-emulated guest down, not the daemon's command thread).
"""
import argparse
import hashlib
import hmac
import json
import os
import struct
import sys
import time

import lcm


def read_key(path):
    digits = []
    for line in open(path):
        line = line.split("#", 1)[0]
        digits.extend(c for c in line if c in "0123456789abcdefABCDEF")
    return bytes.fromhex("".join(digits))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--types", required=True)
    ap.add_argument("--key", required=True)
    ap.add_argument("--rig-id", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--url", default="udpm://239.255.76.67:7667?ttl=0")
    ap.add_argument("--channel", default="DOCKHIL_COMMAND")
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--valid", action="store_true")
    ap.add_argument("--interval", type=float, default=0.004, help="seconds between messages")
    ap.add_argument("--while-pid", type=int, help="stop early once this process is gone")
    ap.add_argument("--go-file", help="start once this file exists (Python and LCM are ready by then)")
    ap.add_argument("--stop-file", help="stop once this file exists (checked every 16 messages)")
    ap.add_argument("--ready-file", help="written once the first message has been published")
    a = ap.parse_args()
    sys.path.insert(0, a.types)
    from dockhil_lcm import command_t  # noqa: E402  (generated)

    key = read_key(a.key)
    lc = lcm.LCM(a.url)

    def signed(command, counter, k=key, rig=a.rig_id, sender="flood"):
        m = command_t()
        m.utime = int(time.time() * 1e6)
        m.counter = counter
        m.command = command
        m.sender = sender
        canon = f"dockhil-cmd-v2\n{rig}\n{a.channel}\n{command}\n{sender}\n{counter}\n{m.utime}".encode()
        mac = hmac.new(k, canon, hashlib.sha256).digest()
        m.hmac = [b - 256 if b > 127 else b for b in mac]
        return m.encode()

    by_kind = {}
    sent = 0

    def send(kind, data):
        nonlocal sent
        lc.publish(a.channel, data)
        by_kind[kind] = by_kind.get(kind, 0) + 1
        sent += 1
        if sent == 1 and a.ready_file:
            with open(a.ready_file + ".tmp", "w") as f:
                f.write("1\n")
            os.replace(a.ready_file + ".tmp", a.ready_file)
        time.sleep(a.interval)

    if a.go_file:
        for _ in range(12000):  # at most 2 minutes
            if os.path.exists(a.go_file) or (a.while_pid and not os.path.exists(f"/proc/{a.while_pid}")):
                break
            time.sleep(0.01)
    valid = None
    if a.valid:
        valid = signed("tare", 1)  # the sender "flood" is new to the daemon's state directory
        lc.publish(a.channel, valid)
    other_key = os.urandom(32)
    kinds = ["bad_mac", "other_key", "other_rig", "truncated", "len_zero", "len_int_min", "trailing", "junk"]
    if valid is not None:
        kinds.append("replay")
    for i in range(a.count):
        if i % 16 == 0 and ((a.while_pid and not os.path.exists(f"/proc/{a.while_pid}")) or
                            (a.stop_file and os.path.exists(a.stop_file))):
            break
        kind = kinds[i % len(kinds)]
        counter = 1000 + i
        if kind == "bad_mac":
            m = command_t()
            m.utime, m.counter, m.command, m.sender = int(time.time() * 1e6), counter, ("arm", "start", "stop")[i % 3], "flood"
            m.hmac = [b - 256 if b > 127 else b for b in os.urandom(32)]
            data = m.encode()
        elif kind == "other_key":
            data = signed("start", counter, k=other_key)
        elif kind == "other_rig":
            data = signed("arm", counter, rig="another-rig")
        elif kind == "truncated":
            data = signed("arm", counter)[: 8 + (i % 40)]
        elif kind == "len_zero":
            data = signed("arm", counter)[:24] + struct.pack(">i", 0)
        elif kind == "len_int_min":
            data = signed("arm", counter)[:24] + struct.pack(">i", -2**31)
        elif kind == "trailing":
            data = signed("stop", counter) + b"\0extra"
        elif kind == "junk":
            data = os.urandom(1 + i % 90)
        else:
            data = valid
        send(kind, data)
    with open(a.out, "w") as f:
        json.dump({"sent": sent, "by_kind": by_kind, "valid": 1 if valid is not None else 0}, f)


if __name__ == "__main__":
    main()
