"""The shipped graphs' own outputs, checked by independent software.

`graphs/church.ron` and `graphs/statue.ron` run through the `montedoro` binary (the statue at a
reduced density to keep the test short); then IfcOpenShell validates both IFC files with
`--rules` and meshes every product, materials and properties read back, and Open CASCADE and gmsh
read the statue's STEP: a valid closed B-spline solid with a positive volume close to the mesh's, whose
faces gmsh meshes and whose volume gmsh fills with tetrahedra.
"""

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ifcopenshell = pytest.importorskip("ifcopenshell")
import ifcopenshell.geom  # noqa: E402
import ifcopenshell.util.element as ue  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PY = sys.executable
BIN = Path(os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))) / "release" / "montedoro"


def run_graph(name, out_dir, *sets):
    subprocess.run(["cargo", "build", "--quiet", "--release", "--locked", "--bin", "montedoro"], cwd=ROOT, check=True)
    graph = out_dir / name
    shutil.copy(ROOT / "graphs" / name, graph)
    cmd = [str(BIN), "run", str(graph), "--no-cache", "--quiet", "--report", str(out_dir / "report.json")]
    for s in sets:
        cmd += ["--set", s]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    return {n["id"]: n for n in json.loads((out_dir / "report.json").read_text())["nodes"]}


@pytest.fixture(scope="module")
def church(tmp_path_factory):
    d = tmp_path_factory.mktemp("church")
    return d, run_graph("church.ron", d)


@pytest.fixture(scope="module")
def statue(tmp_path_factory):
    d = tmp_path_factory.mktemp("statue")
    # The graph's own TIN and quad counts (they remesh without self-intersections: one closed solid).
    return d, run_graph("statue.ron", d, "statue.points=60000")


@pytest.fixture(scope="module")
def statue_per_face(tmp_path_factory):
    d = tmp_path_factory.mktemp("statue_pf")
    return d, run_graph("statue.ron", d, "statue.triangles=100000", "statue.points=20000", "quads.faces=2000",
                        "nurbs.mode=per_face")


def validate(path):
    res = subprocess.run([PY, "-m", "ifcopenshell.validate", "--rules", "--json", str(path)],
                         capture_output=True, text=True, cwd=ROOT)
    issues = [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]
    return res.returncode, issues


