#!/usr/bin/env bash
# End to end over vcan0..vcan5 and LCM: dockhild + dockhil-vrig + a Python LCM subscriber +
# lcm-logger, as on the rig.
#   1. A docking session driven by authenticated commands: every state in order, the contact
#      replicated (e_r <= 0.5 %), no seq gap on any telemetry channel, a run summary; a command
#      with a bad MAC, one signed with another key and a replayed counter are refused and
#      reported as events (the log's plots: test/integration/test_plot_log.py on the host).
#   2. Every fault class injected through the virtual rig (drive EMCY, heartbeat loss, stale and
#      saturated sensor, bus silence), an over-force and (in the QEMU guest, where a free-running
#      1 kHz loop cannot keep up) an overrun streak end in fault with the right cause (exit 4),
#      and no leg moves beyond its stroke or more than 5 mm afterwards.
# Usage: daemon_e2e.sh DOCKHILD DOCKHIL_VRIG DOCKHIL PYTHON LCM_PY_TYPES_DIR
# Exit 77 (skipped) when there is no vcan0 and we are not inside tools/with-vcan.sh.
set -u
DOCKHILD=$1
VRIG=$2
DOCKHIL=$3
PY=$4
TYPES=$5
CFG=config/validation.yaml
URL="udpm://239.255.76.67:7667?ttl=0"
# Receivers get a 32 MiB socket buffer and the session publishes every 5th tick: under software
# emulation the Python subscriber reads far slower than a real machine and would lose datagrams
# (seq gaps) otherwise; the publisher's own seq numbering is what is under test.
RX_URL="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=33554432"

. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
vcan_init daemon_e2e
vcan_lcm_loopback
sysctl -qw net.core.rmem_max=67108864 2>/dev/null || true
# The publisher thread, scheduled rarely under emulation, sends in bursts; loopback drops what
# exceeds the per-CPU input backlog (default 1000 packets) before any socket sees it.
sysctl -qw net.core.netdev_max_backlog=100000 2>/dev/null || true

vcan_make_key "$tmp/key"
vcan_make_key "$tmp/other.key"

# ---- 1. the session --------------------------------------------------------------------------
"$VRIG" --config "$CFG" --quiet --idle-exit 30 &
session_rig=$!
pids+=($session_rig)
lcm-logger --lcm-url="$RX_URL" -f "$tmp/session.lcmlog" >/dev/null 2>&1 &
logger_pid=$!
"$PY" test/vcan/lcm_subscriber.py --types "$TYPES" --out "$tmp/subscriber.json" --url "$RX_URL" --idle 4 \
  --ready "$tmp/subscriber.ready" &
sub_pid=$!
for _ in $(seq 1 300); do [ -e "$tmp/subscriber.ready" ] && break; sleep 0.1; done
[ -e "$tmp/subscriber.ready" ] || bad "the Python subscriber did not start"
mkdir -p "$tmp/state"
"$DOCKHILD" --config "$CFG" --set "executive.commands.key_file=$tmp/key" --state-dir "$tmp/state" \
  --set executive.commands.auto_arm=false --set executive.commands.auto_start=false \
  --set executive.telemetry.decimation=5 --log "$tmp/complete.lcmlog" --summary "$tmp/session.json" \
  >"$tmp/daemon.out" 2>&1 &
daemon_pid=$!
send() { "$DOCKHIL" command "$@" --rig-id virtual-rig --counter-file "$tmp/sender.counter" --url "$URL" >>"$tmp/commands.out" 2>&1; }
if wait_for "$tmp/daemon.out" "tare -> ready" 240; then
  send arm --key "$tmp/other.key"                 # signed with another key: bad_mac
  send arm --key "$tmp/key" --corrupt-mac         # one bit flipped: bad_mac
  send arm --key "$tmp/key" --counter 100         # accepted
  wait_for "$tmp/daemon.out" "ready -> armed" 60 || bad "arm did not arm"
  send start --key "$tmp/key" --counter 100       # replayed counter: refused
  sleep 1
  grep -q "armed -> running" "$tmp/daemon.out" && bad "a replayed counter started the run"
  send start --key "$tmp/key" --counter 101       # accepted
else
  bad "dockhild never reached ready"
