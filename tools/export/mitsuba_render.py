"""Render one BSDF of a facetfit Mitsuba 3 export on facetfit's sphere scene and write the
linear RGB image as text.

usage: mitsuba_render.py EXPORT.xml NAME SIZE SPP SEED RADIANCE FRAME_HALF OUT.txt
       mitsuba_render.py - - SIZE SPP SEED RADIANCE FRAME_HALF OUT.txt

The scene is facetfit's (docs/rendering.md, Scene): a sphere of radius 1 at the origin seen by
an orthographic camera looking down -z, whose SIZE x SIZE pixels span
[-FRAME_HALF, FRAME_HALF] in x (left to right) and in y (top to bottom: row 0 is y = +FRAME_HALF),
under a `constant` emitter of radiance RADIANCE in every channel. Mitsuba's orthographic sensor
sees [-1, 1]^2 of its local xy-plane, so its to_world is look_at (camera on +z, up +y, which
puts +x on the image's right) after a scale of FRAME_HALF in x and y. The `direct` integrator
(one bounce, emitter and BSDF samples combined by MIS) is the whole light transport of a convex
object under a distant light; a `box` reconstruction filter makes each pixel the mean of the
samples that fall inside it, as facetfit's pixels are. A ray that misses the sphere sees the
emitter, not facetfit's background grey, so only pixels wholly on the sphere compare.

With `-` for the export the sphere is black (a `diffuse` of reflectance 0): each pixel is then
RADIANCE times the fraction of its samples that miss the sphere, which checks the framing
against the exact coverage of each silhouette pixel.

OUT.txt has SIZE*SIZE lines `r g b`, row-major from the top row.
"""
import sys
import xml.etree.ElementTree as ET

import mitsuba as mi

mi.set_variant("scalar_rgb")


def load_bsdf(path, name):
    # the whole document must load as Mitsuba reads a scene file
    mi.load_file(path)
    root = ET.parse(path).getroot()
    for elem in root.findall("bsdf"):
        if elem.get("id") == name:
            elem.set("version", root.get("version", "3.0.0"))
            return mi.load_string(ET.tostring(elem, encoding="unicode"))
    sys.exit(f"{path} has no bsdf with id {name!r}")


def main():
    xml, name, size, spp, seed, radiance, half, out = sys.argv[1:]
    size, spp, seed = int(size), int(spp), int(seed)
    radiance, half = float(radiance), float(half)
    if xml == "-":
        bsdf = mi.load_dict({"type": "diffuse", "reflectance": {"type": "rgb", "value": [0, 0, 0]}})
    else:
        bsdf = load_bsdf(xml, name)
    t = mi.ScalarTransform4f()
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "direct"},
        "sensor": {
            "type": "orthographic",
            "to_world": t.look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0])
            @ t.scale([half, half, 1]),
            "sampler": {"type": "independent", "sample_count": spp, "seed": seed},
            "film": {
                "type": "hdrfilm",
                "width": size,
                "height": size,
                "pixel_format": "rgb",
                "rfilter": {"type": "box"},
            },
        },
        "sphere": {"type": "sphere", "radius": 1.0, "bsdf": bsdf},
        "light": {"type": "constant", "radiance": {"type": "rgb", "value": [radiance] * 3}},
    })
    img = mi.render(scene, seed=seed)
    assert tuple(img.shape) == (size, size, 3), img.shape
    v = [float(x) for x in img.array]
    with open(out, "w") as f:
        for p in range(size * size):
            f.write(f"{v[3 * p]!r} {v[3 * p + 1]!r} {v[3 * p + 2]!r}\n")


if __name__ == "__main__":
    main()
