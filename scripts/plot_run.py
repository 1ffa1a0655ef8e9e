#!/usr/bin/python3
"""Turns an imavm_sim run directory into PNG panels.

    scripts/plot_run.py RUN_DIR [RUN_DIR...]      writes RUN_DIR/plots/*.png

Panels (as in the paper's Section 5): trajectory with obstacles and robot footprints; longitudinal
and lateral velocity (operator intent against the delayed, mapped command and the leader reference);
longitudinal and lateral master force; lambda_stagnation, lambda_conflict, D_lock and alpha with
ESCAPE shaded; sigma; leader velocity tracking error; follower formation errors; and, for a run of
the DDS pair (scripts/teleop.sh), the master's 1 kHz log: rendered force and force on the hand,
damping, force-feedback gain and RTT, passivity margin.
Uses Debian's python3-matplotlib and python3-numpy (run with /usr/bin/python3).
"""
import colorsys
import csv
import math
import os
import sys
import xml.etree.ElementTree as ET

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402  (Debian: python3-yaml)


def load_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    return {h: data[:, i] for i, h in enumerate(head)}


def urdf_footprint(scenario):
    """[length, width] of the robot's base_link collision box in the run's URDF (the footprint the
    physics and the safety filter use)."""
    path = scenario.get("robot")
    root = ET.parse(path).getroot()
    for link in root.iter("link"):
        if link.get("name") == "base_link":
            box = link.find("collision/geometry/box")
            if box is not None:
                size = [float(v) for v in box.get("size").split()]
                return size[0], size[1]
    raise SystemExit("plot_run.py: %s: no base_link collision box" % path)


def footprint(ax, x, y, th, color, length, width):
    c, s = math.cos(th), math.sin(th)
    pts = [(-length / 2, -width / 2), (length / 2, -width / 2), (length / 2, width / 2), (-length / 2, width / 2)]
    xs = [x + c * px - s * py for px, py in pts] + [x + c * pts[0][0] - s * pts[0][1]]
    ys = [y + s * px + c * py for px, py in pts] + [y + s * pts[0][0] + c * pts[0][1]]
    ax.plot(xs, ys, color=color, lw=0.8)


def read_pgm(path):
    """A map_server PGM (P5 or P2) as a 2-D array of 0..255, first row the top."""
    data = open(path, "rb").read()
    fields, pos = [], 2
    while len(fields) < 3:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while data[end:end + 1].isdigit():
            end += 1
        fields.append(int(data[pos:end]))
        pos = end
    w, h, maxval = fields
    if data[1:2] == b"5":
        dtype = np.uint8 if maxval < 256 else ">u2"
        img = np.frombuffer(data[pos + 1:], dtype=dtype, count=w * h).reshape(h, w)
    else:
        img = np.array(data[pos:].split()[:w * h], dtype=float).reshape(h, w)
    return np.asarray(img, dtype=float) * 255.0 / maxval


def draw_map(ax, map_yaml):
    """world.map: the map_server image, occupied (and unknown) cells grey, as the simulator reads it."""
    with open(map_yaml) as f:
        m = yaml.safe_load(f)
    image = os.path.join(os.path.dirname(map_yaml), m["image"])
    if open(image, "rb").read(1) == b"P":
        img = read_pgm(image)
    else:  # PNG: matplotlib reads it as floats in 0..1, grey or colour
        png = np.asarray(plt.imread(image), dtype=float)
        img = 255.0 * (png[..., :3].mean(axis=-1) if png.ndim == 3 else png)
    occ = img / 255.0 if m.get("negate", 0) else 1.0 - img / 255.0
    blocked = occ >= m.get("free_thresh", 0.196)
    res = m["resolution"]
    x0, y0 = m["origin"][0], m["origin"][1]
    h, w = blocked.shape
    ax.imshow(np.where(blocked, 0.5, 1.0), cmap="gray", vmin=0, vmax=1, origin="upper", interpolation="nearest",
              extent=(x0, x0 + w * res, y0, y0 + h * res), zorder=0)


