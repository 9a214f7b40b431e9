#!/usr/bin/env python3
"""gdem and LAMMPS side by side on the same dense packing (velocity Verlet, one core).

    bench/lammps_compare.py [--state FILE] [--steps S] [--runs R] [--mu MU] [--skin D]
                             [--portable-only] [--json FILE]

1. Installs LAMMPS (Debian package `lammps`) if `lmp` is missing (as root; otherwise prints
   the apt-get line).
2. The state: FILE (a gdem state or a LAMMPS data file), by default the study's full A-0
   sample (5041 discs, packing fraction 0.84), prepared with gdem-run if out/paper-full has
   none yet (about 15 minutes, once).
3. Writes it as a LAMMPS data file plus a matching input: gran/hooke/history with
   kn = kappa sigma0, kt = kn, xmu = mu, dampflag 0, fix nve/sphere disc, enforce2d, the same
   dt = 0.02 sqrt(m_min / kn) and skin. Mapping (see bench/README.md): LAMMPS's data-file
   density is mass / (4/3 pi r^3) even in 2D, so gdem writes density_i = 3 rho / (4 r_i);
   "disc" gives I = m r^2 / 2 as gdem; LAMMPS's gamma_n (1/time) multiplies m_eff, so gdem's
   damping ratio zeta (gamma_N = 2 zeta sqrt(kn m_ij)) is gamma_n = 2 zeta sqrt(kn / m_ij) per
   pair: one value cannot match every pair of a polydisperse sample, so the agreement check
   runs undamped (gamma_n = gamma_t = 0, where the two force laws are identical) and the
   timed runs use gamma_n for the mean pair (the cost does not depend on the value).
4. Checks agreement: forces and torques on every disc after the first step within 1e-9 of
   the forces that disc carries (the sum of its |contact forces|, at least the mean contact
   force: at rest the net force is a near-cancelling sum, and rounding acts on its terms),
   the same number of contacts, and
   reports how far positions differ after 100 steps.
5. Times them, alternating, R times each, frictional and frictionless: LAMMPS, gdem's
   portable build (build/) and gdem built for this CPU (build-native/, -march=native; not
   with --portable-only), and prints medians and the speed ratios (gdem / LAMMPS, each run
   against the LAMMPS run just before it); --json FILE keeps every number. gdem's discs are
   in spatial order, as its protocol runner puts them at every stage (LAMMPS sorts its atoms
   spatially every 1000 steps by default); the agreement check keeps the file's order.
6. Within gdem (the native build), against frictional velocity Verlet in a fixed cell, in the
   same alternating way: Gear 3, simple shear at constant sigma_n and I = 5e-4,
   frictionless, two threads, and gdem's Verlet list in one level (its inner skin equal to
   the skin, as LAMMPS's list; gdem's default evaluates a list filtered from the candidates
   with a thinner skin, search::VerletList). Each ratio is given twice: of the whole runs,
   and of their median segments of 20 steps (gdem-bench --segments), which stalls of the
   machine lasting milliseconds do not move. One thread also runs pinned to each other CPU,
   and two threads are given against the faster CPU's one thread of the same round too.
"""
import argparse
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


def need_lammps():
    if shutil.which("lmp"):
        return
    if os.geteuid() != 0:
        sys.exit("lammps_compare: LAMMPS is missing; as root: apt-get update && "
                 "apt-get install -y lammps")
    print("lammps_compare: installing lammps (apt-get)", file=sys.stderr)
    subprocess.run(["apt-get", "update", "-qq"], check=True)
    subprocess.run(["apt-get", "install", "-y", "-qq", "lammps"], check=True,
                   env=dict(os.environ, DEBIAN_FRONTEND="noninteractive"))


def build(native):
    """gdem-run and gdem-bench of the portable build (build/) and, with native, of a build
    for this CPU (build-native/, -march=native: the AVX-512 kernel where the CPU has it)."""
    out = {}
    for name, flags in [("portable", []), ("native", ["-DGDEM_NATIVE=ON"])][:2 if native else 1]:
        d = os.path.join(ROOT, "build" if name == "portable" else "build-native")
        subprocess.run(["cmake", "-S", ROOT, "-B", d, "-DCMAKE_BUILD_TYPE=Release",
                        "-DGDEM_BUILD_BENCH=ON"] + flags, check=True, stdout=subprocess.DEVNULL)
        subprocess.run(["cmake", "--build", d, "-j", str(os.cpu_count()), "--target", "gdem-run",
                        "gdem-bench"], check=True, stdout=subprocess.DEVNULL)
        out[name] = (os.path.join(d, "examples", "gdem-run"), os.path.join(d, "bench", "gdem-bench"))
    return out


