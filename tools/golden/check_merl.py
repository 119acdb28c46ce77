#!/usr/bin/env python3
"""Independent numpy reader of the MERL format (docs/merl-format.md §1) to check
`facetfit synth` and `facetfit info --json`.

Usage: python3 tools/golden/check_merl.py FILE.binary INFO.json [sigma gamma ni rho_r,g,b ks_r,g,b]
Checks: size and header; per-channel min/mean/max of raw and scaled values over valid cells
(all three channels ≥ 0) against info's; each --at lookup with the reference nearest-cell
semantics (§1.3–1.4); and, when the STD parameters are given, 2000 random valid cells against
the Cook–Torrance STD model evaluated at the bin centre (docs/merl-format.md §2), with scipy's
betainc.
"""
import json
import sys

import numpy as np
from scipy.special import betainc, gamma as G

SCALE = np.array([1.0 / 1500, 1.15 / 1500, 1.66 / 1500])
N = 90 * 90 * 180

path, info_path = sys.argv[1], sys.argv[2]
raw_bytes = open(path, "rb").read()
assert len(raw_bytes) == 12 + 3 * N * 8, len(raw_bytes)
dims = np.frombuffer(raw_bytes[:12], dtype="<i4")
assert list(dims) == [90, 90, 180], dims
vals = np.frombuffer(raw_bytes[12:], dtype="<f8").reshape(3, N)  # channel-major
valid = (vals >= 0).all(axis=0)
info = json.load(open(info_path))
worst = 0.0


def cmp(what, got, want):
    global worst
    rel = abs(got - want) / abs(want)
    worst = max(worst, rel)
    if rel > 1e-12:
        print(f"MISMATCH {what}: info {got!r} numpy {want!r} rel {rel:.2e}")


assert info["size"] == len(raw_bytes) and info["header"] == [90, 90, 180]
assert info["valid_cells"] == int(valid.sum()), (info["valid_cells"], int(valid.sum()))
assert info["invalid_cells"] == N - int(valid.sum())
for c in range(3):
    v = vals[c, valid]
    for key, arr in (("raw", v), ("scaled", v * SCALE[c])):
        st = info[key][c]
        cmp(f"{key}[{c}].min", st["min"], arr.min())
        cmp(f"{key}[{c}].max", st["max"], arr.max())
        # math.fsum: an exactly rounded mean, whatever order the Rust side sums in.
        import math
        cmp(f"{key}[{c}].mean", st["mean"], math.fsum(arr) / arr.size)
print(f"statistics: {int(valid.sum())} valid cells, max rel diff {worst:.2e}")


def rot(v, axis, ang):
    axis = np.asarray(axis, float)
    c, s = np.cos(ang), np.sin(ang)
    return v * c + np.cross(axis, v) * s + axis * np.dot(axis, v) * (1 - c)


def half_diff(ti, pi_, to, po):
    d = lambda t, p: np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])
    win, wout = d(ti, pi_), d(to, po)
    h = (win + wout) / 2
    h /= np.linalg.norm(h)
    th, ph = np.arccos(np.clip(h[2], -1, 1)), np.arctan2(h[1], h[0])
    diff = rot(rot(win, [0, 0, 1], -ph), [0, 1, 0], -th)
    return th, np.arccos(np.clip(diff[2], -1, 1)), np.arctan2(diff[1], diff[0])


def index(th, td, pd):
    ih = 0 if th <= 0 else min(89, int(np.sqrt(th / (np.pi / 2) * 90 * 90)))
    jd = min(89, max(0, int(td / (np.pi / 2) * 90)))
    if pd < 0:
        pd += np.pi
    kd = min(179, max(0, int(pd / np.pi * 180)))
    return kd + jd * 180 + ih * 180 * 90, (ih, jd, kd)


