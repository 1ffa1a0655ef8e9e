#!/usr/bin/python3
"""Writes a campaign's section of docs/results.md from a campaign directory.

    scripts/campaign_results.py CAMPAIGN_DIR DOCS_DIR

Copies the tables of CAMPAIGN_DIR/report.md (by controller, by family) and its plots
(DOCS_DIR/results/campaign_*.png for the standard campaign, NAME_campaign_*.png for campaign NAME)
between the markers <!-- campaign:begin --> and <!-- campaign:end --> (<!-- campaign-NAME:begin -->
and <!-- campaign-NAME:end -->) of DOCS_DIR/results.md, appended when absent; the rest of the
page, written by scripts/write_results.py, is kept. scripts/campaign.sh runs it after each
held-out campaign.
"""
import json
import os
import shutil
import sys

BEGIN, END = "<!-- campaign:begin -->", "<!-- campaign:end -->"


def section(report, title):
    lines = report.split("\n")
    out, on = [], False
    for ln in lines:
        if ln.startswith("## "):
            on = ln[3:].strip() == title
            continue
        if on:
            out.append(ln)
    return [ln for ln in out if ln.strip()]


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    cdir, docs = argv[1], argv[2]
    with open(os.path.join(cdir, "report.md")) as f:
        report = f.read()
    with open(os.path.join(cdir, "campaign.json")) as f:
        m = json.load(f)
    figdir = os.path.join(docs, "results")
    os.makedirs(figdir, exist_ok=True)
    name = m.get("campaign", "standard")
    begin, end, prefix = BEGIN, END, "campaign_"
    if name != "standard":
        begin, end = "<!-- campaign-%s:begin -->" % name, "<!-- campaign-%s:end -->" % name
        prefix = name + "_campaign_"
    title = ("## Campaign: %d random worlds, held-out seeds" % m["worlds_run"] if name == "standard" else
             "## Campaign `%s`: %d random worlds, held-out seeds" % (name, m["worlds_run"]))
    L = [begin, "", title, ""]
    L.append("Written by `scripts/campaign.sh` (`imavm_campaign %s --seed %d`): every world of the %s "
             "campaign (%s) with each controller, %d runs. The seeds start at %d; the parameters were chosen on "
             "seeds below 10^6 and never on these. The operator is the naive goal-seeking model (it heads for "
             "the goal, re-decides every 0.2-0.5 s with noise and yields to the force it feels; it never plans "
             "a path). See `docs/campaigns.md` for the families and the definitions." %
             (m["file"], m["seed"], name, ", ".join(m["controllers"]), len(m["controllers"]) * m["worlds_run"],
              m["seed"]))
    L.append("")
    L += ["### By controller", ""] + section(report, "By controller") + [""]
    L += ["### By family and controller", ""] + section(report, "By family and controller") + [""]
    L += section(report, "Time") + [""]
    for png in ("rates_per_family", "rates_per_density", "clearance_cdf", "worst_trajectories"):
        src = os.path.join(cdir, "plots", png + ".png")
        if os.path.exists(src):
            shutil.copyfile(src, os.path.join(figdir, prefix + png + ".png"))
            L.append("![%s](results/%s%s.png)" % (png, prefix, png))
    L += ["", "The failing worlds, each with the line that reruns it, are in the campaign's `report.md`.", "", end]
    path = os.path.join(docs, "results.md")
    text = open(path).read() if os.path.exists(path) else ""
    if begin in text and end in text:
        text = text[:text.index(begin)] + "\n".join(L) + text[text.index(end) + len(end):]
    else:
        text = text.rstrip("\n") + "\n\n" + "\n".join(L) + "\n"
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