def default_state(gdem_run):
    out = os.path.join(ROOT, "out", "paper-full", "prep-A-0")
    state = os.path.join(out, "state.json")
    if not os.path.exists(state):
        print("lammps_compare: preparing the full A-0 sample (once, ~15 min)", file=sys.stderr)
        os.makedirs(out, exist_ok=True)
        ck = os.path.join(out, "checkpoint.json")
        cmd = [gdem_run, "--resume", out] if os.path.exists(ck) else [
            gdem_run, os.path.join(ROOT, "examples", "paper", "full", "prep-A-0.json"), "--out", out]
        subprocess.run(cmd, check=True)
    return state


def to_lammps_data(gdem_run, state, work):
    """The state as a LAMMPS data file, written by gdem-run's save stage."""
    proto = os.path.join(work, "export.json")
    with open(proto, "w") as f:
        json.dump({"particles": {"from": os.path.abspath(state)},
                   "stages": [{"type": "save", "format": "lammps", "file": "state.data"}]}, f)
    subprocess.run([gdem_run, proto, "--out", os.path.join(work, "export")], check=True,
                   stderr=subprocess.DEVNULL)
    return os.path.join(work, "export", "state.data")


def read_data(path):
    """Radii and masses (LAMMPS convention) from a data file we wrote."""
    radius, mass = {}, {}
    with open(path) as f:
        lines = f.read().splitlines()
    k = lines.index("Atoms # sphere") + 2
    while k < len(lines) and lines[k].strip():
        c = lines[k].split()
        i, d, rho = int(c[0]), float(c[2]), float(c[3])
        radius[i] = d / 2
        mass[i] = rho * 4.0 / 3.0 * math.pi * (d / 2) ** 3
        k += 1
    return radius, mass


def lammps_input(data, kn, mu, gamma_n, dt, skin, steps, frictional, dump=None):
    style = "gran/hooke/history" if frictional else "gran/hooke"
    kt = kn if frictional else 0.0
    lines = ["units lj", "atom_style sphere", "dimension 2", "boundary p p p", "newton off",
             "comm_modify vel yes", "atom_modify map array", f"read_data {data}",
             # gran/hooke[/history] Kn Kt gamma_n gamma_t xmu dampflag (0: no tangential damping)
             f"pair_style {style} {kn!r} {kt!r} {gamma_n!r} 0.0 {mu if frictional else 0.0!r} 0",
             "pair_coeff * *", f"neighbor {skin!r} bin", "neigh_modify delay 0 every 1 check yes",
             f"timestep {dt!r}", "fix 1 all nve/sphere disc", "fix 2 all enforce2d",
             "compute c all contact/atom", "compute n all reduce sum c_c",
             "thermo_style custom step c_n press", "thermo_modify norm no", "thermo 1000000"]
    if dump:
        lines += [f"dump f all custom 1 {dump}-forces id fx fy tqz",
                  "dump_modify f format float %.17g sort id", "run 1", "undump f",
                  "run 98", f"dump x all custom 1 {dump}-positions id x y",
                  "dump_modify x format float %.17g sort id", "run 1"]
    else:
        lines += [f"run {steps}"]
    return "\n".join(lines) + "\n"


