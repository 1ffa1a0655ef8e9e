#!/usr/bin/python3
"""Plots imavm_bench_haptic's summary: transparency error and passivity against the round trip.

    scripts/plot_haptic.py DIR [DOCS_DIR]

Reads DIR/summary.csv (one row per passivity layer and round trip) and writes DIR/plots/
haptic_error.png (mean RMS force error on the hand against the delay-free environment force) and
haptic_energy.png (fraction of passive runs and the smallest energy the hand got back); copies both
to DOCS_DIR/results/ when given. Uses Debian's python3-matplotlib.
"""
import csv
import os
import shutil
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    d = sys.argv[1]
    path = os.path.join(d, "summary.csv")
    if not os.path.isfile(path):
        sys.exit(f"{path}: no such file (run build/release/bench/imavm_bench_haptic --out {d} first)")
    layers = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            layers.setdefault(r["layer"], []).append(r)
    os.makedirs(os.path.join(d, "plots"), exist_ok=True)
    out = []
    # one colour per layer, however many there are; the default drawn thick and black
    cmap = plt.get_cmap("tab20")
    style = {}
    for k, name in enumerate(layers):
        style[name] = dict(color="black", lw=2.5) if name == "default" else dict(color=cmap(k % 20), lw=1.2)

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for name, rows in layers.items():
        x = [float(r["rtt_s"]) for r in rows]
        y = [float(r["mean_rms_error_n"]) for r in rows]
        passive = all(r["passive_runs"] == r["runs"] for r in rows)
        ax.plot(x, y, "-o" if passive else "--x", ms=4, label=name + ("" if passive else " (not passive)"),
                **style[name])
    ax.set_yscale("log")
    ax.set_xlabel("round trip [s]")
    ax.set_ylabel("mean RMS |f_m - F_env| [N]")
    ax.set_title("Transparency: force on the hand against the delay-free force")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    out.append(os.path.join(d, "plots", "haptic_error.png"))
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.0))
    for name, rows in layers.items():
        x = [float(r["rtt_s"]) for r in rows]
        a1.plot(x, [100.0 * int(r["passive_runs"]) / int(r["runs"]) for r in rows], "-o", ms=3, label=name,
                **style[name])
        a2.plot(x, [-float(r["min_energy_j"]) for r in rows], "-o", ms=3, label=name, **style[name])
    a1.set_xlabel("round trip [s]")
    a1.set_ylabel("passive runs [%]")
    a1.set_title("Runs with int f_h . xdot >= 0 throughout")
    a2.set_xlabel("round trip [s]")
    a2.set_ylabel("energy handed back to the hand [J]")
    a2.set_yscale("symlog", linthresh=1e-3)
    a2.set_title("Largest -min_t int f_h . xdot (0: passive)")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    a1.legend(fontsize=7)
    fig.tight_layout()
    out.append(os.path.join(d, "plots", "haptic_energy.png"))
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)

    if len(sys.argv) == 3:
        dst = os.path.join(sys.argv[2], "results")
        os.makedirs(dst, exist_ok=True)
        for p in out:
            shutil.copy(p, dst)
    for p in out:
        print(p)


if __name__ == "__main__":
    main()
