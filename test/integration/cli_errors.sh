#!/usr/bin/env bash
# Runs the dockhil CLI with bad input and checks the exit status and the error text.
set -u
bin="$1"
collide="$2"  # rig_case_collide
fails=0
passes=0
expect() {  # expect STATUS REGEX -- ARGS...
  local want="$1" regex="$2"
  shift 3
  local out status
  out=$("$bin" "$@" 2>&1)
  status=$?
  if [ "$status" -ne "$want" ] || ! grep -Eq -- "$regex" <<<"$out"; then
    echo "FAIL: dockhil $* -> status $status (want $want), output:"
    echo "$out" | sed 's/^/    /'
    fails=$((fails + 1))
  else
    passes=$((passes + 1))
  fi
}
expect 2 "unknown option '--bogus'" -- validate --bogus
expect 2 "--config needs a value" -- validate --config
expect 2 "unknown command 'frobnicate'" -- frobnicate
expect 2 "has no key 'contact.stiff'" -- validate --set contact.stiff=3
expect 2 "contact.stiffness_N_per_m: expected a number > 0, got -5" -- validate --set contact.stiffness_N_per_m=-5
expect 2 "cannot open the configuration file" -- validate --config /nonexistent.yaml
expect 2 "expected one of \{none, lead, predict, lead\+predict\}" -- validate --set compensation.mode=smith
expect 2 "configuration error: .*/: is a directory, expected a configuration file" -- validate --config "$(dirname "$bin")/"
expect 2 "cannot write --json file '/missing/dir/x': No such file or directory" -- validate --json /missing/dir/x
# An error before the end leaves an existing --json file as it was (written whole or not at all).
keep=$(mktemp)
echo '{"earlier": "results"}' >"$keep"
expect 2 "has no key 'contact.stiff'" -- validate --json "$keep" --set contact.stiff=3
expect 2 "contact.stiff" -- scenario run config/scenarios/seed001_condition1.yaml --json "$keep" --set contact.stiff=3
if [ "$(cat "$keep")" = '{"earlier": "results"}' ] && [ ! -e "$keep.partial" ]; then
  passes=$((passes + 1))
else
  echo "FAIL: the --json file was changed on an error: $(head -c 200 "$keep")"
  fails=$((fails + 1))
fi
rm -f "$keep"
expect 2 "executive.run_s: expected a number \[0, 3600\] s" -- validate --set executive.run_s=1e12
expect 2 "can.heartbeat.drive_consumer_ms: 0 switches off.*can.heartbeat.allow_no_consumer: true" -- \
  validate --set can.heartbeat.drive_consumer_ms=0
