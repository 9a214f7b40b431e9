#!/usr/bin/env python3
"""Cost per particle-step against N: the same dense packing tiled K x K (N = N0 K^2, from
about 10^3 to 10^6 discs with a 1024-disc state), with the discs in three orders: as tiled
(each tile's discs contiguous), shuffled (a long-mixed sample: neighbours anywhere in
memory) and sorted along rows of cells (what spatial sorting gives). Medians of R runs per
point: R rounds, each running every point in turn (so that a slow phase of the machine falls
on every N alike); with --wavefront, a step-by-step run before each variant's, so that
column is a median of R times the variants' runs. Prints a Markdown table and writes --csv
FILE.

--team T (an OpenMP build): also a team of T threads at every point, on every CPU this
process may use, and its speed-up over one thread: in each round one thread runs pinned to
each of those CPUs in turn, and the team is compared with the faster of them (a virtual
machine's CPUs differ in speed from minute to minute); the median over the rounds. The
one-thread columns are then the medians over all the pinned runs. Both step one at a time
unless --team-steps auto (each with the library's automatic steps in flight, its default).

--wavefront L[,L2...]: also one thread with L steps in flight (gdem-bench --wavefront L, the
same trajectory) at every point, each run right after the step-by-step one in each round: its
ns per particle-step (median) and its speed-up (the median of the rounds' ratios). L = auto:
the library's own choice at each N (Simulation::set_wavefront; 1, one at a time, at small N),
with the steps in flight it chose and the share of its rounds that ran as waves (from 16384
to 65536 discs a trial times both ways and may step rounds one at a time). Several: one set
of columns each, in the same rounds.

--tiles takes K (K x K copies) or KxM (gdem-bench --tile KxM: K copies along the cell's first
side, M along its second). A strip one copy wide (1xM) has rows that do not repeat, as a
sample prepared at its size; a tiled square repeats each row K times (docs/performance.md,
"Samples whose rows do not repeat").
Usage: scaling.py --state FILE [--bench build/bench/gdem-bench] [--tiles 1,2,4,8,16,32]
                  [--runs 3] [--particle-steps 3e7] [--csv FILE] [--law frictional]
                  [--integrator velocity_verlet]
                  [--team 2 [--team-steps plain|auto] | --wavefront 4,auto]
(--law and --integrator as gdem-bench's: the study's own integrator is gear3.)"""
import argparse
import csv
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def as_waves(run):
    """The share of a gdem-bench run's rounds that ran as waves (the automatic choice's trial,
    16384 to 65536 discs, steps some or all of them one at a time)."""
    rounds = run["wave_rounds"] + run["wave_rounds_stepped"]
    return run["wave_rounds"] / rounds if rounds else 0.0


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
    ap.add_argument("--integrator", default="velocity_verlet")
    ap.add_argument("--csv")
    ap.add_argument("--team", type=int, default=0, help="threads of a team to compare (0: none)")
    ap.add_argument("--team-steps", choices=["plain", "auto"], default="plain",
                    help="with --team: both one step at a time (plain), or both with the "
                         "library's automatic steps in flight (auto: its default)")
    ap.add_argument("--wavefront", default="",
                    help="steps in flight of one-thread variants to compare, comma-separated"
                         " (2 or more, or auto: the library's choice)")
    a = ap.parse_args()
    if a.team == 1 or a.team < 0:
        ap.error("--team: the threads of a team, 2 or more (0: no team)")
    variants = [v for v in a.wavefront.split(",") if v and v != "0"]
    for v in variants:
        if v != "auto" and (not v.isdigit() or int(v) < 2):
            ap.error(f"--wavefront {v}: steps in flight, 2 or more, or auto")
    if variants and a.team:
        ap.error("--wavefront and --team: one comparison at a time")
    with open(a.state) as f:
        n0 = len(json.load(f)["discs"]["radius"])
    cpus = sorted(os.sched_getaffinity(0))

    def copies(tile):  # (K or KxM: the number of copies)
        kx, _, ky = tile.partition("x")
        if not kx.isdigit() or not (ky or kx).isdigit() or int(kx) < 1 or int(ky or kx) < 1:
            ap.error(f"--tiles {tile}: K or KxM, positive")
        return int(kx) * int(ky or kx)

    def bench(k, order, steps, cpu=None, threads=1, wavefront=0):
        r = subprocess.run([a.bench, "--state", a.state, "--tile", k, "--order", order,
                            "--steps", str(steps), "--law", a.law, "--integrator", a.integrator,
                            "--threads", str(threads),
                            "--wavefront", str(wavefront)],
                           capture_output=True, text=True,
                           preexec_fn=None if cpu is None else
                           (lambda: os.sched_setaffinity(0, {cpu})))
        if r.returncode != 0:
            sys.exit(f"scaling: {a.bench} failed (tile {k}, {threads} threads): {r.stderr}")
        return json.loads(r.stdout.strip().splitlines()[-1])

    rows = []
    tiles = a.tiles.split(",")
    if 1 not in [copies(t) for t in tiles]:  # (every spec checked before the first run)
        ap.error(f"--tiles {a.tiles}: no tile 1, the N = {n0} point the others are relative to")
    orders = a.orders.split(",")
    steps = {k: max(20, int(a.particle_steps / (n0 * copies(k)))) for k in tiles}
    runs = {(k, o): [] for k in tiles for o in orders}
    team = {(k, o): [] for k in tiles for o in orders}  # (the team over the faster thread)
    # (per variant, the waved runs, and their speed over the plain run before them)
    waves = {(k, o, v): [] for k in tiles for o in orders for v in variants}
    gain = {(k, o, v): [] for k in tiles for o in orders for v in variants}
    # (every point once per round, the rounds one after another: a phase of the machine
    # slows every N alike rather than the points it happens to fall on)
    for _ in range(a.runs):
        for k in tiles:
            for order in orders:
                if a.team > 1:
                    w = "auto" if a.team_steps == "auto" else 0
                    single = [bench(k, order, steps[k], cpu, wavefront=w) for cpu in cpus]
                    runs[k, order] += single
                    best = max(r["particle_steps_per_second"] for r in single)
                    team[k, order].append(bench(k, order, steps[k], threads=a.team, wavefront=w)[
                        "particle_steps_per_second"] / best)
                else:
                    for v in variants or [None]:  # (a plain run before each variant's)
                        runs[k, order].append(bench(k, order, steps[k]))
                        if v is None:
                            continue
                        ws = waves[k, order, v]
                        ws.append(bench(k, order, steps[k], wavefront=v))
                        gain[k, order, v].append(ws[-1]["particle_steps_per_second"] /
                                                 runs[k, order][-1]["particle_steps_per_second"])
    for k in tiles:
        n = n0 * copies(k)
        for order in orders:
            rs = runs[k, order]
            rate = statistics.median(r["particle_steps_per_second"] for r in rs)
            rows.append(dict(n=n, tile=k, order=order, steps=steps[k],
                             particle_steps_per_second=rate, ns_per_particle_step=1e9 / rate,
                             contacts_per_disc=rs[0]["contacts"] / n,
                             peak_rss_mb=max(r["peak_rss_mb"] for r in rs)))
            if team[k, order]:
                ts = team[k, order]
                rows[-1].update(team_threads=a.team, team_speedup=statistics.median(ts),
                                team_speedup_min=min(ts), team_speedup_max=max(ts))
            for v in variants:
                ws, g = waves[k, order, v], gain[k, order, v]
                w = statistics.median(r["particle_steps_per_second"] for r in ws)
                rows[-1].update({f"waves_{v}_levels": ws[0]["wavefront"],
                                 f"waves_{v}_as_waves": statistics.median(map(as_waves, ws)),
                                 f"waves_{v}_ns_per_particle_step": 1e9 / w,
                                 f"waves_{v}_speedup": statistics.median(g),
                                 f"waves_{v}_speedup_min": min(g),
                                 f"waves_{v}_speedup_max": max(g),
                                 f"waves_{v}_peak_rss_mb": max(r["peak_rss_mb"] for r in ws)})
    base = {r["order"]: r["ns_per_particle_step"] for r in rows if r["n"] == n0}
    extra = f" {a.team} threads / 1 (range) |" if a.team > 1 else ""
    for v in variants:
        extra += (f" {v} in flight: steps (share of rounds as waves) | ns per particle-step |"
                  f" relative to N = {n0} |"
                  " speed-up (range) |")
    print("| N | tile | order | ns per particle-step | relative to N = %d | peak RSS (MB) |" % n0 +
          extra)
    print("| --- | --- | --- | --- | --- | --- |" + " --- |" * extra.count("|"))
    for r in rows:
        r["relative"] = r["ns_per_particle_step"] / base[r["order"]]
        t = (f" {r['team_speedup']:.2f} ({r['team_speedup_min']:.2f}-{r['team_speedup_max']:.2f}) |"
             if a.team > 1 else "")
        for v in variants:
            w = f"waves_{v}_"
            t += (f" {r[w + 'levels']} ({r[w + 'as_waves']:.2f}) |"
                  f" {r[w + 'ns_per_particle_step']:.1f} |"
                  f" {r[w + 'ns_per_particle_step'] / base[r['order']]:.2f} |"
                  f" {r[w + 'speedup']:.2f} ({r[w + 'speedup_min']:.2f}-"
                  f"{r[w + 'speedup_max']:.2f}) |")
        print(f"| {r['n']} | {r['tile']} | {r['order']} | {r['ns_per_particle_step']:.1f} | "
              f"{r['relative']:.2f} | {r['peak_rss_mb']:.0f} |" + t)
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
