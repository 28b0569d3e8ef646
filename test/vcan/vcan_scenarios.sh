#!/usr/bin/env bash
# dockhil scenario run --backend can (issue 10): scenarios over real vcan sockets against
# `dockhil-vrig --scenario FILE` equal the in-process runs: the same capture and capture time, the
# same peak contact force, torques and buffer force (1e-9 relative: the same plant, contact and
# drive model on both rigs, lockstep), and the same end: seed 001 conditions 1 and 2 end in done
# after the executive's separating stop (brake, centring, separation along the drogue's axis,
# return home; the same peak force in the stop), seed 000 frontal on the same fault (a leg limit
# at the jaws' first contact, whose prescribed motion both rigs time from the F/T stream's start); the interference check's smallest clearance alike. docs/scenarios.md.
# Usage: vcan_scenarios.sh DOCKHIL DOCKHIL_VRIG. Exit 77 (skipped) without vcan.
# DOCKHIL_VCAN_SCENARIOS="id ..." runs other files of config/scenarios ("all": every seed file;
# the CI runs the three below, ~1 min in the guest).
set -u
DOCKHIL=$1
VRIG=$2
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
vcan_init vcan_scenarios
rig_pid=""
vcan_on_exit() { [ -n "$rig_pid" ] && kill "$rig_pid" 2>/dev/null; }
ids=${DOCKHIL_VCAN_SCENARIOS:-seed001_condition1 seed001_condition2 seed000_frontal}
[ "$ids" = all ] && ids=$(cd config/scenarios && ls seed*.yaml | sed 's/\.yaml$//')
for id in $ids; do
  f=config/scenarios/$id.yaml
  "$VRIG" --scenario "$f" --idle-exit 10 --quiet >"$tmp/$id.rig.out" 2>&1 &
  rig_pid=$!
  "$DOCKHIL" scenario run "$f" --backend can --connect-timeout 20 --no-series --json "$tmp/$id.can.json" >"$tmp/$id.can.out" 2>&1
  rc_can=$?
  kill "$rig_pid" 2>/dev/null
  wait "$rig_pid" 2>/dev/null
  rig_pid=""
  "$DOCKHIL" scenario run "$f" --no-series --json "$tmp/$id.local.json" >"$tmp/$id.local.out" 2>&1
  rc_local=$?
  cat "$tmp/$id.can.out"
  # Seed 001: captured and an orderly end, exit 0; seed 000: the fault at the first contact, exit 4.
  want=0; case $id in seed000_*) want=4 ;; esac
  if [ "$rc_can" -eq "$want" ] && [ "$rc_local" -eq "$want" ]; then ok "$id: exit $want both ways"; else
    bad "$id: exit $rc_can over CAN, $rc_local in process (want $want)"; cat "$tmp/$id.rig.out" "$tmp/$id.local.out"; fi
  if /usr/bin/python3 - "$tmp/$id.can.json" "$tmp/$id.local.json" "$f" <<'PY'; then ok "$id: CAN run equals the in-process run"; else bad "$id: CAN run differs"; fi
import json, re, sys
can, loc = (json.load(open(p))[0] for p in sys.argv[1:3])
bad = 0
# The scenario's own interference check: its smallest clearance and parts alike both ways.
has_check = re.search(r"^interference:", open(sys.argv[3]).read(), re.M) is not None
if has_check and can.get("min_clearance_parts") != loc.get("min_clearance_parts"):
    print("clearance parts", can.get("min_clearance_parts"), loc.get("min_clearance_parts")); bad = 1
if can["backend"] != "can" or loc["backend"] != "inprocess":
    print("backends", can["backend"], loc["backend"]); bad = 1
if can["captured"] != loc["captured"]:
    print("captured", can["captured"], loc["captured"]); bad = 1
if loc["captured"] and (can.get("capture_time_s") is None or abs(can["capture_time_s"] - loc["capture_time_s"]) > 1e-9):
    print("capture time", can.get("capture_time_s"), loc.get("capture_time_s")); bad = 1
for k in ("peak_contact_force_N", "peak_contact_force_whole_run_N", "peak_lateral_force_N", "peak_axial_force_N", "peak_buffer_force_N",
          "peak_contact_torque_Nm", "peak_torque_about_port_Nm", "peak_buffer_torque_Nm", "min_clearance_m"):
    if k == "min_clearance_m" and not has_check:
        continue
    a, b = can["quantities"].get(k), loc["quantities"].get(k)
    if a is None or b is None:
        print(f"{k}: missing (can {a!r}, in process {b!r})"); bad = 1; continue
    if abs(a - b) > 1e-9 * max(abs(b), 1.0):
        print(f"{k}: can {a!r} vs in process {b!r}"); bad = 1
# The same end: no fault and done after the same stop (seed 001), or the same fault: its cause
# and (for a leg) the leg and the value (seed 000).
if loc["scenario"].startswith("seed001"):
    for r in (can, loc):
        if r["failure"] or r["final_state"] != "done" or not r["passed"]:
            print(r["backend"], "did not end in order:", r["failure"], r["final_state"]); bad = 1
    for k in ("peak_stop_force_N", "peak_stop_torque_Nm", "peak_home_force_N"):
        a, b = can["quantities"].get(k), loc["quantities"].get(k)
        if a is None or b is None or abs(a - b) > 1e-9 * max(abs(b), 1.0):
            print(f"{k}: can {a!r} vs in process {b!r}"); bad = 1
else:
    cause = lambda r: re.match(r"[a-z_]+(: leg \d+ at -?[0-9.]+)?", r["failure"]).group(0)
    if not (can["rig_fault"] or can["failure"]) or cause(can) != cause(loc):
        print("faults:", can["failure"], "/", loc["failure"]); bad = 1
sys.exit(bad)
PY
done
echo "vcan_scenarios: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
