#!/usr/bin/env python3
"""The speed-accuracy trade (docs/accuracy.md): runs a sweep of protocols with gdem-run, one
axis at a time around the study's setting, and measures each point's error against a
converged reference of its axis.

Samples: the quick study's S4 state (1024 discs, types B: dilated and shaken), compressed
(S5, zeta 0.95) with mu = 0.5 ("B-0.5") and mu = 0 ("B-0"), then sheared with mu_s = mu.
Axes, each around the study point (gear3, dt factor 0.02, kappa 1e4, I 5e-4):
  dt     integrator x dt factor, from 0.005 up to the refusal bound and once past it
         (allow_unstable_dt), preparation and shear at I = 1e-2; reference gear3, 0.005
  I      I in 1e-2, 3e-3, 1e-3, 5e-4, 1e-4, gear3 at 0.02, from the gear3 0.02 sample;
         reference I = 1e-4
  kappa  kappa in 1e3, 1e4, 1e5, gear3 at 0.02, preparation and shear at I = 1e-2;
         reference kappa = 1e5 (the rigid limit the study's kappa approximates)
  combined  velocity_verlet at dt factor 0.21 with I = 1e-3 and 5e-4, against the I axis's
         reference (the cheap time step where the shear is slow)
The reference of the dt axis is run twice, the second time with dt 1.001 times larger:
the difference of the two (chaos makes them two samples of the same statistics) is the
noise floor below which an error means nothing.

Observables: e_iso and Z* after S5; tau/sigma_n at its peak, gamma at the peak, steady
tau/sigma_n (mean over gamma >= 2/3 gamma_max), eps_v at gamma_max. Cost: particle-steps and
wall seconds of the stage that produced the observable.

Writes OUT/trade.csv, OUT/trade.md (with the noise floor), OUT/noise.json and
OUT/pareto-<observable>.png; every point runs in
OUT/points/<sample>/<name> (resumable: complete points are skipped, interrupted ones resumed
from their checkpoints). --smoke runs a miniature of the same sweep (64 discs, a few
points) for CI.
Usage: trade.py [--bin gdem-run] [--out DIR] [--jobs N] [--axes dt,I,kappa]
                [--samples B-0.5,B-0] [--smoke] [--report]
(--report: tables and plots from the points already complete, running nothing; safe beside
a sweep in progress)"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor, as_completed

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
from study import command, complete  # noqa: E402

# name: (column, error kind: "abs" or "rel", stage it comes from)
OBSERVABLES = {
    "e_iso": ("void_ratio", "abs", "prep"),
    "z_star": ("coordination", "abs", "prep"),
    "peak": ("tau_over_sigma_n_max", "rel", "shear"),
    "gamma_peak": ("gamma_at_peak", "abs", "shear"),
    "steady": ("steady", "rel", "shear"),
    "eps_v": ("eps_v_final", "abs", "shear"),
}
INTEGRATORS = ("gear3", "velocity_verlet", "symplectic_euler")


def settings(smoke):
    """The sweep's sizes: the full sweep or CI's miniature of it."""
    if smoke:
        return dict(dt={"gear3": [0.01, 0.02, 0.06, 0.11], "velocity_verlet": [0.02, 0.2],
                        "symplectic_euler": [0.02]},
                    dt_reference=0.01, inertial=[1e-2, 3e-3], kappa=[1e3, 1e4],
                    i_dt=1e-2, gamma_max=0.06, s5_steps=1e6, combined_dt=0.2,
                    combined_inertial=[3e-3])
    return dict(dt={"gear3": [0.005, 0.01, 0.02, 0.04, 0.07, 0.11],
                    "velocity_verlet": [0.01, 0.02, 0.04, 0.08, 0.16, 0.21, 0.32],
                    "symplectic_euler": [0.01, 0.02, 0.04, 0.08, 0.16, 0.21, 0.32]},
                dt_reference=0.005, inertial=[1e-2, 3e-3, 1e-3, 5e-4, 1e-4],
                kappa=[1e3, 1e4, 1e5], i_dt=1e-2, gamma_max=0.3, s5_steps=4e6, combined_dt=0.21,
                combined_inertial=[1e-3, 5e-4])


REPORT_ONLY = False  # --report: read the points that are complete, run nothing


def run(binary, protocol, run_dir):
    """Runs (or resumes) one protocol; returns its summary and the tail of its log."""
    if REPORT_ONLY and not complete(os.path.dirname(run_dir), os.path.basename(run_dir)):
        return {}, "not run yet (--report)"
    os.makedirs(run_dir, exist_ok=True)
    if not complete(os.path.dirname(run_dir), os.path.basename(run_dir)):
        path = os.path.join(run_dir, "protocol.json")
        with open(path, "w") as f:
            json.dump(protocol, f, indent=1)
        with open(os.path.join(run_dir, "log.txt"), "a") as log:
            subprocess.call(command(binary, path, run_dir), stdout=log, stderr=log)
    try:
        with open(os.path.join(run_dir, "summary.json")) as f:
            summary = json.load(f)
    except (OSError, ValueError):
        summary = {}
    with open(os.path.join(run_dir, "log.txt")) as f:
        lines = [ln.strip() for ln in f.read().replace("\r", "\n").split("\n") if ln.strip()]
    return summary, (lines[-1] if lines else "")


def base_samples(binary, out, smoke):
    """The S4 state every point starts from: the quick study's prep-A-0, dilated and shaken
    (as prep-B-* does before its S5), or for --smoke a 64-disc miniature."""
    base = os.path.join(out, "base")
    if smoke:
        doc = {"particles": {"count": 64, "seed": 3},
               "stages": [{"type": "lattice"}, {"type": "shake", "diameters": 5},
                          {"type": "compress", "mu": 0.0, "zeta": 0.95}, {"type": "dilate"},
                          {"type": "shake", "diameters": 5, "name": "S4"}]}
    else:
        with open(os.path.join(ROOT, "examples/paper/quick/prep-A-0.json")) as f:
            a0 = json.load(f)
        s, why = run(binary, a0, os.path.join(base, "prep-A-0"))
        if "final_state" not in s:
            sys.exit(f"trade: the base sample prep-A-0 failed: {why}")
        doc = {"particles": {"from": os.path.join(base, "prep-A-0", "state.json")},
               "model": a0.get("model", {}),
               "stages": [{"type": "dilate", "name": "S3"},
                          {"type": "shake", "diameters": 100, "name": "S4"}]}
    s, why = run(binary, doc, os.path.join(base, "S4"))
    if "final_state" not in s:
        sys.exit(f"trade: the base sample S4 failed: {why}")
    return os.path.join(base, "S4", "state.json")


def points(cfg, axes):
    """Every point of the sweep: (name, axis, integrator, dt_factor, I, kappa, prep name).
    A point's preparation is shared by every point with the same integrator, dt and kappa."""
    pts = []

    def add(axis, integ, f, inertial, kappa, name=None):
        prep = f"prep-{integ}-f{f:g}-k{kappa:g}"
        pts.append(dict(name=name or f"{prep}-I{inertial:g}", axis=axis, integrator=integ,
                        dt_factor=f, inertial=inertial, kappa=kappa, prep=prep))

    if "dt" in axes:
        for integ, fs in cfg["dt"].items():
            for f in fs:
                add("dt", integ, f, cfg["i_dt"], 1e4)
        add("dt", "gear3", cfg["dt_reference"] * 1.001, cfg["i_dt"], 1e4)  # the noise twin
    if "I" in axes:
        for inertial in cfg["inertial"]:
            add("I", "gear3", 0.02, inertial, 1e4)
        # The cheap time step and the I axis together (is the time step still free at low I?)
        for inertial in cfg["combined_inertial"]:
            add("combined", "velocity_verlet", cfg["combined_dt"], inertial, 1e4)
    if "kappa" in axes:
        for kappa in cfg["kappa"]:
            add("kappa", "gear3", 0.02, cfg["i_dt"], kappa)
    return pts


