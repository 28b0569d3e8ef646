#!/usr/bin/env bash
# The test command: installs dependencies, builds with warnings as errors, runs every test suite:
# first everything but the label vcan on the host; then, at the same time, the vcan-labelled tests
# with real SocketCAN vcan0..vcan5 (natively, or in a QEMU guest when this kernel has no SocketCAN;
# docs/vcan.md) and the libFuzzer harnesses (the `fuzz` preset: clang, ASan/UBSan, each harness
# bounded by a run count; docs/fuzzing.md) on the CPUs the guest leaves (one fewer than nproc,
# at least one). The guest's TCG runs in one host thread, so the two share the machine instead of
# one waiting for the other; the vcan output is streamed once the fuzzers are done (it is kept
# in a file until then). Exit status non-zero when anything failed; every part always runs.
# DOCKHIL_TEST_SERIAL=1 runs the fuzzers first and the vcan suite after, alone.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
bash tools/build.sh ci

rc=0
# What failed, printed again at the end (a long log's middle is where a CI view cuts it).
failures=$(mktemp)
vcan_log=$(mktemp)
vcan_pid=""
cleanup() {
  if [ -n "$vcan_pid" ] && kill -0 "$vcan_pid" 2>/dev/null; then kill -TERM "$vcan_pid" 2>/dev/null; wait "$vcan_pid" 2>/dev/null; fi
  rm -f "$failures" "$vcan_log"
}
trap cleanup EXIT
ctest --preset ci -LE vcan -j "$(nproc)" || { rc=1; python3 tools/ctest_failures.py build/ci >> "$failures" || true; }

run_vcan() {
  bash tools/with-vcan.sh --ifaces vcan0,vcan1,vcan2,vcan3,vcan4,vcan5 -- \
    ctest --test-dir build/ci -L vcan --output-on-failure --no-tests=error
}
jobs=$(nproc)
if [ "${DOCKHIL_TEST_SERIAL:-0}" != 1 ]; then
  echo "test.sh: vcan-labelled tests (tools/with-vcan.sh) started; their output follows the fuzz harnesses'"
  run_vcan >"$vcan_log" 2>&1 &
  vcan_pid=$!
  jobs=$(( jobs > 1 ? jobs - 1 : 1 ))
fi
echo "test.sh: fuzz harnesses (preset fuzz, label fuzz; docs/fuzzing.md), $jobs job(s)"
if DOCKHIL_BUILD_JOBS=$jobs bash tools/build.sh fuzz; then
  ctest --preset fuzz -j "$jobs" --no-tests=error || { rc=1; python3 tools/ctest_failures.py build/fuzz >> "$failures" || true; }
else
  echo "test.sh: the fuzz build failed" >&2
  rc=1
fi
echo "test.sh: vcan-labelled tests (tools/with-vcan.sh)"
if [ -n "$vcan_pid" ]; then
  # What the guest printed so far, then the rest as it comes, until it ends.
  tail -n +1 -f --pid="$vcan_pid" "$vcan_log"
  wait "$vcan_pid" || rc=1
  vcan_pid=""
else
  run_vcan || rc=1
fi
if [ "$rc" -ne 0 ]; then
  if [ -s "$failures" ]; then
    echo "test.sh: what failed on the host and in the fuzz harnesses (tools/ctest_failures.py):" >&2
    cat "$failures" >&2
  fi
  echo "test.sh: FAILED" >&2
fi
exit "$rc"
