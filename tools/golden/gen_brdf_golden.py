#!/usr/bin/env python3
"""Golden values for the facetfit microfacet math, computed independently of the Rust code.

Writes tests/data/brdf_golden.csv, which tests/brdf_golden.rs reads.

How the values are produced (nothing here reads or imitates src/brdf):
  * every formula is written out from docs/std-math.md and docs/conventions.md, in mpmath
    with 40 significant digits (Λ with 120 working digits, because Λ = t1 − Q cancels
    catastrophically near normal incidence, docs/std-math.md §3.3 caveat);
  * input directions are stored as the exact IEEE doubles the Rust test builds its Vec3 from
    (17 significant digits, so they round-trip), and mpmath evaluates at exactly those doubles,
    normalised in high precision. The only input rounding left is the Rust side's own f64
    half vector h = normalize(i + o) in the full-model rows;
  * D: docs/std-math.md §2.1, D = (1 + e/c)^(−γ) / (π σx σy m_z⁴),
    e = (m_x²/σx² + m_y²/σy²)/m_z²; Beckmann exp(−e)/(π αx αy m_z⁴) (§4),
    GGX 1/(π αx αy m_z⁴ (1+e)²);
  * Λ: STD from the closed form of §3.2 with mpmath's regularised incomplete beta,
    Λ = g(γ) x^(γ−3/2)/z − ½ I_x(γ−1, ½), x = c/(c+z²), g = √c Γ(γ−3/2)/(2√π Γ(γ−1));
    Beckmann e^(−z²)/(2√π z) − ½ erfc z; GGX (√(1+1/z²) − 1)/2. The STD and Beckmann values
    are cross-checked (run with --check) against direct numerical integration of Smith's
    definition Λ = (1/z) ∫_z^∞ (t − z) p(t) dt with the 1-D slope marginal
    p(t) = Γ(γ−½)/(√π Γ(γ)) · (1 + t²/c)^(½−γ) · √c (Gaussian e^(−t²)/√π for Beckmann);
  * G1(v, m) = χ⁺(v·m) χ⁺(v·n)/(1 + Λ(v)) (paper Eq. 7);
  * F: the Cook–Torrance dielectric form of §6.1 at c = |i·h|, cross-checked against
    ½(r_s² + r_p²) from Snell's law;
  * G_TS: §6.2; Löw: f = ρ/π + F · A (1 + B(1 − h_z))^(−C) · G_TS / (π i_z o_z);
  * Cook–Torrance: f = ρ/π + ρs · F · D(h) · G / (4 i_z o_z), G = G1(i,h) G1(o,h) (separable)
    or 1/(1 + Λ(i) + Λ(o)) (height-correlated).

Usage: python3 tools/golden/gen_brdf_golden.py [--check] [OUT.csv]
Needs mpmath (pip install mpmath into a venv). Takes about a minute.
"""

import sys

import mpmath as mp

mp.mp.dps = 40
LAMBDA_DPS = 120

GAMMAS = ["1.500001", "1.50001", "1.55", "1.6027", "2", "3.7", "10", "49.99",
          "1e3", "1e5", "1e7"]


def mpf(s):
    return mp.mpf(s)


def dbl(s):
    """A parameter exactly as the Rust test holds it: the double nearest to its decimal text.
    (γ = 1.500001 as a double is off by 2e-16, i.e. 2e-10 relative in γ − 3/2; the golden
    values must describe the input the code actually receives.)"""
    return mp.mpf(float(s))


def f64(x):
    """The nearest double to x, as a Python float (round-to-nearest via the string)."""
    return float(mp.nstr(x, 40, min_fixed=-mp.inf, max_fixed=mp.inf)) if x != 0 else 0.0


def rep(x):
    """A double as 17 significant digits (exact round trip)."""
    return repr(float(x))


def out(x):
    """A golden value with 20 significant digits (beyond double precision)."""
    if x is None:
        return ""
    if x == mp.inf:
        return "inf"
    return mp.nstr(x, 20, min_fixed=-4, max_fixed=6, strip_zeros=False)


def direction(theta_deg, phi_deg):
    """The unit direction (θ, φ) in degrees, rounded component-wise to doubles."""
    t = mp.radians(mpf(theta_deg))
    p = mp.radians(mpf(phi_deg))
    comps = [mp.sin(t) * mp.cos(p), mp.sin(t) * mp.sin(p), mp.cos(t)]
    # Exact zeros where the angle is a multiple of 90° (the Rust reader gets them as written).
    return [0.0 if abs(c) < mpf("1e-35") else f64(c) for c in comps]


