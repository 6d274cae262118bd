"""Mesh repair side by side with pymeshfix and pymeshlab on the holed, non-manifold bunny, the
real bunny, the open Sceaux facade and a damaged copy of the armadillo.

Run: MONTEDORO_DECIMATE_CLI=path/to/decimate_cli .venv/bin/python tests/interop/bench_repair_peers.py [--quick]
(--quick: only the holed bunny.) Without MONTEDORO_DECIMATE_CLI it uses
target/release/examples/decimate_cli, (re)built from nodes/mesh/examples/decimate_cli.rs (release)
as bench_decimate_peers.py does. Ours is `decimate_cli IN OUT --repair` (default RepairOptions). The peers:
pymeshfix `MeshFix(v, f).repair()` (fills every hole, keeps the largest component, removes
self-intersections) and a pymeshlab cleaning chain (duplicate vertices and faces, null faces,
unreferenced vertices, non-manifold edges by removing faces, non-manifold vertices by
splitting, close holes up to 1000 edges, coherent re-orientation; failed filters are listed).

Every result, ours and the peers', is measured by the same code below:
- faces out; non-manifold edges (more than 2 faces); non-manifold vertices (on such an edge, or
  whose faces form more than one fan);
- boundary loops left (components of the boundary-edge graph, so loops touching at a vertex
  count as one), those of at most 1000 edges, and the longest loop's edge count;
- orientation conflicts (2-face edges traversed the same way by both faces) and, for closed
  results, outward (signed volume > 0);
- self-intersecting faces: pymeshlab's per-face selection on the result, and in brackets after
  merging coincident vertices (faces that only touch at copies made by splitting or cutting
  then no longer count);
- max and mean distance from the result (its vertices and face centroids, so patches without
  new vertices count too) to the input surface, and the max distance from the input's vertices
  to the result (input→result: input surface lost or moved), open3d RaycastingScene, as
  fractions of the input's bounding-box diagonal; "surface kept" is input→result max ≤ 1e-2.
  A patch over a wide hole necessarily lies away from the input (up to about its radius);
- on Sceaux, whether the outer boundary (the input's longest loop) is still the result's longest
  loop, perimeter within 5 %;
- time of the algorithm alone (ours: the "seconds" the CLI prints; peers: the repair calls).
The damaged armadillo is made here with a fixed seed: 10 separate disc holes of 5-60 boundary
edges punched, 50 faces duplicated, 5 non-manifold fins (a triangle on an existing edge), 1 % of
the faces flipped, 4 floating components of 4 faces; for it the distances to the undamaged
original are printed as well. Prints one markdown table and a verdict per input.
Reads ../shared/data; prints "skipped: ../shared/data not present" when it is missing.
"""

import json
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

import bench_decimate_peers as decimate_bench
from bench_decimate_peers import DATA, load

MESHES = [
    ("bunny-holes", "meshes/pymeshfix_StanfordBunny_holes.ply"),
    ("bun_zipper", "stanford_bunny/reconstruction/bun_zipper.ply"),
    ("sceaux-tin", "buildings/sceaux_castle_mesh_refine.ply"),
]
DAMAGE_SOURCE = "meshes/armadillo_libigl.obj"
CLI = os.environ.get("MONTEDORO_DECIMATE_CLI") or decimate_bench.CLI
MAX_HOLE_EDGES = 1000  # ours' default, and the maxholesize given to pymeshlab
MAX_HOLE_DIAMETER = 0.25  # ours' default, fraction of the bounding-box diagonal
OUTER_FRACTION = 0.5  # ours' default: a loop this wide (of the bbox diagonal) is an outer boundary
TOLERANCE = 1e-2  # input→result max distance, of the diagonal, called "surface kept"


def build_cli():
    if "MONTEDORO_DECIMATE_CLI" not in os.environ:
        decimate_bench.build_cli()


def save(path, v, f):
    import trimesh

    trimesh.Trimesh(v, f, process=False).export(path)


def diagonal(v):
    return float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))


