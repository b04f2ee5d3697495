"""Imports Sylva .glb files into Blender (the `bpy` module, headless) and
prints what Blender made of each as one JSON line, for the Rust tests to
assert on:

  {"file", "materials": {NAME: {"images": [[w, h], ...], "base_color_image",
   "normal_map", "alpha_from_image", "blend_method"}},
   "uv_meshes": [...], "meshes": [...], "armatures": N, "bones": N,
   "actions": [{"name", "frames": [start, end]}], "fps": F,
   "vertices": {MESH: N}, "bounds": {MESH: [[x, y, z], [x, y, z]]}}

`bones`: the bones of every armature together; `bounds`: each mesh's
vertices in the scene's frame at rest (its object's transform applied, so
quantized positions come back in model units).

`alpha_from_image`: the Principled BSDF's Alpha input is reached, walking
the node links upstream (through the math nodes Blender 5 builds for glTF's
MASK mode), from an Image Texture node's Alpha output.
`base_color_image`: the same walk from Base Color reaches an Image Texture.
`normal_map`: the BSDF's Normal input comes from a Normal Map node fed by an
Image Texture.

Usage: python check_gltf_blender.py FILE.glb...   (exit 1: an import failed)
"""

import json
import sys

import bpy


def upstream_sockets(socket, seen=None):
    """Every output socket that feeds `socket`, directly or through nodes."""
    seen = set() if seen is None else seen
    for link in socket.links:
        out = link.from_socket
        key = (link.from_node.name, out.identifier)
        if key in seen:
            continue
        seen.add(key)
        yield out
        for inp in link.from_node.inputs:
            yield from upstream_sockets(inp, seen)


def from_image(socket, output_name):
    """Whether `socket` is fed by an Image Texture node's `output_name` output."""
    return any(
        s.node.type == "TEX_IMAGE" and s.name == output_name and s.node.image is not None
        for s in upstream_sockets(socket)
    )


def material_report(mat):
    nodes = mat.node_tree.nodes if mat.use_nodes and mat.node_tree else []
    images = [
        list(n.image.size)
        for n in nodes
        if n.type == "TEX_IMAGE" and n.image is not None
    ]
    bsdf = next((n for n in nodes if n.type == "BSDF_PRINCIPLED"), None)
    report = {
        "images": images,
        "base_color_image": False,
        "normal_map": False,
        "alpha_from_image": False,
        "blend_method": getattr(mat, "blend_method", None),
    }
    if bsdf is not None:
        report["base_color_image"] = from_image(bsdf.inputs["Base Color"], "Color")
        report["alpha_from_image"] = from_image(bsdf.inputs["Alpha"], "Alpha")
        normal = bsdf.inputs["Normal"]
        report["normal_map"] = any(
            link.from_node.type == "NORMAL_MAP"
            and from_image(link.from_node.inputs["Color"], "Color")
            for link in normal.links
        )
    return report


def world_bounds(obj):
    """The smallest and largest corner of `obj`'s vertices in world space."""
    m = obj.matrix_world
    points = [m @ v.co for v in obj.data.vertices]
    if not points:
        return None
    return [
        [min(p[k] for p in points) for k in range(3)],
        [max(p[k] for p in points) for k in range(3)],
    ]


def check(path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=path)
    scene = bpy.context.scene
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    return {
        "file": path,
        "materials": {m.name: material_report(m) for m in bpy.data.materials},
        "meshes": sorted(o.name for o in meshes),
        "uv_meshes": sorted(o.name for o in meshes if len(o.data.uv_layers) > 0),
        "armatures": len(armatures),
        "bones": sum(len(a.data.bones) for a in armatures),
        "vertices": {o.name: len(o.data.vertices) for o in meshes},
        "bounds": {o.name: world_bounds(o) for o in meshes},
        "actions": [
            {"name": a.name, "frames": list(a.frame_range)} for a in bpy.data.actions
        ],
        "fps": scene.render.fps / scene.render.fps_base,
    }


def main():
    files = sys.argv[1:]
    if not files:
        print("usage: check_gltf_blender.py FILE.glb...", file=sys.stderr)
        sys.exit(2)
    failed = False
    for path in files:
        try:
            print(json.dumps(check(path)), flush=True)
        except Exception as e:  # an import error: say which file
            print(json.dumps({"file": path, "error": repr(e)}), flush=True)
            failed = True
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