def unit(v):
    """Exact doubles → normalised mpf vector."""
    v = [mpf(c) for c in v]
    n = mp.sqrt(sum(c * c for c in v))
    return [c / n for c in v]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


# ------------------------------------------------------------------------------- distributions

class Dist:
    """kind ∈ {std, ggx, beckmann}; gamma is None for ggx/beckmann."""

    def __init__(self, kind, sx, sy, gamma):
        self.kind, self.sx, self.sy = kind, dbl(sx), dbl(sy)
        self.gamma = None if gamma is None else dbl(gamma)

    def e(self, m):
        return (m[0] ** 2 / self.sx ** 2 + m[1] ** 2 / self.sy ** 2) / m[2] ** 2

    def d(self, m):
        if m[2] <= 0:
            return mpf(0)
        e = self.e(m)
        norm = 1 / (mp.pi * self.sx * self.sy * m[2] ** 4)
        if self.kind == "beckmann":
            return mp.exp(-e) * norm
        g = mpf(2) if self.kind == "ggx" else self.gamma
        c = g - 1
        return (1 + e / c) ** (-g) * norm

    def z(self, v):
        a2 = self.sx ** 2 * v[0] ** 2 + self.sy ** 2 * v[1] ** 2
        if a2 == 0:
            return mp.inf
        return v[2] / mp.sqrt(a2)

    def lam(self, v):
        if v[2] <= 0:
            return mp.inf
        z = self.z(v)
        if z == mp.inf:
            return mpf(0)
        if self.kind == "std":
            c = self.gamma - 1
            # Where I_x(γ−1, ½) < e^(−200), mpmath's betainc (via ₂F₁) takes minutes or hangs
            # (γ = 1e7, z = 346); there Λ is computed from Smith's integral instead, which has
            # no cancellation at all. Both paths are cross-checked by --check.
            if c * mp.log1p(z * z / c) > 200:
                return self.lam_quad(v)
        with mp.workdps(LAMBDA_DPS):
            z = mpf(z)
            if self.kind == "ggx":
                r = (mp.sqrt(1 + 1 / z ** 2) - 1) / 2
            elif self.kind == "beckmann":
                r = mp.exp(-z * z) / (2 * mp.sqrt(mp.pi) * z) - mp.erfc(z) / 2
            else:
                g = self.gamma
                c = g - 1
                x = c / (c + z * z)
                gc = mp.sqrt(c) * mp.gamma(g - mpf(3) / 2) / (2 * mp.sqrt(mp.pi) * mp.gamma(g - 1))
                ix = mp.betainc(g - 1, mpf(1) / 2, 0, x, regularized=True)
                r = gc * x ** (g - mpf(3) / 2) / z - ix / 2
            return +r

    def lam_quad(self, v):
        """Smith's definition Λ = (1/z) ∫_z^∞ (t − z) p(t) dt by tanh-sinh quadrature of the
        1-D slope marginal, written as p(z) ∫_0^∞ s · p(z+s)/p(z) ds so that nothing under- or
        overflows and the decay length L of the integrand sets the breakpoints."""
        z = self.z(v)
        if z == mp.inf:
            return mpf(0)
        with mp.workdps(80):
            z = mpf(z)
            if self.kind == "beckmann":
                logp_z = -z * z - mp.log(mp.sqrt(mp.pi))
                ratio = lambda s: mp.exp(-(2 * z * s + s * s))
                length = 1 / (2 * z + 1)
            else:
                g = mpf(2) if self.kind == "ggx" else self.gamma
                c = g - 1
                k = mp.gamma(g - mpf(1) / 2) / (mp.sqrt(mp.pi) * mp.gamma(g))
                h = mpf(1) / 2 - g
                lz = mp.log1p(z * z / c)
                logp_z = mp.log(k * mp.sqrt(c)) + h * lz
                # log1p((z+s)²/c) − log1p(z²/c) = log1p((2zs + s²)/(c + z²)), no cancellation
                ratio = lambda s: mp.exp(h * mp.log1p((2 * z * s + s * s) / (c + z * z)))
                length = (c + z * z) / ((g - mpf(1) / 2) * 2 * z + (c + z * z) ** mpf(0.5))
            pts = [0] + [length * m for m in (1, 4, 16, 64, 256, 1024)] + [mp.inf]
            integral = mp.quad(lambda s: s * ratio(s), pts)
            return +(mp.exp(logp_z) * integral / z)

    def g1(self, v, m):
        if v[2] <= 0 or dot(v, m) <= 0:
            return mpf(0)
        return 1 / (1 + self.lam(v))


