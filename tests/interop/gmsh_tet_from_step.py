"""Tetrahedral volume mesh of a STEP file with gmsh, written as MSH 2.2 ASCII for montedoro_exchange::fem::read_msh_tets.

Usage: gmsh_tet_from_step.py IN.step OUT.msh SIZE [--order 2]

Geometry.OCCTargetUnit is set to "M" before the import: gmsh otherwise reads STEP lengths as millimetres and
scales them (see docs/interop.md). SIZE is the target element size in metres. Prints a JSON line with the counts
of nodes, tetrahedra and the gmsh volume of the imported shapes.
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
        tets = sum(len(t) for t in gmsh.model.mesh.getElementsByType(tet_type)[0:1])
        nodes = len(gmsh.model.mesh.getNodes()[0])
        print(json.dumps({"volumes": len(vols), "volume": volume, "nodes": nodes, "tets": tets}))
    finally:
        gmsh.finalize()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
