#!/usr/bin/env bash
# One docking session against the virtual rig, as on the rig PC: dockhil-vrig on vcan0..vcan5,
# dockhild running connect -> home -> tare -> armed -> running -> stopping -> done (auto
# arm/start in config/validation.yaml) and writing its own complete LCM log, lcm-logger
# recording the same channels from UDP multicast beside it; then the run summary, the two logs
# compared (tools/log_check.py) and plots of the complete log. Needs the vcan interfaces:
# tools/run.sh calls it through tools/with-vcan.sh. Extra arguments go to dockhild (e.g.
# --set compensation.kp=0.8).
#
# Output (OUT, default runs/latest): session.lcmlog (the daemon's complete log,
# executive.telemetry.log_file), udp.lcmlog (lcm-logger's), log_check.json (per channel:
# messages, seq gaps in the complete log, messages the UDP logger missed), summary.json,
# daemon.log, rig.log and plots/{force,displacement,legs,loop}.png.
# Exit status: dockhild's; or 6 when dockhild succeeded but its complete log is missing or has
# a seq gap. UDP losses are reported, not fatal (multicast drops under load in the QEMU guest).
# Environment: DOCKHIL_BUILD (default build/release), DOCKHIL_CONFIG, OUT.
set -uo pipefail
cd "$(dirname "$0")/.."
BUILD=${DOCKHIL_BUILD:-build/release}
CFG=${DOCKHIL_CONFIG:-config/validation.yaml}
OUT=${OUT:-runs/latest}
URL="udpm://239.255.76.67:7667?ttl=0"
mkdir -p "$OUT/plots"
rm -f "$OUT/session.lcmlog" "$OUT/udp.lcmlog" "$OUT/log_check.json"

# LCM multicast on loopback (inside the QEMU guest lo is the only interface).
ip link set lo up 2>/dev/null || true
ip route add 224.0.0.0/4 dev lo 2>/dev/null || true
sysctl -qw net.core.rmem_max=67108864 2>/dev/null || true  # lcm-logger must not lose datagrams
sysctl -qw net.core.netdev_max_backlog=100000 2>/dev/null || true  # nor loopback drop bursts

"$BUILD/dockhil-vrig" --config "$CFG" --idle-exit 30 >"$OUT/rig.log" 2>&1 &
rig=$!
lcm-logger --lcm-url="$URL&recv_buf_size=33554432" -f "$OUT/udp.lcmlog" >/dev/null 2>&1 &
logger=$!
"$BUILD/dockhild" --config "$CFG" --summary "$OUT/summary.json" \
  --set "executive.telemetry.log_file=$OUT/session.lcmlog" "$@" 2>&1 | tee "$OUT/daemon.log"
rc=${PIPESTATUS[0]}
sleep 0.5  # the last datagrams still on their way to lcm-logger
kill -INT "$logger" 2>/dev/null
kill "$rig" 2>/dev/null
wait 2>/dev/null

/usr/bin/python3 tools/log_check.py "$OUT/session.lcmlog" --udp "$OUT/udp.lcmlog" \
  --types "$BUILD/lcmtypes/python" --json "$OUT/log_check.json"
check=$?
/usr/bin/python3 tools/plot_log.py "$OUT/session.lcmlog" --types "$BUILD/lcmtypes/python" --out "$OUT/plots" ||
  echo "session: plotting the log failed" >&2
echo "session: dockhild exit $rc; summary $OUT/summary.json, log $OUT/session.lcmlog (UDP: $OUT/udp.lcmlog," \
     "compared in $OUT/log_check.json), plots $OUT/plots/"
if [ "$rc" -eq 0 ] && [ "$check" -ne 0 ]; then
  echo "session: the daemon's complete log is missing or incomplete (tools/log_check.py exit $check)" >&2
  rc=6
fi
exit "$rc"