def components(n, a, b):
    """Connected-component labels of n nodes joined by the links a[i]-b[i] (hooking and pointer
    jumping, vectorised). Each label is the smallest node of its component."""
    parent = np.arange(n)
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    while True:
        pa, pb = parent[a], parent[b]
        diff = pa != pb
        if not diff.any():
            return parent
        lo, hi = np.minimum(pa[diff], pb[diff]), np.maximum(pa[diff], pb[diff])
        np.minimum.at(parent, hi, lo)
        while True:
            nxt = parent[parent]
            if np.array_equal(nxt, parent):
                break
            parent = nxt


def half_edges(f):
    """The triangles' half-edges sorted by undirected edge: (forward (goes from the smaller vertex
    to the larger), corner of the smaller vertex, corner of the larger one, start and size of
    each edge's group, smaller vertex, larger vertex). Corner c is vertex c % 3 of face c // 3."""
    nf = len(f)
    a = f.reshape(-1)
    b = f[:, [1, 2, 0]].reshape(-1)
    ca = np.arange(3 * nf)
    cb = (np.arange(nf)[:, None] * 3 + np.array([1, 2, 0])).reshape(-1)
    keep = a != b
    a, b, ca, cb = a[keep], b[keep], ca[keep], cb[keep]
    fwd = a < b
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    clo, chi = np.where(fwd, ca, cb), np.where(fwd, cb, ca)
    key = lo * (int(f.max()) + 1) + hi
    order = np.argsort(key, kind="stable")
    key, fwd, clo, chi, lo, hi = key[order], fwd[order], clo[order], chi[order], lo[order], hi[order]
    _, start, count = np.unique(key, return_index=True, return_counts=True)
    return fwd, clo, chi, start, count, lo, hi


def measure_topology(v, f):
    """Non-manifold edges and vertices, orientation conflicts, boundary loops and signed volume."""
    out = {"faces": len(f)}
    if len(f) == 0:
        out.update(nm_edges=0, nm_vertices=0, conflicts=0, loops=[], volume=0.0, closed=False)
        return out
    fwd, clo, chi, start, count, lo, hi = half_edges(f)
    out["nm_edges"] = int((count > 2).sum())
    # Orientation: the two faces of a manifold edge must traverse it in opposite directions.
    two = start[count == 2]
    out["conflicts"] = int((fwd[two] == fwd[two + 1]).sum())
    # Fans: corners around a vertex joined across its manifold edges.
    corners = f.reshape(-1)
    labels = components(
        len(corners), np.concatenate([clo[two], chi[two]]), np.concatenate([clo[two + 1], chi[two + 1]])
    )
    pairs = np.unique(corners * len(corners) + labels)
    fans = np.bincount(pairs // len(corners), minlength=len(v))
    bad = fans > 1
    nm = start[count > 2]
    bad[lo[nm]] = True
    bad[hi[nm]] = True
    out["nm_vertices"] = int(bad.sum())
    # Boundary loops: components of the boundary-edge graph.
    one = start[count == 1]
    ba, bb = lo[one], hi[one]
    loops = []
    if len(one):
        lab = components(len(v), ba, bb)[ba]
        uniq, inv, n_edges = np.unique(lab, return_inverse=True, return_counts=True)
        length = np.linalg.norm(v[ba] - v[bb], axis=1)
        perim = np.bincount(inv, weights=length)
        for i in range(len(uniq)):
            idx = np.concatenate([ba[inv == i], bb[inv == i]])
            loops.append({"edges": int(n_edges[i]), "perimeter": float(perim[i]), "diameter": diagonal(v[idx])})
        loops.sort(key=lambda lp: -lp["edges"])
    out["loops"] = loops
    out["closed"] = not loops and out["nm_edges"] == 0
    p0, p1, p2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    out["volume"] = float(np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum() / 6.0)
    return out


def self_intersecting_faces(v, f):
    """Faces pymeshlab selects as self-intersecting: on the result as it is, and after merging
    coincident vertices (so faces that only touch at the copies made by splitting or cutting
    are not counted)."""
    import pymeshlab

    counts = []
    for weld in (False, True):
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(v.astype(np.float64), f.astype(np.int32)))
        try:
            if weld:
                ms.meshing_remove_duplicate_vertices()
            ms.compute_selection_by_self_intersections_per_face()
            counts.append(int(ms.current_mesh().selected_face_number()))
        except Exception as e:  # report, do not abort the bench
            print(f"# self-intersection check failed: {e}")
            counts.append(-1)
    return counts


