//! Valence optimisation of the quad-dominant mesh by local operations in the spirit of Tarini et
//! al. 2010, "Practical quad mesh simplification" (§4):
//! - **edge rotation**: the two quads beside an edge form a hexagon, which is re-split along
//!   whichever of its three diagonals brings the valences of the four affected vertices closest
//!   to 4 (3 on a boundary);
//! - **diagonal collapse**: a quad whose opposite corners are both under-connected (a 3–x–3–x
//!   quad, typical of the pairing's 3–5 clusters) is removed by merging those two corners
//!   along its short diagonal, when that lowers the valence energy;
//! - two adjacent left-over triangles that form a convex quad are merged;
//! - **smoothing**: each pass starts by moving every smooth interior vertex halfway to the mean of
//!   its neighbours in the plane of its faces, where every face around it stays convex; the
//!   pairing leaves corners on straight lines, and a rotation whose quad would have one is refused;
//! - **look-ahead**: when a pass finds nothing, a chain of up to three edge rotations that leave
//!   the energy as it is, each next to the one before, is tried and kept only together with a
//!   lowering collapse or rotation it opens next to the last. A 3–5 pair travels by such
//!   rotations, and two pairs that meet cancel.
//!
//! Every operation (a look-ahead pair as a whole) is taken only when it strictly lowers
//! `Σ (valence − ideal)²` and leaves every
//! touched face convex with its normal kept, so the passes terminate. Feature and boundary
//! vertices never merge and feature edges never rotate, so creases and boundaries stay; the
//! winding of every new face follows the old. Collapsed faces are left empty and their removed
//! corner unreferenced: the caller drops both.

use glam::DVec3;
use std::collections::{HashMap, HashSet};

use super::newell;
use super::work::{CORNER, SMOOTH, key};

/// Longest chain of energy-neutral rotations the look-ahead tries before a lowering operation.
/// On the 1M-triangle statue at 100k quads, chains of 1 left 890 singular vertices, of 3 left
/// 848 (0.16 s more), of 5 left 844; most of the rest are 3–5 pairs on the plinth's flat faces,
/// spread too far apart to meet.
const LOOK_AHEAD: usize = 3;

/// Smallest accepted sine of a corner (negative: slightly reflex corners are allowed, the
/// final relaxation straightens them).
const CONCAVITY: f64 = 0.02;

/// Longest diagonal, relative to the quad's mean side, that a diagonal collapse merges (a square's
/// is √2, the short one of a 120° rhombus 1).
const SHORT_DIAGONAL: f64 = 1.2;

/// Smallest cosine between a face normal around a merged corner and their mean, and between the
/// two faces of a rotated edge (35°): the operations stay where the surface is flat at the scale
/// of the quads. On a thin rod ringed by a few quads, a changed ring can fold flat onto one side
/// in the final relaxation.
const FLAT_FAN: f64 = 0.82;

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

/// True when the faces around interior vertex `v` wind once around it without overlapping:
/// in the plane normal to their mean normal, every corner at `v` turns the same way and the
/// corners add up to one full turn. Convex faces alone can still fold over each other around a
/// merged corner.
fn fan_is_simple<'f>(pos: &[DVec3], v: u32, fan: impl Iterator<Item = &'f [u32]> + Clone) -> bool {
    let n: DVec3 = fan.clone().map(|f| newell(pos, f)).sum();
    let Some(n) = n.try_normalize() else {
        return false;
    };
    let p = pos[v as usize];
    let flat = |w: u32| {
        let d = pos[w as usize] - p;
        d - n * d.dot(n)
    };
    let mut total = 0.0;
    for f in fan {
        let k = f.len();
        let Some(i) = f.iter().position(|&x| x == v) else {
            return false;
        };
        let (next, prev) = (flat(f[(i + 1) % k]), flat(f[(i + k - 1) % k]));
        let turn = next.cross(prev).dot(n).atan2(next.dot(prev));
        if turn <= 0.0 {
            return false;
        }
        total += turn;
    }
    (total - std::f64::consts::TAU).abs() < 1e-6
}

