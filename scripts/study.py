#!/usr/bin/env python3
"""Runs the study's protocols (examples/paper/<size>/) with several processes, in the order
their "particles.after" dependencies require, skipping runs already complete (resume),
continuing interrupted ones from their checkpoints (gdem-run --resume), then prints a table
of the results. Called by scripts/study."""
import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait


def load(folder):
    runs = {}
    for f in sorted(os.listdir(folder)):
        if f.endswith(".json"):
            with open(os.path.join(folder, f)) as h:
                runs[f[:-5]] = json.load(h)
    return runs


def after(doc):
    return doc.get("particles", {}).get("after")


def complete(out, name):
    try:
        with open(os.path.join(out, name, "summary.json")) as h:
            return "final_state" in json.load(h)
    except (OSError, ValueError):
        return False


def command(binary, protocol, run_dir):
    """gdem-run's command line: --resume where an interrupted run left a checkpoint."""
    if os.path.exists(os.path.join(run_dir, "checkpoint.json")):
        return [binary, "--resume", run_dir]
    return [binary, protocol, "--out", run_dir]


def run_one(binary, protocol, out, name):
    run_dir = os.path.join(out, name)
    os.makedirs(run_dir, exist_ok=True)
    t0 = time.time()
    with open(os.path.join(run_dir, "log.txt"), "a") as log:
        rc = subprocess.call(command(binary, protocol, run_dir), stderr=log, stdout=log)
    return name, rc, time.time() - t0


def table(out, names):
    rows = []
    for name in names:
        try:
            with open(os.path.join(out, name, "summary.json")) as h:
                s = json.load(h)
        except (OSError, ValueError):
            rows.append(f"{name:28s} (no result)")
            continue
        if "final_state" not in s:
            rows.append(f"{name:28s} (incomplete: see {os.path.join(out, name, 'log.txt')})")
            continue
        last = [st for st in s["stages"] if "void_ratio" in st][-1]
        line = (f"{name:28s} e {last['void_ratio']:.4f}  contacts {last['contacts']:6d}  "
                f"x0 {last['rattler_fraction']:.3f}  Z* {last['coordination']:.3f}")
        if last["type"] == "shear":
            line += (f"  tau/sn max {last['tau_over_sigma_n_max']:.3f} at gamma "
                     f"{last['gamma_at_peak']:.3f}  phi {last['friction_angle_deg']:.1f}  "
                     f"eps_v {last['eps_v_final']:+.4f}")
        if not s.get("converged", True):
            line += "  (equilibrium NOT reached)"
        rows.append(line)
    return "\n".join(rows)


def levels(runs, names):
    """The runs grouped by dependency depth: level 0 needs nothing, level k the level k-1."""
    def depth(n):
        return 0 if not after(runs[n]) else 1 + depth(after(runs[n]))
    out = {}
    for n in names:
        out.setdefault(depth(n), []).append(n)
    return [sorted(out[k]) for k in sorted(out)]


def write_slurm(folder, runs, names, size, out, binary, a):
    """A Slurm campaign: one job array per dependency level (one task per protocol, each
    running gdem-run in its own directory OUT/NAME and resuming it if it was interrupted),
    chained with afterany dependencies, and submit.sh to submit them in order."""
    os.makedirs(folder, exist_ok=True)
    study = os.path.abspath(__file__)
    submit = ["#!/usr/bin/env bash",
              f"# Submits the {size} study ({len(names)} runs) to Slurm; outputs in {out}.",
              "# Resumable: submit again after a failure or a time-out, finished runs are skipped",
              "# and interrupted ones continue from their checkpoints.",
              "set -euo pipefail", 'cd "$(dirname "$0")"', f"mkdir -p {out}", "dep="]
    for k, group in enumerate(levels(runs, names)):
        script = f"level-{k}.sbatch"
        lines = ["#!/usr/bin/env bash",
                 f"#SBATCH --job-name=gdem-{size}-{k}",
                 f"#SBATCH --array=0-{len(group) - 1}",
                 "#SBATCH --ntasks=1",
                 "#SBATCH --cpus-per-task=1",
                 f"#SBATCH --time={a.slurm_time}",
                 # SIGTERM two minutes before the limit: gdem-run writes its checkpoint.
                 "#SBATCH --signal=B:TERM@120",
                 f"#SBATCH --output={out}/slurm-%x-%a.log"]
        if a.slurm_partition:
            lines.append(f"#SBATCH --partition={a.slurm_partition}")
        lines += ["set -euo pipefail",
                  "names=(" + " ".join(group) + ")",
                  'name="${names[$SLURM_ARRAY_TASK_ID]}"',
                  f'exec python3 {study} {size} --bin {binary} --out {out} --task "$name"']
        with open(os.path.join(folder, script), "w") as f:
            f.write("\n".join(lines) + "\n")
        flag = '${dep:+--dependency=afterany:$dep}'
        submit.append(f"dep=$(sbatch --parsable {flag} {script})")
        submit.append(f'echo "level {k}: {len(group)} runs, job $dep"')
    path = os.path.join(folder, "submit.sh")
    with open(path, "w") as f:
        f.write("\n".join(submit) + "\n")
    os.chmod(path, 0o755)
    print(f"study: Slurm campaign in {folder}: {len(names)} runs; submit with {path}",
          file=sys.stderr)