def protocol(pt, start, mu, cfg, stage):
    model = {"kappa": pt["kappa"], "sigma0": 1.0, "kt_over_kn": 1.0, "zeta": 0.7}
    doc = {"particles": {"from": start}, "model": model, "integrator": pt["integrator"],
           "dt_factor": pt["dt_factor"], "allow_unstable_dt": True}
    if stage == "prep":
        # A budget of physical time (s5_steps at dt factor 0.02 and kappa 1e4, 5 times what
        # the quick study's S5 takes): past the stability bound a compression may rattle
        # without end instead of blowing up.
        budget = int(cfg["s5_steps"] * 0.02 / pt["dt_factor"] * math.sqrt(pt["kappa"] / 1e4))
        doc["stages"] = [{"type": "compress", "name": "S5", "zeta": 0.95, "mu": mu,
                          "equilibrium": {"max_steps": budget}}]
    else:
        doc["stages"] = [{"type": "shear", "name": "shear", "inertial_number": pt["inertial"],
                          "gamma_max": cfg["gamma_max"], "mu": mu}]
    return doc


def steady(run_dir, stage, gamma_from):
    with open(os.path.join(run_dir, stage["time_series"])) as f:
        rows = [r for r in csv.DictReader(f) if float(r["gamma"]) >= gamma_from]
    return sum(float(r["tau_over_sigma_n"]) for r in rows) / len(rows) if rows else float("nan")


