#!/opt/dockhil/venv/bin/python
"""tools/campaign.py (docs/campaigns.md).

    test_campaign.py DOCKHIL REPO            expansion, Monte Carlo, bad input, runs against the CLI
    test_campaign.py DOCKHIL REPO --dask     the same campaign locally and on a Dask LocalCluster

References: grids written out by hand; the Monte Carlo samples against the distributions'
analytic CDFs (Kolmogorov-Smirnov) and against the documented generator (PCG64 on
SeedSequence([seed, i])); each campaign figure against the same run made directly with
`dockhil validate|calibrate --json`; the Dask run against the local run, file by file.
"""
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import unittest

DOCKHIL = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else None
REPO = os.path.abspath(sys.argv[2]) if len(sys.argv) > 2 else None
DASK = "--dask" in sys.argv
sys.path.insert(0, os.path.join(REPO or ".", "tools"))
import campaign  # noqa: E402
import numpy as np  # noqa: E402

REF = os.path.join(REPO or ".", "config", "validation.yaml")


def write(tmp, text, name="c.yaml"):
    path = os.path.join(tmp, name)
    with open(path, "w") as f:
        f.write(textwrap.dedent(text).replace("REF", REF))
    return path


def run_main(args):
    """campaign.main with its stdout/stderr captured: (exit status, stdout, stderr)."""
    p = subprocess.run([sys.executable, os.path.join(REPO, "tools", "campaign.py")] + args,
                       capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def direct(*args):
    """The same run made with the dockhil CLI itself: its JSON."""
    with tempfile.TemporaryDirectory() as tmp:
        js = os.path.join(tmp, "r.json")
        subprocess.run([DOCKHIL, *args, "--json", js, "--no-series"], capture_output=True, check=False)
        with open(js) as f:
            return json.load(f)


def direct_run(*args):
    """The same run made with the dockhil CLI itself: (exit status, its JSON or None, stdout)."""
    with tempfile.TemporaryDirectory() as tmp:
        js = os.path.join(tmp, "r.json")
        p = subprocess.run([DOCKHIL, *args, "--json", js, "--no-series"], capture_output=True, text=True, check=False)
        data = None
        if os.path.isfile(js) and os.path.getsize(js) > 0:
            with open(js) as f:
                data = json.load(f)
        return p.returncode, data, p.stdout


def fake_dockhil(tmp, result, rc, drop=None):
    """A stand-in dockhil that writes RESULT as its --json and exits RC (the campaign's bookkeeping
    of a result the real scenarios cannot give today: every one stops on a limit). drop: (ARG, KEY):
    when ARG is on its command line, quantity KEY is left out."""
    path = os.path.join(tmp, "fake-dockhil")
    with open(path, "w") as f:
        f.write(f"#!{sys.executable}\nimport json, sys\na = sys.argv\nr = {result!r}\ndrop = {drop!r}\n"
                f"if drop and drop[0] in a:\n    del r[0]['quantities'][drop[1]]\n"
                f"json.dump(r, open(a[a.index('--json') + 1], 'w'))\nsys.exit({rc})\n")
    os.chmod(path, 0o755)
    return path


def ks(xs, cdf):
    """Kolmogorov-Smirnov statistic of the sample xs against the CDF."""
    xs = sorted(xs)
    n = len(xs)
    return max(max((i + 1) / n - cdf(x), cdf(x) - i / n) for i, x in enumerate(xs))


class Expansion(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="campaign-test-")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)

    def test_grid_by_hand(self):
        c = campaign.load_campaign(write(self.tmp, """
            command: validate
            config: REF
            set: {validation.metrics: fit}
            grid:
              compensation.kp: {from: 0.1, to: 0.5, step: 0.2}
              sensor.seed: {from: 1, to: 7, step: 3}
              contact.stiffness_N_per_m: {from: 1.0e5, to: 2.0e5, num: 3}
              scenario.initial_twist_in_A.linear_mps: [[0, 0, -0.01], [0, 0, -0.03]]
            """))
        runs = campaign.expand(c)
        kp, seed, k, v = [0.1, 0.3, 0.5], [1, 4, 7], [1e5, 1.5e5, 2e5], ["[0,0,-0.01]", "[0,0,-0.03]"]
        want = [[f"validation.metrics=fit", f"compensation.kp={a!r}", f"sensor.seed={b}",
                 f"contact.stiffness_N_per_m={c_!r}", f"scenario.initial_twist_in_A.linear_mps={d}"]
                for a in kp for b in seed for c_ in k for d in v]  # last axis fastest
        self.assertEqual([r["sets"] for r in runs], want)
        self.assertEqual([r["index"] for r in runs], list(range(3 * 3 * 3 * 2)))
        self.assertEqual(runs[0]["sets"][1], "compensation.kp=0.1")
        self.assertEqual(runs[18]["sets"][1], "compensation.kp=0.3")  # 0.1 + 1*0.2 rounded, not 0.30000000000000004
        self.assertEqual(runs[1]["sets"][4], "scenario.initial_twist_in_A.linear_mps=[0,0,-0.03]")
        self.assertEqual(runs[2]["sets"][3], "contact.stiffness_N_per_m=150000.0")

    def test_range_end_and_descending(self):
        c = campaign.load_campaign(write(self.tmp, """
            command: validate
            grid:
              a: {from: 15, to: 13.5, step: -0.5}
              b: {from: 0, to: 1, step: 0.4}
            """))
        self.assertEqual(c["grid"][0][1], [15.0, 14.5, 14.0, 13.5])
        self.assertEqual(c["grid"][1][1], [0.0, 0.4, 0.8])  # 1 is not reached: not included

    def test_monte_carlo_statistics(self):
        n = 3000
        c = campaign.load_campaign(write(self.tmp, f"""
            command: validate
            monte_carlo:
              n: {n}
              seed: 7
              parameters:
                u: {{uniform: [2, 5]}}
                g: {{normal: [10, 2]}}
                t: {{normal: [0, 1], min: -0.5, max: 1.0}}
                l: {{log_uniform: [1.0e4, 1.0e6]}}
                c: {{choice: [a, b, c]}}
                s: {{sequence: 100}}
                v: [0, {{uniform: [-1, 1]}}]
            """))
        runs = campaign.expand(c)
        self.assertEqual(len(runs), n)
        col = {k: [r["values"][k] for r in runs] for k in ("u", "g", "t", "l", "c", "s")}
        crit = 1.63 / math.sqrt(n)  # KS at the 1 % level
        self.assertLess(ks(col["u"], lambda x: (x - 2) / 3), crit)
        self.assertLess(ks(col["g"], lambda x: 0.5 * (1 + math.erf((x - 10) / (2 * math.sqrt(2))))), crit)
        phi = lambda x: 0.5 * (1 + math.erf(x / math.sqrt(2)))  # noqa: E731
        self.assertLess(ks(col["t"], lambda x: (phi(x) - phi(-0.5)) / (phi(1.0) - phi(-0.5))), crit)
        self.assertTrue(all(-0.5 <= x <= 1.0 for x in col["t"]))
        self.assertLess(ks([math.log10(x) for x in col["l"]], lambda y: (y - 4) / 2), crit)
        for ch in "abc":  # each 1/3, within 4 sigma
            self.assertLess(abs(col["c"].count(ch) / n - 1 / 3), 4 * math.sqrt(2 / 9 / n))
        self.assertEqual(col["s"], list(range(100, 100 + n)))
        self.assertTrue(all(r["values"]["v"][0] == 0 and -1 <= r["values"]["v"][1] <= 1 for r in runs))
        # The documented generator: sample i from PCG64(SeedSequence([seed, i])), parameters in file order.
        for i in (0, 1, 2999):
            rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([7, i])))
            self.assertEqual(runs[i]["values"]["u"], rng.uniform(2, 5))
            self.assertEqual(runs[i]["values"]["g"], rng.normal(10, 2))
            self.assertIn(f"u={runs[i]['values']['u']!r}", runs[i]["sets"])

    def test_monte_carlo_reproducible(self):
        text = """
            command: validate
            grid: {{k: [1, 2]}}
            monte_carlo:
              n: {n}
              seed: {seed}
              parameters: {{m: {{uniform: [150, 600]}}}}
            """
        a = campaign.expand(campaign.load_campaign(write(self.tmp, text.format(n=50, seed=3))))
        b = campaign.expand(campaign.load_campaign(write(self.tmp, text.format(n=50, seed=3))))
        short = campaign.expand(campaign.load_campaign(write(self.tmp, text.format(n=5, seed=3))))
        other = campaign.expand(campaign.load_campaign(write(self.tmp, text.format(n=50, seed=4))))
        self.assertEqual(a, b)
        self.assertEqual(len(a), 100)
        self.assertEqual([r["values"]["m"] for r in a[:5]], [r["values"]["m"] for r in short[:5]])  # i does not depend on n
        self.assertEqual([r["values"]["m"] for r in a[:50]], [r["values"]["m"] for r in a[50:]])  # same at each grid point
        self.assertEqual([r["values"]["k"] for r in a], [1] * 50 + [2] * 50)
        self.assertNotEqual([r["values"]["m"] for r in a], [r["values"]["m"] for r in other])


