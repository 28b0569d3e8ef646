#!/usr/bin/env bash
# The faults a rig engineer tries on the rig, end to end over vcan0..vcan5 and LCM: dockhild and
# dockhil-vrig as separate processes, as on the rig (issue 8; docs/safety.md).
#   1. SIGKILL of dockhild while running (lockstep; once the master is silent the rig's clock goes
#      on in real time, dockhil-vrig --free-after-idle): every drive faults on its heartbeat
#      consumer (0x1016, EMCY 0x8130) no earlier than can.heartbeat.drive_consumer_ms after the
#      master's last heartbeat on its bus and no later than that plus one step of the rig's loop;
#      the legs stay inside their stroke and move < 5 mm after the stop (dockhil-vrig --report).
#   2. The wall clock stepped by +1 h, -2 h and +1 h (date -s, in the guest only) during a
#      lockstep run, with an authenticated command after each step: R, ωnc, the run and the
#      states are those of the same run without the steps, every command is accepted (the
#      sender's counter is its own, not the wall clock).
#   3. An exception thrown inside a tick (dockhild --throw-in-tick): exit 6, stderr names it, the
#      drives end in quick stop active (they got the quick stop), the legs inside the stroke.
#   4. A flood of forged and malformed commands (bad MAC, other key, other rig, replays of a valid
#      one, truncated, string length 0 and INT32_MIN, trailing bytes, junk) during a run: R is
#      that of the run without the flood, every received message refused and counted, at most
#      one command_rejected event per second; and under the same flood a drive fault is
#      reported (fault event in the daemon's complete log, no event dropped).
# Usage: daemon_faults_e2e.sh DOCKHILD DOCKHIL_VRIG DOCKHIL PYTHON LCM_PY_TYPES_DIR
# FAULTS_E2E_CASES picks cases (default all: kill ref clock throw flood flood_fault; clock and
# flood run ref themselves when it was not picked). About 3 minutes in the QEMU guest on a loaded 2-core machine.
# Exit 77 (skipped) when there is no vcan0 and we are not inside tools/with-vcan.sh.
set -u
DOCKHILD=$1
VRIG=$2
DOCKHIL=$3
PY=$4
TYPES=$5
CFG=config/validation.yaml
URL="udpm://239.255.76.67:7667?ttl=0"

. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
vcan_init daemon_faults_e2e
vcan_lcm_loopback
stepped=0
# Whatever happened, leave the guest's clock where it was.
vcan_on_exit() { [ "$stepped" -ne 0 ] && date -s "@$(( $(date +%s) - stepped ))" >/dev/null 2>&1; }
# wait_running FILE PID SECONDS [PATTERN]: until the daemon writing FILE is running (or its log
# has PATTERN); fails at once when it latched a fault or ended.
wait_running() {
  local k
  for k in $(seq 1 $((10 * $3))); do
    grep -q -- "${4:-armed -> running}" "$1" 2>/dev/null && return 0
    grep -q -- "FAULT" "$1" 2>/dev/null && return 1
    kill -0 "$2" 2>/dev/null || return 1
    sleep 0.1
  done
  return 1
}
# wait_exit PID SECONDS: until the process is gone (then its exit status is in $?), else kill it.
wait_exit() {
  local k
  for k in $(seq 1 $((10 * $2))); do
    kill -0 "$1" 2>/dev/null || { wait "$1"; return $?; }
    sleep 0.1
  done
  kill -9 "$1" 2>/dev/null
  wait "$1" 2>/dev/null
  return 124
}

vcan_make_key "$tmp/key"
NO_TELEMETRY=(--set 'executive.telemetry.url=""')
# The sessions compared with a reference (ref, clock, flood) run 3 s of rig time: whatever is
# sent to the daemon while it runs must arrive while it runs. With 0.9 s, a send costing ~0.4 s of
# a loaded guest's time raced the run's end: one CI run saw the clock case's third command arrive
# after the daemon had exited, another saw the flood begin after it (32 sent, none received).
RUN=(--set executive.run_s=3.0)

