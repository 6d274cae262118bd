//! Garland–Heckbert quadric edge collapse for triangle meshes, with the link condition, normal,
//! fold-over and quality checks, boundary and feature constraint quadrics, and a versioned
//! monotone queue (stale entries are skipped by comparing per-vertex version stamps; ties broken
//! by vertex id, then by push order, so the same input always gives the same output).
//!
//! Adjacency is a vertex → face reference list in compact arrays (`u32` ids): each vertex owns a
//! contiguous run of `refs`; a collapse appends the merged run at the end and compaction
//! rebuilds the array when it has grown too much. Faces removed by a collapse are only marked
//! dead, and other vertices' runs skip them.

use super::{
    BoundaryMode, DecimateMode, DecimateOptions, DecimateReport, target_faces, within_target,
};
use crate::heap::{RadixHeap, RadixKey};
use crate::topology::{tri_normal, tri_quality_of};
use glam::DVec3;
use montedoro_geom::{Faces, Mesh};
use rayon::prelude::*;

/// Cosine of the fold-over angle: adjacent faces may never end up more than 150° apart.
const FOLD_COS: f64 = -0.866_025_403_784_438_6;

/// Symmetric 4×4 quadric, upper triangle: a², ab, ac, ad, b², bc, bd, c², cd, d².
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Quadric(pub [f64; 10]);

impl Quadric {
    /// `w · (n·x + d)²`.
    pub(crate) fn plane(n: DVec3, d: f64, w: f64) -> Self {
        let (a, b, c) = (n.x, n.y, n.z);
        Self([
            w * a * a,
            w * a * b,
            w * a * c,
            w * a * d,
            w * b * b,
            w * b * c,
            w * b * d,
            w * c * c,
            w * c * d,
            w * d * d,
        ])
    }
    pub(crate) fn add(&mut self, o: &Self) {
        for (x, y) in self.0.iter_mut().zip(o.0.iter()) {
            *x += y;
        }
    }
    pub(crate) fn sum(&self, o: &Self) -> Self {
        let mut s = *self;
        s.add(o);
        s
    }
    /// Error at `p` (clamped at 0 against rounding).
    pub(crate) fn eval(&self, p: DVec3) -> f64 {
        let q = &self.0;
        let (x, y, z) = (p.x, p.y, p.z);
        let v = q[0] * x * x
            + 2.0 * q[1] * x * y
            + 2.0 * q[2] * x * z
            + 2.0 * q[3] * x
            + q[4] * y * y
            + 2.0 * q[5] * y * z
            + 2.0 * q[6] * y
            + q[7] * z * z
            + 2.0 * q[8] * z
            + q[9];
        v.max(0.0)
    }
    /// Minimiser of the quadric when the 3×3 system is well conditioned: the symmetric
    /// system solved by its adjugate, whose six cofactors also give the determinant (a general
    /// 3×3 determinant and inverse computed them twice, in the function most of the collapse
    /// loop's arithmetic is spent in).
    pub(crate) fn optimum(&self) -> Option<DVec3> {
        let q = &self.0;
        let (a00, a01, a02, a11, a12, a22) = (q[0], q[1], q[2], q[4], q[5], q[7]);
        let c00 = a11 * a22 - a12 * a12;
        let c01 = a02 * a12 - a01 * a22;
        let c02 = a01 * a12 - a02 * a11;
        let c11 = a00 * a22 - a02 * a02;
        let c12 = a01 * a02 - a00 * a12;
        let c22 = a00 * a11 - a01 * a01;
        let det = a00 * c00 + a01 * c01 + a02 * c02;
        let tr = (a00 + a11 + a22) / 3.0;
        if !(det.is_finite() && tr > 0.0 && det.abs() > 1e-9 * tr * tr * tr) {
            return None;
        }
        let (b0, b1, b2) = (-q[3], -q[6], -q[8]);
        let p = DVec3::new(
            c00 * b0 + c01 * b1 + c02 * b2,
            c01 * b0 + c11 * b1 + c12 * b2,
            c02 * b0 + c12 * b1 + c22 * b2,
        ) / det;
        p.is_finite().then_some(p)
    }
}

/// Queue entry packed in 16 bytes: `hi` = cost (as `f32` bits, monotone for costs ≥ 0, the
/// queue's key) and endpoint `a`; `lo` = endpoint `b` and the collapse count when it was pushed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Entry {
    hi: u64,
    lo: u64,
}

impl Entry {
    fn new(cost: f64, a: u32, b: u32, time: u32) -> Self {
        let c = cost as f32;
        let c = if c.is_nan() { f32::MAX } else { c.max(0.0) };
        Self {
            hi: ((c.to_bits() as u64) << 32) | a as u64,
            lo: ((b as u64) << 32) | time as u64,
        }
    }
    fn a(&self) -> u32 {
        self.hi as u32
    }
    fn b(&self) -> u32 {
        (self.lo >> 32) as u32
    }
    fn time(&self) -> u32 {
        self.lo as u32 & !WAIVE_QUALITY
    }
    /// Pushed back after a quality rejection, at a penalised cost: the quality floor no longer
    /// applies to it.
    fn waives_quality(&self) -> bool {
        self.lo as u32 & WAIVE_QUALITY != 0
    }
}

impl RadixKey for Entry {
    /// The cost alone: a batch takes every entry up to a cost bound and sorts them itself, so
    /// the order among equal costs does not matter, and with the endpoint in the key's low bits
    /// entries of one cost sat in separate buckets and were moved down again at every pop.
    fn key(&self) -> u64 {
        self.hi >> 32
    }
}

/// Flag bit in an entry's time: see [`Entry::waives_quality`].
const WAIVE_QUALITY: u32 = 1 << 31;

/// Cost factor of a collapse that would create a triangle below the quality floor: it goes back
/// into the heap at this multiple of its cost (plus [`QUALITY_EDGE_WEIGHT`] × its edge length
/// squared), and is taken when nothing cheaper is left. Rejecting such collapses outright left
/// only expensive ones elsewhere: on a sliver-rich marching-tetrahedra TIN at 10 % the mean
/// distance grew 300×.
const QUALITY_PENALTY: f64 = 4.0;

/// Weight of the squared edge length in a quality-rejected collapse's new cost: it orders the
/// free (flat) ones, shortest first, and keeps them behind the cheap collapses of flat regions.
/// Small: at 1e-4 (a hundredth of the length) it outweighed the real error of the curved ones,
/// and the 1.5 M-triangle statue at 10 % came out 6 % further from the input than pymeshlab's
/// (1e-6: 4 % closer; the real scans' distances the same to three digits); at 0 the flat ones
/// pop again at once, and the same run took 40 s.
const QUALITY_EDGE_WEIGHT: f64 = 1e-6;

const ALIVE: u8 = 1;
const BOUNDARY: u8 = 2;
const FROZEN: u8 = 4;
/// Collapsed into during the current batch: its edges are queued when the batch ends.
const DIRTY: u8 = 8;

enum Reject {
    Topology,
    Normal,
    Quality,
    Locked,
}

struct State {
    pos: Vec<DVec3>,
    centre: DVec3,
    tris: Vec<[u32; 3]>,
    face_alive: Vec<bool>,
    vstart: Vec<u32>,
    vcount: Vec<u32>,
    refs: Vec<u32>,
    quad: Vec<Quadric>,
    /// Collapse count when each vertex last changed; entries older than that are stale.
    changed: Vec<u32>,
    /// Collapses so far.
    time: u32,
    flags: Vec<u8>,
    mark: Vec<u32>,
    stamp: u32,
    locked_boundary: bool,
    cos_normal: f64,
    min_quality: f64,
    normals: Option<Vec<DVec3>>,
    colors: Option<Vec<[u8; 3]>>,
    // scratch
    fs: Vec<u32>,
    fr: Vec<u32>,
    fan: Vec<(u32, u32, u32, DVec3)>,
    /// Vertices collapsed into during the current batch ([`DIRTY`]).
    dirty: Vec<u32>,
    /// Reference-list length at which [`State::compact`] runs.
    compact_at: usize,
}

