//! Working triangle mesh of the remeshing stage: triangles with per-vertex face lists, feature
//! classes (smooth, feature line, corner) and the local operations of isotropic remeshing in the
//! spirit of Botsch & Kobbelt 2004 (split long edges, collapse short ones, flip towards valence 6,
//! tangential relaxation with projection onto the input surface). Every operation keeps the mesh
//! manifold and the orientation of the input: collapses check the link condition and normal flips.

use glam::DVec3;
use montedoro_geom::spatial::{TriangleBvh, closest_point_on_triangle};
use rayon::prelude::*;
use std::collections::HashSet;

use crate::heap::{RadixHeap, RadixKey};

/// A queued short edge: the bits of its length ratio (the key), then its ends.
#[derive(Clone, Copy)]
struct Short(u64, u32, u32);

impl RadixKey for Short {
    fn key(&self) -> u64 {
        self.0
    }
}

/// A vertex free to move on the surface.
pub(crate) const SMOOTH: u8 = 0;
/// A vertex on a crease or boundary line: moves along the line only.
pub(crate) const FEATURE: u8 = 1;
/// A vertex where feature lines meet or turn sharply: never moves, never removed.
pub(crate) const CORNER: u8 = 2;

/// Weight of the lattice prediction against the plain centroid in the relaxation.
const LATTICE_WEIGHT: f64 = 0.7;

/// Largest distance, in target lengths, from a collapsed edge's endpoints to the new faces.
const MAX_COLLAPSE_DEVIATION: f64 = 0.07;

/// Undirected edge key.
pub(crate) fn key(a: u32, b: u32) -> (u32, u32) {
    if a < b { (a, b) } else { (b, a) }
}

/// The input surface the working mesh is projected onto, with the target edge length
/// interpolated per input triangle.
pub(crate) struct Surface<'a> {
    /// Hierarchy over the input triangles.
    pub bvh: &'a TriangleBvh,
    /// Target edge length of each input triangle (fan order of the BVH).
    pub tri_size: &'a [f64],
    /// Which way the sheet of each input triangle faces (fan order): see [`sheet_normals`].
    pub sheet: &'a [DVec3],
}

/// Which way the input faces at each triangle: the area-weighted normal of the triangles that
/// share a corner with it. Scans fold over in places (the Chinese dragon has 176 triangles
/// turned more than 150° against a neighbour, Max Planck 70), and such a sliver's own normal
/// says the sheet faces away: output faces lying flat on the surface there were taken for
/// folds, and points next to it were not projected.
pub(crate) fn sheet_normals(pos: &[DVec3], tris: &[[u32; 3]]) -> Vec<DVec3> {
    let around = super::field::vertex_area_normals(pos, tris);
    tris.iter()
        .map(|t| {
            let n: DVec3 = t.iter().map(|&v| around[v as usize]).sum();
            n.try_normalize().unwrap_or_else(|| {
                let [a, b, c] = t.map(|v| pos[v as usize]);
                (b - a).cross(c - a).normalize_or_zero()
            })
        })
        .collect()
}

impl Surface<'_> {
    /// Which way the sheet of input triangle `tri` faces (zero for an unknown triangle).
    pub fn sheet_normal(&self, tri: usize) -> DVec3 {
        self.sheet.get(tri).copied().unwrap_or(DVec3::ZERO)
    }

    /// Closest point on the input when the input faces the same way as `normal` there; `None`
    /// when the closest point is on a sheet facing away (the far side of a thin part). (Looking
    /// along the normal for a sheet that faces the right way instead was measured worse: with
    /// poor normals the ray reaches distant sheets.)
    pub fn project_facing(&self, p: DVec3, normal: DVec3) -> Option<DVec3> {
        self.project_facing_sized(p, normal).map(|(q, _)| q)
    }

    /// [`Surface::project_facing`] with the target edge length there.
    pub fn project_facing_sized(&self, p: DVec3, normal: DVec3) -> Option<(DVec3, f64)> {
        let c = self.bvh.closest(p)?;
        (self.sheet_normal(c.triangle).dot(normal) > 0.0).then(|| {
            (
                c.point,
                self.tri_size.get(c.triangle).copied().unwrap_or(1.0),
            )
        })
    }
}

