#!/usr/bin/env python3
"""The study's Slurm campaign: study.py --slurm writes one job array per dependency level
(every protocol exactly once, each after the level it depends on), and a task refuses to
start before the run it depends on is complete.   slurm_campaign.py GDEM_RUN WORKDIR"""
import os
import re
import shutil
import subprocess
import sys

binary, work = sys.argv[1], sys.argv[2]
study = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "study.py")
shutil.rmtree(work, ignore_errors=True)
out, camp = os.path.join(work, "out"), os.path.join(work, "slurm")
subprocess.run([sys.executable, study, "quick", "--bin", binary, "--out", out, "--slurm", camp,
                "--slurm-time", "02:00:00"], check=True)
seen, level_of = [], {}
for k in range(3):
    text = open(os.path.join(camp, f"level-{k}.sbatch")).read()
    names = re.search(r"names=\((.*)\)", text).group(1).split()
    size = int(re.search(r"--array=0-(\d+)", text).group(1)) + 1
    assert size == len(names), (k, size, len(names))
    assert "--time=02:00:00" in text and "--signal=B:TERM@120" in text
    for n in names:
        level_of[n] = k
    seen += names
assert not os.path.exists(os.path.join(camp, "level-3.sbatch"))
protocols = sorted(f[:-5] for f in os.listdir(os.path.join(os.path.dirname(study), "..",
                                                           "examples", "paper", "quick")))
assert sorted(seen) == protocols, "every protocol once"
assert all(level_of[n] == 0 for n in protocols if n.startswith("prep-A"))
assert all(level_of[n] == 1 for n in protocols if n.startswith(("prep-B", "shear-A")))
assert all(level_of[n] == 2 for n in protocols if n.startswith("shear-B"))
submit = open(os.path.join(camp, "submit.sh")).read()
assert submit.count("sbatch --parsable") == 3 and "afterany" in submit
# A task whose dependency is not complete refuses to run (and runs nothing).
r = subprocess.run([sys.executable, study, "quick", "--bin", binary, "--out", out, "--task",
                    "prep-B-1"], capture_output=True, text=True)
assert r.returncode != 0 and "prep-A-0, which is not complete" in r.stderr, r.stderr
assert not os.path.exists(os.path.join(out, "prep-B-1"))
print(f"campaign of {len(seen)} runs in 3 levels: ok")