/// Counts of what the collapse loop did.
#[derive(Default)]
struct Tally {
    collapses: usize,
    rejected_topology: usize,
    rejected_normal: usize,
    rejected_quality: usize,
    rejected_locked: usize,
    max_error: f64,
    peak_heap: usize,
}

impl Tally {
    fn add(&mut self, o: &Tally) {
        self.collapses += o.collapses;
        self.rejected_topology += o.rejected_topology;
        self.rejected_normal += o.rejected_normal;
        self.rejected_quality += o.rejected_quality;
        self.rejected_locked += o.rejected_locked;
        self.max_error = self.max_error.max(o.max_error);
        self.peak_heap += o.peak_heap;
    }
}

impl State {
    fn faces_of(&self, v: u32) -> &[u32] {
        let s = self.vstart[v as usize] as usize;
        &self.refs[s..s + self.vcount[v as usize] as usize]
    }

    fn is(&self, v: u32, flag: u8) -> bool {
        self.flags[v as usize] & flag != 0
    }

    /// Collapse position and cost of edge `(a, b)`, `None` when it may not collapse.
    fn cost(&self, a: u32, b: u32) -> Option<(f64, DVec3)> {
        if self.is(a, FROZEN) || self.is(b, FROZEN) {
            return None;
        }
        let (ba, bb) = (self.is(a, BOUNDARY), self.is(b, BOUNDARY));
        let q = self.quad[a as usize].sum(&self.quad[b as usize]);
        let (pa, pb) = (
            self.pos[a as usize] - self.centre,
            self.pos[b as usize] - self.centre,
        );
        if self.locked_boundary && (ba || bb) {
            if ba && bb {
                return None;
            }
            let p = if ba { pa } else { pb };
            return Some((q.eval(p), p + self.centre));
        }
        let mid = 0.5 * (pa + pb);
        if let Some(p) = q.optimum()
            && (p - mid).length_squared() <= (pb - pa).length_squared()
        {
            return Some((q.eval(p), p + self.centre));
        }
        // Best point on the segment: a parabola through the errors at both ends and the middle.
        let (f0, fm, f1) = (q.eval(pa), q.eval(mid), q.eval(pb));
        let c1 = -3.0 * f0 + 4.0 * fm - f1;
        let c2 = 2.0 * f0 - 4.0 * fm + 2.0 * f1;
        let t = if c2 > 0.0 {
            (-c1 / (2.0 * c2)).clamp(0.0, 1.0)
        } else if f0 <= f1 {
            0.0
        } else {
            1.0
        };
        let p = pa + t * (pb - pa);
        let mut best = (q.eval(p), p);
        for cand in [(f0, pa), (fm, mid), (f1, pb)] {
            if cand.0 < best.0 {
                best = cand;
            }
        }
        Some((best.0, best.1 + self.centre))
    }

    fn entry(&self, a: u32, b: u32) -> Option<Entry> {
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        self.cost(a, b)
            .map(|(cost, _)| Entry::new(cost, a, b, self.time))
    }

    /// Alive faces of `v` into `out`.
    fn gather(&self, v: u32, out: &mut Vec<u32>) {
        out.clear();
        out.extend(
            self.faces_of(v)
                .iter()
                .copied()
                .filter(|&f| self.face_alive[f as usize]),
        );
    }

    fn alive_face_count(&self, v: u32) -> usize {
        self.faces_of(v)
            .iter()
            .filter(|&&f| self.face_alive[f as usize])
            .count()
    }

    /// Checks the collapse of `r` into `s` at `p`; on success leaves the faces of `s` in `fs`
    /// and of `r` in `fr`.
    fn check(&mut self, s: u32, r: u32, p: DVec3, quality: bool) -> Result<(), Reject> {
        let mut fs = std::mem::take(&mut self.fs);
        let mut fr = std::mem::take(&mut self.fr);
        self.gather(s, &mut fs);
        self.gather(r, &mut fr);
        let floor = if quality { self.min_quality } else { 0.0 };
        let res = self.check_with(s, r, p, &fs, &fr, floor);
        self.fs = fs;
        self.fr = fr;
        res
    }

    fn check_with(
        &mut self,
        s: u32,
        r: u32,
        p: DVec3,
        fs: &[u32],
        fr: &[u32],
        min_quality: f64,
    ) -> Result<(), Reject> {
        // The faces on the edge (at most two on a manifold edge; a third rejects).
        let mut on_edge = [u32::MAX; 2];
        let mut n_shared = 0;
        for &f in fr {
            if self.tris[f as usize].contains(&s) {
                if n_shared == 2 {
                    return Err(Reject::Topology);
                }
                on_edge[n_shared] = f;
                n_shared += 1;
            }
        }
        let shared = &on_edge[..n_shared];
        if shared.is_empty() {
            return Err(Reject::Topology);
        }
        if shared.len() == 2 && self.is(s, BOUNDARY) && self.is(r, BOUNDARY) {
            return Err(Reject::Topology);
        }
        if self.locked_boundary && shared.len() == 1 {
            return Err(Reject::Locked);
        }
        // Geometry of the faces that stay, rotated so the moved corner comes first.
        let mut fan = std::mem::take(&mut self.fan);
        fan.clear();
        let res = (|| {
            for &f in fs.iter().chain(fr.iter()) {
                if shared.contains(&f) {
                    continue;
                }
                let t = self.tris[f as usize];
                let k = t.iter().position(|&v| v == s || v == r).unwrap_or(0);
                let (x, y) = (t[(k + 1) % 3], t[(k + 2) % 3]);
                let (px, py) = (self.pos[x as usize], self.pos[y as usize]);
                let old = self.pos[t[k] as usize];
                let n0 = tri_normal(old, px, py);
                let n1 = tri_normal(p, px, py);
                let (l0, l1) = (n0.length(), n1.length());
                if l1 <= 1e-300 || l1.is_nan() || n0.dot(n1) < self.cos_normal * l0 * l1 {
                    return Err(Reject::Normal);
                }
                let q1 = tri_quality_of(p, px, py, l1);
                if q1 < min_quality && q1 < tri_quality_of(old, px, py, l0) {
                    return Err(Reject::Quality);
                }
                fan.push((f, x, y, n1 / l1));
            }
            // Link condition: the common neighbours of s and r are exactly the opposite vertices
            // (after the geometry, which rejects far more often and reads less).
            self.stamp = self.stamp.wrapping_add(2);
            if self.stamp < 2 {
                self.mark.iter_mut().for_each(|m| *m = 0);
                self.stamp = 2;
            }
            let (st, st2) = (self.stamp, self.stamp + 1);
            for &f in fs {
                for &v in &self.tris[f as usize] {
                    if v != s {
                        self.mark[v as usize] = st;
                    }
                }
            }
            let mut common = 0;
            for &f in fr {
                for &v in &self.tris[f as usize] {
                    if v != r && v != s && self.mark[v as usize] == st {
                        self.mark[v as usize] = st2;
                        common += 1;
                    }
                }
            }
            if common != shared.len() {
                return Err(Reject::Topology);
            }
            for &f in shared {
                let t = self.tris[f as usize];
                let c = t.iter().copied().find(|&v| v != s && v != r).unwrap_or(s);
                let n = self.alive_face_count(c);
                let boundary = self.is(c, BOUNDARY);
                if (!boundary && n <= 3) || (boundary && n <= 1) {
                    return Err(Reject::Topology);
                }
            }
            // Adjacent faces of the new fan.
            for i in 0..fan.len() {
                let (_, _, yi, ni) = fan[i];
                for (j, &(_, xj, _, nj)) in fan.iter().enumerate() {
                    if i != j && xj == yi && ni.dot(nj) < FOLD_COS {
                        return Err(Reject::Normal);
                    }
                }
            }
            // Faces across the outer edges of the fan. Whether a face is alive is asked last,
            // of the one or two with the right corners: asked of every face at `x`, it was a
            // second cache miss per face.
            for &(f, x, y, n) in fan.iter() {
                for &g in self.faces_of(x) {
                    if g == f {
                        continue;
                    }
                    let t = self.tris[g as usize];
                    if t.contains(&y)
                        && !t.contains(&s)
                        && !t.contains(&r)
                        && self.face_alive[g as usize]
                    {
                        let m = tri_normal(
                            self.pos[t[0] as usize],
                            self.pos[t[1] as usize],
                            self.pos[t[2] as usize],
                        )
                        .normalize_or_zero();
                        if n.dot(m) < FOLD_COS {
                            return Err(Reject::Normal);
                        }
                    }
                }
            }
            Ok(())
        })();
        self.fan = fan;
        res
    }