expect 0 "result +PASS" -- validate --set can.heartbeat.allow_no_consumer=true --set can.heartbeat.drive_consumer_ms=0
expect 1 "result +FAIL" -- validate --set compensation.mode=none
# The F/T sensor's ids may not be a drive's on the same bus (the sensor driver sees frames first).
expect 2 "can.sensor: the F/T sensor's id 0x186 is also drive 6 \\(node 6\\) TPDO1 on its bus" -- validate --set can.sensor.data_base_id=0x185
expect 2 "can.sensor: the F/T sensor's id 0x706 is also drive 6 \\(node 6\\) heartbeat on its bus" -- validate --set can.sensor.command_id=0x706
expect 0 "result +PASS" -- validate
expect 0 "Usage: dockhil" -- --help
# identify and calibrate (issue 9): bad flags, refused excitations (nothing moves), a short run each.
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf 'include: %s/config/validation.yaml\ncompensation:\n  measured_force_noise_N: 0.5\n' "$PWD" >"$tmp/noisy.yaml"
expect 2 "unknown option '--bogus' for identify" -- identify --bogus
expect 2 "excitation refused before the session: peak leg acceleration .* exceeds" -- identify --amplitude 0.003 --quiet --out "$tmp/x.yaml"
expect 2 "only 4 distinct lines" -- identify --fmax 2 --quiet --out "$tmp/x.yaml"
expect 2 "--legs takes leg numbers 1..6" -- identify --legs 7
expect 2 "--estimator must be auto, on or off, not 'maybe'" -- identify --estimator maybe
expect 2 "--reversal-speeds needs two speeds or more" -- identify --reversal-speeds 0.001
expect 2 "--reversal-speeds needs a number" -- identify --reversal-speeds 0.001,fast
expect 2 "--reversal-amplitude needs a number" -- identify --reversal-amplitude 0.02
expect 2 "reversal test: a move is shorter than its ramps" -- identify --reversal-amplitude 0.00001 --quiet --out "$tmp/x.yaml"
expect 2 "--target-er needs a percentage" -- calibrate --target-er -1
expect 2 "--backend must be inprocess or can, not 'vcan'" -- calibrate --backend vcan
expect 2 "scenario.approach_ramp_s: 0.3 s is more than half the time to contact \(0.005 m gap at 0.01 m/s, thrust up to 0 m/s\^2: 0.5 s\)" -- validate --set scenario.approach_ramp_s=0.3
# with a thrust the time to contact is shorter: 0.005 m at 0.01 m/s and 2 m/s^2 (600 N on 300 kg) closes in
# (-0.01 + sqrt(1e-4 + 0.02)) / 2 = 0.0659 s, so a 0.05 s ramp is more than half of it
expect 2 "scenario.approach_ramp_s: 0.05 s is more than half the time to contact \(0.005 m gap at 0.01 m/s, thrust up to 2 m/s\^2: 0.0658" -- validate --set "spacecraft.passive.thrust_N=[0, 0, 600]"
expect 2 "scenario.approach_ramp_s: an approach ramp needs contact.mode: unilateral" -- validate --set contact.mode=bilateral
expect 2 "scenario.approach_ramp_s: an approach ramp needs a gap at the start" -- validate --set 'scenario.initial_P_in_A={position_m: [0, 0, 0]}'
expect 2 "scenario.approach_ramp_s: expected a number \[0, 1\]" -- validate --set scenario.approach_ramp_s=-1
expect 2 "--connect-timeout" -- calibrate --backend can --connect-timeout -1
# Calibration that cannot start (the first run faults) is exit 4, not 1 ("targets not met").
expect 4 "the first run failed: leg_acceleration" -- calibrate --set executive.safety.leg_accel_mps2=1 --out "$tmp/x.yaml"
expect 4 "the first runs failed: leg_acceleration" -- calibrate --case executive.safety.leg_accel_mps2=1 --out "$tmp/x.yaml"
expect 2 "--case needs KEY=VALUE\[;KEY=VALUE...\], not 'foo'" -- calibrate --case foo
expect 2 "--case 'contact.stifnes=1': .*has no key 'contact.stifnes'" -- calibrate --case contact.stifnes=1 --out "$tmp/x.yaml"
expect 2 "--tune-transition needs --case" -- calibrate --tune-transition --out "$tmp/x.yaml"
expect 2 "--pool-held is for the single-case search" -- calibrate --pool-held --case contact.stiffness_N_per_m=5e4 --out "$tmp/x.yaml"
expect 2 "--pool-held pools the repeats of a held point: it needs repeats .*not 1" -- calibrate --pool-held --repeats 1 --out "$tmp/x.yaml"
expect 2 "--extend-close-trials needs --case" -- calibrate --extend-close-trials --out "$tmp/x.yaml"
expect 2 "--extend-close-trials adds repeats at close decisions: it needs repeats .*not 1" -- calibrate --extend-close-trials --repeats 1 --case contact.stiffness_N_per_m=5e4 --out "$tmp/x.yaml"
expect 2 "--repeats needs a whole number from 1 to 100, not '0'" -- calibrate --repeats 0 --out "$tmp/x.yaml"
expect 2 "--repeats needs a whole number from 1 to 100, not '-3'" -- calibrate --repeats -3 --out "$tmp/x.yaml"
expect 2 "--repeats needs a whole number from 1 to 100, not '2.5'" -- calibrate --repeats 2.5 --out "$tmp/x.yaml"
expect 2 "--repeats needs a value" -- calibrate --repeats
expect 2 "--repeats needs a whole number from 1 to 100, not '101'" -- calibrate --repeats 101 --case contact.stiffness_N_per_m=5e4 --out "$tmp/x.yaml"
expect 2 "compensation.measured_force_noise_N: expected a number >= 0" -- \
  validate --config "$tmp/noisy.yaml" --set compensation.measured_force_noise_N=-1
# Two cases that drive different rigs under one rig fingerprint (an FNV-1a collision found by
# rig_case_collide among neighbouring values of the contact stiffness) are refused over CAN
# before any session (the rig could not tell them apart).
if pair=$("$collide" config/validation.yaml contact.stiffness_N_per_m); then
  read -r ka kb <<<"$pair"
  ca="contact.stiffness_N_per_m=$ka" cb="contact.stiffness_N_per_m=$kb"
  expect 2 "--case '${ca//./\\.}' and --case '${cb//./\\.}' drive different rigs under one rig fingerprint \\(FNV-1a collision\\)" -- \
    calibrate --backend can --case "$ca" --case "$cb" --out "$tmp/x.yaml"
