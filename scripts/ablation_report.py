#!/usr/bin/env python3
"""The ablation table of docs/stages.md from campaign runs (scripts/ablation.sh).

    ablation_report.py OUT_DIR [DOCS_FILE]

OUT_DIR holds one campaign directory per campaign (standard/, large/), each with the results.csv
of imavm_campaign run with `paper`, `imavm`, `imavm-STAGE` for each stage left out and the
baselines. For every controller the figures are campaign_report.py's (goal, contacts by kind,
clearance, split, stuck, time to goal), and for every `imavm-STAGE` the paired change against
`imavm` on the same worlds: worlds whose goal was lost / won, worlds with a contact gained / lost.
A stage *buys* something where leaving it out loses more worlds than it wins on a figure (goal,
contact-free, split < 1 %, a split longer by more than 1 s, a clearance smaller by more than 1 cm,
a time to goal longer by more than 1 s) beyond the paired noise: the sign test's two-sided p < 0.05.

OUT_DIR/haptic/runs.csv, when present, is imavm_bench_haptic's run table of the controllers' master
chains (`default` is imavm's, `controller NAME` the others'): passive runs and the force error.

Writes OUT_DIR/ablation.md, and, with DOCS_FILE, the text between the markers
`<!-- ablation:begin -->` and `<!-- ablation:end -->` of DOCS_FILE.
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from campaign_report import load, num, stats  # noqa: E402

BEGIN, END = "<!-- ablation:begin -->", "<!-- ablation:end -->"


def sign_test_p(wins, losses):
    """Two-sided exact sign test of wins against losses (ties dropped)."""
    n = wins + losses
    if n == 0:
        return 1.0
    k = min(wins, losses)
    tail = sum(math.comb(n, i) for i in range(0, k + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def by_controller(rows):
    out = {}
    for r in rows:
        out.setdefault(r["controller"], {})[r["world"]] = r
    return out


def goal(r):
    return r["status"] == "ok" and r["success"] == "1"


def clean(r):
    return r["status"] == "ok" and num(r["collisions"]) == 0


def together(r):
    return r["status"] == "ok" and num(r["formation_split_s"]) / max(num(r["sim_time_s"]), 1e-9) < 0.01


def paired(ref, other, key):
    """(worlds the reference has and `other` lacks, the reverse) for the predicate `key`."""
    lost = won = 0
    for w, r in ref.items():
        o = other.get(w)
        if o is None:
            continue
        a, b = key(r), key(o)
        lost += a and not b
        won += b and not a
    return lost, won


def paired_value(ref, other, key, tol):
    """(worlds where `other`'s figure is worse than the reference's by more than tol, better by more
    than tol) for a figure where larger is better (key returns None where it does not apply)."""
    worse = better = 0
    for w, r in ref.items():
        o = other.get(w)
        if o is None:
            continue
        a, b = key(r), key(o)
        if a is None or b is None:
            continue
        worse += b < a - tol
        better += b > a + tol
    return worse, better


def clearance(r):
    v = num(r["min_clearance_m"])
    return v if r["status"] == "ok" and math.isfinite(v) else None


def quickness(r):
    """Minus the time to goal (larger is better), where the goal was reached."""
    return -num(r["time_to_goal_s"]) if goal(r) else None


def togetherness(r):
    """Minus the time the formation was split (larger is better)."""
    return -num(r["formation_split_s"]) if r["status"] == "ok" else None


def fmt(x, spec="%.1f"):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else spec % x


def verdict(changes):
    """What leaving the stage out does, from the paired changes (figure -> (lost, won))."""
    parts = []
    for name, (lost, won) in changes.items():
        p = sign_test_p(lost, won)
        if p < 0.05:
            parts.append(("costs " if lost > won else "gains ") + name)
    return ", ".join(parts) if parts else "no significant change"


def campaign_section(name, rows, manifest):
    ctrl = by_controller(rows)
    order = manifest.get("controllers", sorted(ctrl))
    lines = ["### %s (%s, seed %s, %s worlds, shard %s)" % (name, manifest.get("campaign", name),
                                                           manifest.get("seed", "?"),
                                                           len(next(iter(ctrl.values()))) if ctrl else 0,
                                                           manifest.get("shard", "1/1")), ""]
    head = ("| controller | goal | contact-free | leader-obstacle | follower-obstacle | robot-robot | "
            "clearance p5 [m] | time to goal [s] | stuck [s] | split [%] | split < 1 % |")
    lines += [head, "|" + "---|" * (head.count("|") - 1)]
    for c in order:
        if c not in ctrl:
            continue
        s = stats(list(ctrl[c].values()))
        if s.get("completed", 0) == 0:
            lines.append("| %s | no completed run |%s" % (c, " |" * (head.count("|") - 3)))
            continue
        lines.append("| %s | %s %% | %s %% | %s %% | %s %% | %s %% | %s | %s | %s | %s | %s %% |" % (
            c, fmt(s["goal"]), fmt(s["contact_free"]), fmt(s["leader_obstacle"]), fmt(s["follower_obstacle"]),
            fmt(s["robot_robot"]), fmt(s["clear_p5"], "%.3f"), fmt(s["ttg_med"]), fmt(s["stuck"], "%.2f"),
            fmt(s["split_pct"], "%.2f"), fmt(s["split_ok"])))
    lines.append("")
    if "imavm" in ctrl:
        ref = ctrl["imavm"]
        lines += ["Leaving one stage out of `imavm`, paired on the same worlds (worlds lost / won against "
                  "`imavm`; *significant*: two-sided sign test p < 0.05):", "",
                  "| left out | goal lost / won | contact-free lost / won | split < 1 % lost / won | "
                  "split longer / shorter (by > 1 s) | clearance smaller / larger (by > 1 cm) | "
                  "time to goal longer / shorter (by > 1 s) | verdict |",
                  "|---|---|---|---|---|---|---|---|"]
        for c in order:
            if not c.startswith("imavm-") or c not in ctrl:
                continue
            ch = {"goal": paired(ref, ctrl[c], goal), "contact-free": paired(ref, ctrl[c], clean),
                  "split < 1 %": paired(ref, ctrl[c], together),
                  "split time": paired_value(ref, ctrl[c], togetherness, 1.0),
                  "clearance": paired_value(ref, ctrl[c], clearance, 0.01),
                  "time to goal": paired_value(ref, ctrl[c], quickness, 1.0)}
            lines.append("| %s | %d / %d | %d / %d | %d / %d | %d / %d | %d / %d | %d / %d | %s |" % (
                c[len("imavm-"):], *ch["goal"], *ch["contact-free"], *ch["split < 1 %"], *ch["split time"],
                *ch["clearance"], *ch["time to goal"], verdict(ch)))
        lines.append("")
    return lines


def haptic_section(path):
    """The master's chain of each controller (imavm_bench_haptic --grid held_out): passive runs,
    the least energy the operator port held, the force error on the hand."""
    import csv
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    layers = []
    for r in rows:
        if r["layer"] not in layers:
            layers.append(r["layer"])
    lines = ["### master (imavm_bench_haptic --grid held_out: walls, a spring and recorded force streams, "
             "hands, round trips 0-1 s, constant and varying channels)", "",
             "| controller's master chain | passive runs | least port energy [J] | RMS force error [N] | "
             "RMS force error, round trip >= 0.3 s [N] |", "|---|---|---|---|---|"]
    for name in layers:
        rs = [r for r in rows if r["layer"] == name]
        label = "imavm" if name == "default" else name.replace("controller ", "")
        passive = sum(r["passive"] == "1" for r in rs)
        least = min(num(r["min_energy_j"]) for r in rs)
        err = sum(num(r["rms_error_n"]) for r in rs) / len(rs)
        slow = [num(r["rms_error_n"]) for r in rs if num(r["rtt_s"]) >= 0.3]
        lines.append("| %s | %d / %d | %.3g | %.4f | %s |" % (label, passive, len(rs), least, err,
                                                           fmt(sum(slow) / len(slow), "%.4f") if slow else "-"))
    return lines + [""]


def main(argv):
    if len(argv) < 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    out = argv[1]
    lines = []
    for name in ("standard", "large"):
        d = os.path.join(out, name)
        if not os.path.exists(os.path.join(d, "results.csv")):
            continue
        rows, manifest, _ = load(d)
        lines += campaign_section(name, rows, manifest)
    hp = os.path.join(out, "haptic", "runs.csv")
    if os.path.exists(hp):
        lines += haptic_section(hp)
    if not lines:
        print("ablation_report: no campaign under %s (expected standard/, large/ or haptic/)" % out, file=sys.stderr)
        return 2
    text = "\n".join(lines) + "\n"
    with open(os.path.join(out, "ablation.md"), "w") as f:
        f.write(text)
    if len(argv) > 2:
        doc = open(argv[2]).read()
        if BEGIN not in doc or END not in doc:
            print("ablation_report: %s has no %s ... %s markers" % (argv[2], BEGIN, END), file=sys.stderr)
            return 2
        head, rest = doc.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        tmp = argv[2] + ".tmp"
        with open(tmp, "w") as f:
            f.write(head + BEGIN + "\n" + text + END + tail)
        os.replace(tmp, argv[2])
    print("ablation_report: %s/ablation.md%s" % (out, (", " + argv[2]) if len(argv) > 2 else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
