"""Decimation and repair side by side with pymeshlab and fast-simplification on the real scans.

Run: .venv/bin/python tests/interop/bench_decimate_peers.py [--quick] [--synthetic N] [--subdivided]
(--synthetic N: only the synthetic statue TIN of about N triangles, at 70 %, 30 % and 10 %;
--subdivided: only the armadillo scan, Loop-subdivided twice to 1.38M triangles with Gaussian
noise of 2e-5 of its diagonal, in its file order, at the same ratios: a large real-shaped input
without the synthetic statue's flat parts.)
Builds nodes/mesh/examples/decimate_cli.rs (release) for our numbers. Every result, ours and the
peers', is measured by the same code below: mean and max distance from the original vertices to
the result (MeshLab's Hausdorff filter in double precision, as a fraction of the input's
bounding-box diagonal),
non-manifold edges, fold-overs (adjacent faces more than 150 degrees apart), boundary edges
added, and the time of the algorithm alone (reading and writing excluded). Prints one table.
Reads ../shared/data; prints "skipped: ../shared/data not present" when it is missing.
"""

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from hausdorff import point_distances

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(ROOT, "..", "shared", "data")
MESHES = [
    ("fertility", "statues/fertility.off"),
    ("max-planck", "statues/decimated-max.obj"),
    ("armadillo", "meshes/armadillo_libigl.obj"),
    ("chinese-dragon", "meshes/cgal_ChineseDragon-10kv.off"),
    ("bun_zipper", "stanford_bunny/reconstruction/bun_zipper.ply"),
    ("bunny-holes", "meshes/pymeshfix_StanfordBunny_holes.ply"),
    ("sceaux-tin", "buildings/sceaux_castle_mesh_refine.ply"),
]
TARGET = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
CLI = os.path.join(TARGET, "release", "examples", "decimate_cli")


def build_cli():
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "montedoro-mesh", "--example", "decimate_cli"],
        cwd=ROOT,
        check=True,
    )


def load(path):
    import trimesh

    m = trimesh.load(path, process=False, force="mesh")
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def edges_of(f):
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    fid = np.concatenate([np.arange(len(f))] * 3)
    e = np.sort(e, axis=1)
    key = e[:, 0] * (int(e.max()) + 1 if len(e) else 1) + e[:, 1]
    order = np.argsort(key, kind="stable")
    return key[order], fid[order]


def topology(v, f):
    """(non-manifold edges, boundary edges, fold-overs)."""
    key, fid = edges_of(f)
    uniq, start, counts = np.unique(key, return_index=True, return_counts=True)
    nonmanifold = int((counts > 2).sum())
    boundary = int((counts == 1).sum())
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    ln = np.linalg.norm(n, axis=1)
    n = np.where(ln[:, None] > 0, n / np.maximum(ln, 1e-300)[:, None], 0.0)
    two = start[counts == 2]
    fa, fb = fid[two], fid[two + 1]
    ok = (ln[fa] > 0) & (ln[fb] > 0) & (fa != fb)
    dots = (n[fa] * n[fb]).sum(axis=1)
    folds = int(((dots < np.cos(np.radians(150.0))) & ok).sum())
    return nonmanifold, boundary, folds


def distances(v_orig, v, f, diag):
    """Mean and max distance from every original vertex to the result, over the diagonal."""
    mean, mx = point_distances(v_orig, v, f, diag)
    return mean / diag, mx / diag


def run_ours(path, ratio, extra=()):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "out.ply")
        res = subprocess.run(
            [CLI, path, out, "--ratio", str(ratio), *extra],
            capture_output=True,
            text=True,
            check=True,
        )
        info = json.loads(res.stdout.strip().splitlines()[-1])
        v, f = load(out)
    return v, f, info["seconds"], info


def subdivided_armadillo(tmp):
    """The armadillo, Loop-subdivided twice, with fixed-seed noise; returns the PLY path."""
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(os.path.join(DATA, "meshes/armadillo_libigl.obj"))
    ms.meshing_surface_subdivision_loop(iterations=2, threshold=pymeshlab.PercentageValue(0))
    m = ms.current_mesh()
    v = m.vertex_matrix().copy()
    diag = np.linalg.norm(v.max(axis=0) - v.min(axis=0))
    v += np.random.default_rng(7).normal(0.0, 2e-5 * diag, v.shape)
    ms.add_mesh(pymeshlab.Mesh(v, m.face_matrix()))
    path = os.path.join(tmp, "armadillo_sub2.ply")
    ms.save_current_mesh(path, binary=True)
    return path


