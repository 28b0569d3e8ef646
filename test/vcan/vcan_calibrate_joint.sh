#!/usr/bin/env bash
# Joint calibration over CAN (issue 9, item 3): `dockhil calibrate --case ... --backend can` against
# one dockhil-vrig given the same case (`--case contact.stiffness_N_per_m=5e4`, a spring the rig
# has, the configuration's being case 0). Each session asks the rig for its case by the
# fingerprint of the case's rig-side parameters; the rig mounts it and confirms. Every printed
# evaluation (delay, S(s), per case e_r / e_f) must equal the in-process joint calibration's
# (the plant model in this process: an independent second path) to the printed digits (±1 in
# the last). Then a rig without the case: the master stops at the first session that needs it
# (exit 4, naming the case) instead of running it on the wrong spring.
# Usage: vcan_calibrate_joint.sh DOCKHIL DOCKHIL_VRIG. Exit 77 (skipped) without vcan.
set -u
DOCKHIL=$1
VRIG=$2
CASE=contact.stiffness_N_per_m=5e4
# 0.9 s: the contacts (0.5 .. 0.67 s at 5e4 N/m) and the rebound windows. Start 0.5 ms long (not
# met), one LM step without kp: 2 + 3 x 2 + 2 runs.
ARGS=(--set compensation.transport_delay_s=0.0035 --set scenario.duration_s=0.9 --iterations 1 --no-kp --case "$CASE")
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
vcan_init vcan_calibrate_joint
vcan_with_rig "$VRIG" "$tmp/rig.out" --case "$CASE" -- \
  "$DOCKHIL" calibrate "${ARGS[@]}" --backend can --out "$tmp/can.yaml" >"$tmp/can.out" 2>&1
rc=$?
cat "$tmp/can.out"
if [ "$rc" -le 1 ]; then ok "calibrate --case --backend can: ran (exit $rc)"; else
  bad "calibrate --case --backend can exit $rc"; tail -20 "$tmp/rig.out"; fi
if grep -q "running case 1: $CASE" "$tmp/rig.out" && grep -q "running case 0 (the configuration)" "$tmp/rig.out"; then
  ok "the rig switched between its cases on the master's request"; else bad "no case switch on the rig"; tail -20 "$tmp/rig.out"; fi
"$DOCKHIL" calibrate "${ARGS[@]}" --out "$tmp/local.yaml" >"$tmp/local.out" 2>&1
[ "$?" -le 1 ] || bad "in-process calibrate"
if /usr/bin/python3 - "$tmp/can.out" "$tmp/local.out" <<'PY'; then ok "CAN evaluations equal the in-process ones"; else bad "CAN evaluations differ"; fi
import re, sys
row = re.compile(r"^\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+((?:\s*[\d.]+/[\d.]+)+)\s*$")
def runs(path):
    out = []
    for m in map(row.match, open(path)):
        if m:
            pairs = [float(x) for p in m.group(6).split() for x in p.split("/")]
            out.append([float(x) for x in m.groups()[:5]] + pairs)
    return out
can, loc = runs(sys.argv[1]), runs(sys.argv[2])
if len(can) < 2 or len(can) != len(loc):
    print(f"evaluations: can {len(can)}, in process {len(loc)}"); sys.exit(1)
bad = 0
tol = [0, 2e-4, 2e-4, 2e-5, 2e-5] + [2e-3] * 4
for a, b in zip(can, loc):
    for i, (x, y) in enumerate(zip(a, b)):
        if abs(x - y) > tol[i] + 1e-12:
            print(f"evaluation {int(a[0])} column {i}: can {x} vs in process {y}"); bad = 1
sys.exit(bad)
PY
# --repeats over CAN (issue 9, calibrating under noise): against dockhil-vrig --case --session-seeds
# the n-th session of the process (over both cases) runs on its case's sensor.seed + n, as the
# in-process joint search's n-th run: every evaluation's per-case means and standard errors equal
# the in-process ones to the printed digits, and the repeats differ (a standard error > 0). Targets
# of 100 % end the search at its first evaluation: 2 cases x 2 repeats = 4 sessions, the second
# case's on a rig mounted after two sessions of the first (seeds + 2, + 3).
RARGS=("${ARGS[@]}" --repeats 2 --target-er 100 --target-ef 100)
vcan_with_rig "$VRIG" "$tmp/rig_r.out" --case "$CASE" --session-seeds -- \
  "$DOCKHIL" calibrate "${RARGS[@]}" --backend can --out "$tmp/can_r.yaml" >"$tmp/can_r.out" 2>&1
rc=$?
cat "$tmp/can_r.out"
[ "$rc" -le 1 ] || bad "calibrate --case --repeats 2 --backend can exit $rc"
"$DOCKHIL" calibrate "${RARGS[@]}" --out "$tmp/local_r.yaml" >"$tmp/local_r.out" 2>&1
[ "$?" -le 1 ] || bad "in-process calibrate --repeats 2"
if /usr/bin/python3 - "$tmp/can_r.out" "$tmp/local_r.out" <<'PY'; then ok "CAN repeats equal the in-process repeats (joint)"; else
import re, sys
f = r"([\d.]+)"
row = re.compile(r"^\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+((?:\s*[\d.]+\+-[\d.]+/[\d.]+\+-[\d.]+)+)\s*$")
def runs(path):
    out = []
    for m in map(row.match, open(path)):
        if m:
            vals = [float(x) for x in re.findall(r"[\d.]+", m.group(6))]
            out.append([float(x) for x in m.groups()[:5]] + vals)
    return out
can, loc = runs(sys.argv[1]), runs(sys.argv[2])
if len(can) < 1 or len(can) != len(loc):
    print(f"evaluations: can {len(can)}, in process {len(loc)}"); sys.exit(1)
bad = 0
tol = [0, 2e-4, 2e-4, 2e-5, 2e-5] + [2e-3] * 8
for a, b in zip(can, loc):
    if not a[6] > 0.0:
        print(f"evaluation {int(a[0])}: standard error 0 over CAN: the sessions ran on one noise"); bad = 1
    for i, (x, y) in enumerate(zip(a, b)):
        if abs(x - y) > tol[i] + 1e-12:
            print(f"evaluation {int(a[0])} column {i}: can {x} vs in process {y}"); bad = 1
sys.exit(bad)
PY
  bad "CAN repeats differ (joint)"; cat "$tmp/local_r.out"; tail -20 "$tmp/rig_r.out"; fi
# A rig without the case: refused at the session that needs it, before any SYNC.
out=$(vcan_with_rig "$VRIG" "$tmp/rig2.out" -- "$DOCKHIL" calibrate "${ARGS[@]}" --backend can --connect-timeout 5 \
  --out "$tmp/x.yaml" 2>&1)
rc=$?
if [ "$rc" -eq 4 ] && grep -q "the rig has no case matching '$CASE'" <<<"$out"; then ok "rig without the case: exit 4, named"; else
  bad "rig without the case: exit $rc: $out"; fi
echo "vcan_calibrate_joint: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
