"""CalculiX (ccx 2.20) solves the .inp models of montedoro-exchange's FEM export, with results checked against theory.

The `fem_demo` example writes the models and prints our numbers as JSON; ccx runs headless in a temp dir.
1. Cantilever plate (S4 shells, L = 2 m, b = 0.2 m, t = 0.02 m, steel) clamped at x = 0 under its own weight: tip
   deflection vs Euler-Bernoulli w = q L^4 / (8 E I), q = rho g b t, I = b t^3 / 12. Stated tolerance: within 3 %,
   and between the plate bound (1 - nu^2) w (anticlastic bending fully restrained) and 1.01 w. A clamped plate
   of b/L = 0.1 sits close to the beam value (measured 0.986 w at 40 x 4; the clamp restrains anticlastic
   curvature near the root, so it is slightly stiffer). Also S8R at 20 x 2.
2. Column via the solid route: our STEP box (0.2 x 0.2 x 2 m) -> gmsh C3D10 tetrahedra -> our .inp; the top's
   shortening vs rho g L^2 / (2 E) within 3 % (the fixed base also restrains Poisson contraction: slightly stiffer).
3. The synthetic statue as a bronze S6 shell fixed below the plinth top, under gravity: ccx exits 0 and writes
   .dat/.frd, displacements are finite and small, and the total z reaction balances the weight of the free nodes:
   CalculiX's RF leaves out the gravity load on fixed nodes (docs/interop.md), so we compare with
   (total_mass - fixed_mass) g, not with the total weight.
In every case the reaction total also checks the mass we report. Our .dat reader is compared with this file's.
"""

import json
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CCX = shutil.which("ccx")
if CCX is None:
    pytest.fail("CalculiX ccx is not installed: run .ci/setup-interop.sh", pytrace=False)


