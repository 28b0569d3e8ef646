#!/usr/bin/env bash
# vcan-tests.sh — run the vcan-labelled tests of a build tree (tools/test.sh's last suite).
#
#   tools/vcan-tests.sh BUILD_DIR            run them
#   tools/vcan-tests.sh --list BUILD_DIR     run nothing: print "N NAME" for each vcan test, N its
#                                            group (1 or 2) when split
#
# The vcan tests share the buses vcan0..vcan5, so inside one kernel they run one at a time. Where
# the host kernel has SocketCAN that is what happens: one ctest over every vcan test. Where it
# has not, each QEMU guest (tools/with-vcan.sh) is its own kernel with its own vcan0..vcan5 and
# its own loopback (LCM), and TCG runs a guest on one host thread: the tests are split into two
# groups that run in two guests at once, one per host core (measured here: 14 min of tests in one
# guest, 11 min in two). DOCKHIL_VCAN_GUESTS=1 keeps one guest.
#
# Group 1 is the list below; group 2 is every other vcan test, so a new test is never left out.
# Each group runs ctest in its own directory (BUILD_DIR/vcan-group-N, a CTestTestfile.cmake
# pointing at BUILD_DIR: every test labelled vcan, test/integration's vcan_smoke too), so each
# keeps its own Testing/Temporary/LastTest.log. The groups' output lines carry a "[vcan-N]"
# prefix. Exit status: 0 when every group passed, else the first failing group's status.
set -uo pipefail
list=0
if [ "${1:-}" = --list ]; then list=1; shift; fi
[ $# -eq 1 ] || { echo "usage: $0 [--list] BUILD_DIR" >&2; exit 2; }
build=$(cd "$1" && pwd -P) || { echo "vcan-tests: no build directory $1" >&2; exit 2; }   # from the caller's directory
cd "$(dirname "$0")/.." || exit 2
[ -f "$build/test/CTestTestfile.cmake" ] || {
  echo "vcan-tests: $build/test/CTestTestfile.cmake missing (configure $1 with tests on)" >&2; exit 2; }

IFACES=vcan0,vcan1,vcan2,vcan3,vcan4,vcan5
# Balanced by the tests' measured time with two guests at once on an idle 2-core machine (a guest
# runs 1.3-1.7x slower than alone): daemon_faults_e2e 402 s, vcan_scenarios 119, vcan_calibrate
# 76 = 597 s here; group 2: daemon_e2e 152, vcan_executables 113, vcan_calibrate_joint 118,
# vcan_identify 89, canopen_peer 65, can_record 47, test_vcan 38, daemon_fd_mtu_refused 1 = 623 s.
GROUP1='^(daemon_faults_e2e|vcan_scenarios|vcan_calibrate)$'

names() {   # the vcan tests of BUILD_DIR that ctest selects with "$@"
  ctest --test-dir "$build" -N -L vcan "$@" | sed -n 's/^ *Test *#[0-9]*: //p'
}
if [ "$list" = 1 ]; then
  names -R "$GROUP1" | sed 's/^/1 /' || exit 2
  names -E "$GROUP1" | sed 's/^/2 /' || exit 2
  exit 0
fi

guests=${DOCKHIL_VCAN_GUESTS:-2}
[[ "$guests" =~ ^[12]$ ]] || { echo "vcan-tests: DOCKHIL_VCAN_GUESTS must be 1 or 2" >&2; exit 2; }
mode=$(bash tools/with-vcan.sh --ifaces "$IFACES" --print-mode) || exit 125

run_group() {   # $1 = group number, then ctest's selection arguments
  local n=$1; shift
  local dir="$build/vcan-group-$n"
  mkdir -p "$dir" || return 2
  printf 'subdirs("%s")\n' "$build" >"$dir/CTestTestfile.cmake"
  bash tools/with-vcan.sh --ifaces "$IFACES" -- \
    ctest --test-dir "$dir" -L vcan "$@" --output-on-failure --no-tests=error
}

if [ "$mode" = native ] || [ "$guests" = 1 ]; then
  echo "vcan-tests: one run of every vcan test ($mode vcan)"
  run_group 0
  exit $?
fi

echo "vcan-tests: two QEMU guests at once: group 1 ${GROUP1}, group 2 every other vcan test"
# Each group in its own process group (job control), so that an interrupt stops both guests:
# background jobs of a script otherwise start with SIGINT ignored, and with-vcan.sh could not
# clean up (its EXIT trap stops QEMU).
set -m
pids=()
trap 'for p in "${pids[@]}"; do kill -TERM -- "-$p" 2>/dev/null; done; wait; exit 130' INT TERM
for n in 1 2; do
  if [ "$n" = 1 ]; then sel=(-R "$GROUP1"); else sel=(-E "$GROUP1"); fi
  ( run_group "$n" "${sel[@]}" 2>&1 | sed -u "s/^/[vcan-$n] /"; exit "${PIPESTATUS[0]}" ) &
  pids+=($!)
done
rc=0
for n in 1 2; do
  wait "${pids[n-1]}"; r=$?
  echo "vcan-tests: group $n exit status $r"
  [ "$rc" -ne 0 ] || rc=$r
done
exit "$rc"