def samples(v, f):
    """The points of a result that are measured: its (referenced) vertices and face centroids
    (the centroids catch patches that add no vertex)."""
    if len(f) == 0:
        return v[:0]
    return np.concatenate([v[np.unique(f)], v[f].mean(axis=1)])


class Surface:
    """Distance queries to a triangle surface (coordinates shifted to its centre, so float32
    keeps its precision), as fractions of its bounding-box diagonal unless told another."""

    def __init__(self, v, f):
        import open3d as o3d

        self.o3d = o3d
        self.centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
        self.diag = diagonal(v)
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(
            o3d.core.Tensor((v - self.centre).astype(np.float32)), o3d.core.Tensor(f.astype(np.uint32))
        )

    def distance(self, points, diag=None):
        """(max, mean) distance of the points to the surface."""
        if len(points) == 0:
            return float("nan"), float("nan")
        q = self.o3d.core.Tensor((points - self.centre).astype(np.float32))
        d = self.scene.compute_distance(q).numpy() / (diag or self.diag)
        return float(d.max()), float(d.mean())


# --- the tools --------------------------------------------------------------------------------


def run_ours(path):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "out.ply")
        res = subprocess.run([CLI, path, out, "--repair"], capture_output=True, text=True, check=True)
        info = json.loads(res.stdout.strip().splitlines()[-1])
        v, f = load(out)
    report = {k: int(x) for k, x in re.findall(r"(\w+): (\d+)", info.get("report", ""))}
    return v, f, float(info["seconds"]), report


def run_pymeshfix(v, f):
    import pymeshfix

    mf = pymeshfix.MeshFix(v.astype(np.float64), f.astype(np.int32))
    t = time.perf_counter()
    mf.repair()
    dt = time.perf_counter() - t
    return np.asarray(mf.points, dtype=np.float64), np.asarray(mf.faces, dtype=np.int64), dt


PYMESHLAB_CHAIN = [
    ("meshing_remove_duplicate_vertices", {}),
    ("meshing_remove_duplicate_faces", {}),
    ("meshing_remove_null_faces", {}),
    ("meshing_remove_unreferenced_vertices", {}),
    ("meshing_repair_non_manifold_edges", {"method": "Remove Faces"}),
    ("meshing_repair_non_manifold_vertices", {"vertdispratio": 0.0}),
    ("meshing_close_holes", {"maxholesize": MAX_HOLE_EDGES}),
    ("meshing_re_orient_faces_coherently", {}),
]


def run_pymeshlab(v, f):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(v.astype(np.float64), f.astype(np.int32)))
    failed = []
    dt = 0.0
    for name, kw in PYMESHLAB_CHAIN:
        t = time.perf_counter()
        try:
            getattr(ms, name)(**kw)
        except Exception as e:  # a failed filter is reported, the chain goes on
            failed.append(f"{name}: {str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__}")
        dt += time.perf_counter() - t
    m = ms.current_mesh()
    return m.vertex_matrix().astype(np.float64), m.face_matrix().astype(np.int64), dt, failed


# --- the damaged input ------------------------------------------------------------------------


def face_normals(v, f):
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]