def measure(binary, out, sample, mu, start, pt, cfg, n, prep_only=False):
    """Runs a point's preparation (unless done: points share them) and shear; returns its
    row, without a status after the preparation alone (prep_only) if that succeeded."""
    folder = os.path.join(out, "points", sample)
    row = dict(sample=sample, **{k: pt[k] for k in
                                 ("name", "axis", "integrator", "dt_factor", "inertial", "kappa")})
    prep_dir = os.path.join(folder, pt["prep"])
    s, why = run(binary, protocol(pt, start, mu, cfg, "prep"), prep_dir)
    with open(os.path.join(prep_dir, "log.txt")) as f:  # gdem-run's warning (allow_unstable_dt)
        row["past_bound"] = "past the stability limit" in f.read()
    if "final_state" not in s:
        row.update(status="failed in S5: " + why)
        return row
    st = s["stages"][-1]
    row.update(void_ratio=st["void_ratio"], coordination=st["coordination"],
               prep_particle_steps=st["steps"] * n, prep_wall_seconds=st["wall_seconds"],
               converged=st.get("converged", True))
    if prep_only:
        return row
    shear_dir = os.path.join(folder, pt["name"])
    s, why = run(binary, protocol(pt, os.path.join(prep_dir, "state.json"), mu, cfg, "shear"),
                 shear_dir)
    if "final_state" not in s:
        row.update(status="failed in shear: " + why)
        return row
    st = s["stages"][-1]
    row.update(tau_over_sigma_n_max=st["tau_over_sigma_n_max"], gamma_at_peak=st["gamma_at_peak"],
               eps_v_final=st["eps_v_final"],
               steady=steady(shear_dir, st, 2.0 / 3.0 * cfg["gamma_max"]),
               shear_particle_steps=st["steps"] * n, shear_wall_seconds=st["wall_seconds"],
               status="ok" if row["converged"] else "S5 equilibrium not reached")
    return row


