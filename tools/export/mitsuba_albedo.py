"""The directional albedo of one BSDF of a facetfit Mitsuba 3 export, by Mitsuba's own BSDF.eval.

usage: mitsuba_albedo.py EXPORT.xml NAME N NT NP

Prints a JSON list of N + 1 RGB triples: a(mu) = integral of f(i, o) i_z over the hemisphere of
light directions i, at the view o = (sqrt(1 - mu^2), 0, mu) for mu = k/N, k = 0..N. The rule is
the midpoint rule of tests/export_render_mitsuba.rs: NT steps in theta_i over [0, pi/2], NP in
phi_i over [0, pi] (doubled, the integrand being symmetric about the view's plane), weight
sin(theta_i). With facetfit's albedo by the same rule at the same nodes, the difference is the
two BSDFs' difference alone: the rule's own error is common to both.

Mitsuba's BSDF.eval(ctx, si, wo) returns f(si.wi, wo)·cos(theta_wo); with si.wi the view and
wo the light direction that is the integrand f·i_z itself.
"""
import json
import math
import sys
import xml.etree.ElementTree as ET

import mitsuba as mi

mi.set_variant("scalar_rgb")


def load_bsdf(path, name):
    root = ET.parse(path).getroot()
    for elem in root.findall("bsdf"):
        if elem.get("id") == name:
            elem.set("version", root.get("version", "3.0.0"))
            return mi.load_string(ET.tostring(elem, encoding="unicode"))
    sys.exit(f"{path} has no bsdf with id {name!r}")


def main():
    xml, name, n, nt, np_ = sys.argv[1:]
    n, nt, np_ = int(n), int(nt), int(np_)
    bsdf = load_bsdf(xml, name)
    dt, dp = 0.5 * math.pi / nt, math.pi / np_
    lights = []
    for a in range(nt):
        t = (a + 0.5) * dt
        st, ct = math.sin(t), math.cos(t)
        for b in range(np_):
            p = (b + 0.5) * dp
            lights.append((mi.Vector3f(st * math.cos(p), st * math.sin(p), ct), st))
    ctx = mi.BSDFContext()
    si = mi.SurfaceInteraction3f()
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    si.n = mi.Normal3f(0, 0, 1)
    out = []
    for k in range(n + 1):
        mu = k / n
        si.wi = mi.Vector3f(math.sqrt(max(0.0, 1.0 - mu * mu)), 0.0, mu)
        s = [0.0, 0.0, 0.0]
        for wo, st in lights:
            v = bsdf.eval(ctx, si, wo)
            s[0] += float(v[0]) * st
            s[1] += float(v[1]) * st
            s[2] += float(v[2]) * st
        out.append([2.0 * x * dt * dp for x in s])
    print(json.dumps(out))


if __name__ == "__main__":
    main()
