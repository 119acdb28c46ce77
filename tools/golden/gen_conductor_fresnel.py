#!/usr/bin/env python3
"""Golden values of the unpolarised conductor Fresnel reflectance, computed independently of the
Rust code: mpmath at 50 digits with the complex index N = eta + i*kappa and the complex
refraction angle (Snell's law with complex N), not the real a, b form the crate uses.

    cos_t = sqrt(1 - sin^2(theta) / N^2)
    r_s = (cos - N cos_t) / (cos + N cos_t),  r_p = (N cos - cos_t) / (N cos + cos_t)
    F = (|r_s|^2 + |r_p|^2) / 2

The (eta, kappa) pairs are typical visible-range indices of metals (gold, copper and silver in
red, aluminium, chromium, iron) plus a dielectric (kappa = 0) and an absorbing dielectric.
Writes tests/data/conductor_fresnel.csv: eta,kappa,theta_deg,cos,F.
"""
import mpmath as mp
import os
import sys

mp.mp.dps = 50

METALS = [
    ("gold-red", "0.18", "3.42"),
    ("copper-red", "0.27", "3.41"),
    ("silver-green", "0.13", "3.35"),
    ("aluminium", "1.20", "7.26"),
    ("chromium", "3.18", "3.33"),
    ("iron", "2.87", "3.00"),
    ("glass", "1.5", "0"),
    ("absorbing", "1.5", "0.01"),
]
ANGLES = ["0", "30", "60", "80", "85", "89", "89.9", "89.999"]


def fresnel(eta, kappa, cos):
    n = mp.mpc(eta, kappa)
    sin2 = 1 - cos * cos
    cos_t = mp.sqrt(1 - sin2 / (n * n))
    rs = (cos - n * cos_t) / (cos + n * cos_t)
    rp = (n * cos - cos_t) / (n * cos + cos_t)
    return (abs(rs) ** 2 + abs(rp) ** 2) / 2


def main():
    out = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "data", "conductor_fresnel.csv")
    rows = ["name,eta,kappa,theta_deg,cos,F"]
    for name, eta, kappa in METALS:
        for deg in ANGLES + ["90"]:
            cos = mp.cos(mp.radians(mp.mpf(deg))) if deg != "90" else mp.mpf(0)
            f = fresnel(mp.mpf(eta), mp.mpf(kappa), cos) if deg != "90" else mp.mpf(1)
            rows.append(
                f"{name},{eta},{kappa},{deg},{mp.nstr(cos, 20)},{mp.nstr(f, 20)}"
            )
    with open(out, "w") as fh:
        fh.write("\n".join(rows) + "\n")
    print(f"wrote {len(rows) - 1} rows to {os.path.normpath(out)}", file=sys.stderr)


if __name__ == "__main__":
    main()
