#!/usr/bin/env python3
"""Writes the study's protocols into examples/paper/full (5041 discs) and
examples/paper/quick (1024 discs, same physics): prep-A-<mu>, prep-B-<mu> for the six
mu_iso, shear-A-<mu>-mus<mu> and shear-B-<mu_iso>-mus<mu_s> for every mu_s >= mu_iso.
Run it after changing the settings below; the files it writes are committed."""
import json
import os

MUS = ["0", "0.1", "0.25", "0.5", "0.75", "1"]
SIZES = {"full": 5041, "quick": 1024}
# The study's model and numerics (DESIGN.md): kappa = 1e4, sigma0 = 1, kT/kN = 1, Gear 3.
MODEL = {"kappa": 1e4, "sigma0": 1.0, "kt_over_kn": 1.0, "zeta": 0.7}
NUMERICS = {"integrator": "gear3", "dt_factor": 0.02,
            "neighbour_search": {"type": "verlet", "skin": 0.025}}
SHAKE = {"type": "shake", "diameters": 100}
SHEAR = {"type": "shear", "name": "shear", "inertial_number": 5e-4, "gamma_max": 0.4}
# One compression setting for every sample: the contact damping ratio during S5. Of the
# settings compared (docs/study.md), zeta = 0.95 brings frictional A samples closest to the
# study's void ratios; shears keep the model's zeta = 0.7.
COMPRESS = {"type": "compress", "name": "S5", "zeta": 0.95}


def protocol(particles, stages):
    return {"particles": particles, "model": MODEL, **NUMERICS, "stages": stages}


def write(folder, name, doc):
    with open(os.path.join(folder, name + ".json"), "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")


def main():
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples", "paper")
    for size, n in SIZES.items():
        folder = os.path.join(root, size)
        os.makedirs(folder, exist_ok=True)
        for mu in MUS:
            # Type A: S0, S1, S5.
            write(folder, f"prep-A-{mu}", protocol({"count": n, "seed": 1}, [
                {"type": "lattice", "name": "S0"}, dict(SHAKE, name="S1"),
                dict(COMPRESS, mu=float(mu))]))
            # Type B: S0-S2 are A-0's; then S3, S4, S5.
            write(folder, f"prep-B-{mu}", protocol({"after": "prep-A-0"}, [
                {"type": "dilate", "name": "S3"}, dict(SHAKE, name="S4"),
                dict(COMPRESS, mu=float(mu))]))
            write(folder, f"shear-A-{mu}-mus{mu}", protocol({"after": f"prep-A-{mu}"}, [
                dict(SHEAR, mu=float(mu))]))
            for mus in MUS[MUS.index(mu):]:
                write(folder, f"shear-B-{mu}-mus{mus}", protocol({"after": f"prep-B-{mu}"}, [
                    dict(SHEAR, mu=float(mus))]))


if __name__ == "__main__":
    main()