    /// Performs the checked collapse of `r` into `s` at `p`; returns the number of faces removed.
    fn collapse(&mut self, s: u32, r: u32, p: DVec3) -> usize {
        let fs = std::mem::take(&mut self.fs);
        let fr = std::mem::take(&mut self.fr);
        let mut removed = 0;
        let new_start = self.refs.len() as u32;
        for &f in &fr {
            let t = &mut self.tris[f as usize];
            if t.contains(&s) {
                self.face_alive[f as usize] = false;
                removed += 1;
            } else {
                for v in t.iter_mut() {
                    if *v == r {
                        *v = s;
                    }
                }
            }
        }
        for &f in fs.iter().chain(fr.iter()) {
            if self.face_alive[f as usize] {
                self.refs.push(f);
            }
        }
        self.vstart[s as usize] = new_start;
        self.vcount[s as usize] = self.refs.len() as u32 - new_start;
        self.vcount[r as usize] = 0;
        // Attributes along the edge.
        let (ps, pr) = (self.pos[s as usize], self.pos[r as usize]);
        let d = pr - ps;
        let t = if d.length_squared() > 0.0 {
            ((p - ps).dot(d) / d.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        if let Some(n) = self.normals.as_mut() {
            let v = n[s as usize].lerp(n[r as usize], t);
            n[s as usize] = v.try_normalize().unwrap_or(n[s as usize]);
        }
        if let Some(c) = self.colors.as_mut() {
            let (a, b) = (c[s as usize], c[r as usize]);
            c[s as usize] = std::array::from_fn(|k| {
                (a[k] as f64 + t * (b[k] as f64 - a[k] as f64)).round() as u8
            });
        }
        self.pos[s as usize] = p;
        let qr = self.quad[r as usize];
        self.quad[s as usize].add(&qr);
        let fl = self.flags[r as usize] & BOUNDARY;
        self.flags[s as usize] |= fl;
        self.flags[r as usize] &= !ALIVE;
        self.time += 1;
        self.changed[s as usize] = self.time;
        self.changed[r as usize] = self.time;
        self.fs = fs;
        self.fr = fr;
        removed
    }

    /// New heap entries for every edge at `s`.
    fn push_edges(&mut self, s: u32, heap: &mut RadixHeap<Entry>) {
        self.stamp = self.stamp.wrapping_add(2);
        if self.stamp < 2 {
            self.mark.iter_mut().for_each(|m| *m = 0);
            self.stamp = 2;
        }
        let st = self.stamp;
        let start = self.vstart[s as usize] as usize;
        let end = start + self.vcount[s as usize] as usize;
        for i in start..end {
            let f = self.refs[i];
            if !self.face_alive[f as usize] {
                continue;
            }
            for &v in &self.tris[f as usize] {
                if v != s && self.mark[v as usize] != st {
                    self.mark[v as usize] = st;
                    if !self.is(v, DIRTY)
                        && let Some(e) = self.entry(s, v)
                    {
                        heap.push(e);
                    }
                }
            }
        }
    }

    /// Queues the edges of the vertices collapsed into since the last call, each edge once,
    /// with the costs as they stand now. Queued after every collapse, an edge was queued again
    /// at every later collapse next to it in the same batch, and only the last entry was
    /// current: the entries wait for the next batch anyway, so the costs of the stale ones were
    /// computed for nothing.
    fn flush(&mut self, heap: &mut RadixHeap<Entry>, tally: &mut Tally) {
        let dirty = std::mem::take(&mut self.dirty);
        for &s in &dirty {
            self.flags[s as usize] &= !DIRTY;
            if self.is(s, ALIVE) {
                self.push_edges(s, heap);
            }
        }
        tally.peak_heap = tally.peak_heap.max(heap.len());
        self.dirty = dirty;
        self.dirty.clear();
    }

    /// Rebuilds the reference lists from the alive faces.
    fn compact(&mut self) {
        let (vstart, vcount, refs) = vertex_faces(self.pos.len(), &self.tris, &self.face_alive);
        self.vstart = vstart;
        self.vcount = vcount;
        self.refs = refs;
    }

    /// Drops the dead faces and the vertices no alive face uses, keeping the order of both, and
    /// returns the old id of every vertex and face kept. After the block passes at 10 %, a
    /// tenth of the vertices are left, spread over arrays sized for all of them; packed, the
    /// collapses that follow read dense arrays. Every decision depends on the order of vertex
    /// and face ids only, never on their values, so the result is the one the unpacked state
    /// would give.
    fn pack(&mut self) -> (Vec<u32>, Vec<u32>) {
        let mut new_of = vec![u32::MAX; self.pos.len()];
        for (t, _) in self.tris.iter().zip(&self.face_alive).filter(|x| *x.1) {
            for &v in t {
                new_of[v as usize] = 0;
            }
        }
        let mut old_vertex = Vec::new();
        for (v, n) in new_of.iter_mut().enumerate() {
            if *n == 0 {
                *n = old_vertex.len() as u32;
                old_vertex.push(v as u32);
            }
        }
        let old_face: Vec<u32> = (0..self.tris.len() as u32)
            .filter(|&f| self.face_alive[f as usize])
            .collect();
        self.tris = old_face
            .iter()
            .map(|&f| self.tris[f as usize].map(|v| new_of[v as usize]))
            .collect();
        self.face_alive = vec![true; old_face.len()];
        fn pick<T: Copy>(x: &[T], old: &[u32]) -> Vec<T> {
            old.iter().map(|&v| x[v as usize]).collect()
        }
        self.pos = pick(&self.pos, &old_vertex);
        self.quad = pick(&self.quad, &old_vertex);
        self.flags = pick(&self.flags, &old_vertex);
        self.changed = pick(&self.changed, &old_vertex);
        self.normals = self.normals.as_deref().map(|x| pick(x, &old_vertex));
        self.colors = self.colors.as_deref().map(|x| pick(x, &old_vertex));
        self.mark = vec![0; old_vertex.len()];
        self.stamp = 2;
        self.compact();
        self.compact_at = 3 * self.refs.len() + 1024;
        (old_vertex, old_face)
    }

    /// An entry for every edge that may collapse, in edge order, computed in parallel chunks
    /// of vertices (the chunks in order: the heap gets the entries in the order one pass
    /// would give them).
    fn all_entries(&self) -> Vec<Vec<Entry>> {
        edge_runs(
            &self.vstart,
            &self.vcount,
            &self.refs,
            &self.tris,
            &self.face_alive,
            |out, a, run| {
                let mut last = u32::MAX;
                for &(b, _) in run {
                    if b != last {
                        last = b;
                        out.extend(self.entry(a, b));
                    }
                }
            },
        )
    }
}

impl State {
    /// Pops and performs collapses until `alive` faces reach `floor`, the queue is empty or the
    /// cheapest entry left costs more than `max_cost` (it stays queued). Returns whether the
    /// queue ran empty.
    ///
    /// Entries are taken in batches: every queued entry up to [`BOUND_STEP`] times the cheapest
    /// (and at most `max_cost`; all of cost 0 at once), in vertex order, while the edges those
    /// collapses change are queued when the batch ends ([`State::flush`]: on the 1.5M statue
    /// at 10 %, 2.07 s → 1.89 s). One entry at a time, the edges a collapse makes
    /// cheaper pop at once and pile the next collapses onto the vertex just moved: on the 1.5M
    /// statue at 70 %, that was 464k normal and 499k quality rejections for 223k collapses, and
    /// 15k and 237k in batches, at a smaller distance and 0.6 of the time.
    fn run(
        &mut self,
        heap: &mut RadixHeap<Entry>,
        alive: &mut usize,
        floor: usize,
        max_cost: f32,
        tally: &mut Tally,
    ) -> bool {
        tally.peak_heap = tally.peak_heap.max(heap.len());
        let mut batch: Vec<Entry> = Vec::new();
        while *alive > floor {
            batch.clear();
            let mut band = max_cost;
            let mut empty = false;
            loop {
                let Some(e) = heap.pop() else {
                    empty = true;
                    break;
                };
                let cost = f32::from_bits((e.hi >> 32) as u32);
                if cost > band {
                    heap.push(e);
                    break;
                }
                if batch.is_empty() {
                    band = (cost * BOUND_STEP).min(max_cost);
                }
                batch.push(e);
            }
            if batch.is_empty() {
                return empty;
            }
            // In vertex order, which is spatial (Morton) order: the collapses of a batch
            // then walk the mesh instead of jumping across it (a sixth of the time on a 1.4M
            // scan).
            batch.sort_unstable_by_key(|e| (e.a(), e.b(), e.lo));
            for (i, &e) in batch.iter().enumerate() {
                if *alive <= floor {
                    for &rest in &batch[i..] {
                        heap.push(rest);
                    }
                    self.flush(heap, tally);
                    return false;
                }
                self.attempt(e, heap, alive, tally);
            }
            self.flush(heap, tally);
        }
        false
    }

    /// Performs the collapse of entry `e` if it is current and passes the checks.
    fn attempt(
        &mut self,
        e: Entry,
        heap: &mut RadixHeap<Entry>,
        alive: &mut usize,
        tally: &mut Tally,
    ) {
        let (a, b, t) = (e.a(), e.b(), e.time());
        if self.changed[a as usize] > t
            || self.changed[b as usize] > t
            || !self.is(a, ALIVE)
            || !self.is(b, ALIVE)
        {
            return;
        }
        let Some((cost, p)) = self.cost(a, b) else {
            tally.rejected_locked += 1;
            return;
        };
        // The survivor is the endpoint that must not move (locked boundary), else `a`.
        let (s, r) = if self.locked_boundary && self.is(b, BOUNDARY) {
            (b, a)
        } else {
            (a, b)
        };
        match self.check(s, r, p, !e.waives_quality()) {
            Ok(()) => {
                *alive -= self.collapse(s, r, p);
                tally.collapses += 1;
                tally.max_error = tally.max_error.max(cost);
                if !self.is(s, DIRTY) {
                    self.flags[s as usize] |= DIRTY;
                    self.dirty.push(s);
                }
                if self.refs.len() > self.compact_at {
                    self.compact();
                }
            }
            Err(Reject::Topology) => tally.rejected_topology += 1,
            Err(Reject::Normal) => tally.rejected_normal += 1,
            Err(Reject::Quality) => {
                tally.rejected_quality += 1;
                let edge = self.pos[a as usize].distance_squared(self.pos[b as usize]);
                let penalised = QUALITY_PENALTY * cost + QUALITY_EDGE_WEIGHT * edge;
                heap.push(Entry::new(penalised, a, b, t | WAIVE_QUALITY));
            }
            Err(Reject::Locked) => tally.rejected_locked += 1,
        }
    }

    /// Bytes of the working arrays (the queue not included).
    fn bytes(&self) -> usize {
        self.pos.capacity() * 24
            + self.tris.capacity() * 12
            + self.face_alive.capacity()
            + (self.vstart.capacity() + self.vcount.capacity() + self.refs.capacity()) * 4
            + self.quad.capacity() * 80
            + (self.changed.capacity() + self.mark.capacity()) * 4
            + self.flags.capacity()
    }

    /// The part of the mesh in vertex range `lo..hi` (a slab of the canonical, Morton-sorted
    /// order) as a state of its own: its interior faces (all corners in the range), and every
    /// vertex on a face outside or next to such a vertex frozen. An edge that may collapse then
    /// has its whole neighbourhood — both stars, the faces across the fan's outer edges, the
    /// opposite corners' valences — inside the block, so each check is the one the whole mesh
    /// would make. Returns the state and the global ids of its faces.
    /// `candidates` are the faces whose smallest corner is in the range.
    fn block(&self, lo: u32, hi: u32, candidates: &[u32]) -> (State, Vec<u32>) {
        let n = (hi - lo) as usize;
        let inside = |f: u32| self.tris[f as usize].iter().all(|&v| v >= lo && v < hi);
        let mut frozen = vec![false; n];
        for v in lo..hi {
            if self.faces_of(v).iter().any(|&f| !inside(f)) {
                frozen[(v - lo) as usize] = true;
            }
        }
        let seam: Vec<u32> = (lo..hi).filter(|&v| frozen[(v - lo) as usize]).collect();
        for v in seam {
            for &f in self.faces_of(v) {
                for &w in &self.tris[f as usize] {
                    if w >= lo && w < hi {
                        frozen[(w - lo) as usize] = true;
                    }
                }
            }
        }
        let faces: Vec<u32> = candidates.iter().copied().filter(|&f| inside(f)).collect();
        let tris: Vec<[u32; 3]> = faces
            .iter()
            .map(|&f| self.tris[f as usize].map(|v| v - lo))
            .collect();
        let face_alive = vec![true; tris.len()];
        let (vstart, vcount, refs) = vertex_faces(n, &tris, &face_alive);
        let range = lo as usize..hi as usize;
        let flags = self.flags[range.clone()]
            .iter()
            .zip(&frozen)
            .map(|(&f, &z)| if z { f | FROZEN } else { f })
            .collect();
        let compact_at = 3 * refs.len() + 1024;
        let state = State {
            pos: self.pos[range.clone()].to_vec(),
            centre: self.centre,
            face_alive,
            tris,
            vstart,
            vcount,
            refs,
            quad: self.quad[range.clone()].to_vec(),
            changed: vec![0; n],
            time: 0,
            flags,
            mark: vec![0; n],
            stamp: 2,
            locked_boundary: self.locked_boundary,
            cos_normal: self.cos_normal,
            min_quality: self.min_quality,
            normals: self.normals.as_ref().map(|x| x[range.clone()].to_vec()),
            colors: self.colors.as_ref().map(|x| x[range.clone()].to_vec()),
            fs: Vec::new(),
            fr: Vec::new(),
            fan: Vec::new(),
            dirty: Vec::new(),
            compact_at,
        };
        (state, faces)
    }

    /// Decimates the slabs `bounds[k]..bounds[k + 1]` of the vertex order in parallel until
    /// all but [`SEQUENTIAL_SHARE`] of the blocks' share of the reduction to `target` is done,
    /// then writes them back and rebuilds the adjacency. The blocks take collapses in rounds of
    /// a common cost bound that grows each round, so the cheap collapses go first everywhere,
    /// as they would in one queue; what is left (the frozen seams between blocks and the last
    /// part of the reduction) is for a pass with other slabs or the whole mesh afterwards. The
    /// slabs, the bounds and every block's order depend only on the mesh, so the result is the
    /// same for any number of threads. Returns the faces alive and the blocks' peak bytes.
    fn reduce_in_blocks(
        &mut self,
        bounds: &[u32],
        target: usize,
        tally: &mut Tally,
    ) -> (usize, usize) {
        let nf = self.face_alive.iter().filter(|&&a| a).count();
        let blocks = bounds.len() - 1;
        struct Block {
            lo: u32,
            state: State,
            faces: Vec<u32>,
            heap: RadixHeap<Entry>,
            alive: usize,
            /// Faces with a frozen corner.
            fixed: usize,
            tally: Tally,
            done: bool,
        }
        // Each block's candidate faces in face order: listed per chunk of faces in parallel,
        // then joined per block in chunk order.
        const CHUNK: usize = 1 << 16;
        let chunked: Vec<Vec<Vec<u32>>> = self
            .tris
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(c, ts)| {
                let mut lists = vec![Vec::new(); blocks];
                for (i, t) in ts.iter().enumerate() {
                    let f = c * CHUNK + i;
                    if self.face_alive[f] {
                        let v = t.iter().copied().min().unwrap_or(0);
                        lists[bounds[1..blocks].partition_point(|&b| b <= v)].push(f as u32);
                    }
                }
                lists
            })
            .collect();
        let candidates: Vec<Vec<u32>> = (0..blocks)
            .into_par_iter()
            .map(|k| chunked.iter().flat_map(|l| l[k].iter().copied()).collect())
            .collect();
        drop(chunked);
        let mut parts: Vec<Block> = (0..blocks)
            .into_par_iter()
            .map(|k| {
                let (lo, hi) = (bounds[k], bounds[k + 1]);
                let (state, faces) = self.block(lo, hi, &candidates[k]);
                let heap = RadixHeap::from_parts(state.all_entries());
                let alive = faces.len();
                let fixed = state
                    .tris
                    .iter()
                    .filter(|t| t.iter().any(|&v| state.is(v, FROZEN)))
                    .count();
                Block {
                    lo,
                    state,
                    faces,
                    heap,
                    alive,
                    fixed,
                    tally: Tally::default(),
                    done: false,
                }
            })
            .collect();
        let inside = parts.iter().map(|b| b.faces.len()).sum::<usize>();
        // The blocks' share of the target, and their goal. The seams between blocks stay whole
        // for the end, and so does the last part of the reduction, where the blocks' caps
        // below would otherwise decide the distribution. Faces with a frozen corner mostly stay
        // too: the goal counts them as they are and gives the blocks a share of the target for
        // the rest only. Counted in the share, they made the blocks cut the rest further than
        // one queue would: on the 1.5M statue at 10 % with 16 blocks, where 15 % of a block's
        // vertices are frozen, that raised the mean distance by a third.
        let fixed = parts.iter().map(|b| b.fixed).sum::<usize>();
        let movable = inside - fixed;
        let share = (movable as f64 * target as f64 / nf as f64).ceil() as usize;
        let goal = fixed + share + ((movable - share) as f64 * SEQUENTIAL_SHARE) as usize;
        let bytes = parts
            .iter()
            .map(|b| b.state.bytes() + b.heap.len() * std::mem::size_of::<Entry>())
            .sum::<usize>();
        // Cost bounds: zero first (flat regions), then from the smallest queued cost up, by
        // `BOUND_STEP` a round.
        let smallest = parts
            .iter()
            .flat_map(|b| b.heap.iter())
            .map(|e| f32::from_bits((e.hi >> 32) as u32))
            .filter(|&c| c > 0.0)
            .fold(f32::INFINITY, f32::min);
        // The blocks hold their own copies of the per-vertex arrays and adjacency. The whole
        // mesh's adjacency is rebuilt from them; its positions and quadrics are kept and
        // overwritten: freed and allocated again, their 78 MB on a 1.5 M-triangle mesh came
        // back as fresh pages, one page fault per 4 KB in the sequential write-back (a twentieth
        // of the decimation).
        self.refs = Vec::new();
        let mut bound = 0.0f32;
        let mut alive = inside;
        while alive > goal && !parts.iter().all(|b| b.done) && bound.is_finite() {
            // No block may take more than its part of what is left to the goal in one round,
            // so together they never pass it (and the whole never passes the target). Only
            // the last rounds are held back by this; no block has a share of its own, so a
            // flat block goes as far as its costs allow, as it would in one queue.
            let active = parts.iter().filter(|b| !b.done).count();
            let cap = (alive - goal).div_ceil(active);
            parts.par_iter_mut().filter(|b| !b.done).for_each(|b| {
                let floor = b.alive.saturating_sub(cap);
                b.done = b
                    .state
                    .run(&mut b.heap, &mut b.alive, floor, bound, &mut b.tally);
            });
            alive = parts.iter().map(|b| b.alive).sum::<usize>();
            bound = if bound == 0.0 {
                smallest
            } else {
                bound * BOUND_STEP
            };
        }
        // Write the blocks back. Their vertex ranges tile the mesh's in order, so positions and
        // quadrics are their concatenation.
        for b in parts {
            let lo = b.lo as usize;
            let hi = lo + b.state.pos.len();
            self.pos[lo..hi].copy_from_slice(&b.state.pos);
            self.quad[lo..hi].copy_from_slice(&b.state.quad);
            for v in 0..b.state.pos.len() {
                let g = lo + v;
                let kept = b.state.flags[v] & (ALIVE | BOUNDARY);
                self.flags[g] = (self.flags[g] & !(ALIVE | BOUNDARY)) | kept;
            }
            if let (Some(dst), Some(src)) = (self.normals.as_mut(), b.state.normals.as_ref()) {
                dst[lo..lo + src.len()].copy_from_slice(src);
            }
            if let (Some(dst), Some(src)) = (self.colors.as_mut(), b.state.colors.as_ref()) {
                dst[lo..lo + src.len()].copy_from_slice(src);
            }
            for (i, &f) in b.faces.iter().enumerate() {
                self.tris[f as usize] = b.state.tris[i].map(|v| v + b.lo);
                self.face_alive[f as usize] = b.state.face_alive[i];
            }
            tally.add(&b.tally);
        }
        self.compact();
        self.compact_at = 3 * self.refs.len() + 1024;
        let alive = self.face_alive.iter().filter(|&&a| a).count();
        (alive, bytes)
    }
}

/// Vertex → face references of the alive faces in compact arrays: `(start, count, refs)`, each
/// vertex's faces a run `refs[start..start + count]` in face order.
fn vertex_faces(n: usize, tris: &[[u32; 3]], alive: &[bool]) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
    let mut count = vec![0u32; n];
    for (t, _) in tris.iter().zip(alive).filter(|x| *x.1) {
        for &v in t {
            count[v as usize] += 1;
        }
    }
    let mut start = vec![0u32; n];
    let mut acc = 0u32;
    for (s, c) in start.iter_mut().zip(&count) {
        *s = acc;
        acc += c;
    }
    let mut refs = vec![0u32; acc as usize];
    let mut fill = start.clone();
    for (f, (t, _)) in tris.iter().zip(alive).enumerate().filter(|x| *x.1.1) {
        for &v in t {
            refs[fill[v as usize] as usize] = f as u32;
            fill[v as usize] += 1;
        }
    }
    (start, count, refs)
}

