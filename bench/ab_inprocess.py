#!/usr/bin/env python3
"""The step loop of the working tree against a revision's, in one process: B/A with its spread.

    bench/ab_inprocess.py --state FILE [--rev REV] [--cell fixed|shear] [--law frictional|
                          frictionless] [--integrator velocity_verlet|gear3] [--pairs P]
                          [--block S] [--cpu C] [--control] [--threads-a N] [--threads-b N]
                          [--other-headers] [--cell-b fixed|shear]

For changes of a few per cent, which this project's VMs hide from whole runs (bench/ab.py's
pairs of runs a second apart range 0.7-1.4 on a bad day). The revision's
include/gdem/simulation.hpp is compiled beside the working tree's, renamed SimulationBase,
into one binary (bench/ab_inprocess.cpp, -O3 -march=native as the native build), which runs
both simulations on the same state in alternate blocks of S steps (A then B, P pairs) on one
CPU: each pair sees the same moment of the machine. Prints one JSON line: the median of the
pairs' B/A speed ratios, their quartiles, and whether the trajectories stayed the same.
--control compares the revision with itself: what the method reads for no change (on
2026-12-25, 0.989-1.002 over 150-200 pairs of 500 steps: judge a B/A against that).
--threads-a/--threads-b run A or B with a team (the process then runs on every CPU it may
use, not on --cpu): --control --threads-b 2 reads the speed-up of two threads over one at
the same moments. --cell-b gives B another cell: --control --cell shear --cell-b fixed reads
the fixed cell's speed over the shear's.

Every other header is the working tree's for both: the step's (concepts.hpp, catalogue.hpp,
core/, contact/, integrate/, cell/, search/) must be the revision's (the script refuses
otherwise, unless --other-headers: where the change there is one the revision's
simulation.hpp does not see, such as a new trait). The scene is gdem-bench's (bench/scene.hpp):
by default frictional velocity Verlet in a fixed cell, 200 pairs of 500 steps, --rev HEAD.
Two scenes side by side (--cell-b) share the caches unevenly: their ratio depends on which
runs first in a pair (docs/performance.md, "Measured in one process"); the tool is for one
scene in two builds.
"""
import argparse
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HEADER = "include/gdem/simulation.hpp"
# What the step loop is made of besides simulation.hpp: these must be the revision's.
STEP_HEADERS = ["concepts.hpp", "catalogue.hpp", "core", "contact", "integrate", "cell", "search"]


def base_header(rev):
    """The revision's simulation.hpp with its class renamed SimulationBase and the names it
    shares with the working tree's (namespace-level) left out."""
    text = subprocess.run(["git", "-C", ROOT, "show", f"{rev}:{HEADER}"], check=True,
                          capture_output=True, text=True).stdout
    edits = [("class Simulation {", "class SimulationBase {"),
             ("  Simulation(Law law,", "  SimulationBase(Law law,"),
             ("namespace detail {\nstruct NoStorage {};\n}  // namespace detail\n", "")]
    for old, new in edits:
        if text.count(old) != 1:
            sys.exit(f"ab_inprocess: {rev}'s {HEADER} does not have {old!r} once")
        text = text.replace(old, new)
    start = text.find("template <class Search>\nconcept tests_blocks")
    end = text.find("};\n", start)
    if start < 0 or end < 0:
        sys.exit(f"ab_inprocess: {rev}'s {HEADER} has no tests_blocks concept to leave out")
    text = text[:start] + text[end + 3:]
    return text.replace("#pragma once", '#pragma once\n#include "gdem/simulation.hpp"', 1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--state", required=True)
    ap.add_argument("--rev", default="HEAD")
    ap.add_argument("--cell", choices=["fixed", "shear"], default="fixed")
    ap.add_argument("--cell-b", choices=["fixed", "shear"],
                    help="B's cell, where it is not --cell's (with --control: one build's "
                         "scenes side by side)")
    ap.add_argument("--law", choices=["frictional", "frictionless"], default="frictional")
    ap.add_argument("--integrator", choices=["velocity_verlet", "gear3"],
                    default="velocity_verlet")
    ap.add_argument("--pairs", type=int, default=200)
    ap.add_argument("--block", type=int, default=500)
    ap.add_argument("--cpu", type=int, default=max(os.sched_getaffinity(0)))
    ap.add_argument("--control", action="store_true",
                    help="B is the revision too: the method's reading for no change")
    ap.add_argument("--other-headers", action="store_true",
                    help="go on where other step headers differ (both builds use the working "
                         "tree's: right where the revision's simulation.hpp ignores the change)")
    ap.add_argument("--threads-a", type=int, default=1)
    ap.add_argument("--threads-b", type=int, default=1)
    a = ap.parse_args()
    if a.pairs < 1 or a.block < 1:
        sys.exit("ab_inprocess: --pairs and --block must be at least 1")
    if a.threads_a < 1 or a.threads_b < 1:
        sys.exit("ab_inprocess: --threads-a and --threads-b must be at least 1")
    cpus = {a.cpu} if max(a.threads_a, a.threads_b) == 1 else os.sched_getaffinity(0)
    step = [f"include/gdem/{d}" for d in STEP_HEADERS]
    others = subprocess.run(["git", "-C", ROOT, "diff", "--name-only", a.rev, "--", *step],
                            check=True, capture_output=True, text=True).stdout.split()
    if others and not a.other_headers:
        sys.exit(f"ab_inprocess: {', '.join(others)} differ from {a.rev}, and both builds would "
                 "use the working tree's")
    with tempfile.TemporaryDirectory() as tmp:
        with open(os.path.join(tmp, "ab_base_simulation.hpp"), "w") as f:
            f.write(base_header(a.rev))
        flags = {"shear": ["-DAB_CELL_SHEAR"], "frictionless": ["-DAB_FRICTIONLESS"],
                 "gear3": ["-DAB_GEAR3"]}
        defs = flags.get(a.cell, []) + flags.get(a.law, []) + flags.get(a.integrator, [])
        if a.cell_b:
            defs.append(f"-DAB_CELL_B_{a.cell_b.upper()}")
        if a.control:
            defs.append("-DAB_CONTROL")
        exe = os.path.join(tmp, "ab-inprocess")
        subprocess.run(["g++", "-std=c++20", "-O3", "-DNDEBUG", "-march=native", "-fopenmp",
                        "-I", tmp, "-I", os.path.join(ROOT, "include"), "-I",
                        "/usr/include/eigen3", *defs, os.path.join(ROOT, "bench",
                                                                   "ab_inprocess.cpp"),
                        "-o", exe], check=True)
        r = subprocess.run([exe, a.state, str(a.pairs), str(a.block), str(a.threads_a),
                            str(a.threads_b)], capture_output=True, text=True,
                           preexec_fn=lambda: os.sched_setaffinity(0, cpus))
        if r.returncode != 0:
            sys.exit(f"ab_inprocess: the run failed (exit {r.returncode}): {r.stderr.strip()}")
        print(r.stdout.strip())


if __name__ == "__main__":
    main()