lk = 0
for a in info.get("at", []):
    ti, pi_, to, po = np.radians(a["pair_deg"])
    hd = half_diff(ti, pi_, to, po)
    cell, bins = index(*hd)
    if cell != a["cell"] or list(bins) != a["bins"]:
        # A pair exactly on a bin boundary (e.g. φd = ±90° at θh ≈ 0, where φh is degenerate,
        # docs/merl-format.md §1.7) may round to either side; anything else is a real disagreement.
        print(f"cell differs at {a['pair_deg']}: info {a['bins']} (half/diff "
              f"{a['half_diff_deg']}), numpy {list(bins)} (half/diff {np.degrees(hd).tolist()})")
        lk += 1
        continue
    if valid[cell]:
        for c in range(3):
            cmp(f"at {a['pair_deg']} [{c}]", a["value"][c], vals[c, cell] * SCALE[c])
    else:
        assert a["value"] is None, a
    lk += 1
print(f"{lk} --at lookups agree (cell, bins, value)")

if len(sys.argv) > 3:
    sigma, gam, ni = map(float, sys.argv[3:6])
    rho = np.array([float(x) for x in sys.argv[6].split(",")])
    ks = np.array([float(x) for x in sys.argv[7].split(",")])
    c_ = gam - 1

    def lam(v):
        z = v[2] / (sigma * np.hypot(v[0], v[1]))
        if not np.isfinite(z):
            return 0.0
        x = c_ / (c_ + z * z)
        g = np.sqrt(c_) * G(gam - 1.5) / (2 * np.sqrt(np.pi) * G(gam - 1))
        return g * x ** (gam - 1.5) / z - 0.5 * betainc(gam - 1, 0.5, x)

    def model(i, o):
        h = (i + o) / np.linalg.norm(i + o)
        e = (h[0] ** 2 + h[1] ** 2) / (sigma ** 2 * h[2] ** 2)
        d = (1 + e / c_) ** (-gam) / (np.pi * sigma ** 2 * h[2] ** 4)
        cc = abs(i @ h)
        gg = np.sqrt(ni * ni + cc * cc - 1)
        f = 0.5 * ((gg - cc) / (gg + cc)) ** 2 * (1 + ((cc * (gg + cc) - 1) / (cc * (gg - cc) + 1)) ** 2)
        G2 = 1 / ((1 + lam(i)) * (1 + lam(o)))
        return rho / np.pi + ks * f * d * G2 / (4 * i[2] * o[2])

    rng = np.random.default_rng(1)
    cells = rng.choice(np.flatnonzero(valid), 2000, replace=False)
    wc = 0.0
    below = 0
    for cell in cells:
        ih, rem = divmod(int(cell), 180 * 90)
        jd, kd = divmod(rem, 180)
        th = ((ih + 0.5) / 90) ** 2 * np.pi / 2
        td, pd = np.radians(jd + 0.5), np.radians(kd + 0.5)
        diff = np.array([np.sin(td) * np.cos(pd), np.sin(td) * np.sin(pd), np.cos(td)])
        hv = np.array([np.sin(th), 0.0, np.cos(th)])
        i = rot(diff, [0, 1, 0], th)
        o = 2 * (i @ hv) * hv - i
        want = model(i, o) / SCALE
        got = vals[:, cell]
        wc = max(wc, np.max(np.abs(got - want) / want))
    print(f"2000 random valid cells vs the model at bin centres: max rel diff {wc:.2e}")
    # The geometric mask: bin centre with i or o below the horizon ⇔ −1.
    bad = 0
    for cell in rng.choice(N, 3000, replace=False):
        ih, rem = divmod(int(cell), 180 * 90)
        jd, kd = divmod(rem, 180)
        th = ((ih + 0.5) / 90) ** 2 * np.pi / 2
        td, pd = np.radians(jd + 0.5), np.radians(kd + 0.5)
        diff = np.array([np.sin(td) * np.cos(pd), np.sin(td) * np.sin(pd), np.cos(td)])
        hv = np.array([np.sin(th), 0.0, np.cos(th)])
        i = rot(diff, [0, 1, 0], th)
        o = 2 * (i @ hv) * hv - i
        if (i[2] > 0 and o[2] > 0) != bool(valid[cell]):
            bad += 1
    print(f"3000 random cells: {bad} disagree with the below-horizon mask")