def run_lammps(work, text, name):
    path = os.path.join(work, name + ".in")
    with open(path, "w") as f:
        f.write(text)
    r = subprocess.run(["lmp", "-in", path, "-log", os.path.join(work, name + ".log"),
                        "-screen", "none"], cwd=work, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"lammps_compare: LAMMPS failed:\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    return open(os.path.join(work, name + ".log")).read()


def lammps_speed(log):
    m = re.search(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms",
                  log)
    t, steps, n = float(m.group(1)), int(m.group(2)), int(m.group(3))
    return steps * n / t


def read_dump(path):
    with open(path) as f:
        lines = f.read().splitlines()
    # The last snapshot (a dump also writes the step it starts at).
    k = max(i for i, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[k].split()[2:]
    rows = [list(map(float, l.split())) for l in lines[k + 1:] if l.strip()]
    return {c: [r[j] for r in rows] for j, c in enumerate(cols)}


def pin(cpu):
    """Every later process on one CPU: on a small VM the virtual CPUs run at different speeds
    (measured here: 5.4e7 against 4.1e7 particle-steps/s for the same binary at the same time),
    so runs the scheduler moves between them would compare CPUs as well as codes."""
    if cpu == -1 or not hasattr(os, "sched_setaffinity"):
        return None
    every = os.sched_getaffinity(0)
    try:
        os.sched_setaffinity(0, {min(every) if cpu is None else cpu})
    except (OSError, ValueError) as e:
        sys.exit(f"lammps_compare: --cpu {cpu}: {e} (this process may use CPUs {sorted(every)})")
    return every


def gdem_bench(binary, state, args, cpus=None):
    """gdem-bench's JSON line; cpus: the CPUs it may use, if not the pinned one."""
    r = subprocess.run([binary, "--state", state] + args, capture_output=True, text=True,
                       preexec_fn=(lambda: os.sched_setaffinity(0, cpus)) if cpus else None)
    if r.returncode != 0:
        sys.exit(f"lammps_compare: gdem-bench failed: {r.stderr}")
    return json.loads(r.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--state")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--kappa", type=float, default=1e4)
    ap.add_argument("--zeta", type=float, default=0.7)
    ap.add_argument("--skin", type=float, default=0.05)
    ap.add_argument("--json", help="write every measured number here")
    ap.add_argument("--portable-only", action="store_true",
                    help="time only the portable build (no -march=native build)")
    ap.add_argument("--cpu", type=int,
                    help="run LAMMPS and gdem on this CPU (default: the lowest this process may"
                         " use; -1: wherever the scheduler puts them)")
    a = ap.parse_args()
    need_lammps()
    builds = build(not a.portable_only)
    every_cpu = pin(a.cpu)
    gdem_run = builds["portable"][0]
    state = a.state or default_state(gdem_run)
    work = tempfile.mkdtemp(prefix="gdem-lammps-")
    data = to_lammps_data(gdem_run, state, work)
    radius, mass = read_data(data)
    kn = a.kappa  # sigma0 = 1
    m_min = min(mass.values())
    dt = 0.02 * math.sqrt(m_min / kn)
    m_pair = statistics.mean(mass.values()) / 2.0
    gamma_n = 2.0 * a.zeta * math.sqrt(kn / m_pair)
    common = ["--integrator", "velocity_verlet", "--search", "verlet", "--skin", repr(a.skin),
              "--kappa", repr(kn), "--mu", repr(a.mu), "--dt-factor", "0.02"]
    report = {"state": os.path.abspath(state), "discs": len(radius), "dt": dt, "checks": {}}

    # Agreement, undamped (the two force laws are then the same).
    dump = os.path.join(work, "check")
    log = run_lammps(work, lammps_input(data, kn, a.mu, 0.0, dt, a.skin, 0, True, dump), "check")
    lf, lx = read_dump(dump + "-forces"), read_dump(dump + "-positions")
    lmp_contacts = int(round(float(re.findall(r"^\s*1\s+(\S+)\s+\S+\s*$", log, re.M)[0]) / 2))
    rmax = max(radius.values())
    d_mean = 2 * statistics.mean(radius.values())
    ok = True
    for name, (_, binary) in builds.items():  # each build's kernel against LAMMPS
        gdem_bench(binary, data, common + ["--zeta", "0", "--steps", "1", "--order", "file",
                                           "--dump", dump + ".gdem"])  # disc k is atom k+1
        mine = json.load(open(dump + ".gdem"))
        # A disc's net force nearly cancels in a packing at rest: its error is measured
        # against the forces it carries (sum of |contact force|, at least the mean contact
        # force), the scale that rounding acts on.
        mean_contact = sum(mine["step1"]["force_scale"]) / (2 * mine["step1"]["contacts"])
        scale = [max(s, mean_contact) for s in mine["step1"]["force_scale"]]
        df = dtq = 0.0
        for i, s in enumerate(scale):
            err = math.hypot(mine["step1"]["fx"][i] - lf["fx"][i],
                             mine["step1"]["fy"][i] - lf["fy"][i])
            terr = abs(mine["step1"]["torque"][i] - lf["tqz"][i])
            df = max(df, err / s if s > 0 else err)
            dtq = max(dtq, terr / (s * rmax) if s > 0 else terr)
        dx = 0.0
        for x0, y0, x1, y1 in zip(mine["step100"]["x"], mine["step100"]["y"], lx["x"], lx["y"]):
            dx = max(dx, math.hypot(x0 - x1, y0 - y1))
        checks = {"force_error_relative": df, "torque_error_relative": dtq,
                  "contacts_gdem": mine["step1"]["contacts"],
                  "contacts_lammps": lmp_contacts, "position_error_step100_over_d": dx / d_mean}
        report["checks"][name] = checks
        good = df < 1e-9 and dtq < 1e-9 and checks["contacts_gdem"] == lmp_contacts
        ok = ok and good
        print(f"agreement ({name}) after step 1: forces {df:.2e}, torques {dtq:.2e} (relative"
              f" to each disc's contact forces), contacts gdem {mine['step1']['contacts']}"
              f" LAMMPS {lmp_contacts}; positions after 100 steps differ by "
              f"{dx / d_mean:.2e} d  -> {'OK' if good else 'MISMATCH'}")

    # Speed, alternating the codes (LAMMPS, gdem portable, gdem native), frictional and
    # frictionless; each ratio is taken against the LAMMPS run just before it.
    report["speed"] = {}
    for frictional in (True, False):
        label = "frictional" if frictional else "frictionless"
        ls, gs = [], {name: [] for name in builds}
        for _ in range(a.runs):
            ls.append(lammps_speed(run_lammps(
                work, lammps_input(data, kn, a.mu, gamma_n, dt, a.skin, a.steps, frictional),
                "speed")))
            for name, (_, binary) in builds.items():
                gs[name].append(gdem_bench(binary, data, common + [
                    "--zeta", repr(a.zeta), "--steps", str(a.steps), "--law", label])[
                    "particle_steps_per_second"])
        report["speed"][label] = {"lammps": ls}
        for name in builds:
            ratios = [x / y for x, y in zip(gs[name], ls)]
            report["speed"][label][name] = {"gdem": gs[name], "ratio": ratios}
            print(f"{label:12s} {name:8s} gdem {statistics.median(gs[name]):.3g}  LAMMPS"
                  f" {statistics.median(ls):.3g} particle-steps/s  ratio"
                  f" {statistics.median(ratios):.2f} (median of {a.runs};"
                  f" range {min(ratios):.2f}-{max(ratios):.2f})")

    # Within gdem (the fastest build), against frictional velocity Verlet in a fixed cell,
    # alternating: Gear 3, simple shear at I = 5e-4, frictionless, two threads.
    fast = builds["native" if "native" in builds else "portable"][1]
    variants = {"base": [], "gear3": ["--integrator", "gear3"], "shear": ["--cell", "shear"],
                "frictionless": ["--law", "frictionless"], "threads2": ["--threads", "2"],
                "one_level_list": ["--inner-skin", repr(a.skin)]}
    # One thread on each other CPU too: two threads are taken against the faster one-thread
    # run of the same round, as the VM's virtual CPUs run at different speeds and which one is
    # faster changes within minutes (docs/performance.md, Two threads).
    pinned = os.sched_getaffinity(0) if every_cpu else set()
    others = sorted(every_cpu - pinned) if every_cpu else []
    for c in others:
        variants[f"one_thread_cpu{c}"] = []
    # Each run also timed in segments of 20 steps (gdem-bench --segments): the median
    # segment's speed is what a run gives where the machine does not stall it (on this VM a
    # virtual CPU is taken away for ~4 ms at times, which a team of two, waiting at every
    # barrier for the slower thread, pays in full: docs/performance.md, Two threads).
    segments = a.steps // 20 if a.steps % 20 == 0 else 1
    speeds = {v: [] for v in variants}
    segment_speeds = {v: [] for v in variants}
    for _ in range(a.runs):
        for v, extra in variants.items():
            args = common + ["--zeta", repr(a.zeta), "--steps", str(a.steps),
                             "--segments", str(segments)] + extra  # later wins
            cpus = every_cpu if v == "threads2" else None  # (two threads: every CPU)
            if v.startswith("one_thread_cpu"):
                cpus = {int(v[len("one_thread_cpu"):])}
            out = gdem_bench(fast, data, args, cpus)
            speeds[v].append(out["particle_steps_per_second"])
            segment_speeds[v].append(out["segment_particle_steps_per_second"]["median"])
    report["within_gdem"] = speeds
    report["within_gdem_median_segment"] = segment_speeds
    for v in variants:
        if v == "base":
            continue
        r = [x / y for x, y in zip(speeds[v], speeds["base"])]
        q = [x / y for x, y in zip(segment_speeds[v], segment_speeds["base"])]
        print(f"within gdem: {v:12s} / frictional Verlet fixed cell: speed ratio"
              f" {statistics.median(r):.3f} (median of {a.runs}; range {min(r):.3f}-{max(r):.3f});"
              f" of the median segments {statistics.median(q):.3f}"
              f" ({min(q):.3f}-{max(q):.3f})")
    if others:
        report["threads2_over_faster_cpu"] = {}
        for kind, sp in (("whole runs", speeds), ("median segments", segment_speeds)):
            ones = [sp["base"]] + [sp[f"one_thread_cpu{c}"] for c in others]
            r = [t / max(col) for t, col in zip(sp["threads2"], zip(*ones))]
            report["threads2_over_faster_cpu"][kind] = r
            print(f"within gdem: threads2 / the faster CPU's one thread in the same round"
                  f" ({kind}): {statistics.median(r):.3f} (median of {a.runs};"
                  f" range {min(r):.3f}-{max(r):.3f})")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=1)
    if os.environ.get('GDEM_KEEP'): print('work', work)
    else: shutil.rmtree(work, ignore_errors=True)
    if not ok:
        sys.exit(1)


if __name__ == "__main__":
    main()