/// Vertices per parallel task of [`edge_runs`].
const EDGE_CHUNK: usize = 4096;

/// The undirected edges of the alive faces by their smaller end, in order, each vertex's run of
/// `(other end, face)` sorted, handed to `emit` with a chunk's output buffer; returns the
/// chunks' outputs in vertex order. Built from the vertex → face runs, so no sort of the whole
/// table is needed (on a 1.5 M-triangle mesh the global sort of 4.5 M half-edges was a tenth of
/// the decimation), and the chunks are never joined into one table (copying the 54 MB table of
/// a 1.5 M-triangle mesh, and the memory it touched for the first time, cost more than the
/// work on it). A face appears in a run once per corner at that vertex, those copies adjacent
/// ([`vertex_faces`] lists runs in face order and a collapse never puts one face in both runs
/// it merges), so adjacent repeats are skipped; a face with a repeated corner still gives each
/// of its edges, as [`crate::topology::edge_faces`] does.
fn edge_runs<R: Send>(
    vstart: &[u32],
    vcount: &[u32],
    refs: &[u32],
    tris: &[[u32; 3]],
    alive: &[bool],
    emit: impl Fn(&mut Vec<R>, u32, &[(u32, u32)]) + Sync,
) -> Vec<Vec<R>> {
    let n = vstart.len();
    (0..n.div_ceil(EDGE_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            let mut local: Vec<(u32, u32)> = Vec::new();
            for a in c * EDGE_CHUNK..n.min((c + 1) * EDGE_CHUNK) {
                local.clear();
                let s = vstart[a] as usize;
                let mut prev = u32::MAX;
                for &f in &refs[s..s + vcount[a] as usize] {
                    if f == prev || !alive[f as usize] {
                        continue;
                    }
                    prev = f;
                    let t = tris[f as usize];
                    for k in 0..3 {
                        let (x, y) = (t[k], t[(k + 1) % 3]);
                        if x != y && x.min(y) as usize == a {
                            local.push((x.max(y), f));
                        }
                    }
                }
                if !local.is_empty() {
                    local.sort_unstable();
                    emit(&mut out, a as u32, &local);
                }
            }
            out
        })
        .collect()
}