# ---- 1. SIGKILL while running -------------------------------------------------------------
case_kill() {
# The session runs in lockstep (deterministic, and the only clock a software-emulated guest keeps:
# there a free-running 1 kHz loop overruns and loses its sensor, docs/executive.md). When the
# master dies, SYNC stops and with it lockstep time; --free-after-idle lets the rig's clock go on
# in real time once no frame came for 3 s (after the drives were enabled; a loaded guest stalls
# for more than 1 s at times), as a real rig's does, so that the drives' own timers (the heartbeat
# consumer) run. Rig time stands still during those seconds: the consumer's time is
# measured in rig time from the last master heartbeat each drive received.
CONSUMER_MS=$(sed -n 's/^ *drive_consumer_ms: *\([0-9]*\).*/\1/p' "$CFG")
"$VRIG" --config "$CFG" --quiet --idle-exit 60 --free-after-idle 3 --exit-after-stop 0.5 --report "$tmp/kill.vrig.json" \
  >"$tmp/kill.vrig.out" 2>&1 &
vpid=$!
pids+=($vpid)
# FAULTS_E2E_KILL_ARGS: extra dockhild arguments, to see the case fail (e.g. no consumer at all).
# shellcheck disable=SC2086
"$DOCKHILD" --config "$CFG" "${NO_TELEMETRY[@]}" ${FAULTS_E2E_KILL_ARGS:-} >"$tmp/kill.out" 2>&1 &
dpid=$!
pids+=($dpid)
if wait_running "$tmp/kill.out" "$dpid" 120; then
  kill -KILL "$dpid"
  wait "$dpid" 2>/dev/null
  wait_exit "$vpid" 60
  vrc=$?
  if [ "$vrc" -ne 0 ]; then
    bad "sigkill: dockhil-vrig did not end by itself after the drives stopped (exit $vrc)"; cat "$tmp/kill.vrig.out"
  elif grep -q FAULT "$tmp/kill.out"; then
    bad "sigkill: dockhild latched a fault before the kill:"; cat "$tmp/kill.out"
  elif [ -z "$CONSUMER_MS" ]; then
    bad "sigkill: no can.heartbeat.drive_consumer_ms in $CFG"
  elif "$PY" - "$tmp/kill.vrig.json" "$CONSUMER_MS" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
consumer_ms = int(sys.argv[2])
step = r["max_step_s"]
fails = 0
print(f"  rig time {r['rig_time_s']:.3f} s, went on in real time at {r['went_free_s']} s, all drives stopped at "
      f"{r['all_stopped_s']} s, largest rig-time step of the rig's loop {1e3*step:.1f} ms")
for d in r["drives"]:
    gap = None if d["stopped_s"] is None or d["last_master_heartbeat_at_stop_s"] is None else \
        d["stopped_s"] - d["last_master_heartbeat_at_stop_s"]
    ok = (r["went_free_s"] is not None and d["was_enabled"] and d["stop_state"] == "fault" and d["stop_error_code"] == 0x8130 and
          d["consumer_heartbeat_ms"] == consumer_ms and gap is not None and
          consumer_ms * 1e-3 - 1e-9 <= gap <= consumer_ms * 1e-3 + step + 1e-3 and
          d["min_length_m"] <= d["length_m"] <= d["max_length_m"] and abs(d["length_m"] - d["length_at_stop_m"]) < 5e-3)
    fails += 0 if ok else 1
    print(f"  leg {d['leg']}: {d['stop_state']} error 0x{d['stop_error_code'] or 0:04X} "
          f"{'%.1f ms' % (1e3 * gap) if gap is not None else '-'} after the last master heartbeat "
          f"(consumer {d['consumer_heartbeat_ms']} ms); length {d['length_m']:.5f} m in "
          f"[{d['min_length_m']:.4f}, {d['max_length_m']:.4f}], moved {1e3*abs(d['length_m'] - (d['length_at_stop_m'] or 0)):.3f} mm"
          f"{'' if ok else '  <-- wrong'}")
sys.exit(1 if fails else 0)
EOF
  then
    ok "sigkill: every drive stopped on its heartbeat consumer in time, legs inside the stroke"
  else
    bad "sigkill: the drives' report"; cat "$tmp/kill.vrig.out" "$tmp/kill.vrig.json"; tail -5 "$tmp/kill.out"
  fi
else
  bad "sigkill: dockhild never reached running"; tail -20 "$tmp/kill.out"
  kill "$dpid" "$vpid" 2>/dev/null
  wait "$dpid" "$vpid" 2>/dev/null
fi

}

