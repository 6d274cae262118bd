//! Pulling the output onto input points it misses.
//!
//! Projection and relaxation put every output vertex on the input, but the faces between them
//! can still cut off what is smaller than a quad: the tip of a horn, a claw, the rim of a thin
//! fold. There the input is far from the output although no output vertex is far from the input,
//! and the symmetric (Hausdorff) distance is set by those points. The nearest output vertex of
//! such a point moves onto it (or halfway, on the input), when that turns no face, leaves every
//! corner convex and uncovers no input point its faces covered.

use super::work::{FEATURE, SMOOTH, Surface};
use super::{FOLD_OVER_COS, Poly, face_folded, newell};
use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_geom::spatial::{TriangleBvh, closest_point_on_triangle};
use rayon::prelude::*;

/// An input point is missed when it lies further from the output than this share of the
/// nearest output face's mean side (or of the mean side of all faces, if smaller: big flat
/// quads beside a rounded rim would otherwise miss it by more than small quads may).
const MISS_RATIO: f64 = 0.2;

/// How far from the output an input point may lie: [`MISS_RATIO`] of the local face side, or
/// of the mean side `mean_side` where that is smaller.
#[derive(Clone, Copy)]
struct Threshold {
    mean_side: f64,
}

impl Threshold {
    fn of(self, side: f64) -> f64 {
        MISS_RATIO * side.min(self.mean_side)
    }
}

/// Rounds of snapping: a vertex moved in one round can leave its neighbours' faces missing the
/// rest of a long tip, which the next round's distances see.
const ROUNDS: usize = 6;

/// Moves output vertices onto the input points (`input`, triangles `input_tris` in the order of
/// `surface`'s hierarchy; `on_feature` marks points on creases and boundaries) that the output misses, the farthest first, one vertex per neighbourhood a
/// round. Returns the vertices moved.
pub(super) fn snap_missed(
    poly: &mut Poly,
    input: &[DVec3],
    input_tris: &[[u32; 3]],
    on_feature: &[bool],
    surface: &Surface<'_>,
) -> usize {
    let n = poly.pos.len();
    let faces_of = poly.faces_of();
    let mean_side = (0..poly.faces.len())
        .map(|fi| face_side(poly, fi))
        .sum::<f64>()
        / poly.faces.len().max(1) as f64;
    if mean_side <= 0.0 || !mean_side.is_finite() {
        return 0;
    }
    let threshold = Threshold { mean_side };
    let mut total = 0;
    // Vertices already snapped stay: moving them again would trade one missed point for another.
    let mut snapped = vec![false; n];
    // The input points to look at: all at first; then those missed before and those near a
    // moved vertex, the only ones whose distance a round can change.
    let mut check: Vec<u32> = (0..input.len() as u32).collect();
    for round in 0..ROUNDS {
        let bvh = TriangleBvh::new(&Mesh {
            positions: poly.pos.clone(),
            faces: poly.faces.clone(),
            ..Default::default()
        });
        let mut moved: Vec<u32> = Vec::new();
        if round == 0 {
            moved = pull_strays(poly, &faces_of, surface, &bvh, threshold);
        }
        // A point this close to the output is not missed unless its face is under half the
        // mean size, and the bounded query is cheap.
        let radius = 0.5 * MISS_RATIO * mean_side;
        let mut missed: Vec<(f64, u32, u32)> = check
            .par_iter()
            .filter_map(|&i| {
                let p = input[i as usize];
                if bvh.closest_within(p, radius).is_some() {
                    return None;
                }
                let hit = bvh.closest(p)?;
                let d = hit.point.distance(p);
                (d > threshold.of(face_side(poly, hit.face))).then_some((d, i, hit.face as u32))
            })
            .collect();
        missed.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut locked = vec![false; n];
        for &(miss, i, fi) in &missed {
            let p = input[i as usize];
            let mut candidates: Vec<u32> = poly
                .faces
                .face(fi as usize)
                .iter()
                .copied()
                .filter(|&v| {
                    // A crease vertex stays on its crease: it moves onto crease points only.
                    let c = poly.class[v as usize];
                    let movable = c == SMOOTH || (c == FEATURE && on_feature[i as usize]);
                    movable && !locked[v as usize] && !snapped[v as usize]
                })
                .collect();
            candidates.sort_by(|&a, &b| {
                let (da, db) = (
                    poly.pos[a as usize].distance(p),
                    poly.pos[b as usize].distance(p),
                );
                da.total_cmp(&db).then(a.cmp(&b))
            });
            // The nearest corner onto the point, else another corner, else halfway (on the
            // surface), which the next round can take further.
            let tries = candidates
                .iter()
                .map(|&v| (v, true))
                .chain(candidates.iter().map(|&v| (v, false)));
            for (v, full) in tries {
                let around = &faces_of[v as usize];
                let Some(q) = (if full {
                    Some(p)
                } else {
                    halfway(poly, around, v, p, surface)
                }) else {
                    continue;
                };
                if try_move(
                    poly, &faces_of, around, v, q, surface, &bvh, threshold, miss,
                ) {
                    snapped[v as usize] = full;
                    moved.push(v);
                    // Its neighbours wait for the next round's distances.
                    for &g in around {
                        for &w in poly.faces.face(g as usize) {
                            locked[w as usize] = true;
                        }
                    }
                    break;
                }
            }
        }
        total += moved.len();
        if moved.is_empty() {
            break;
        }
        check = missed.iter().map(|m| m.1).collect();
        for &v in &moved {
            let p = poly.pos[v as usize];
            let reach = faces_of[v as usize]
                .iter()
                .flat_map(|&g| poly.faces.face(g as usize))
                .map(|&w| poly.pos[w as usize].distance(p))
                .fold(0.0, f64::max);
            for t in surface.bvh.triangles_within(p, reach) {
                check.extend_from_slice(&input_tris[t]);
            }
        }
        check.sort_unstable();
        check.dedup();
    }
    total
}

