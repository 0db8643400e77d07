"""Writes the fixture's meshes: a box per link as ASCII STL and as COLLADA (DAE).

Run from this folder (``python make_meshes.py``); the files are committed.
"""

from pathlib import Path

# (link, half extents in m, centre in the link frame in m)
BOXES = {
    "base_link": ((0.08, 0.08, 0.15), (0.0, 0.0, 0.15)),
    "link_1": ((0.06, 0.06, 0.05), (0.0, 0.0, 0.0)),
    "link_2": ((0.04, 0.04, 0.125), (0.0, 0.0, 0.125)),
    "link_3": ((0.05, 0.04, 0.04), (0.05, 0.0, 0.03)),
    "link_4": ((0.09, 0.03, 0.03), (0.09, 0.0, 0.0)),
    "link_5": ((0.03, 0.03, 0.03), (0.0, 0.0, 0.0)),
    "link_6": ((0.01, 0.02, 0.02), (0.0, 0.0, 0.0)),
}
FACES = [  # corner indices (x, y, z bits) of the 12 triangles, counter-clockwise seen from outside
    (0, 3, 2), (0, 1, 3), (4, 7, 5), (4, 6, 7), (0, 5, 1), (0, 4, 5),
    (2, 7, 6), (2, 3, 7), (0, 6, 4), (0, 2, 6), (1, 7, 3), (1, 5, 7),
]  # fmt: skip


def corners(half, centre):
    return [
        tuple(c + (h if (i >> (2 - k)) & 1 else -h) for k, (c, h) in enumerate(zip(centre, half)))
        for i in range(8)
    ]


def stl(name, pts):
    lines = [f"solid {name}"]
    for a, b, c in FACES:
        lines += ["  facet normal 0 0 0", "    outer loop"]
        lines += [f"      vertex {x:.6g} {y:.6g} {z:.6g}" for x, y, z in (pts[a], pts[b], pts[c])]
        lines += ["    endloop", "  endfacet"]
    return "\n".join(lines + [f"endsolid {name}", ""])


def dae(name, pts):
    positions = " ".join(f"{v:.6g}" for p in pts for v in p)
    triangles = " ".join(str(i) for f in FACES for i in f)
    return f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="{name}-mesh" name="{name}">
      <mesh>
        <source id="{name}-positions">
          <float_array id="{name}-positions-array" count="24">{positions}</float_array>
          <technique_common>
            <accessor source="#{name}-positions-array" count="8" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/>
              <param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="{name}-vertices">
          <input semantic="POSITION" source="#{name}-positions"/>
        </vertices>
        <triangles count="12">
          <input semantic="VERTEX" source="#{name}-vertices" offset="0"/><p>{triangles}</p>
        </triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene">
      <node id="{name}" name="{name}"><instance_geometry url="#{name}-mesh"/></node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"""


if __name__ == "__main__":
    meshes = Path("wd6_support/meshes")
    for link, (half, centre) in BOXES.items():
        pts = corners(half, centre)
        (meshes / "collision" / f"{link}.stl").write_text(stl(link, pts))
        (meshes / "visual" / f"{link}.stl").write_text(stl(link, pts))
    # base_link's visual is a DAE (as many support packages publish them).
    (meshes / "visual" / "base_link.stl").unlink()
    (meshes / "visual" / "base_link.dae").write_text(dae("base_link", corners(*BOXES["base_link"])))