else
  echo "FAIL: rig_case_collide found no colliding pair"
  fails=$((fails + 1))
fi
expect 2 "--amplitude needs .*or 'contact'.*not 'foo'" -- identify --amplitude foo
expect 2 "--amplitude contact needs an approach speed \(scenario.initial_twist_in_A.linear_mps" -- \
  identify --amplitude contact --set "scenario.initial_twist_in_A.linear_mps=[0,0,0]" --quiet --out "$tmp/x.yaml"
expect 0 "S\(s\) for the compensation: wn 1(4\.99|5\.00)" -- identify --quiet --legs 2 --out "$tmp/i.yaml"
expect 0 "result +PASS" -- validate --config "$tmp/i.yaml"
expect 0 "targets met" -- calibrate --set compensation.platform.delay_s=0.0025 --out "$tmp/c.yaml"
# The recorded F/T noise (as identify writes it) sets calibrate's default repeats; --repeats 1 overrides it.
expect 0 "4 runs per iteration \(the recorded F/T noise 0.5.* N > 0.05 N\), each on the next sensor.seed from 42" -- \
  calibrate --config "$tmp/noisy.yaml" --out "$tmp/c.yaml"
expect 0 "run +delay ms +kp +R +e_r % +e_f %" -- calibrate --config "$tmp/noisy.yaml" --repeats 1 --out "$tmp/c.yaml"
# dockhil scenario (docs/scenarios.md)
expect 2 "scenario needs 'run FILE...'" -- scenario
expect 2 "scenario run needs at least one scenario FILE" -- scenario run
expect 2 "unknown option '--bogus' for scenario run" -- scenario run --bogus config/scenarios/seed001_condition1.yaml
expect 2 "cannot open the configuration file" -- scenario run /nonexistent.yaml
expect 2 "set spacecraft.passive.mass_kg=3: the scenario file gives the rig's spacecraft section" -- \
  scenario run config/scenarios/seed000_frontal.yaml --set spacecraft.passive.mass_kg=3
expect 2 "--backend must be inprocess, can or multibody" -- scenario run config/scenarios/seed001_condition1.yaml --backend serial
# The rig-less reference (--backend multibody) has no rig: the rig's keys and CAN options are refused.
expect 2 "--set compensation.mode=none: --backend multibody has no rig" -- \
  scenario run config/scenarios/seed000_frontal.yaml --backend multibody --set compensation.mode=none
expect 2 "--connect-timeout is a CAN option; --backend multibody has no buses" -- \
  scenario run config/scenarios/seed000_frontal.yaml --backend multibody --connect-timeout 5
expect 2 "--step is the multibody backend's contact sub-step; it needs --backend multibody" -- \
  scenario run config/scenarios/seed000_frontal.yaml --step 1e-5
expect 2 "--step: the contact sub-step must be > 0 and at most 1e-3 s" -- \
  scenario run config/scenarios/seed000_frontal.yaml --backend multibody --step 0.01
# It says what it is, and seed 001's figures pass on it (docs/scenarios.md).
expect 0 "reference +rig-less \(no HIL\)" -- scenario run config/scenarios/seed001_condition1.yaml --backend multibody --no-series
# A limit the scenario hits ends the run as the fault it is (exit 4), with the figure lines.
# Condition 1: the 560 N thrust takes the relative speed to 0.48 m/s by the capture (0.84 s),
# at the URDF's 0.5 m/s (the file ends the run at the capture: done, exit 0); with the legs
# limited to 0.45 m/s a leg target passes that before the capture (docs/scenarios.md).
expect 0 "result +PASS" -- scenario run config/scenarios/seed001_condition1.yaml --no-series
expect 4 "FAULT +leg_velocity: leg [0-9] at 0.45[0-9]+ m/s beyond 0.4500 m/s" -- \
  scenario run config/scenarios/seed001_condition1.yaml --set executive.safety.leg_velocity_mps=0.45
# With the reference's 5 mm following window (the scenario's rig opens it to 12 mm): a drive lags
# its target by more than 5 mm for 20 ms (the in-process drives' following-error check, as the
# emulated CANopen drives have it).
expect 4 "FAULT +drive: drive [0-9] \(in process\) following error, code 0x8611" -- \
  scenario run config/scenarios/seed001_condition1.yaml --set actuator.following_error.window_m=0.005