/// Output vertices that projection left off the input (their move would have flipped a face, or
/// the closest sheet faced away) go to the closest input point, or halfway there on the input,
/// where [`try_move`] allows. Returns the vertices moved.
fn pull_strays(
    poly: &mut Poly,
    faces_of: &[Vec<u32>],
    surface: &Surface<'_>,
    bvh: &TriangleBvh,
    threshold: Threshold,
) -> Vec<u32> {
    let strays: Vec<(u32, DVec3, f64)> = (0..poly.pos.len())
        .into_par_iter()
        .filter_map(|v| {
            let around = &faces_of[v];
            if around.is_empty() || poly.class[v] != SMOOTH {
                return None;
            }
            let side = around
                .iter()
                .map(|&g| face_side(poly, g as usize))
                .sum::<f64>()
                / around.len() as f64;
            let hit = surface.bvh.closest(poly.pos[v])?;
            let d = hit.point.distance(poly.pos[v]);
            (d > threshold.of(side)).then_some((v as u32, hit.point, d))
        })
        .collect();
    let mut moved = Vec::new();
    for (v, q, miss) in strays {
        let around = &faces_of[v as usize];
        if try_move(poly, faces_of, around, v, q, surface, bvh, threshold, miss)
            || halfway(poly, around, v, q, surface).is_some_and(|h| {
                try_move(poly, faces_of, around, v, h, surface, bvh, threshold, miss)
            })
        {
            moved.push(v);
        }
    }
    moved
}

/// The point halfway from vertex `v` (faces `around`) to `p`, on the sheet of the input that
/// faces like `v`'s faces; `None` where the closest sheet faces away.
fn halfway(poly: &Poly, around: &[u32], v: u32, p: DVec3, surface: &Surface<'_>) -> Option<DVec3> {
    let normal: DVec3 = around
        .iter()
        .map(|&g| newell(&poly.pos, poly.faces.face(g as usize)))
        .sum();
    surface.project_facing(poly.pos[v as usize].lerp(p, 0.5), normal)
}

/// Mean side of face `fi`.
fn face_side(poly: &Poly, fi: usize) -> f64 {
    let f = poly.faces.face(fi);
    (0..f.len())
        .map(|i| poly.pos[f[i] as usize].distance(poly.pos[f[(i + 1) % f.len()] as usize]))
        .sum::<f64>()
        / f.len() as f64
}

/// Whether face `fi` with normal `n` faces like the input triangle closest to its centre (the
/// plain test of folds, which [`face_folded`]'s mean normal around the centre can miss).
fn faces_input(poly: &Poly, fi: usize, n: DVec3, surface: &Surface<'_>) -> bool {
    let f = poly.faces.face(fi);
    let c = f.iter().map(|&v| poly.pos[v as usize]).sum::<DVec3>() / f.len() as f64;
    surface
        .bvh
        .closest(c)
        .is_none_or(|h| surface.sheet_normal(h.triangle).dot(n) > 0.0)
}