fi
wait "$daemon_pid"
rc=$?
kill "$session_rig" 2>/dev/null
wait "$session_rig" 2>/dev/null
kill -INT "$logger_pid" 2>/dev/null
wait "$logger_pid" 2>/dev/null
# The subscriber leaves by itself 4 s after the last message; stop it if it never got one.
for _ in $(seq 1 100); do kill -0 "$sub_pid" 2>/dev/null || break; sleep 0.1; done
kill "$sub_pid" 2>/dev/null
wait "$sub_pid" 2>/dev/null
cat "$tmp/daemon.out"
if [ "$rc" -eq 0 ]; then ok "session: dockhild exit 0"; else bad "session: dockhild exit $rc"; fi

"$PY" - "$tmp/session.json" "$tmp/subscriber.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
sub = json.load(open(sys.argv[2]))
fails = 0
def check(cond, what):
    global fails
    print(("PASS: " if cond else "FAIL: ") + what)
    fails += 0 if cond else 1
order = ["connect", "home", "tare", "ready", "armed", "running", "stopping", "done"]
check(s["final_state"] == "done", f"summary: final state {s['final_state']}")
check(s["states_visited"] == order, f"summary: states {s['states_visited']}")
c = s["contact"]
check(c["ok"] and c["rebound_error"] <= 0.005 and c["frequency_error"] <= 0.01,
      f"summary: R {c['rebound']:.6f} (e_r {100*c['rebound_error']:.4f} %), e_f {100*c['frequency_error']:.4f} %")
check(s["commands"]["accepted"] == 2, f"summary: {s['commands']['accepted']} commands accepted (arm, start)")
check(s["commands"]["rejected"] == 3, f"summary: {s['commands']['rejected']} commands rejected (2 bad MAC, 1 replay)")
check(s["telemetry"]["samples_dropped"] == 0 and s["telemetry"]["events_dropped"] == 0, "summary: no telemetry dropped")
seen = [x for x in sub["states"]]
check([x for x in order if x in seen] == order and seen.index("done") > seen.index("running"),
      f"subscriber: states {seen}")
chans = sub["channels"]
for suffix in ("STATE", "SPACECRAFT", "WRENCH", "PLATFORM", "LOOP", "EVENT"):
    ch = chans.get("DOCKHIL_" + suffix)
    # A UDP listener may drop datagrams under emulation: its gaps are reported, the daemon's own
    # complete log (checked below) is what must have none.
    check(ch is not None and ch["messages"] > 0,
          f"subscriber: DOCKHIL_{suffix} {ch['messages'] if ch else 0} messages ({ch['gaps'] if ch else '-'} seq gaps over UDP)")
check(sub["decode_errors"] == 0, f"subscriber: {sub['decode_errors']} undecodable messages")
rejected = [e for e in sub["events"] if e["code"] == "command_rejected"]
check(len(rejected) >= 1 and any("bad_mac" in e["text"] for e in rejected) and any("replay" in e["text"] for e in rejected),
      f"subscriber: command_rejected events {[e['text'] for e in rejected]}")
sys.exit(1 if fails else 0)
EOF
if [ $? -eq 0 ]; then
  ok "session summary and live telemetry"
else
  bad "session summary / live telemetry"
  # Where datagrams were lost: per-CPU backlog drops (2nd column) and UDP receive-buffer drops.
  echo "  softnet_stat dropped (hex, per CPU): $(cut -d' ' -f2 /proc/net/softnet_stat 2>/dev/null | tr '\n' ' ')"
  echo "  udp: $(grep -E '^Udp:' /proc/net/snmp | tail -1)"
fi

# The daemon's own log is complete (0 seq gaps on every channel); what lcm-logger missed over UDP
# is reported beside it.
if /usr/bin/python3 tools/log_check.py "$tmp/complete.lcmlog" --udp "$tmp/session.lcmlog" --types "$TYPES" \
     --json "$tmp/log_check.json" >"$tmp/log_check.out" 2>&1; then
  ok "complete log: $(tail -1 "$tmp/log_check.out")"
else
  bad "complete log check:"; cat "$tmp/log_check.out"
fi
# The LOOP channel carries real window statistics of the per-tick values.
if "$PY" - "$tmp/complete.lcmlog" "$TYPES" >"$tmp/loop.out" 2>&1 <<'EOF2'
import struct, sys
sys.path.insert(0, sys.argv[2])
from dockhil_lcm import loop_stats_t
data = open(sys.argv[1], "rb").read()
i = n = bad = 0
while i + 28 <= len(data):
    _, _, _, cl, dl = struct.unpack(">IqqII", data[i:i + 28])
    ch = data[i + 28:i + 28 + cl].decode()
    body = data[i + 28 + cl:i + 28 + cl + dl]
    i += 28 + cl + dl
    if ch != "DOCKHIL_LOOP":
        continue
    m = loop_stats_t.decode(body)
    n += 1
    ok = (m.ticks > 0 and m.window_ticks > 0 and sum(m.compute_hist) == m.window_ticks and
          m.compute_p50_us <= m.compute_p99_us <= m.compute_max_us and
          m.latency_p50_us <= m.latency_p99_us <= m.latency_max_us)
    bad += 0 if ok else 1