/// `f` rotated to start at `start`.
fn rotated(f: &[u32], start: u32) -> Vec<u32> {
    let k = f.iter().position(|&x| x == start).unwrap_or(0);
    (0..f.len()).map(|i| f[(k + i) % f.len()]).collect()
}

/// How to take back a rotation: the two faces as they were, and the edge's ends before and
/// after (`u32::MAX` for a merge of two triangles).
struct Undo {
    faces: [(u32, Vec<u32>); 2],
    ends: [u32; 4],
}

struct Optimizer<'a> {
    pos: &'a mut [DVec3],
    faces: &'a mut [Vec<u32>],
    feat: &'a HashSet<(u32, u32)>,
    class: &'a [u8],
    /// Directed edge → face.
    half: HashMap<(u32, u32), u32>,
    /// Faces around each vertex.
    around: Vec<Vec<u32>>,
    valence: Vec<i64>,
    boundary: Vec<bool>,
}

impl<'a> Optimizer<'a> {
    fn new(
        pos: &'a mut [DVec3],
        faces: &'a mut [Vec<u32>],
        feat: &'a HashSet<(u32, u32)>,
        class: &'a [u8],
    ) -> Self {
        let n = pos.len();
        let mut half: HashMap<(u32, u32), u32> = HashMap::with_capacity(faces.len() * 4);
        let mut around = vec![Vec::new(); n];
        for (fi, f) in faces.iter().enumerate() {
            for i in 0..f.len() {
                half.insert((f[i], f[(i + 1) % f.len()]), fi as u32);
                around[f[i] as usize].push(fi as u32);
            }
        }
        let mut valence = vec![0i64; n];
        let mut boundary = vec![false; n];
        for &(a, b) in half.keys() {
            let twin = half.contains_key(&(b, a));
            if a < b || !twin {
                valence[a as usize] += 1;
                valence[b as usize] += 1;
            }
            if !twin {
                boundary[a as usize] = true;
                boundary[b as usize] = true;
            }
        }
        Self {
            pos,
            faces,
            feat,
            class,
            half,
            around,
            valence,
            boundary,
        }
    }

    fn ideal(&self, v: u32) -> i64 {
        if self.class[v as usize] == CORNER {
            2
        } else if self.boundary[v as usize] {
            3
        } else {
            4
        }
    }

    /// Energy of vertex `v` at valence `val`.
    fn energy(&self, v: u32, val: i64) -> i64 {
        (val - self.ideal(v)).pow(2)
    }

    fn unlink(&mut self, fi: u32) {
        let f = std::mem::take(&mut self.faces[fi as usize]);
        for i in 0..f.len() {
            self.half.remove(&(f[i], f[(i + 1) % f.len()]));
            self.around[f[i] as usize].retain(|&g| g != fi);
        }
    }

    fn link(&mut self, fi: u32, f: Vec<u32>) {
        for i in 0..f.len() {
            self.half.insert((f[i], f[(i + 1) % f.len()]), fi);
            self.around[f[i] as usize].push(fi);
        }
        self.faces[fi as usize] = f;
    }

