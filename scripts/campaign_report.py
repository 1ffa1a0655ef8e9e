#!/usr/bin/python3
"""Writes DIR/report.md and DIR/plots/*.png for a campaign directory of imavm_campaign.

    scripts/campaign_report.py DIR

report.md: per controller and per family, goal %, contact-free %, leader-obstacle, follower-obstacle
and robot-robot contact rates, median and 5th-percentile clearance, median time to goal, escapes,
stuck time, formation split time; the failing worlds of each controller, each with the command line
that reruns it; where the time went. plots/: rates per family and per clutter density, clearance CDF
per controller, trajectories of the worst worlds (DIR/worst/, rerun by imavm_campaign with full
logs). imavm_campaign runs this script itself; run it by hand after editing it.
Uses Debian's python3-matplotlib, python3-numpy and python3-yaml.
"""
import csv
import json
import math
import os
import sys

import numpy as np
import yaml

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:  # the report is still written, without plots
    plt = None

COLORS = {"imavm": "tab:blue", "paper": "tab:purple", "modulation": "tab:orange", "apf": "tab:green", "cbf": "tab:red"}


def num(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def load(dirname):
    with open(os.path.join(dirname, "results.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(dirname, "campaign.json")) as f:
        manifest = json.load(f)
    timing = []
    tpath = os.path.join(dirname, "timing.csv")
    if os.path.exists(tpath):
        with open(tpath, newline="") as f:
            timing = list(csv.DictReader(f))
    return rows, manifest, timing


def contact(r, key):
    return num(r[key]) > 0


def stats(rows):
    """The report's figures over a list of runs (completed runs only for the rates)."""
    ok = [r for r in rows if r["status"] == "ok"]
    n = len(ok)
    out = {"runs": len(rows), "completed": n}
    if n == 0:
        return out
    pct = lambda k: 100.0 * sum(1 for r in ok if k(r)) / n  # noqa: E731
    out["goal"] = pct(lambda r: r["success"] == "1")
    out["contact_free"] = pct(lambda r: num(r["collisions"]) == 0)
    out["leader_obstacle"] = pct(lambda r: contact(r, "contacts_leader_obstacle"))
    out["follower_obstacle"] = pct(lambda r: contact(r, "contacts_follower_obstacle"))
    out["robot_robot"] = pct(lambda r: contact(r, "contacts_robot_robot"))
    # walkers (moving obstacles): runs with a contact with one, and with one the robot drove into (a
    # results.csv written before the figures existed has no column: none measured)
    out["moving_measured"] = any(num(r.get("walkers", "0")) > 0 for r in ok)
    out["moving"] = pct(lambda r: num(r.get("contacts_moving_obstacle", "0")) > 0)
    out["moving_at_fault"] = pct(lambda r: num(r.get("contacts_moving_obstacle_at_fault", "0")) > 0)
    out["moving_commanded"] = pct(lambda r: num(r.get("contacts_moving_obstacle_commanded", "0")) > 0)
    clear = np.array([num(r["min_clearance_m"]) for r in ok])
    clear = clear[np.isfinite(clear)]
    out["clear_med"] = float(np.median(clear)) if clear.size else math.nan
    out["clear_p5"] = float(np.percentile(clear, 5)) if clear.size else math.nan
    ttg = [num(r["time_to_goal_s"]) for r in ok if r["success"] == "1"]
    out["ttg_med"] = float(np.median(ttg)) if ttg else math.nan
    # against the yardstick (shortest_path.hpp): medians over the runs that reached the goal (a
    # results.csv written before the figures existed has no column: nan)
    eff = np.array([num(r.get("path_efficiency", "nan")) for r in ok if r["success"] == "1"])
    teff = np.array([num(r.get("time_efficiency", "nan")) for r in ok if r["success"] == "1"])
    out["path_eff"] = float(np.median(eff[np.isfinite(eff)])) if np.isfinite(eff).any() else math.nan
    # the time to goal against the shortest path at the operator's speed (target: within 1.3x)
    out["time_ratio"] = float(np.median(1.0 / teff[np.isfinite(teff)])) if np.isfinite(teff).any() else math.nan
    out["escapes"] = float(np.mean([num(r["escape_activations"]) for r in ok]))
    out["stuck"] = float(np.mean([num(r["stuck_time_s"]) for r in ok]))
    split = [num(r["formation_split_s"]) / max(num(r["sim_time_s"]), 1e-9) for r in ok]
    out["split_pct"] = 100.0 * float(np.mean(split))
    out["split_ok"] = 100.0 * sum(1 for s in split if s < 0.01) / n
    # the longest split stretch of a run: how long the formation took to rejoin at worst (a
    # results.csv written before the figure existed has no column: nan)
    rejoin = np.array([num(r.get("formation_rejoin_s", "nan")) for r in ok])
    out["rejoin_p95"] = float(np.percentile(rejoin, 95)) if np.isfinite(rejoin).all() else math.nan
    out["rejoin_max"] = float(rejoin.max()) if np.isfinite(rejoin).all() else math.nan
    # with goal.formation_tolerance: the share of the runs that reached the goal in which the
    # formation arrived too, and how long after the leader (none measured: nan)
    goal_rows = [r for r in ok if r["success"] == "1"]
    after = np.array([num(r.get("formation_arrival_s", "nan")) - num(r["time_to_goal_s"]) for r in goal_rows])
    arrived = np.isfinite(after)
    out["arrival_measured"] = bool(arrived.any())
    out["arrived"] = 100.0 * float(arrived.mean()) if goal_rows else math.nan
    out["arrival_p95"] = float(np.percentile(after[arrived], 95)) if arrived.any() else math.nan
    return out


HEAD = ("| {key} | runs | goal | contact-free | leader-obstacle | follower-obstacle | robot-robot | "
        "clearance median / p5 [m] | time to goal (median) [s] | shortest path / path (median) | "
        "time to goal / shortest at the operator's speed (median) | escapes / run | stuck [s / run] | "
        "split [% of time] | split < 1 % of time | rejoin p95 / max [s] |")
ARRIVAL_HEAD = " formation arrived / after the leader p95 [s] |"
MOVING_HEAD = " moving obstacle | moving obstacle, robot at fault | moving obstacle, commanded towards it |"


def arrival(s):
    if not math.isfinite(s.get("arrived", math.nan)):
        return "(no goal reached)"
    if not math.isfinite(s["arrival_p95"]):
        return "%.1f %% / -" % s["arrived"]
    return "%.1f %% / %.1f" % (s["arrived"], s["arrival_p95"])


def fmt_row(label, s, with_arrival=False, with_moving=False):
    if s.get("completed", 0) == 0:
        return "| %s | %d | (no completed run) |" % (label, s["runs"])
    runs = "%d" % s["runs"] if s["completed"] == s["runs"] else "%d (%d completed)" % (s["runs"], s["completed"])
    return ("| %s | %s | %.1f %% | %.1f %% | %.1f %% | %.1f %% | %.1f %% | %.3f / %.3f | %.1f | %.3f | %.2fx | %.2f | "
            "%.1f | %.2f | %.1f %% | %.1f / %.1f |") % (label, runs, s["goal"], s["contact_free"], s["leader_obstacle"],
                                          s["follower_obstacle"], s["robot_robot"], s["clear_med"], s["clear_p5"],
                                          s["ttg_med"], s["path_eff"], s["time_ratio"], s["escapes"], s["stuck"],
                                          s["split_pct"], s["split_ok"],
                                          s["rejoin_p95"], s["rejoin_max"]) + (" %s |" % arrival(s) if with_arrival else "") + (
        " %.1f %% | %.1f %% | %.1f %% |" % (s["moving"], s["moving_at_fault"], s["moving_commanded"])
        if with_moving else "")


def table(key, groups):
    # the arrival column only where the campaign measured it (formation_tolerance)
    st = [(label, stats(rows)) for label, rows in groups]
    with_arrival = any(x.get("arrival_measured", False) for _, x in st)
    with_moving = any(x.get("moving_measured", False) for _, x in st)
    head = HEAD.format(key=key) + (ARRIVAL_HEAD if with_arrival else "") + (MOVING_HEAD if with_moving else "")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for label, x in st:
        lines.append(fmt_row(label, x, with_arrival, with_moving))
    return lines


def repro(manifest, r):
    world = int(r["world"])
    name = "%s_%06d" % (manifest["campaign"], world)
    sets = "".join(" --set '%s'" % s for s in manifest.get("sets", []))
    return ("imavm_campaign %s --seed %d --only %d --out repro && imavm_sim repro/%s.yaml --controller %s%s "
            "--out repro" % (manifest["file"], manifest["seed"], world, name, r["controller"], sets))


def why(r):
    if r["status"] != "ok":
        return "%s: %s" % (r["status"], r["message"])
    parts = []
    if r["success"] != "1":
        parts.append("goal missed")
    for key, label in (("contacts_leader_obstacle", "leader-obstacle"), ("contacts_follower_obstacle",
                                                                         "follower-obstacle"),
                       ("contacts_robot_robot", "robot-robot"),
                       ("contacts_moving_obstacle", "moving-obstacle"),
                       ("contacts_moving_obstacle_at_fault", "of them at fault"),
                       ("contacts_moving_obstacle_commanded", "of them commanded towards it")):
        if num(r.get(key, "0")) > 0:
            parts.append("%d %s" % (num(r[key]), label))
    return ", ".join(parts) + "; clearance %.3f m, stuck %.0f s" % (num(r["min_clearance_m"]), num(r["stuck_time_s"]))


def plots(dirname, rows, manifest):
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from plot_run import draw_obstacles  # the run plots' drawing of obstacles and maps

    out = os.path.join(dirname, "plots")
    os.makedirs(out, exist_ok=True)
    ctrls = manifest["controllers"]
    families = list(dict.fromkeys(r["family"] for r in rows))
    # rates per family
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
    width = 0.8 / len(ctrls)
    for ax, key, title in ((axes[0], "goal", "goal reached"), (axes[1], "contact_free", "no contact at all")):
        for k, c in enumerate(ctrls):
            vals = [stats([r for r in rows if r["family"] == f and r["controller"] == c]).get(key, 0) for f in families]
            ax.bar(np.arange(len(families)) + (k - (len(ctrls) - 1) / 2) * width, vals, width, label=c,
                   color=COLORS.get(c))
        ax.set_xticks(np.arange(len(families)))
        ax.set_xticklabels(families, rotation=30)
        ax.set_title(title)
        ax.set_ylim(0, 100)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("% of runs")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "rates_per_family.png"), dpi=110)
    plt.close(fig)
    # rates per clutter density (quartile bins)
    dens = np.array([num(r["clutter_density"]) for r in rows])
    edges = np.unique(np.percentile(dens, [0, 25, 50, 75, 100]))
    if edges.size >= 2:
        fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
        centres = 0.5 * (edges[:-1] + edges[1:])
        for ax, key, title in ((axes[0], "goal", "goal reached"), (axes[1], "contact_free", "no contact at all")):
            for c in ctrls:
                vals = []
                for lo, hi in zip(edges[:-1], edges[1:]):
                    sel = [r for r in rows if r["controller"] == c and lo <= num(r["clutter_density"]) <= hi]
                    vals.append(stats(sel).get(key, math.nan))
                ax.plot(centres, vals, "o-", label=c, color=COLORS.get(c))
            ax.set_xlabel("clutter density (obstacle area / band area), quartile bins")
            ax.set_title(title)
            ax.set_ylim(0, 100)
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("% of runs")
        axes[0].legend()
        fig.tight_layout()
        fig.savefig(os.path.join(out, "rates_per_density.png"), dpi=110)
        plt.close(fig)
    # clearance CDF
    fig, ax = plt.subplots(figsize=(6, 4))
    for c in ctrls:
        v = np.sort([num(r["min_clearance_m"]) for r in rows if r["controller"] == c and r["status"] == "ok"])
        v = v[np.isfinite(v)]
        if v.size:
            ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", label=c, color=COLORS.get(c))
    ax.set_xlabel("minimum clearance of the run (footprint to anything) [m]")
    ax.set_ylabel("fraction of runs")
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "clearance_cdf.png"), dpi=110)
    plt.close(fig)
    # trajectories of the worst worlds
    worst = os.path.join(dirname, "worst")
    if os.path.isdir(worst):
        names = sorted({n for c in ctrls if os.path.isdir(os.path.join(worst, c)) for n in os.listdir(os.path.join(worst, c))})
        if names:
            cols = min(4, len(names))
            nrows = int(math.ceil(len(names) / cols))
            fig, axes = plt.subplots(nrows, cols, figsize=(4 * cols, 3.6 * nrows), squeeze=False)
            for ax, name in zip(axes.flat, names):
                drawn = False
                seen = []  # the trajectories' and the goal's points: a map's view is cut to them
                for c in ctrls:
                    run = os.path.join(worst, c, name)
                    if not os.path.exists(os.path.join(run, "signals.csv")):
                        continue
                    if not drawn:
                        with open(os.path.join(run, "scenario.yaml")) as f:
                            sc = yaml.safe_load(f)
                        draw_obstacles(ax, sc)
                        g = sc.get("goal") or {}
                        if "position" in g:
                            ax.add_patch(plt.Circle(g["position"], g.get("radius", 0.6), fill=False, ls="--",
                                                    color="k"))
                            seen.append(np.array([g["position"]], dtype=float))
                        drawn = True
                        on_map = bool((sc.get("world") or {}).get("map"))
                    data = np.genfromtxt(os.path.join(run, "signals.csv"), delimiter=",", names=True)
                    ax.plot(data["leader_x"], data["leader_y"], color=COLORS.get(c), lw=1.4, label=c)
                    seen.append(np.column_stack([data["leader_x"], data["leader_y"]]))
                    k = 1
                    while "f%d_x" % k in data.dtype.names:
                        ax.plot(data["f%d_x" % k], data["f%d_y" % k], color=COLORS.get(c), lw=0.5, alpha=0.6)
                        k += 1
                if drawn and on_map and seen:
                    pts = np.vstack(seen)
                    lo, hi = pts.min(axis=0) - 2.0, pts.max(axis=0) + 2.0
                    ax.set_xlim(lo[0], hi[0])
                    ax.set_ylim(lo[1], hi[1])
                ax.set_title(name, fontsize=9)
                ax.set_aspect("equal")
                ax.tick_params(labelsize=7)
            for ax in list(axes.flat)[len(names):]:
                ax.axis("off")
            axes.flat[0].legend(fontsize=7)
            fig.tight_layout()
            fig.savefig(os.path.join(out, "worst_trajectories.png"), dpi=100)
            plt.close(fig)


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(argv) == 2 else 2
    d = argv[1]
    rows, m, timing = load(d)
    ctrls = m["controllers"]
    families = list(dict.fromkeys(r["family"] for r in rows))
    worlds = len({r["world"] for r in rows})
    L = ["# Campaign `%s`" % m["campaign"], ""]
    L.append("%d worlds (of %d in the campaign; seed %d, world I drawn from seed + I), %d runs, controllers %s; "
             "file `%s`%s." % (worlds, m["worlds_total"], m["seed"], len(rows), ", ".join(ctrls), m["file"],
                               (", overrides " + " ".join("`%s`" % s for s in m["sets"])) if m.get("sets") else ""))
    L.append("")
    L.append("Rates are over the completed runs. *Contact* is any touch of a robot's footprint with an obstacle "
             "or another robot; *clearance* is the run's smallest footprint distance to anything; *stuck* is time "
             "with motion commanded and under 0.5 m net progress in 10 s; *split* is time with the segment from "
             "a follower to the leader crossing an obstacle.")
    L.append("")
    L.append("## By controller")
    L.append("")
    L += table("controller", [(c, [r for r in rows if r["controller"] == c]) for c in ctrls])
    L.append("")
    L.append("## By family and controller")
    L.append("")
    groups = []
    for f in families:
        for c in ctrls:
            groups.append(("%s / %s" % (f, c), [r for r in rows if r["family"] == f and r["controller"] == c]))
    L += table("family / controller", groups)
    L.append("")
    if plt is not None:
        L.append("## Plots")
        L.append("")
        for png, title in (("rates_per_family.png", "rates per family"), ("rates_per_density.png",
                                                                            "rates per clutter density"),
                           ("clearance_cdf.png", "clearance CDF"), ("worst_trajectories.png",
                                                                    "the worst worlds (first controller)")):
            L.append("![%s](plots/%s)" % (title, png))
        L.append("")
    L.append("## Failing runs")
    L.append("")
    for c in ctrls:
        bad = [r for r in rows if r["controller"] == c and (r["status"] != "ok" or r["success"] != "1" or
                                                           num(r["collisions"]) > 0)]
        L.append("### %s: %d of %d runs" % (c, len(bad), sum(1 for r in rows if r["controller"] == c)))
        L.append("")
        for r in bad[:40]:
            L.append("- world %s (%s): %s  \n  `%s`" % (r["world"], r["family"], why(r), repro(m, r)))
        if len(bad) > 40:
            L.append("- ... and %d more (results.csv has them all)" % (len(bad) - 40))
        L.append("")
    if timing:
        wall = sum(num(t["wall_s"]) for t in timing)
        sim = sum(num(t["sim_s"]) for t in timing)
        L.append("## Time")
        L.append("")
        L.append("%d runs took %.0f CPU-seconds (%.1f runs per CPU-minute), %.0f s simulated (%.0fx real time per "
                 "process)." % (len(timing), wall, 60.0 * len(timing) / max(wall, 1e-9), sim, sim / max(wall, 1e-9)))
        for c in ctrls:
            w = [num(t["wall_s"]) for t in timing if t["controller"] == c]
            if w:
                L.append("- %s: median %.2f s per run, slowest %.2f s" % (c, float(np.median(w)), max(w)))
        L.append("")
    with open(os.path.join(d, "report.md.tmp"), "w") as f:
        f.write("\n".join(L))
    os.replace(os.path.join(d, "report.md.tmp"), os.path.join(d, "report.md"))
    if plt is None:
        print("campaign_report: matplotlib is missing (apt-get install python3-matplotlib): no plots",
              file=sys.stderr)
    else:
        plots(d, rows, m)
    print(os.path.join(d, "report.md"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