def fresnel(c, n):
    c = abs(c)
    n = dbl(n)
    if n == 1:
        return mpf(0)
    g2 = n * n + c * c - 1
    if g2 <= 0:
        return mpf(1)
    if c == 0:
        return mpf(1)
    g = mp.sqrt(g2)
    return ((g - c) / (g + c)) ** 2 / 2 * (1 + ((c * (g + c) - 1) / (c * (g - c) + 1)) ** 2)


def fresnel_snell(ci, n):
    n = dbl(n)
    si = mp.sqrt(1 - ci * ci)
    st = si / n
    ct = mp.sqrt(1 - st * st)
    rs = (ci - n * ct) / (ci + n * ct)
    rp = (n * ci - ct) / (n * ci + ct)
    return (rs * rs + rp * rp) / 2


def g_ts(i, o, h):
    ih, oh = dot(i, h), dot(o, h)
    if ih <= 0 or oh <= 0 or i[2] <= 0 or o[2] <= 0 or h[2] <= 0:
        return mpf(0)
    return min(mpf(1), 2 * h[2] * o[2] / oh, 2 * h[2] * i[2] / ih)


def half(i, o):
    return unit([a + b for a, b in zip(i, o)])


# ------------------------------------------------------------------------------------- rows

HEADER = ("kind,dist,sx,sy,gamma,smith,ni,rho,spec,B,C,"
          "ix,iy,iz,ox,oy,oz,theta_i,phi_i,theta_o,phi_o,"
          "D,lambda_i,lambda_o,G1_i,G1_o,G,F,S,f")


def row(kind, dist="", sx="", sy="", gamma="", smith="", ni="", rho="", spec="", b="", c="",
        i=None, o=None, angles=("", "", "", ""), **vals):
    i = i or ["", "", ""]
    o = o or ["", "", ""]
    cells = [kind, dist, sx, sy, gamma, smith, ni, rho, spec, b, c]
    cells += [rep(x) if x != "" else "" for x in i] + [rep(x) if x != "" else "" for x in o]
    cells += [str(a) for a in angles]
    for k in ["D", "lambda_i", "lambda_o", "G1_i", "G1_o", "G", "F", "S", "f"]:
        cells.append(out(vals.get(k)))
    return ",".join(str(x) for x in cells)


def ndf_rows(check):
    """D(v), Λ(v) and G1(v, n) of one distribution at one direction v."""
    rows, worst, compared = [], 0, 0
    rough = [("0.3", "0.3", "0"), ("0.005", "0.005", "0"), ("1", "1", "0"), ("0.1", "0.5", "37")]
    thetas = ["0", "30", "75", "89.99"]
    dists = [("std", g) for g in GAMMAS] + [("ggx", None), ("beckmann", None)]
    for kind, g in dists:
        for sx, sy, phi in rough:
            for th in thetas:
                dist = Dist(kind, sx, sy, g)
                vd = direction(th, phi)
                v = unit(vd)
                n = [mpf(0), mpf(0), mpf(1)]
                lam = dist.lam(v)
                # The heavy tail near γ = 3/2 defeats the quadrature; compare elsewhere.
                if check and th != "0" and (kind != "std" or dist.gamma >= mpf("1.55")):
                    lq = dist.lam_quad(v)
                    if lam > 0 and lq != lam:
                        compared += 1
                        worst = max(worst, abs(lq - lam) / lam)
                rows.append(row("ndf", kind, sx, sy, g or ("inf" if kind == "beckmann" else "2"),
                                i=vd, angles=(th, phi, "", ""),
                                D=dist.d(v), lambda_i=lam, G1_i=dist.g1(v, n)))
    if check:
        print(f"max rel |Λ(closed form) − Λ(quad)| over {compared} ndf rows: {mp.nstr(worst, 3)}",
              file=sys.stderr)
    return rows


def fresnel_rows(check):
    rows, worst = [], 0
    for n in ["1", "1.0001", "1.06", "1.5", "2.2645", "3"]:
        for c in ["1", "0.7", "0.2", "0.01", "1e-6", "0"]:
            cm = dbl(c)
            fv = fresnel(cm, n)
            if check and n != "1" and 0 < cm:
                fs = fresnel_snell(cm, n)
                worst = max(worst, abs(fs - fv) / fv)
            # The cosine c rides in the ix column.
            rows.append(row("fresnel", ni=n, i=[float(c), "", ""], F=fv))
    if check:
        print(f"max rel |F(CT form) − F(Snell)|: {mp.nstr(worst, 3)}", file=sys.stderr)
    return rows