    /// Vertices joined to `v` by an edge.
    fn edge_neighbours(&self, v: u32) -> Vec<u32> {
        let mut out = Vec::with_capacity(8);
        for &g in &self.around[v as usize] {
            let f = &self.faces[g as usize];
            let k = f.iter().position(|&x| x == v).unwrap_or(0);
            out.push(f[(k + 1) % f.len()]);
            out.push(f[(k + f.len() - 1) % f.len()]);
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Rotates (or, for two triangles, dissolves) the edge `a`–`b` when that lowers the energy.
    fn rotate(&mut self, a: u32, b: u32) -> bool {
        self.rotate_to(a, b, None).is_some()
    }

    /// [`Optimizer::rotate`], or with `neutral = Some(i)` the rotation of a quad pair onto
    /// hexagon diagonal `i` (1 or 2) when it leaves the energy as it is. Returns how to undo it.
    fn rotate_to(&mut self, a: u32, b: u32, neutral: Option<usize>) -> Option<Undo> {
        if self.feat.contains(&key(a, b)) {
            return None;
        }
        let (Some(&f1), Some(&f2)) = (self.half.get(&(a, b)), self.half.get(&(b, a))) else {
            return None;
        };
        if f1 == f2 {
            return None;
        }
        let (l1, l2) = (self.faces[f1 as usize].len(), self.faces[f2 as usize].len());
        // Polygon around both faces: b … a (from f1) then a … b (from f2), endpoints once.
        let r1 = rotated(&self.faces[f1 as usize], b);
        let r2 = rotated(&self.faces[f2 as usize], a);
        let mut poly: Vec<u32> = r1;
        poly.extend_from_slice(&r2[1..r2.len() - 1]);
        let mut sorted = poly.clone();
        sorted.sort_unstable();
        sorted.dedup();
        if sorted.len() != poly.len() {
            return None;
        }
        let (n1, n2) = (
            newell(self.pos, &self.faces[f1 as usize]),
            newell(self.pos, &self.faces[f2 as usize]),
        );
        // Only where the two faces are nearly flat together: across a sharp bend (a thin rod
        // ringed by a few quads) the new diagonal cuts through the part.
        if n1.normalize_or_zero().dot(n2.normalize_or_zero()) < FLAT_FAN {
            return None;
        }
        let reference = n1 + n2;
        let new_faces: Option<(Vec<u32>, Vec<u32>, u32, u32)> = match (l1, l2) {
            (4, 4) => {
                // Hexagon poly = [b, p, q, a, r, s]; diagonal 0–3 is the current edge.
                let base: i64 = poly
                    .iter()
                    .map(|&v| self.energy(v, self.valence[v as usize]))
                    .sum();
                let mut best: Option<(i64, usize)> = None;
                let options: &[usize] = match neutral {
                    Some(1) => &[1],
                    Some(_) => &[2],
                    None => &[1, 2],
                };
                for &i in options {
                    let (u, w) = (poly[i], poly[i + 3]);
                    if self.half.contains_key(&(u, w)) || self.half.contains_key(&(w, u)) {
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
                    if poly.iter().any(|&v| {
                        self.valence[v as usize] + dv(v) < 3 && !self.boundary[v as usize]
                    }) {
                        continue;
                    }
                    let s: i64 = poly
                        .iter()
                        .map(|&v| self.energy(v, self.valence[v as usize] + dv(v)))
                        .sum();
                    let take = if neutral.is_some() {
                        s == base
                    } else {
                        s < base
                    };
                    if take && best.is_none_or(|(bs, _)| s < bs) {
                        best = Some((s, i));
                    }
                }
                best.and_then(|(_, i)| {
                    let q1: Vec<u32> = (0..4).map(|k| poly[(i + k) % 6]).collect();
                    let q2: Vec<u32> = (0..4).map(|k| poly[(i + 3 + k) % 6]).collect();
                    (convex_like(self.pos, &q1, reference) && convex_like(self.pos, &q2, reference))
                        .then(|| (q1, q2, poly[i], poly[i + 3]))
                })
            }
            (3, 3) if neutral.is_none() => {
                // Merge two triangles into one quad when it is convex.
                let q = poly.clone();
                convex_like(self.pos, &q, reference).then(|| (q, Vec::new(), u32::MAX, u32::MAX))
            }
            _ => None,
        };
        let (q1, q2, u, w) = new_faces?;
        let undo = Undo {
            faces: [
                (f1, self.faces[f1 as usize].clone()),
                (f2, self.faces[f2 as usize].clone()),
            ],
            ends: [a, b, u, w],
        };
        self.unlink(f1);
        self.unlink(f2);
        self.valence[a as usize] -= 1;
        self.valence[b as usize] -= 1;
        if u != u32::MAX {
            self.valence[u as usize] += 1;
            self.valence[w as usize] += 1;
        }
        self.link(f1, q1);
        self.link(f2, q2);
        Some(undo)
    }

    /// Takes back a rotation.
    fn undo(&mut self, undo: Undo) {
        let [a, b, u, w] = undo.ends;
        for (fi, _) in &undo.faces {
            self.unlink(*fi);
        }
        self.valence[a as usize] += 1;
        self.valence[b as usize] += 1;
        if u != u32::MAX {
            self.valence[u as usize] -= 1;
            self.valence[w as usize] -= 1;
        }
        for (fi, f) in undo.faces {
            self.link(fi, f);
        }
    }

    /// A chain of up to `depth` rotations that leave the energy as it is, each next to the one
    /// before, kept only when it opens a strictly lowering collapse or rotation next to the
    /// last: a 3–5 pair travels by such rotations, and two pairs that meet cancel, which no
    /// single lowering operation finds.
    fn rotate_ahead(&mut self, a: u32, b: u32, depth: usize) -> bool {
        for option in [1, 2] {
            let Some(undo) = self.rotate_to(a, b, Some(option)) else {
                continue;
            };
            let ring: Vec<u32> = undo.ends.to_vec();
            if depth <= 1 {
                // Each face once (a collapse that fails leaves everything as it was).
                let mut faces: Vec<u32> = Vec::new();
                for &v in &ring {
                    for &g in &self.around[v as usize] {
                        if !faces.contains(&g) {
                            faces.push(g);
                        }
                    }
                }
                if faces.into_iter().any(|g| self.collapse(g)) {
                    return true;
                }
                for &v in &ring {
                    for n in self.edge_neighbours(v) {
                        if self.rotate(v, n) {
                            return true;
                        }
                    }
                }
            } else {
                // The next step: an edge at the rotated edge's ends, not the one just made (or
                // rotated back), whose faces hold a vertex off its ideal valence (a neutral
                // rotation moves one).
                let (made, gone) = (key(ring[2], ring[3]), key(a, b));
                let mut next: Vec<(u32, u32)> = Vec::new();
                for &v in &ring {
                    for n in self.edge_neighbours(v) {
                        let e = key(v, n);
                        if e != made && e != gone && !next.contains(&e) && self.near_singular(e) {
                            next.push(e);
                        }
                    }
                }
                if next
                    .into_iter()
                    .any(|(c, d)| self.rotate_ahead(c, d, depth - 1))
                {
                    return true;
                }
            }
            self.undo(undo);
        }
        false
    }

    /// Whether a corner of the faces beside edge `e` is off its ideal valence.
    fn near_singular(&self, (a, b): (u32, u32)) -> bool {
        [(a, b), (b, a)].iter().any(|h| {
            self.half.get(h).is_some_and(|&f| {
                self.faces[f as usize]
                    .iter()
                    .any(|&v| self.valence[v as usize] != self.ideal(v))
            })
        })
    }

    /// One pass of tangential smoothing: every smooth interior vertex moves halfway to the mean
    /// of its edge neighbours, in the plane of its faces, when every face around it stays convex.
    fn smooth(&mut self) {
        for v in 0..self.pos.len() as u32 {
            if self.class[v as usize] != SMOOTH || self.boundary[v as usize] {
                continue;
            }
            let nb = self.edge_neighbours(v);
            if nb.is_empty() {
                continue;
            }
            let c = nb.iter().map(|&w| self.pos[w as usize]).sum::<DVec3>() / nb.len() as f64;
            let refs: Vec<DVec3> = self.around[v as usize]
                .iter()
                .map(|&g| newell(self.pos, &self.faces[g as usize]))
                .collect();
            let Some(n) = refs.iter().copied().sum::<DVec3>().try_normalize() else {
                continue;
            };
            let old = self.pos[v as usize];
            let d = c - old;
            self.pos[v as usize] = old + 0.5 * (d - n * d.dot(n));
            let ok = self.around[v as usize]
                .iter()
                .zip(&refs)
                .all(|(&g, &r)| convex_like(self.pos, &self.faces[g as usize], r));
            if !ok {
                self.pos[v as usize] = old;
            }
        }
    }

    /// Removes quad `fi` by merging two opposite corners when that lowers the energy.
    fn collapse(&mut self, fi: u32) -> bool {
        let f = self.faces[fi as usize].clone();
        if f.len() != 4 || f.iter().any(|&v| self.boundary[v as usize]) {
            return false;
        }
        for k in 0..2 {
            let (a, b, c, d) = (f[k], f[k + 1], f[(k + 2) % 4], f[(k + 3) % 4]);
            if self.class[a as usize] != SMOOTH || self.class[c as usize] != SMOOTH {
                continue;
            }
            let val = |v: u32| self.valence[v as usize];
            if val(b) < 4 || val(d) < 4 {
                continue;
            }
            let old = self.energy(a, val(a))
                + self.energy(c, val(c))
                + self.energy(b, val(b))
                + self.energy(d, val(d));
            let new = self.energy(a, val(a) + val(c) - 2)
                + self.energy(b, val(b) - 1)
                + self.energy(d, val(d) - 1);
            if new >= old {
                continue;
            }
            // Only a short diagonal: a 3–x–3–x quad is a rhombus with its short diagonal about
            // as long as a side; merging a long diagonal would stretch the mesh (on a thin rod it
            // swallows whole rings).
            let side = |x: u32, y: u32| self.pos[x as usize].distance(self.pos[y as usize]);
            let mean_side = 0.25 * (side(a, b) + side(b, c) + side(c, d) + side(d, a));
            if side(a, c) > SHORT_DIAGONAL * mean_side {
                continue;
            }
            // Link condition: the corners share only this face and only the edges to b and d,
            // or the merge would repeat a vertex in a face or double an edge.
            let shared_faces = self.around[a as usize]
                .iter()
                .filter(|g| self.around[c as usize].contains(g))
                .count();
            if shared_faces != 1 {
                continue;
            }
            let na = self.edge_neighbours(a);
            let common: Vec<u32> = self
                .edge_neighbours(c)
                .into_iter()
                .filter(|v| na.binary_search(v).is_ok())
                .collect();
            if common.len() != 2 || !common.contains(&b) || !common.contains(&d) {
                continue;
            }
            // Geometry: every face around the merged corner stays convex with its normal kept.
            let fan: Vec<u32> = self.around[a as usize]
                .iter()
                .chain(&self.around[c as usize])
                .copied()
                .filter(|&g| g != fi)
                .collect();
            let references: Vec<DVec3> = fan
                .iter()
                .map(|&g| newell(self.pos, &self.faces[g as usize]))
                .collect();
            // The merged corner goes to one of the two corners, which lie on the surface (a
            // midpoint, even of a short diagonal, can project onto the far side of a thin part).
            let (pa, pc) = (self.pos[a as usize], self.pos[c as usize]);
            let merged_faces: Vec<Vec<u32>> = fan
                .iter()
                .map(|&g| {
                    self.faces[g as usize]
                        .iter()
                        .map(|&v| if v == c { a } else { v })
                        .collect()
                })
                .collect();
            let fan_of = |v: u32| {
                let faces = &merged_faces;
                fan.iter()
                    .zip(faces)
                    .filter(move |(_, f)| f.contains(&v))
                    .map(|(_, f)| f.as_slice())
                    .chain(
                        self.around[v as usize]
                            .iter()
                            .filter(|&&g| g != fi && !fan.contains(&g))
                            .map(|&g| self.faces[g as usize].as_slice()),
                    )
            };
            let fits = |pos: &[DVec3]| {
                let normals: Vec<DVec3> = merged_faces
                    .iter()
                    .map(|f| newell(pos, f).normalize_or_zero())
                    .collect();
                let mean = normals.iter().sum::<DVec3>().normalize_or_zero();
                normals.iter().all(|n| n.dot(mean) >= FLAT_FAN)
                    && merged_faces
                        .iter()
                        .zip(&references)
                        .all(|(f, &r)| convex_like(pos, f, r))
                    && [a, b, d].iter().all(|&v| fan_is_simple(pos, v, fan_of(v)))
            };
            let mut ok = false;
            for p in [pa, pc] {
                self.pos[a as usize] = p;
                if fits(self.pos) {
                    ok = true;
                    break;
                }
            }
            if !ok {
                self.pos[a as usize] = pa;
                continue;
            }
            let merged_valence = val(a) + val(c) - 2;
            self.unlink(fi);
            // Faces around `a` already hold their merged form; those around `c` take theirs.
            for (g, merged) in fan.into_iter().zip(merged_faces) {
                if self.faces[g as usize].contains(&c) {
                    self.unlink(g);
                    self.link(g, merged);
                }
            }
            self.valence[a as usize] = merged_valence;
            self.valence[c as usize] = 0;
            self.valence[b as usize] -= 1;
            self.valence[d as usize] -= 1;
            return true;
        }
        false
    }
}

/// Every edge once, as `(a, b)` with `a < b`, face by face (a deterministic order).
fn edges_of(faces: &[Vec<u32>]) -> Vec<(u32, u32)> {
    let mut edges = Vec::new();
    for f in faces {
        for i in 0..f.len() {
            let (a, b) = (f[i], f[(i + 1) % f.len()]);
            if a < b {
                edges.push((a, b));
            }
        }
    }
    edges
}

/// Improves valences in place (a merged corner may take its partner's position); returns the
/// number of changes. Faces emptied by a collapse or merge stay in `faces` as empty polygons.
pub(crate) fn improve_valence(
    pos: &mut [DVec3],
    faces: &mut [Vec<u32>],
    feat: &HashSet<(u32, u32)>,
    class: &[u8],
    passes: usize,
) -> usize {
    let mut opt = Optimizer::new(pos, faces, feat, class);
    let mut changes = 0;
    for _ in 0..passes {
        let mut pass_changes = 0;
        opt.smooth();
        for fi in 0..opt.faces.len() as u32 {
            if opt.collapse(fi) {
                pass_changes += 1;
            }
        }
        // Edges in a deterministic order: face by face.
        let edges = edges_of(opt.faces);
        for &(a, b) in &edges {
            if opt.rotate(a, b) {
                pass_changes += 1;
            }
        }
        // Where no single operation lowers the energy, look ahead: chains of one neutral
        // rotation, then of two and three from edges near a singular vertex.
        if pass_changes == 0 {
            for depth in 1..=LOOK_AHEAD {
                for &(a, b) in &edges {
                    if (depth == 1 || opt.near_singular((a, b))) && opt.rotate_ahead(a, b, depth) {
                        pass_changes += 1;
                    }
                }
            }
        }
        changes += pass_changes;
        if pass_changes == 0 {
            break;
        }
    }
    changes
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 x 4 grid of unit quads whose centre vertex is split along x into two corners joined
    /// by a thin rhombus: two valence-3 and two valence-5 vertices around one quad.
    fn split_grid() -> (Vec<DVec3>, Vec<Vec<u32>>) {
        split_grid_of(4)
    }

    /// [`split_grid`] wide open: the two corners 1.6 apart.
    fn wide_split_grid() -> (Vec<DVec3>, Vec<Vec<u32>>) {
        let (mut pos, faces) = split_grid();
        pos[12] = DVec3::new(1.2, 2.0, 0.0);
        pos[25] = DVec3::new(2.8, 2.0, 0.0);
        (pos, faces)
    }

    /// [`split_grid`] on an `n` x `n` grid (`n` even); the new corner is the last vertex.
    fn split_grid_of(n: u32) -> (Vec<DVec3>, Vec<Vec<u32>>) {
        let id = |i: u32, j: u32| i * (n + 1) + j;
        let mut pos: Vec<DVec3> = (0..=n)
            .flat_map(|i| (0..=n).map(move |j| DVec3::new(i as f64, j as f64, 0.0)))
            .collect();
        let h = n / 2;
        let v = id(h, h);
        let c = pos.len() as u32;
        pos.push(DVec3::new(h as f64 + 0.3, h as f64, 0.0));
        pos[v as usize] = DVec3::new(h as f64 - 0.3, h as f64, 0.0);
        let mut faces = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let mut f = vec![id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)];
                // Quads east of the centre take the new corner.
                if i == h {
                    for x in f.iter_mut().filter(|x| **x == v) {
                        *x = c;
                    }
                }
                faces.push(f);
            }
        }
        faces.push(vec![id(h, h + 1), v, id(h, h - 1), c]);
        (pos, faces)
    }

