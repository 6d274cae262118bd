"""IfcOpenShell reads the IFC4 files of montedoro-exchange as intended.

The `ifc_demo` example writes a closed NURBS box wall, a closed rational NURBS column, an extruded open NURBS wall,
a quad-mesh statue base in survey coordinates and an altar (IfcFurniture) with a marble material, property sets and
a catalogue link, and prints our numbers as JSON. Checks: `ifcopenshell.validate --rules` reports no issues; every
product meshes with `ifcopenshell.geom.create_shape` (and so does every 'Body-FallBack' tessellation); volumes,
areas and bounding boxes agree with ours; materials, material and element property sets and the catalogue link
read back exactly; two runs give byte-identical files and a one-value change diffs in one line.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ifcopenshell = pytest.importorskip("ifcopenshell")
import ifcopenshell.geom  # noqa: E402
import ifcopenshell.guid  # noqa: E402
import ifcopenshell.util.element as ue  # noqa: E402
import ifcopenshell.util.shape as us  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PY = sys.executable


def run_demo(path, *flags):
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "montedoro-exchange", "--example", "ifc_demo", "--",
           str(path), *flags]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=True)
    return json.loads(res.stdout)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    d = tmp_path_factory.mktemp("ifc")
    ours = run_demo(d / "demo.ifc")
    ours["dir"] = d
    return ours


def validate(path):
    res = subprocess.run([PY, "-m", "ifcopenshell.validate", "--rules", "--json", str(path)],
                         capture_output=True, text=True, cwd=ROOT)
    issues = [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]
    return res.returncode, issues


def test_validate_reports_no_issues(demo):
    path = demo["dir"] / "polynomial.ifc"
    run_demo(path, "--polynomial")
    rc, issues = validate(path)
    assert issues == [], issues
    assert rc == 0


def test_validate_rational_file_only_hits_the_known_checker_bug(demo):
    """The rule checker raises a TypeError on every IfcRationalBSplineSurfaceWithKnots weight rule
    (buildingSMART/validate#266); everything else must be clean, and the weights must indeed be positive."""
    rc, issues = validate(Path(demo["path"]))
    other = [i for i in issues
             if not (i.get("attribute") == "IfcRationalBSplineSurfaceWithKnots.WeightValuesGreaterZero"
                     and "unsupported operand type" in i.get("message", ""))]
    assert other == [], other
    f = ifcopenshell.open(demo["path"])
    rational = f.by_type("IfcRationalBSplineSurfaceWithKnots")
    assert len(rational) == 6
    assert len(issues) == len(rational)
    for s in rational:
        assert all(w > 0 for row in s.WeightsData for w in row)


def settings(world):
    s = ifcopenshell.geom.settings()
    s.set("use-world-coords", world)
    return s


def bbox(geom):
    v = geom.verts
    xs, ys, zs = v[0::3], v[1::3], v[2::3]
    return [[min(xs), min(ys), min(zs)], [max(xs), max(ys), max(zs)]]


def test_every_product_meshes_and_measures_agree(demo):
    f = ifcopenshell.open(demo["path"])
    ours = {e["global_id"]: e for e in demo["elements"]}
    products = [p for p in f.by_type("IfcProduct") if p.Representation]
    assert sorted(p.GlobalId for p in products) == sorted(ours)
    for p in products:
        e = ours[p.GlobalId]
        assert p.is_a().upper() == e["class"] and p.Name == e["name"]
        world = ifcopenshell.geom.create_shape(settings(True), p).geometry
        local = ifcopenshell.geom.create_shape(settings(False), p).geometry
        assert len(world.faces) > 0, p.Name
        # Curved NURBS bodies are triangulated by IfcOpenShell at its own deflection.
        curved = e["nurbs"] and e["name"] != "North wall"
        rel = 5e-3 if curved else 1e-9
        assert us.get_area(local) == pytest.approx(e["area"], rel=rel), p.Name
        if e["volume"] is not None:
            assert us.get_volume(local) == pytest.approx(e["volume"], rel=rel), p.Name
        lo, hi = bbox(world)
        size = max(b - a for a, b in zip(*e["bbox"]))
        for k in range(3):
            assert lo[k] == pytest.approx(e["bbox"][0][k], abs=2e-3 * size), (p.Name, lo, e["bbox"])
            assert hi[k] == pytest.approx(e["bbox"][1][k], abs=2e-3 * size), (p.Name, hi, e["bbox"])
        # The tessellated fallback of NURBS bodies meshes too and matches our tessellation.
        reps = {r.RepresentationIdentifier: r for r in p.Representation.Representations}
        assert "Body" in reps
        if e["nurbs"]:
            fb = ifcopenshell.geom.create_shape(settings(False), p, reps["Body-FallBack"]).geometry
            assert len(fb.faces) // 3 == e["fallback_triangles"], p.Name
            assert us.get_area(fb) == pytest.approx(e["area"], rel=5e-3)
            assert {"North wall": "AdvancedBrep", "Column": "AdvancedBrep", "Apse wall": "SurfaceModel"}[
                p.Name] == reps["Body"].RepresentationType


def test_quads_stay_quads(demo):
    f = ifcopenshell.open(demo["path"])
    base = next(p for p in f.by_type("IfcBuildingElementProxy") if p.Name == "Statue base")
    item = base.Representation.Representations[0].Items[0]
    assert item.is_a("IfcPolygonalFaceSet")
    assert all(len(face.CoordIndex) == 4 for face in item.Faces)
    assert len(item.Faces) == 6 * 9
    assert item.Closed
    altar = next(iter(f.by_type("IfcFurniture")))
    assert altar.Representation.Representations[0].Items[0].is_a("IfcTriangulatedFaceSet")
    assert not f.by_type("IfcFurnishingElement", include_subtypes=False)


def test_spatial_structure_and_units(demo):
    f = ifcopenshell.open(demo["path"])
    assert f.schema == "IFC4"
    project = f.by_type("IfcProject")[0]
    site = ue.get_aggregate(f.by_type("IfcSite")[0])
    assert site == project
    storey = f.by_type("IfcBuildingStorey")[0]
    assert ue.get_aggregate(ue.get_aggregate(storey)) == f.by_type("IfcSite")[0]
    for e in f.by_type("IfcElement"):
        assert ue.get_container(e) == storey
        assert e.ObjectPlacement.PlacementRelTo == storey.ObjectPlacement
    units = {u.UnitType: u for u in project.UnitsInContext.Units}
    assert units["LENGTHUNIT"].Name == "METRE" and units["LENGTHUNIT"].Prefix is None
    assert units["PLANEANGLEUNIT"].Name == "RADIAN"
    assert units["PRESSUREUNIT"].Name == "PASCAL"
    assert units["MASSUNIT"].Prefix == "KILO"
    import ifcopenshell.util.unit as uu
    assert uu.calculate_unit_scale(f) == 1.0
    for g in [p.GlobalId for p in f.by_type("IfcRoot")]:
        assert len(ifcopenshell.guid.expand(g)) == 32
    assert len({p.GlobalId for p in f.by_type("IfcRoot")}) == len(f.by_type("IfcRoot"))


def test_materials_psets_and_catalogue_read_back_exactly(demo):
    f = ifcopenshell.open(demo["path"])
    for e in demo["elements"]:
        p = f.by_guid(e["global_id"])
        assert ue.get_psets(p, psets_only=True) == {
            k: {**v, "id": ue.get_psets(p)[k]["id"]} for k, v in e["psets"].items()}
        m = ue.get_material(p)
        if e["material"] is None:
            assert m is None
            continue
        want = e["material"]
        assert m.is_a("IfcMaterial") and m.Name == want["name"] and m.Category == want["category"]
        mp = ue.get_psets(m)
        assert mp["Pset_MaterialMechanical"]["YoungModulus"] == want["YoungModulus"]
        assert mp["Pset_MaterialMechanical"]["PoissonRatio"] == want["PoissonRatio"]
        assert mp["Pset_MaterialCommon"]["MassDensity"] == want["MassDensity"]
        assert mp["Montedoro_MaterialStrength"]["CompressiveStrength"] == want["CompressiveStrength"]
        # Colour on the body items.
        item = p.Representation.Representations[0].Items[0]
        styles = [s for si in item.StyledByItem for s in si.Styles]
        rgb = styles[0].Styles[0].SurfaceColour
        assert [rgb.Red, rgb.Green, rgb.Blue] == want["colour"]
        if e["catalogue"]:
            refs = [r.RelatingLibrary for r in p.HasAssociations if r.is_a("IfcRelAssociatesLibrary")]
            assert len(refs) == 1
            assert refs[0].Location == e["catalogue"]["url"]
            assert refs[0].Identification == e["catalogue"]["identifier"]
            assert refs[0].Name == e["catalogue"]["name"]


def test_reproducible_and_clean_diff(demo):
    d = demo["dir"]
    a = d / "a.ifc"
    b = d / "b.ifc"
    c = d / "c.ifc"
    run_demo(a)
    run_demo(b)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() == Path(demo["path"]).read_bytes()
    run_demo(c, "--change")
    la, lc = a.read_text().splitlines(), c.read_text().splitlines()
    assert len(la) == len(lc)
    diff = [(x, y) for x, y in zip(la, lc) if x != y]
    assert len(diff) == 1 and "Altare restaurato" in diff[0][1], diff