# A failed --plot does not hide the scenario's fault (exit 4 before the plot's 2).
printf 'import sys\nsys.exit(3)\n' >"$tmp/failing_plot.py"
export DOCKHIL_PLOT_SCENARIO="$tmp/failing_plot.py"
expect 4 "FAULT +leg_velocity: leg [0-9] at" -- \
  scenario run config/scenarios/seed001_condition1.yaml --set executive.safety.leg_velocity_mps=0.45 --plot "$tmp/plots"
unset DOCKHIL_PLOT_SCENARIO
# The oblique scenario alone: its comparison with the frontal one is NOT CHECKED, not a FAIL.
expect_not_checked() {
  local out
  out=$("$bin" scenario run config/scenarios/seed000_oblique.yaml 2>&1)
  if grep -Eq "seed000_frontal \(not run in this batch\).*NOT CHECKED$" <<<"$out" &&
    grep -Eq "result +(PASS|FAIL) \(1 figure NOT CHECKED" <<<"$out" && ! grep -q "seed000_frontal.*FAIL$" <<<"$out"; then
    passes=$((passes + 1))
  else
    echo "FAIL: the oblique scenario alone should show its frontal comparison NOT CHECKED:"
    echo "$out" | sed 's/^/    /'
    fails=$((fails + 1))
  fi
}
expect_not_checked
# Whose limit a figure is: dockhil's own criterion and dockhil's tolerance print as such
# (seed 000 on the rig-less reference; the frontal run, captured with its dwell and its angle
# corrected, passes: exit 0, 6 s; the oblique's figures fail: exit 1, 0.2 s).
expect 0 "final_angle_deg: dockhil's criterion <= 0.5, dockhil [0-9.e+-]+  \[seed 000" -- \
  scenario run config/scenarios/seed000_frontal.yaml --backend multibody --no-series
expect 1 "peak_contact_force_whole_run_N: published 280, tolerance \+- 25 % \(dockhil's\), dockhil [0-9.]+  \[seed 000" -- \
  scenario run config/scenarios/seed000_oblique.yaml --backend multibody --no-series
# Copies of seed 001 condition 2 (its rig and mechanisms by absolute path) with a partner beside.
src=$PWD/config/scenarios
c2() { sed -e "s#^rig: rigs/#rig: $src/rigs/#" -e "s#file: mechanisms/#file: $src/mechanisms/#" "$src/seed001_condition2.yaml"; }
c2 >"$tmp/c1.yaml"
# NOT CHECKED (the partner c1 not run) is neither a pass nor a failure: exit 0, as the usage says.
{ c2; echo '  - {quantity: peak_contact_force_N, greater_than: c1, source: "test"}'; } >"$tmp/c2.yaml"
expect 0 "result +PASS \(1 figure NOT CHECKED, neither a pass nor a failure" -- scenario run "$tmp/c2.yaml" --no-series
# A capture time the run did not produce (0.1 s: no capture) is a FAIL with its reason.
c2 | sed 's/^duration_s: .*/duration_s: 0.1/' >"$tmp/c3.yaml"
expect 1 "capture_time_s: published <= 1, dockhil n/a \(not captured\)  \[.*FAIL" -- scenario run "$tmp/c3.yaml" --no-series
# A partner that names no scenario file beside the file: refused at load (file:line:col, key).
{ c2; echo '  - {quantity: peak_contact_force_N, greater_than: c9, source: "test"}'; } >"$tmp/c4.yaml"
expect 2 "c4.yaml:[0-9]+:[0-9]+: figures\[[0-9]+\]\.greater_than: 'c9' names no scenario file beside this one" -- \
  scenario run "$tmp/c4.yaml"
# A start pose with the mechanisms in contact: refused at load, naming initial.P_in_A.
c2 | sed 's/P_in_A: {position_m: \[0.0, 0.0, [0-9.]*\]/P_in_A: {position_m: [0.0, 0.0, 0.03]/' >"$tmp/c5.yaml"
expect 2 "c5.yaml:[0-9]+:[0-9]+: initial\.P_in_A: the mechanisms are already in contact at the start pose: penetration [0-9.]+ mm" -- \
  scenario run "$tmp/c5.yaml"
# Clear at initial.P_in_A but not where the rig starts: the compensator's first command (predict:
# 0.943 mm ahead at 0.05 m/s) is 0.843 mm into the face. Refused before any rig is set up, naming
# initial.P_in_A; the rig-less reference (which starts at initial.P_in_A) runs it.
cat >"$tmp/c6.yaml" <<EOF6
name: ball 0.1 mm off the face at 0.05 m/s
source: test
rig: $PWD/config/validation.yaml
set: [compensation.mode=predict, compensation.predictor_order=2]
spacecraft:
  active: {mass_kg: 300.0, inertia_kgm2: [[40, 0, 0], [0, 40, 0], [0, 0, 30]], port_in_body: {position_m: [0, 0, 0.6]}}
  passive: {mass_kg: 300.0, inertia_kgm2: [[40, 0, 0], [0, 40, 0], [0, 0, 30]], port_in_body: {position_m: [0, 0, -0.6]}}
