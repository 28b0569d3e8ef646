#!/usr/bin/python3
"""Checks the daemon's complete LCM log and compares a listener's log with it (docs/telemetry.md).

    tools/log_check.py COMPLETE [--udp LOG] [--json FILE] [--types DIR]

COMPLETE is the log the telemetry publisher writes itself (executive.telemetry.log_file): it
must hold every message of every channel, so each channel's seq must run 0, 1, ..., n-1. LOG is
what a listener on the network recorded (lcm-logger on UDP multicast), which may lose datagrams.
Per channel of the complete log this prints and writes (--json) the messages, the seq numbers
missing from the complete log ("gaps", must be 0), duplicates, and with --udp how many of the
complete log's messages the listener got and missed (and any it has that the complete log lacks).

Reads the LCM log format itself (no LCM Python bindings): each event is a 28-byte big-endian
header -- sync word 0xEDA1DA01 (u32), event number (u64), timestamp in us (u64), channel length
(u32), data length (u32) -- followed by the channel name and the data. Only the seq field is
decoded: every dockhil_lcm telemetry type begins with the 8-byte fingerprint, then int64 utime,
then int64 seq, so seq is the big-endian int64 at data bytes 16..23. With --types DIR (the
generated Python types, the folder holding dockhil_lcm/) that layout is verified: every message
whose fingerprint is a dockhil_lcm type is decoded in full and its seq compared, and types
without seq (command_t) are left out.

Exit status: 0 the complete log is whole (no gap, no duplicate, no damaged or truncated event,
at least one message); 1 it is not; 2 bad usage, an unreadable complete log or types, or a seq
layout that does not match the generated types. Lost UDP messages are reported, never fatal.
Runs with Debian's python3 alone.
"""

import argparse
import importlib
import json
import os
import struct
import sys

SYNC = 0xEDA1DA01
HEADER = struct.Struct(">IQQII")  # 28 bytes
SEQ = struct.Struct(">q")
SEQ_OFFSET = 16                   # fingerprint (8) + utime (8)
TYPE_NAMES = ("state_t", "spacecraft_state_t", "wrench_t", "platform_t", "loop_stats_t", "event_t",
              "command_t")
MAX_LISTED = 20                   # missing seq numbers listed per channel


class LogError(Exception):
    pass


class Log:
    """The events of one LCM log file: per channel the list of (seq or None, data) and what was
    wrong with the file itself."""

    def __init__(self, path):
        self.path = path
        self.channels = {}        # name -> list of data (bytes), in file order
        self.events = 0
        self.skipped_bytes = 0    # bytes without a sync word (damage)
        self.truncated = False    # the last event is cut short
        try:
            with open(path, "rb") as f:
                blob = f.read()
        except OSError as e:
            raise LogError(f"{path}: {e.strerror or e}") from e
        pos, n = 0, len(blob)
        sync_bytes = struct.pack(">I", SYNC)
        while pos < n:
            if pos + HEADER.size > n:
                self.truncated = True
                break
            sync, _number, _utime, chan_len, data_len = HEADER.unpack_from(blob, pos)
            if sync != SYNC:
                nxt = blob.find(sync_bytes, pos + 1)
                if nxt < 0:
                    self.skipped_bytes += n - pos
                    break
                self.skipped_bytes += nxt - pos
                pos = nxt
                continue
            start = pos + HEADER.size
            end = start + chan_len + data_len
            if end > n:
                self.truncated = True
                break
            channel = blob[start:start + chan_len].decode("utf-8", errors="replace")
            self.channels.setdefault(channel, []).append(blob[start + chan_len:end])
            self.events += 1
            pos = end


def load_types(types_dir):
    """Maps packed fingerprint -> generated class, for the dockhil_lcm types."""
    if not os.path.isdir(os.path.join(types_dir, "dockhil_lcm")):
        raise LogError(f"no dockhil_lcm package in {types_dir}")
    sys.path.insert(0, types_dir)
    pkg = importlib.import_module("dockhil_lcm")
    return {getattr(pkg, name)._get_packed_fingerprint(): getattr(pkg, name) for name in TYPE_NAMES}


def seq_of(data):
    if len(data) < SEQ_OFFSET + SEQ.size:
        return None
    return SEQ.unpack_from(data, SEQ_OFFSET)[0]


def verify_layout(by_fp):
    """The seq offset against the generated types: a message encoded with a known seq must show
    it at SEQ_OFFSET. Returns the classes that carry a seq."""
    with_seq = {}
    for fp, cls in by_fp.items():
        if "seq" not in cls.__slots__:
            continue
        msg = cls()
        msg.seq = 0x0123456789ABCDEF
        if seq_of(msg.encode()) != msg.seq:
            raise LogError(f"{cls.__name__}: seq is not the int64 at data byte {SEQ_OFFSET}")
        with_seq[fp] = cls
    return with_seq


def telemetry_seqs(log, with_seq, problems):
    """channel -> list of seq in file order, for the channels carrying seq. With types, every
    message is decoded in full and its seq compared with the one read at the offset."""
    out = {}
    for channel, datas in log.channels.items():
        if with_seq is not None:
            fp = datas[0][:8]
            if fp not in with_seq:
                continue  # not a telemetry type with seq (command_t, or a foreign type)
        seqs = []
        for i, data in enumerate(datas):
            s = seq_of(data)
            if with_seq is not None:
                cls = with_seq.get(data[:8])
                if cls is None:
                    problems.append(f"{channel}: message {i} is not of the channel's type")
                    continue
                try:
                    decoded = cls.decode(data).seq
                except (ValueError, struct.error) as e:
                    problems.append(f"{channel}: message {i} does not decode ({e})")
                    continue
                if decoded != s:
                    raise LogError(f"{channel}: message {i}: seq {decoded} decoded, {s} at byte {SEQ_OFFSET}")
            if s is None:
                problems.append(f"{channel}: message {i} is too short for a seq")
                continue
            seqs.append(s)
        out[channel] = seqs
    return out