def reference_of(row, rows, cfg):
    """The converged reference of the point's axis, among rows of the same sample."""
    axis = "I" if row["axis"] == "combined" else row["axis"]  # measured against the I axis's
    same = [r for r in rows if r["sample"] == row["sample"] and r["axis"] == axis]
    if axis == "dt":
        want = lambda r: r["integrator"] == "gear3" and r["dt_factor"] == cfg["dt_reference"]
    elif axis == "I":
        want = lambda r: r["inertial"] == min(cfg["inertial"])
    else:
        want = lambda r: r["kappa"] == max(cfg["kappa"])
    ref = [r for r in same if want(r) and r.get("status") == "ok"]
    return ref[0] if ref else None


def add_errors(rows, cfg):
    for r in rows:
        ref = reference_of(r, rows, cfg)
        r["role"] = "reference" if ref is r else (
            "noise twin" if r["axis"] == "dt" and r["dt_factor"] == cfg["dt_reference"] * 1.001
            else "")
        for name, (col, kind, _) in OBSERVABLES.items():
            if ref is None or col not in r:
                r["err_" + name] = ""
                continue
            d = abs(r[col] - ref[col])
            r["err_" + name] = d / abs(ref[col]) if kind == "rel" else d


def noise(rows):
    """Per sample and observable, the noise floor of one sample's measurement: the spread
    (standard deviation) of the dt axis's points within the bound, which differ by rounding
    and time step only and, chaos amplifying any difference, are so many samples of the same
    statistics; relative for the relative observables. Errors below it are not resolved."""
    out = {}
    for sample in sorted({r["sample"] for r in rows}):
        pts = [r for r in rows if r["sample"] == sample and r["axis"] == "dt" and
               r.get("status") == "ok" and not r.get("past_bound")]
        out[sample] = {"points": len(pts)}
        for name, (col, kind, _) in OBSERVABLES.items():
            xs = [r[col] for r in pts if col in r]
            if len(xs) < 3:
                continue
            mean = sum(xs) / len(xs)
            sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1))
            out[sample][name] = sd / abs(mean) if kind == "rel" else sd
            # A bias of large steps hidden in the noise: the mean of the points at f >= 0.04
            # minus that of the points at f <= 0.02 (the study's), with its standard error.
            small = [r[col] for r in pts if r["dt_factor"] <= 0.0201 and col in r]
            large = [r[col] for r in pts if r["dt_factor"] >= 0.0399 and col in r]
            if len(small) >= 2 and len(large) >= 2:
                def mse(x):
                    m = sum(x) / len(x)
                    return m, sum((v - m) ** 2 for v in x) / (len(x) - 1) / len(x)
                (ms, vs), (ml, vl) = mse(small), mse(large)
                scale = abs(ms) if kind == "rel" else 1.0
                out[sample]["bias_" + name] = ((ml - ms) / scale, math.sqrt(vs + vl) / scale)
    return out


def write_csv(path, rows):
    cols = ["sample", "axis", "role", "name", "integrator", "dt_factor", "inertial", "kappa",
            "past_bound", "status",
            "void_ratio", "coordination", "tau_over_sigma_n_max", "gamma_at_peak", "steady",
            "eps_v_final"] + ["err_" + k for k in OBSERVABLES] + \
           ["prep_particle_steps", "prep_wall_seconds", "shear_particle_steps",
            "shear_wall_seconds"]
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, path)


def fmt(x, kind="g"):
    if x == "" or x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if kind == "%":
        return f"{100 * x:+.2f} %" if x < 0 else f"{100 * x:.2f} %"
    return f"{x:.4g}"