/// Mutable triangle mesh with per-vertex incident faces.
pub(crate) struct WorkMesh {
    pub pos: Vec<DVec3>,
    pub tris: Vec<[u32; 3]>,
    pub face_alive: Vec<bool>,
    pub vert_alive: Vec<bool>,
    /// Alive faces around each vertex.
    pub vf: Vec<Vec<u32>>,
    pub class: Vec<u8>,
    pub boundary: Vec<bool>,
    /// Feature edges (creases and boundary edges), by [`key`].
    pub feat: HashSet<(u32, u32)>,
    /// Target edge length at each vertex.
    pub size: Vec<f64>,
    /// Orientation field per vertex (zero until [`WorkMesh::set_field`]): lengths are then
    /// measured in the field's L∞ norm and relaxation snaps to the field's square lattice.
    pub dir: Vec<DVec3>,
    /// Unit normals matching `dir`.
    pub normal: Vec<DVec3>,
}

impl WorkMesh {
    /// Builds the mesh; `feat` holds crease and boundary edges, `boundary` marks boundary edges'
    /// vertices. `corner_cos`: a vertex on two feature edges is a corner when the lines turn by
    /// more than the angle whose cosine this is.
    pub fn new(
        pos: Vec<DVec3>,
        tris: Vec<[u32; 3]>,
        feat: HashSet<(u32, u32)>,
        boundary: Vec<bool>,
        size: Vec<f64>,
        corner_cos: f64,
    ) -> Self {
        let n = pos.len();
        let mut vf = vec![Vec::new(); n];
        for (fi, t) in tris.iter().enumerate() {
            for &v in t {
                vf[v as usize].push(fi as u32);
            }
        }
        let mut m = Self {
            dir: vec![DVec3::ZERO; n],
            normal: vec![DVec3::ZERO; n],
            face_alive: vec![true; tris.len()],
            vert_alive: vf.iter().map(|f| !f.is_empty()).collect(),
            class: vec![SMOOTH; n],
            pos,
            tris,
            vf,
            boundary,
            feat,
            size,
        };
        m.classify(corner_cos);
        m
    }

    /// Recomputes every vertex class from the feature edges.
    fn classify(&mut self, corner_cos: f64) {
        let mut nb = Vec::new();
        for v in 0..self.pos.len() {
            if !self.vert_alive[v] {
                continue;
            }
            self.neighbours(v as u32, &mut nb);
            let fn_: Vec<u32> = nb
                .iter()
                .copied()
                .filter(|&w| self.feat.contains(&key(v as u32, w)))
                .collect();
            self.class[v] = match fn_.len() {
                0 => SMOOTH,
                2 => {
                    let p = self.pos[v];
                    let d0 = (self.pos[fn_[0] as usize] - p).normalize_or_zero();
                    let d1 = (p - self.pos[fn_[1] as usize]).normalize_or_zero();
                    if d0.dot(d1) < corner_cos {
                        CORNER
                    } else {
                        FEATURE
                    }
                }
                _ => CORNER,
            };
        }
    }

    pub fn is_feat(&self, a: u32, b: u32) -> bool {
        self.feat.contains(&key(a, b))
    }

    /// Alive faces holding both `a` and `b`.
    pub fn faces_with_edge(&self, a: u32, b: u32) -> smallvec2::Small {
        let mut out = smallvec2::Small::default();
        for &f in &self.vf[a as usize] {
            if self.tris[f as usize].contains(&b) {
                out.push(f);
            }
        }
        out
    }

