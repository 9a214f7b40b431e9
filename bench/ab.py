#!/usr/bin/env python3
"""Same-run A/B of two gdem-bench commands: the speed ratio B/A with its spread.

    bench/ab.py --a "OLD/gdem-bench" --b "NEW/gdem-bench --integrator gear3" --state FILE
                [--steps S] [--reps R] [--mode paired|alternate] [--segments K]

Each command is a gdem-bench binary with options (quoted); --state and --steps are added.
Two modes, for the small, noisy VMs this project runs on:
- paired (the default, needs 2 CPUs): A and B run at the same time, one per CPU, and swap
  CPUs every rep. Each rep's B/A is taken from simultaneous runs (the machine's state is the
  same for both), and the two reps of a swap are combined as sqrt(r1 r2), which cancels a
  speed difference between the CPUs (measured on this VM: 5.4e7 against 4.1e7
  particle-steps/s for one binary at the same time). The result: the median over swaps.
- alternate: A, B, A, B, ... one at a time on one CPU; the median of B/A over the reps.
--segments K times each run in K segments and takes its median segment's speed (a run with
--segments in its own command is taken so too), which the VM's stalls move less than a whole
run's. Prints both medians, the ratio, and every per-pair ratio (the spread to judge it by).
"""
import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys


def launch(cmd, state, steps, cpu, segments=0):
    extra = ["--segments", str(segments)] if segments else []
    return subprocess.Popen(shlex.split(cmd) + ["--state", state, "--steps", str(steps)] + extra,
                            stdout=subprocess.PIPE, text=True,
                            preexec_fn=lambda: os.sched_setaffinity(0, {cpu}))


def speed(proc):
    out, _ = proc.communicate()
    if proc.returncode != 0:
        sys.exit(f"ab: gdem-bench failed (exit {proc.returncode})")
    r = json.loads(out)
    if "segment_particle_steps_per_second" in r:  # (--segments: the median segment)
        return r["segment_particle_steps_per_second"]["median"]
    return r["particle_steps_per_second"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--a", required=True, help="baseline: gdem-bench and its options")
    ap.add_argument("--b", required=True, help="candidate: gdem-bench and its options")
    ap.add_argument("--state", required=True)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--reps", type=int, default=16)
    ap.add_argument("--mode", choices=["paired", "alternate"], default="paired")
    ap.add_argument("--segments", type=int, default=0,
                    help="time each run in K segments and compare their medians, which "
                         "stalls of the VM move less than whole runs")
    a = ap.parse_args()
    cpus = sorted(os.sched_getaffinity(0))
    if a.mode == "paired" and len(cpus) < 2:
        sys.exit("ab: paired mode needs two CPUs; use --mode alternate")
    if a.reps < 2:
        sys.exit("ab: --reps must be at least 2")
    sa, sb, ratios = [], [], []
    for r in range(a.reps):
        if a.mode == "paired":
            ca, cb = (cpus[0], cpus[1]) if r % 2 == 0 else (cpus[1], cpus[0])
            pa, pb = launch(a.a, a.state, a.steps, ca, a.segments), launch(a.b, a.state, a.steps, cb, a.segments)
            x, y = speed(pa), speed(pb)
        else:
            x = speed(launch(a.a, a.state, a.steps, cpus[0], a.segments))
            y = speed(launch(a.b, a.state, a.steps, cpus[0], a.segments))
        sa.append(x)
        sb.append(y)
        ratios.append(y / x)
    if a.mode == "paired":  # (a trailing unswapped rep is left out)
        ratios = [(ratios[2 * k] * ratios[2 * k + 1]) ** 0.5 for k in range(len(ratios) // 2)]
    print(f"A median {statistics.median(sa):.4g}, B median {statistics.median(sb):.4g}"
          f" particle-steps/s; B/A {statistics.median(ratios):.3f} (median of {len(ratios)}"
          f" {'swapped pairs' if a.mode == 'paired' else 'alternations'}: "
          + " ".join(f"{x:.3f}" for x in sorted(ratios)) + ")")


if __name__ == "__main__":
    main()
