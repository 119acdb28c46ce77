#!/usr/bin/env python3
"""Compare `facetfit eval --json` output with the mpmath formulas of gen_brdf_golden.py.

Usage: facetfit eval ... --json | python3 tools/golden/check_eval.py
Recomputes every term from the echoed parameters and angles (not from the printed vectors)
and prints the relative difference per quantity.
"""
import json
import sys

import mpmath as mp

sys.path.insert(0, __file__.rsplit("/", 1)[0])
import gen_brdf_golden as G  # noqa: E402

e = json.load(sys.stdin)
p = e["params"]
i = G.unit(G.direction(repr(e["theta_i"]), repr(e["phi_i"])))
o = G.unit(G.direction(repr(e["theta_o"]), repr(e["phi_o"])))
h = G.half(i, o)
ni = repr(p["ni"])
ff = G.fresnel(G.dot(i, h), ni)
want = {"F": ff}
if p["model"] == "low":
    s = (1 + G.dbl(repr(p["B"])) * (1 - h[2])) ** (-G.dbl(repr(p["C"])))
    gt = G.g_ts(i, o, h)
    want.update(S=s, G=gt)
    f = [G.dbl(repr(r)) / mp.pi + ff * G.dbl(repr(a)) * s * gt / (mp.pi * i[2] * o[2])
         for r, a in zip(p["rho"], p["A"])]
else:
    kind = p["model"]
    g = p["gamma"]
    if kind == "std" and g is None:
        kind = "beckmann"
    d = G.Dist(kind, repr(p["sigma"]), repr(p["sigma"]), None if g is None else repr(g))
    li, lo = d.lam(i), d.lam(o)
    if e["smith"] == "separable":
        gg = 1 / ((1 + li) * (1 + lo))
    else:
        gg = 1 / (1 + li + lo)
    dh = d.d(h)
    want.update(D=dh, lambda_i=li, lambda_o=lo, G1_i=d.g1(i, h), G1_o=d.g1(o, h), G=gg)
    f = [G.dbl(repr(r)) / mp.pi + G.dbl(repr(k)) * ff * dh * gg / (4 * i[2] * o[2])
         for r, k in zip(p["rho"], p["ks"])]
worst = 0
for k, w in list(want.items()) + [(f"f[{c}]", f[c]) for c in range(3)]:
    got = e["f"][int(k[2])] if k.startswith("f[") else e[k]
    rel = abs((mp.mpf(got) - w) / w) if w != 0 else abs(mp.mpf(got))
    worst = max(worst, rel)
    print(f"{k:9} got {got!r:24} want {mp.nstr(w, 17):24} rel {mp.nstr(rel, 3)}")
print(f"max rel {mp.nstr(worst, 3)}")
