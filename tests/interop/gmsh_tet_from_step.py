"""Tetrahedral volume mesh of a STEP file with gmsh, written as MSH 2.2 ASCII for montedoro_exchange::fem::read_msh_tets.

Usage: gmsh_tet_from_step.py IN.step OUT.msh SIZE [--order 2]

Geometry.OCCTargetUnit is set to "M" before the import: gmsh otherwise reads STEP lengths as millimetres and
scales them (see docs/interop.md). SIZE is the target element size in metres. Prints a JSON line with the counts
of nodes, tetrahedra, the gmsh volume of the imported shapes and the summed volume of the tetrahedra. A STEP
without a solid (a shell only) is an error: gmsh would write a mesh without tetrahedra. One thread, so the mesh is
the same on every run.
"""

import json
import sys

import gmsh


def main(argv):
    if len(argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    src, dst, size = argv[1], argv[2], float(argv[3])
    order = int(argv[argv.index("--order") + 1]) if "--order" in argv else 1
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setString("Geometry.OCCTargetUnit", "M")
        gmsh.model.occ.importShapes(src)
        gmsh.model.occ.synchronize()
        vols = gmsh.model.getEntities(3)
        if not vols:
            print(f"{src}: no solid in the STEP file (shell only), nothing to fill with tetrahedra", file=sys.stderr)
            return 1
        gmsh.option.setNumber("General.NumThreads", 1)
        volume = sum(gmsh.model.occ.getMass(3, tag) for _, tag in vols)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.option.setNumber("Mesh.MeshSizeMin", size / 4)
        gmsh.model.mesh.generate(3)
        if order > 1:
            gmsh.model.mesh.setOrder(order)
        gmsh.option.setNumber("Mesh.MshFileVersion", 2.2)
        gmsh.option.setNumber("Mesh.Binary", 0)
        gmsh.option.setNumber("Mesh.SaveAll", 1)
        gmsh.write(dst)
        tet_type = 4 if order == 1 else 11
        tags, conn = gmsh.model.mesh.getElementsByType(tet_type)[0:2]
        node_tags, xyz, _ = gmsh.model.mesh.getNodes()
        index = {int(t): i for i, t in enumerate(node_tags)}
        stride = len(conn) // max(len(tags), 1)
        tet_volume = 0.0
        for k in range(len(tags)):
            p = [xyz[3 * index[int(conn[stride * k + j])]:3 * index[int(conn[stride * k + j])] + 3] for j in range(4)]
            a = [p[1][i] - p[0][i] for i in range(3)]
            b = [p[2][i] - p[0][i] for i in range(3)]
            c = [p[3][i] - p[0][i] for i in range(3)]
            det = (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                   + a[2] * (b[0] * c[1] - b[1] * c[0]))
            tet_volume += abs(det) / 6.0
        print(json.dumps({"volumes": len(vols), "volume": volume, "nodes": len(node_tags), "tets": len(tags),
                          "tet_volume": tet_volume}))
    finally:
        gmsh.finalize()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
