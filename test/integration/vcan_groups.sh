#!/usr/bin/env bash
# tools/vcan-tests.sh splits the vcan suite between two QEMU guests: every vcan test of the build
# tree (as ctest itself lists the label) runs in exactly one group, group 1 is the balanced list
# the script documents, and bad arguments are refused; tools/with-vcan.sh --mode qemu
# --print-mode names the mode and a bad --mode is refused. Runs nothing in a guest.
#   vcan_groups.sh BUILD_DIR
set -u
build=$1
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }

listed=$(bash tools/vcan-tests.sh --list "$build") || fail "--list exited $?"
want=$(ctest --test-dir "$build" -N -L vcan | sed -n 's/^ *Test *#[0-9]*: //p' | sort)
[ -n "$want" ] || fail "ctest lists no vcan test in $build"
got=$(awk '{print $2}' <<<"$listed" | sort)
[ "$got" = "$want" ] || fail "the groups do not hold ctest's vcan tests once each:
  groups: $(tr '\n' ' ' <<<"$got")
  ctest:  $(tr '\n' ' ' <<<"$want")"
dups=$(awk '{print $2}' <<<"$listed" | sort | uniq -d)
[ -z "$dups" ] || fail "in both groups: $dups"
g1=$(awk '$1 == 1 {print $2}' <<<"$listed" | sort | tr '\n' ' ')
[ "$g1" = "daemon_faults_e2e vcan_calibrate vcan_scenarios " ] ||
  fail "group 1 is '$g1', not the three tests its balance was measured with (renamed? update GROUP1)"
bad=$(awk '$1 != 1 && $1 != 2' <<<"$listed")
[ -z "$bad" ] || fail "lines without group 1 or 2: $bad"

out=$(bash tools/vcan-tests.sh 2>&1); rc=$?
[ "$rc" -eq 2 ] && grep -q "usage: .*vcan-tests.sh \[--list\] BUILD_DIR" <<<"$out" || fail "no argument: $rc, $out"
out=$(bash tools/vcan-tests.sh /nonexistent/build 2>&1); rc=$?
[ "$rc" -eq 2 ] && grep -q "no build directory /nonexistent/build" <<<"$out" || fail "missing dir: $rc, $out"
empty=$(mktemp -d "${TMPDIR:-/tmp}/vcan_groups.XXXXXX"); trap 'rm -rf "$empty"' EXIT
out=$(bash tools/vcan-tests.sh "$empty" 2>&1); rc=$?
[ "$rc" -eq 2 ] && grep -q "test/CTestTestfile.cmake missing" <<<"$out" || fail "not a build dir: $rc, $out"
out=$(DOCKHIL_VCAN_GUESTS=3 bash tools/vcan-tests.sh "$build" 2>&1); rc=$?
[ "$rc" -eq 2 ] && grep -q "DOCKHIL_VCAN_GUESTS must be 1 or 2" <<<"$out" || fail "DOCKHIL_VCAN_GUESTS=3: $rc, $out"

out=$(bash tools/with-vcan.sh --mode qemu --print-mode 2>&1); rc=$?
[ "$rc" -eq 0 ] && [ "$out" = qemu ] || fail "--mode qemu --print-mode: $rc, '$out'"
# (Not the auto probe: natively it would create vcan0..vcan5 for a moment while the host suite
# runs, and daemon_cli_errors expects vcan0 to be missing.)
out=$(bash tools/with-vcan.sh --mode sideways --print-mode 2>&1); rc=$?
[ "$rc" -eq 2 ] && grep -q "mode must be auto, native or qemu" <<<"$out" || fail "--mode sideways: $rc, $out"

if [ "$fails" -ne 0 ]; then echo "vcan_groups: $fails check(s) failed"; exit 1; fi
echo "vcan_groups: all checks passed ($(wc -l <<<"$listed") vcan tests in two groups)"
