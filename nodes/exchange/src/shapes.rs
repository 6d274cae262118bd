//! Reference NURBS shapes with known volumes and areas, for the exporters' tests, examples and benchmarks:
//! a box of six B-spline faces, a cylinder of four rational side patches and two rational caps, a bicubic
//! wavy sheet of Bézier patches and a single merged bicubic sheet.

use glam::DVec3;
use montedoro_nurbs::NurbsSurface;

/// A planar patch with corners `p00, p10, p01, p11`, raised to `degree` in both directions with one interior knot
/// at 0.5 in each (so the export writes real multi-span B-splines).
fn planar(p00: DVec3, p10: DVec3, p01: DVec3, p11: DVec3, degree: usize) -> Option<NurbsSurface> {
    let s = NurbsSurface::bilinear(p00, p10, p01, p11).ok()?;
    let d = degree.max(1) - 1;
    s.elevate_degree_u(d)
        .ok()?
        .elevate_degree_v(d)
        .ok()?
        .insert_knot_u(0.5, 1)
        .ok()?
        .insert_knot_v(0.5, 1)
        .ok()
}

/// Six faces of the axis-aligned box `[min, max]`, each a planar B-spline patch of `degree` (1..=5) with outward
/// normals `S_u x S_v`.
pub fn box_patches(min: DVec3, max: DVec3, degree: usize) -> Vec<NurbsSurface> {
    let c = |x: bool, y: bool, z: bool| {
        DVec3::new(
            if x { max.x } else { min.x },
            if y { max.y } else { min.y },
            if z { max.z } else { min.z },
        )
    };
    let (f, t) = (false, true);
    // (p00, p10, p01) chosen so (p10 - p00) x (p01 - p00) points outward.
    let faces = [
        (c(f, f, f), c(f, t, f), c(t, f, f), c(t, t, f)), // z = min, normal -z
        (c(f, f, t), c(t, f, t), c(f, t, t), c(t, t, t)), // z = max, +z
        (c(f, f, f), c(t, f, f), c(f, f, t), c(t, f, t)), // y = min, -y
        (c(f, t, f), c(f, t, t), c(t, t, f), c(t, t, t)), // y = max, +y
        (c(f, f, f), c(f, f, t), c(f, t, f), c(f, t, t)), // x = min, -x
        (c(t, f, f), c(t, t, f), c(t, f, t), c(t, t, t)), // x = max, +x
    ];
    faces
        .iter()
        .filter_map(|&(a, b, d, e)| planar(a, b, d, e, degree.clamp(1, 5)))
        .collect()
}

/// A closed cylinder (axis +z from `base`, `radius`, `height`) of six rational quadratic patches: four side
/// quarters (arcs between 45°, 135°, 225° and 315°, extruded) and two 3x3 caps bounded by the same four arcs.
/// Its volume is exactly `π r² h`.
pub fn cylinder_patches(base: DVec3, radius: f64, height: f64) -> Vec<NurbsSurface> {
    let w = std::f64::consts::FRAC_1_SQRT_2;
    let c = radius * w;
    let m = radius * std::f64::consts::SQRT_2;
    let up = DVec3::new(0.0, 0.0, height);
    // Corner points at 45° + 90° k and the arc control points between them.
    let corners = [
        DVec3::new(c, c, 0.0),
        DVec3::new(-c, c, 0.0),
        DVec3::new(-c, -c, 0.0),
        DVec3::new(c, -c, 0.0),
    ];
    let mids = [
        DVec3::new(0.0, m, 0.0),
        DVec3::new(-m, 0.0, 0.0),
        DVec3::new(0.0, -m, 0.0),
        DVec3::new(m, 0.0, 0.0),
    ];
    let k2 = vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
    let k1 = vec![0.0, 0.0, 1.0, 1.0];
    let mut out = Vec::new();
    for k in 0..4 {
        let (a, b, e) = (corners[k], mids[k], corners[(k + 1) % 4]);
        // u along the arc (counter-clockwise seen from +z), v up: S_u x S_v points outward.
        let pts = vec![
            base + a,
            base + a + up,
            base + b,
            base + b + up,
            base + e,
            base + e + up,
        ];
        if let Ok(s) = NurbsSurface::new(
            2,
            1,
            k2.clone(),
            k1.clone(),
            pts,
            3,
            2,
            Some(vec![1.0, 1.0, w, w, 1.0, 1.0]),
        ) {
            out.push(s);
        }
    }
    // Caps: grid (i, j), u along x, v along y. Corners: (0,0) = 225°, (2,0) = 315°, (2,2) = 45°, (0,2) = 135°.
    for (z, outward_up) in [(0.0, false), (height, true)] {
        let o = base + DVec3::new(0.0, 0.0, z);
        let grid = [
            [corners[2], mids[1], corners[1]], // i = 0: x = -c side, j = 0..2
            [mids[2], DVec3::ZERO, mids[0]],   // i = 1
            [corners[3], mids[3], corners[0]], // i = 2
        ];
        let wg = [[1.0, w, 1.0], [w, 0.5, w], [1.0, w, 1.0]];
        let mut pts = Vec::with_capacity(9);
        let mut ws = Vec::with_capacity(9);
        for i in 0..3 {
            for j in 0..3 {
                pts.push(o + grid[i][j]);
                ws.push(wg[i][j]);
            }
        }
        // S_u = +x, S_v = +y: normal +z; the bottom cap is transposed to point down.
        if let Ok(s) = NurbsSurface::new(2, 2, k2.clone(), k2.clone(), pts, 3, 3, Some(ws)) {
            out.push(if outward_up { s } else { s.transposed() });
        }
    }
    out
}

