#!/usr/bin/env python3
"""bench/ab_inprocess.py on a small dense state: the control (HEAD against itself, a sheared
cell, B a team of two threads, A one thread on each CPU in turn) must run the same trajectory
in both simulations (a team's is the one thread's, bit for bit); a bad --pairs is refused.
This keeps the script's renaming of simulation.hpp in step with the header (HEAD's, with the
working tree's other headers: --other-headers, so that uncommitted changes elsewhere do not
fail it). Usage: ab_inprocess_smoke.py ROOT WORK
"""
import json
import math
import os
import random
import shutil
import subprocess
import sys

root, work = sys.argv[1:3]
if subprocess.run(["git", "-C", root, "rev-parse", "HEAD"], capture_output=True).returncode:
    print("not a git checkout: no revision to compare with")
    sys.exit(77)  # (ctest: skipped)
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)

# A triangular lattice of 20 x 20 discs, radii 0.49-0.53 at spacing 1: many overlaps, the
# list rebuilt now and then as the cell shears.
random.seed(3)
cols, rows, dy = 20, 20, math.sqrt(3.0) / 2.0
s, radius = [], []
for r in range(rows):
    for c in range(cols):
        s.append([(c + 0.5 * (r % 2) + 0.25) / cols, (r + 0.5) / rows])
        radius.append(0.49 + 0.04 * random.random())
state = {"format": "gdem-state", "version": 1, "density": 1.0,
         "h": [[float(cols), 0.0], [0.0, rows * dy]], "discs": {"s": s, "radius": radius}}
path = os.path.join(work, "state.json")
with open(path, "w") as f:
    json.dump(state, f)

script = os.path.join(root, "bench", "ab_inprocess.py")
r = subprocess.run([sys.executable, script, "--state", path, "--cell", "shear", "--control",
                    "--pairs", "3", "--block", "20", "--threads-b", "2", "--other-headers"],
                   capture_output=True, text=True)
if r.returncode != 0:
    sys.exit(f"the control failed (exit {r.returncode}): {r.stderr}")
out = json.loads(r.stdout)
print(out)
assert out["same_trajectory"] is True, out
assert out["particles"] == cols * rows and out["pairs"] == 3 and out["block"] == 20, out
assert out["threads"] == [1, 2], out

bad = subprocess.run([sys.executable, script, "--state", path, "--pairs", "0"],
                     capture_output=True, text=True)
assert bad.returncode != 0 and "--pairs and --block must be at least 1" in bad.stderr, bad
print("ab_inprocess: control and refusal as expected")