/// Single fan test: the faces of `v` are connected through edges at `v` (faces sharing a corner
/// other than `v`). Each face's other corners are read once into `corners`, and the search
/// partitions `order` into reached and unreached faces, so the quadratic part of the test
/// compares integers in two small arrays instead of reading each face's corners again.
fn single_fan(
    v: u32,
    faces: &[u32],
    tris: &[[u32; 3]],
    corners: &mut Vec<[u32; 2]>,
    order: &mut Vec<usize>,
) -> bool {
    if faces.len() <= 1 {
        return true;
    }
    corners.clear();
    corners.extend(faces.iter().map(|&f| {
        // The corners other than `v`; one repeated when the face has only one, none (never
        // equal to a vertex) when it has none.
        let mut c = [u32::MAX; 2];
        let mut k = 0;
        for &x in &tris[f as usize] {
            if x != v && k < 2 {
                c[k] = x;
                k += 1;
            }
        }
        if k == 1 {
            c[1] = c[0];
        }
        c
    }));
    let shares = |a: [u32; 2], b: [u32; 2]| {
        a[0] != u32::MAX && (a[0] == b[0] || a[0] == b[1] || a[1] == b[0] || a[1] == b[1])
    };
    let n = faces.len();
    order.clear();
    order.extend(0..n);
    let (mut head, mut reached) = (0, 1);
    while head < reached {
        let ci = corners[order[head]];
        head += 1;
        let mut j = reached;
        while j < n {
            if shares(ci, corners[order[j]]) {
                order.swap(j, reached);
                reached += 1;
            }
            j += 1;
        }
    }
    reached == n
}

