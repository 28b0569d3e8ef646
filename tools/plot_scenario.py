#!/usr/bin/python3
"""Plots of `dockhil scenario run --json`: for each scenario in the file, one PNG with the contact
force components in A, the relative pose of P in A (position and attitude), and the platform legs
(measured lengths and targets, as deviations from their first value), headless (matplotlib's Agg
backend). The series are labelled by what the result's "backend" says made them: a HIL run
(inprocess, or the CAN rig: "rig") has the F/T sensor's measured wrench (and in process the
plant's true force) and measured legs; the rig-less multibody reference ("multibody") has no
sensor, no platform and no legs: its force is the contact force acting on the bodies, the
largest of each period's sub-steps ("contact force (multibody reference)"), never "measured".

Usage: tools/plot_scenario.py SCENARIOS.json OUT_DIR
Writes OUT_DIR/<scenario id>.png and prints each path. The JSON is what `dockhil scenario run
--json` writes (validation::toJsonValue, with its series). Exit status 0, or 2 on bad usage, an
unreadable file or a scenario without series.
"""
import os
import sys

import numpy as np

from plot_common import plt, read_json_arg


def series_labels(r):
    """The legend labels of the force panel, by the backend that made the result: a dict with
    "component" (a format taking the component's name), "norm", and "truth" (None when the plant's
    true force is not a separate series: the multibody reference's force is the truth itself)."""
    if r.get("backend") == "multibody":
        return {"component": "{} contact force (multibody reference)", "norm": "|F| contact force (multibody reference)",
                "truth": None}
    return {"component": "{} measured (A)", "norm": "|F| measured", "truth": "|F| plant truth"}


def plot_one(r, out_dir):
    """One scenario's PNG in out_dir; returns its path."""
    s = r["series"]
    lab = series_labels(r)
    # dtype=float: a value the JSON has as null (NaN: e.g. the leg targets of the tick that
    # latched a fault, which sent none) becomes NaN, a gap in the line.
    t = np.array(s["t_s"], dtype=float)
    w = np.array(s["wrench_in_A"], dtype=float)
    pose = np.array(s["relative_pose"], dtype=float)
    legs = np.array(s["leg_m"], dtype=float)
    targets = np.array(s["leg_target_m"], dtype=float)
    fig, (ax_f, ax_p, ax_a, ax_l) = plt.subplots(4, 1, sharex=True, figsize=(9, 11))
    for k, name in enumerate(("Fx", "Fy", "Fz")):
        ax_f.plot(t, w[:, k], lw=1, label=lab["component"].format(name))
    true_f = np.array(s.get("true_force_N") or [], dtype=float)
    if true_f.size and lab["truth"] is not None:
        ax_f.plot(t, np.linalg.norm(true_f, axis=1), "k:", lw=1, label=lab["truth"])
    ax_f.plot(t, np.linalg.norm(w[:, :3], axis=1), "k-", lw=0.8, label=lab["norm"])
    ax_f.set_ylabel("force (N)")
    ax_f.legend(fontsize=7, ncol=3)
    for k, name in enumerate(("x", "y", "z")):
        ax_p.plot(t, 1e3 * pose[:, k], lw=1, label=name)
    ax_p.set_ylabel("P in A (mm)")
    ax_p.legend(fontsize=7, ncol=3)
    for k, name in enumerate(("roll", "pitch", "yaw")):
        ax_a.plot(t, np.degrees(pose[:, 3 + k]), lw=1, label=name)
    ax_a.set_ylabel("attitude (deg)")
    ax_a.legend(fontsize=7, ncol=3)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    if legs.ndim != 2:  # the multibody backend: no platform, no legs
        ax_l.text(0.5, 0.5, "no platform (rig-less multibody reference)", ha="center", transform=ax_l.transAxes)
        legs = np.zeros((0, 0))
    for i in range(legs.shape[1]):
        c = colours[i % len(colours)]
        ax_l.plot(t, 1e3 * (legs[:, i] - legs[0, i]), "-", color=c, lw=1, label=f"leg {i + 1}")
        ax_l.plot(t, 1e3 * (targets[:, i] - legs[0, i]), ":", color=c, lw=1)
    ax_l.set_ylabel("leg - start (mm)\n(solid: measured, dotted: target)" if legs.shape[1] else "legs")
    ax_l.set_xlabel("time from the start of the run (s)")
    if legs.shape[1]:
        ax_l.legend(fontsize=7, ncol=6)
    for ax in (ax_f, ax_p, ax_a, ax_l):
        ax.grid(True, alpha=0.3)
        if r.get("captured") and r.get("capture_time_s") is not None:
            ax.axvline(r["capture_time_s"], color="g", lw=0.8)
    end = "captured at %.3f s" % r["capture_time_s"] if r.get("captured") else "not captured"
    if r.get("failure"):
        end += "; " + r["failure"]
    ax_f.set_title(f"dockhil scenario {r['scenario']} [{r.get('backend', '')}]: {end}", fontsize=8)
    fig.tight_layout()
    path = os.path.join(out_dir, r["scenario"] + ".png")
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(argv):
    data = read_json_arg(argv, __doc__)
    if not isinstance(data, list):
        sys.stderr.write(f"plot_scenario.py: {argv[1]}: expected a list of scenario results\n")
        return 2
    os.makedirs(argv[2], exist_ok=True)
    status = 0
    for r in data:
        if not r.get("series") or not r["series"].get("t_s"):
            sys.stderr.write(f"plot_scenario.py: scenario {r.get('scenario', '?')} has no series (run without --no-series)\n")
            status = 2
            continue
        print(plot_one(r, argv[2]))
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv))
