#!/usr/bin/env python3
"""Kills gdem-run with SIGKILL at random points, resumes it (gdem-run --resume DIR), and checks
that the results are bit-identical to an uninterrupted run: state.json and every CSV byte for
byte, summary.json value for value except the wall-clock fields. Also stops a run with SIGTERM
and checks that it exits 128 + 15 with a checkpoint, then resumes it.

    kill_resume.py GDEM_RUN WORKDIR [--kills K] [--seed S]

The protocol is small and frictional (shake, compress, shear: Gear derivatives, springs, the
stress-controlled cell, the shaker's random generator and loop state all cross a checkpoint)."""
import argparse
import filecmp
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time

PROTOCOL = {
    "particles": {"count": 64, "seed": 3},
    "model": {"kappa": 1e4, "mu": 0.5},
    "checkpoint_every_seconds": 0.02,
    "stages": [
        {"type": "lattice"},
        {"type": "shake", "diameters": 2},
        {"type": "compress", "mu": 0.5,
         "equilibrium": {"stress_tolerance": 1e-3, "unbalanced_force": 1e-2,
                         "kinetic_energy": 1e-6}},
        {"type": "shear", "mu": 0.5, "inertial_number": 1e-3, "gamma_max": 0.02},
    ],
}
WALL_FIELDS = {"wall_seconds", "particle_steps_per_second"}