def draw_obstacles(ax, scenario, signals=None):
    """The map, the obstacles at rest (grey) and the moving ones: their track from signals.csv
    (mover0_x, ...) as a dotted line and their shape hollow at their start."""
    if scenario.get("world", {}).get("map"):
        draw_map(ax, scenario["world"]["map"])
    k = 0
    for o in scenario.get("world", {}).get("obstacles", []) or []:
        if o.get("motion") is not None:
            if signals is not None and ("mover%d_x" % k) in signals:
                ax.plot(signals["mover%d_x" % k], signals["mover%d_y" % k], ":", color="tab:red", lw=1.0,
                        label="moving obstacles" if k == 0 else None)
            cx, cy = o["center"]
            if o["type"] == "cylinder":
                ax.add_patch(plt.Circle((cx, cy), o["radius"], fill=False, color="tab:red"))
            else:
                sx, sy = o["size"]
                yaw = o.get("yaw", 0.0)
                c, s_ = math.cos(yaw), math.sin(yaw)
                pts = [(-sx / 2, -sy / 2), (sx / 2, -sy / 2), (sx / 2, sy / 2), (-sx / 2, sy / 2), (-sx / 2, -sy / 2)]
                ax.plot([cx + c * a - s_ * b for a, b in pts], [cy + s_ * a + c * b for a, b in pts], color="tab:red")
            k += 1
            continue
        t = o["type"]
        if t == "box":
            cx, cy = o["center"]
            sx, sy = o["size"]
            yaw = o.get("yaw", 0.0)
            c, s = math.cos(yaw), math.sin(yaw)
            pts = [(-sx / 2, -sy / 2), (sx / 2, -sy / 2), (sx / 2, sy / 2), (-sx / 2, sy / 2)]
            ax.fill([cx + c * a - s * b for a, b in pts], [cy + s * a + c * b for a, b in pts], color="0.5")
        elif t == "cylinder":
            ax.add_patch(plt.Circle(o["center"], o["radius"], color="0.5"))
        else:
            p = np.array(o["points"], dtype=float)
            ax.plot(p[:, 0], p[:, 1], color="0.4", lw=max(1.0, 40 * o.get("thickness", 0.15)), solid_capstyle="projecting")


def shade_escape(ax, t, mode):
    on = mode > 0.5
    i = 0
    while i < len(t):
        if on[i]:
            j = i
            while j < len(t) and on[j]:
                j += 1
            ax.axvspan(t[i], t[min(j, len(t) - 1)], color="tab:red", alpha=0.15, lw=0)
            i = j
        else:
            i += 1


def robot_color(i):
    """Robot i's colour, the same as the renderer's (sim/renderer.cpp): matplotlib's first six
    tab colours, then hues a golden angle apart."""
    tab = ["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink"]
    if i < len(tab):
        return tab[i]
    return colorsys.hsv_to_rgb((0.1 + 0.6180339887498949 * (i - 6)) % 1.0, 0.65, 0.85)


