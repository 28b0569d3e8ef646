#!/usr/bin/env bash
# The test command: installs dependencies, builds with warnings as errors, runs every test suite:
# first everything but the label vcan on the host, then the libFuzzer harnesses (the `fuzz`
# preset: clang, ASan/UBSan, each harness bounded by a run count; docs/fuzzing.md), then the
# vcan-labelled tests with real SocketCAN vcan0..vcan5 (natively, or in QEMU guests when this
# kernel has no SocketCAN; see docs/vcan.md). The suites run one after another; the vcan tests
# share the buses, so they run one at a time in a kernel (tools/vcan-tests.sh: two guests, each
# its own kernel, split the suite between them). Exit status non-zero when anything failed; every
# part always runs.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
bash tools/build.sh ci

rc=0
# What failed, printed again at the end (a long log's middle is where a CI view cuts it).
failures=$(mktemp)
trap 'rm -f "$failures"' EXIT
ctest --preset ci -LE vcan -j "$(nproc)" || { rc=1; python3 tools/ctest_failures.py build/ci >> "$failures" || true; }
echo "test.sh: fuzz harnesses (preset fuzz, label fuzz; docs/fuzzing.md)"
if bash tools/build.sh fuzz; then
  ctest --preset fuzz -j "$(nproc)" --no-tests=error || { rc=1; python3 tools/ctest_failures.py build/fuzz >> "$failures" || true; }
else
  echo "test.sh: the fuzz build failed" >&2
  rc=1
fi
echo "test.sh: vcan-labelled tests (tools/vcan-tests.sh: tools/with-vcan.sh, two QEMU guests at once where the kernel has no SocketCAN)"
bash tools/vcan-tests.sh build/ci || rc=1
if [ "$rc" -ne 0 ]; then
  if [ -s "$failures" ]; then
    echo "test.sh: what failed on the host and in the fuzz harnesses (tools/ctest_failures.py):" >&2
    cat "$failures" >&2
  fi
  echo "test.sh: FAILED" >&2
fi
exit "$rc"
