"""Checks binary STL files with the Manifold library and trimesh.

Usage: python check_stl.py FILE.stl...  Each file must load into
manifold3d.Manifold without error status (a valid manifold), and trimesh
must call it watertight, consistently wound, with positive volume. Exits 1
on the first failure, naming the file and what failed.
"""

import sys

import manifold3d
import numpy as np
import trimesh


def check(path):
    mesh = trimesh.load(path, file_type="stl", process=True)
    if not mesh.is_watertight:
        return "trimesh: not watertight"
    if not mesh.is_winding_consistent:
        return "trimesh: inconsistent winding"
    if not mesh.volume > 0:
        return f"trimesh: volume {mesh.volume}"
    verts = np.asarray(mesh.vertices, dtype=np.float32)
    tris = np.asarray(mesh.faces, dtype=np.uint32)
    solid = manifold3d.Manifold(manifold3d.Mesh(vert_properties=verts, tri_verts=tris))
    status = solid.status()
    if status != manifold3d.Error.NoError:
        return f"manifold3d: {status}"
    if solid.num_tri() == 0:
        return "manifold3d: empty"
    return None


def main():
    failed = False
    for path in sys.argv[1:]:
        err = check(path)
        print(f"{path}: {err or 'valid manifold, watertight'}")
        failed |= err is not None
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
