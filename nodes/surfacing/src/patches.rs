//! Patches mode: every rectangle of the layout ([`crate::layout`]) becomes one bicubic B-spline surface fitted by
//! separable least squares to its grid of mesh vertices
//! ([`montedoro_nurbs::skin::approximate_grid_to_tolerance`]). A region whose fit fails (degenerate points) falls
//! back to per-face Catmull–Clark patches for its quads.

use crate::layout::Region;
use crate::per_face::{bezier_knots, corner_points, face_control_grid, interior_points};
use crate::topology::QuadTopology;
use crate::{FaceCell, PatchInfo, ToNurbsError};
use glam::DVec3;
use montedoro_nurbs::NurbsSurface;
use montedoro_nurbs::skin::approximate_grid_to_tolerance;
use rayon::prelude::*;

/// Surfaces, what each stands for, and the cell of every quad.
pub type Conversion = (Vec<NurbsSurface>, Vec<PatchInfo>, Vec<FaceCell>);

type Fitted = Vec<(NurbsSurface, PatchInfo, Vec<(u32, FaceCell)>)>;

/// Fits every region to `tol` (metres, at the mesh vertices). Returns the surfaces, what each stands for, and
/// the cell of every quad (indexed by face).
pub fn fit_regions(
    topo: &QuadTopology,
    regions: &[Region],
    tol: f64,
) -> Result<Conversion, ToNurbsError> {
    let fitted: Vec<Option<Fitted>> = regions
        .par_iter()
        .map(|r| fit_region(topo, r, tol))
        .collect();
    // Per-face fallback data, computed only when needed.
    let need_fallback = fitted.iter().any(Option::is_none);
    let fallback = need_fallback.then(|| {
        let q = interior_points(topo);
        let c = corner_points(topo, &q);
        (q, c)
    });
    let mut surfaces = Vec::with_capacity(regions.len());
    let mut infos = Vec::with_capacity(regions.len());
    let mut cells = vec![
        FaceCell {
            surface: u32::MAX,
            rot: 0,
            u: [0.0, 1.0],
            v: [0.0, 1.0],
        };
        topo.quads.len()
    ];
    for (r, fit) in regions.iter().zip(fitted) {
        let items = match fit {
            Some(items) => items,
            None => {
                let Some((q, c)) = &fallback else {
                    continue;
                };
                let mut items = Vec::with_capacity(r.faces.len());
                for &(f, ..) in &r.faces {
                    let b = face_control_grid(topo, q, c, f as usize);
                    let s = NurbsSurface::new(
                        3,
                        3,
                        bezier_knots(),
                        bezier_knots(),
                        b.to_vec(),
                        4,
                        4,
                        None,
                    )
                    .map_err(|source| ToNurbsError::Surface {
                        surface: f as usize,
                        source,
                    })?;
                    let info = PatchInfo {
                        corners: topo.quads[f as usize],
                        size: [1, 1],
                        faces: vec![f],
                    };
                    let cell = FaceCell {
                        surface: 0,
                        rot: 0,
                        u: [0.0, 1.0],
                        v: [0.0, 1.0],
                    };
                    items.push((s, info, vec![(f, cell)]));
                }
                items
            }
        };
        for (s, info, fc) in items {
            let id = surfaces.len() as u32;
            for (f, mut cell) in fc {
                cell.surface = id;
                cells[f as usize] = cell;
            }
            surfaces.push(s);
            infos.push(info);
        }
    }
    Ok((surfaces, infos, cells))
}

/// Sub-rectangle `[i0, i1) x [j0, j1)` of a region's quads.
fn sub_region(r: &Region, i0: u32, i1: u32, j0: u32, j1: u32) -> Region {
    let (w, h) = (i1 - i0, j1 - j0);
    let mut grid = Vec::with_capacity(((w + 1) * (h + 1)) as usize);
    for a in i0..=i1 {
        for b in j0..=j1 {
            grid.push(r.grid[(a * (r.h + 1) + b) as usize]);
        }
    }
    let faces = r
        .faces
        .iter()
        .filter(|&&(_, _, i, j)| i >= i0 && i < i1 && j >= j0 && j < j1)
        .map(|&(f, rot, i, j)| (f, rot, i - i0, j - j0))
        .collect();
    Region { w, h, grid, faces }
}