/// Distance from `x` to the faces `around` (fan-triangulated).
fn distance_to_faces(poly: &Poly, around: &[u32], x: DVec3) -> f64 {
    let mut best = f64::INFINITY;
    for &g in around {
        let f = poly.faces.face(g as usize);
        let p = |k: usize| poly.pos[f[k] as usize];
        for k in 1..f.len() - 1 {
            let (q, _) = closest_point_on_triangle(x, p(0), p(k), p(k + 1));
            best = best.min(q.distance(x));
        }
    }
    best
}

/// Whether a face `around` a vertex is turned more than 150° from a face across one of its
/// edges (`faces_of`: the faces of each vertex): each may still face its own sheet where a quad
/// wraps round a part thinner than it (the 1M-triangle statue's staff at 40k quads).
fn folds_over(poly: &Poly, around: &[u32], faces_of: &[Vec<u32>]) -> bool {
    let normal = |g: u32| newell(&poly.pos, poly.faces.face(g as usize)).normalize_or_zero();
    around.iter().any(|&f| {
        let a = poly.faces.face(f as usize);
        let n = normal(f);
        a.iter()
            .flat_map(|&w| faces_of[w as usize].iter().copied())
            .filter(|&g| g != f)
            .any(|g| {
                let b = poly.faces.face(g as usize);
                a.iter().filter(|v| b.contains(v)).count() >= 2 && n.dot(normal(g)) < FOLD_OVER_COS
            })
    })
}

/// Moves vertex `v` to `p` unless a face around it (`around`) would turn against its old normal
/// or fold (see [`face_folded`] and [`folds_over`]; `faces_of`: the faces of each vertex), or the move would uncover an input point by more than half the
/// distance `miss` it mends: a point that the faces around `v` held within `threshold` of their
/// size and that no other face of `out` (the output as it was before this round's moves) holds.
/// (A long tip cannot be reached without uncovering a little of its foot; the worst distance
/// there at least halves, and the next round mends the foot.)
#[allow(clippy::too_many_arguments)]
fn try_move(
    poly: &mut Poly,
    faces_of: &[Vec<u32>],
    around: &[u32],
    v: u32,
    p: DVec3,
    surface: &Surface<'_>,
    out: &TriangleBvh,
    threshold: Threshold,
    miss: f64,
) -> bool {
    let old_p = poly.pos[v as usize];
    let old_n: Vec<DVec3> = around
        .iter()
        .map(|&g| newell(&poly.pos, poly.faces.face(g as usize)))
        .collect();
    let side = around
        .iter()
        .map(|&g| face_side(poly, g as usize))
        .sum::<f64>()
        / around.len().max(1) as f64;
    let thr = threshold.of(side);
    // The input points under the faces around v, before the move.
    let ring: Vec<DVec3> = around
        .iter()
        .flat_map(|&g| poly.faces.face(g as usize).to_vec())
        .map(|w| poly.pos[w as usize])
        .collect();
    let centre = ring.iter().sum::<DVec3>() / ring.len().max(1) as f64;
    let reach = ring
        .iter()
        .chain([&p])
        .map(|q| q.distance(centre))
        .fold(0.0, f64::max);
    let mut near: Vec<DVec3> = surface
        .bvh
        .triangles_within(centre, reach)
        .into_iter()
        .filter_map(|t| surface.bvh.triangle(t))
        .flatten()
        .collect();
    near.sort_unstable_by(|a, b| {
        a.x.total_cmp(&b.x)
            .then(a.y.total_cmp(&b.y))
            .then(a.z.total_cmp(&b.z))
    });
    near.dedup();
    let covered: Vec<DVec3> = near
        .into_iter()
        .filter(|&x| distance_to_faces(poly, around, x) <= thr)
        .collect();
    poly.pos[v as usize] = p;
    let sound = around.iter().zip(&old_n).all(|(&g, o)| {
        let m = newell(&poly.pos, poly.faces.face(g as usize));
        m.dot(*o) > 0.1 * m.length() * o.length()
            && faces_input(poly, g as usize, m, surface)
            && !face_folded(poly, surface, g as usize)
    }) && !folds_over(poly, around, faces_of);
    let limit = thr.max(0.5 * miss);
    let keeps_cover = sound
        && covered.iter().all(|&x| {
            distance_to_faces(poly, around, x) <= limit
                || out.triangles_within(x, thr).into_iter().any(|t| {
                    out.face_of(t)
                        .is_some_and(|g| !around.contains(&(g as u32)))
                })
        });
    if !keeps_cover {
        poly.pos[v as usize] = old_p;
    }
    keeps_cover
}
