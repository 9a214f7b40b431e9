#!/usr/bin/env python3
"""Cost per particle-step against N: the same dense packing tiled K x K (N = N0 K^2, from
about 10^3 to 10^6 discs with a 1024-disc state), with the discs in three orders: as tiled
(each tile's discs contiguous), shuffled (a long-mixed sample: neighbours anywhere in
memory) and sorted along rows of cells (what spatial sorting gives). Medians of R runs per
point, run alternately; prints a Markdown table and writes --csv FILE.

--team T (an OpenMP build): also a team of T threads at every point, on every CPU this
process may use, and its speed-up over one thread: in each round one thread runs pinned to
each of those CPUs in turn, and the team is compared with the faster of them (a virtual
machine's CPUs differ in speed from minute to minute); the median over the rounds. The
one-thread columns are then the medians over all the pinned runs.

--wavefront L: also one thread with L steps in flight (gdem-bench --wavefront L, the same
trajectory) at every point, run right after the step-by-step one in each round: its ns per
particle-step (median) and its speed-up (the median of the rounds' ratios).
Usage: scaling.py --state FILE [--bench build/bench/gdem-bench] [--tiles 1,2,4,8,16,32]
                  [--runs 3] [--particle-steps 3e7] [--csv FILE] [--law frictional]
                  [--team 2 | --wavefront 4]"""
import argparse
import csv
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--state", required=True)
    ap.add_argument("--bench", default=os.path.join(ROOT, "build", "bench", "gdem-bench"))
    ap.add_argument("--tiles", default="1,2,4,8,16,32")
    ap.add_argument("--orders", default="file,shuffled,sorted")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--particle-steps", type=float, default=3e7)
    ap.add_argument("--law", default="frictional")
    ap.add_argument("--csv")
    ap.add_argument("--team", type=int, default=0, help="threads of a team to compare (0: none)")
    ap.add_argument("--wavefront", type=int, default=0,
                    help="steps in flight of a one-thread variant to compare (0: none)")
    a = ap.parse_args()
    if a.team == 1 or a.team < 0:
        ap.error("--team: the threads of a team, 2 or more (0: no team)")
    if a.wavefront == 1 or a.wavefront < 0:
        ap.error("--wavefront: steps in flight, 2 or more (0: no such variant)")
    if a.wavefront and a.team:
        ap.error("--wavefront and --team: one comparison at a time")
    with open(a.state) as f:
        n0 = len(json.load(f)["discs"]["radius"])
    cpus = sorted(os.sched_getaffinity(0))

    def bench(k, order, steps, cpu=None, threads=1, wavefront=0):
        r = subprocess.run([a.bench, "--state", a.state, "--tile", str(k), "--order", order,
                            "--steps", str(steps), "--law", a.law, "--threads", str(threads),
                            "--wavefront", str(wavefront)],
                           capture_output=True, text=True,
                           preexec_fn=None if cpu is None else
                           (lambda: os.sched_setaffinity(0, {cpu})))
        if r.returncode != 0:
            sys.exit(f"scaling: {a.bench} failed (tile {k}, {threads} threads): {r.stderr}")
        return json.loads(r.stdout.strip().splitlines()[-1])

    rows = []
    for k in [int(t) for t in a.tiles.split(",")]:
        n = n0 * k * k
        steps = max(20, int(a.particle_steps / n))
        runs = {o: [] for o in a.orders.split(",")}
        team = {o: [] for o in runs}  # (the team's speed over the faster pinned thread)
        waves = {o: [] for o in runs}  # (the waved runs, and their speed over the plain one)
        gain = {o: [] for o in runs}
        for _ in range(a.runs):
            for order in runs:
                if a.team > 1:
                    single = [bench(k, order, steps, cpu) for cpu in cpus]
                    runs[order] += single
                    best = max(r["particle_steps_per_second"] for r in single)
                    team[order].append(bench(k, order, steps, threads=a.team)[
                        "particle_steps_per_second"] / best)
                else:
                    runs[order].append(bench(k, order, steps))
                    if a.wavefront:
                        waves[order].append(bench(k, order, steps, wavefront=a.wavefront))
                        gain[order].append(waves[order][-1]["particle_steps_per_second"] /
                                           runs[order][-1]["particle_steps_per_second"])
        for order, rs in runs.items():
            rate = statistics.median(r["particle_steps_per_second"] for r in rs)
            rows.append(dict(n=n, order=order, steps=steps, particle_steps_per_second=rate,
                             ns_per_particle_step=1e9 / rate,
                             contacts_per_disc=rs[0]["contacts"] / n,
                             peak_rss_mb=max(r["peak_rss_mb"] for r in rs)))
            if team[order]:
                rows[-1].update(team_threads=a.team,
                                team_speedup=statistics.median(team[order]),
                                team_speedup_min=min(team[order]),
                                team_speedup_max=max(team[order]))
            if waves[order]:
                w = statistics.median(r["particle_steps_per_second"] for r in waves[order])
                rows[-1].update(wavefront=a.wavefront, wavefront_ns_per_particle_step=1e9 / w,
                                wavefront_speedup=statistics.median(gain[order]),
                                wavefront_speedup_min=min(gain[order]),
                                wavefront_speedup_max=max(gain[order]),
                                wavefront_peak_rss_mb=max(r["peak_rss_mb"] for r in waves[order]))
    base = {r["order"]: r["ns_per_particle_step"] for r in rows if r["n"] == n0}
    extra = f" {a.team} threads / 1 (range) |" if a.team > 1 else ""
    if a.wavefront:
        extra = (f" {a.wavefront} in flight: ns per particle-step | relative to N = {n0} |"
                 " speed-up (range) |")
    print("| N | order | ns per particle-step | relative to N = %d | peak RSS (MB) |" % n0 + extra)
    print("| --- | --- | --- | --- | --- |" + " --- |" * extra.count("|"))
    for r in rows:
        r["relative"] = r["ns_per_particle_step"] / base[r["order"]]
        t = (f" {r['team_speedup']:.2f} ({r['team_speedup_min']:.2f}-{r['team_speedup_max']:.2f}) |"
             if a.team > 1 else "")
        if a.wavefront:
            wb = [x for x in rows if x["n"] == n0 and x["order"] == r["order"]][0]
            t = (f" {r['wavefront_ns_per_particle_step']:.1f} |"
                 f" {r['wavefront_ns_per_particle_step'] / wb['ns_per_particle_step']:.2f} |"
                 f" {r['wavefront_speedup']:.2f} ({r['wavefront_speedup_min']:.2f}-"
                 f"{r['wavefront_speedup_max']:.2f}) |")
        print(f"| {r['n']} | {r['order']} | {r['ns_per_particle_step']:.1f} | "
              f"{r['relative']:.2f} | {r['peak_rss_mb']:.0f} |" + t)
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