def start(binary, args):
    return subprocess.Popen([binary] + args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def run_fresh_or_resume(binary, protocol, out):
    if os.path.exists(os.path.join(out, "checkpoint.json")):
        return start(binary, ["--resume", out])
    return start(binary, [protocol, "--out", out])  # killed before its first checkpoint


def strip_wall(x):
    if isinstance(x, dict):
        return {k: strip_wall(v) for k, v in x.items() if k not in WALL_FIELDS}
    if isinstance(x, list):
        return [strip_wall(v) for v in x]
    return x


def same_results(ref, out):
    problems = []
    names = sorted(f for f in os.listdir(ref) if f.endswith((".csv", ".json")))
    for f in names:
        a, b = os.path.join(ref, f), os.path.join(out, f)
        if not os.path.exists(b):
            problems.append(f"{f} missing")
        elif f == "summary.json":
            with open(a) as ha, open(b) as hb:
                if strip_wall(json.load(ha)) != strip_wall(json.load(hb)):
                    problems.append("summary.json differs")
        elif not filecmp.cmp(a, b, shallow=False):
            problems.append(f"{f} differs")
    if os.path.exists(os.path.join(out, "checkpoint.json")):
        problems.append("checkpoint.json left behind by a finished run")
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("binary")
    ap.add_argument("workdir")
    ap.add_argument("--kills", type=int, default=12)
    ap.add_argument("--seed", type=int, default=int(os.environ.get("GDEM_KILL_SEED", "2026")))
    a = ap.parse_args()
    rng = random.Random(a.seed)
    shutil.rmtree(a.workdir, ignore_errors=True)
    os.makedirs(a.workdir)
    protocol = os.path.join(a.workdir, "protocol.json")
    with open(protocol, "w") as f:
        json.dump(PROTOCOL, f)

    ref = os.path.join(a.workdir, "ref")
    t0 = time.time()
    p = start(a.binary, [protocol, "--out", ref])
    _, err = p.communicate()
    wall = time.time() - t0
    if p.returncode != 0:
        sys.exit(f"reference run failed ({p.returncode}):\n{err.decode()}")
    print(f"reference run: {wall:.1f} s (seed {a.seed})")

    failures, kill_points = [], 0
    for trial in range(a.kills):
        out = os.path.join(a.workdir, f"killed-{trial}")
        kills_here = 0
        proc = start(a.binary, [protocol, "--out", out])
        while True:
            # Kill at a random moment of what is left (the first time anywhere in the run,
            # afterwards possibly again in the resumed run).
            if kills_here == 0 or rng.random() < 0.4:
                try:
                    proc.wait(timeout=rng.uniform(0.05, wall))
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                    kills_here += 1
                    proc = run_fresh_or_resume(a.binary, protocol, out)
                    continue
            _, err = proc.communicate()
            if proc.returncode != 0:
                failures.append(f"trial {trial}: resumed run exited {proc.returncode}: "
                                f"{err.decode()[-400:]}")
            break
        kill_points += kills_here
        problems = same_results(ref, out)
        status = "identical" if not problems else "; ".join(problems)
        print(f"trial {trial}: {kills_here} SIGKILL(s), resumed: {status}")
        if problems:
            failures.append(f"trial {trial}: {status}")

    # A run killed before its first stage (a lattice) ended: the checkpoint of its start, with
    # no discs yet (as the runner writes it), must resume too. Made from a later checkpoint.
    out = os.path.join(a.workdir, "killed-at-start")
    proc = start(a.binary, [protocol, "--out", out])
    while not os.path.exists(os.path.join(out, "checkpoint.json")) and proc.poll() is None:
        time.sleep(0.01)
    proc.kill()
    proc.wait()
    with open(os.path.join(out, "checkpoint.json")) as f:
        ck = json.load(f)
    ck.update(stage=0, summary={"gdem": ck["summary"]["gdem"], "stages": []}, stage_state=None,
              snapshots=[])
    ck["state"].update(discs={"radius": [], "s": [], "v": [], "omega": []}, springs=[], time=0.0)
    with open(os.path.join(out, "checkpoint.json"), "w") as f:
        json.dump(ck, f)
    r = subprocess.run([a.binary, "--resume", out], capture_output=True)
    problems = same_results(ref, out) if r.returncode == 0 else [
        f"resume exited {r.returncode}: {r.stderr.decode()[-300:]}"]
    print("resumed from the start checkpoint: " + ("identical" if not problems else
                                                    "; ".join(problems)))
    failures += [f"start checkpoint: {p}" for p in problems]

    # SIGTERM: a clean stop with a checkpoint and exit status 128 + 15, then a resume (sent
    # earlier in the run if it had already finished).
    out = os.path.join(a.workdir, "terminated")
    for fraction in (0.5, 0.25, 0.1):
        shutil.rmtree(out, ignore_errors=True)
        proc = start(a.binary, [protocol, "--out", out])
        time.sleep(fraction * wall)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate()
        if proc.returncode != 0:
            break
    if proc.returncode == 0:
        failures.append("SIGTERM: every signal arrived after the run had finished")
    elif proc.returncode != 128 + signal.SIGTERM or not os.path.exists(
            os.path.join(out, "checkpoint.json")) or b"--resume" not in err:
        failures.append(f"SIGTERM: exit {proc.returncode}, stderr {err.decode()[-300:]}")
    else:
        # The checkpoint mid-stage, a copy of it first: a resume must continue from the
        # stage's saved state, not restart the stage (which, the runs being deterministic,
        # would give the same files): the same checkpoint with one velocity nudged must give
        # other results.
        with open(os.path.join(out, "checkpoint.json")) as f:
            ck = json.load(f)
        sim = (ck.get("stage_state") or {}).get("simulation") or {}
        if not sim.get("steps"):
            failures.append("SIGTERM: its checkpoint is not in the middle of a stage")
        nudged = os.path.join(a.workdir, "nudged")
        shutil.copytree(out, nudged)
        r = subprocess.run([a.binary, "--resume", out], capture_output=True)
        problems = same_results(ref, out) if r.returncode == 0 else [f"resume exited {r.returncode}"]
        print(f"SIGTERM: exit 143, checkpoint written in stage {ck['stage']} at step "
              f"{sim.get('steps')}, resumed: " + ("identical" if not problems else "; ".join(problems)))
        failures += [f"SIGTERM: {p}" for p in problems]
        if not sim.get("v"):
            failures.append("SIGTERM: its checkpoint holds no velocities to nudge")
        else:
            sim["v"][0] += 1e-9
            with open(os.path.join(nudged, "checkpoint.json"), "w") as f:
                json.dump(ck, f)
            r = subprocess.run([a.binary, "--resume", nudged], capture_output=True)
            changed = r.returncode == 0 and same_results(ref, nudged)
            print("the same checkpoint with one velocity nudged by 1e-9: " +
                  ("other results (the stage's state is used)" if changed else "identical"))
            if not changed:
                failures.append("a resume ignores the stage's saved state (a nudged velocity "
                                f"changed nothing; exit {r.returncode})")

    # A fresh run over a finished one, of a protocol whose stages have other names, killed:
    # nothing of the old run may remain to read as complete (summary.json's final_state) or
    # be taken up by a sibling (state.json); finished (resumed, with a planted temporary of a
    # killed write), the directory holds the new run's files and the user's own alone.
    rerun = os.path.join(a.workdir, "rerun")
    shutil.copytree(ref, rerun)
    with open(os.path.join(rerun, "notes.txt"), "w") as f:
        f.write("the user's own\n")
    renamed = dict(PROTOCOL, stages=[dict(s, name=f"R{k}") for k, s in enumerate(PROTOCOL["stages"])])
    protocol2 = os.path.join(a.workdir, "renamed.json")
    with open(protocol2, "w") as f:
        json.dump(renamed, f)
    fresh = os.path.join(a.workdir, "fresh")
    r = subprocess.run([a.binary, protocol2, "--out", fresh], capture_output=True)
    if r.returncode != 0:
        failures.append(f"rerun: the renamed protocol failed ({r.returncode})")
    proc = start(a.binary, [protocol2, "--out", rerun])
    try:
        proc.wait(timeout=0.3 * wall)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    try:
        with open(os.path.join(rerun, "summary.json")) as f:
            stale = "final_state" in json.load(f) and proc.returncode != 0
    except (OSError, ValueError):
        stale = False
    if stale or (proc.returncode != 0 and os.path.exists(os.path.join(rerun, "state.json"))):
        failures.append("rerun: a killed fresh run left the old run's summary or state")
    if os.path.exists(os.path.join(rerun, "checkpoint.json")):
        with open(os.path.join(rerun, "checkpoint.json.tmp.1"), "w") as f:
            f.write("{half")
        r = subprocess.run([a.binary, "--resume", rerun], capture_output=True)
    else:
        r = subprocess.run([a.binary, protocol2, "--out", rerun], capture_output=True)
    left = sorted(set(os.listdir(rerun)) - set(os.listdir(fresh)))
    print(f"a fresh run over a finished one, killed and resumed: exit {r.returncode}, "
          f"files beside the new run's: {left}")
    if r.returncode != 0 or left != ["notes.txt"] or same_results(fresh, rerun):
        failures.append(f"rerun: exit {r.returncode}, files beside the new run's {left}")

    print(f"{kill_points} kill points in {a.kills} runs")
    if kill_points < a.kills // 2:
        failures.append(f"only {kill_points} kills landed in {a.kills} runs")
    if failures:
        sys.exit("FAILED:\n" + "\n".join(failures))


if __name__ == "__main__":
    main()