    #[test]
    fn a_split_vertex_is_collapsed_back_to_a_regular_grid() {
        let (mut pos, mut faces) = split_grid();
        let class = vec![SMOOTH; pos.len()];
        let changes = improve_valence(&mut pos, &mut faces, &HashSet::new(), &class, 4);
        assert_eq!(changes, 1);
        let live: Vec<&Vec<u32>> = faces.iter().filter(|f| !f.is_empty()).collect();
        assert_eq!(live.len(), 16);
        let no_features = HashSet::new();
        let opt = Optimizer::new(&mut pos, &mut faces, &no_features, &class);
        for v in 0..25 {
            if !opt.boundary[v] {
                assert_eq!(opt.valence[v], 4, "vertex {v}");
            }
        }
        assert_eq!(opt.valence[25], 0, "the merged corner is unreferenced");
        let up = DVec3::Z;
        assert!(
            opt.faces
                .iter()
                .filter(|f| !f.is_empty())
                .all(|f| convex_like(opt.pos, f, up))
        );
    }

    #[test]
    fn a_long_diagonal_is_not_collapsed() {
        // The rhombus's x diagonal is longer than its sides.
        let (mut pos, mut faces) = wide_split_grid();
        let class = vec![SMOOTH; pos.len()];
        let before = faces.clone();
        // The collapse alone: the passes smooth first, which pulls the corners together.
        let no_features = HashSet::new();
        let mut opt = Optimizer::new(&mut pos, &mut faces, &no_features, &class);
        assert!(!opt.collapse(16));
        assert_eq!(faces, before);
    }