def write_markdown(path, rows, floor):
    lines = ["| sample | axis | integrator | dt f | I | kappa | role | e_iso (err) | Z* (err) | "
             "peak tau/sn (rel err) | gamma peak (err) | steady tau/sn (rel err) | "
             "eps_v (err) | particle-steps S5 / shear | wall s S5 / shear | status |",
             "|" + " --- |" * 16]
    for r in rows:
        def cell(col, err, kind="g"):
            return f"{fmt(r.get(col))} ({fmt(r.get(err), kind)})" if col in r else "-"
        lines.append(
            f"| {r['sample']} | {r['axis']} | {r['integrator']} | {r['dt_factor']:g} | "
            f"{r['inertial']:g} | {r['kappa']:g} | {r.get('role', '')}"
            f"{' (past bound)' if r.get('past_bound') else ''} | {cell('void_ratio', 'err_e_iso')} | "
            f"{cell('coordination', 'err_z_star')} | "
            f"{cell('tau_over_sigma_n_max', 'err_peak', '%')} | "
            f"{cell('gamma_at_peak', 'err_gamma_peak')} | {cell('steady', 'err_steady', '%')} | "
            f"{cell('eps_v_final', 'err_eps_v')} | {fmt(r.get('prep_particle_steps'))} / "
            f"{fmt(r.get('shear_particle_steps'))} | {fmt(r.get('prep_wall_seconds'))} / "
            f"{fmt(r.get('shear_wall_seconds'))} | {r['status']} |")
    lines += ["", "Noise floor: spread (standard deviation) over the dt axis within the bound, "
              "relative for tau/sn", "",
              "| sample | points | " + " | ".join(OBSERVABLES) + " |",
              "|" + " --- |" * (2 + len(OBSERVABLES))]
    for sample, nf in floor.items():
        lines.append(f"| {sample} | {nf['points']} | " + " | ".join(
            fmt(nf.get(k), "%" if OBSERVABLES[k][1] == "rel" else "g") for k in OBSERVABLES) + " |")
    lines += ["", "Bias of large steps: mean over dt f >= 0.04 minus mean over f <= 0.02 "
              "(within the bound), +- its standard error", "",
              "| sample | " + " | ".join(OBSERVABLES) + " |", "|" + " --- |" * (1 + len(OBSERVABLES))]
    for sample, nf in floor.items():
        def pm(k):
            if "bias_" + k not in nf:
                return "-"
            b, e = nf["bias_" + k]
            kind = "%" if OBSERVABLES[k][1] == "rel" else "g"
            return f"{fmt(b, kind)} +- {fmt(e, kind)}"
        lines.append(f"| {sample} | " + " | ".join(pm(k) for k in OBSERVABLES) + " |")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, path)


