#!/usr/bin/env python3
"""Asserts the study's qualitative laws on the runs in OUT (see run_subset.sh)."""
import json
import sys

out = sys.argv[1]


runs = ("prep-A-0", "prep-A-1", "prep-B-1", "shear-short-A-1", "shear-short-B-1")
summaries = {}
for name in runs:
    with open(f"{out}/{name}/summary.json") as f:
        summaries[name] = json.load(f)


def last(name):
    return summaries[name]["stages"][-1]


a0, a1, b1 = last("prep-A-0"), last("prep-A-1"), last("prep-B-1")
sa, sb = last("shear-short-A-1"), last("shear-short-B-1")
unconverged = [name for name in runs if not summaries[name]["converged"]]
checks = [
    ("every run reached its stages' equilibria (summary.json: converged)", not unconverged,
     f"not converged: {', '.join(unconverged) or 'none'}"),
    ("frictionless packing is isostatic: |Z* - 4| < 0.1", abs(a0["coordination"] - 4.0) < 0.1,
     f"Z*(A-0) = {a0['coordination']:.3f}"),
    ("A-0 is as dense as the study's (e within 0.01 of 0.1865)", abs(a0["void_ratio"] - 0.1865) < 0.01,
     f"e(A-0) = {a0['void_ratio']:.4f}"),
    ("A is looser than B at mu = 1 (by > 0.03 in e)", a1["void_ratio"] > b1["void_ratio"] + 0.03,
     f"e(A-1) = {a1['void_ratio']:.4f}, e(B-1) = {b1['void_ratio']:.4f}"),
    ("B keeps the dense e of A-0 (within 0.01)", abs(b1["void_ratio"] - a0["void_ratio"]) < 0.01,
     f"e(B-1) = {b1['void_ratio']:.4f}"),
    ("frictional Z* is well below 4 (< 3.4) for both", a1["coordination"] < 3.4 and b1["coordination"] < 3.4,
     f"Z*(A-1) = {a1['coordination']:.3f}, Z*(B-1) = {b1['coordination']:.3f}"),
    ("A contracts in shear (eps_v > 0)", sa["eps_v_final"] > 0.0, f"eps_v(A-1) = {sa['eps_v_final']:+.5f}"),
    ("B dilates in shear (eps_v < 0)", sb["eps_v_final"] < 0.0, f"eps_v(B-1) = {sb['eps_v_final']:+.5f}"),
    ("B is stronger than A early in shear", sb["tau_over_sigma_n_max"] > sa["tau_over_sigma_n_max"],
     f"tau/sn max: A {sa['tau_over_sigma_n_max']:.3f}, B {sb['tau_over_sigma_n_max']:.3f}"),
]
failed = 0
for what, ok, value in checks:
    print(f"{'ok  ' if ok else 'FAIL'} {what}: {value}")
    failed += not ok
sys.exit(1 if failed else 0)