    #[test]
    fn smoothing_keeps_every_face_convex_and_the_corners_in_place() {
        // Smoothing evens it out without turning any face.
        let (mut pos, mut faces) = wide_split_grid();
        let class = vec![SMOOTH; pos.len()];
        let on_border = |v: &usize| matches!(v % 5, 0 | 4) || !(5..20).contains(v);
        let border: Vec<DVec3> = (0..25).filter(on_border).map(|v| pos[v]).collect();
        let no_features = HashSet::new();
        let mut opt = Optimizer::new(&mut pos, &mut faces, &no_features, &class);
        opt.smooth();
        assert!(opt.faces.iter().all(|f| convex_like(opt.pos, f, DVec3::Z)));
        let after: Vec<DVec3> = (0..25).filter(on_border).map(|v| opt.pos[v]).collect();
        assert_eq!(border, after, "boundary vertices stay");
        assert!(opt.pos[25].x - opt.pos[12].x < 1.6, "the rhombus narrows");
        assert!(
            opt.pos.iter().all(|p| p.z == 0.0),
            "moves stay in the plane"
        );
    }

    /// Interior vertices of valence other than 4.
    fn singular(pos: &mut [DVec3], faces: &mut [Vec<u32>], class: &[u8]) -> usize {
        let no_features = HashSet::new();
        let opt = Optimizer::new(pos, faces, &no_features, class);
        (0..opt.valence.len())
            .filter(|&v| !opt.boundary[v] && opt.valence[v] != 0 && opt.valence[v] != 4)
            .count()
    }

