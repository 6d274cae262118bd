//! Patches mode: every rectangle of the layout ([`crate::layout`]) becomes one bicubic B-spline surface fitted to
//! its grid of mesh vertices with its boundary fixed to curves shared with its neighbours
//! ([`crate::watertight`]), so the patches meet exactly. A region whose fit fails (degenerate points) falls back
//! to per-face Catmull–Clark patches for its quads.

use crate::layout::Region;
use crate::per_face::{bezier_knots, corner_points, face_control_grid, interior_points};
use crate::topology::QuadTopology;
use crate::{FaceCell, PatchInfo, ToNurbsError};
use montedoro_nurbs::NurbsSurface;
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
    let bounds = crate::watertight::Boundaries::new(topo, regions, tol);
    let fitted: Vec<Option<Fitted>> = regions
        .par_iter()
        .enumerate()
        .map(|(ri, r)| crate::watertight::fit_region(topo, r, ri, &bounds, tol).map(|x| vec![x]))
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
