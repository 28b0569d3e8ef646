#!/usr/bin/python3
"""tools/log_check.py against logs written by the real Publisher (write_telemetry_log): the
complete log passes with the publisher's own message counts; a copy with one message removed
(in the middle of a channel, or its first one) fails with exactly that seq missing; compared as a
"UDP" log, the removed message is reported as missed by the listener; a truncated or damaged
complete log fails; a missing log is a usage error.

    test_log_check.py WRITE_TELEMETRY_LOG LOG_CHECK_PY TYPES_DIR
"""
import json
import os
import subprocess
import sys
import tempfile

failures = []


def expect(cond, what):
    if not cond:
        failures.append(what)
        print(f"FAIL: {what}", file=sys.stderr)


def run_check(log_check, types, *args):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    p = subprocess.run([sys.executable, log_check, *args, "--types", types, "--json", out],
                       capture_output=True, text=True)
    print(p.stdout, end="")
    print(p.stderr, end="", file=sys.stderr)
    with open(out) as f:
        report = json.load(f)
    os.unlink(out)
    return p.returncode, report, p.stdout


def main():
    tool, log_check, types = sys.argv[1:4]
    with tempfile.TemporaryDirectory(prefix="dockhil_log_check_") as d:
        subprocess.run([tool, d], check=True)
        with open(os.path.join(d, "published.json")) as f:
            published = json.load(f)
        complete = os.path.join(d, "complete.lcmlog")

        # The complete log: every channel as the publisher counted it, seq without gaps.
        rc, r, _ = run_check(log_check, types, complete)
        expect(rc == 0, f"complete log: exit {rc}, expected 0")
        expect(r["ok"] and r["seq_layout_verified"], "complete log: ok and seq layout verified")
        expect(set(r["channels"]) == set(published), f"channels {sorted(r['channels'])} vs {sorted(published)}")
        for ch, n in published.items():
            c = r["channels"].get(ch, {})
            expect(c.get("messages") == n, f"{ch}: {c.get('messages')} messages, publisher says {n}")
            expect(c.get("gaps") == 0 and c.get("first_seq") == 0 and c.get("last_seq") == n - 1,
                   f"{ch}: seq 0..{n - 1} without gaps: {c}")
        expect(published["DOCKHIL_WRENCH"] == 500, "fixture: 500 wrench messages")

        # One message removed in the middle of WRENCH: exactly seq 17 is missing there.
        rc, r, _ = run_check(log_check, types, os.path.join(d, "gap_wrench17.lcmlog"))
        expect(rc == 1, f"gap in WRENCH: exit {rc}, expected 1")
        w = r["channels"]["DOCKHIL_WRENCH"]
        expect(w["gaps"] == 1 and w["missing_seq"] == [17] and w["messages"] == 499, f"WRENCH gap: {w}")
        others = {ch: c["gaps"] for ch, c in r["channels"].items() if ch != "DOCKHIL_WRENCH"}
        expect(all(g == 0 for g in others.values()), f"no gap elsewhere: {others}")
        expect(r["totals"]["gaps"] == 1, f"total gaps {r['totals']['gaps']}")

        # The first PLATFORM message removed: a gap at the start is a gap too.
        rc, r, _ = run_check(log_check, types, os.path.join(d, "gap_first.lcmlog"))
        p = r["channels"]["DOCKHIL_PLATFORM"]
        expect(rc == 1 and p["missing_seq"] == [0] and p["first_seq"] == 1, f"PLATFORM first missing: rc {rc}, {p}")

        # The gapped copy as the listener's log: one message missed by "UDP", none extra.
        rc, r, out = run_check(log_check, types, complete, "--udp", os.path.join(d, "gap_wrench17.lcmlog"))
        expect(rc == 0, f"UDP comparison: exit {rc}, expected 0 (listener losses are not fatal)")
        for ch, c in r["channels"].items():
            missed = 1 if ch == "DOCKHIL_WRENCH" else 0
            expect(c["udp_missed"] == missed and c["udp_extra"] == 0 and c["udp_messages"] == c["messages"] - missed,
                   f"{ch}: UDP comparison {c}")
        expect(r["totals"]["udp_missed"] == 1, f"total udp_missed {r['totals']['udp_missed']}")
        expect("missed 1 of" in out, "the verdict line names the listener's losses")

        # tools/plot_log.py reads the same logs (the session plots the complete one).
        plot_log = os.path.join(os.path.dirname(log_check), "plot_log.py")
        for name, want in (("complete.lcmlog", 0), ("gap_wrench17.lcmlog", 1)):
            p = subprocess.run([sys.executable, plot_log, os.path.join(d, name), "--types", types, "--no-plots",
                                "--fail-on-gaps"], capture_output=True, text=True)
            expect(p.returncode == want, f"plot_log.py {name}: exit {p.returncode}, expected {want}: {p.stderr}")

        # A truncated complete log (the writer died mid-event) is not complete.
        with open(complete, "rb") as f:
            blob = f.read()
        cut = os.path.join(d, "cut.lcmlog")
        with open(cut, "wb") as f:
            f.write(blob[:-5])
        rc, r, _ = run_check(log_check, types, cut)
        expect(rc == 1 and any("truncated" in p for p in r["problems"]), f"truncated: rc {rc}, {r['problems']}")

        # Damage in the middle: bytes without a sync word.
        bad = os.path.join(d, "bad.lcmlog")
        with open(bad, "wb") as f:
            f.write(blob[:100] + b"\x00" * 7 + blob[100:])
        rc, r, _ = run_check(log_check, types, bad)
        expect(rc == 1 and any("sync" in p for p in r["problems"]), f"damaged: rc {rc}, {r['problems']}")

        # No such log: usage error, and the JSON says so.
        rc, r, _ = run_check(log_check, types, os.path.join(d, "nonexistent.lcmlog"))
        expect(rc == 2 and r["ok"] is False and "nonexistent" in r["error"], f"missing log: rc {rc}, {r}")

    if failures:
        print(f"test_log_check: {len(failures)} failure(s)", file=sys.stderr)
        return 1
    print("test_log_check: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