    /// Whether one strictly lowering collapse or rotation exists.
    fn strict_move_exists(pos: &[DVec3], faces: &[Vec<u32>], class: &[u8]) -> bool {
        let (mut pos, mut faces) = (pos.to_vec(), faces.to_vec());
        let no_features = HashSet::new();
        let mut opt = Optimizer::new(&mut pos, &mut faces, &no_features, class);
        let edges: Vec<(u32, u32)> = opt.half.keys().copied().filter(|e| e.0 < e.1).collect();
        (0..opt.faces.len() as u32).any(|f| opt.collapse(f))
            || edges.into_iter().any(|(a, b)| opt.rotate(a, b))
    }

    /// Whether a chain of one neutral rotation and a lowering operation exists.
    fn one_step_ahead_exists(pos: &[DVec3], faces: &[Vec<u32>], class: &[u8]) -> bool {
        let (mut pos, mut faces) = (pos.to_vec(), faces.to_vec());
        let no_features = HashSet::new();
        let mut opt = Optimizer::new(&mut pos, &mut faces, &no_features, class);
        let edges: Vec<(u32, u32)> = opt.half.keys().copied().filter(|e| e.0 < e.1).collect();
        edges.into_iter().any(|(a, b)| opt.rotate_ahead(a, b, 1))
    }