initial:
  P_in_A: {position_m: [0.0, 0.0, 0.0001]}
  twist_in_A: {linear_mps: [0.0, 0.0, -0.05], angular_radps: [0.0, 0.0, 0.0]}
duration_s: 0.05
contact:
  model: geometric
  law: {type: linear, stiffness_N_per_m: 1.0e6}
  active: {name: face, shapes: [{name: plane, type: halfspace}]}
  passive: {name: ball, shapes: [{name: ball, type: sphere, radius_m: 0.05, pose: {position_m: [0, 0, 0.05]}}]}
EOF6
expect 2 "c6.yaml:[0-9]+:[0-9]+: initial\.P_in_A: the platform's start pose puts the mechanisms in contact: penetration 0\.843 mm \(face\.plane on ball\.ball" -- \
  scenario run "$tmp/c6.yaml" --no-series
expect 0 "result +PASS" -- scenario run "$tmp/c6.yaml" --backend multibody --no-series
expect 2 "--plot needs the series" -- scenario run config/scenarios/seed001_condition1.yaml --plot /tmp --no-series
# Start-up notes (app::printStartupNotes): each said once, on stderr, before the runs.
expect_once() {  # expect_once STATUS TEXT -- ARGS...: exit STATUS and the fixed TEXT on exactly one line
  local want="$1" text="$2"
  shift 3
  local out status n
  out=$("$bin" "$@" 2>&1)
  status=$?
  n=$(grep -cF -- "$text" <<<"$out")
  if [ "$status" -ne "$want" ] || [ "$n" -ne 1 ]; then
    echo "FAIL: dockhil $* -> status $status (want $want), '$text' $n times (want 1), output:"
    echo "$out" | sed 's/^/    /'
    fails=$((fails + 1))
  else
    passes=$((passes + 1))
  fi
}
# A <collision> on a link the interference check does not take (a bracket on the top plate):
# without a check the reference runs as before and says so once; a check that takes its sizes
# from the URDF refuses it (exit 2).
sed 's#</robot>#<link name="bracket"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link><joint name="bracket_fixed" type="fixed"><parent link="top_link"/><child link="bracket"/><origin xyz="0.3 0 0.05"/></joint></robot>#' \
  config/stewart.urdf >"$tmp/bracket.urdf"
expect_once 0 "dockhil validate: note: $tmp/bracket.urdf: link 'bracket' has <collision> that the interference check does not take" -- \
  validate --set "platform.urdf=$tmp/bracket.urdf"
printf 'include: %s/config/validation.yaml\nplatform:\n  urdf: %s\nexecutive:\n  safety:\n    interference: {min_clearance_m: 0.02}\n' \
  "$PWD" "$tmp/bracket.urdf" >"$tmp/bracket_check.yaml"
expect 2 "bracket_check.yaml:[0-9]+:[0-9]+: executive.safety.interference: takes sizes from the platform URDF's <collision>, and .*link 'bracket' has <collision>" -- \
  validate --config "$tmp/bracket_check.yaml"
# A geometric contact whose pair allocates (a cylinder on a cone: GJK/EPA) in dockhil validate's
# in-process plant: the note once, before the two runs of --repeat 2 (both stop at the contact on a
# leg acceleration fault, exit 1: the 1e6 N/m law on the reference platform).
geometric='contact={model: geometric, law: {type: linear, stiffness_N_per_m: 1.0e6, damping_Ns_per_m: 0.0, friction_mu: 0.0},
  active: {name: active, shapes: [{name: post, type: cylinder, radius_m: 0.05, length_m: 0.1, pose: {position_m: [0, 0, -0.05]}}]},
  passive: {name: passive, shapes: [{name: nose, type: cone, radius_m: 0.05, length_m: 0.1, pose: {position_m: [0, 0, 0.05]}}]}}'
expect_once 1 "dockhil validate: note: the contact geometry is not allocation-free: active.post (cylinder) / passive.nose (cone) goes through FCL's GJK/EPA" -- \
  validate --repeat 2 --set "$geometric" --set scenario.approach_ramp_s=0 --set scenario.duration_s=1.0
echo "cli_errors: $passes passed, $fails failed"
[ "$fails" -eq 0 ]
