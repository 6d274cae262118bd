"""C2M distances checked against CloudCompare 2.11 (signed, -C2M_DIST) and open3d's
RaycastingScene.compute_distance (unsigned) on real scan/mesh pairs: the ten aligned Stanford
bunny range scans against bun_zipper.ply, and the Sceaux castle SfM cloud against its mesh.

Our numbers come from the example binary nodes/geom/examples/c2m_cli.rs. CloudCompare stores
coordinates as 32-bit floats, so agreement is asserted relative to the mesh bounding-box diagonal.
"""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
DATA = (ROOT / ".." / "shared" / "data").resolve()
BUNNY = DATA / "stanford_bunny"
SCANS = ["bun000", "bun045", "bun090", "bun180", "bun270", "bun315", "chin", "ear_back", "top2", "top3"]
TOL = 1e-5  # of the mesh bbox diagonal
CC_LEVEL = 8  # CloudCompare's -OCTREE_LEVEL, given to both tools so ties are broken alike


def _require_data():
    if not DATA.is_dir():
        print("skipped: ../shared/data not present")
        pytest.skip("../shared/data not present")


@pytest.fixture(scope="module")
def cli():
    """Builds the example once and returns its path (or takes a prebuilt one from $C2M_CLI)."""
    if os.environ.get("C2M_CLI"):
        return Path(os.environ["C2M_CLI"])
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "montedoro-geom", "--example", "c2m_cli"],
        cwd=ROOT, check=True,
    )
    exe = Path(target) / "release" / "examples" / "c2m_cli"
    assert exe.is_file(), exe
    return exe


@pytest.fixture(scope="module")
def cloudcompare():
    exe = shutil.which("CloudCompare") or shutil.which("cloudcompare")
    assert exe, "CloudCompare is not installed (apt install cloudcompare)"
    return exe


def read_ply_vertices(path):
    """x, y, z of the vertex element of an ASCII or binary little-endian PLY, as float64."""
    with open(path, "rb") as f:
        header = []
        while True:
            line = f.readline()
            if not line:
                raise ValueError(f"{path}: no end_header")
            line = line.decode("ascii", "replace").strip()
            header.append(line)
            if line == "end_header":
                break
        body = f.read()
    fmt = next(l.split()[1] for l in header if l.startswith("format"))
    elements, cur = [], None
    for l in header:
        w = l.split()
        if w[0] == "element":
            cur = [w[1], int(w[2]), []]
            elements.append(cur)
        elif w[0] == "property" and cur is not None:
            cur[2].append(w[1:])
    name, count, props = elements[0]
    assert name == "vertex", path
    names = [p[-1] for p in props]
    if fmt == "ascii":
        rows = body.decode("ascii").split("\n")
        vals = np.array([r.split()[: len(names)] for r in rows[:count]], dtype=np.float64)
    else:
        types = {"float": "<f4", "float32": "<f4", "double": "<f8", "uchar": "u1", "uint8": "u1",
                 "int": "<i4", "int32": "<i4", "uint": "<u4", "uint32": "<u4", "short": "<i2", "ushort": "<u2"}
        assert all(p[0] != "list" for p in props)
        dt = np.dtype([(p[-1], types[p[0]]) for p in props])
        arr = np.frombuffer(body, dtype=dt, count=count)
        vals = np.stack([arr[n].astype(np.float64) for n in names], axis=1)
    xyz = [names.index(c) for c in "xyz"]
    return vals[:, xyz]


def write_ply_points(path, pts):
    pts = np.ascontiguousarray(pts, dtype="<f4")
    with open(path, "wb") as f:
        f.write(b"ply\nformat binary_little_endian 1.0\n")
        f.write(f"element vertex {len(pts)}\n".encode())
        f.write(b"property float x\nproperty float y\nproperty float z\nend_header\n")
        f.write(pts.tobytes())


def quat_matrix(x, y, z, w):
    n = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def aligned_scan(name):
    conf = (BUNNY / "data" / "bun.conf").read_text().splitlines()
    line = next(l.split() for l in conf if l.startswith("bmesh") and l.split()[1] == name + ".ply")
    t = np.array([float(v) for v in line[2:5]])
    r = quat_matrix(*[float(v) for v in line[5:9]])
    p = read_ply_vertices(BUNNY / "data" / (name + ".ply"))
    return p @ r + t  # R⁻¹·p = Rᵀ·p, row-vector form p·R


def run_cc(cc, cloud_ply, mesh_ply, work, level=None):
    out = work / "c2m.asc"
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    cmd = [cc, "-SILENT", "-AUTO_SAVE", "OFF", "-NO_TIMESTAMP", "-C_EXPORT_FMT", "ASC", "-PREC", "12",
           "-SEP", "SPACE", "-ADD_HEADER", "-O", str(cloud_ply), "-O", str(mesh_ply), "-C2M_DIST"]
    if level is not None:
        cmd += ["-OCTREE_LEVEL", str(level)]
    cmd += ["-SAVE_CLOUDS", "FILE", str(out)]
    subprocess.run(cmd, env=env, cwd=work, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=300)
    rows = [l for l in out.read_text().splitlines() if l and not l.startswith("//")]
    return np.array([[float(v) for v in r.split()] for r in rows])[:, 3]