/// Factor between the cost bounds of successive block rounds: small, so the last round
/// overshoots the blocks' goal little (every block then stops at about the same cost, as one
/// queue over the whole mesh would).
const BOUND_STEP: f32 = 1.25;

/// Bounds of `blocks` equal slabs of `nv` vertices (`0`, …, `nv`), or with `shifted` of slabs
/// moved by half a slab (half slabs at both ends, one slab more).
fn slab_bounds(nv: usize, blocks: usize, shifted: bool) -> Vec<u32> {
    let at = |halves: usize| (nv * halves / (2 * blocks)) as u32;
    if shifted {
        let mut b = vec![0];
        b.extend((0..blocks).map(|k| at(2 * k + 1)));
        b.push(nv as u32);
        b
    } else {
        (0..=blocks).map(|k| at(2 * k)).collect()
    }
}

/// Share of the input's faces left above the target below which the second, shifted pass of
/// blocks is not worth its set-up.
const SECOND_PASS_MIN_SHARE: f64 = 0.01;

/// Share of the reduction left to the whole mesh after the parallel blocks.
const SEQUENTIAL_SHARE: f64 = 0.15;

/// Blocks for a mesh of `faces` faces: none below 400k faces (the blocks' seams and set-up
/// would cost more than they save), then more for larger meshes. A function of the mesh only,
/// never of the thread count, so the output is too. From 400k, 16 rather than 8: smaller blocks
/// leave a thread idle for less at the end of each round, and their arrays fit the caches
/// better (the 1.5M statue at 10 %: 1.99 → 1.86 s, the 1.4M armadillo: 2.57 → 2.35 s, distances
/// the same to three digits).
fn auto_blocks(faces: usize) -> usize {
    match faces {
        0..400_000 => 1,
        400_000..16_000_000 => 16,
        _ => 32,
    }
}

/// Quadric edge collapse of a triangle mesh already in canonical order.
pub(crate) fn decimate_triangles(mesh: &Mesh, opts: &DecimateOptions) -> (Mesh, DecimateReport) {
    decimate_in_blocks(mesh, opts, auto_blocks(mesh.face_count()))
}

