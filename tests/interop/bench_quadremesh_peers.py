"""Peer benchmark for QuadRemesh: on the real meshes in ../shared/data, runs Instant Meshes
(pyinstantmeshes, pure quad, deterministic) and then our quadremesh_cli example at the face count
Instant Meshes produced, and measures both outputs with the same code: share of quads, share of
valence-4 interior vertices, folded faces (normal against the input's), mean distance of the
output vertices to the input and the symmetric max (Hausdorff) distance, both in double
precision (MeshLab's Hausdorff filter) as a fraction of the input's bbox diagonal, boundary edges,
non-manifold edges and vertices, orientation, and time. Prints one table with both tools.

Our remesher runs once per `--subdivisions` value (default 0 and 1: 0 is our default, which
chooses the splits by the target (two at Instant Meshes' 40k quads: a layout paired at a quarter
of the density and split twice, which leaves fewer singular vertices); 1 is one split of the
paired layout, which follows fine detail closest); each is compared with Instant Meshes on its
own.

Both tools keep creases sharper than `--crease` degrees (default 45, our node's default; 180
keeps none, which is Instant Meshes' own default).

Usage: .venv/bin/python tests/interop/bench_quadremesh_peers.py [--faces N] [--only NAME] [--subdivisions 0,1] [--crease DEG]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from hausdorff import point_distances

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data"
MESHES = {
    "fertility": "statues/fertility.off",
    "decimated-max": "statues/decimated-max.obj",
    "armadillo": "meshes/armadillo_libigl.obj",
    "chinese-dragon": "meshes/cgal_ChineseDragon-10kv.off",
    "bun_zipper": "stanford_bunny/reconstruction/bun_zipper.ply",
}


def load(path):
    import trimesh

    m = trimesh.load(str(path), process=False, force="mesh")
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


def read_obj_polys(path):
    v, f = [], []
    for line in open(path):
        if line.startswith("v "):
            v.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            f.append([int(x.split("/")[0]) - 1 for x in line.split()[1:]])
    return np.asarray(v, float), f


def topology(faces, nv):
    """Quad share, valence-4 share, boundary / non-manifold edges, non-manifold vertices,
    orientation — counted the same way for every tool."""
    und = defaultdict(int)
    directed = defaultdict(int)
    vfaces = defaultdict(list)
    for fi, f in enumerate(faces):
        for i in range(len(f)):
            a, b = f[i], f[(i + 1) % len(f)]
            und[(min(a, b), max(a, b))] += 1
            directed[(a, b)] += 1
            vfaces[a].append(fi)
    boundary = sum(1 for c in und.values() if c == 1)
    nonmanifold = sum(1 for c in und.values() if c > 2)
    oriented = all(c == 1 for c in directed.values())
    valence = defaultdict(int)
    on_b = set()
    for (a, b), c in und.items():
        valence[a] += 1
        valence[b] += 1
        if c == 1:
            on_b.update((a, b))
    interior = [v for v in valence if v not in on_b]
    v4 = sum(1 for v in interior if valence[v] == 4)
    # Non-manifold vertices: faces around a vertex forming more than one edge-connected fan.
    nm_v = 0
    for v, fl in vfaces.items():
        if len(fl) < 2:
            continue
        edges_of = {}
        for fi in fl:
            f = faces[fi]
            k = f.index(v)
            edges_of[fi] = (f[(k + 1) % len(f)], f[k - 1])
        parent = {fi: fi for fi in fl}

        def find(x):
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x

        by_nbr = defaultdict(list)
        for fi, (p, q) in edges_of.items():
            by_nbr[p].append(fi)
            by_nbr[q].append(fi)
        for lst in by_nbr.values():
            for x in lst[1:]:
                parent[find(x)] = find(lst[0])
        if len({find(x) for x in fl}) > 1:
            nm_v += 1
    quads = sum(1 for f in faces if len(f) == 4)
    return dict(
        faces=len(faces),
        quad_share=quads / max(1, len(faces)),
        v4_share=v4 / max(1, len(interior)),
        boundary=boundary,
        nm_edges=nonmanifold,
        nm_verts=nm_v,
        oriented=oriented,
    )


def distances(vin, fin, vout, fout):
    import open3d as o3d

    diag = float(np.linalg.norm(vin.max(0) - vin.min(0)))
    tris_out = np.asarray([[f[0], f[k], f[k + 1]] for f in fout for k in range(1, len(f) - 1)], np.int64)

    def scene(v, f):
        s = o3d.t.geometry.RaycastingScene()
        s.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(f.astype(np.uint32)))
        return s

    s_in = scene(vin, fin)
    # Distances in double precision (MeshLab's Hausdorff filter at every vertex): a float32
    # scene rounds at about 1e-7 of the diagonal, above our mean distance.
    mean_out, max_out = point_distances(vout, vin, fin, diag)
    _, max_in = point_distances(vin, vout, tris_out, diag)
    # Folded faces: normal opposite to the input triangle closest to the face centre.
    centres = np.asarray([vout[f].mean(0) for f in fout], np.float32)
    tid = s_in.compute_closest_points(o3d.core.Tensor(centres))["primitive_ids"].numpy()
    fn_in = np.cross(vin[fin[:, 1]] - vin[fin[:, 0]], vin[fin[:, 2]] - vin[fin[:, 0]])
    folded = 0
    for f, t in zip(fout, tid):
        p = vout[f]
        n = sum(np.cross(p[k], p[(k + 1) % len(f)]) for k in range(len(f)))
        folded += int(np.dot(n, fn_in[t]) <= 0)
    return mean_out / diag, max(max_out, max_in) / diag, folded



def write_obj(path, v, f):
    with open(path, "w") as fh:
        fh.write("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in v))
        fh.write("".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))


def run_im(vin, fin, faces, tmp, crease):
    """Instant Meshes through its file interface, which keeps the quads (the array interface
    returns them triangulated). The time includes its OBJ read and write. Creases sharper than
    `crease` degrees are kept, as ours are (180 or more: none)."""
    import pyinstantmeshes as pim

    src, dst = Path(tmp) / "in.obj", Path(tmp) / "im.obj"
    write_obj(src, vin, fin)
    t = time.perf_counter()
    pim.remesh_file(
        str(src),
        str(dst),
        target_face_count=faces,
        pure_quad=True,
        deterministic=True,
        crease_angle=crease if crease < 180 else -1.0,
    )
    secs = time.perf_counter() - t
    v, f = read_obj_polys(dst)
    return v, f, secs


def run_ours(cli, path, faces, tmp, subdivisions, crease):
    out = Path(tmp) / "ours.obj"
    cmd = [str(cli), str(path), str(out), "--faces", str(faces), "--subdivisions", str(subdivisions)]
    cmd += ["--crease", str(crease)]
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    # Our time is the remesh alone, measured inside the binary.
    rep = json.loads(r.stdout.strip().splitlines()[-1])
    v, f = read_obj_polys(out)
    return v, f, rep["seconds"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--faces", type=int, default=10000)
    ap.add_argument("--only", default=None)
    ap.add_argument("--subdivisions", default="0,1", help="comma-separated QuadRemesh subdivisions to run (0: chosen by the target, our default)")
    ap.add_argument(
        "--crease",
        type=float,
        default=45.0,
        help="crease angle in degrees for both tools (our default; 180 keeps none, Instant Meshes' default)",
    )
    a = ap.parse_args()
    if not DATA.exists():
        print("skipped: ../shared/data not present")
        return 0
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    cli = os.environ.get("QUADREMESH_CLI")
    if not cli:
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "montedoro-mesh", "--example", "quadremesh_cli"], cwd=ROOT, check=True)
        cli = target / "release" / "examples" / "quadremesh_cli"
    try:
        import pyinstantmeshes  # noqa: F401
        have_im = True
    except ImportError:
        have_im = False
        print("pyinstantmeshes not installed: only our numbers are shown")
    hdr = f"{'mesh':15} {'tool':15} {'faces':>7} {'quad%':>7} {'val4%':>7} {'mean d':>9} {'max d':>9} {'holes':>6} {'nm e/v':>7} {'orient':>6} {'folds':>5} {'time s':>7}"
    print(hdr)
    print("-" * len(hdr))
    worse = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, rel in MESHES.items():
            if a.only and a.only != name:
                continue
            path = DATA / rel
            vin, fin = load(path)
            rows = {}
            target_faces = a.faces
            if have_im:
                v, f, secs = run_im(vin, fin, a.faces, tmp, a.crease)
                rows["instant-meshes"] = (v, f, secs)
                target_faces = len(f)
            ours = [f"montedoro s={k}" for k in a.subdivisions.split(",")]
            for tool in ours:
                rows[tool] = run_ours(cli, path, target_faces, tmp, tool.split("=")[1], a.crease)
            stats = {}
            for tool, (v, f, secs) in rows.items():
                t = topology(f, len(v))
                mean_d, max_d, folded = distances(vin, fin, v, f)
                stats[tool] = (t, mean_d, max_d, secs)
                print(
                    f"{name:15} {tool:15} {t['faces']:7d} {100 * t['quad_share']:7.2f} {100 * t['v4_share']:7.2f} "
                    f"{mean_d:9.2e} {max_d:9.2e} {t['boundary']:6d} {t['nm_edges']:3d}/{t['nm_verts']:<3d} "
                    f"{'yes' if t['oriented'] else 'NO':>6} {folded:5d} {secs:7.2f}"
                )
            for tool in ours if "instant-meshes" in stats else []:
                (to, mo, xo, so), (ti, mi, xi, si) = stats[tool], stats["instant-meshes"]
                for what, bad in [
                    ("quad share", to["quad_share"] < ti["quad_share"]),
                    ("valence-4 share", to["v4_share"] < ti["v4_share"]),
                    ("mean distance", mo > mi),
                    ("max distance", xo > xi),
                    ("time", so > si),
                ]:
                    if bad:
                        worse.append(f"{name} ({tool}): {what}")
    if worse:
        print("behind Instant Meshes on: " + "; ".join(worse))
    else:
        print("at least as good as Instant Meshes on every input and metric")
    return 0


if __name__ == "__main__":
    sys.exit(main())
