"""NURBS evaluation and derivatives agree with geomdl 5.4 on random (seeded) curves and surfaces.

Our numbers come from the `nurbs_eval` example of montedoro-nurbs (JSON in, JSON out). Agreement is required to
1e-9 relative to the control-net size times the derivative scale (derivatives of order k scale like 1/h^k for
knot spans h, so each order is compared relative to the largest magnitude geomdl reports for it).
"""

import json
import os
import random
import subprocess
from pathlib import Path

import pytest

geomdl = pytest.importorskip("geomdl")
from geomdl import BSpline, NURBS  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TOL = 1e-9


def run_ours(cases):
    env = dict(os.environ)
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "montedoro-nurbs", "--example", "nurbs_eval"]
    out = subprocess.run(cmd, input=json.dumps({"cases": cases}), capture_output=True, text=True, cwd=ROOT, env=env,
                         check=True)
    return json.loads(out.stdout)["results"]


def knot_vector(rng, p, count):
    inner = count - p - 1
    vals = sorted(rng.uniform(0.05, 0.95) for _ in range(inner))
    # Repeat a knot now and then (multiplicity <= p).
    run = 1
    for i in range(1, len(vals)):
        if run < p and rng.random() < 0.25:
            vals[i] = vals[i - 1]
            run += 1
        else:
            run = 1
    return [0.0] * (p + 1) + vals + [1.0] * (p + 1)


def rand_points(rng, n):
    return [[rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-10, 10)] for _ in range(n)]


def params_1d(rng, knots, n):
    ps = [0.0, 1.0] + [rng.random() for _ in range(n)]
    # Include interior knots themselves (right-hand derivatives in both libraries).
    ps += [k for k in knots if 0.0 < k < 1.0][:3]
    return ps


def make_curve_cases(rng):
    cases = []
    for degree in range(1, 6):
        for rational in (False, True):
            for _ in range(3):
                count = degree + 1 + rng.randrange(0, 7)
                knots = knot_vector(rng, degree, count)
                pts = rand_points(rng, count)
                w = [rng.uniform(0.3, 3.0) for _ in range(count)] if rational else None
                cases.append({"kind": "curve", "degree": degree, "knots": knots, "control_points": pts, "weights": w,
                              "params": params_1d(rng, knots, 12), "order": min(3, degree + 1)})
    return cases


def make_surface_cases(rng):
    cases = []
    for degree_u in range(1, 6):
        for rational in (False, True):
            for _ in range(2):
                degree_v = rng.randrange(1, 6)
                cu = degree_u + 1 + rng.randrange(0, 4)
                cv = degree_v + 1 + rng.randrange(0, 4)
                ku, kv = knot_vector(rng, degree_u, cu), knot_vector(rng, degree_v, cv)
                pts = rand_points(rng, cu * cv)
                w = [rng.uniform(0.3, 3.0) for _ in range(cu * cv)] if rational else None
                params = [[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]] + [[rng.random(), rng.random()] for _ in range(10)]
                cases.append({"kind": "surface", "degree_u": degree_u, "degree_v": degree_v, "knots_u": ku,
                              "knots_v": kv, "count_u": cu, "count_v": cv, "control_points": pts, "weights": w,
                              "params": params, "order": 2})
    return cases


def geomdl_curve(case):
    if case["weights"] is None:
        c = BSpline.Curve()
        c.degree = case["degree"]
        c.ctrlpts = case["control_points"]
    else:
        c = NURBS.Curve()
        c.degree = case["degree"]
        c.ctrlptsw = [[x * w, y * w, z * w, w] for (x, y, z), w in zip(case["control_points"], case["weights"])]
    c.knotvector = case["knots"]
    return c


def geomdl_surface(case):
    s = BSpline.Surface() if case["weights"] is None else NURBS.Surface()
    s.degree_u = case["degree_u"]
    s.degree_v = case["degree_v"]
    if case["weights"] is None:
        pts = case["control_points"]
    else:
        pts = [[x * w, y * w, z * w, w] for (x, y, z), w in zip(case["control_points"], case["weights"])]
    # geomdl's flat list is u-major (v index fastest), the same layout as ours.
    s.set_ctrlpts(pts, case["count_u"], case["count_v"])
    s.knotvector_u = case["knots_u"]
    s.knotvector_v = case["knots_v"]
    return s


def close(ours, theirs, scale):
    return max(abs(a - b) for a, b in zip(ours, theirs)) <= TOL * scale


def test_curves_agree_with_geomdl():
    rng = random.Random(20240611)
    cases = make_curve_cases(rng)
    results = run_ours(cases)
    checked = 0
    for case, res in zip(cases, results):
        assert not isinstance(res, dict), res
        c = geomdl_curve(case)
        net = max(max(abs(v) for v in p) for p in case["control_points"])
        theirs_all = [c.derivatives(u, order=case["order"]) for u in case["params"]]
        for k in range(case["order"] + 1):
            kscale = max(net, max(max(abs(v) for v in t[k]) for t in theirs_all))
            for u, ours, theirs in zip(case["params"], res, theirs_all):
                assert close(ours[k], theirs[k], kscale), (case["degree"], case["weights"] is not None, u, k, ours[k],
                                                           theirs[k])
                checked += 1
    assert checked > 500


def test_surfaces_agree_with_geomdl():
    rng = random.Random(77)
    cases = make_surface_cases(rng)
    results = run_ours(cases)
    checked = 0
    for case, res in zip(cases, results):
        assert not isinstance(res, dict), res
        s = geomdl_surface(case)
        net = max(max(abs(v) for v in p) for p in case["control_points"])
        theirs_all = [s.derivatives(u, v, order=case["order"]) for u, v in case["params"]]
        for k in range(case["order"] + 1):
            for l in range(case["order"] + 1 - k):
                scale = max(net, max(max(abs(x) for x in t[k][l]) for t in theirs_all))
                for (u, v), ours, theirs in zip(case["params"], res, theirs_all):
                    assert close(ours[k][l], theirs[k][l], scale), (case["degree_u"], case["degree_v"],
                                                                   case["weights"] is not None, u, v, k, l,
                                                                   ours[k][l], theirs[k][l])
                    checked += 1
    assert checked > 500