class BadInput(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="campaign-test-")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)

    def refused(self, text, *needles):
        path = write(self.tmp, text)
        with self.assertRaises(campaign.CampaignError) as e:
            campaign.load_campaign(path)
        for s in needles:
            self.assertIn(s.replace("FILE", path), str(e.exception))
        rc, _, err = run_main([path, "--plan"])
        self.assertEqual(rc, 2, err)
        self.assertIn(str(e.exception), err)

    def test_file_errors(self):
        self.refused("command: validate\ngrid: {a: [1]}\nsweep: 3\n", "FILE:3:1: sweep: unknown key")
        self.refused("command: valdate\ngrid: {a: [1]}\n", "FILE:1:1: command: 'valdate' is not one of")
        self.refused("command: validate\n", "a grid, a monte_carlo or both")
        self.refused("command: validate\ngrid:\n  a: {from: 0, to: 1, stp: 1}\n", "FILE:3:3: grid.a: a range is")
        self.refused("command: validate\ngrid:\n  a: {from: 0, to: 1, step: -1}\n", "grid.a.step: expected a non-zero")
        self.refused("command: validate\nset: {a: 1}\ngrid:\n  a: [1, 2]\n", "FILE:4:3: grid.a: also in set")
        self.refused("command: validate\nmonte_carlo: {n: 3, seed: 1, parameters: {a: {gauss: [0, 1]}}, x: 1}\n",
                     "monte_carlo.x: unknown key")
        self.refused("command: validate\nmonte_carlo:\n  n: 3\n  seed: 1\n  parameters:\n    a: {gauss: [0, 1]}\n",
                     "FILE:6:9: monte_carlo.parameters.a.gauss: one distribution of uniform")
        self.refused("command: validate\nmonte_carlo:\n  n: 0\n  seed: 1\n  parameters: {a: {uniform: [0, 1]}}\n",
                     "FILE:3:3: monte_carlo.n: expected a whole number")
        self.refused("command: validate\nmonte_carlo:\n  n: 2\n  seed: 1\n  parameters: {a: {uniform: [1, 0]}}\n",
                     "monte_carlo.parameters.a.uniform: expected lo < hi")
        self.refused("command: validate\nconfig: nowhere.yaml\ngrid: {a: [1]}\n", "FILE:2:1: config: no such file")
        self.refused("command: validate\ngrid: {a: [1]}\nargs: [--json, x]\n", "args: '--json' is the campaign's")
        self.refused("command: validate\ngrid: {a: [1]}\nplot: {x: b}\n", "plot.x: 'b' is not a varied key")

    @unittest.skipUnless(DOCKHIL, "needs the dockhil program")
    def test_refused_by_dockhil(self):
        path = write(self.tmp, "command: validate\nconfig: REF\ngrid:\n  contact.stifness_N_per_m: [1.0e5]\n")
        rc, _, err = run_main([path, "--dockhil", DOCKHIL, "--out", os.path.join(self.tmp, "o")])
        self.assertEqual(rc, 2)
        self.assertIn("dockhil refused run 0", err)
        self.assertIn("contact.stifness_N_per_m", err)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "o")))  # nothing dispatched
        path = write(self.tmp, "command: validate\nconfig: REF\ngrid: {compensation.kp: [1]}\nfigures: [rebound, e_r]\n")
        rc, _, err = run_main([path, "--dockhil", DOCKHIL, "--out", os.path.join(self.tmp, "o")])
        self.assertEqual(rc, 2)
        self.assertIn("figures: e_r not in dockhil validate's result (it has: ", err)
        rc, _, err = run_main([path, "--dockhil", os.path.join(self.tmp, "no-dockhil")])
        self.assertEqual(rc, 2)
        self.assertIn("dockhil program not found: " + os.path.join(self.tmp, "no-dockhil"), err)
        rc, _, err = run_main([path, "--dockhil", DOCKHIL, "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "1"])
        self.assertEqual(rc, 2)
        self.assertIn("cannot reach the Dask scheduler at tcp://127.0.0.1:1", err)


@unittest.skipUnless(DOCKHIL, "needs the dockhil program")
class Runs(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="campaign-test-")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)

    def test_validate_grid_with_a_failed_run(self):
        # leg_accel 1 m/s^2: the run stops on the leg limit (a fault, dockhil exit 1 with a failure).
        path = write(self.tmp, """
            name: t
            command: validate
            config: REF
            grid:
              executive.safety.leg_accel_mps2: [20, 1]
              compensation.platform.natural_frequency_hz: [13.5, 15]
            """)
        out = os.path.join(self.tmp, "out")
        rc, so, err = run_main([path, "--dockhil", DOCKHIL, "--out", out, "-j", "2"])
        self.assertEqual(rc, 1, err)  # some runs failed
        self.assertIn("4 planned, 2 done (1 pass, 1 over threshold), 2 failed", so)
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual((s["planned"], s["done"], s["failed"]), (4, 2, 2))
        st = {r["index"]: r for r in s["runs"]}
        self.assertEqual([st[i]["status"] for i in range(4)], ["over", "pass", "failed", "failed"])
        self.assertIn("leg_acceleration", st[2]["reason"])
        self.assertIsNone(st[2]["figures"]["rebound"])
        # Each figure as the CLI gives it for the same --set (13.5 Hz: e_r 6.9 %, over the 5 % threshold).
        for i, f_hz in ((0, "13.5"), (1, "15")):
            d = direct("validate", "--config", REF, "--set", "executive.safety.leg_accel_mps2=20",
                       "--set", "compensation.platform.natural_frequency_hz=" + f_hz)
            for k in ("rebound", "rebound_error", "frequency_error", "wnc_radps", "peak_force_N"):
                self.assertEqual(st[i]["figures"][k], d[k], k)
        with open(os.path.join(out, "summary.csv")) as f:
            lines = f.read().splitlines()
        self.assertEqual(len(lines), 5)
        self.assertTrue(lines[3].startswith("2,failed,1,13.5,") and "leg_acceleration" in lines[3], lines[3])
        self.assertEqual(sorted(os.listdir(os.path.join(out, "runs"))), [f"{i:04d}.json" for i in range(4)])
        with open(os.path.join(out, "rebound_error.png"), "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertIn("4/4 runs", err)  # the progress bar

    def test_calibrate(self):
        path = write(self.tmp, """
            command: calibrate
            config: REF
            grid: {compensation.platform.natural_frequency_hz: [13.5]}
            """)
        out = os.path.join(self.tmp, "out")
        rc, so, err = run_main([path, "--dockhil", DOCKHIL, "--out", out])
        self.assertEqual(rc, 0, err)
        with open(os.path.join(out, "runs", "0000.json")) as f:
            rec = json.load(f)
        cal = os.path.join(self.tmp, "cal.yaml")
        subprocess.run([DOCKHIL, "calibrate", "--config", REF, "--set", "compensation.platform.natural_frequency_hz=13.5",
                        "--out", cal], capture_output=True, check=True)
        with open(cal) as f:
            self.assertEqual(rec["calibrated"]["yaml"], f.read())
        d = direct("validate", "--config", cal)
        self.assertEqual(rec["result"]["rebound"], d["rebound"])
        self.assertEqual(rec["status"], "pass")
        self.assertTrue(rec["calibrated"]["targets_met"])
        self.assertGreater(rec["calibrated"]["runs"], 1)
        # The single mode's count: one printed line per run of the collision experiment.
        p = subprocess.run([DOCKHIL, "calibrate", "--config", REF, "--set", "compensation.platform.natural_frequency_hz=13.5",
                            "--out", cal], capture_output=True, text=True, check=True)
        self.assertEqual(rec["calibrated"]["runs"],
                         sum(1 for ln in p.stdout.splitlines() if ln.split() and ln.split()[0].isdigit()), p.stdout)

    def test_scenario_fault_recorded(self):
        # Two scenario files: the first axis. Today both stop on a leg limit (docs/scenarios.md): recorded
        # as failed with dockhil's reason, each run against its own file.
        path = write(self.tmp, f"""
            command: scenario
            scenario: [{REPO}/config/scenarios/seed000_frontal.yaml, {REPO}/config/scenarios/seed000_oblique.yaml]
            grid: {{executive.safety.leg_accel_mps2: [100, 150]}}
            figures: [captured, peak_contact_force_N]
            """)
        out = os.path.join(self.tmp, "out")
        rc, so, err = run_main([path, "--dockhil", DOCKHIL, "--out", out])
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual(s["planned"], 4)
        self.assertEqual(s["done"] + s["failed"], 4)
        self.assertEqual([r["sets"] for r in s["runs"]], [["executive.safety.leg_accel_mps2=100"],
                                                          ["executive.safety.leg_accel_mps2=150"]] * 2)
        for r in s["runs"]:
            with open(os.path.join(out, "runs", f"{r['index']:04d}.json")) as f:
                rec = json.load(f)
            stem = ["seed000_frontal", "seed000_oblique"][r["index"] // 2]
            self.assertEqual(rec["result"]["scenario"], stem)
            self.assertEqual(r["values"]["scenario"].rsplit("/", 1)[1], stem + ".yaml")
            d_rc, d, d_out = direct_run("scenario", "run", rec["scenario"], "--set", r["sets"][0])
            d = d[0]
            self.assertEqual(rec["result"]["failure"], d["failure"])
            self.assertEqual(rec["exit_code"], d_rc)
            # The status follows the direct run's exit status: 0 pass, 1 over, anything else (4 a fault) failed.
            self.assertEqual(r["status"], {0: "pass", 1: "over"}.get(d_rc, "failed"), (d_rc, r))
            if d_rc == 4:
                self.assertTrue(d["failure"])
                self.assertTrue(r["reason"].startswith(d["failure"]), (r["reason"], d["failure"]))
            # The oblique file's "greater than the frontal peak" cannot be judged in a one-file run:
            # NOT CHECKED both directly and in the record, never a FAIL.
            unjudged = [f["line"] for f in d["figures"] if f.get("judged") is False]
            self.assertEqual(rec.get("not_checked", []), unjudged)
            if stem == "seed000_oblique":
                self.assertEqual(len(unjudged), 1)
                self.assertIn("seed000_frontal (not run in this batch)", unjudged[0])
                self.assertTrue(unjudged[0].endswith("NOT CHECKED"), unjudged[0])
                self.assertIn("1 figure NOT CHECKED", r["reason"])
                self.assertNotRegex(d_out, r"seed000_frontal.*FAIL\n")
        self.assertEqual(rc, 1 if s["failed"] else 0)

    def test_scenario_unchecked_comparison_alone_passes(self):
        # A run whose only unmet figure is NOT CHECKED (dockhil exit 0): pass, with the figure named.
        line = "peak_contact_force_N: published > other (not run in this batch), dockhil 290  [s]  NOT CHECKED"
        result = [{"scenario": "x", "failure": "", "rig_fault": False,
                   "quantities": {"peak_contact_force_N": 290.0, "final_angle_deg": 0.1},
                   "captured": True, "figures": [
                       {"quantity": "peak_contact_force_N", "passed": False, "judged": False, "line": line}]}]
        sc = write(self.tmp, "name: x\n", "sc.yaml")
        path = write(self.tmp, f"""
            command: scenario
            scenario: {sc}
            grid: {{executive.safety.leg_accel_mps2: [100, 150]}}
            figures: [peak_contact_force_N, final_angle_deg]
            """)
        out = os.path.join(self.tmp, "out")
        fake = fake_dockhil(self.tmp, result, 0, ("executive.safety.leg_accel_mps2=150", "final_angle_deg"))
        rc, so, err = run_main([path, "--dockhil", fake, "--out", out])
        self.assertEqual(rc, 0, err)
        with open(os.path.join(out, "runs", "0000.json")) as f:
            rec0 = json.load(f)
        self.assertEqual((rec0["status"], rec0["not_checked"], rec0.get("missing")), ("pass", [line], None))
        with open(os.path.join(out, "runs", "0001.json")) as f:
            rec = json.load(f)
        self.assertEqual(rec["status"], "pass")
        self.assertEqual(rec["not_checked"], [line])
        # Run 1's result has no final_angle_deg: named as missing, not a blank.
        self.assertEqual(rec["missing"], ["final_angle_deg"])
        self.assertIn("1 figure NOT CHECKED", rec["reason"])
        self.assertIn("missing: final_angle_deg", rec["reason"])
        with open(os.path.join(out, "summary.md")) as f:
            self.assertIn("| 1 | pass | 150 | 290 | missing |", f.read())

    def test_out_not_empty_needs_force(self):
        # A 3-run campaign, then a 1-run one into the same folder: refused; with --force only the new run remains.
        def campaign(values):
            return write(self.tmp, f"""
                name: t
                command: validate
                config: REF
                grid: {{compensation.platform.natural_frequency_hz: {values}}}
                figures: [rebound]
                plot: {{value: rebound}}
                """)
        out = os.path.join(self.tmp, "out")
        rc, _, err = run_main([campaign("[14, 15, 16]"), "--dockhil", DOCKHIL, "--out", out, "-j", "2"])
        self.assertEqual(rc, 0, err)
        self.assertEqual(len(os.listdir(os.path.join(out, "runs"))), 3)
        with open(os.path.join(out, "keep.txt"), "w") as f:
            f.write("not the campaign's\n")
        rc, _, err = run_main([campaign("[15]"), "--dockhil", DOCKHIL, "--out", out])
        self.assertEqual(rc, 2)
        self.assertIn(f"--out {out}: not empty", err)
        self.assertIn("--force", err)
        self.assertEqual(len(os.listdir(os.path.join(out, "runs"))), 3)  # untouched
        rc, _, err = run_main([campaign("[15]"), "--dockhil", DOCKHIL, "--out", out, "--force"])
        self.assertEqual(rc, 0, err)
        self.assertEqual(os.listdir(os.path.join(out, "runs")), ["0000.json"])
        with open(os.path.join(out, "summary.json")) as f:
            self.assertEqual(json.load(f)["planned"], 1)
        d = direct("validate", "--config", REF, "--set", "compensation.platform.natural_frequency_hz=15")
        with open(os.path.join(out, "runs", "0000.json")) as f:
            self.assertEqual(json.load(f)["result"]["rebound"], d["rebound"])
        self.assertTrue(os.path.isfile(os.path.join(out, "keep.txt")))  # only the campaign's files go
        self.assertEqual(sorted(n for n in os.listdir(out) if n.endswith(".png")), ["rebound.png"])

    def test_calibrate_joint_runs(self):
        # Joint calibration (--case): calibration_runs read from calibrate's machine line. The start
        # meets the targets, so the runs are the one evaluation of the two cases: 2 (the stdout's
        # one step line times the two case lines, counted here).
        path = write(self.tmp, """
            command: calibrate
            config: REF
            args: [--case, spacecraft.passive.mass_kg=150]
            grid: {compensation.platform.natural_frequency_hz: [15]}
            """)
        out = os.path.join(self.tmp, "out")
        rc, so, err = run_main([path, "--dockhil", DOCKHIL, "--out", out])
        self.assertEqual(rc, 0, err)
        with open(os.path.join(out, "runs", "0000.json")) as f:
            rec = json.load(f)
        p = subprocess.run([DOCKHIL, "calibrate", "--config", REF, "--set", "compensation.platform.natural_frequency_hz=15",
                            "--case", "spacecraft.passive.mass_kg=150", "--out", os.path.join(self.tmp, "j.yaml")],
                           capture_output=True, text=True, check=True)
        lines = p.stdout.splitlines()
        n_cases = sum(1 for ln in lines if ln.startswith("  case "))
        n_steps = sum(1 for ln in lines if ln.split() and ln.split()[0].isdigit())
        self.assertEqual((n_cases, n_steps), (2, 1), p.stdout)
        self.assertEqual(rec["calibrated"]["runs"], n_cases * n_steps)
        self.assertNotIn("missing", rec)
        with open(os.path.join(out, "summary.json")) as f:
            self.assertEqual(json.load(f)["runs"][0]["figures"]["calibration_runs"], 2)


@unittest.skipUnless(DASK, "--dask")
class Dask(unittest.TestCase):
    def test_local_and_dask_identical(self):
        from distributed import LocalCluster
        tmp = tempfile.mkdtemp(prefix="campaign-dask-")
        self.addCleanup(shutil.rmtree, tmp, ignore_errors=True)
        path = write(tmp, """
            name: d
            command: validate
            config: REF
            grid:
              compensation.platform.natural_frequency_hz: [14, 15]
              executive.safety.leg_accel_mps2: [20, 1]
            monte_carlo:
              n: 2
              seed: 11
              parameters: {sensor.noise_force_N: {uniform: [0.0, 0.05]}}
            """)
        local, remote = os.path.join(tmp, "local"), os.path.join(tmp, "dask")
        rc_l, so_l, err_l = run_main([path, "--dockhil", DOCKHIL, "--out", local, "-j", "2"])
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cl:
            rc_d, so_d, err_d = run_main([path, "--dockhil", DOCKHIL, "--out", remote, "--scheduler",
                                          cl.scheduler_address])
        self.assertEqual(rc_l, 1, err_l)  # the four leg_accel 1 runs fail
        self.assertEqual(rc_d, rc_l, err_d)
        self.assertIn("on Dask tcp://", err_d)
        self.assertIn("8 planned, 4 done", so_d)
        runs = sorted(os.listdir(os.path.join(local, "runs")))
        self.assertEqual(runs, [f"{i:04d}.json" for i in range(8)])
        self.assertEqual(runs, sorted(os.listdir(os.path.join(remote, "runs"))))
        for name in [os.path.join("runs", r) for r in runs] + ["summary.csv", "summary.json"]:
            with open(os.path.join(local, name), "rb") as a, open(os.path.join(remote, name), "rb") as b:
                self.assertEqual(a.read(), b.read(), name)  # bit for bit
        with open(os.path.join(local, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual(len({r["figures"]["rebound"] for r in s["runs"] if r["status"] != "failed"}), 4)


if __name__ == "__main__":
    # Two ctest entries: campaign (everything but Dask) and campaign_dask (the local cluster only).
    only = ["Dask"] if DASK else ["Expansion", "BadInput", "Runs"]
    unittest.main(argv=[sys.argv[0], "-v"] + only)
