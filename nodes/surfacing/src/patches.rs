//! Patches mode: every rectangle of the layout ([`crate::layout`]) becomes one bicubic B-spline surface fitted to
//! its part of the mesh with its boundary fixed to curves shared with its neighbours ([`crate::watertight`]), so
//! the patches meet exactly. A patch that folds gets straight sides where that mends it. A region whose fit fails
//! (degenerate points) falls back to per-face Catmull–Clark patches for its quads.

use crate::layout::Region;
use crate::per_face::{bezier_knots, corner_points, face_control_grid, interior_points};
use crate::topology::QuadTopology;
use crate::watertight::{Boundaries, FittedRegion, folds};
use crate::{FaceCell, PatchInfo, ToNurbsError};
use montedoro_nurbs::NurbsSurface;
use rayon::prelude::*;

/// Surfaces, what each stands for, and the cell of every quad.
pub type Conversion = (Vec<NurbsSurface>, Vec<PatchInfo>, Vec<FaceCell>);

type Fitted = Vec<FittedRegion>;

/// A patch that folds (its surface turns against its quads, where a smooth side overshoots a
/// near-degenerate quad) gets straight sides: its lines become polylines and every patch along them
/// is refitted, so neighbours still share their curves exactly. A line whose straightening mends
/// none of the folded patches on it gets its smooth curve back (the fold is then in the quads
/// themselves, and straight sides would only cost accuracy).
fn straighten_folds(
    topo: &QuadTopology,
    n: usize,
    bounds: &mut Boundaries,
    fitted: &mut [Option<FittedRegion>],
    fit: &(dyn Fn(&Boundaries, usize) -> Option<FittedRegion> + Sync),
) {
    let folded = |f: &Option<FittedRegion>| f.as_ref().is_some_and(|f| folds(topo, f));
    let before: Vec<bool> = fitted.iter().map(folded).collect();
    // Which lines bound which region does not change when a line's curve does.
    let region_lines: Vec<Vec<usize>> = (0..n).map(|ri| bounds.lines_of(ri)).collect();
    let lines: std::collections::BTreeSet<usize> = (0..n)
        .filter(|&ri| before[ri])
        .flat_map(|ri| region_lines[ri].iter().copied())
        .collect();
    if lines.is_empty() {
        return;
    }
    let old: Vec<(usize, Option<montedoro_nurbs::NurbsCurve>)> = lines
        .iter()
        .map(|&li| (li, bounds.straighten(topo, li)))
        .collect();
    let on_lines = |set: &std::collections::BTreeSet<usize>| -> Vec<usize> {
        (0..n)
            .filter(|&ri| region_lines[ri].iter().any(|li| set.contains(li)))
            .collect()
    };
    let refit = |bounds: &Boundaries, fitted: &mut [Option<FittedRegion>], redo: &[usize]| {
        let new: Vec<(usize, Option<FittedRegion>)> =
            redo.par_iter().map(|&ri| (ri, fit(bounds, ri))).collect();
        for (ri, f) in new {
            fitted[ri] = f;
        }
    };
    refit(bounds, fitted, &on_lines(&lines));
    let mut back = std::collections::BTreeSet::new();
    for (li, curve) in old {
        let mended =
            (0..n).any(|ri| before[ri] && !folded(&fitted[ri]) && region_lines[ri].contains(&li));
        if !mended {
            bounds.restore(li, curve);
            back.insert(li);
        }
    }
    if !back.is_empty() {
        refit(bounds, fitted, &on_lines(&back));
    }
}

/// Fits every region to `tol` (metres, at the mesh vertices). Returns the surfaces, what each stands for, and
/// the cell of every quad (indexed by face).
pub fn fit_regions(
    topo: &QuadTopology,
    regions: &[Region],
    tol: f64,
) -> Result<Conversion, ToNurbsError> {
    let mut bounds = Boundaries::new(topo, regions, tol);
    let fit = |bounds: &Boundaries, ri: usize| {
        crate::watertight::fit_region(topo, &regions[ri], ri, bounds, tol)
    };
    let mut fitted: Vec<Option<FittedRegion>> = (0..regions.len())
        .into_par_iter()
        .map(|ri| fit(&bounds, ri))
        .collect();
    straighten_folds(topo, regions.len(), &mut bounds, &mut fitted, &fit);
    let fitted: Vec<Option<Fitted>> = fitted.into_iter().map(|f| f.map(|x| vec![x])).collect();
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