def run_ours(cli, cloud, mesh, work, conf=None, level=None):
    js, dist = work / "ours.json", work / "ours.f64"
    cmd = [str(cli), str(cloud), str(mesh), "--json", str(js), "--distances", str(dist)]
    if conf:
        cmd += ["--conf", str(conf)]
    if level is not None:
        cmd += ["--cc-octree-level", str(level)]
    subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
    feature = np.fromfile(dist.with_suffix(".feature"), dtype="u1")
    return json.loads(js.read_text()), np.fromfile(dist, dtype="<f8"), feature


def open3d_unsigned(mesh_path, pts):
    import open3d as o3d

    verts = read_ply_vertices(mesh_path)
    faces = read_ply_faces(mesh_path)
    scene = o3d.t.geometry.RaycastingScene()
    m = o3d.t.geometry.TriangleMesh()
    m.vertex.positions = o3d.core.Tensor(verts.astype(np.float32))
    m.triangle.indices = o3d.core.Tensor(faces.astype(np.int32))
    scene.add_triangles(m)
    return scene.compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy().astype(np.float64)


def read_ply_faces(path):
    import trimesh

    return np.asarray(trimesh.load(path, process=False, force="mesh").faces)


def compare(label, ours_json, ours_d, feature, cc_d, o3d_d, diag, same_level=False):
    """Asserts agreement with CloudCompare (signed) and open3d (unsigned).

    Signed statistics must agree on the whole cloud when the sign is unambiguous. Where the
    closest feature is an edge or vertex (feature != 0) shared by triangles on both sides, the
    sign depends on which triangle wins the tie: CloudCompare takes the first its octree visits.
    With `same_level` both tools ran with the same octree level (ours in CloudCompare tie mode),
    so every sign and the reported statistics themselves must agree. Otherwise those points must
    agree in |d|, and the whole-cloud statistics must agree once their signs are taken from CC.
    """
    n = len(cc_d)
    assert len(ours_d) == n, f"{label}: {len(ours_d)} vs {n} points"
    s = ours_json["stats"]
    cc = dict(mean=cc_d.mean(), std=cc_d.std(), max=cc_d.max(), min=cc_d.min())
    per_point = np.abs(np.abs(ours_d) - np.abs(cc_d))
    significant = np.abs(cc_d) > 1e-6 * diag
    flips = (np.sign(ours_d) != np.sign(cc_d)) & significant
    face = feature == 0
    o3d_diff = np.abs(np.abs(ours_d) - o3d_d)
    print(f"{label}: n={n} diag={diag:.6f} | ours mean={s['mean']:.9f} std={s['std']:.9f} max={s['max']:.9f} "
          f"| CC mean={cc['mean']:.9f} std={cc['std']:.9f} max={cc['max']:.9f} | max|Δ|d|| vs CC={per_point.max():.3e} "
          f"sign flips={int(flips.sum())} (on face interiors {int((flips & face).sum())}, edge/vertex points "
          f"{int((~face).sum())}) | vs open3d max|Δ|={o3d_diff.max():.3e}")
    # Unsigned distances: CloudCompare (float32) and open3d.
    for k, f in (("mean", np.mean), ("std", np.std), ("max", np.max)):
        assert abs(ours_json["unsigned_stats"][k] - f(np.abs(cc_d))) <= TOL * diag, f"{label}: |d| {k}"
        assert abs(ours_json["unsigned_stats"][k] - f(o3d_d)) <= TOL * diag, f"{label}: open3d {k}"
    assert np.percentile(per_point, 99.9) <= TOL * diag
    assert o3d_diff.max() <= TOL * diag
    # Signs: identical wherever the closest point is inside a triangle.
    assert int((flips & face).sum()) == 0, f"{label}: sign differs on face-interior points"
    if same_level:
        # Same level, same tie rule: every sign agrees where both found the same distance. (CC's
        # octree search can stop at a slightly farther triangle, e.g. bunny ear_back point 31672:
        # CC 0.26842 mm, exact 0.25867 mm; such points may carry that triangle's sign.)
        same_d = per_point <= 1e-6 * diag
        assert int((flips & same_d).sum()) == 0, f"{label}: signs differ at the same octree level"
    # Whole-cloud signed statistics, with CC's sign on the ambiguous points.
    fixed = np.where(face, ours_d, np.sign(cc_d) * np.abs(ours_d))
    for k, f in (("mean", np.mean), ("std", np.std), ("max", np.max), ("min", np.min)):
        assert abs(f(fixed) - cc[k]) <= TOL * diag, f"{label}: {k} {f(fixed)} vs CC {cc[k]}"
    # Our own reported statistics are those of our per-point distances.
    assert abs(s["mean"] - ours_d.mean()) <= 1e-12 * diag and abs(s["max"] - ours_d.max()) <= 1e-12 * diag
    # Where no sign is ambiguous, or ties are broken alike, the reported statistics match CC.
    if same_level or int(flips.sum()) == 0:
        for k in ("mean", "std", "max"):
            assert abs(s[k] - cc[k]) <= TOL * diag, f"{label}: {k} ours {s[k]} CC {cc[k]}"
    return int(flips.sum())


