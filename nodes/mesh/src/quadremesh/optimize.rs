//! Valence optimisation of the quad-dominant mesh by local, topology-preserving edge
//! rotations (Tarini et al. 2010, "Practical quad mesh simplification", §4): the two quads
//! beside an edge form a hexagon, which is re-split along whichever of its three diagonals
//! brings the valences of the four affected vertices closest to 4 (3 on a boundary). Two
//! adjacent left-over triangles that form a convex quad are merged. Feature edges are never
//! touched, so creases and boundaries stay; the winding of every new face follows the old.

use glam::DVec3;
use std::collections::{HashMap, HashSet};

use super::newell;
use super::work::{CORNER, key};

/// Smallest accepted sine of a corner (negative: slightly reflex corners are allowed, the
/// final relaxation straightens them).
const CONCAVITY: f64 = 0.02;

/// Convex polygon whose normal agrees with `reference`.
fn convex_like(pos: &[DVec3], f: &[u32], reference: DVec3) -> bool {
    let n = newell(pos, f);
    let (ln, lr) = (n.length(), reference.length());
    if ln <= 0.0 || n.dot(reference) < 0.5 * ln * lr {
        return false;
    }
    let k = f.len();
    (0..k).all(|i| {
        let p = pos[f[i] as usize];
        let a = pos[f[(i + k - 1) % k] as usize] - p;
        let b = pos[f[(i + 1) % k] as usize] - p;
        b.cross(a).dot(n) > CONCAVITY * a.length() * b.length() * ln
    })
}

/// Improves valences in place; returns the number of changes.
pub(crate) fn improve_valence(
    pos: &[DVec3],
    faces: &mut [Vec<u32>],
    feat: &HashSet<(u32, u32)>,
    class: &[u8],
    passes: usize,
) -> usize {
    let n = pos.len();
    let mut half: HashMap<(u32, u32), u32> = HashMap::with_capacity(faces.len() * 4);
    for (fi, f) in faces.iter().enumerate() {
        for i in 0..f.len() {
            half.insert((f[i], f[(i + 1) % f.len()]), fi as u32);
        }
    }
    let mut valence = vec![0i64; n];
    let mut boundary = vec![false; n];
    for &(a, b) in half.keys() {
        if a < b || !half.contains_key(&(b, a)) {
            valence[a as usize] += 1;
            valence[b as usize] += 1;
        }
        if !half.contains_key(&(b, a)) {
            boundary[a as usize] = true;
            boundary[b as usize] = true;
        }
    }
    let ideal = |v: u32| -> i64 {
        if class[v as usize] == CORNER {
            2
        } else if boundary[v as usize] {
            3
        } else {
            4
        }
    };
    let mut changes = 0;
    for _ in 0..passes {
        let mut pass_changes = 0;
        // Edges in a deterministic order: face by face.
        let mut edges: Vec<(u32, u32)> = Vec::new();
        for f in faces.iter() {
            for i in 0..f.len() {
                let (a, b) = (f[i], f[(i + 1) % f.len()]);
                if a < b {
                    edges.push((a, b));
                }
            }
        }
        for (a, b) in edges {
            if feat.contains(&key(a, b)) {
                continue;
            }
            let (Some(&f1), Some(&f2)) = (half.get(&(a, b)), half.get(&(b, a))) else {
                continue;
            };
            if f1 == f2 {
                continue;
            }
            let (l1, l2) = (faces[f1 as usize].len(), faces[f2 as usize].len());
            // Walk f1 from b (after a → b) and f2 from a (after b → a).
            let rot = |f: &[u32], start: u32| -> Vec<u32> {
                let k = f.iter().position(|&x| x == start).unwrap_or(0);
                (0..f.len()).map(|i| f[(k + i) % f.len()]).collect()
            };
            let r1 = rot(&faces[f1 as usize], b); // b, …, a
            let r2 = rot(&faces[f2 as usize], a); // a, …, b
            // Polygon around both faces: b … a (from f1) then a … b (from f2), endpoints once.
            let mut poly: Vec<u32> = r1.clone();
            poly.extend_from_slice(&r2[1..r2.len() - 1]);
            let mut sorted = poly.clone();
            sorted.sort_unstable();
            sorted.dedup();
            if sorted.len() != poly.len() {
                continue;
            }
            let reference = newell(pos, &faces[f1 as usize]) + newell(pos, &faces[f2 as usize]);
            let old_score = |vs: &[u32]| {
                vs.iter()
                    .map(|&v| (valence[v as usize] - ideal(v)).pow(2))
                    .sum::<i64>()
            };
            let new_faces: Option<(Vec<u32>, Vec<u32>, u32, u32)> = match (l1, l2) {
                (4, 4) => {
                    // Hexagon poly = [b, p, q, a, r, s]; diagonal 0–3 is the current edge.
                    let mut best: Option<(i64, usize)> = None;
                    let base = old_score(&poly);
                    for i in [1usize, 2] {
                        let (u, w) = (poly[i], poly[i + 3]);
                        if half.contains_key(&(u, w)) || half.contains_key(&(w, u)) {
                            continue;
                        }
                        let dv = |v: u32| -> i64 {
                            if v == a || v == b {
                                -1
                            } else if v == u || v == w {
                                1
                            } else {
                                0
                            }
                        };
                        if poly
                            .iter()
                            .any(|&v| valence[v as usize] + dv(v) < 3 && !boundary[v as usize])
                        {
                            continue;
                        }
                        let s: i64 = poly
                            .iter()
                            .map(|&v| (valence[v as usize] + dv(v) - ideal(v)).pow(2))
                            .sum();
                        if s < base && best.is_none_or(|(bs, _)| s < bs) {
                            best = Some((s, i));
                        }
                    }
                    best.and_then(|(_, i)| {
                        let q1: Vec<u32> = (0..4).map(|k| poly[(i + k) % 6]).collect();
                        let q2: Vec<u32> = (0..4).map(|k| poly[(i + 3 + k) % 6]).collect();
                        (convex_like(pos, &q1, reference) && convex_like(pos, &q2, reference))
                            .then(|| (q1, q2, poly[i], poly[i + 3]))
                    })
                }
                (3, 3) => {
                    // Merge two triangles into one quad when it is convex.
                    let q = poly.clone();
                    convex_like(pos, &q, reference).then(|| (q, Vec::new(), u32::MAX, u32::MAX))
                }
                _ => None,
            };
            let Some((q1, q2, u, w)) = new_faces else {
                continue;
            };
            for &fi in &[f1, f2] {
                let f = &faces[fi as usize];
                for i in 0..f.len() {
                    half.remove(&(f[i], f[(i + 1) % f.len()]));
                }
            }
            valence[a as usize] -= 1;
            valence[b as usize] -= 1;
            if u != u32::MAX {
                valence[u as usize] += 1;
                valence[w as usize] += 1;
            }
            faces[f1 as usize] = q1;
            faces[f2 as usize] = q2;
            for &fi in &[f1, f2] {
                let f = &faces[fi as usize];
                for i in 0..f.len() {
                    half.insert((f[i], f[(i + 1) % f.len()]), fi);
                }
            }
            pass_changes += 1;
        }
        changes += pass_changes;
        if pass_changes == 0 {
            break;
        }
    }
    changes
}