def run_task(binary, root, out, runs, name):
    """One run, in place of this process (Slurm's signals reach gdem-run): skipped if
    complete, refused if the run it starts after is not, resumed if interrupted."""
    if complete(out, name):
        print(f"study: {name} is complete in {out}", file=sys.stderr)
        sys.exit(0)
    dep = after(runs[name])
    if dep and not complete(out, dep):
        sys.exit(f"study: {name} starts after {dep}, which is not complete in {out}")
    run_dir = os.path.join(out, name)
    os.makedirs(run_dir, exist_ok=True)
    cmd = command(binary, os.path.join(root, name + ".json"), run_dir)
    os.execv(cmd[0], cmd)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("size", choices=["quick", "full"])
    ap.add_argument("names", nargs="*", help="protocols to run (default: all); dependencies are added")
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", default=None)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--slurm", metavar="DIR", help="write a Slurm campaign into DIR instead of running")
    ap.add_argument("--slurm-time", default="24:00:00", help="time limit per run (Slurm format)")
    ap.add_argument("--slurm-partition", default="")
    ap.add_argument("--task", metavar="NAME", help=argparse.SUPPRESS)  # one run (Slurm task)
    a = ap.parse_args()
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples", "paper", a.size)
    root = os.path.abspath(root)
    out = os.path.abspath(a.out or os.path.join("out", "paper-" + a.size))
    runs = load(root)
    if a.task:
        if a.task not in runs:
            sys.exit(f"study: no protocol {a.task} in {root}")
        run_task(os.path.abspath(a.bin), root, out, runs, a.task)
    wanted = a.names or list(runs)
    for n in wanted:
        if n not in runs:
            sys.exit(f"study: no protocol {n} in {root}")
    for n, doc in runs.items():
        dep, seen = after(doc), {n}
        while dep:
            if dep not in runs:
                sys.exit(f"study: {n} starts after {dep}, which is not a protocol in {root}")
            if dep in seen:
                sys.exit(f"study: {n} depends on itself through {dep}")
            seen.add(dep)
            dep = after(runs[dep])
    todo, stack = set(), list(wanted)
    while stack:
        n = stack.pop()
        if n not in todo:
            todo.add(n)
            if after(runs[n]):
                stack.append(after(runs[n]))
    if a.slurm:
        write_slurm(os.path.abspath(a.slurm), runs, sorted(todo), a.size, out,
                    os.path.abspath(a.bin), a)
        return
    done = {n for n in todo if complete(out, n)}
    failed = set()
    if done:
        print(f"study: {len(done)} runs already complete in {out}, resuming", file=sys.stderr)
    pending = sorted(todo - done, key=lambda n: (not n.startswith("prep-A"), n))
    running = {}
    with ProcessPoolExecutor(max_workers=a.jobs) as pool:
        while pending or running:
            for n in list(pending):
                dep = after(runs[n])
                if dep in failed:
                    pending.remove(n)
                    failed.add(n)
                    print(f"study: {n} skipped ({dep} failed)", file=sys.stderr)
                elif (dep is None or dep in done) and len(running) < a.jobs:
                    pending.remove(n)
                    running[pool.submit(run_one, a.bin, os.path.join(root, n + ".json"), out, n)] = n
            if not running:
                break
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for f in finished:
                name = running.pop(f)
                try:
                    _, rc, wall = f.result()
                except OSError as e:  # the binary could not be started
                    print(f"study: {name}: {e}", file=sys.stderr)
                    rc, wall = -1, 0.0
                ok = rc in (0, 3)
                (done if ok else failed).add(name)
                print(f"study: {name} {'done' if ok else 'FAILED (rc %d)' % rc} in {wall:.0f} s"
                      + ("" if ok else f", see {os.path.join(out, name, 'log.txt')}"), file=sys.stderr)
    print(table(out, sorted(todo)))
    sys.exit(1 if failed or pending else 0)


if __name__ == "__main__":
    main()
