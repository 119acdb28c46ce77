"""Evaluate the BSDFs of a facetfit Mitsuba 3 export at given direction pairs and compare them
with facetfit's values.

usage: mitsuba_eval.py EXPORT.xml PAIRS.txt NAME=VALUES.txt ...

PAIRS.txt has one pair per line, `ix iy iz ox oy oz` in the local frame (n = +z, both
directions away from the surface); VALUES.txt has facetfit's RGB f(i, o) in sr^-1 per line, in
the same order. Prints one JSON object: per name, the largest relative difference over every
pair and channel, where it occurs, and the number of pairs.

Mitsuba's BSDF.eval returns f(i, o)·cos(theta_o) (the foreshortening of the outgoing
direction), so the value is divided by o_z before the comparison.
"""
import json
import sys
import xml.etree.ElementTree as ET

import mitsuba as mi

mi.set_variant("scalar_rgb")


def load_bsdfs(path):
    # the whole document must load as Mitsuba reads a scene file
    mi.load_file(path)
    root = ET.parse(path).getroot()
    out = {}
    for elem in root.findall("bsdf"):
        elem.set("version", root.get("version", "3.0.0"))
        out[elem.get("id")] = mi.load_string(ET.tostring(elem, encoding="unicode"))
    return out


def main():
    xml, pairs_path, *specs = sys.argv[1:]
    bsdfs = load_bsdfs(xml)
    pairs = [tuple(map(float, l.split())) for l in open(pairs_path) if l.strip()]
    ctx = mi.BSDFContext()
    si = mi.SurfaceInteraction3f()
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    si.n = mi.Normal3f(0, 0, 1)
    report = {}
    for spec in specs:
        name, values_path = spec.split("=", 1)
        bsdf = bsdfs[name]
        values = [tuple(map(float, l.split())) for l in open(values_path) if l.strip()]
        assert len(values) == len(pairs), (name, len(values), len(pairs))
        worst, at = 0.0, None
        for (ix, iy, iz, ox, oy, oz), want in zip(pairs, values):
            si.wi = mi.Vector3f(ix, iy, iz)
            got = bsdf.eval(ctx, si, mi.Vector3f(ox, oy, oz))
            for c in range(3):
                g = float(got[c]) / oz
                rel = abs(g - want[c]) / abs(want[c])
                if not rel <= worst:  # NaN counts as the worst
                    worst = rel if rel == rel else float("inf")
                    at = {"i": [ix, iy, iz], "o": [ox, oy, oz], "channel": c,
                          "mitsuba": g, "facetfit": want[c]}
        report[name] = {"max_rel": worst, "at": at, "pairs": len(pairs)}
    print(json.dumps(report))


if __name__ == "__main__":
    main()