# ---- lockstep sessions -----------------------------------------------------------------------
# session_start NAME [VRIG_ARGS... --] [DOCKHILD_ARGS...]: a whole lockstep session (auto arm and
# start) with a fresh state directory; the summary in $tmp/NAME.json, the rig's report in
# $tmp/NAME.vrig.json, output in $tmp/NAME.out and $tmp/NAME.vrig.out.
session_start() {
  local name=$1 vargs=() dargs=()
  shift
  if [[ " $* " == *" -- "* ]]; then
    while [ "$1" != "--" ]; do vargs+=("$1"); shift; done
    shift
  fi
  dargs=("$@")
  rm -rf "$tmp/$name.state" && mkdir -p "$tmp/$name.state"
  "$VRIG" --config "$CFG" --quiet --idle-exit 20 --report "$tmp/$name.vrig.json" "${vargs[@]}" >"$tmp/$name.vrig.out" 2>&1 &
  svpid=$!
  pids+=($svpid)
  "$DOCKHILD" --config "$CFG" --set "executive.commands.key_file=$tmp/key" --state-dir "$tmp/$name.state" \
    --summary "$tmp/$name.json" "${dargs[@]}" >"$tmp/$name.out" 2>&1 &
  sdpid=$!
  pids+=($sdpid)
}
# session_end: waits for the daemon (bounded), then stops the rig, which writes its report; the
# daemon's exit status in $src.
session_end() {
  wait_exit "$sdpid" 300
  src=$?
  kill "$svpid" 2>/dev/null
  wait "$svpid" 2>/dev/null
}
send() { "$DOCKHIL" command "$@" --key "$tmp/key" --rig-id virtual-rig --counter-file "$tmp/sender.counter" --url "$URL"; }
# The reference: the same session, nothing happening to it.
ref_done=0
case_ref() {
ref_done=1
rm -f "$tmp/ref.json"
session_start ref "${RUN[@]}" --set 'executive.telemetry.url=""'
session_end
[ "$src" -eq 0 ] && ok "reference session: exit 0" || { bad "reference session: exit $src"; cat "$tmp/ref.out"; }
}
# need_ref: this invocation's reference, once (clock and flood compare against it;
# FAULTS_E2E_CASES may omit ref). A kept $tmp (DAEMON_E2E_DIR) never supplies an old one.
need_ref() { [ "$ref_done" -eq 1 ] || case_ref; }

# ---- 2. wall-clock steps ---------------------------------------------------------------------
# The three commands, each after a clock step, must reach the daemon while it runs (RUN).
case_clock() {
if [ -n "${DOCKHIL_IN_VCAN_GUEST:-}" ]; then
  need_ref
  session_start clock "${RUN[@]}"
  if wait_running "$tmp/clock.out" "$sdpid" 120; then
    # arm, tare and reset are accepted by the verifier and ignored while running: the run is
    # that of the reference. Each step moves the clock of the daemon and of the sender.
    date -s "@$(( $(date +%s) + 3600 ))" >/dev/null && stepped=$((stepped + 3600))
    send arm >>"$tmp/clock.cmd" 2>&1
    date -s "@$(( $(date +%s) - 7200 ))" >/dev/null && stepped=$((stepped - 7200))
    send tare >>"$tmp/clock.cmd" 2>&1
    date -s "@$(( $(date +%s) + 3600 ))" >/dev/null && stepped=$((stepped + 3600))
    send reset >>"$tmp/clock.cmd" 2>&1
  else
    bad "clock: dockhild never reached running"
  fi
  session_end
  if [ "$src" -eq 0 ] && "$PY" - "$tmp/ref.json" "$tmp/clock.json" <<'EOF'
import json, sys
ref, s = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
sys.path.insert(0, "test/vcan")
from session_compare import same_session
same = same_session(ref, s)
extra = s["commands"]["accepted"] - ref["commands"]["accepted"]
print(f"  {extra} commands accepted beside the automatic arm and start, {s['commands']['rejected']} rejected")
sys.exit(0 if same and extra == 3 and s["commands"]["rejected"] == 0 else 1)
EOF
  then
    ok "clock: +1 h, -2 h, +1 h during the run: same R, wnc, run and states, every command accepted"
  else
    bad "clock steps (exit $src):"; cat "$tmp/clock.out" "$tmp/clock.cmd"
  fi
else
  echo "SKIP: wall-clock steps (only inside the QEMU guest, whose clock is its own)"
fi

}