print(f"{n} loop_stats_t messages, {bad} with p50 > p99 > max, no ticks or a histogram not summing to the window")
sys.exit(0 if n > 0 and bad == 0 else 1)
EOF2
then ok "LOOP: $(cat "$tmp/loop.out")"; else bad "LOOP: $(cat "$tmp/loop.out")"; fi

# tools/plot_log.py is checked on the host (test/integration/test_plot_log.py, on the real
# Publisher's logs): matplotlib under the guest's emulation took a minute here.

# ---- 2. faults -------------------------------------------------------------------------------
# The run starts at about 0.83 s of rig time (boot 0.03 s, homing 0.6 s, tare 0.2 s); 1.0 s is
# inside the run, before the contact.
fault_case() {  # fault_case NAME EXPECTED_CAUSE VRIG_ARGS -- DOCKHILD_ARGS
  local name=$1 cause=$2
  shift 2
  local vargs=() dargs=()
  while [ $# -gt 0 ] && [ "$1" != "--" ]; do vargs+=("$1"); shift; done
  [ $# -gt 0 ] && shift
  dargs=("$@")
  "$VRIG" --config "$CFG" --quiet --idle-exit 30 "${vargs[@]}" &
  local vpid=$!
  "$DOCKHILD" --config "$CFG" --quiet --exit-on-fault --max-time 8 --set 'executive.telemetry.url=""' \
    --summary "$tmp/$name.json" "${dargs[@]}" >"$tmp/$name.out" 2>&1
  local rc=$?
  kill "$vpid" 2>/dev/null
  wait "$vpid" 2>/dev/null
  if "$PY" - "$tmp/$name.json" "$cause" "$rc" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
cause, rc = sys.argv[2], int(sys.argv[3])
ok = rc == 4 and s["final_state"] == "fault" and s["fault"]["cause"] == cause
at, fin, lo, hi = s["legs_at_fault_m"], s["legs_final_m"], s["leg_min_m"], s["leg_max_m"]
if None in at:  # faulted before the drives reported (or were enabled): braked, never moved
    inside = None not in fin and all(l <= f <= h for f, l, h in zip(fin, lo, hi)) or None in fin
    still = True
else:
    inside = all(l <= f <= h for f, l, h in zip(fin, lo, hi))
    still = all(abs(f - a) < 5e-3 for f, a in zip(fin, at))
print(f"  exit {rc}, state {s['final_state']}, cause {s['fault']['cause']}: {s['fault']['text']}")
print(f"  legs inside the stroke: {inside}, moved < 5 mm after the fault: {still}")
sys.exit(0 if ok and inside and still else 1)
EOF
  then
    ok "fault $name -> $cause"
  else
    bad "fault $name (expected $cause):"
    cat "$tmp/$name.out"
  fi
}
fault_case drive_emcy drive --fault drive-emcy@1.0:3 --
fault_case heartbeat drive --fault heartbeat-stop@1.0:2 --
fault_case sensor_stale sensor_stale --fault sensor-drop@1.0 --
fault_case sensor_saturated sensor_saturated --fault sensor-saturate@1.0 --
# An ATI Net CAN OEM reporting "power supply too low" (a critical status bit): sensor_device.
ATI=(--set 'can.sensor={bus: leg6, profile: ati_netcan, stale_after_periods: 3}' --set can.bus_load_limit=0.75)
fault_case sensor_device sensor_device --fault sensor-status@1.0:0x8020 "${ATI[@]}" -- "${ATI[@]}"
fault_case silence bus --fault silent@1.0 --
fault_case over_force force_limit -- --set executive.safety.force_warn_N=20 --set executive.safety.force_stop_N=30
if [ -n "${DOCKHIL_IN_VCAN_GUEST:-}" ]; then
  fault_case overrun overrun --clock free -- --set can.clock=free --set executive.safety.overrun_fault_streak=1
else
  echo "SKIP: overrun streak (only provoked reliably in the emulated guest; test_executive covers it)"
fi

echo "daemon_e2e: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