/// [`decimate_triangles`] with the first part of the reduction in `blocks` parallel slabs (1:
/// all on the whole mesh).
fn decimate_in_blocks(
    mesh: &Mesh,
    opts: &DecimateOptions,
    blocks: usize,
) -> (Mesh, DecimateReport) {
    let nv = mesh.positions.len();
    // A triangle mesh: its flat index array read as triangles.
    let tris: Vec<[u32; 3]> = mesh.faces.indices().as_chunks::<3>().0.to_vec();
    let nf = tris.len();
    let target = target_faces(opts.target, nf);
    let bbox = mesh.bbox();
    let centre = if bbox.is_empty() {
        DVec3::ZERO
    } else {
        bbox.center()
    };

    let (vstart, vcount, refs) = vertex_faces(nv, &tris, &vec![true; nf]);
    let mut flags = vec![ALIVE; nv];
    // Faces with a repeated corner freeze their vertices.
    for t in &tris {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            for &v in t {
                flags[v as usize] |= FROZEN;
            }
        }
    }

    // Plane quadrics, area weighted, in coordinates centred on the bounding box. Each vertex
    // sums its faces' planes in face order (its reference run), in parallel; the sums are the
    // ones a scatter over the faces in order would give.
    let area_normals: Vec<DVec3> = tris
        .par_iter()
        .map(|t| {
            tri_normal(
                mesh.positions[t[0] as usize],
                mesh.positions[t[1] as usize],
                mesh.positions[t[2] as usize],
            )
        })
        .collect();
    let plane_of = |f: u32| {
        let n2 = area_normals[f as usize];
        let l = n2.length();
        if l.is_nan() || l <= 0.0 {
            return None;
        }
        let n = n2 / l;
        let p0 = mesh.positions[tris[f as usize][0] as usize];
        let d = -n.dot(p0 - centre);
        Some(Quadric::plane(
            n,
            d,
            if opts.area_weighted { 0.5 * l } else { 1.0 },
        ))
    };
    let mut quad: Vec<Quadric> = (0..nv)
        .into_par_iter()
        .map(|v| {
            let s = vstart[v] as usize;
            let mut q = Quadric::default();
            for &f in &refs[s..s + vcount[v] as usize] {
                if let Some(p) = plane_of(f) {
                    q.add(&p);
                }
            }
            q
        })
        .collect();
    // Edges: boundary and feature constraints, non-manifold and inconsistent edges freeze.
    // Found in parallel (only the few such edges are listed), applied in edge order.
    enum EdgeEvent {
        Boundary(u32, u32, u32),
        Freeze(u32, u32),
        Feature(u32, u32, u32, u32),
    }
    let boundary_w = match opts.boundary {
        BoundaryMode::Weighted(w) => w.max(0.0),
        BoundaryMode::Locked => 0.0,
    };
    let feature_cos = opts.feature_angle.map(|a| a.to_radians().cos());
    let forward = |f: u32, a: u32, b: u32| {
        let t = tris[f as usize];
        (0..3).any(|k| t[k] == a && t[(k + 1) % 3] == b)
    };
    let all_alive = vec![true; nf];
    let events = edge_runs(&vstart, &vcount, &refs, &tris, &all_alive, |out, a, run| {
        for edge in run.chunk_by(|x, y| x.0 == y.0) {
            let b = edge[0].0;
            match *edge {
                [(_, f)] => out.push(EdgeEvent::Boundary(a, b, f)),
                [(_, f), (_, g)] => {
                    if f == g || forward(f, a, b) == forward(g, a, b) {
                        out.push(EdgeEvent::Freeze(a, b));
                    } else if let Some(c) = feature_cos {
                        let (nf_, ng) = (
                            area_normals[f as usize].normalize_or_zero(),
                            area_normals[g as usize].normalize_or_zero(),
                        );
                        if nf_.dot(ng) < c {
                            out.push(EdgeEvent::Feature(a, b, f, g));
                        }
                    }
                }
                _ => out.push(EdgeEvent::Freeze(a, b)),
            }
        }
    });
    drop(all_alive);
    let constraint = |quad: &mut Vec<Quadric>, a: u32, b: u32, f: u32, w: f64| {
        let (pa, pb) = (
            mesh.positions[a as usize] - centre,
            mesh.positions[b as usize] - centre,
        );
        let e = pb - pa;
        let n = area_normals[f as usize].normalize_or_zero();
        let m = e.cross(n).normalize_or_zero();
        if m != DVec3::ZERO && w > 0.0 {
            let scale = if opts.area_weighted {
                e.length_squared()
            } else {
                1.0
            };
            let q = Quadric::plane(m, -m.dot(pa), w * scale);
            quad[a as usize].add(&q);
            quad[b as usize].add(&q);
        }
    };
    for event in events.iter().flatten() {
        match *event {
            EdgeEvent::Boundary(a, b, f) => {
                flags[a as usize] |= BOUNDARY;
                flags[b as usize] |= BOUNDARY;
                constraint(&mut quad, a, b, f, boundary_w);
            }
            EdgeEvent::Freeze(a, b) => {
                flags[a as usize] |= FROZEN;
                flags[b as usize] |= FROZEN;
            }
            EdgeEvent::Feature(a, b, f, g) => {
                constraint(&mut quad, a, b, f, opts.feature_weight);
                constraint(&mut quad, a, b, g, opts.feature_weight);
            }
        }
    }
    drop(events);
    drop(area_normals);
    // Vertices whose faces form more than one fan freeze.
    let multi_fan: Vec<u32> = (0..nv as u32)
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(seen, stack), v| {
                let s = vstart[v as usize] as usize;
                let faces = &refs[s..s + vcount[v as usize] as usize];
                (!single_fan(v, faces, &tris, seen, stack)).then_some(v)
            },
        )
        .flatten()
        .collect();
    for v in multi_fan {
        flags[v as usize] |= FROZEN;
    }
    let frozen_vertices = flags.iter().filter(|&&f| f & FROZEN != 0).count();

    let compact_at = 3 * refs.len() + 1024;
    let mut st = State {
        pos: mesh.positions.clone(),
        centre,
        tris,
        face_alive: vec![true; nf],
        vstart,
        vcount,
        refs,
        quad,
        changed: vec![0; nv],
        time: 0,
        flags,
        mark: vec![0; nv],
        stamp: 2,
        locked_boundary: opts.boundary == BoundaryMode::Locked,
        cos_normal: opts.max_normal_angle.clamp(0.0, 180.0).to_radians().cos(),
        min_quality: opts.min_quality.max(0.0),
        normals: if opts.preserve_attributes {
            mesh.normals.clone()
        } else {
            None
        },
        colors: if opts.preserve_attributes {
            mesh.colors.clone()
        } else {
            None
        },
        fs: Vec::new(),
        fr: Vec::new(),
        fan: Vec::new(),
        dirty: Vec::new(),
        compact_at,
    };

    let mut report = DecimateReport {
        mode: DecimateMode::Triangles,
        input_faces: nf,
        target_faces: target,
        output_faces: nf,
        target_met: true,
        collapses: 0,
        rejected_topology: 0,
        rejected_normal: 0,
        rejected_quality: 0,
        rejected_locked: 0,
        frozen_vertices,
        max_error: 0.0,
        working_bytes: 0,
        folded_faces: 0,
    };
    let mut tally = Tally::default();
    let mut alive_faces = nf;
    let mut block_bytes = 0;
    // Blocks only for large reductions: at 70 % of a 1.5 M-triangle statue they saved 10 % of
    // the time and doubled the (sub-nanometre) mean distance; at 30 % and 10 % they save a third
    // and more at equal or smaller distances.
    // The ids of the state's vertices and faces in the input, once packed ([`State::pack`]).
    let mut packed: Option<(Vec<u32>, Vec<u32>)> = None;
    let pack = |st: &mut State, packed: &mut Option<(Vec<u32>, Vec<u32>)>| {
        let (v, f) = st.pack();
        *packed = Some(match packed.take() {
            None => (v, f),
            Some((pv, pf)) => (
                v.iter().map(|&x| pv[x as usize]).collect(),
                f.iter().map(|&x| pf[x as usize]).collect(),
            ),
        });
    };
    if blocks > 1 && 2 * target <= nf {
        // The first part of the reduction in parallel blocks; then most of what is left in
        // blocks shifted by half a slab, whose middles are the first pass's frozen seams; the
        // rest on the whole mesh.
        let nv = st.pos.len();
        let (alive, bytes) =
            st.reduce_in_blocks(&slab_bounds(nv, blocks, false), target, &mut tally);
        alive_faces = alive;
        block_bytes = bytes;
        if alive_faces.saturating_sub(target) as f64 > SECOND_PASS_MIN_SHARE * nf as f64 {
            // The shifted slabs of the input's vertex order, over the vertices left.
            pack(&mut st, &mut packed);
            let shifted: Vec<u32> = match &packed {
                Some((old, _)) => slab_bounds(nv, blocks, true)
                    .iter()
                    .map(|&b| old.partition_point(|&v| v < b) as u32)
                    .collect(),
                None => slab_bounds(nv, blocks, true),
            };
            let (alive, bytes) = st.reduce_in_blocks(&shifted, target, &mut tally);
            alive_faces = alive;
            block_bytes = block_bytes.max(bytes);
        }
        if alive_faces > target {
            pack(&mut st, &mut packed);
        }
    }
    let mut pass = 0;
    while alive_faces > target {
        let mut heap = RadixHeap::from_parts(st.all_entries());
        let before = tally.collapses;
        st.run(
            &mut heap,
            &mut alive_faces,
            target,
            f32::INFINITY,
            &mut tally,
        );
        pass += 1;
        if tally.collapses == before || pass >= 4 {
            break;
        }
    }
    report.collapses = tally.collapses;
    report.rejected_topology = tally.rejected_topology;
    report.rejected_normal = tally.rejected_normal;
    report.rejected_quality = tally.rejected_quality;
    report.rejected_locked = tally.rejected_locked;
    report.max_error = tally.max_error;
    report.working_bytes =
        st.bytes() + block_bytes.max(tally.peak_heap * std::mem::size_of::<Entry>());

    // Output: referenced vertices in canonical order, alive faces in order.
    let input_vertex = |v: usize| packed.as_ref().map_or(v, |p| p.0[v] as usize);
    let input_face = |f: usize| packed.as_ref().map_or(f, |p| p.1[f] as usize);
    let mut new_of = vec![u32::MAX; st.pos.len()];
    for (f, t) in st.tris.iter().enumerate() {
        if st.face_alive[f] {
            for &v in t {
                new_of[v as usize] = 0;
            }
        }
    }
    let mut next = 0u32;
    let mut kept: Vec<usize> = Vec::new();
    for (v, n) in new_of.iter_mut().enumerate() {
        if *n == 0 {
            *n = next;
            next += 1;
            kept.push(v);
        }
    }
    let mut faces = Faces::with_capacity(alive_faces, 3);
    let mut groups = mesh
        .face_groups
        .as_ref()
        .map(|_| Vec::with_capacity(alive_faces));
    for (f, t) in st.tris.iter().enumerate() {
        if st.face_alive[f] {
            faces.push(&t.map(|v| new_of[v as usize]));
            if let (Some(g), Some(src)) = (groups.as_mut(), mesh.face_groups.as_ref()) {
                g.push(src[input_face(f)]);
            }
        }
    }
    let out = Mesh {
        origin: mesh.origin,
        positions: kept.iter().map(|&v| st.pos[v]).collect(),
        faces,
        normals: if opts.preserve_attributes {
            st.normals
                .as_ref()
                .map(|n| kept.iter().map(|&v| n[v]).collect())
        } else {
            mesh.normals
                .as_ref()
                .map(|n| kept.iter().map(|&v| n[input_vertex(v)]).collect())
        },
        colors: if opts.preserve_attributes {
            st.colors
                .as_ref()
                .map(|c| kept.iter().map(|&v| c[v]).collect())
        } else {
            mesh.colors
                .as_ref()
                .map(|c| kept.iter().map(|&v| c[input_vertex(v)]).collect())
        },
        face_groups: groups,
        group_names: mesh.group_names.clone(),
    };
    report.output_faces = out.face_count();
    report.target_met = within_target(report.output_faces, target);
    (out, report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::{canonicalize, count_foldovers};
    use montedoro_geom::spatial::TriangleBvh;
    use montedoro_geom::synthetic::statue::{StatueParams, statue_mesh};

    fn mean_distance(from: &Mesh, to: &Mesh) -> f64 {
        let bvh = TriangleBvh::new(to);
        let sum: f64 = from
            .positions
            .iter()
            .map(|p| bvh.closest(*p).map_or(0.0, |c| c.distance_squared.sqrt()))
            .sum();
        sum / from.positions.len() as f64 / from.bbox().diagonal()
    }

    /// The 120k-triangle statue in canonical order, options for 10 %, and that decimation in one
    /// queue.
    fn statue_to_ten_percent_in_one_queue() -> (Mesh, DecimateOptions, Mesh) {
        let m = canonicalize(&statue_mesh(&StatueParams {
            target_triangles: 120_000,
            ..Default::default()
        }))
        .mesh;
        let opts = DecimateOptions {
            target: crate::decimate::Target::Ratio(0.1),
            ..Default::default()
        };
        let (one, _) = decimate_in_blocks(&m, &opts, 1);
        (m, opts, one)
    }

    /// Many blocks leave many faces at frozen seam vertices; the goal counts them as staying,
    /// so the blocks do not cut the rest further than one queue would (counted in the share,
    /// 16 blocks were 95 times further from the input here).
    #[test]
    fn many_blocks_stay_as_close_as_one_queue() {
        let (m, opts, one) = statue_to_ten_percent_in_one_queue();
        let (many, report) = decimate_in_blocks(&m, &opts, 16);
        assert!(report.target_met, "{report:?}");
        let (d1, d16) = (mean_distance(&m, &one), mean_distance(&m, &many));
        assert!(d16 < 1.05 * d1, "16 blocks {d16:e}, one queue {d1:e}");
    }

    /// The blocks take the collapses the whole mesh's queue would, in about the same order:
    /// the result is as sound and as close, and the same bytes for any thread count.
    #[test]
    fn blocks_decimate_like_one_queue_for_any_thread_count() {
        let (m, opts, one) = statue_to_ten_percent_in_one_queue();
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map(|pool| pool.install(|| decimate_in_blocks(&m, &opts, 4)))
        };
        let Ok((four, report)) = run(2) else {
            panic!("thread pool")
        };
        assert!(report.target_met, "{report:?}");
        assert_eq!(four.face_count(), one.face_count());
        let stats = montedoro_geom::ops::mesh_stats::mesh_stats(&four);
        assert!(stats.is_ok_and(|s| s.non_manifold_edges == 0 && s.boundary_edges == 0));
        // No new fold-overs (the input has four, in seams the blocks leave to the end).
        assert!(count_foldovers(&four, 150.0) <= count_foldovers(&m, 150.0));
        let (d1, d4) = (mean_distance(&m, &one), mean_distance(&m, &four));
        assert!(d4 < 1.1 * d1, "blocks {d4:e}, one queue {d1:e}");
        let Ok((serial, _)) = run(1) else {
            panic!("thread pool")
        };
        assert_eq!(serial.positions, four.positions);
        assert_eq!(serial.faces, four.faces);
    }

    /// Undirected edges `(lo, hi, face)` of the alive faces, sorted, in vertex chunks
    /// ([`edge_runs`]), joined.
    fn sorted_edges(
        vstart: &[u32],
        vcount: &[u32],
        refs: &[u32],
        tris: &[[u32; 3]],
        alive: &[bool],
    ) -> Vec<(u32, u32, u32)> {
        edge_runs(vstart, vcount, refs, tris, alive, |out, a, run| {
            out.extend(run.iter().map(|&(b, f)| (a, b, f)));
        })
        .concat()
    }

    /// The per-vertex edge table is the sorted half-edge table, repeated corners and
    /// non-manifold edges included, and leaves out dead faces.
    #[test]
    fn sorted_edges_match_the_sorted_edge_table() {
        let mut tris: Vec<[u32; 3]> = Vec::new();
        let mut x = 12345u64;
        let mut next = |n: u64| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 33) % n) as u32
        };
        for _ in 0..3000 {
            tris.push([next(400), next(400), next(400)]);
        }
        tris.push([7, 7, 9]);
        tris.push([9, 7, 9]);
        let mut faces = Faces::with_capacity(tris.len(), 3);
        for t in &tris {
            faces.push(t);
        }
        let all = vec![true; tris.len()];
        let (vs, vc, refs) = vertex_faces(400, &tris, &all);
        assert_eq!(
            sorted_edges(&vs, &vc, &refs, &tris, &all),
            crate::topology::edge_faces(&faces)
        );
        let alive: Vec<bool> = (0..tris.len()).map(|f| f % 3 != 0).collect();
        let want: Vec<(u32, u32, u32)> = crate::topology::edge_faces(&faces)
            .into_iter()
            .filter(|e| alive[e.2 as usize])
            .collect();
        assert_eq!(sorted_edges(&vs, &vc, &refs, &tris, &alive), want);
    }
}