def demo(*args):
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "montedoro-exchange", "--example", "fem_demo", "--"]
    res = subprocess.run(cmd + [str(a) for a in args], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def ccx(job_dir, job="job"):
    t = time.perf_counter()
    res = subprocess.run([CCX, "-i", job], capture_output=True, text=True, cwd=job_dir, timeout=120)
    secs = time.perf_counter() - t
    out = res.stdout + res.stderr
    # ccx exits 0 even when it cannot read its input: also require no *ERROR and the result files.
    assert res.returncode == 0, out[-2000:]
    assert "*ERROR" not in out, out[-2000:]
    dat, frd = job_dir / f"{job}.dat", job_dir / f"{job}.frd"
    assert dat.stat().st_size > 0 and frd.stat().st_size > 0
    print(f"ccx {job_dir.name}: {secs:.2f} s")
    return dat


def parse_dat(path):
    """Independent parse of the .dat tables: displacements per node and total forces per set."""
    disp, totals, mode = {}, {}, None
    for line in path.read_text().splitlines():
        s = line.split()
        if not s:
            continue
        if line.strip().startswith("displacements"):
            mode = "u"
            continue
        if line.strip().startswith("total force"):
            mode = ("t", s[s.index("set") + 1])
            continue
        if line.strip().startswith("forces"):
            mode = None
            continue
        if mode == "u" and len(s) == 4:
            disp[int(s[0])] = [float(x) for x in s[1:]]
        elif isinstance(mode, tuple) and len(s) == 3:
            totals[mode[1]] = [float(x) for x in s]
            mode = None
    return disp, totals


def check_reader(dat, disp, totals):
    ours = demo("dat", dat)
    assert len(ours["displacements"]) == len(disp)
    for n, u in disp.items():
        assert ours["displacements"][str(n)] == pytest.approx(u, rel=1e-12, abs=1e-300)
    ours_totals = {k: v for k, v in ours["totals"]}
    assert ours_totals.keys() == totals.keys()
    for k, v in totals.items():
        assert ours_totals[k] == pytest.approx(v, rel=1e-12)


@pytest.mark.parametrize("nx,ny,order", [(40, 4, "auto"), (20, 2, "quadratic")])
def test_cantilever_plate(tmp_path, nx, ny, order):
    job = tmp_path / "job.inp"
    info = demo("cantilever", job, nx, ny, order)
    s = info["summary"]
    expect_type = "S4" if order == "auto" else "S8R"
    assert s["elements"] == {expect_type: nx * ny}
    assert s["total_mass"] == pytest.approx(7850 * 2.0 * 0.2 * 0.02, rel=1e-12)
    dat = ccx(tmp_path)
    disp, totals = parse_dat(dat)
    check_reader(dat, disp, totals)
    tip = sum(disp[n][2] for n in info["tip_nodes"]) / len(info["tip_nodes"])
    w = info["w_euler_bernoulli"]
    ratio = -tip / w
    print(f"cantilever {expect_type} {nx}x{ny}: tip {-tip:.6e} m, Euler-Bernoulli {w:.6e} m, ratio {ratio:.4f}")
    assert abs(ratio - 1) < 0.03
    assert info["plate_factor"] <= ratio <= 1.01
    # Reaction = weight less the consistent load on the clamped nodes.
    rz = totals["CLAMP"][2]
    free = (s["total_mass"] - s["fixed_mass"]) * 9.81
    assert rz == pytest.approx(free, rel=1e-4)
    assert abs(rz - info["weight"]) > 1.0  # the pitfall is real: RF is not the full weight


def test_column_tetrahedra_from_step(tmp_path):
    step = tmp_path / "column.step"
    demo("column-step", step)
    msh = tmp_path / "column.msh"
    res = subprocess.run([sys.executable, str(ROOT / "tests/interop/gmsh_tet_from_step.py"), str(step), str(msh),
                          "0.05", "--order", "2"], capture_output=True, text=True, check=True)
    g = json.loads(res.stdout)
    assert g["volumes"] == 1
    assert g["volume"] == pytest.approx(0.08, rel=1e-9)  # metres, not millimetres
    info = demo("column", tmp_path / "job.inp", msh)
    s = info["summary"]
    assert s["elements"]["C3D10"] == g["tets"]
    assert s["total_mass"] == pytest.approx(7850 * 0.08, rel=1e-9)
    dat = ccx(tmp_path)
    disp, totals = parse_dat(dat)
    top = [disp[n][2] for n in info["top_nodes"]]
    assert len(top) > 10
    mean = sum(top) / len(top)
    ratio = -mean / info["shortening"]
    print(f"column C3D10 ({g['tets']} tets): top {-mean:.6e} m, rho g L^2/(2E) {info['shortening']:.6e} m, "
          f"ratio {ratio:.4f}")
    assert abs(ratio - 1) < 0.03
    assert totals["FIXED"][2] == pytest.approx((s["total_mass"] - s["fixed_mass"]) * 9.81, rel=1e-4)


def test_statue_shell(tmp_path):
    info = demo("statue", tmp_path / "job.inp", 6000, 0.01)
    s = info["summary"]
    assert s["elements"] == {"S6": info["faces"]}
    assert 5000 <= info["faces"] <= 10000
    assert 0 < s["fixed_nodes"] < s["nodes"]
    dat = ccx(tmp_path)
    disp, totals = parse_dat(dat)
    assert len(disp) == s["nodes"]
    mags = [math.sqrt(sum(c * c for c in u)) for u in disp.values()]
    assert all(math.isfinite(m) for m in mags)
    umax = max(mags)
    g = info["g"]
    weight = s["total_mass"] * g
    free = (s["total_mass"] - s["fixed_mass"]) * g
    rz = totals["FIXED"][2]
    print(f"statue: {info['faces']} S6, {s['nodes']} nodes ({s['fixed_nodes']} fixed), mass {s['total_mass']:.1f} kg, "
          f"weight {weight:.1f} N, free-node weight {free:.1f} N, ccx reaction {rz:.1f} N, max |u| {umax:.3e} m")
    # A 1.8 m bronze figure on its own weight deflects by micrometres, never by millimetres.
    assert 0 < umax < 1e-4
    # The reaction balances the free nodes' weight, not the total weight. The expansion of the shells through
    # the thickness along averaged node normals (curved drapery, the plinth's right-angled edges) changes the
    # solved mass a little against our area x thickness: measured 2.6 %.
    assert rz == pytest.approx(free, rel=0.05)
    assert abs(rz - weight) > 0.3 * weight
    assert abs(totals["FIXED"][0]) < 1e-3 * weight and abs(totals["FIXED"][1]) < 1e-3 * weight
