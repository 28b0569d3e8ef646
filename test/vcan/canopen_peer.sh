#!/usr/bin/env bash
# A third-party CANopen stack (python-canopen, PyPI `canopen`) on the bus with dockhil, over vcan:
#   1. conformance: python-canopen as master checks drive 1 of dockhil-vrig (free clock) —
#      canopen_conformance.py (SDO expedited/segmented, aborts, NMT, heartbeat, EMCY 0x8240,
#      BaseNode402 states, CSP over PDOs);
#   2. peer: a python-canopen LocalNode with a small CiA 402 responder (canopen_peer_drive.py) is
#      leg 1 of a whole dockhild session in free clock, configured from its EDS
#      (can.drives[0].eds), while dockhil-vrig --nodes 2-6 emulates the other five; the session
#      (a free flight, no contact: see SETS) must end in done (exit 0) with the peer enabled and
#      moved by the master, and no contact.
# Usage: canopen_peer.sh DOCKHILD DOCKHIL_VRIG PYTHON
# Exit 77 (skipped) when there is no vcan0 and we are not inside tools/with-vcan.sh.
set -u
DOCKHILD=$1
VRIG=$2
PY=$3
CFG=config/validation.yaml
EDS=$PWD/config/dockhil_emulated_drive.eds

. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
vcan_init canopen_peer

# Wall-clock settings for devices on wall-clock time (a Python drive in a QEMU guest): the
# master's timeouts in seconds, slower heartbeats, a 100 Hz loop (the guest cannot hold 1 kHz in
# free clock beside the virtual rig's 10 kHz plant; the compensator's target frequency below
# 0.4 x Nyquist with it), overruns counted but not a fault, and no SCHED_FIFO: a loop that overruns all the
# time would starve the Python drive and the virtual rig of the guest's CPU.
# No contact: the passive port starts 5 mm away and opening at 10 mm/s, so the session is a free
# flight the master follows through every state with leg 1 moving (about 20 mm). The session's
# purpose is interoperability; a contact closed by a loop the emulated guest stalls for tens of ms
# at a time is unstable (here: 37 overruns, compute p99 78 ms, R 9.3, the drives' following
# error), and the contact over CAN is checked in lockstep by daemon_e2e, vcan_executables and
# vcan_scenarios.
drives="[{node_id: 1, bus: leg1, eds: $EDS, screw_lead_m: 0.005, offset_m: 0.0, sign: 1}"
for n in 2 3 4 5 6; do drives+=", {node_id: $n, bus: leg$n, counts_per_m: 1.0e7, offset_m: 0.0, sign: 1}"; done
drives+="]"
SETS=(--set can.clock=free --set "can.drives=$drives"
      --set "can.timeouts={bootup_s: 10, sdo_s: 2, start_s: 5, state_s: 5, tpdo_s: 3.0, operational_s: 60}"
      --set "can.heartbeat={drive_ms: 100, master_ms: 50, drive_consumer_ms: 3000, loss_factor: 30}"
      --set loop.rate_hz=100 --set compensation.target_frequency_hz=15 --set can.sensor.stale_after_periods=300
      --set executive.safety.overrun_fault_streak=100000 --set executive.realtime.priority=0
      --set "scenario.initial_twist_in_A={linear_mps: [0.0, 0.0, 0.010], angular_radps: [0.0, 0.0, 0.0]}")

# ---- 1. python-canopen as master against the emulated drive ------------------------------------
"$VRIG" --config "$CFG" --clock free --idle-exit 120 >"$tmp/vrig1.out" 2>&1 &
vpid=$!
pids+=($vpid)
wait_for "$tmp/vrig1.out" "powered on" 30 || bad "dockhil-vrig did not start: $(cat "$tmp/vrig1.out")"
t0=$(date +%s)
"$PY" test/vcan/canopen_conformance.py "$EDS" vcan0 1 >"$tmp/conformance.out" 2>&1
rc=$?
kill "$vpid" 2>/dev/null
wait "$vpid" 2>/dev/null
cat "$tmp/conformance.out"
n_pass=$(grep -c '^PASS' "$tmp/conformance.out")
if [ "$rc" -eq 0 ] && [ "$n_pass" -ge 25 ]; then
  ok "python-canopen conformance: $n_pass checks ($(( $(date +%s) - t0 )) s)"