/// Height of the wavy sheet at `(x, y)`.
fn wave(x: f64, y: f64) -> f64 {
    0.1 * (1.3 * x).sin() * (0.7 * y).cos()
}

/// An open sheet of `nu x nv` bicubic Bézier patches of side `size` (one per cell, as a per-quad conversion gives),
/// control points on the graph of a smooth wave, so adjacent patches share boundary control rows exactly.
pub fn wavy_sheet(nu: usize, nv: usize, size: f64) -> Vec<NurbsSurface> {
    let k = vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
    let mut out = Vec::with_capacity(nu * nv);
    for a in 0..nu {
        for b in 0..nv {
            let mut pts = Vec::with_capacity(16);
            for i in 0..4 {
                for j in 0..4 {
                    let x = (a as f64 + i as f64 / 3.0) * size;
                    let y = (b as f64 + j as f64 / 3.0) * size;
                    pts.push(DVec3::new(x, y, wave(x, y)));
                }
            }
            if let Ok(s) = NurbsSurface::new(3, 3, k.clone(), k.clone(), pts, 4, 4, None) {
                out.push(s);
            }
        }
    }
    out
}

/// One bicubic B-spline surface over `nu x nv` uniform knot spans of side `size` (a merged patch layout).
pub fn merged_sheet(nu: usize, nv: usize, size: f64, offset: DVec3) -> Option<NurbsSurface> {
    let knots = |n: usize| {
        let mut k = vec![0.0; 4];
        k.extend((1..n).map(|i| i as f64 / n as f64));
        k.extend([1.0; 4]);
        k
    };
    let (cu, cv) = (nu + 3, nv + 3);
    let mut pts = Vec::with_capacity(cu * cv);
    for i in 0..cu {
        for j in 0..cv {
            let x = offset.x + (i as f64 / (cu - 1) as f64) * nu as f64 * size;
            let y = offset.y + (j as f64 / (cv - 1) as f64) * nv as f64 * size;
            pts.push(DVec3::new(x, y, offset.z + wave(x, y)));
        }
    }
    NurbsSurface::new(3, 3, knots(nu), knots(nv), pts, cu, cv, None).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_have_the_expected_patch_counts() {
        assert_eq!(box_patches(DVec3::ZERO, DVec3::ONE, 3).len(), 6);
        assert_eq!(cylinder_patches(DVec3::ZERO, 1.0, 1.0).len(), 6);
        assert_eq!(wavy_sheet(3, 2, 1.0).len(), 6);
        let cyl = cylinder_patches(DVec3::ZERO, 2.0, 1.0);
        // Side and cap boundaries lie on the circle.
        for s in &cyl {
            let p = s.point(0.5, 0.0);
            let r = p.truncate().length();
            assert!(r < 2.0 + 1e-12, "{r}");
        }
        let p = cyl[0].point(0.3, 0.5);
        assert!((p.truncate().length() - 2.0).abs() < 1e-12);
        assert!(merged_sheet(10, 5, 0.1, DVec3::ZERO).is_some());
    }
}
