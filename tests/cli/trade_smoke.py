#!/usr/bin/env python3
"""The trade sweep's miniature (bench/trade --smoke): every point has a row in the CSV and
the Markdown table, references have zero error, a point past the stability bound is marked,
one Pareto plot per observable is drawn, and the miniature's physics holds (frictionless
packings near isostatic Z* = 4, frictional ones below it and with a higher peak friction).
Usage: trade_smoke.py ROOT GDEM_RUN OUT

The friction is compared over all the points of each sample that ran (the median of their
peak tau / sigma_n), not at one point: 64 discs sheared to gamma = 0.06 vary from one
realisation to the next by more than the two samples differ at one point. A run on
2026-12-17 (trajectories changed at the rounding level by the Verlet list's inner skin):
the dt references' "steady" friction 0.296 (B-0) against 0.194 (B-0.5), the reverse of the
physics, and the 12 points' steady values 0.20-0.30 and 0.18-0.33, not separated; their
peaks 0.27-0.45 (median 0.388) and 0.36-0.55 (median 0.435), higher for B-0.5 at 11 of the
12 settings.
"""
import csv
import math
import os
import shutil
import statistics
import subprocess
import sys

root, binary, out = sys.argv[1:4]
shutil.rmtree(out, ignore_errors=True)  # the sweep resumes: start from nothing
subprocess.run([os.path.join(root, "bench", "trade"), "--smoke", "--bin", binary, "--out", out,
                "--jobs", "2"], check=True)
with open(os.path.join(out, "trade.csv")) as f:
    rows = list(csv.DictReader(f))
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)


# 2 samples x (dt: 4 + 2 + 1 + twin, I: 2, kappa: 2, combined: 1) points
check(len(rows) == 2 * 13, f"expected 26 rows, got {len(rows)}")
with open(os.path.join(out, "trade.md")) as f:
    tables = f.read().strip().split("\n\n")
check(len(tables[0].split("\n")) == len(rows) + 2, "trade.md: one line per point")
check("Noise floor" in tables[1] and "| B-0.5 |" in tables[-1], "trade.md: no noise floor table")
for r in rows:
    if r["role"] == "reference":
        for k in ("e_iso", "z_star", "peak", "gamma_peak", "steady", "eps_v"):
            check(float(r["err_" + k]) == 0.0, f"{r['name']}: reference error {k} not 0")
    elif r["status"] == "ok":
        check(all(r["err_" + k] != "" and math.isfinite(float(r["err_" + k]))
                  for k in ("e_iso", "peak")), f"{r['name']}: no error measured")
    past = r["integrator"] == "gear3" and float(r["dt_factor"]) > 0.1
    check((r["past_bound"] == "True") == past, f"{r['name']}: past_bound {r['past_bound']}")
    # (only a point past the stability bound may fail: every other one must have run)
    check(r["status"] == "ok" or past, f"{r['name']}: status {r['status']} within the bound")
refs = {(r["sample"], r["axis"]): r for r in rows if r["role"] == "reference"}
check(len(refs) == 6, f"expected a reference per sample and axis, got {sorted(refs)}")
b0, b5 = refs.get(("B-0", "dt")), refs.get(("B-0.5", "dt"))
check(b0 is not None and b5 is not None, f"no dt reference for B-0 or B-0.5: {sorted(refs)}")
if b0 and b5:
    check(abs(float(b0["coordination"]) - 4.0) < 0.15, f"B-0 Z* {b0['coordination']}")
    check(float(b5["coordination"]) < float(b0["coordination"]) - 0.3, "B-0.5 Z* not below B-0")
peaks = {s: statistics.median(float(r["tau_over_sigma_n_max"]) for r in rows
                              if r["sample"] == s and r["status"] == "ok")
         for s in ("B-0", "B-0.5")}
check(peaks["B-0.5"] > peaks["B-0"] + 0.02, f"B-0.5 not more frictional than B-0: median peaks {peaks}")
for k in ("e_iso", "z_star", "peak", "gamma_peak", "steady", "eps_v"):
    p = os.path.join(out, f"pareto-{k}.png")
    check(os.path.exists(p) and os.path.getsize(p) > 1000, f"{p} missing")
if failures:
    print("trade smoke test failed:\n  " + "\n  ".join(failures))
    sys.exit(1)
print(f"trade smoke test: {len(rows)} points, references exact, plots drawn")
