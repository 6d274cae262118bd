"""Peer benchmark for C2M: writes the same 1M-point cloud and 1M-triangle mesh (a displaced torus
and a noisy cloud near it, as in nodes/geom/benches/c2m.rs), then times our c2m_cli example,
CloudCompare 2.11's -C2M_DIST and open3d's RaycastingScene.compute_distance on them in one run,
and prints the times with the statistics each tool gives.

Usage: .venv/bin/python tests/interop/bench_c2m_peers.py [--points N] [--triangles N] [--threads T]
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_c2m_cloudcompare import write_ply_mesh, write_ply_points  # noqa: E402


def torus_scene(tris, points, seed=1):
    nv = max(4, int(np.sqrt(tris / 2 / 4)))
    nu = 4 * nv
    big_r, r = 3.0, 1.0

    def at(u, v):
        rr = r + 0.05 * np.sin(7 * u) * np.cos(5 * v)
        return np.stack([(big_r + rr * np.cos(v)) * np.cos(u), (big_r + rr * np.cos(v)) * np.sin(u), rr * np.sin(v)], -1)

    tau = 2 * np.pi
    uu, vv = np.meshgrid(tau * np.arange(nu) / nu, tau * np.arange(nv) / nv, indexing="ij")
    verts = at(uu, vv).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    vid = lambda a, b: (a % nu) * nv + (b % nv)  # noqa: E731
    t1 = np.stack([vid(i, j), vid(i + 1, j), vid(i + 1, j + 1)], -1).reshape(-1, 3)
    t2 = np.stack([vid(i, j), vid(i + 1, j + 1), vid(i, j + 1)], -1).reshape(-1, 3)
    faces = np.stack([t1, t2], 1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    u, v = rng.uniform(0, tau, points), rng.uniform(0, tau, points)
    pts = at(u, v) + rng.normal(0, 0.01, (points, 3))
    return verts, faces, pts


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    cli = os.environ.get("C2M_CLI")  # a prebuilt c2m_cli, else built here
    if not cli:
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "montedoro-geom", "--example", "c2m_cli"], cwd=ROOT, check=True)
        cli = target / "release" / "examples" / "c2m_cli"
    cc = shutil.which("CloudCompare")
    assert cc, "CloudCompare is not installed"
    work = Path(tempfile.mkdtemp(prefix="c2m_bench_"))
    verts, faces, pts = torus_scene(a.triangles, a.points)
    # float32 files so every tool reads the very same coordinates.
    verts, pts = verts.astype(np.float32).astype(np.float64), pts.astype(np.float32).astype(np.float64)
    write_ply_mesh(work / "mesh.ply", verts, faces)
    write_ply_points(work / "cloud.ply", pts)
    print(f"scene: {len(pts)} points, {len(faces)} triangles, threads={a.threads}, files in {work}")
    env = dict(os.environ, RAYON_NUM_THREADS=str(a.threads), QT_QPA_PLATFORM="offscreen", OMP_NUM_THREADS=str(a.threads))

    t = time.perf_counter()
    subprocess.run([str(cli), str(work / "cloud.ply"), str(work / "mesh.ply"), "--json", str(work / "ours.json"),
                    "--distances", str(work / "ours.f64")], env=env, check=True, stderr=subprocess.DEVNULL)
    ours_wall = time.perf_counter() - t
    ours = json.loads((work / "ours.json").read_text())
    d = np.fromfile(work / "ours.f64", dtype="<f8")

    t = time.perf_counter()
    cmd = [cc, "-SILENT", "-AUTO_SAVE", "OFF", "-NO_TIMESTAMP", "-C_EXPORT_FMT", "ASC", "-PREC", "12", "-SEP", "SPACE",
           "-ADD_HEADER", "-O", str(work / "cloud.ply"), "-O", str(work / "mesh.ply"), "-C2M_DIST",
           "-SAVE_CLOUDS", "FILE", str(work / "cc.asc")]
    taskset = shutil.which("taskset")
    if taskset:
        cmd = [taskset, "-c", ",".join(str(i) for i in range(a.threads))] + cmd
    subprocess.run(cmd, env=env, cwd=work, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cc_wall = time.perf_counter() - t
    ccd = np.loadtxt(work / "cc.asc", comments="//", usecols=3)

    import open3d as o3d

    t = time.perf_counter()
    scene = o3d.t.geometry.RaycastingScene()
    m = o3d.t.geometry.TriangleMesh()
    m.vertex.positions = o3d.core.Tensor(verts.astype(np.float32))
    m.triangle.indices = o3d.core.Tensor(faces.astype(np.int32))
    scene.add_triangles(m)
    od = scene.compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy().astype(np.float64)
    o3d_wall = time.perf_counter() - t

    diag = ours["mesh_bbox_diagonal"]
    s = ours["stats"]
    print(f"ours      : {ours_wall:7.2f} s wall (c2m {ours['c2m_seconds']:.2f} s, read {ours['read_seconds']:.2f} s) "
          f"mean={s['mean']:.9f} std={s['std']:.9f} max={s['max']:.9f} min={s['min']:.9f}")
    print(f"CloudCompare: {cc_wall:7.2f} s wall (incl. ASCII export of {len(ccd)} points) "
          f"mean={ccd.mean():.9f} std={ccd.std():.9f} max={ccd.max():.9f} min={ccd.min():.9f}")
    print(f"open3d    : {o3d_wall:7.2f} s wall (unsigned) mean|d|={od.mean():.9f} max={od.max():.9f}; ours mean|d|="
          f"{ours['unsigned_stats']['mean']:.9f}")
    print(f"agreement : max | |d|ours - |d|CC | = {np.abs(np.abs(d) - np.abs(ccd)).max():.3e}, vs open3d "
          f"{np.abs(np.abs(d) - od).max():.3e}; |Δmean| vs CC = {abs(s['mean'] - ccd.mean()) / diag:.2e}·diag, "
          f"sign flips {int(np.sum(np.sign(d) != np.sign(ccd)))}")


if __name__ == "__main__":
    main()