def products_mesh(path):
    f = ifcopenshell.open(str(path))
    s = ifcopenshell.geom.settings()
    s.set("use-world-coords", True)
    out = {}
    for p in f.by_type("IfcProduct"):
        if p.Representation is None:
            continue
        shape = ifcopenshell.geom.create_shape(s, p)
        out[p.Name] = (p, len(shape.geometry.faces) // 3)
    return f, out


def test_church_ifc_validates_and_every_part_meshes(church):
    d, report = church
    path = d / "out" / "church.ifc"
    rc, issues = validate(path)
    assert issues == [], issues
    assert rc == 0
    f, products = products_mesh(path)
    classes = {name: p.is_a() for name, (p, _) in products.items()}
    assert classes == {
        "Façade": "IfcWall", "Bell gable": "IfcWall", "Apse wall": "IfcWall", "South wall": "IfcWall", "North wall": "IfcWall",
        "Roof, south pitch": "IfcRoof", "Roof, north pitch": "IfcRoof", "Portal arch": "IfcBeam",
        "Altar": "IfcFurniture", "Floor": "IfcSlab", "Interior plaster": "IfcCovering",
    }
    assert all(n > 0 for _, n in products.values())
    facade = products["Façade"][0]
    assert ue.get_material(facade).Name == "limestone"
    mech = ue.get_psets(ue.get_material(facade))["Pset_MaterialMechanical"]
    assert mech["YoungModulus"] == pytest.approx(25e9)
    assert mech["PoissonRatio"] == pytest.approx(0.25)
    assert ue.get_psets(facade)["Pset_WallCommon"]["IsExternal"] is True
    refs = f.by_type("IfcLibraryReference") + f.by_type("IfcDocumentReference")
    assert any(getattr(r, "Identification", None) == "san-nicola-montedoro" for r in refs)
    # IfcOpenShell's geometry agrees with ours: bounding boxes of every element, volumes of the
    # closed ones.
    import ifcopenshell.util.shape as us
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    ours = {e["name"]: e for e in report["ifc"]["metrics"]["ifc"]["per_element"]}
    for name, (p, _) in products.items():
        geom = ifcopenshell.geom.create_shape(settings, p).geometry
        v = geom.verts
        lo = [min(v[k::3]) for k in range(3)]
        hi = [max(v[k::3]) for k in range(3)]
        for k in range(3):
            assert lo[k] == pytest.approx(ours[name]["bbox"][0][k], abs=0.01), (name, lo, ours[name]["bbox"])
            assert hi[k] == pytest.approx(ours[name]["bbox"][1][k], abs=0.01), (name, hi, ours[name]["bbox"])
        if ours[name]["volume"] is not None and name != "Interior plaster":
            assert us.get_volume(geom) == pytest.approx(ours[name]["volume"], rel=0.02), name
    # Our C2M per element: within the scan noise (σ = 3 mm) of the survey.
    for node in ("c2m_facade", "c2m_apse", "c2m_south", "c2m_north"):
        assert report[node]["metrics"]["c2m"]["unsigned"]["mean"] < 0.006


def test_statue_ifc_validates_and_meshes(statue):
    d, _ = statue
    path = d / "out" / "statue.ifc"
    rc, issues = validate(path)
    assert issues == [], issues[:5]
    assert rc == 0
    _, products = products_mesh(path)
    assert set(products) == {"Statue"}
    assert products["Statue"][1] > 1000


def test_statue_step_reads_back_in_open_cascade_and_gmsh(statue):
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepGProp import BRepGProp
    from OCP.GeomAbs import GeomAbs_BSplineSurface
    from OCP.GProp import GProp_GProps
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.Interface import Interface_Static
    from OCP.STEPControl import STEPControl_Reader
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    d, report = statue
    path = d / "out" / "statue.step"
    reader = STEPControl_Reader()
    Interface_Static.SetCVal_s("xstep.cascade.unit", "M")
    assert reader.ReadFile(str(path)) == IFSelect_RetDone
    reader.TransferRoots()
    shape = reader.OneShape()
    assert BRepCheck_Analyzer(shape).IsValid()
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    faces = 0
    while exp.More():
        assert BRepAdaptor_Surface(TopoDS.Face(exp.Current())).GetType() == GeomAbs_BSplineSurface
        faces += 1
        exp.Next()
    assert faces == report["nurbs"]["metrics"]["to_nurbs"]["surfaces"]
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props)
    # The statue's volume (figure and plinth) is a fraction of a cubic metre, positive (outward).
    assert 0.02 < props.Mass() < 1.0
    # Watertight patches: one closed solid, every edge shared by two faces (T-junctions split into edges).
    from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_SOLID

    def count(s, kind):
        e, n = TopExp_Explorer(s, kind), 0
        while e.More():
            n += 1
            e.Next()
        return n

    assert count(shape, TopAbs_SOLID) == 1
    free = ShapeAnalysis_FreeBounds(shape)
    assert count(free.GetClosedWires(), TopAbs_EDGE) + count(free.GetOpenWires(), TopAbs_EDGE) == 0
    # Neighbouring patches meet to 1e-8 of the model size (the statue is about 2 m): the gap
    # evaluated at shared edges' ends and middles measured 0.2–2.1 nm over five nearby graph
    # settings, a hundredth of Open CASCADE's 1e-7 m tolerance.
    assert report["nurbs"]["metrics"]["to_nurbs"]["max_boundary_gap"] < 1e-8

    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setString("Geometry.OCCTargetUnit", "M")
        gmsh.model.occ.importShapes(str(path))
        gmsh.model.occ.synchronize()
        assert len(gmsh.model.getEntities(2)) == faces
        assert len(gmsh.model.getEntities(3)) == 1
        bb = gmsh.model.getBoundingBox(-1, -1)
        assert 1.5 < math.dist(bb[3:], bb[:3]) < 4.0, "metres, not millimetres"
        # Merged patches mesh too: every face gets triangles.
        mesh_every_face(gmsh, 0.08)
    finally:
        gmsh.finalize()


