#!/usr/bin/env python3
"""Reader throughput of montedoro-geom beside open3d (binary PLY) and laspy (LAZ), in one run.

Generates a binary PLY (x y z float + uchar rgb, 10M points by default) and a LAZ (point
format 3, 2M points by default) in a temporary folder, then times, best of N reads each:
our reader (the `io_read` example, built in release), open3d.io.read_point_cloud, laspy.read,
a plain `cat FILE > /dev/null` (page-cache read bandwidth) and a numpy memory copy (memory
bandwidth). Prints a table: seconds, points/s and MB/s for ours and the peer.

Usage: .venv/bin/python tests/interop/bench_io_peers.py [--ply-points N] [--laz-points N] [--reps N]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def gen_ply(path: Path, n: int) -> None:
    rng = np.random.default_rng(7)
    rec = np.empty(n, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
                             ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    for k in ("x", "y", "z"):
        rec[k] = rng.uniform(-50, 50, n).astype(np.float32)
    for k in ("red", "green", "blue"):
        rec[k] = rng.integers(0, 256, n, dtype=np.uint8)
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {n}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )
    with open(path, "wb") as f:
        f.write(header.encode())
        rec.tofile(f)


def gen_laz(path: Path, n: int) -> None:
    import laspy

    rng = np.random.default_rng(8)
    hdr = laspy.LasHeader(point_format=3, version="1.2")
    hdr.offsets = np.array([500000.0, 4200000.0, 0.0])
    hdr.scales = np.array([0.001, 0.001, 0.001])
    las = laspy.LasData(hdr)
    las.x = 500000.0 + rng.uniform(0, 100, n)
    las.y = 4200000.0 + rng.uniform(0, 100, n)
    las.z = rng.uniform(0, 30, n)
    las.intensity = rng.integers(0, 4096, n, dtype=np.uint16)
    las.gps_time = rng.uniform(0, 1e5, n)
    las.red = rng.integers(0, 65536, n, dtype=np.uint16)
    las.green = rng.integers(0, 65536, n, dtype=np.uint16)
    las.blue = rng.integers(0, 65536, n, dtype=np.uint16)
    las.write(str(path))


def our_binary() -> Path:
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "montedoro-geom", "--example", "io_read"],
        cwd=ROOT, check=True,
    )
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "examples" / "io_read"


def time_ours(binary: Path, path: Path, reps: int) -> tuple[float, int]:
    out = subprocess.run([str(binary), str(path), str(reps)], check=True,
                         capture_output=True, text=True).stdout
    fields = dict(kv.split("=") for kv in out.split())
    return float(fields["best"]), int(fields["points"])


def best_of(reps: int, f) -> tuple[float, int]:
    best, n = float("inf"), 0
    for _ in range(reps):
        t = time.perf_counter()
        n = f()
        best = min(best, time.perf_counter() - t)
    return best, n


def cat_seconds(path: Path, reps: int) -> float:
    return best_of(reps, lambda: subprocess.run(f"cat '{path}' > /dev/null", shell=True,
                                                check=True) and 0)[0]


def memcpy_gbs() -> float:
    a = np.ones(256 * 1024 * 1024 // 8)
    b = np.empty_like(a)
    t, _ = best_of(5, lambda: (np.copyto(b, a), 0)[1])
    return a.nbytes / t / 1e9


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ply-points", type=int, default=10_000_000)
    ap.add_argument("--laz-points", type=int, default=2_000_000)
    ap.add_argument("--reps", type=int, default=3)
    args = ap.parse_args()

    import laspy
    import open3d as o3d

    binary = our_binary()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        ply = Path(d) / "bench.ply"
        laz = Path(d) / "bench.laz"
        gen_ply(ply, args.ply_points)
        gen_laz(laz, args.laz_points)
        for path, peer_name, peer in [
            (ply, "open3d", lambda p=ply: len(o3d.io.read_point_cloud(str(p)).points)),
            (laz, "laspy", lambda p=laz: len(laspy.read(str(p)).points)),
        ]:
            mb = path.stat().st_size / 1e6
            cat_s = cat_seconds(path, args.reps)
            ours_s, ours_n = time_ours(binary, path, args.reps)
            peer_s, peer_n = best_of(args.reps, peer)
            if ours_n != peer_n:
                print(f"point counts differ on {path.name}: ours {ours_n}, {peer_name} {peer_n}")
                return 1
            rows.append((path.suffix[1:].upper(), ours_n, mb, ours_s, peer_name, peer_s, cat_s))
    bw = memcpy_gbs()
    print(f"{'file':5} {'points':>11} {'MB':>8} | {'ours s':>8} {'Mpts/s':>8} {'MB/s':>8} | "
          f"{'peer':7} {'peer s':>8} {'Mpts/s':>8} {'MB/s':>8} | {'ours/peer':>9} | {'cat MB/s':>9}")
    for kind, n, mb, ours_s, peer_name, peer_s, cat_s in rows:
        print(f"{kind:5} {n:>11,} {mb:>8.1f} | {ours_s:>8.3f} {n / ours_s / 1e6:>8.2f} "
              f"{mb / ours_s:>8.0f} | {peer_name:7} {peer_s:>8.3f} {n / peer_s / 1e6:>8.2f} "
              f"{mb / peer_s:>8.0f} | {peer_s / ours_s:>8.2f}x | {mb / cat_s:>9.0f}")
    print(f"memory copy bandwidth (numpy, 256 MiB): {bw:.1f} GB/s; cores: {os.cpu_count()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
