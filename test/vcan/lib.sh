# Shared set-up of the vcan suite's shell tests (sourced, not run). After `set -u`:
#
#   . "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
#   vcan_init NAME        # exit 77 (skipped) without vcan0 outside tools/with-vcan.sh, 1 inside;
#                         # then: $tmp (a fresh directory; kept as $DAEMON_E2E_DIR/NAME when
#                         # DAEMON_E2E_DIR names a directory to keep the tests' files in),
#                         # pids=() (killed and reaped at exit), ok/bad with $passed/$failed.
#
# A script that needs more at exit defines vcan_on_exit (called after the kill, before the wait).
#   vcan_with_rig RIG RIG_LOG [RIG_ARGS...] -- COMMAND...
#                         # COMMAND against a dockhil-vrig started for it (see below).

vcan_init() {
  VCAN_TEST_NAME=$1
  if ! ip link show vcan0 >/dev/null 2>&1; then
    if [ -n "${DOCKHIL_IN_VCAN_GUEST:-}${DOCKHIL_VCAN_IFACES:-}" ]; then
      echo "$VCAN_TEST_NAME: vcan0 missing inside with-vcan.sh"; exit 1
    fi
    echo "$VCAN_TEST_NAME: no vcan here: skipped (run through tools/with-vcan.sh)"; exit 77
  fi
  passed=0
  failed=0
  if [ -n "${DAEMON_E2E_DIR:-}" ]; then
    tmp=$DAEMON_E2E_DIR/$VCAN_TEST_NAME
  else
    tmp=$(mktemp -d "${TMPDIR:-/tmp}/$VCAN_TEST_NAME.XXXXXX") || exit 2
  fi
  mkdir -p "$tmp"
  pids=()
  trap vcan_cleanup EXIT
}

# Each verdict carries the script's elapsed seconds (bash's SECONDS): where a slow guest's time goes.
ok()  { passed=$((passed + 1)); echo "PASS: $* [${SECONDS} s]"; }
bad() { failed=$((failed + 1)); echo "FAIL: $* [${SECONDS} s]"; }

vcan_cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  if declare -F vcan_on_exit >/dev/null; then vcan_on_exit; fi
  wait 2>/dev/null
  [ -n "${DAEMON_E2E_DIR:-}" ] || rm -rf "$tmp"
}

# vcan_with_rig RIG RIG_LOG [RIG_ARGS...] -- COMMAND...: starts the virtual rig RIG (dockhil-vrig)
# with --idle-exit 30 and RIG_ARGS, its output into RIG_LOG, runs COMMAND (in this shell: the
# caller's redirections apply to it), then stops the rig and reaps it; returns COMMAND's status.
vcan_with_rig() {
  local rig=$1 log=$2 rc rig_pid
  shift 2
  local rig_args=()
  while [ "$#" -gt 0 ] && [ "$1" != "--" ]; do rig_args+=("$1"); shift; done
  [ "$#" -gt 0 ] && shift  # the --
  "$rig" --idle-exit 30 "${rig_args[@]}" >"$log" 2>&1 &
  rig_pid=$!
  pids+=("$rig_pid")
  "$@"
  rc=$?
  kill "$rig_pid" 2>/dev/null
  wait "$rig_pid" 2>/dev/null
  return "$rc"
}

# wait_for FILE PATTERN SECONDS: until the pattern shows up in the file (a process's output).
wait_for() {
  local k
  for k in $(seq 1 $((10 * $3))); do
    grep -q -- "$2" "$1" 2>/dev/null && return 0
    sleep 0.1
  done
  return 1
}

# LCM multicast on the loopback interface (the QEMU guest has nothing else).
vcan_lcm_loopback() {
  ip link set lo up 2>/dev/null || true
  ip route add 224.0.0.0/4 dev lo 2>/dev/null || true
}

# vcan_make_key FILE: a random 32-byte command key in hex, readable by its owner only.
vcan_make_key() {
  (umask 077 && od -An -tx1 -N32 /dev/urandom | tr -d ' \n' >"$1")
}