def check(complete_path, udp_path=None, types_dir=None):
    """Returns (report dict, exit status)."""
    with_seq = verify_layout(load_types(types_dir)) if types_dir else None
    complete = Log(complete_path)
    problems = []
    if complete.truncated:
        problems.append("the last event is truncated")
    if complete.skipped_bytes:
        problems.append(f"{complete.skipped_bytes} bytes without a sync word")
    seqs = telemetry_seqs(complete, with_seq, problems)
    if not seqs:
        problems.append("no telemetry message")

    udp, udp_seqs, udp_error = None, {}, None
    if udp_path:
        try:
            udp = Log(udp_path)
            udp_seqs = {ch: set(v) for ch, v in telemetry_seqs(udp, with_seq, []).items()}
        except LogError as e:
            udp_error = str(e)

    channels = {}
    totals = {"messages": 0, "gaps": 0, "duplicates": 0}
    if udp is not None:
        totals.update(udp_messages=0, udp_missed=0, udp_extra=0)
    for channel in sorted(seqs):
        s = seqs[channel]
        present = set(s)
        top = max(s) if s else -1
        missing = [q for q in range(0, top + 1) if q not in present]
        ch = {
            "messages": len(s),
            "first_seq": s[0] if s else None,
            "last_seq": s[-1] if s else None,
            "gaps": len(missing),
            "missing_seq": missing[:MAX_LISTED],
            "duplicates": len(s) - len(present),
            "out_of_order": sum(1 for a, b in zip(s, s[1:]) if b < a),
        }
        if udp is not None:
            got = udp_seqs.get(channel, set())
            ch["udp_messages"] = len(got)
            ch["udp_missed"] = len(present - got)
            ch["udp_extra"] = len(got - present)
            for k in ("udp_messages", "udp_missed", "udp_extra"):
                totals[k] += ch[k]
        for k in ("messages", "gaps", "duplicates"):
            totals[k] += ch[k]
        if ch["gaps"]:
            problems.append(f"{channel}: {ch['gaps']} seq numbers missing, e.g. {missing[:5]}")
        if ch["duplicates"]:
            problems.append(f"{channel}: {ch['duplicates']} duplicate seq numbers")
        if ch["out_of_order"]:
            problems.append(f"{channel}: seq goes backwards {ch['out_of_order']} times")
        channels[channel] = ch

    report = {
        "complete_log": complete_path,
        "udp_log": udp_path,
        "ok": not problems,
        "problems": problems,
        "seq_layout_verified": with_seq is not None,
        "channels": channels,
        "totals": totals,
    }
    if udp_path:
        report["udp_log_error"] = udp_error
        if udp is not None:
            report["udp_other_channels"] = {ch: len(v) for ch, v in sorted(udp.channels.items()) if ch not in seqs}
            report["udp_truncated"] = udp.truncated
    return report, (0 if not problems else 1)


def print_report(r, out=sys.stdout):
    udp = r["udp_log"] is not None and r.get("udp_log_error") is None
    head = f"log_check: {r['complete_log']} (complete)"
    if r["udp_log"]:
        head += f" vs {r['udp_log']} (UDP listener)"
    print(head, file=out)
    cols = f"  {'channel':<24} {'messages':>9} {'seq gaps':>9} {'dupl.':>6}"
    if udp:
        cols += f" {'udp got':>9} {'udp missed':>10} {'udp extra':>9}"
    print(cols, file=out)
    rows = list(r["channels"].items()) + [("total", r["totals"])]
    for name, ch in rows:
        line = f"  {name:<24} {ch['messages']:>9} {ch['gaps']:>9} {ch['duplicates']:>6}"
        if udp:
            line += f" {ch['udp_messages']:>9} {ch['udp_missed']:>10} {ch['udp_extra']:>9}"
        print(line, file=out)
    if r.get("udp_log_error"):
        print(f"log_check: UDP log not compared: {r['udp_log_error']}", file=out)
    for p in r["problems"]:
        print(f"log_check: PROBLEM: {p}", file=out)
    t = r["totals"]
    verdict = "complete log OK (no seq gap)" if r["ok"] else "complete log NOT complete"
    if udp and t["messages"]:
        verdict += (f"; the UDP listener missed {t['udp_missed']} of {t['messages']} messages "
                    f"({100.0 * t['udp_missed'] / t['messages']:.2f} %)")
    print(f"log_check: {verdict}", file=out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("complete", help="the publisher's own log (executive.telemetry.log_file)")
    ap.add_argument("--udp", help="a listener's log to compare (lcm-logger on UDP)")
    ap.add_argument("--json", help="write the report as JSON to this file")
    ap.add_argument("--types", help="generated Python types (folder holding dockhil_lcm/): verify the seq layout")
    args = ap.parse_args(argv)
    try:
        report, status = check(args.complete, args.udp, args.types)
    except (LogError, ImportError, AttributeError) as e:
        print(f"log_check: {e}", file=sys.stderr)
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"complete_log": args.complete, "udp_log": args.udp, "ok": False,
                           "error": str(e)}, f, indent=1)
        return 2
    print_report(report)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)
            f.write("\n")
    return status


if __name__ == "__main__":
    sys.exit(main())
