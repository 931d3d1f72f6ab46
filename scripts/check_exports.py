#!/usr/bin/env python3
"""Reads oramg's exports with readers from another ecosystem (trimesh for
PLY, STL, OBJ and GLB; ezdxf for DXF; laspy for LAS) and compares vertex
and triangle counts and coordinates with the reference PLY read by trimesh.

Usage: check_exports.py DIR   (DIR holds the files scripts/check_exports.sh
writes: sphere.{ply,stl,obj,dxf,glb}, sphere-donut.ply, demo.ply, demo.las)
"""
import sys
from pathlib import Path

import ezdxf
import laspy
import numpy as np
import trimesh

d = Path(sys.argv[1])
failures = []
passed = []


def check(what, ok, detail=""):
    (passed if ok else failures).append(what)
    print(f"{'ok  ' if ok else 'FAIL'} {what}{': ' + detail if detail else ''}")


def corners_sorted(vertices, faces):
    """Each triangle's nine coordinates, triangles sorted: order-free."""
    c = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)].reshape(-1, 9)
    return c[np.lexsort(c.T[::-1])]


ref = trimesh.load(d / "sphere.ply", process=False)
ref_corners = corners_sorted(ref.vertices, ref.faces)
n_tri = len(ref.faces)
check("PLY (trimesh): sphere has triangles", n_tri > 100000, f"{len(ref.vertices)} vertices, {n_tri} triangles")

stl = trimesh.load(d / "sphere.stl", process=False)
check("STL (trimesh): triangle count", len(stl.faces) == n_tri, f"{len(stl.faces)}")
check("STL (trimesh): corners", np.array_equal(corners_sorted(stl.vertices, stl.faces), ref_corners))

obj = trimesh.load(d / "sphere.obj", process=False, force="mesh")
check("OBJ (trimesh): triangle count", len(obj.faces) == n_tri, f"{len(obj.faces)}")
check("OBJ (trimesh): corners", np.allclose(corners_sorted(obj.vertices, obj.faces), ref_corners, rtol=0, atol=1e-7))

glb = trimesh.load(d / "sphere.glb", process=False, force="mesh")
# The node turns Z up into glTF's Y up: (x, y, z) -> (x, z, -y); undo it.
v = np.asarray(glb.vertices, dtype=np.float64)
zup = np.column_stack([v[:, 0], -v[:, 2], v[:, 1]])
check("GLB (trimesh): triangle count", len(glb.faces) == n_tri, f"{len(glb.faces)}")
check("GLB (trimesh): corners", np.allclose(corners_sorted(zup, glb.faces), ref_corners, rtol=0, atol=1e-6))

doc = ezdxf.readfile(d / "sphere.dxf")
faces = doc.modelspace().query("3DFACE")
pts = np.array([[f.dxf.vtx0, f.dxf.vtx1, f.dxf.vtx2] for f in faces], dtype=np.float64)
check("DXF (ezdxf): 3DFACE count", len(pts) == n_tri, f"{len(pts)}")
dxf_corners = pts.reshape(-1, 9)
dxf_corners = dxf_corners[np.lexsort(dxf_corners.T[::-1])]
check("DXF (ezdxf): corners", np.allclose(dxf_corners, ref_corners, rtol=0, atol=1e-7))
layers = {f.dxf.layer for f in faces}
check("DXF (ezdxf): layers MESH and SEAM", layers == {"MESH", "SEAM"}, str(sorted(layers)))

col = trimesh.load(d / "sphere-donut.ply", process=False)
colors = np.asarray(col.visual.vertex_colors)[:, :3]
distinct = {tuple(c) for c in colors}
check("PLY colours (trimesh): six donut colours", len(distinct) == 6, str(len(distinct)))
check("PLY colours (trimesh): same vertices", np.array_equal(np.asarray(col.vertices), np.asarray(ref.vertices)))

demo = trimesh.load(d / "demo.ply", process=False)
las = laspy.read(d / "demo.las")
check("LAS (laspy): version 1.4, format 6", (las.header.version.major, las.header.version.minor) == (1, 4) and las.header.point_format.id == 6,
      f"{las.header.version} / {las.header.point_format.id}")
check("LAS (laspy): point count = demo vertices", len(las.points) == len(demo.vertices), f"{len(las.points)}")
xyz = np.column_stack([las.x, las.y, las.z])
err = np.abs(xyz - np.asarray(demo.vertices, dtype=np.float64)).max()
check("LAS (laspy): coordinates within 10 µm", err <= 1e-5, f"max {err:.2e} m")
names = list(las.point_format.extra_dimension_names)
check("LAS (laspy): extra bytes donut, beam, column", names == ["donut", "beam", "column"], str(names))
check("LAS (laspy): six donuts", sorted(set(np.asarray(las["donut"]).tolist())) == [0, 1, 2, 3, 4, 5])
# trimesh keeps the PLY's own vertex properties in its raw element data.
raw = demo.metadata.get("_ply_raw", {}).get("vertex", {}).get("data")
has_refl = raw is not None and "reflectivity" in raw.dtype.names
check("PLY (trimesh): demo reflectivity property", has_refl)
if has_refl:
    check("LAS (laspy): intensity = PLY reflectivity", np.array_equal(np.asarray(las.intensity), np.asarray(raw["reflectivity"])))

print(f"{len(passed)} passed, {len(failures)} failed")
sys.exit(1 if failures else 0)