# ---- 3. an exception inside a tick -----------------------------------------------------------
case_throw() {
session_start throw "${NO_TELEMETRY[@]}" --throw-in-tick 1.0
session_end
if [ "$src" -eq 6 ] && grep -q "exception in the loop, drives quick-stopped: injected by --throw-in-tick" "$tmp/throw.out" &&
   "$PY" - "$tmp/throw.vrig.json" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
fails = 0
for d in r["drives"]:
    ok = (d["was_enabled"] and d["state"] == "quick stop active" and
          d["min_length_m"] <= d["length_m"] <= d["max_length_m"] and abs(d["length_m"] - d["length_at_stop_m"]) < 5e-3)
    fails += 0 if ok else 1
    print(f"  leg {d['leg']}: {d['state']} (stopped {d['stop_state']} at {d['stopped_s']}), length {d['length_m']:.5f} m"
          f"{'' if ok else '  <-- wrong'}")
sys.exit(1 if fails else 0)
EOF
then
  ok "throw in a tick: exit 6 naming the exception, every drive in quick stop, legs inside the stroke"
else
  bad "throw in a tick (exit $src, expected 6):"; cat "$tmp/throw.out"
fi

}

# ---- 4. a command flood ----------------------------------------------------------------------
# flood NAME PATTERN [--valid]: started with the session, the flood begins once the daemon's log
# has PATTERN and goes on until $tmp/NAME.stop exists or the daemon has gone. With --valid it must begin while running (its
# valid tare is ignored then, and would re-tare before); a flood of refused commands alone may
# begin as soon as the daemon is up (every tick counts what its listener refused, in any state).
flood() {
  rm -f "$tmp/$1.go" "$tmp/$1.stop" "$tmp/$1.flood.json"
  "$PY" test/vcan/command_flood.py --types "$TYPES" --key "$tmp/key" --rig-id virtual-rig --url "$URL" \
    --count "${FLOOD_COUNT:-20000}" --while-pid "$sdpid" --go-file "$tmp/$1.go" --stop-file "$tmp/$1.stop" \
    --out "$tmp/$1.flood.json" "${@:3}" \
    >"$tmp/$1.flood.out" 2>&1 &
  fpid=$!
  pids+=($fpid)
  wait_running "$tmp/$1.out" "$sdpid" 120 "$2" || bad "$1: dockhild never logged '$2'"
  touch "$tmp/$1.go"
}
# check_flood NAME: the flood script's own status.
check_flood() {
  wait_exit "$fpid" 60 || bad "$1: the flood script failed: $(cat "$tmp/$1.flood.out")"
}
case_flood() {
need_ref
session_start flood "${RUN[@]}" --log "$tmp/flood.lcmlog"
flood flood "armed -> running" --valid
# The flood ends when the run does: the daemon goes on counting what is in flight while it stops
# (seconds), so what was sent and not received is what UDP dropped, not what came after the
# daemon's exit (a loaded CI guest took ~1 s to exit: 178 of 2848 uncounted).
wait_running "$tmp/flood.out" "$sdpid" 300 "running -> stopping"
touch "$tmp/flood.stop"
session_end
check_flood flood
if [ "$src" -eq 0 ] && "$PY" - "$tmp/ref.json" "$tmp/flood.json" "$tmp/flood.flood.json" "$tmp/flood.lcmlog" "$TYPES" <<'EOF'
import json, struct, sys
ref, s, fl = (json.load(open(p)) for p in sys.argv[1:4])
sys.path.insert(0, sys.argv[5])
from dockhil_lcm import event_t
data = open(sys.argv[4], "rb").read()
i, events = 0, []
while i + 28 <= len(data):
    _, _, _, cl, dl = struct.unpack(">IqqII", data[i:i + 28])
    if data[i + 28:i + 28 + cl] == b"DOCKHIL_EVENT":
        events.append(event_t.decode(data[i + 28 + cl:i + 28 + cl + dl]))
    i += 28 + cl + dl
rej = [e for e in events if e.code == "command_rejected"]
span = max(e.t_s for e in rej) - min(e.t_s for e in rej) if rej else 0.0
lost = fl["sent"] - s["commands"]["rejected"]
sys.path.insert(0, "test/vcan")
from session_compare import same_session
same = same_session(ref, s)
print(f"  {fl['sent']} forged/malformed sent {fl['by_kind']}; daemon: {s['commands']['accepted']} accepted, "
      f"{s['commands']['rejected']} rejected ({lost} sent but not received); {len(rej)} command_rejected events "
      f"over {span:.2f} s; {s['telemetry']['events_dropped']} events dropped")
ok = (same and s["contact"]["ok"] and s["commands"]["accepted"] == ref["commands"]["accepted"] + 1 and 0 <= lost <= max(100, fl["sent"] // 20) and
      1 <= len(rej) <= span + 1 and s["telemetry"]["events_dropped"] == 0)
sys.exit(0 if ok else 1)
EOF
then
  ok "flood: same R, wnc and run, every forged or malformed command refused and counted, one rejection event per second"
else
  bad "flood (exit $src):"; tail -20 "$tmp/flood.out"
fi

}

# The same flood while a drive faults (EMCY at 1.5 s of rig time, 0.7 s into the run): the fault
# is not crowded out. The daemon starts into a flood already under way (refused commands are
# counted in every state), so that the flood is on when the drive faults however slowly a loaded
# guest starts Python: begun at `connect -> home`, a CI run's first message came 55 ms after the
# fault (lockstep rig time outran the poll of the log).
case_flood_fault() {
rm -f "$tmp/flood_fault.stop" "$tmp/flood_fault.ready" "$tmp/flood_fault.flood.json"
"$PY" test/vcan/command_flood.py --types "$TYPES" --key "$tmp/key" --rig-id virtual-rig --url "$URL" \
  --count "${FLOOD_COUNT:-20000}" --ready-file "$tmp/flood_fault.ready" --stop-file "$tmp/flood_fault.stop" \
  --out "$tmp/flood_fault.flood.json" >"$tmp/flood_fault.flood.out" 2>&1 &
fpid=$!
pids+=($fpid)
for _ in $(seq 1 1200); do
  [ -e "$tmp/flood_fault.ready" ] || ! kill -0 "$fpid" 2>/dev/null && break
  sleep 0.1
done
[ -e "$tmp/flood_fault.ready" ] || bad "flood_fault: the flood never began: $(cat "$tmp/flood_fault.flood.out")"
session_start flood_fault --fault drive-emcy@1.5:3 -- --log "$tmp/flood_fault.lcmlog" --exit-on-fault
session_end
touch "$tmp/flood_fault.stop"
check_flood flood_fault
if [ "$src" -eq 4 ] && "$PY" - "$tmp/flood_fault.json" "$tmp/flood_fault.flood.json" "$tmp/flood_fault.lcmlog" "$TYPES" <<'EOF'
import json, struct, sys
s, fl = (json.load(open(p)) for p in sys.argv[1:3])
sys.path.insert(0, sys.argv[4])
from dockhil_lcm import event_t
data = open(sys.argv[3], "rb").read()
i, events = 0, []
while i + 28 <= len(data):
    _, _, _, cl, dl = struct.unpack(">IqqII", data[i:i + 28])
    if data[i + 28:i + 28 + cl] == b"DOCKHIL_EVENT":
        events.append(event_t.decode(data[i + 28 + cl:i + 28 + cl + dl]))
    i += 28 + cl + dl
faults = [e for e in events if e.severity == 2 and e.code == s["fault"]["cause"]]  # state events: code "state"
# The flood must be under way when the drive faults: a command_rejected event (the first comes
# at the first refused command) before the fault event, in the executive's own time.
rej = [e.t_s for e in events if e.code == "command_rejected"]
before = bool(faults) and bool(rej) and min(rej) < faults[0].t_s
print(f"  state {s['final_state']}, cause {s['fault']['cause']}; {fl['sent']} forged/malformed sent, "
      f"{s['commands']['rejected']} rejected; fault events in the complete log: {[e.text for e in faults]}; "
      f"first refusal at t = {min(rej) if rej else float('nan'):.3f} s; {s['telemetry']['events_dropped']} events dropped")
ok = (s["final_state"] == "fault" and s["fault"]["cause"] == "drive" and len(faults) == 1 and
      fl["sent"] > 0 and s["commands"]["rejected"] > 0 and before and s["telemetry"]["events_dropped"] == 0)
sys.exit(0 if ok else 1)
EOF
then
  ok "flood with a drive fault: refusals before the fault, the fault event is in the complete log, no event dropped"
else
  bad "flood with a drive fault (exit $src, expected 4):"; tail -20 "$tmp/flood_fault.out"
fi

}

# FAULTS_E2E_CASES: which cases to run (default all).
for c in ${FAULTS_E2E_CASES:-kill ref clock throw flood flood_fault}; do "case_$c"; done

echo "daemon_faults_e2e: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