def run_pymeshlab(v, f, ratio):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(v, f))
    t = time.perf_counter()
    ms.meshing_decimation_quadric_edge_collapse(targetfacenum=int(round(len(f) * ratio)))
    dt = time.perf_counter() - t
    m = ms.current_mesh()
    return m.vertex_matrix(), m.face_matrix().astype(np.int64), dt


def run_fast(v, f, ratio):
    import fast_simplification

    t = time.perf_counter()
    v2, f2 = fast_simplification.simplify(v, f, target_reduction=1.0 - ratio)
    dt = time.perf_counter() - t
    return np.asarray(v2), np.asarray(f2, dtype=np.int64), dt


def row(name, ratio, tool, v0, f0, v, f, dt, diag, bnd0):
    mean, mx = distances(v0, v, f, diag)
    nm, bnd, folds = topology(v, f)
    return {
        "mesh": name,
        "ratio": ratio,
        "tool": tool,
        "faces": len(f),
        "target": int(round(len(f0) * ratio)),
        "mean": mean,
        "max": mx,
        "nm_edges": nm,
        "folds": folds,
        "new_bnd": max(0, bnd - bnd0),
        "seconds": dt,
    }


def print_table(rows):
    hdr = f"{'mesh':15} {'ratio':>5} {'tool':9} {'faces':>8} {'mean/diag':>10} {'max/diag':>10} {'nm-edge':>7} {'folds':>5} {'+bnd':>5} {'time s':>7}"
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        print(
            f"{r['mesh']:15} {r['ratio']:5.2f} {r['tool']:9} {r['faces']:8d} {r['mean']:10.3e} {r['max']:10.3e} "
            f"{r['nm_edges']:7d} {r['folds']:5d} {r['new_bnd']:5d} {r['seconds']:7.3f}"
        )


def main():
    if not os.path.isdir(DATA):
        print("skipped: ../shared/data not present")
        return 0
    quick = "--quick" in sys.argv
    build_cli()
    rows = []
    worse = []
    inputs = [(name, os.path.join(DATA, rel), (0.7, 0.3)) for name, rel in (MESHES[:3] if quick else MESHES)]
    tmp = tempfile.TemporaryDirectory()
    if "--synthetic" in sys.argv:
        # The synthetic statue TIN at full density (the speed and memory case: 10 % as well).
        n = int(sys.argv[sys.argv.index("--synthetic") + 1])
        path = os.path.join(tmp.name, f"statue_{n}.ply")
        subprocess.run([CLI, "--synthetic", str(n), path, "--ratio", "1.0"], check=True, capture_output=True)
        inputs = [(f"statue-{n // 1000}k", path, (0.7, 0.3, 0.1))]
    if "--subdivided" in sys.argv:
        inputs = [("armadillo-1.4M", subdivided_armadillo(tmp.name), (0.7, 0.3, 0.1))]
    for name, path, ratios in inputs:
        v0, f0 = load(path)
        diag = float(np.linalg.norm(v0.max(axis=0) - v0.min(axis=0)))
        nm0, bnd0, folds0 = topology(v0, f0)
        for ratio in ratios:
            v, f, dt, _ = run_ours(path, ratio)
            ours = row(name, ratio, "ours", v0, f0, v, f, dt, diag, bnd0)
            rows.append(ours)
            v, f, dt = run_pymeshlab(v0, f0, ratio)
            pml = row(name, ratio, "pymeshlab", v0, f0, v, f, dt, diag, bnd0)
            rows.append(pml)
            v, f, dt = run_fast(v0, f0, ratio)
            rows.append(row(name, ratio, "fast-simp", v0, f0, v, f, dt, diag, bnd0))
            if ours["mean"] > pml["mean"] * 1.0001 or ours["max"] > pml["max"] * 1.0001:
                worse.append((name, ratio, ours["mean"] / pml["mean"], ours["max"] / pml["max"]))
        print(f"# {name}: input {len(f0)} faces, {nm0} non-manifold edges, {bnd0} boundary edges, {folds0} fold-overs", flush=True)
    print_table(rows)
    if worse:
        print("ours worse than pymeshlab (mean ratio, max ratio):")
        for w in worse:
            print(f"  {w[0]} {w[1]}: {w[2]:.3f} {w[3]:.3f}")
    else:
        print("ours no worse than pymeshlab on every input (mean and max)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
