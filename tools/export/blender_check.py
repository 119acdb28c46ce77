"""Run a facetfit Blender export inside Blender's Python module (PyPI `bpy`) and print, as JSON,
each material's Principled BSDF node values.

usage: blender_check.py EXPORT.py
"""
import json
import runpy
import sys

import bpy

runpy.run_path(sys.argv[1])
out = {}
for m in bpy.data.materials:
    if not m.use_nodes:
        continue
    node = next((n for n in m.node_tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled"), None)
    if node is None:
        continue
    value = lambda name: node.inputs[name].default_value
    output = next(n for n in m.node_tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    out[m.name] = {
        "base_color": list(value("Base Color")),
        "metallic": value("Metallic"),
        "roughness": value("Roughness"),
        "ior": value("IOR"),
        "specular_tint": list(value("Specular Tint")),
        "distribution": node.distribution,
        "to_surface": any(
            l.from_node == node and l.to_node == output and l.to_socket.name == "Surface"
            for l in m.node_tree.links
        ),
    }
print(json.dumps({"blender": bpy.app.version_string, "materials": out}))