else
  bad "python-canopen conformance (exit $rc, $n_pass checks passed)"
fi

# ---- 2. a python-canopen LocalNode as leg 1 of a dockhild session ------------------------------
# Leg 1's length at the start pose, in counts: what dockhil-vrig's drive 1 reports (0x6064) when
# it emulates all six, read by an SDO upload of python-canopen.
"$VRIG" --config "$CFG" "${SETS[@]}" --idle-exit 120 >"$tmp/vrig2.out" 2>&1 &
vpid=$!
wait_for "$tmp/vrig2.out" "powered on" 30 || bad "dockhil-vrig did not start: $(cat "$tmp/vrig2.out")"
start=$("$PY" - "$EDS" <<'EOF'
import sys, canopen
net = canopen.Network(); net.connect(channel="vcan0", interface="socketcan")
node = net.add_node(1, sys.argv[1]); node.sdo.RESPONSE_TIMEOUT = 2.0
print(node.sdo[0x6064].raw); net.disconnect()
EOF
)
kill "$vpid" 2>/dev/null
wait "$vpid" 2>/dev/null
echo "leg 1 at the start pose: $start counts"
t0=$(date +%s)
"$VRIG" --config "$CFG" "${SETS[@]}" --nodes 2-6 --idle-exit 120 >"$tmp/vrig.out" 2>&1 &
vpid=$!
pids+=($vpid)
wait_for "$tmp/vrig.out" "powered on" 30 || bad "dockhil-vrig --nodes 2-6 did not start"
"$PY" test/vcan/canopen_peer_drive.py "$EDS" vcan0 1 "${start:-0}" 90 "$tmp/peer.json" >"$tmp/peer.out" 2>&1 &
ppid=$!
pids+=($ppid)
wait_for "$tmp/peer.out" "canopen_peer_drive: up" 30 || bad "the python-canopen drive did not start"
# Bounded in wall time too (a starved guest): SIGTERM = safe stop, then KILL.
timeout -k 10 240 "$DOCKHILD" --config "$CFG" "${SETS[@]}" --set 'executive.telemetry.url=""' --exit-on-fault --max-time 60 \
  --summary "$tmp/session.json" >"$tmp/daemon.out" 2>&1
rc=$?
kill "$ppid" 2>/dev/null
wait "$ppid" 2>/dev/null
kill "$vpid" 2>/dev/null
wait "$vpid" 2>/dev/null
cat "$tmp/vrig.out" "$tmp/daemon.out" "$tmp/peer.out"
if "$PY" - "$tmp/session.json" "$tmp/peer.json" "$rc" "$start" <<'EOF'
import json, sys
s, p, rc, start = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), int(sys.argv[3]), int(sys.argv[4])
fails = 0
def check(cond, what):
    global fails
    print(("PASS: " if cond else "FAIL: ") + what)
    fails += 0 if cond else 1
check(rc == 0 and s["final_state"] == "done", f"session: exit {rc}, final state {s['final_state']}")
check(s["states_visited"][-1] == "done" and "running" in s["states_visited"], f"session: states {s['states_visited']}")
check(s["peak_force_norm_N"] < 2.0 and not s["contact"]["ok"],
      f"session: a free flight, no contact (peak |F| {s['peak_force_norm_N']:.3f} N, contact metrics: {s['contact']['error']!r})")
check(p["enabled"] and p["syncs"] > 100 and p["tpdos"] == p["syncs"], f"peer: enabled, {p['syncs']} SYNCs, {p['tpdos']} TPDOs")
check(p["mode"] == 8 and p["interpolation"] == [1, -2] and p["heartbeat_ms"] == 100 and p["consumer"] == (127 << 16 | 3000),
      f"peer: configured by the master: mode {p['mode']}, 0x60C2 {p['interpolation']}, 0x1017 {p['heartbeat_ms']} ms, "
      f"0x1016:01 0x{p['consumer']:08X}")
check(p["max_target"] - p["min_target"] > 1000, f"peer: the master moved leg 1 ({p['min_target']}..{p['max_target']} counts, start {start})")
sys.exit(1 if fails else 0)
EOF
then ok "python-canopen LocalNode as leg 1 of a dockhild session ($(( $(date +%s) - t0 )) s)"
else bad "python-canopen LocalNode as leg 1 of a dockhild session"
fi

echo "canopen_peer: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