def damage(v, f, seed=20240611, holes=10, duplicates=50, fins=5, flip_fraction=0.01, floaters=4):
    """A damaged copy of the closed mesh (v, f) and the number of holes punched. Holes are
    discs of faces around random vertices (aimed at 5-60 boundary edges), separated, each a
    single simple loop; duplicates and fins avoid the hole rims."""
    rng = np.random.default_rng(seed)
    diag = diagonal(v)
    _, clo, _, start, count, lo, hi = half_edges(f)
    mean_len = float(np.linalg.norm(v[lo[start]] - v[hi[start]], axis=1).mean())
    centroids = v[f].mean(axis=1)
    # Face adjacency through shared edges.
    two = start[count == 2]
    fa, fb = clo[two] // 3, clo[two + 1] // 3
    nbrs = [[] for _ in range(len(f))]
    for x, y in zip(fa.tolist(), fb.tolist()):
        nbrs[x].append(y)
        nbrs[y].append(x)
    vert_faces = [[] for _ in range(len(v))]
    for i, tri in enumerate(f.tolist()):
        for x in tri:
            vert_faces[x].append(i)
    removed = np.zeros(len(f), dtype=bool)
    taken = []  # (centre, radius) of the holes so far
    punched = 0
    tries = 0
    while punched < holes and tries < 1000:
        tries += 1
        target = rng.integers(5, 61)
        radius = target * mean_len / (2.0 * np.pi)
        seed_v = int(rng.integers(len(v)))
        c = v[seed_v]
        if any(np.linalg.norm(c - c2) < radius + r2 + 4.0 * mean_len for c2, r2 in taken):
            continue
        # Faces grown from the seed's star while their centroids stay within the radius.
        region = set(vert_faces[seed_v])
        stack = list(region)
        while stack:
            g = stack.pop()
            for h in nbrs[g]:
                if h not in region and np.linalg.norm(centroids[h] - c) < radius:
                    region.add(h)
                    stack.append(h)
        trial = removed.copy()
        trial[list(region)] = True
        topo = measure_topology(v, f[~trial])
        # Accept only if every hole is one simple loop (no touching loops, no cut handle).
        if len(topo["loops"]) != punched + 1 or topo["nm_vertices"] or topo["conflicts"]:
            continue
        if not all(5 <= lp["edges"] <= 60 for lp in topo["loops"]):
            continue
        removed = trial
        taken.append((c, radius))
        punched += 1
    fk = f[~removed]
    rim = np.zeros(len(v), dtype=bool)
    _, _, _, start, count, lo, hi = half_edges(fk)
    one = start[count == 1]
    rim[lo[one]] = True
    rim[hi[one]] = True
    away = np.flatnonzero(~rim[fk].any(axis=1))
    # Duplicated faces (same corners, rotated start).
    pick = rng.choice(away, size=duplicates, replace=False)
    dups = np.stack([np.roll(fk[i], int(rng.integers(3))) for i in pick])
    # Fins: an extra triangle standing on an existing interior edge.
    rest = np.setdiff1d(away, pick)
    nrm = face_normals(v, fk)
    new_v, new_f = [], []
    for i in rng.choice(rest, size=fins, replace=False):
        a, b = fk[i, 0], fk[i, 1]
        top = 0.5 * (v[a] + v[b]) + nrm[i] * 0.8 * np.linalg.norm(v[a] - v[b])
        new_v.append(top)
        new_f.append([b, a, len(v) + len(new_v) - 1])
    # Flipped faces.
    flip = rng.choice(len(fk), size=max(1, int(round(flip_fraction * len(fk)))), replace=False)
    fk = fk.copy()
    fk[flip] = fk[flip][:, ::-1]
    # Tiny floating components: tetrahedra and small strips off the surface.
    for k in range(floaters):
        i = int(rng.choice(away))
        base = centroids[~removed][i] + nrm[i] * 0.03 * diag
        s = 1.5 * mean_len
        o = len(v) + len(new_v)
        if k % 2 == 0:
            pts = base + s * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
            tris = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]
        else:
            pts = base + s * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0], [1, 2, 0]], dtype=float)
            tris = [[0, 1, 2], [1, 3, 2], [2, 3, 4], [3, 5, 4]]
        new_v.extend(pts)
        new_f.extend((np.array(tris) + o).tolist())
    v2 = np.concatenate([v, np.array(new_v)])
    f2 = np.concatenate([fk, dups, np.array(new_f, dtype=np.int64)])
    # Drop the vertices inside the holes.
    used = np.unique(f2)
    remap = np.full(len(v2), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return v2[used], remap[f2], punched


# --- the table --------------------------------------------------------------------------------


def measure(name, tool, v, f, dt, v0, f0, surface, original=None):
    """One table row. `surface` is the input's; `original` the undamaged mesh (v, f, Surface)
    of a damaged input."""
    topo = measure_topology(v, f)
    mx, mean = surface.distance(samples(v, f))
    result = Surface(v, f) if len(f) else None
    in_out = result.distance(v0[np.unique(f0)], diag=surface.diag)[0] if result else float("nan")
    small = [
        lp for lp in topo["loops"] if lp["edges"] <= MAX_HOLE_EDGES and lp["diameter"] <= MAX_HOLE_DIAMETER * surface.diag
    ]
    row = {
        "mesh": name,
        "tool": tool,
        "topo": topo,
        "small_loops": small,
        "self_int": self_intersecting_faces(v, f),
        "max": mx,
        "mean": mean,
        "in_out": in_out,
        "seconds": dt,
    }
    if original is not None and result is not None:
        vo, _, so = original
        row["orig_max"], row["orig_mean"] = so.distance(samples(v, f))
        row["orig_in_out"] = result.distance(vo, diag=so.diag)[0]
    return row


def print_table(rows):
    cols = [
        "input", "tool", "faces out", "nm edges", "nm vertices", "loops left (≤1000 edges)",
        "longest loop edges", "orientation conflicts", "outward", "self-int faces (welded)",
        "max dist", "mean dist", "max dist in→out", "seconds",
    ]
    print("| " + " | ".join(cols) + " |")
    print("|" + "|".join("---" if i < 2 else "---:" for i in range(len(cols))) + "|")
    for r in rows:
        t = r["topo"]
        loops = t["loops"]
        n_small = sum(1 for lp in loops if lp["edges"] <= MAX_HOLE_EDGES)
        outward = ("yes" if t["volume"] > 0 else "no") if t["closed"] else "open"
        secs = "—" if r["seconds"] is None else f"{r['seconds']:.3f}"
        raw, welded = (str(c) if c >= 0 else "n/a" for c in r["self_int"])
        cells = [
            r["mesh"], r["tool"], str(t["faces"]), str(t["nm_edges"]), str(t["nm_vertices"]),
            f"{len(loops)} ({n_small})", str(loops[0]["edges"]) if loops else "0", str(t["conflicts"]),
            outward, f"{raw} ({welded})", f"{r['max']:.2e}", f"{r['mean']:.2e}", f"{r['in_out']:.2e}", secs,
        ]
        print("| " + " | ".join(cells) + " |")


def outer_kept(row, outer0):
    """(kept, relative perimeter change): the input's outer boundary (its longest loop) is kept
    when the result's longest loop has its perimeter within 5 %."""
    loops = row["topo"]["loops"]
    if not loops:
        return False, 1.0
    rel = abs(loops[0]["perimeter"] - outer0["perimeter"]) / outer0["perimeter"]
    return rel <= 0.05, rel


def holes_left(row, outer0):
    """Loops under the fill thresholds left open, not counting a kept outer boundary."""
    small = row["small_loops"]
    if outer0 is not None and outer_kept(row, outer0)[0]:
        small = [lp for lp in small if lp is not row["topo"]["loops"][0]]
    return len(small)


def yes(c):
    return "yes" if c else "NO"


def verdict(rows, name, outer0, punched, report, failed, widest):
    print(f"\n**{name}**" + (f" (widest input boundary loop, not the outer one: {widest:.2e} diag)" if widest else ""))
    for r in rows:
        if r["mesh"] != name or r["tool"] == "(input)":
            continue
        t = r["topo"]
        inward = t["closed"] and t["volume"] <= 0
        left = holes_left(r, outer0)
        parts = [
            f"manifold {yes(t['nm_edges'] == 0 and t['nm_vertices'] == 0)} ({t['nm_edges']} e, {t['nm_vertices']} v)",
            f"oriented {yes(t['conflicts'] == 0 and not inward)} ({t['conflicts']} conflicts"
            + (", closed and inward" if inward else "")
            + ")",
            f"holes filled {yes(left == 0)} ({left} under the threshold left"
            + (f", of {punched} punched" if punched is not None else "")
            + ")",
            # The input surface must stay where it was (input→result); a patch over a wide hole
            # lies away from the input by up to the hole's radius (result→input), by construction.
            f"surface kept {yes(r['in_out'] <= TOLERANCE)} (input→result max {r['in_out']:.2e} diag, "
            f"dropped floaters included; result→input max {r['max']:.2e}, the patches over the holes)",
        ]
        if outer0 is not None:
            kept, rel = outer_kept(r, outer0)
            parts.append(
                f"outer boundary kept {yes(kept)} ("
                + (f"perimeter off by {100 * rel:.1f} %" if t["loops"] else "no loop left")
                + ")"
            )
        if "orig_max" in r:
            parts.append(
                f"vs the undamaged original: max {r['orig_max']:.2e}, mean {r['orig_mean']:.2e}, "
                f"original→result {r['orig_in_out']:.2e}"
            )
        print(f"- {r['tool']}: " + "; ".join(parts))
    keys = ["holes_filled", "holes_too_large", "outer_boundaries_kept", "non_manifold_edges",
            "split_vertices", "self_intersections", "intersecting_faces_removed", "flipped_faces",
            "small_components", "patch_faces"]
    print("- ours' report: " + ", ".join(f"{k} {report.get(k, '?')}" for k in keys))
    print("- pymeshlab filters that failed: " + ("; ".join(failed) if failed else "none"))


def main():
    if not os.path.isdir(DATA):
        print("skipped: ../shared/data not present")
        return 0
    quick = "--quick" in sys.argv
    build_cli()
    tmp = tempfile.TemporaryDirectory()
    inputs = [(name, os.path.join(DATA, rel), None, None) for name, rel in (MESHES[:1] if quick else MESHES)]
    if not quick:
        vo, fo = load(os.path.join(DATA, DAMAGE_SOURCE))
        vd, fd, punched = damage(vo, fo)
        path = os.path.join(tmp.name, "armadillo_damaged.ply")
        save(path, vd, fd)
        inputs.append(("armadillo-damaged", path, punched, (vo, fo, Surface(vo, fo))))
    rows = []
    notes = []
    for name, path, punched, original in inputs:
        v0, f0 = load(path)
        surface = Surface(v0, f0)
        rows.append(measure(name, "(input)", v0, f0, None, v0, f0, surface))
        loops0 = rows[-1]["topo"]["loops"]
        outer0 = loops0[0] if loops0 and loops0[0]["diameter"] >= OUTER_FRACTION * surface.diag else None
        holes0 = [lp["diameter"] for lp in loops0 if lp is not outer0]
        v, f, dt, report = run_ours(path)
        results = [("ours", v, f, dt)]
        v, f, dt = run_pymeshfix(v0, f0)
        results.append(("pymeshfix", v, f, dt))
        v, f, dt, failed = run_pymeshlab(v0, f0)
        results.append(("pymeshlab", v, f, dt))
        for tool, v, f, dt in results:
            rows.append(measure(name, tool, v, f, dt, v0, f0, surface, original))
            if dt > 30:
                print(f"# {name}: {tool} took {dt:.1f} s", flush=True)
        print(
            f"# {name}: input {len(f0)} faces, {len(loops0)} boundary loops"
            + (f" (outer boundary {outer0['edges']} edges, perimeter {outer0['perimeter']:.3f})" if outer0 else "")
            + (f", {punched} holes punched" if punched is not None else ""),
            flush=True,
        )
        notes.append((name, outer0, punched, report, failed, max(holes0, default=0.0) / surface.diag))
    print()
    print_table(rows)
    for note in notes:
        verdict(rows, *note)
    return 0


if __name__ == "__main__":
    sys.exit(main())
