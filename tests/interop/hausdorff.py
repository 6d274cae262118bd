"""Point-to-mesh distances in double precision for the peer benchmarks: MeshLab's Hausdorff
filter (pymeshlab), sampling exactly the given points. open3d's RaycastingScene works in float32,
whose rounding (about 1e-7 of the diagonal) is above the distances a light decimation or a
projected remesh leaves."""

import numpy as np


def point_distances(points, v, f, diag):
    """Mean and max distance (model units) from every one of `points` to the triangles (v, f)."""
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(np.asarray(points, np.float64), np.zeros((0, 3), np.int32)))
    ms.add_mesh(pymeshlab.Mesh(np.asarray(v, np.float64), np.asarray(f, np.int32)))
    # Points further than `maxdist` from the mesh are dropped silently, so it is far.
    r = ms.get_hausdorff_distance(
        sampledmesh=0, targetmesh=1, samplevert=True, sampleedge=False, sampleface=False,
        samplenum=len(points), maxdist=pymeshlab.PureValue(float(10.0 * diag)),
    )
    if r["n_samples"] != len(points):
        raise RuntimeError(f"distance measured at {r['n_samples']} of {len(points)} points")
    return float(r["mean"]), float(r["max"])