def plot_run(run):
    s = load_csv(os.path.join(run, "signals.csv"))
    with open(os.path.join(run, "scenario.yaml")) as f:
        scenario = yaml.safe_load(f)
    out = os.path.join(run, "plots")
    os.makedirs(out, exist_ok=True)
    t = s["t"]
    robots = ["leader"] + sorted({k.split("_")[0] for k in s if k.startswith("f") and k.endswith("_x") and k[1].isdigit()},
                                 key=lambda r: int(r[1:]))
    colors = [robot_color(i) for i in range(len(robots))]
    size = urdf_footprint(scenario)
    many = len(robots) > 10  # a legend entry per robot only for small formations
    written = []

    fig, ax = plt.subplots(figsize=(9, 6))
    draw_obstacles(ax, scenario, s)
    for r, col in zip(robots, colors):
        ax.plot(s[r + "_x"], s[r + "_y"], color=col, lw=1.4,
                label=(r if not many or r == "leader" else ("followers f1-f%d" % (len(robots) - 1) if r == "f1" else None)))
        for k in np.linspace(0, len(t) - 1, 8).astype(int):
            footprint(ax, s[r + "_x"][k], s[r + "_y"][k], s[r + "_theta"][k], col, *size)
    g = scenario.get("goal")
    if g:
        ax.add_patch(plt.Circle(g["position"], g["radius"], fill=False, ls="--", color="k"))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{scenario.get('name')} ({scenario.get('controller')}): trajectory")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    written.append(save(fig, out, "trajectory.png"))

    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for ax, comp, lab in ((axs[0], "long", "longitudinal"), (axs[1], "lat", "lateral")):
        ax.plot(t, s["intent_" + comp], label="operator intent")
        ax.plot(t, s["cmd_" + comp], "--", label="mapped command (delayed)")
        ax.set_ylabel(f"{lab} velocity [m/s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axs[1].set_xlabel("t [s]")
    written.append(save(fig, out, "velocity.png"))

    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for ax, c, lab in ((axs[0], "x", "longitudinal"), (axs[1], "y", "lateral")):
        ax.plot(t, s["F_master_" + c], label="master force f_m")
        ax.plot(t, s["F_avoid_" + c], ":", label="F_avoid")
        ax.plot(t, s["F_guide_" + c], "-.", label="F_guide")
        shade_escape(ax, t, s["mode"])
        ax.set_ylabel(f"{lab} force [N]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axs[1].set_xlabel("t [s]")
    written.append(save(fig, out, "force.png"))

    fig, axs = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for ax, key, lab in zip(axs, ["lambda_stagnation", "lambda_conflict", "D_lock", "alpha"],
                            ["λ_stagnation [-]", "λ_conflict [-]", "D_lock [-]", "α [-]"]):
        ax.plot(t, s[key])
        shade_escape(ax, t, s["mode"])
        ax.set_ylabel(lab)
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axs[2].axhline(float(scenario.get("params", {}).get("deadlock", {}).get("d_th", 0.5)), color="k", ls="--", lw=0.8)
    axs[-1].set_xlabel("t [s] (ESCAPE shaded)")
    written.append(save(fig, out, "indices.png"))

    fig, axs = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    axs[0].plot(t, s["sigma"])
    axs[0].set_ylabel("σ [-]")
    axs[1].plot(t, s["leader_err_x"], label="x")
    axs[1].plot(t, s["leader_err_y"], label="y")
    axs[1].set_ylabel("leader v - v_L [m/s]")
    axs[1].legend(fontsize=8)
    for r, col in zip(robots[1:], colors[1:]):
        axs[2].plot(t, s[r + "_formation_err"], color=col, label=None if many else r)
    axs[2].set_ylabel("formation error [m]")
    if not many:
        axs[2].legend(fontsize=8)
    axs[2].set_xlabel("t [s]")
    for ax in axs:
        ax.grid(alpha=0.3)
    written.append(save(fig, out, "formation.png"))

    # a run of the DDS pair also has the master's 1 kHz log (scripts/teleop.sh puts it here)
    hpath = os.path.join(run, "master_signals.csv")
    if os.path.exists(hpath):
        h = load_csv(hpath)
        ht = h["t"]
        fig, axs = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
        for c, ls in (("x", "-"), ("y", "--")):
            axs[0].plot(ht, h["F_render_" + c], ls, lw=0.8, label=f"rendered F* ({c})")
            axs[0].plot(ht, h["f_m_" + c], ls, lw=0.8, alpha=0.7, label=f"force on the hand f_m ({c})")
        axs[0].set_ylabel("force [N]")
        axs[0].legend(fontsize=8, ncol=2)
        axs[1].plot(ht, h["b_x"], label="b_x")
        axs[1].plot(ht, h["b_y"], "--", label="b_y")
        axs[1].set_ylabel("damping [N s/m]")
        axs[1].legend(fontsize=8)
        axs[2].plot(ht, h["feedback_gain"], color="tab:blue")
        axs[2].set_ylim(-0.05, 1.05)
        axs[2].set_ylabel("force-feedback gain [-]", color="tab:blue")
        rtt_ax = axs[2].twinx()
        rtt_ax.plot(ht, 1e3 * h["rtt"], color="tab:orange", lw=0.8)
        rtt_ax.set_ylabel("RTT in use [ms]", color="tab:orange")
        axs[3].plot(ht, h["passivity_margin"])
        axs[3].axhline(0.0, color="k", lw=0.6)
        axs[3].set_ylabel("passivity margin [J]")
        axs[3].set_xlabel("master time t [s] (1 kHz)")
        for ax in axs:
            ax.grid(alpha=0.3)
        axs[0].set_title(f"{scenario.get('name')}: master station at the haptic rate")
        written.append(save(fig, out, "haptic.png"))
    return written


def save(fig, out, name):
    path = os.path.join(out, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(argv) >= 2 else 2
    for run in argv[1:]:
        if not os.path.exists(os.path.join(run, "signals.csv")):
            print(f"plot_run: {run}: no signals.csv (is it an imavm_sim run directory?)", file=sys.stderr)
            return 2
        for p in plot_run(run):
            print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
