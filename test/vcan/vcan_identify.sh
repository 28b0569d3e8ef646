#!/usr/bin/env bash
# dockhil identify over CAN (issue 9): dockhil-vrig with the realistic preset (per-leg spread,
# payload, friction, backlash, resonance, compliant mount: the virtual rig's drives run the same
# leg model as the in-process plant) on vcan0..vcan5, `dockhil identify --backend can`; the
# identified S(s) and lost motion of every leg equal the in-process identification (1e-6 relative), and an
# excitation beyond a limit is refused before anything is sent to the drives.
# Usage: vcan_identify.sh DOCKHIL DOCKHIL_VRIG. Exit 77 (skipped) without vcan.
set -u
DOCKHIL=$1
VRIG=$2
CFG=config/presets/realistic.yaml
# A short excitation (3.5 s of run: 1 s periods from 1 Hz, 2 measured): the lockstep CAN run is
# slow under QEMU.
SHORT=(--period 1 --periods 2 --fmin 1)
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
vcan_init vcan_identify
rig_pid=""
vcan_on_exit() { [ -n "$rig_pid" ] && kill "$rig_pid" 2>/dev/null; }
failed=0
"$VRIG" --config "$CFG" --idle-exit 30 >"$tmp/rig.out" 2>&1 &
rig_pid=$!
"$DOCKHIL" identify --config "$CFG" "${SHORT[@]}" --backend can --quiet --out "$tmp/can.yaml" --json "$tmp/can.json" >"$tmp/can.out" 2>&1
rc=$?
kill "$rig_pid" 2>/dev/null
wait "$rig_pid" 2>/dev/null
rig_pid=""
cat "$tmp/can.out"
if [ "$rc" -ne 0 ]; then echo "FAIL: identify --backend can exit $rc"; cat "$tmp/rig.out"; failed=1; fi
"$DOCKHIL" identify --config "$CFG" "${SHORT[@]}" --quiet --out "$tmp/local.yaml" --json "$tmp/local.json" >/dev/null 2>&1 ||
  { echo "FAIL: in-process identify"; failed=1; }
/usr/bin/python3 - "$tmp/can.json" "$tmp/local.json" <<'PY' || failed=1
import json, sys
can, loc = (json.load(open(p)) for p in sys.argv[1:3])
bad = 0
for a, b in zip(can["legs"], loc["legs"]):
    # Both rigs report whole encoder counts (0.1 um) of the same leg model at the same instants.
    for k in ("wn_hz", "zeta", "delay_s", "wr_hz"):
        if abs(a[k] - b[k]) > 1e-6 * max(abs(b[k]), 1e-3):
            print(f"FAIL: leg {a['leg']} {k}: can {a[k]!r} vs in process {b[k]!r}"); bad = 1
# The reversal test (same session, after the multisine): lost motion and ramp lag per leg.
for a, b in zip(can["lost_motion"], loc["lost_motion"]):
    for k in ("half_width_m", "lag_s"):
        if abs(a[k] - b[k]) > 1e-6 * max(abs(b[k]), 1e-6):
            print(f"FAIL: leg {a['leg']} lost motion {k}: can {a[k]!r} vs in process {b[k]!r}"); bad = 1
if len(can["lost_motion"]) != 6: print("FAIL: not six lost-motion fits"); bad = 1
# The F/T noise at rest (the tare's samples, over the CAN F/T stream): the same sensor model and
# seed behind both, so the same figure within the CAN frame's force resolution.
if not (can["force_noise_samples"] >= 50 and abs(can["force_noise_N"] - loc["force_noise_N"]) <= 0.1 * loc["force_noise_N"]):
    print(f"FAIL: force noise at rest: can {can['force_noise_N']!r} ({can['force_noise_samples']} samples) vs in process "
          f"{loc['force_noise_N']!r} ({loc['force_noise_samples']})"); bad = 1
if can["estimator"] or loc["estimator"]: print("FAIL: the preset's 0.03 N turned the estimator on"); bad = 1
if len(can["legs"]) != 6: print("FAIL: not six legs"); bad = 1
print("PASS: CAN identification equals the in-process one" if not bad else "")
sys.exit(bad)
PY
# Refused before the session: no rig needed, nothing sent (the rig is not even running).
out=$("$DOCKHIL" identify --config "$CFG" --backend can --amplitude 0.004 --quiet --connect-timeout 1 --out "$tmp/x.yaml" 2>&1)
rc=$?
if [ "$rc" -eq 2 ] && grep -q "refused before the session" <<<"$out"; then echo "PASS: refusal over CAN"; else
  echo "FAIL: refusal over CAN: exit $rc: $out"; failed=1; fi
echo "vcan_identify: $([ $failed -eq 0 ] && echo '2 passed, 0 failed' || echo '0 passed, 1 failed')"
exit $failed