def test_statue_step_fills_with_tetrahedra_in_gmsh(statue, tmp_path):
    """The solid route on the statue graph's own STEP: gmsh tetrahedralises the closed merged-patch solid, and the
    tetrahedra fill the B-rep's volume (faceting a curved surface at 5 cm loses well under 1 %)."""
    pytest.importorskip("gmsh")
    d, _ = statue
    msh = tmp_path / "statue.msh"
    res = subprocess.run([PY, str(ROOT / "tests/interop/gmsh_tet_from_step.py"), str(d / "out" / "statue.step"),
                          str(msh), "0.05"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    info = json.loads(res.stdout.strip().splitlines()[-1])
    assert info["volumes"] == 1
    assert info["tets"] > 10000
    assert abs(info["tet_volume"] / info["volume"] - 1) < 0.01, info
    assert msh.stat().st_size > 0


def mesh_every_face(gmsh, size):
    """Meshes the loaded model's surfaces at `size` and asserts every face got elements."""
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.model.mesh.generate(2)
    for dim, tag in gmsh.model.getEntities(2):
        _, elems, _ = gmsh.model.mesh.getElements(dim, tag)
        assert sum(len(e) for e in elems) > 0, f"face {tag} did not mesh"


def test_statue_per_face_step_meshes_in_gmsh(statue_per_face):
    """One patch per quad (what Rhino writes): gmsh meshes every face."""
    gmsh = pytest.importorskip("gmsh")
    d, report = statue_per_face
    path = d / "out" / "statue.step"
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setString("Geometry.OCCTargetUnit", "M")
        gmsh.model.occ.importShapes(str(path))
        gmsh.model.occ.synchronize()
        assert len(gmsh.model.getEntities(2)) == report["nurbs"]["metrics"]["to_nurbs"]["surfaces"]
        mesh_every_face(gmsh, 0.05)
    finally:
        gmsh.finalize()


def test_statue_fem_input_is_written_with_bronze(statue):
    d, report = statue
    text = (d / "out" / "statue.inp").read_text()
    assert "*MATERIAL" in text.upper() and "*DLOAD" in text.upper() and "GRAV" in text.upper()
    assert "1.1e+11" in text.lower() or "110000000000" in text or "1.1E+11" in text
    assert report["fem"]["metrics"]["fem"]["fixed_nodes"] > 0


def test_statue_quad_shell_solves_in_calculix(statue, tmp_path):
    """The statue graph's own repaired quad mesh as bronze S4 shells (per-element normals): ccx
    solves it, the base carries the load, and the statue sags by a fraction of a millimetre."""
    ccx = shutil.which("ccx")
    assert ccx, "CalculiX ccx is not installed: run .ci/setup-interop.sh"
    d, report = statue
    shutil.copy(d / "out" / "statue.inp", tmp_path / "statue.inp")
    res = subprocess.run([ccx, "-i", "statue"], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0 and "*ERROR" not in out, out[-2000:]
    text = (tmp_path / "statue.dat").read_text().splitlines()
    i = next(k for k, l in enumerate(text) if "total force" in l and "FIXED" in l.upper())
    fz = float(text[i + 2].split()[2])
    # The base carries the weight of everything but the fixed nodes' own share (ccx's reaction does
    # not include the load applied at constrained nodes): our free weight.
    free = report["fem"]["metrics"]["fem"]["free_weight_n"]
    assert fz == pytest.approx(free, rel=0.01), (fz, free)
    j = next(k for k, l in enumerate(text) if "displacements" in l)
    disp = []
    for line in text[j + 2:]:
        w = line.split()
        if len(w) != 4 or not w[0].isdigit():
            break
        disp.append([float(v) for v in w[1:]])
    assert len(disp) > 1000 and max(abs(v) for r in disp for v in r) < 0.01
