"""Open CASCADE (cadquery-ocp) and gmsh read the STEP AP214 files of montedoro-exchange as intended.

The `step_demo` example writes a closed box of bicubic patches, a closed cylinder of rational quadratic patches, an
open bicubic patch set and a two-object file, and prints our numbers (volumes, areas, S(u, v) samples) as JSON.
Checks: the shape is valid (BRepCheck_Analyzer), every face is a B-spline surface, OCC's S(u, v) agrees with ours
to 1e-9 of the bounding-box diagonal, closed models are solids of our volume, open ones are shells of our area,
and gmsh meshes every face (and the volume of closed models). Units: xstep.cascade.unit = M, OCCTargetUnit = M.
"""

import json
import math
import subprocess
import time
from pathlib import Path

import pytest

OCP = pytest.importorskip("OCP")
from OCP.BRep import BRep_Tool  # noqa: E402
from OCP.BRepAdaptor import BRepAdaptor_Surface  # noqa: E402
from OCP.BRepCheck import BRepCheck_Analyzer  # noqa: E402
from OCP.BRepGProp import BRepGProp  # noqa: E402
from OCP.GeomAbs import GeomAbs_BSplineSurface  # noqa: E402
from OCP.GProp import GProp_GProps  # noqa: E402
from OCP.IFSelect import IFSelect_RetDone  # noqa: E402
from OCP.Interface import Interface_Static  # noqa: E402
from OCP.STEPControl import STEPControl_Reader  # noqa: E402
from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID  # noqa: E402
from OCP.TopExp import TopExp_Explorer  # noqa: E402
from OCP.TopoDS import TopoDS  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("step")
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "montedoro-exchange", "--example", "step_demo", "--",
           str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=True)
    return {Path(f["path"]).name: f for f in json.loads(res.stdout)["files"]}


def read_step(path):
    reader = STEPControl_Reader()
    # Only effective after the first reader exists (see docs/interop.md).
    Interface_Static.SetCVal_s("xstep.cascade.unit", "M")
    t = time.perf_counter()
    assert reader.ReadFile(str(path)) == IFSelect_RetDone
    reader.TransferRoots()
    shape = reader.OneShape()
    secs = time.perf_counter() - t
    print(f"OCC read {path.name}: {secs * 1000:.1f} ms, {reader.NbShapes()} shapes")
    return shape, reader.NbShapes()


def faces_of(shape):
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    out = []
    while exp.More():
        out.append(TopoDS.Face(exp.Current()))
        exp.Next()
    return out


def count(shape, kind):
    exp = TopExp_Explorer(shape, kind)
    n = 0
    while exp.More():
        n += 1
        exp.Next()
    return n


def diag(obj):
    lo, hi = obj["control_bbox"]
    return math.dist(lo, hi)


def check_samples(faces, objects):
    """Every one of our surfaces matches one OCC face at all its samples to 1e-9 of the diagonal."""
    surfs = [BRep_Tool.Surface_s(f) for f in faces]
    used = set()
    for obj in objects:
        tol = 1e-9 * diag(obj)
        for s in obj["surfaces"]:
            best = None
            for k, g in enumerate(surfs):
                if k in used:
                    continue
                err = 0.0
                for u, v, x, y, z in s["samples"]:
                    p = g.Value(u, v)
                    err = max(err, math.dist((p.X(), p.Y(), p.Z()), (x, y, z)))
                    if err > tol:
                        break
                if err <= tol and (best is None or err < best[1]):
                    best = (k, err)
            assert best is not None, f"no OCC face reproduces a surface of {obj['name']} to {tol:.2e}"
            used.add(best[0])
    assert len(used) == len(faces)


def props(shape, volume):
    g = GProp_GProps()
    if volume:
        BRepGProp.VolumeProperties_s(shape, g)
    else:
        BRepGProp.SurfaceProperties_s(shape, g)
    return g.Mass()


@pytest.mark.parametrize("name", ["box.step", "cylinder.step", "open.step", "two.step"])
def test_occ_reads_valid_bspline_faces(demo, name):
    f = demo[name]
    shape, nroots = read_step(Path(f["path"]))
    assert nroots == len(f["objects"]), "one root shape per product"
    assert BRepCheck_Analyzer(shape).IsValid()
    faces = faces_of(shape)
    assert len(faces) == sum(o["faces"] for o in f["objects"])
    for face in faces:
        assert BRepAdaptor_Surface(face).GetType() == GeomAbs_BSplineSurface
    check_samples(faces, f["objects"])
    solids = [o for o in f["objects"] if o["solid"]]
    assert count(shape, TopAbs_SOLID) == len(solids)
    if solids:
        ours = sum(o["volume"] for o in solids)
        occ = props(shape, True)
        assert occ == pytest.approx(ours, rel=1e-6), (occ, ours)
    else:
        assert count(shape, TopAbs_SHELL) == len(f["objects"])
    area = sum(o["area"] for o in f["objects"])
    assert props(shape, False) == pytest.approx(area, rel=1e-6)


def test_expected_volumes(demo):
    box = demo["box.step"]["objects"][0]
    cyl = demo["cylinder.step"]["objects"][0]
    assert box["volume"] == pytest.approx(1.0, rel=1e-12)
    assert cyl["volume"] == pytest.approx(math.pi * 0.3**2 * 2.0, rel=1e-10)
    assert not demo["open.step"]["objects"][0]["solid"]


@pytest.mark.parametrize("name", ["box.step", "cylinder.step", "open.step", "two.step"])
def test_gmsh_meshes_every_face_and_volume(demo, name):
    gmsh = pytest.importorskip("gmsh")
    f = demo[name]
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setString("Geometry.OCCTargetUnit", "M")
        gmsh.model.occ.importShapes(f["path"])
        gmsh.model.occ.synchronize()
        surfaces = gmsh.model.getEntities(2)
        volumes = gmsh.model.getEntities(3)
        assert len(surfaces) == sum(o["faces"] for o in f["objects"])
        assert len(volumes) == sum(1 for o in f["objects"] if o["solid"])
        # Bounding box in metres (the unit pitfall would make it 1000x larger).
        lo = [min(o["control_bbox"][0][k] for o in f["objects"]) for k in range(3)]
        hi = [max(o["control_bbox"][1][k] for o in f["objects"]) for k in range(3)]
        bb = gmsh.model.getBoundingBox(-1, -1)
        assert math.dist(bb[3:], bb[:3]) <= math.dist(lo, hi) * 1.01
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.15)
        gmsh.model.mesh.generate(3 if volumes else 2)
        for dim, tag in surfaces:
            types, elems, _ = gmsh.model.mesh.getElements(dim, tag)
            assert sum(len(e) for e in elems) > 0, f"face {tag} did not mesh"
        for dim, tag in volumes:
            types, elems, _ = gmsh.model.mesh.getElements(dim, tag)
            assert sum(len(e) for e in elems) > 0, f"volume {tag} did not mesh"
    finally:
        gmsh.finalize()
