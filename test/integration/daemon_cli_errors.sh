#!/usr/bin/env bash
# dockhild, dockhil-vrig and dockhil command with bad input: exit status and a message naming
# what was wrong, before anything touches a bus.
#   daemon_cli_errors.sh DOCKHILD DOCKHIL_VRIG DOCKHIL
set -u
DOCKHILD=$1
VRIG=$2
DOCKHIL=$3
fails=0
passes=0
tmp=$(mktemp -d "${TMPDIR:-/tmp}/daemon_cli.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
expect() {  # expect STATUS REGEX -- PROGRAM ARGS...
  local want="$1" regex="$2"
  shift 3
  local out status
  out=$("$@" 2>&1 </dev/null)
  status=$?
  if [ "$status" -ne "$want" ] || ! grep -Eq -- "$regex" <<<"$out"; then
    echo "FAIL: $* -> status $status (want $want), output:"
    echo "$out" | sed 's/^/    /'
    fails=$((fails + 1))
  else
    passes=$((passes + 1))
  fi
}
printf '%064d\n' 7 >"$tmp/key.0644" && chmod 644 "$tmp/key.0644"
printf 'abcd\n' >"$tmp/short.key" && chmod 600 "$tmp/short.key"
printf 'zz%062d\n' 0 >"$tmp/hex.key" && chmod 600 "$tmp/hex.key"
printf '%064d\n' 7 >"$tmp/good.key" && chmod 600 "$tmp/good.key"
cp "$tmp/good.key" "$tmp/foreign.key" && chmod 600 "$tmp/foreign.key"
mkdir -p "$tmp/state" "$tmp/corrupt"
printf 'dockhil-command-counters 1\n12 console\nnot a line\n' >"$tmp/corrupt/command-counters"
KEY="executive.commands.key_file=$tmp/good.key"

expect 2 "unknown option '--bogus'" -- "$DOCKHILD" --bogus
expect 2 "--max-time needs a positive number of seconds, not 'soon'" -- "$DOCKHILD" --max-time soon
expect 2 "has no key 'executive.safety.force_stop'" -- "$DOCKHILD" --set executive.safety.force_stop=3
expect 2 "executive.safety.force_warn_N: expected force_warn_N <= force_stop_N" -- \
  "$DOCKHILD" --set executive.safety.force_warn_N=500
expect 2 "executive.realtime.priority: expected an integer \[0, 99\], got 120" -- "$DOCKHILD" --set executive.realtime.priority=120
expect 2 "key_file: .*mode 0644.*chmod 600" -- "$DOCKHILD" --set "executive.commands.key_file=$tmp/key.0644"
expect 2 "key_file: .*need at least 32 bytes" -- "$DOCKHILD" --set "executive.commands.key_file=$tmp/short.key"
expect 2 "key_file: .*non-hex character 'z'" -- "$DOCKHILD" --set "executive.commands.key_file=$tmp/hex.key"
expect 2 "executive.commands.rig_id: expected this rig's id" -- "$DOCKHILD" --set "$KEY" --set 'executive.commands.rig_id=""'
expect 2 "--state-dir needs a directory" -- "$DOCKHILD" --state-dir ""
expect 2 "--can-log needs a file name" -- "$DOCKHILD" --can-log ""
expect 2 "--can-log: cannot open CAN record '$tmp/absent/bus.log': No such file or directory" -- \
  "$DOCKHILD" --set "$KEY" --state-dir "$tmp/state" --can-log "$tmp/absent/bus.log"
expect 0 "--can-log FILE" -- "$DOCKHILD" --help
# executive.can_log_file: the same refusal, before any bus; --can-log overrides the key (a good
# flag with a bad key gets as far as the buses, which this host does not have: exit 3).
expect 2 "executive.can_log_file: cannot open CAN record '$tmp/absent/key.log': No such file or directory" -- \
  "$DOCKHILD" --set "$KEY" --state-dir "$tmp/state" --set "executive.can_log_file=$tmp/absent/key.log"
expect 2 "--can-log: cannot open CAN record '$tmp/absent/bus.log'" -- \
  "$DOCKHILD" --set "$KEY" --state-dir "$tmp/state" --set "executive.can_log_file=$tmp/key.log" --can-log "$tmp/absent/bus.log"
expect 3 "cannot open bus leg1" -- \
  "$DOCKHILD" --set "$KEY" --state-dir "$tmp/state" --set "executive.can_log_file=$tmp/absent/key.log" --can-log "$tmp/flag.log"
# The start-up note on the platform URDF's <collision> the interference check does not take (a
# bracket), before the buses (which this host does not have: exit 3).
sed 's#</robot>#<link name="bracket"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link><joint name="bracket_fixed" type="fixed"><parent link="top_link"/><child link="bracket"/><origin xyz="0.3 0 0.05"/></joint></robot>#' \
  config/stewart.urdf >"$tmp/bracket.urdf"
expect 3 "dockhild: note: $tmp/bracket.urdf: link 'bracket' has <collision> that the interference check does not take" -- \
  "$DOCKHILD" --set "$KEY" --state-dir "$tmp/state" --set "platform.urdf=$tmp/bracket.urdf"
expect 2 "--throw-in-can-writer needs a positive number of lines, not '0'" -- "$DOCKHILD" --throw-in-can-writer 0
expect 2 "--throw-in-can-writer needs a CAN record" -- "$DOCKHILD" --set "$KEY" --state-dir "$tmp/state" --throw-in-can-writer 5
# The record in dockhil-vrig and dockhil validate --backend can: a bad path is exit 2, before any bus.
expect 2 "--can-log needs a file name" -- "$VRIG" --can-log ""
expect 2 "--can-log: cannot open CAN record '$tmp/absent/rig.log': No such file or directory" -- "$VRIG" --can-log "$tmp/absent/rig.log"
expect 0 "--can-log FILE" -- "$VRIG" --help
expect 2 "--case needs KEY=VALUE\[;KEY=VALUE...\], not 'foo'" -- "$VRIG" --case foo
expect 2 "--case 'can.clock=free': can.clock: a case cannot change the rig's buses" -- "$VRIG" --case can.clock=free
expect 2 "--case 'contact.stifnes=1': .*has no key 'contact.stifnes'" -- "$VRIG" --case contact.stifnes=1
expect 2 "--case needs the lockstep clock" -- "$VRIG" --clock free --case contact.stiffness_N_per_m=5e4
expect 2 "--fault sensor-emcy: the F/T sensor is not a CANopen device \(can.sensor.profile dockhil\)" -- "$VRIG" --fault sensor-emcy@1.0
expect 2 "--fault: fault 'sensor-status@1:0x1FFFF': value '0x1FFFF' is not 0..0xFFFF" -- "$VRIG" --fault sensor-status@1:0x1FFFF
expect 2 "--can-log: cannot open CAN record '$tmp/absent/val.log': No such file or directory" -- \
  "$DOCKHIL" validate --backend can --can-log "$tmp/absent/val.log"
expect 2 "--can-log records the CAN backend only" -- "$DOCKHIL" validate --can-log "$tmp/val.log"
expect 3 "$tmp/absent: command state directory: No such file or directory" -- "$DOCKHILD" --set "$KEY" --state-dir "$tmp/absent"
expect 3 "$tmp/corrupt/command-counters:3: corrupt command counter file: the counter 'not' is not a decimal int64" -- \
  "$DOCKHILD" --set "$KEY" --state-dir "$tmp/corrupt"
if [ "$(id -u)" -eq 0 ]; then
  chown 12345 "$tmp/foreign.key"
  expect 2 "key_file: .*owned by uid 12345, not by this process's user \(uid 0\) or root" -- \
    "$DOCKHILD" --set "executive.commands.key_file=$tmp/foreign.key" --state-dir "$tmp/state"
fi
expect 0 "Exit status: 0 done" -- "$DOCKHILD" --help
expect 0 "6 an" -- "$DOCKHILD" --help
expect 0 "exception escaped a daemon thread" -- "$DOCKHILD" --help
expect 0 "--state-dir DIR" -- "$DOCKHILD" --help
expect 2 "--clock must be lockstep or free, not 'fast'" -- "$VRIG" --clock fast
expect 2 "unknown kind 'sensor-melt'" -- "$VRIG" --fault sensor-melt@1
expect 2 "leg '9' is not 1..6" -- "$VRIG" --fault drive-emcy@1:9
expect 2 "can.clock: expected one of" -- "$VRIG" --set can.clock=sometimes
expect 0 "sensor-drop@T" -- "$VRIG" --help
# The fault-test options (test/vcan/daemon_faults_e2e.sh).
expect 2 "--throw-in-tick needs a non-negative number of seconds, not 'soon'" -- "$DOCKHILD" --throw-in-tick soon
expect 2 "--report needs a file name" -- "$VRIG" --report ""
expect 2 "--free-after-idle needs a positive number of seconds, not '0'" -- "$VRIG" --free-after-idle 0
expect 2 "--exit-after-stop needs a non-negative number of seconds, not 'x'" -- "$VRIG" --exit-after-stop x
expect 2 "command needs --key FILE" -- "$DOCKHIL" command arm
expect 3 "mode 0644" -- "$DOCKHIL" command arm --key "$tmp/key.0644" --rig-id virtual-rig
expect 2 "command needs --rig-id ID" -- "$DOCKHIL" command arm --key "$tmp/good.key"
expect 2 "--rig-id has the non-printable byte 0x09" -- "$DOCKHIL" command arm --key "$tmp/good.key" --rig-id "$(printf 'a\tb')"
expect 2 "unknown command 'launch'" -- "$DOCKHIL" command launch --key "$tmp/good.key" --rig-id r
# The sender's own counter file: starts at the wall clock in us, then +1; an explicit --counter is
# used as given and the file keeps the larger; a corrupt file is refused naming it.
send() { "$DOCKHIL" command "$@" --key "$tmp/good.key" --rig-id virtual-rig --url memq:// --counter-file "$tmp/sender/counter"; }
before=$(($(date +%s) * 1000000))
expect 0 "sent 'arm' from 'dockhil-cli' to rig 'virtual-rig', counter [0-9]+" -- send arm
first=$(sed -n 2p "$tmp/sender/counter")
if [ "$(sed -n 1p "$tmp/sender/counter")" = "dockhil-command-counter 1" ] && [ "$first" -ge "$before" ]; then
  passes=$((passes + 1))
else
  echo "FAIL: counter file after the first command:"; sed 's/^/    /' "$tmp/sender/counter"; fails=$((fails + 1))
fi
expect 0 "counter $((first + 1)), on DOCKHIL_COMMAND" -- send start
expect 0 "counter 5, on" -- send stop --counter 5
expect 0 "counter $((first + 2)), on" -- send tare
expect 0 "counter $((first + 10)), on" -- send tare --counter $((first + 10))
expect 0 "counter $((first + 11)), on" -- send arm
printf 'dockhil-command-counter 1\n12x\n' >"$tmp/sender/counter"
expect 3 "$tmp/sender/counter: corrupt command counter file: '12x' is not a decimal int64" -- send arm
# Without SocketCAN in the kernel the buses cannot open: exit 3 naming the bus and the way out.
if ! ip link show vcan0 >/dev/null 2>&1; then
  expect 3 "cannot open bus leg1: vcan0: .*tools/with-vcan.sh" -- "$DOCKHILD"
  expect 3 "cannot open bus leg1: vcan0: .*tools/with-vcan.sh" -- "$VRIG"
fi
echo "daemon_cli_errors: $passes passed, $fails failed"
[ "$fails" -eq 0 ]