def plot(out, rows, floor):
    """One Pareto plot per observable: error against cost. Colour: the axis and integrator;
    marker: the sample (filled if frictional, open if frictionless); rings: past the
    stability bound; dotted: each sample's noise floor."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    series = [(axis, integ) for axis in ("dt", "I", "kappa", "combined") for integ in INTEGRATORS]
    colours = {s: f"C{k % 10}" for k, s in enumerate(
        [s for s in series if any(r["axis"] == s[0] and r["integrator"] == s[1] for r in rows)])}
    samples = sorted({r["sample"] for r in rows})
    markers = {s: m for s, m in zip(samples, "osD^v")}
    key = {"dt": "dt_factor", "I": "inertial", "kappa": "kappa", "combined": "inertial"}
    for name, (_, kind, stage) in OBSERVABLES.items():
        fig, ax = plt.subplots(figsize=(6.5, 4.8))
        for sample in samples:
            frictional = float(sample[2:]) > 0.0  # B-<mu>
            for (axis, integ), colour in colours.items():
                pts = [r for r in rows if r["sample"] == sample and r["axis"] == axis and
                       r["integrator"] == integ and r["err_" + name] not in ("", None) and
                       r["err_" + name] > 0 and f"{stage}_particle_steps" in r]
                if not pts:
                    continue
                ax.loglog([r[f"{stage}_particle_steps"] for r in pts],
                          [r["err_" + name] for r in pts], markers[sample], ls="none",
                          color=colour, mfc=colour if frictional else "none",
                          label=f"{sample} {axis} {integ}")
                for r in pts:
                    xy = (r[f"{stage}_particle_steps"], r["err_" + name])
                    if r.get("past_bound"):  # a ring: past the refusal bound
                        ax.loglog(*xy, "o", ms=12, mfc="none", color="k", lw=0.5)
                    ax.annotate(f"{r[key[axis]]:g}", xy, fontsize=5.5, xytext=(2, 2),
                                textcoords="offset points", color=colour)
        for sample, nf in floor.items():
            if name in nf:
                ax.axhline(nf[name], color="grey", ls=":" if sample == samples[0] else "--",
                           lw=1, label=f"{sample} noise floor")
        ax.set_xlabel(f"cost: particle-steps of {'S5' if stage == 'prep' else 'the shear'}")
        ax.set_ylabel(f"{'relative ' if kind == 'rel' else ''}error in {name}")
        ax.set_title(f"speed-accuracy trade: {name} (labels: the axis's value; ringed: past "
                     "the stability bound)", fontsize=8)
        ax.legend(fontsize=5.5, ncol=2)
        fig.tight_layout()
        fig.savefig(os.path.join(out, f"pareto-{name}.png"), dpi=120)
        plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "examples", "gdem-run"))
    ap.add_argument("--out", default="out/trade")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--axes", default="dt,I,kappa")
    ap.add_argument("--samples", default="B-0.5,B-0")
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--report", action="store_true",
                    help="write the tables and plots from the points already complete")
    a = ap.parse_args()
    global REPORT_ONLY
    REPORT_ONLY = a.report
    cfg = settings(a.smoke)
    axes = set(a.axes.split(","))
    if not axes <= {"dt", "I", "kappa"}:
        sys.exit(f"trade: --axes: unknown axis in {a.axes} (dt, I, kappa)")
    mus = {}
    for s in a.samples.split(","):
        if not s.startswith("B-"):
            sys.exit(f"trade: --samples: {s}: expected B-<mu>")
        mus[s] = float(s[2:])
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    start = base_samples(a.bin, out, a.smoke)
    rows_done = lambda r: not str(r.get("status", "")).endswith("(--report)")
    with open(start) as f:
        n = len(json.load(f)["discs"]["radius"])
    pts = points(cfg, axes)
    # Cheapest points first (the shear's steps scale as sqrt(kappa) / (dt I)), so that an
    # interrupted sweep has the most results; a preparation shared by several points runs
    # once: a point waits for the lock of its preparation.
    cost = lambda p: math.sqrt(p["kappa"]) / (p["dt_factor"] * p["inertial"])
    tasks = sorted(((s, p) for s in mus for p in pts), key=lambda t: cost(t[1]))
    locks = {(s, p["prep"]): threading.Lock() for s, p in tasks}
    rows = []

    def work(task):
        s, p = task
        with locks[(s, p["prep"])]:
            r = measure(a.bin, out, s, mus[s], start, p, cfg, n, prep_only=True)
        if r.get("status") is None:
            r = measure(a.bin, out, s, mus[s], start, p, cfg, n)
        print(f"trade: {s} {p['name']}: {r['status']}", file=sys.stderr, flush=True)
        return r

    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        for future in as_completed([pool.submit(work, t) for t in tasks]):
            if rows_done(future.result()):
                rows.append(future.result())
            add_errors(rows, cfg)
            write_csv(os.path.join(out, "trade.csv"), rows)
    rows.sort(key=lambda r: (r["sample"], r["axis"], r["integrator"], r["dt_factor"],
                             -r["inertial"], r["kappa"]))
    add_errors(rows, cfg)
    write_csv(os.path.join(out, "trade.csv"), rows)
    floor = noise(rows)
    write_markdown(os.path.join(out, "trade.md"), rows, floor)
    with open(os.path.join(out, "noise.json"), "w") as f:
        json.dump(floor, f, indent=1)
    plot(out, rows, floor)
    print(f"trade: {len(rows)} points in {out}/trade.csv, trade.md, pareto-*.png",
          file=sys.stderr)


if __name__ == "__main__":
    main()
