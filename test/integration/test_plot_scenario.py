#!/opt/dockhil/venv/bin/python
"""tools/plot_scenario.py labels each series by the backend that made it (docs/scenarios.md).

    test_plot_scenario.py DOCKHIL REPO

Runs `dockhil scenario run --json` once in process (HIL: the F/T sensor's measured wrench, the
plant's truth, measured legs) and once with `--backend multibody` (seed 000 oblique; the rig-less reference: no
sensor, no platform), checks that each JSON names its backend, plots both with the tool (Agg) and
reads the legend labels back from the figure objects: the HIL force panel says "measured" and
"plant truth"; the multibody one says "contact force (multibody reference)" and never "measured",
and has no leg series.
"""
import json
import os
import subprocess
import sys
import tempfile
import unittest

DOCKHIL = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else None
REPO = os.path.abspath(sys.argv[2]) if len(sys.argv) > 2 else None
sys.path.insert(0, os.path.join(REPO or ".", "tools"))
import plot_scenario  # noqa: E402


def run_scenario(tmp, scenario, *args):
    js = os.path.join(tmp, os.path.basename(scenario) + "".join(args) + ".json")
    p = subprocess.run([DOCKHIL, "scenario", "run", os.path.join(REPO, "config", "scenarios", scenario), "--json", js]
                       + list(args), capture_output=True, text=True)
    if p.returncode not in (0, 1):  # 1: a figure failed; the series are there either way
        raise AssertionError(f"dockhil scenario run {scenario} {args}: exit {p.returncode}\n{p.stdout}\n{p.stderr}")
    with open(js) as f:
        return json.load(f)[0], js


class PlotLabels(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.hil, cls.hil_json = run_scenario(cls.tmp.name, "seed001_condition1.yaml")
        cls.mb, cls.mb_json = run_scenario(cls.tmp.name, "seed000_oblique.yaml", "--backend", "multibody")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def labels(self, r):
        """Every axes' legend labels, top to bottom, read from the figure the tool made (caught
        as the tool closes it)."""
        figs = []
        close = plot_scenario.plt.close

        def keep(fig=None):
            figs.append(fig)
            close(fig)
        plot_scenario.plt.close = keep
        try:
            path = plot_scenario.plot_one(r, self.tmp.name)
        finally:
            plot_scenario.plt.close = close
        self.assertTrue(os.path.getsize(path) > 0)
        self.assertEqual(len(figs), 1)
        out = []
        for ax in figs[0].axes:
            legend = ax.get_legend()
            out.append([x.get_text() for x in legend.get_texts()] if legend is not None else [])
        self.assertEqual(len(out), 4)  # force, position, attitude, legs
        self.ylabels = [ax.get_ylabel() for ax in figs[0].axes]
        return out

    def test_the_json_names_its_backend(self):
        self.assertEqual(self.hil["backend"], "inprocess")
        self.assertEqual(self.mb["backend"], "multibody")

    def test_hil_series_are_measured(self):
        force, _, _, legs = self.labels(self.hil)
        self.assertEqual(force, ["Fx measured (A)", "Fy measured (A)", "Fz measured (A)", "|F| plant truth",
                                 "|F| measured"])
        self.assertEqual(legs, [f"leg {i}" for i in range(1, 7)])
        self.assertIn("measured", self.ylabels[3])  # the legs' panel: measured lengths and targets

    def test_multibody_series_are_the_reference_contact_force(self):
        force, pose, att, legs = self.labels(self.mb)
        self.assertEqual(force, ["Fx contact force (multibody reference)", "Fy contact force (multibody reference)",
                                 "Fz contact force (multibody reference)", "|F| contact force (multibody reference)"])
        for lab in force + pose + att + legs + self.ylabels:
            self.assertNotIn("measured", lab)
        self.assertEqual(legs, [])  # no platform: no leg series

    def test_the_command_line_plots_the_multibody_json(self):
        out = os.path.join(self.tmp.name, "png")
        for js in (self.mb_json,):
            p = subprocess.run([sys.executable, os.path.join(REPO, "tools", "plot_scenario.py"), js, out],
                               capture_output=True, text=True)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertTrue(os.path.getsize(p.stdout.strip()) > 0)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]])
