#!/usr/bin/env bash
# dockhil calibrate over CAN (issue 9, item 3): one dockhil-vrig process, `dockhil calibrate
# --backend can` from a transport delay 0.5 ms short with a 2-run bound: each run is a new
# master session on the same rig (which restarts at the start pose on the master's boot-up).
# Every run's delay, kp, R, e_r and e_f must equal the in-process calibrate's (an independent
# second path through the same physics: the plant model in this process, not emulated drives
# behind six buses) to the printed digits (R to 2e-6, the rest to 2e-4 of their units); without
# the restart the second session starts from where the first left the platform and its R is off
# by ~3e-4. The same with --repeats 2 against dockhil-vrig --session-seeds; without the flag the
# repeats are bit-identical and calibrate stops with exit 4 naming it. Then a rig that does not
# answer is exit 4, naming the run.
# Usage: vcan_calibrate.sh DOCKHIL DOCKHIL_VRIG. Exit 77 (skipped) without vcan.
set -u
DOCKHIL=$1
VRIG=$2
# scenario.duration_s 0.9: the contact (0.5 .. 0.62 s) and the rebound windows, as the 2 s of
# the reference (the same figures in process), in fewer lockstep rounds.
ARGS=(--set compensation.transport_delay_s=0.0035 --set scenario.duration_s=0.9 --iterations 2)
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
vcan_init vcan_calibrate
vcan_with_rig "$VRIG" "$tmp/rig.out" -- "$DOCKHIL" calibrate "${ARGS[@]}" --backend can --out "$tmp/can.yaml" >"$tmp/can.out" 2>&1
rc=$?
cat "$tmp/can.out"
if [ "$rc" -eq 0 ]; then ok "calibrate --backend can: targets met"; else
  bad "calibrate --backend can exit $rc"; cat "$tmp/rig.out"; fi
if [ "$(grep -c 'new master session' "$tmp/rig.out")" -eq 1 ]; then ok "one rig restart for the second session"; else
  bad "rig restarts: $(grep -c 'new master session' "$tmp/rig.out") (want 1)"; cat "$tmp/rig.out"; fi
"$DOCKHIL" calibrate "${ARGS[@]}" --out "$tmp/local.yaml" >"$tmp/local.out" 2>&1 || bad "in-process calibrate"
if /usr/bin/python3 - "$tmp/can.out" "$tmp/local.out" <<'PY'; then ok "CAN runs equal the in-process runs"; else bad "CAN runs differ"; fi
import re, sys
row = re.compile(r"^\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s*$")
def runs(path):
    return [tuple(float(x) for x in m.groups()) for m in map(row.match, open(path)) if m]
can, loc = runs(sys.argv[1]), runs(sys.argv[2])
if len(can) != 2 or len(loc) != 2:
    print(f"want 2 runs each: can {can}, in process {loc}"); sys.exit(1)
bad = 0
for a, b in zip(can, loc):
    for name, x, y, tol in zip(("run", "delay ms", "kp", "R", "e_r %", "e_f %"), a, b, (0, 2e-4, 2e-5, 2e-6, 2e-4, 2e-4)):
        if abs(x - y) > tol:
            print(f"run {int(a[0])} {name}: can {x} vs in process {y}"); bad = 1
sys.exit(bad)
PY
# --repeats over CAN (issue 9, calibrating under noise): against dockhil-vrig --session-seeds the
# n-th session's F/T noise is on sensor.seed + n, as the in-process search's n-th run: two
# iterations of two repeats (four sessions), each iteration's mean R, its standard error, e_r and
# e_f equal the in-process calibrate's to the printed digits, and the repeats differ (a standard
# error > 0; one noise for every session would give 0).
RARGS=("${ARGS[@]}" --repeats 2)
vcan_with_rig "$VRIG" "$tmp/rig_r.out" --session-seeds -- \
  "$DOCKHIL" calibrate "${RARGS[@]}" --backend can --out "$tmp/can_r.yaml" >"$tmp/can_r.out" 2>&1
cat "$tmp/can_r.out"
"$DOCKHIL" calibrate "${RARGS[@]}" --out "$tmp/local_r.yaml" >"$tmp/local_r.out" 2>&1
if /usr/bin/python3 - "$tmp/can_r.out" "$tmp/local_r.out" <<'PY'; then ok "CAN repeats equal the in-process repeats"; else
import re, sys
f = r"([\d.]+)"
row = re.compile(rf"^\s+(\d+)\s+{f}\s+{f}\s+{f}\s+{f}\s+{f} \+- {f}\s+{f} \+- {f}\s*$")
def runs(path):
    return [tuple(float(x) for x in m.groups()) for m in map(row.match, open(path)) if m]
can, loc = runs(sys.argv[1]), runs(sys.argv[2])
if len(can) != 2 or len(loc) != 2:
    print(f"want 2 iterations each: can {can}, in process {loc}"); sys.exit(1)
bad = 0
names = ("it", "delay ms", "kp", "mean R", "se R", "e_r %", "se %", "e_f %", "se %")
for a, b in zip(can, loc):
    if not a[4] > 0.0:
        print(f"iteration {int(a[0])}: standard error 0 over CAN: the sessions ran on one noise"); bad = 1
    for name, x, y, tol in zip(names, a, b, (0, 2e-4, 2e-5, 2e-6, 2e-6, 2e-4, 2e-4, 2e-4, 2e-4)):
        if abs(x - y) > tol:
            print(f"iteration {int(a[0])} {name}: can {x} vs in process {y}"); bad = 1
sys.exit(bad)
PY
  bad "CAN repeats differ"; cat "$tmp/local_r.out" "$tmp/rig_r.out"; fi
# The same against a rig without --session-seeds: every session on one noise, the two repeats
# bit-identical although the configuration records F/T noise (0.02 N): a standard error of 0 would
# be a precision the search does not have, so calibrate stops at the first iteration, exit 4,
# naming the fix, and writes nothing.
vcan_with_rig "$VRIG" "$tmp/rig_same.out" -- \
  "$DOCKHIL" calibrate "${RARGS[@]}" --backend can --out "$tmp/can_same.yaml" >"$tmp/can_same.out" 2>&1
rc=$?
if [ "$rc" -eq 4 ] && grep -q "bit-identical" "$tmp/can_same.out" && grep -q -- "--session-seeds" "$tmp/can_same.out" &&
  [ ! -e "$tmp/can_same.yaml" ]; then ok "identical repeats over CAN: exit 4 naming --session-seeds"; else
  bad "identical repeats over CAN: exit $rc"; cat "$tmp/can_same.out"; fi
out=$("$DOCKHIL" calibrate "${ARGS[@]}" --backend can --connect-timeout 1 --out "$tmp/x.yaml" 2>&1)
rc=$?
if [ "$rc" -eq 4 ] && grep -q "run 1: no lockstep acknowledgement" <<<"$out"; then ok "no rig: exit 4"; else
  bad "no rig: exit $rc: $out"; fi
echo "vcan_calibrate: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
