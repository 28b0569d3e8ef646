#!/usr/bin/env bash
# Configures and builds dockhil with a CMake preset (default: release). Used by run.sh and test.sh.
# DOCKHIL_BUILD_JOBS: parallel jobs (default nproc).
set -euo pipefail
cd "$(dirname "$0")/.."
preset="${1:-release}"
jobs=${DOCKHIL_BUILD_JOBS:-$(nproc)}
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || { echo "build.sh: DOCKHIL_BUILD_JOBS must be a positive whole number, got '$jobs'" >&2; exit 2; }
cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset" -j "$jobs"