@pytest.mark.parametrize("scan", SCANS)
def test_bunny_scan_against_cloudcompare_and_open3d(scan, cli, cloudcompare, tmp_path):
    _require_data()
    mesh = BUNNY / "reconstruction" / "bun_zipper.ply"
    pts = aligned_scan(scan)
    cloud_ply = tmp_path / f"{scan}_aligned.ply"
    write_ply_points(cloud_ply, pts)
    cc_d = run_cc(cloudcompare, cloud_ply, mesh, tmp_path, level=CC_LEVEL)
    ours_json, ours_d, feature = run_ours(cli, BUNNY / "data" / f"{scan}.ply", mesh, tmp_path,
                                          conf=BUNNY / "data" / "bun.conf", level=CC_LEVEL)
    diag = ours_json["mesh_bbox_diagonal"]
    compare(scan, ours_json, ours_d, feature, cc_d, open3d_unsigned(mesh, pts), diag, same_level=True)
    # The aligned scans sit on the reconstruction: mean |d| well under a millimetre.
    assert ours_json["stats"]["mean_abs"] < 1e-3


def sceaux(tmp_path):
    """The Sceaux SfM cloud and mesh, and copies shifted near the origin for CloudCompare (it works
    in 32-bit floats; the shift is exact in f64)."""
    _require_data()
    cloud = DATA / "buildings" / "sceaux_castle_sparse_sfm.ply"
    mesh = DATA / "buildings" / "sceaux_castle_mesh.ply"
    pts = read_ply_vertices(cloud)
    shift = np.round(read_ply_vertices(mesh).mean(axis=0), 3)
    cloud_ply = tmp_path / "cloud.ply"
    write_ply_points(cloud_ply, pts - shift)
    mesh_ply = tmp_path / "mesh.ply"
    write_ply_mesh(mesh_ply, read_ply_vertices(mesh) - shift, read_ply_faces(mesh))
    return cloud, mesh, pts, cloud_ply, mesh_ply


@pytest.mark.parametrize("level", [6, CC_LEVEL, 9])
def test_sceaux_castle_against_cloudcompare_and_open3d(level, cli, cloudcompare, tmp_path):
    cloud, mesh, pts, cloud_ply, mesh_ply = sceaux(tmp_path)
    # The sparse SfM cloud has many far-off points closest to mesh vertices and edges where the
    # sign is a tie between triangles (1,876 of 12,683; 46 of them flip with the default tie rule).
    cc_d = run_cc(cloudcompare, cloud_ply, mesh_ply, tmp_path, level=level)
    ours_json, ours_d, feature = run_ours(cli, cloud, mesh, tmp_path, level=level)
    compare(f"sceaux L{level}", ours_json, ours_d, feature, cc_d, open3d_unsigned(mesh, pts),
            ours_json["mesh_bbox_diagonal"], same_level=True)


def test_sceaux_default_tie_rule_differs_only_at_edges_and_vertices(cli, cloudcompare, tmp_path):
    """Without the CloudCompare tie mode (and with CloudCompare choosing its own level), signs may
    differ only where the closest feature is an edge or vertex; statistics agree after adopting
    CC's sign there."""
    cloud, mesh, pts, cloud_ply, mesh_ply = sceaux(tmp_path)
    cc_d = run_cc(cloudcompare, cloud_ply, mesh_ply, tmp_path)
    ours_json, ours_d, feature = run_ours(cli, cloud, mesh, tmp_path)
    flips = compare("sceaux default", ours_json, ours_d, feature, cc_d, open3d_unsigned(mesh, pts),
                    ours_json["mesh_bbox_diagonal"])
    assert flips <= len(ours_d) // 100


def write_ply_mesh(path, verts, faces):
    v = np.ascontiguousarray(verts, dtype="<f4")
    f = np.empty(len(faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    f["n"] = 3
    f["i"] = faces
    with open(path, "wb") as out:
        out.write(b"ply\nformat binary_little_endian 1.0\n")
        out.write(f"element vertex {len(v)}\n".encode())
        out.write(b"property float x\nproperty float y\nproperty float z\n")
        out.write(f"element face {len(f)}\n".encode())
        out.write(b"property list uchar int vertex_indices\nend_header\n")
        out.write(v.tobytes())
        out.write(f.tobytes())