PAIRS = [  # (θi, φi, θo, φo)
    ("0", "0", "0", "0"), ("30", "0", "45", "180"), ("10", "0", "60", "90"),
    ("60", "0", "60", "180"), ("80", "0", "75", "135"), ("89.99", "0", "89.99", "180"),
    ("45", "0", "20", "0"), ("85", "0", "10", "200"),
]


def ct_rows():
    rows = []
    models = [  # (dist kind, sx, sy, gamma, ni, rho, ks, smith)
        ("std", "0.3", "0.3", "1.6027", "1.5", "0.1", "1", "separable"),
        ("std", "0.0904", "0.0904", "1.500001", "2.2645", "0", "0.7", "separable"),
        ("std", "0.057", "0.057", "49.99", "1.0001", "0.05", "3", "separable"),
        ("std", "0.1", "0.5", "3.7", "3", "0.2", "1.3", "separable"),
        ("std", "0.2", "0.2", "1e5", "1.5", "0", "1", "correlated"),
        ("ggx", "0.5", "0.5", None, "1", "0.3", "2", "separable"),
        ("beckmann", "0.15", "0.15", None, "1.5", "0.1", "1", "separable"),
        ("beckmann", "0.6", "0.2", None, "2", "0", "1", "correlated"),
    ]
    for kind, sx, sy, g, ni, rho, ks, smith in models:
        dist = Dist(kind, sx, sy, g)
        for ti, pi_, to, po in PAIRS:
            idd, odd = direction(ti, pi_), direction(to, po)
            i, o = unit(idd), unit(odd)
            h = half(i, o)
            li, lo = dist.lam(i), dist.lam(o)
            g1i, g1o = dist.g1(i, h), dist.g1(o, h)
            if dot(i, h) <= 0 or dot(o, h) <= 0:
                gg = mpf(0)
            elif smith == "separable":
                gg = 1 / ((1 + li) * (1 + lo))
            else:
                gg = 1 / (1 + li + lo)
            ff = fresnel(dot(i, h), ni)
            dh = dist.d(h)
            f = dbl(rho) / mp.pi + dbl(ks) * ff * dh * gg / (4 * i[2] * o[2])
            gam = g or ("inf" if kind == "beckmann" else "2")
            rows.append(row("ct", kind, sx, sy, gam, smith, ni, rho, ks, i=idd, o=odd,
                            angles=(ti, pi_, to, po), D=dh, lambda_i=li, lambda_o=lo,
                            G1_i=g1i, G1_o=g1o, G=gg, F=ff, f=f))
    return rows


def low_rows():
    rows = []
    models = [  # (ni, rho, A, B, C)
        ("1.5", "0.1", "20", "300", "0.6"),
        ("2.2645", "0", "100", "1e5", "2"),
        ("1.0001", "0.05", "1", "0", "1.9"),
        ("3", "0.2", "7.5", "50", "0"),
        ("1", "0.3", "3", "1e5", "1.9"),
    ]
    for ni, rho, a, b, c in models:
        for ti, pi_, to, po in PAIRS:
            idd, odd = direction(ti, pi_), direction(to, po)
            i, o = unit(idd), unit(odd)
            h = half(i, o)
            ff = fresnel(dot(i, h), ni)
            s = (1 + dbl(b) * (1 - h[2])) ** (-dbl(c))
            gt = g_ts(i, o, h)
            f = dbl(rho) / mp.pi + ff * dbl(a) * s * gt / (mp.pi * i[2] * o[2])
            rows.append(row("low", "", "", "", "", "", ni, rho, a, b, c, i=idd, o=odd,
                            angles=(ti, pi_, to, po), G=gt, F=ff, S=s, f=f))
    return rows


def main():
    args = [a for a in sys.argv[1:] if a != "--check"]
    check = "--check" in sys.argv
    path = args[0] if args else "tests/data/brdf_golden.csv"
    rows = ndf_rows(check) + fresnel_rows(check) + ct_rows() + low_rows()
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("# Golden values for tests/brdf_golden.rs, written by tools/golden/gen_brdf_golden.py\n")
        fh.write("# (mpmath, 40 digits; Λ with 120 working digits). Do not edit by hand.\n")
        fh.write(HEADER + "\n")
        for r in rows:
            fh.write(r + "\n")
    print(f"wrote {len(rows)} rows to {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