    /// Sorted distinct neighbours of `v`.
    pub fn neighbours(&self, v: u32, out: &mut Vec<u32>) {
        out.clear();
        for &f in &self.vf[v as usize] {
            for &w in &self.tris[f as usize] {
                if w != v {
                    out.push(w);
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    /// Vertex opposite edge `a b` in face `f`.
    fn opposite(&self, f: u32, a: u32, b: u32) -> u32 {
        let t = self.tris[f as usize];
        t.iter().copied().find(|&x| x != a && x != b).unwrap_or(a)
    }

    fn tri_normal(p: [DVec3; 3]) -> DVec3 {
        (p[1] - p[0]).cross(p[2] - p[0])
    }

    fn face_pos(&self, f: u32) -> [DVec3; 3] {
        let t = self.tris[f as usize];
        [
            self.pos[t[0] as usize],
            self.pos[t[1] as usize],
            self.pos[t[2] as usize],
        ]
    }

    /// Every undirected edge once, in a deterministic order.
    pub fn edges(&self) -> Vec<(u32, u32)> {
        let mut out = Vec::with_capacity(self.tris.len() * 3 / 2 + 16);
        for (f, t) in self.tris.iter().enumerate() {
            if !self.face_alive[f] {
                continue;
            }
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a < b || self.faces_with_edge(a, b).len() == 1 {
                    out.push((a, b));
                }
            }
        }
        out
    }

    fn target(&self, a: u32, b: u32) -> f64 {
        0.5 * (self.size[a as usize] + self.size[b as usize])
    }

    /// Installs an orientation field (one direction and normal per vertex).
    pub fn set_field(&mut self, dir: Vec<DVec3>, normal: Vec<DVec3>) {
        self.dir = dir;
        self.normal = normal;
    }

    /// Length of `d` at vertex `v`: L∞ in the field's frame where there is a field (so that a
    /// square's sides and diagonal both measure one lattice step), Euclidean otherwise.
    fn len_at(&self, v: u32, d: DVec3) -> f64 {
        let o = self.dir[v as usize];
        if o == DVec3::ZERO {
            return d.length();
        }
        let t = self.normal[v as usize].cross(o);
        let n = self.normal[v as usize];
        d.dot(o).abs().max(d.dot(t).abs()).max(d.dot(n).abs())
    }

    fn ratio(&self, a: u32, b: u32) -> f64 {
        let d = self.pos[b as usize] - self.pos[a as usize];
        let (la, lb) = (self.len_at(a, d), self.len_at(b, d));
        0.5 * (la + lb) / self.target(a, b).max(1e-300)
    }

    fn remove_face_from(&mut self, v: u32, f: u32) {
        self.vf[v as usize].retain(|&x| x != f);
    }

    /// Splits edge `a b` at its midpoint. Returns the new vertex.
    pub fn split(&mut self, a: u32, b: u32) -> Option<u32> {
        let faces = self.faces_with_edge(a, b);
        if faces.is_empty() || faces.len() > 2 {
            return None;
        }
        let m = self.pos.len() as u32;
        let fe = self.is_feat(a, b);
        self.pos
            .push(0.5 * (self.pos[a as usize] + self.pos[b as usize]));
        self.size
            .push(0.5 * (self.size[a as usize] + self.size[b as usize]));
        self.class.push(if fe { FEATURE } else { SMOOTH });
        self.dir.push(self.dir[a as usize]);
        self.normal.push(self.normal[a as usize]);
        self.boundary.push(faces.len() == 1);
        self.vert_alive.push(true);
        self.vf.push(Vec::new());
        for &f in faces.as_slice() {
            let t = self.tris[f as usize];
            // Rotate so that the split edge is t[0] → t[1].
            let k = (0..3)
                .find(|&k| {
                    let (x, y) = (t[k], t[(k + 1) % 3]);
                    (x == a && y == b) || (x == b && y == a)
                })
                .unwrap_or(0);
            let (p, q, r) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            self.tris[f as usize] = [p, m, r];
            self.remove_face_from(q, f);
            self.vf[m as usize].push(f);
            let g = self.tris.len() as u32;
            self.tris.push([m, q, r]);
            self.face_alive.push(true);
            self.vf[m as usize].push(g);
            self.vf[q as usize].push(g);
            self.vf[r as usize].push(g);
        }
        if fe {
            self.feat.remove(&key(a, b));
            self.feat.insert(key(a, m));
            self.feat.insert(key(m, b));
        }
        Some(m)
    }

    /// Which vertex goes, which stays, where the kept one ends and its class; `None` when the
    /// collapse would break the topology, a feature, the orientation or the length bound.
    fn collapse_plan(&self, a: u32, b: u32, max_ratio: f64) -> Option<(u32, u32, DVec3)> {
        let faces = self.faces_with_edge(a, b);
        let n = faces.len();
        if n == 0 || n > 2 {
            return None;
        }
        let (ca, cb) = (self.class[a as usize], self.class[b as usize]);
        let fe = self.is_feat(a, b);
        let (pa, pb) = (self.pos[a as usize], self.pos[b as usize]);
        let (r, k, p) = match (ca, cb) {
            (SMOOTH, SMOOTH) => (a, b, 0.5 * (pa + pb)),
            (SMOOTH, _) => (a, b, pb),
            (_, SMOOTH) => (b, a, pa),
            _ if !fe => return None,
            (CORNER, CORNER) => return None,
            (CORNER, _) => (b, a, pa),
            (_, CORNER) => (a, b, pb),
            _ => (a, b, 0.5 * (pa + pb)),
        };
        // Link condition: the common neighbours are exactly the opposite vertices.
        let mut na = Vec::new();
        let mut nbv = Vec::new();
        self.neighbours(a, &mut na);
        self.neighbours(b, &mut nbv);
        let common = na.iter().filter(|x| nbv.binary_search(x).is_ok()).count();
        if common != n {
            return None;
        }
        for &f in faces.as_slice() {
            let c = self.opposite(f, a, b);
            let need = if n == 2 { 4 } else { 2 };
            if self.vf[c as usize].len() < need {
                return None;
            }
        }
        if self.vf[a as usize].len() + self.vf[b as usize].len() < n + 4 {
            return None;
        }
        // A smooth vertex removed next to a boundary must not close the boundary onto itself.
        if n == 1 && !fe {
            return None;
        }
        let limit = max_ratio * self.target(a, b);
        for &w in na.iter().chain(nbv.iter()) {
            if w != a && w != b && self.len_at(k, self.pos[w as usize] - p) > limit {
                return None;
            }
        }
        // Distance of the old endpoints to the new fan: keeps thin tips and ridges.
        let (mut da, mut db) = (f64::INFINITY, f64::INFINITY);
        for &v in &[a, b] {
            for &f in &self.vf[v as usize] {
                if faces.as_slice().contains(&f) {
                    continue;
                }
                let t = self.tris[f as usize];
                let old = self.face_pos(f);
                let mut new = old;
                for i in 0..3 {
                    if t[i] == a || t[i] == b {
                        new[i] = p;
                    }
                }
                let no = Self::tri_normal(old);
                let nn = Self::tri_normal(new);
                let (lo, ln) = (no.length(), nn.length());
                if ln <= 1e-14 * (limit * limit) || nn.dot(no) <= 0.2 * lo * ln {
                    return None;
                }
                let d = |q: DVec3| {
                    closest_point_on_triangle(q, new[0], new[1], new[2])
                        .0
                        .distance(q)
                };
                da = da.min(d(pa));
                db = db.min(d(pb));
            }
        }
        let tol = MAX_COLLAPSE_DEVIATION * self.target(a, b);
        if da.min(pa.distance(p)) > tol || db.min(pb.distance(p)) > tol {
            return None;
        }
        Some((r, k, p))
    }

    /// Collapses `r` into `k`, moving `k` to `p`.
    fn collapse(&mut self, r: u32, k: u32, p: DVec3) {
        let faces = self.faces_with_edge(r, k);
        for &f in faces.as_slice() {
            self.face_alive[f as usize] = false;
            for v in self.tris[f as usize] {
                self.remove_face_from(v, f);
            }
        }
        let mut nb = Vec::new();
        self.neighbours(r, &mut nb);
        for &w in &nb {
            if self.feat.remove(&key(r, w)) && w != k {
                self.feat.insert(key(k, w));
            }
        }
        let moved = std::mem::take(&mut self.vf[r as usize]);
        for &f in &moved {
            for x in self.tris[f as usize].iter_mut() {
                if *x == r {
                    *x = k;
                }
            }
        }
        self.vf[k as usize].extend(moved);
        self.vert_alive[r as usize] = false;
        self.pos[k as usize] = p;
        self.size[k as usize] = self.size[k as usize].min(self.size[r as usize]);
        self.boundary[k as usize] |= self.boundary[r as usize];
    }

    /// Splits every edge longer than `ratio` × target, repeatedly, up to `passes` times.
    pub fn split_long(&mut self, ratio: f64, passes: usize) -> usize {
        let mut total = 0;
        for _ in 0..passes {
            let mut long: Vec<(f64, u32, u32)> = self
                .edges()
                .into_iter()
                .filter_map(|(a, b)| {
                    let r = self.ratio(a, b);
                    (r > ratio).then_some((r, a, b))
                })
                .collect();
            if long.is_empty() {
                break;
            }
            long.sort_by(|x, y| y.0.total_cmp(&x.0).then((x.1, x.2).cmp(&(y.1, y.2))));
            for (_, a, b) in long {
                if self.ratio(a, b) > ratio && self.split(a, b).is_some() {
                    total += 1;
                }
            }
        }
        total
    }

    /// Collapses edges shorter than `ratio` × target, shortest first (an edge a collapse makes
    /// shorter than the last one taken goes next).
    pub fn collapse_short(&mut self, ratio: f64, max_ratio: f64) -> usize {
        // A radix heap: the first round collapses a million-triangle input to the working
        // density, and a binary heap's pops took a sixth of the whole remesh there. Ratios are
        // non-negative, so their bits order as they do.
        let short: Vec<Short> = self
            .edges()
            .into_iter()
            .filter_map(|(a, b)| {
                let r = self.ratio(a, b);
                (r < ratio).then_some(Short(r.to_bits(), a, b))
            })
            .collect();
        let mut heap = RadixHeap::from_vec(short);
        let mut done = 0;
        let mut nb = Vec::new();
        while let Some(Short(bits, a, b)) = heap.pop() {
            if !self.vert_alive[a as usize] || !self.vert_alive[b as usize] {
                continue;
            }
            let r = self.ratio(a, b);
            if r >= ratio {
                continue;
            }
            if r.to_bits() != bits {
                heap.push(Short(r.to_bits(), a, b));
                continue;
            }
            if let Some((rm, k, p)) = self.collapse_plan(a, b, max_ratio) {
                self.collapse(rm, k, p);
                done += 1;
                self.neighbours(k, &mut nb);
                for &w in &nb {
                    let r = self.ratio(k, w);
                    if r < ratio {
                        heap.push(Short(r.to_bits(), k.min(w), k.max(w)));
                    }
                }
            }
        }
        done
    }

    /// Adds `delta` vertices (`delta > 0`: splits the longest edges against the size) or removes
    /// `-delta` (collapses the shortest), spread out: an edge touching a vertex already changed
    /// in this call waits for the next pass. Near the target the remesh's dead band (edges
    /// between 0.8 and 4/3 of the size stay) makes a size change of a per cent or two move the
    /// count by chance only; this moves it by the amount asked. Returns the vertices changed.
    pub fn adjust_count(&mut self, delta: i64, max_ratio: f64) -> usize {
        let want = delta.unsigned_abs() as usize;
        let mut done = 0;
        let mut nb = Vec::new();
        for _ in 0..4 {
            if done >= want {
                break;
            }
            let mut touched = vec![false; self.pos.len()];
            let mut edges: Vec<(f64, u32, u32)> = self
                .edges()
                .into_iter()
                .map(|(a, b)| (self.ratio(a, b), a, b))
                .collect();
            // Longest first for splits, shortest first for collapses; ties by index.
            edges.sort_by(|x, y| {
                let by_len = if delta > 0 {
                    y.0.total_cmp(&x.0)
                } else {
                    x.0.total_cmp(&y.0)
                };
                by_len.then((x.1, x.2).cmp(&(y.1, y.2)))
            });
            let before = done;
            for (_, a, b) in edges {
                if done >= want {
                    break;
                }
                if !self.vert_alive[a as usize]
                    || !self.vert_alive[b as usize]
                    || touched.get(a as usize).copied().unwrap_or(true)
                    || touched.get(b as usize).copied().unwrap_or(true)
                {
                    continue;
                }
                let changed = if delta > 0 {
                    self.split(a, b)
                } else {
                    self.collapse_plan(a, b, max_ratio).map(|(rm, k, p)| {
                        self.collapse(rm, k, p);
                        k
                    })
                };
                let Some(v) = changed else { continue };
                done += 1;
                self.neighbours(v, &mut nb);
                for &w in nb.iter().chain([v, a, b].iter()) {
                    if let Some(t) = touched.get_mut(w as usize) {
                        *t = true;
                    }
                }
            }
            if done == before {
                break;
            }
        }
        done
    }

    fn valence(&self, v: u32) -> i64 {
        self.vf[v as usize].len() as i64 + i64::from(self.boundary[v as usize])
    }

    fn ideal_valence(&self, v: u32) -> i64 {
        if self.boundary[v as usize] { 4 } else { 6 }
    }

    /// Flips interior non-feature edges where that brings valences closer to 6 (4 on the
    /// boundary) and the two triangles stay well shaped and consistently oriented.
    pub fn flip_valence(&mut self) -> usize {
        let mut done = 0;
        for (a, b) in self.edges() {
            if self.is_feat(a, b) {
                continue;
            }
            let faces = self.faces_with_edge(a, b);
            if faces.len() != 2 {
                continue;
            }
            let (f1, f2) = (faces.as_slice()[0], faces.as_slice()[1]);
            // Orient so that f1 runs a → b.
            let t1 = self.tris[f1 as usize];
            let runs_ab = (0..3).any(|k| t1[k] == a && t1[(k + 1) % 3] == b);
            let (f1, f2) = if runs_ab { (f1, f2) } else { (f2, f1) };
            let c = self.opposite(f1, a, b);
            let d = self.opposite(f2, a, b);
            if c == d || self.vf[a as usize].len() <= 3 || self.vf[b as usize].len() <= 3 {
                continue;
            }
            if self.vf[c as usize]
                .iter()
                .any(|&f| self.tris[f as usize].contains(&d))
            {
                continue;
            }
            let dev = |v: u32, delta: i64| {
                let x = self.valence(v) + delta - self.ideal_valence(v);
                x * x
            };
            let before = dev(a, 0) + dev(b, 0) + dev(c, 0) + dev(d, 0);
            let after = dev(a, -1) + dev(b, -1) + dev(c, 1) + dev(d, 1);
            if after >= before {
                continue;
            }
            let (pa, pb, pc, pd) = (
                self.pos[a as usize],
                self.pos[b as usize],
                self.pos[c as usize],
                self.pos[d as usize],
            );
            let n1 = Self::tri_normal([pa, pb, pc]).normalize_or_zero();
            let n2 = Self::tri_normal([pb, pa, pd]).normalize_or_zero();
            let m1 = Self::tri_normal([pb, pc, pd]).normalize_or_zero();
            let m2 = Self::tri_normal([pc, pa, pd]).normalize_or_zero();
            let avg = (n1 + n2).normalize_or_zero();
            if m1.dot(m2) < 0.5 || m1.dot(avg) < 0.5 || m2.dot(avg) < 0.5 || n1.dot(n2) < 0.5 {
                continue;
            }
            self.tris[f1 as usize] = [b, c, d];
            self.tris[f2 as usize] = [c, a, d];
            self.remove_face_from(a, f1);
            self.vf[d as usize].push(f1);
            self.remove_face_from(b, f2);
            self.vf[c as usize].push(f2);
            done += 1;
        }
        done
    }

    /// Area-weighted vertex normals.
    pub fn vertex_normals(&self) -> Vec<DVec3> {
        let mut n = vec![DVec3::ZERO; self.pos.len()];
        for (f, t) in self.tris.iter().enumerate() {
            if !self.face_alive[f] {
                continue;
            }
            let fnorm = Self::tri_normal(self.face_pos(f as u32));
            for &v in t {
                n[v as usize] += fnorm;
            }
        }
        n.iter().map(|x| x.normalize_or_zero()).collect()
    }

    /// One pass of tangential relaxation followed by projection onto the surface; moves that
    /// would flip a triangle are undone.
    pub fn relax(&mut self, surface: &Surface<'_>) {
        let normals = self.vertex_normals();
        let this = &*self;
        let moved: Vec<(DVec3, f64)> = (0..self.pos.len())
            .into_par_iter()
            .map(|v| {
                let p = this.pos[v];
                if !this.vert_alive[v] || this.class[v] == CORNER {
                    return (p, this.size[v]);
                }
                let mut nb = Vec::new();
                this.neighbours(v as u32, &mut nb);
                let target = if this.class[v] == FEATURE {
                    let f: Vec<DVec3> = nb
                        .iter()
                        .filter(|&&w| this.is_feat(v as u32, w))
                        .map(|&w| this.pos[w as usize])
                        .collect();
                    if f.len() != 2 {
                        return (p, this.size[v]);
                    }
                    let dir = (f[1] - f[0]).normalize_or_zero();
                    let mid = 0.5 * (f[0] + f[1]);
                    p + dir * dir.dot(mid - p)
                } else {
                    if nb.is_empty() {
                        return (p, this.size[v]);
                    }
                    let c =
                        nb.iter().map(|&w| this.pos[w as usize]).sum::<DVec3>() / nb.len() as f64;
                    let n = normals[v];
                    let o = this.dir[v];
                    let goal = if o == DVec3::ZERO {
                        c
                    } else {
                        // Each neighbour predicts v at the nearest non-zero point of its
                        // square lattice (sides and diagonals, spacing = target length).
                        let t = n.cross(o);
                        let h = this.size[v];
                        let mut sum = DVec3::ZERO;
                        for &w in &nb {
                            let q = this.pos[w as usize];
                            let d = p - q;
                            let (a, b) = (d.dot(o) / h, d.dot(t) / h);
                            let (mut ra, mut rb) = (a.round(), b.round());
                            if ra == 0.0 && rb == 0.0 {
                                if a.abs() >= b.abs() {
                                    ra = if a >= 0.0 { 1.0 } else { -1.0 };
                                } else {
                                    rb = if b >= 0.0 { 1.0 } else { -1.0 };
                                }
                            }
                            sum += q + h * (ra * o + rb * t);
                        }
                        let lat = sum / nb.len() as f64;
                        LATTICE_WEIGHT * lat + (1.0 - LATTICE_WEIGHT) * c
                    };
                    let d = goal - p;
                    p + d - n * n.dot(d)
                };
                // Only onto the sheet the vertex is on: across a thin rod the closest point of
                // a move may be on the far side, and repeated moves fold the ring flat.
                surface
                    .project_facing_sized(target, normals[v])
                    .unwrap_or((p, this.size[v]))
            })
            .collect();
        let old = std::mem::take(&mut self.pos);
        self.pos = moved.iter().map(|m| m.0).collect();
        for (v, m) in moved.iter().enumerate() {
            if self.vert_alive[v] && self.class[v] != CORNER {
                self.size[v] = m.1;
            }
        }
        // Undo moves around triangles that flipped or collapsed, three rounds at most.
        for _ in 0..3 {
            let mut bad = Vec::new();
            for (f, t) in self.tris.iter().enumerate() {
                if !self.face_alive[f] {
                    continue;
                }
                let o =
                    Self::tri_normal([old[t[0] as usize], old[t[1] as usize], old[t[2] as usize]]);
                let n = Self::tri_normal(self.face_pos(f as u32));
                if n.dot(o) <= 0.1 * n.length() * o.length() {
                    bad.extend_from_slice(t);
                }
            }
            if bad.is_empty() {
                break;
            }
            for v in bad {
                self.pos[v as usize] = old[v as usize];
            }
        }
    }

    /// Alive vertices and faces renumbered densely: positions, triangles, classes, boundary
    /// target sizes and feature edges in the new numbering.
    pub fn compact(&self) -> Compact {
        self.compact_map().0
    }

    /// [`WorkMesh::compact`] and the compact index of every vertex (`u32::MAX` for those
    /// dropped). The map is monotone, so anything ordered by vertex index keeps its order.
    pub fn compact_map(&self) -> (Compact, Vec<u32>) {
        let mut map = vec![u32::MAX; self.pos.len()];
        let mut pos = Vec::new();
        let mut class = Vec::new();
        let mut size = Vec::new();
        for (v, slot) in map.iter_mut().enumerate() {
            if self.vert_alive[v] && !self.vf[v].is_empty() {
                *slot = pos.len() as u32;
                pos.push(self.pos[v]);
                class.push(self.class[v]);
                size.push(self.size[v]);
            }
        }
        let tris: Vec<[u32; 3]> = self
            .tris
            .iter()
            .enumerate()
            .filter(|(f, _)| self.face_alive[*f])
            .map(|(_, t)| t.map(|v| map[v as usize]))
            .collect();
        let feat = self
            .feat
            .iter()
            .filter(|(a, b)| map[*a as usize] != u32::MAX && map[*b as usize] != u32::MAX)
            .map(|&(a, b)| key(map[a as usize], map[b as usize]))
            .collect();
        (
            Compact {
                pos,
                tris,
                class,
                feat,
                size,
            },
            map,
        )
    }
}

/// A compacted working mesh.
pub(crate) struct Compact {
    pub pos: Vec<DVec3>,
    pub tris: Vec<[u32; 3]>,
    pub class: Vec<u8>,
    pub feat: HashSet<(u32, u32)>,
    pub size: Vec<f64>,
}

/// A tiny inline vector of face ids (an edge has at most a few faces).
pub(crate) mod smallvec2 {
    /// Up to four face ids inline; more are dropped and flagged by `len() > 4`.
    #[derive(Default, Clone, Copy)]
    pub struct Small {
        items: [u32; 4],
        len: usize,
    }
    impl Small {
        /// Adds a face id.
        pub fn push(&mut self, f: u32) {
            if self.len < 4 {
                self.items[self.len] = f;
            }
            self.len += 1;
        }
        /// Number of ids pushed.
        pub fn len(&self) -> usize {
            self.len
        }
        /// True when empty.
        pub fn is_empty(&self) -> bool {
            self.len == 0
        }
        /// The stored ids.
        pub fn as_slice(&self) -> &[u32] {
            &self.items[..self.len.min(4)]
        }
    }
}
