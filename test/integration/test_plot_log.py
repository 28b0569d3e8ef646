#!/usr/bin/python3
"""tools/plot_log.py against logs written by the real Publisher (write_telemetry_log), on the
host (the vcan suite's session log is checked by tools/log_check.py there; plotting it in the
QEMU guest cost a minute of emulated matplotlib): on the complete log, every channel's message
count is the publisher's own with no seq gap, and the four plots are PNG images; on a copy with
one wrench message removed, the summary counts that gap and --fail-on-gaps exits 1 saying so
(without the flag, 0).

    test_plot_log.py WRITE_TELEMETRY_LOG PLOT_LOG_PY TYPES_DIR
"""
import json
import os
import struct
import subprocess
import sys
import tempfile

failures = []


def expect(cond, what):
    print(("PASS: " if cond else "FAIL: ") + what)
    if not cond:
        failures.append(what)


def rows(stdout):
    """The summary table: channel -> (messages, seq gaps)."""
    out = {}
    for line in stdout.splitlines():
        f = line.split()
        if len(f) >= 4 and f[0].startswith("DOCKHIL_") and f[2].isdigit() and f[3].isdigit():
            out[f[0]] = (int(f[2]), int(f[3]))
    return out


def png_size(path):
    """(width, height) from the IHDR chunk, or None when the file is not a PNG."""
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def main():
    tool, plot_log, types = sys.argv[1:4]
    env = dict(os.environ, MPLBACKEND="Agg")
    with tempfile.TemporaryDirectory(prefix="dockhil_plot_log_") as d:
        subprocess.run([tool, d], check=True)
        with open(os.path.join(d, "published.json")) as f:
            published = json.load(f)
        plots = os.path.join(d, "plots")
        p = subprocess.run([sys.executable, plot_log, os.path.join(d, "complete.lcmlog"), "--types", types, "--out", plots,
                            "--fail-on-gaps"], capture_output=True, text=True, env=env)
        print(p.stdout, end="")
        print(p.stderr, end="", file=sys.stderr)
        expect(p.returncode == 0, f"complete log: exit {p.returncode}")
        table = rows(p.stdout)
        for ch, n in published.items():
            expect(table.get(ch) == (n, 0), f"{ch}: {table.get(ch)} (messages, gaps), the publisher wrote {n}")
        for name in ("force", "displacement", "legs", "loop"):
            path = os.path.join(plots, name + ".png")
            size = png_size(path) if os.path.exists(path) else None
            expect(size is not None and size[0] > 100 and size[1] > 100, f"{name}.png is a PNG image: {size}")

        gapped = os.path.join(d, "gap_wrench17.lcmlog")
        p = subprocess.run([sys.executable, plot_log, gapped, "--types", types, "--no-plots", "--fail-on-gaps"],
                           capture_output=True, text=True, env=env)
        print(p.stdout, end="")
        expect(p.returncode == 1 and "1 messages missing according to seq" in p.stderr,
               f"gapped log with --fail-on-gaps: exit {p.returncode}, stderr {p.stderr.strip()!r}")
        table = rows(p.stdout)
        n = published["DOCKHIL_WRENCH"]
        expect(table.get("DOCKHIL_WRENCH") == (n - 1, 1), f"DOCKHIL_WRENCH: {table.get('DOCKHIL_WRENCH')}, expected ({n - 1}, 1)")
        p = subprocess.run([sys.executable, plot_log, gapped, "--types", types, "--no-plots"], capture_output=True, text=True, env=env)
        expect(p.returncode == 0, f"gapped log without --fail-on-gaps: exit {p.returncode}")
    print(f"test_plot_log: {len(failures)} failure(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