    /// The split rhombus's pairs pulled two neutral rotations apart, so that neither a single
    /// lowering operation nor one neutral rotation before it is left: the deeper look-ahead
    /// still brings the grid back to regular.
    #[test]
    fn a_pair_two_rotations_apart_is_cancelled_by_looking_further_ahead() {
        let (mut pos0, faces0) = split_grid_of(8);
        // Interior vertices jittered (a fixed hash of the index), so that rotations of the
        // grid's straight corners can give convex quads.
        for (v, p) in pos0.iter_mut().enumerate() {
            let (i, j) = (p.x.round(), p.y.round());
            if (1.0..8.0).contains(&i) && (1.0..8.0).contains(&j) {
                let h = (v as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40;
                let (dx, dy) = (
                    (h & 0xff) as f64 / 255.0 - 0.5,
                    ((h >> 8) & 0xff) as f64 / 255.0 - 0.5,
                );
                p.x += 0.3 * dx;
                p.y += 0.3 * dy;
            }
        }
        let class = vec![SMOOTH; pos0.len()];
        let no_features = HashSet::new();
        let mut found = 0;
        for (a, b) in edges_of(&faces0) {
            for option in [1, 2] {
                let (mut pos1, mut faces1) = (pos0.clone(), faces0.clone());
                let ring = {
                    let mut opt = Optimizer::new(&mut pos1, &mut faces1, &no_features, &class);
                    match opt.rotate_to(a, b, Some(option)) {
                        Some(undo) => {
                            opt.smooth();
                            undo.ends
                        }
                        None => continue,
                    }
                };
                // The second rotation at the first one's ends.
                for (c, d) in edges_of(&faces1) {
                    if !ring.contains(&c) && !ring.contains(&d) {
                        continue;
                    }
                    for option2 in [1, 2] {
                        let (mut pos, mut faces) = (pos1.clone(), faces1.clone());
                        let moved = {
                            let mut opt =
                                Optimizer::new(&mut pos, &mut faces, &no_features, &class);
                            let moved = opt.rotate_to(c, d, Some(option2)).is_some();
                            opt.smooth();
                            moved
                        };
                        if !moved
                            || strict_move_exists(&pos, &faces, &class)
                            || one_step_ahead_exists(&pos, &faces, &class)
                        {
                            continue;
                        }
                        found += 1;
                        assert!(singular(&mut pos, &mut faces, &class) >= 4);
                        improve_valence(&mut pos, &mut faces, &no_features, &class, 4);
                        assert_eq!(
                            singular(&mut pos, &mut faces, &class),
                            0,
                            "edges {a}-{b}, {c}-{d}"
                        );
                        assert!(faces.iter().filter(|f| !f.is_empty()).all(|f| convex_like(
                            &pos,
                            f,
                            DVec3::Z
                        )));
                    }
                }
            }
        }
        assert!(
            found > 0,
            "no two neutral rotations separate the pair that far"
        );
    }

    /// The split rhombus's pairs pulled apart by an energy-neutral rotation: where no single
    /// lowering operation is left, the look-ahead (rotate back, then collapse) still brings the
    /// grid back to regular.
    #[test]
    fn a_separated_pair_is_cancelled_by_looking_ahead() {
        let (mut pos0, faces0) = split_grid_of(8);
        // The vertex north-west of the rhombus bent out, so that the quads of the rotation that
        // takes a valence-3 corner away are convex.
        pos0[3 * 9 + 5].x -= 0.25;
        let class = vec![SMOOTH; pos0.len()];
        let no_features = HashSet::new();
        let mut found = 0;
        for (a, b) in edges_of(&faces0) {
            for option in [1, 2] {
                let (mut pos, mut faces) = (pos0.clone(), faces0.clone());
                let moved = {
                    let mut opt = Optimizer::new(&mut pos, &mut faces, &no_features, &class);
                    opt.rotate_to(a, b, Some(option)).is_some()
                };
                if !moved || strict_move_exists(&pos, &faces, &class) {
                    continue;
                }
                found += 1;
                assert!(singular(&mut pos, &mut faces, &class) >= 4);
                improve_valence(&mut pos, &mut faces, &no_features, &class, 4);
                assert_eq!(singular(&mut pos, &mut faces, &class), 0, "edge {a}-{b}");
                assert!(faces.iter().filter(|f| !f.is_empty()).all(|f| convex_like(
                    &pos,
                    f,
                    DVec3::Z
                )));
            }
        }
        assert!(found > 0, "no neutral rotation separates the pair");
    }
}
