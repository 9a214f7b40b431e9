#!/usr/bin/env python3
"""Draws the study's figures from campaign directories (the --out of scripts/study):
  zstar_vs_e.png     Z* against e_iso for every prepared sample (A and B)
  shear_curves.png   tau/sigma_n and eps_v against gamma for the A and B shears
  phi_vs_zstar.png   peak friction angle against Z* for the B shears, per mu_s
Usage: plot.py DIR... [--out FOLDER] (default: the first DIR)."""
import argparse
import csv
import json
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def summaries(d):
    runs = {}
    for name in sorted(os.listdir(d)):
        path = os.path.join(d, name, "summary.json")
        if os.path.exists(path):
            with open(path) as f:
                s = json.load(f)
            if "final_state" in s:  # complete runs only
                runs[name] = (os.path.join(d, name), s)
    return runs


def series(folder, stage):
    with open(os.path.join(folder, stage["time_series"])) as f:
        rows = list(csv.DictReader(f))
    return [float(r["gamma"]) for r in rows], [float(r["tau_over_sigma_n"]) for r in rows], \
        [float(r["eps_v"]) for r in rows]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--out")
    a = ap.parse_args()
    out = a.out or a.dirs[0]
    os.makedirs(out, exist_ok=True)
    campaigns = [(os.path.basename(os.path.normpath(d)), summaries(d)) for d in a.dirs]

    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    for label, runs in campaigns:
        for kind, marker in (("A", "o"), ("B", "s")):
            pts = [(s["stages"][-1]["void_ratio"], s["stages"][-1]["coordination"], n.split("-")[2])
                   for n, (_, s) in runs.items() if n.startswith(f"prep-{kind}-")]
            if not pts:
                continue
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker, ls="none",
                    label=f"{label} {kind}" if len(campaigns) > 1 else f"type {kind}")
            for e, z, mu in pts:
                ax.annotate(mu, (e, z), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("e_iso")
    ax.set_ylabel("Z*")
    ax.legend(fontsize=7)
    ax.set_title("Z* against e (labels: mu_iso)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "zstar_vs_e.png"), dpi=120)

    shears = [(label, n, r) for label, runs in campaigns for n, r in runs.items() if n.startswith("shear-")]
    if shears:
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 7), sharex=True)
        for label, n, (folder, s) in sorted(shears):
            m = re.match(r"shear-([AB])-([\d.]+)-mus([\d.]+)", n)
            if not m or (m.group(1) == "B" and m.group(2) != m.group(3)):
                continue  # the B-mu_iso, mu_s = mu_iso tests, beside their A twins
            g, tau, ev = series(folder, s["stages"][-1])
            style = "-" if m.group(1) == "A" else "--"
            name = f"{m.group(1)} mu={m.group(3)}" + (f" ({label})" if len(campaigns) > 1 else "")
            ax1.plot(g, tau, style, label=name)
            ax2.plot(g, ev, style)
        ax1.set_ylabel("tau / sigma_n")
        ax1.legend(fontsize=7, ncol=2)
        ax2.set_ylabel("eps_v (compression > 0)")
        ax2.set_xlabel("gamma")
        fig.tight_layout()
        fig.savefig(os.path.join(out, "shear_curves.png"), dpi=120)

        fig, ax = plt.subplots(figsize=(5, 4))
        for label, runs in campaigns:
            by_mus = {}
            for n, (folder, s) in runs.items():
                m = re.match(r"shear-B-([\d.]+)-mus([\d.]+)", n)
                prep = runs.get(f"prep-B-{m.group(1)}") if m else None
                if prep:
                    by_mus.setdefault(m.group(2), []).append(
                        (prep[1]["stages"][-1]["coordination"], s["stages"][-1]["friction_angle_deg"]))
            for mus, pts in sorted(by_mus.items()):
                pts.sort()
                ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=f"{label} mu_s = {mus}")
        ax.set_xlabel("Z* (B samples)")
        ax.set_ylabel("peak friction angle (deg)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(out, "phi_vs_zstar.png"), dpi=120)
    print(f"plots written to {out}")


if __name__ == "__main__":
    main()