/// A fit needing more than this share of the data count in a direction is close to interpolation, where
/// averaged parameters make the surface wave between the data; such regions are halved instead.
const MAX_CONTROL_SHARE: f64 = 0.85;

/// Fits one region, halving it (recursively) when the fit fails or nearly interpolates; `None` when a region
/// too small to halve cannot be fitted.
/// Fits the two halves of `r`, split across u (`split_u`) or v.
fn fit_halves(topo: &QuadTopology, r: &Region, split_u: bool, tol: f64) -> Option<Fitted> {
    let (a, b) = if split_u {
        let m = r.w / 2;
        (sub_region(r, 0, m, 0, r.h), sub_region(r, m, r.w, 0, r.h))
    } else {
        let m = r.h / 2;
        (sub_region(r, 0, r.w, 0, m), sub_region(r, 0, r.w, m, r.h))
    };
    let (fa, fb) = rayon::join(|| fit_region(topo, &a, tol), || fit_region(topo, &b, tol));
    let mut out = fa?;
    out.extend(fb?);
    Some(out)
}

fn fit_region(topo: &QuadTopology, r: &Region, tol: f64) -> Option<Fitted> {
    let (cu, cv) = (r.w as usize + 1, r.h as usize + 1);
    let points: Vec<DVec3> = r.grid.iter().map(|&v| topo.positions[v as usize]).collect();
    let fit = approximate_grid_to_tolerance(&points, cu, cv, 3, 3, tol).ok();
    let dense = |count: Option<usize>, data: usize| {
        count.is_none_or(|c| data >= 8 && c as f64 > MAX_CONTROL_SHARE * data as f64)
    };
    let dense_u = dense(fit.as_ref().map(|f| f.surface.count_u()), cu);
    let dense_v = dense(fit.as_ref().map(|f| f.surface.count_v()), cv);
    if (dense_u || dense_v) && (r.w >= 4 || r.h >= 4) {
        let split_u = (dense_u && (!dense_v || r.w >= r.h) && r.w >= 4) || r.h < 4;
        return fit_halves(topo, r, split_u, tol);
    }
    let fit = fit?;
    let (pu, pv) = (&fit.params_u, &fit.params_v);
    if pu.len() != cu || pv.len() != cv {
        return None;
    }
    let g = |a: usize, b: usize| r.grid[a * cv + b];
    // The fit is checked at its data points only; between them a least-squares surface with
    // nearly as many control points as data can ripple far away. Check every cell's centre
    // against its quad: a real surface bulges from a quad's centroid by a fraction of the quad's
    // size, a rippling fit by much more. Such a region is split, or falls back to per-face.
    let wild = r.faces.iter().any(|&(_, _, i, j)| {
        let (i, j) = (i as usize, j as usize);
        let c = [g(i, j), g(i + 1, j), g(i + 1, j + 1), g(i, j + 1)]
            .map(|v| topo.positions[v as usize]);
        let centroid = (c[0] + c[1] + c[2] + c[3]) * 0.25;
        let size = c[0].distance(c[2]).max(c[1].distance(c[3]));
        let s = fit
            .surface
            .point(0.5 * (pu[i] + pu[i + 1]), 0.5 * (pv[j] + pv[j + 1]));
        s.distance(centroid) > 0.5 * size + tol
    });
    if wild {
        if r.w >= 2 || r.h >= 2 {
            return fit_halves(topo, r, r.w >= r.h, tol);
        }
        return None;
    }
    let info = PatchInfo {
        corners: [g(0, 0), g(cu - 1, 0), g(cu - 1, cv - 1), g(0, cv - 1)],
        size: [r.w, r.h],
        faces: r.faces.iter().map(|f| f.0).collect(),
    };
    let cells = r
        .faces
        .iter()
        .map(|&(f, rot, i, j)| {
            let (i, j) = (i as usize, j as usize);
            (
                f,
                FaceCell {
                    surface: 0,
                    rot,
                    u: [pu[i], pu[i + 1]],
                    v: [pv[j], pv[j + 1]],
                },
            )
        })
        .collect();
    Some(vec![(fit.surface, info, cells)])
}
