//! Watertight fitting of layout regions: neighbouring patches share their boundary curves exactly.
//!
//! 1. **Nodes** are the corners of every region. Each region side is cut at the nodes lying on it into
//!    *segments* (vertex chains between two nodes); a segment is shared by the (at most two) regions along it,
//!    also across T-junctions, where one region's side holds several of its neighbours' sides.
//! 2. Segments are joined into layout lines where the grid runs straight on through a regular vertex, and every
//!    line is fitted once: a clamped cubic B-spline through its nodes, approximating the polyline (its vertices
//!    and edge midpoints) to the tolerance, vertex `k` of `n` at `k/n`, knots on the vertex grid.
//! 3. A region's side curve is its segments joined end to end, segment `[a0, a1]` of a side of `n` quads on the
//!    parameter interval `[a0/n, a1/n]` (C0 at T-junctions, where the knot is repeated). The u knot vector of the
//!    surface is the union of its bottom and top curves' knots (both refined to it, which leaves them unchanged),
//!    the v knot vector that of its left and right curves.
//! 4. The control net's boundary ring is those four curves; the interior is the least-squares fit to the
//!    region's mesh on the half grid — vertices, edge midpoints and quad centres (means of their corners) at
//!    parameters `(a/2w, b/2h)` — so the surface follows the faces and not only their corners. With the ring
//!    fixed, the normal equations of the interior are the Kronecker product of the two directions' Gram
//!    matrices, so the fit is two banded solves. A tiny ridge towards the Coons patch of the ring keeps
//!    under-determined nets well posed.
//! 5. Where a half-grid point deviates more than the tolerance, the spans holding it are halved (in the
//!    boundary curves too, exactly; knots stay on vertices) and the interior refitted. Where the mesh's own
//!    faceting exceeds the tolerance, the result is the least-squares compromise between corners and faces.
//!
//! Two neighbours therefore evaluate the same segment curve along their shared boundary: the gap is rounding.

use crate::layout::Region;
use crate::topology::QuadTopology;
use crate::{FaceCell, PatchInfo};
use glam::DVec3;
use montedoro_nurbs::banded::BandedMatrix;
use montedoro_nurbs::basis::{basis_funs, find_span};
use montedoro_nurbs::fit::interpolate_with_params;
use montedoro_nurbs::{NurbsCurve, NurbsError, NurbsSurface};
use rayon::prelude::*;
use std::collections::HashMap;

/// Degree in both directions.
const P: usize = 3;
/// Weight of the second-difference smoothing of the interior fit, relative to the largest Gram entry.
const SMOOTHING: f64 = 1e-4;
/// Refinement rounds of the interior fit.
const ROUNDS: usize = 8;

/// One segment on a region side: the shared segment, whether the side runs it backwards, and its grid
/// index range along the side.
#[derive(Debug, Clone, Copy)]
struct SegUse {
    seg: usize,
    reversed: bool,
    a0: usize,
    a1: usize,
}

/// A fitted region: its surface, what it stands for, and the cells of its quads.
pub type FittedRegion = (NurbsSurface, PatchInfo, Vec<(u32, FaceCell)>);

/// Vertex chain of side `side` of `r`, in the surface's parameter direction: 0 bottom (`v = 0`, along u),
/// 1 top (`v = 1`), 2 left (`u = 0`, along v), 3 right (`u = 1`).
fn side_chain(r: &Region, side: usize) -> Vec<u32> {
    let g = |a: u32, b: u32| r.grid[(a * (r.h + 1) + b) as usize];
    match side {
        0 => (0..=r.w).map(|a| g(a, 0)).collect(),
        1 => (0..=r.w).map(|a| g(a, r.h)).collect(),
        2 => (0..=r.h).map(|b| g(0, b)).collect(),
        _ => (0..=r.h).map(|b| g(r.w, b)).collect(),
    }
}

fn region_corners(r: &Region) -> [u32; 4] {
    let g = |a: u32, b: u32| r.grid[(a * (r.h + 1) + b) as usize];
    [g(0, 0), g(r.w, 0), g(r.w, r.h), g(0, r.h)]
}

/// The shared boundary curves of a set of regions.
pub struct Boundaries {
    uses: Vec<[Vec<SegUse>; 4]>,
    /// One curve per layout line, on `[0, 1]`, vertex `k` of `n` at `k/n`.
    curves: Vec<Option<NurbsCurve>>,
    /// Where each segment lies on its line.
    seg_line: Vec<SegOnLine>,
    /// Side vertex chains per region (vertices identified by position).
    chains: Vec<[Vec<u32>; 4]>,
    /// The lines' vertex chains.
    lines: Vec<Vec<u32>>,
}

/// A segment's place on its line: line index, vertex index range `[k0, k1]` on the line (`k0 < k1`), the line's
/// vertex count minus one, and whether the segment's stored chain runs along the line.
#[derive(Debug, Clone, Copy)]
struct SegOnLine {
    line: usize,
    k0: usize,
    k1: usize,
    n: usize,
    forward: bool,
}

/// A layout line: segments joined end to end where the grid runs straight on through a regular vertex (across
/// T-junctions and crossings), as one vertex chain with the segment ends marked.
struct Line {
    chain: Vec<u32>,
    nodes: Vec<usize>,
}

/// Joins segments into lines. At a segment end `v` reached from `u`, the line goes on along the edge opposite
/// `u` when `v` is a regular interior vertex and a segment starts there.
fn build_lines(
    topo: &QuadTopology,
    canon: &[u32],
    segs: &[Vec<u32>],
) -> (Vec<Line>, Vec<SegOnLine>) {
    // A line along a crease runs on; one that crosses it stops there (it would round the corner).
    let crease = crate::layout::crease_half_edges(topo);
    let mut crease_edge: std::collections::HashSet<(u32, u32)> = std::collections::HashSet::new();
    let mut on_crease = vec![false; topo.positions.len()];
    for h in (0..crease.len() as u32).filter(|&h| crease[h as usize]) {
        let (a, b) = (canon[topo.origin(h) as usize], canon[topo.dest(h) as usize]);
        crease_edge.insert((a.min(b), a.max(b)));
        on_crease[a as usize] = true;
        on_crease[b as usize] = true;
    }
    // Segment by its first edge, in either direction: (a, b) -> (segment, runs forward from a).
    let mut by_edge: HashMap<(u32, u32), (usize, bool)> = HashMap::new();
    for (si, c) in segs.iter().enumerate() {
        let n = c.len();
        by_edge.insert((c[0], c[1]), (si, true));
        by_edge.insert((c[n - 1], c[n - 2]), (si, false));
    }
    let straight_on = |u: u32, v: u32| -> Option<u32> {
        if !topo.is_regular_interior(v)
            || (on_crease[v as usize] && !crease_edge.contains(&(u.min(v), u.max(v))))
        {
            return None;
        }
        let ring = topo.ring(v);
        let i = ring
            .iter()
            .position(|&h| canon[topo.dest(h) as usize] == u)?;
        let x = canon[topo.dest(ring[(i + 2) % ring.len()]) as usize];
        Some(x)
    };
    // Oriented chain of a segment.
    let oriented = |si: usize, fw: bool| -> Vec<u32> {
        let mut c = segs[si].clone();
        if !fw {
            c.reverse();
        }
        c
    };
    let mut seg_line = vec![
        SegOnLine {
            line: usize::MAX,
            k0: 0,
            k1: 0,
            n: 0,
            forward: true,
        };
        segs.len()
    ];
    let mut lines = Vec::new();
    for start in 0..segs.len() {
        if seg_line[start].line != usize::MAX {
            continue;
        }
        let mut taken = vec![start];
        let mut parts: std::collections::VecDeque<(usize, bool)> = [(start, true)].into();
        // Forward.
        loop {
            let &(si, fw) = parts.back().expect("non-empty");
            let c = oriented(si, fw);
            let (u, v) = (c[c.len() - 2], c[c.len() - 1]);
            let Some(x) = straight_on(u, v) else { break };
            match by_edge.get(&(v, x)) {
                Some(&(sj, fwj)) if !taken.contains(&sj) && seg_line[sj].line == usize::MAX => {
                    taken.push(sj);
                    parts.push_back((sj, fwj));
                }
                _ => break,
            }
        }
        // Backward.
        loop {
            let &(si, fw) = parts.front().expect("non-empty");
            let c = oriented(si, fw);
            let (u, v) = (c[1], c[0]);
            let Some(x) = straight_on(u, v) else { break };
            match by_edge.get(&(v, x)) {
                Some(&(sj, fwj)) if !taken.contains(&sj) && seg_line[sj].line == usize::MAX => {
                    taken.push(sj);
                    // That segment runs from v to x: the line runs it backwards.
                    parts.push_front((sj, !fwj));
                }
                _ => break,
            }
        }
        let li = lines.len();
        let mut chain: Vec<u32> = Vec::new();
        let mut nodes = vec![0usize];
        let total: usize = parts.iter().map(|&(si, _)| segs[si].len() - 1).sum();
        for &(si, fw) in &parts {
            let c = oriented(si, fw);
            let k0 = chain.len().saturating_sub(1);
            if chain.is_empty() {
                chain.extend_from_slice(&c);
            } else {
                chain.extend_from_slice(&c[1..]);
            }
            let k1 = chain.len() - 1;
            nodes.push(k1);
            seg_line[si] = SegOnLine {
                line: li,
                k0,
                k1,
                n: total,
                forward: fw,
            };
        }
        lines.push(Line { chain, nodes });
    }
    (lines, seg_line)
}

/// A clamped cubic through every node of the line (weighted least squares, nodes weighted 1e8)
/// approximating the polyline to `tol`, vertex `k` of `n` at `k/n`: the data are the vertices and
/// the edge midpoints (where the mesh is between them), interior knots equally spaced on the vertex
/// grid; at most one knot per vertex (the least-squares fit then still has two data per span).
fn fit_line(topo: &QuadTopology, line: &Line, tol: f64) -> Result<NurbsCurve, NurbsError> {
    let verts: Vec<DVec3> = line
        .chain
        .iter()
        .map(|&v| topo.positions[v as usize])
        .collect();
    let n = verts.len() - 1;
    if n < 3 {
        let c = interpolate_with_params(&verts, &uniform(n), n)?;
        return c.elevate_degree(P - n);
    }
    let pts: Vec<DVec3> = (0..=2 * n)
        .map(|j| 0.5 * (verts[j / 2] + verts[j.div_ceil(2)]))
        .collect();
    let params = uniform(2 * n);
    let mut weight = vec![1.0; 2 * n + 1];
    for &k in &line.nodes {
        weight[2 * k] = 1e8;
    }
    // At least as many control points as nodes, or the nodes cannot all be met.
    let mut spans = line.nodes.len().saturating_sub(P).max(1).min(n);
    loop {
        let mut knots = vec![0.0; P + 1];
        knots.extend((1..spans).map(|j| ((j * n) as f64 / spans as f64).round() / n as f64));
        knots.extend([1.0; P + 1]);
        let count = spans + P;
        let rows = basis_rows(&knots, count, &params);
        let mut a = BandedMatrix::zeros(count, P, P);
        let mut b = vec![DVec3::ZERO; count];
        for ((f, v), (&w, &q)) in rows.iter().zip(weight.iter().zip(&pts)) {
            for i in 0..=P {
                b[f + i] += w * v[i] * q;
                for j in 0..=P {
                    a.add(f + i, f + j, w * v[i] * v[j]);
                }
            }
        }
        a.factor()?;
        a.solve_in_place(&mut b);
        let curve = NurbsCurve::new(P, knots, b, None)?;
        let forward = runs_forward(&curve, &verts);
        if spans == n {
            // Where even a knot per vertex leaves a loop (very uneven edges on a tight bend), the
            // polyline itself, C0 at every vertex, is the line.
            return if forward {
                Ok(curve)
            } else {
                polyline_curve(&verts)
            };
        }
        // Nodes are shared with the crossing lines: they must be met to rounding, the rest to `tol`.
        let nodes_met = line.nodes.iter().all(|&k| {
            curve.point(params[2 * k]).distance(verts[k]) <= 1e-9 * (1.0 + verts[k].length())
        });
        if forward
            && nodes_met
            && (0..=2 * n).all(|j| curve.point(params[j]).distance(pts[j]) <= tol)
        {
            return Ok(curve);
        }
        spans = (spans + spans.div_ceil(2)).min(n);
    }
}

/// True when the curve (vertex `k` of `n` at `k/n`) runs along every edge of the polyline: its
/// tangent never turns against an edge's direction. A fit through very uneven edges on a tight
/// bend can overshoot and loop back there, and the patches bounded by it fold.
fn runs_forward(c: &NurbsCurve, verts: &[DVec3]) -> bool {
    let n = verts.len() - 1;
    (0..n).all(|k| {
        let chord = verts[k + 1] - verts[k];
        [1e-9, 0.25, 0.5, 0.75, 1.0 - 1e-9]
            .iter()
            .all(|s| c.derivatives((k as f64 + s) / n as f64, 1)[1].dot(chord) > 0.0)
    })
}

/// The polyline as a clamped cubic: every edge a straight segment, vertex `k` of `n` at `k/n`
/// (triple knots at the vertices).
fn polyline_curve(verts: &[DVec3]) -> Result<NurbsCurve, NurbsError> {
    let n = verts.len() - 1;
    let mut knots = vec![0.0; P + 1];
    let mut cps = vec![verts[0]];
    for k in 0..n {
        let (a, b) = (verts[k], verts[k + 1]);
        cps.extend([a + (b - a) / 3.0, a + 2.0 * (b - a) / 3.0, b]);
        if k + 1 < n {
            knots.extend([(k + 1) as f64 / n as f64; P]);
        }
    }
    knots.extend([1.0; P + 1]);
    NurbsCurve::new(P, knots, cps, None)
}

impl Boundaries {
    /// Cuts every region side into segments at the nodes and fits each segment once to `tol`.
    pub fn new(topo: &QuadTopology, regions: &[Region], tol: f64) -> Self {
        // Vertices are identified by position: meshes split along a seam (e.g. by Repair at a non-manifold edge)
        // carry coincident copies, and the patches on both sides must still share their boundary curves.
        let mut first_at: HashMap<[u64; 3], u32> = HashMap::new();
        let canon: Vec<u32> = topo
            .positions
            .iter()
            .enumerate()
            .map(|(i, p)| {
                *first_at
                    .entry(p.to_array().map(f64::to_bits))
                    .or_insert(i as u32)
            })
            .collect();
        let mut node = vec![false; topo.positions.len()];
        for r in regions {
            for c in region_corners(r) {
                node[canon[c as usize] as usize] = true;
            }
        }
        // Owners of every side edge: a segment is a maximal run of side edges with the same owners, so the two
        // regions along it cut it at the same vertices even where their sides only overlap in part.
        let chains: Vec<[Vec<u32>; 4]> = regions
            .iter()
            .map(|r| {
                std::array::from_fn(|side| {
                    side_chain(r, side)
                        .into_iter()
                        .map(|v| canon[v as usize])
                        .collect()
                })
            })
            .collect();
        let key = |a: u32, b: u32| (a.min(b), a.max(b));
        let mut owners: HashMap<(u32, u32), Vec<(u32, u8)>> = HashMap::new();
        for (ri, sides) in chains.iter().enumerate() {
            for (side, chain) in sides.iter().enumerate() {
                for w in chain.windows(2) {
                    owners
                        .entry(key(w[0], w[1]))
                        .or_default()
                        .push((ri as u32, side as u8));
                }
            }
        }
        for o in owners.values_mut() {
            o.sort_unstable();
        }
        let mut index: HashMap<Vec<u32>, usize> = HashMap::new();
        let mut segs: Vec<Vec<u32>> = Vec::new();
        let mut uses = Vec::with_capacity(regions.len());
        for sides in &chains {
            let mut out_sides: [Vec<SegUse>; 4] = Default::default();
            for (out, chain) in out_sides.iter_mut().zip(sides) {
                let mut start = 0;
                for k in 1..chain.len() {
                    let last = k + 1 == chain.len();
                    let change = !last
                        && owners.get(&key(chain[k - 1], chain[k]))
                            != owners.get(&key(chain[k], chain[k + 1]));
                    if !(last || change || node[chain[k] as usize]) {
                        continue;
                    }
                    let piece = &chain[start..=k];
                    let back: Vec<u32> = piece.iter().rev().copied().collect();
                    let (key, reversed) = if piece <= back.as_slice() {
                        (piece.to_vec(), false)
                    } else {
                        (back, true)
                    };
                    let next = segs.len();
                    let seg = *index.entry(key.clone()).or_insert(next);
                    if seg == next {
                        segs.push(key);
                    }
                    out.push(SegUse {
                        seg,
                        reversed,
                        a0: start,
                        a1: k,
                    });
                    start = k;
                }
            }
            uses.push(out_sides);
        }
        let (lines, seg_line) = build_lines(topo, &canon, &segs);
        let curves: Vec<Option<NurbsCurve>> = lines
            .par_iter()
            .map(|l| fit_line(topo, l, tol).ok())
            .collect();
        Self {
            uses,
            curves,
            seg_line,
            chains,
            lines: lines.into_iter().map(|l| l.chain).collect(),
        }
    }

    /// Number of layout lines.
    pub fn line_count(&self) -> usize {
        self.lines.len()
    }

    /// The lines along the sides of region `ri`.
    pub fn lines_of(&self, ri: usize) -> Vec<usize> {
        let mut out: Vec<usize> = self.uses[ri]
            .iter()
            .flatten()
            .filter_map(|u| self.seg_line.get(u.seg).map(|sl| sl.line))
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Replaces the curve of line `li` by its polyline (straight edges, C0 at every vertex) and
    /// returns the curve it had: the patches along a smooth line that folds them (a near-degenerate
    /// quad it overshoots) are then refitted inside straight edges. Every patch on the line must be
    /// refitted.
    pub fn straighten(&mut self, topo: &QuadTopology, li: usize) -> Option<NurbsCurve> {
        let verts: Vec<DVec3> = self.lines[li]
            .iter()
            .map(|&v| topo.positions[v as usize])
            .collect();
        std::mem::replace(&mut self.curves[li], polyline_curve(&verts).ok())
    }

    /// Puts back the curve of line `li` that [`Self::straighten`] returned.
    pub fn restore(&mut self, li: usize, curve: Option<NurbsCurve>) {
        self.curves[li] = curve;
    }

    /// The four side curves of region `r` (index `ri`), each on `[0, 1]`.
    fn sides(&self, ri: usize, positions: &[DVec3]) -> Option<[NurbsCurve; 4]> {
        let u = &self.uses[ri];
        let ch = &self.chains[ri];
        let c = |s: usize| side_curve(&u[s], &ch[s], &self.curves, &self.seg_line, positions);
        Some([c(0)?, c(1)?, c(2)?, c(3)?])
    }
}

fn uniform(n: usize) -> Vec<f64> {
    (0..=n).map(|k| k as f64 / n as f64).collect()
}

/// Line `c` (on `[0, 1]`, vertex `k` of `n` at `k/n`) restricted to vertices `[k0, k1]`, on `[0, 1]`.
fn restrict(c: &NurbsCurve, k0: usize, k1: usize, n: usize) -> Option<NurbsCurve> {
    let (t0, t1) = (k0 as f64 / n as f64, k1 as f64 / n as f64);
    let mut c = c.clone();
    if k1 < n {
        c = c.split_at(t1).ok()?.0;
    }
    if k0 > 0 {
        c = c.split_at(t0).ok()?.1;
    }
    c.reparametrize(0.0, 1.0).ok()
}

/// A side's curve on `[0, 1]`: consecutive segments on one line in one direction become one exact restriction
/// of that line (C2 across T-junctions); runs on different lines are joined C0. Run `[a0, a1]` of a side of `n`
/// quads sits on `[a0/n, a1/n]`; run ends are snapped onto their vertices (the line passes them to rounding).
fn side_curve(
    uses: &[SegUse],
    chain: &[u32],
    curves: &[Option<NurbsCurve>],
    seg_line: &[SegOnLine],
    positions: &[DVec3],
) -> Option<NurbsCurve> {
    // (line, along the line, first line vertex, last line vertex, line n, side a0, side a1)
    let mut runs: Vec<(usize, bool, usize, usize, usize, usize, usize)> = Vec::new();
    for u in uses {
        let sl = seg_line.get(u.seg)?;
        let along = sl.forward != u.reversed;
        let (s, e) = if along {
            (sl.k0, sl.k1)
        } else {
            (sl.k1, sl.k0)
        };
        if let Some(last) = runs.last_mut()
            && last.0 == sl.line
            && last.1 == along
            && last.3 == s
            && last.6 == u.a0
        {
            last.3 = e;
            last.6 = u.a1;
            continue;
        }
        runs.push((sl.line, along, s, e, sl.n, u.a0, u.a1));
    }
    let n = uses.last()?.a1 as f64;
    let mut knots: Vec<f64> = Vec::new();
    let mut points: Vec<DVec3> = Vec::new();
    for (k, &(line, along, s, e, ln, a0, a1)) in runs.iter().enumerate() {
        let c = curves.get(line)?.as_ref()?;
        let c = if along {
            restrict(c, s, e, ln)?
        } else {
            restrict(c, e, s, ln)?.reversed()
        };
        let (t0, t1) = (a0 as f64 / n, a1 as f64 / n);
        let c = c.reparametrize(t0, t1).ok()?;
        let kn = c.knots();
        let inner = &kn[P + 1..kn.len() - P - 1];
        let mut cps = c.control_points().to_vec();
        let last = cps.len() - 1;
        cps[0] = positions[*chain.get(a0)? as usize];
        cps[last] = positions[*chain.get(a1)? as usize];
        if k == 0 {
            knots.extend(std::iter::repeat_n(t0, P + 1));
            points.extend_from_slice(&cps);
        } else {
            knots.extend(std::iter::repeat_n(t0, P));
            points.extend_from_slice(&cps[1..]);
        }
        knots.extend_from_slice(inner);
    }
    knots.extend(std::iter::repeat_n(1.0, P + 1));
    // Every knot is a grid parameter a/n in exact arithmetic; snap away the rounding of the restriction and
    // reparametrisation so that the union with the opposite side is exact.
    for k in &mut knots {
        *k = (*k * n).round() / n;
    }
    NurbsCurve::new(P, knots, points, None).ok()
}

/// Sorted union of two clamped knot vectors, each value with its larger multiplicity.
fn union_knots(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let x = match (a.get(i), b.get(j)) {
            (Some(&x), Some(&y)) => x.min(y),
            (Some(&x), None) | (None, Some(&x)) => x,
            (None, None) => break,
        };
        let ma = a[i..].iter().take_while(|&&v| v == x).count();
        let mb = b[j..].iter().take_while(|&&v| v == x).count();
        out.extend(std::iter::repeat_n(x, ma.max(mb)));
        i += ma;
        j += mb;
    }
    out
}

/// Knots of `target` missing from `have` (both sorted), for refinement.
fn missing_knots(have: &[f64], target: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    let mut i = 0;
    for &t in target {
        if i < have.len() && have[i] == t {
            i += 1;
        } else {
            out.push(t);
        }
    }
    out
}

/// `c` refined to the knot vector `knots` (which must contain its own).
fn refined(c: &NurbsCurve, knots: &[f64]) -> Option<NurbsCurve> {
    c.refine_knots(&missing_knots(c.knots(), knots)).ok()
}

/// Non-zero basis functions of every data parameter: `(first index, values)`.
fn basis_rows(knots: &[f64], count: usize, params: &[f64]) -> Vec<(usize, [f64; P + 1])> {
    params
        .iter()
        .map(|&t| {
            let span = find_span(count - 1, P, t, knots);
            let mut v = [0.0; P + 1];
            basis_funs(span, t, P, knots, &mut v);
            (span - P, v)
        })
        .collect()
}

/// Interior block `[1, n-1)` of the Gram matrix `AᵀA` plus a tiny ridge and the smoothing term, factored.
fn interior_gram(rows: &[(usize, [f64; P + 1])], n: usize) -> Option<BandedMatrix> {
    let mut g = vec![[0.0f64; 2 * P + 1]; n];
    for (first, v) in rows {
        for (a, &va) in v.iter().enumerate() {
            for (b, &vb) in v.iter().enumerate() {
                g[first + a][P + b - a] += va * vb;
            }
        }
    }
    let scale = g
        .iter()
        .map(|r| r[P])
        .fold(0.0f64, f64::max)
        .max(f64::MIN_POSITIVE);
    let m = n - 2;
    let mut out = BandedMatrix::zeros(m, P, P);
    for (i, row) in g.iter().enumerate().take(n - 1).skip(1) {
        for (o, &val) in row.iter().enumerate() {
            let j = (i + o) as isize - P as isize;
            if j >= 1 && (j as usize) < n - 1 {
                out.add(i - 1, j as usize - 1, val);
            }
        }
        out.add(i - 1, i - 1, 1e-9 * scale);
    }
    // A light smoothing of the correction (its second differences along this direction, with the ring fixed at
    // zero): where knots from the two opposite sides cluster, the data alone leave control points free to swing.
    let lambda = SMOOTHING * scale;
    for c in 1..n - 1 {
        // Row c of D: x[c-1] - 2 x[c] + x[c+1]; only interior unknowns (1..n-1) carry values.
        let taps = [(c - 1, 1.0), (c, -2.0), (c + 1, 1.0)];
        for &(a, wa) in &taps {
            for &(b, wb) in &taps {
                if (1..n - 1).contains(&a) && (1..n - 1).contains(&b) {
                    out.add(a - 1, b - 1, lambda * wa * wb);
                }
            }
        }
    }
    out.factor().ok()?;
    Some(out)
}

/// Greville abscissae of a cubic clamped knot vector on `[0, 1]`.
fn greville(knots: &[f64], count: usize) -> Vec<f64> {
    (0..count)
        .map(|i| (knots[i + 1] + knots[i + 2] + knots[i + 3]) / 3.0)
        .collect()
}

/// Fits region `ri` with its boundary fixed to the shared curves; `None` when a fit is impossible.
pub fn fit_region(
    topo: &QuadTopology,
    r: &Region,
    ri: usize,
    bounds: &Boundaries,
    tol: f64,
) -> Option<FittedRegion> {
    let [mut bottom, mut top, mut left, mut right] = bounds.sides(ri, &topo.positions)?;
    let (cu, cv) = (r.w as usize + 1, r.h as usize + 1);
    let su: Vec<f64> = (0..cu).map(|a| a as f64 / r.w as f64).collect();
    let sv: Vec<f64> = (0..cv).map(|b| b as f64 / r.h as f64).collect();
    let data: Vec<DVec3> = r.grid.iter().map(|&v| topo.positions[v as usize]).collect();
    // The fit sees the mesh on the half grid: vertices (even indices), edge midpoints and quad
    // centres (the means of their corners, where the flat mesh is), so the surface follows the
    // faces and not only their corners.
    let (hu, hv) = (2 * cu - 1, 2 * cv - 1);
    let half: Vec<DVec3> = (0..hu * hv)
        .map(|i| {
            let (a, b) = (i / hv, i % hv);
            let (a0, b0) = (a / 2, b / 2);
            let (a1, b1) = (a0 + a % 2, b0 + b % 2);
            0.25 * (data[a0 * cv + b0]
                + data[a1 * cv + b0]
                + data[a0 * cv + b1]
                + data[a1 * cv + b1])
        })
        .collect();
    let hsu: Vec<f64> = (0..hu).map(|a| a as f64 / (2 * r.w) as f64).collect();
    let hsv: Vec<f64> = (0..hv).map(|b| b as f64 / (2 * r.h) as f64).collect();
    let mut ku = union_knots(bottom.knots(), top.knots());
    let mut kv = union_knots(left.knots(), right.knots());
    let mut best: Option<(f64, NurbsSurface)> = None;
    for _ in 0..ROUNDS {
        bottom = refined(&bottom, &ku)?;
        top = refined(&top, &ku)?;
        left = refined(&left, &kv)?;
        right = refined(&right, &kv)?;
        let (nu, nv) = (bottom.control_points().len(), left.control_points().len());
        let net = solve_interior(
            &half,
            (hu, hv),
            (&hsu, &hsv),
            (&ku, &kv),
            [&bottom, &top, &left, &right],
        )?;
        let surface = NurbsSurface::new(P, P, ku.clone(), kv.clone(), net, nu, nv, None).ok()?;
        // Deviations on the half grid; spans holding a point beyond the tolerance are halved. Where
        // the mesh's own faceting (corners against face centres) exceeds the tolerance, the fit
        // ends as the least-squares compromise between them.
        let mut bad_u = vec![false; hu];
        let mut bad_v = vec![false; hv];
        let mut max = 0.0f64;
        for a in 0..hu {
            for b in 0..hv {
                let d = surface.point(hsu[a], hsv[b]).distance(half[a * hv + b]);
                max = max.max(d);
                if d > tol {
                    bad_u[a] = true;
                    bad_v[b] = true;
                }
            }
        }
        let better = best.as_ref().is_none_or(|(m, _)| max < *m);
        if better {
            best = Some((max, surface));
        }
        if max <= tol {
            break;
        }
        let add_u = split_spans(&ku, r.w as usize, &bad_u);
        let add_v = split_spans(&kv, r.h as usize, &bad_v);
        if add_u.is_empty() && add_v.is_empty() {
            break;
        }
        ku = union_knots(&ku, &add_u);
        kv = union_knots(&kv, &add_v);
    }
    let (_, surface) = best?;
    let g = |a: usize, b: usize| r.grid[a * cv + b];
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
                    u: [su[i], su[i + 1]],
                    v: [sv[j], sv[j + 1]],
                },
            )
        })
        .collect();
    Some((surface, info, cells))
}

/// True when the surface of a fitted region turns against its quads somewhere: the surface normal at
/// points inside a cell points against that quad's normal (the side is taken from the whole region).
pub fn folds(topo: &QuadTopology, fitted: &FittedRegion) -> bool {
    let (surface, _, cells) = fitted;
    let mut dots = Vec::with_capacity(cells.len() * 9);
    let mut sum = 0.0;
    for (f, c) in cells {
        let Some(qn) = crate::layout::quad_normal(topo, *f).try_normalize() else {
            continue;
        };
        for a in [0.1, 0.5, 0.9] {
            for b in [0.1, 0.5, 0.9] {
                let (u, v) = (
                    c.u[0] + a * (c.u[1] - c.u[0]),
                    c.v[0] + b * (c.v[1] - c.v[0]),
                );
                if let Some(n) = surface.normal(u, v) {
                    let d = n.dot(qn);
                    sum += d;
                    dots.push(d);
                }
            }
        }
    }
    dots.iter().any(|&d| d * sum < 0.0)
}

/// Grid-aligned midpoints (`k/n`) of the knot spans holding a flagged point of the half grid
/// (`bad[x]` stands for the parameter `x / 2n`: vertices at even `x`, cell centres at odd `x`).
fn split_spans(knots: &[f64], n: usize, bad: &[bool]) -> Vec<f64> {
    // Knots as vertex indices; half-grid point `x` lies at vertex `x / 2`.
    let mut bp: Vec<usize> = knots
        .iter()
        .map(|&k| (k * n as f64).round() as usize)
        .collect();
    bp.dedup();
    let mut out: Vec<f64> = Vec::new();
    for x in (0..bad.len()).filter(|&x| bad[x]) {
        let s = bp.partition_point(|&k| 2 * k <= x).clamp(1, bp.len() - 1);
        let (k0, k1) = (bp[s - 1], bp[s]);
        // A flagged vertex on a knot marks the spans on both sides.
        for (lo, hi) in [
            (k0, k1),
            (if s >= 2 && x == 2 * k0 { bp[s - 2] } else { k0 }, k0),
        ] {
            // Knots stay two or more vertices apart (denser ones let the net swing).
            if hi >= lo + 4 {
                out.push(((lo + hi) / 2) as f64 / n as f64);
            }
        }
    }
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

/// Control net with the ring from the four curves and the interior fitted to the data.
fn solve_interior(
    data: &[DVec3],
    (cu, cv): (usize, usize),
    (su, sv): (&[f64], &[f64]),
    (ku, kv): (&[f64], &[f64]),
    [bottom, top, left, right]: [&NurbsCurve; 4],
) -> Option<Vec<DVec3>> {
    let (nu, nv) = (bottom.control_points().len(), left.control_points().len());
    if nu < 3 || nv < 3 || top.control_points().len() != nu || right.control_points().len() != nv {
        return None;
    }
    let (b, t, l, rr) = (
        bottom.control_points(),
        top.control_points(),
        left.control_points(),
        right.control_points(),
    );
    // Coons net of the ring (exact on the ring), the starting point and ridge target.
    let (gu, gv) = (greville(ku, nu), greville(kv, nv));
    let mut net = vec![DVec3::ZERO; nu * nv];
    for i in 0..nu {
        for j in 0..nv {
            let (s, tt) = (gu[i], gv[j]);
            let p = (1.0 - s) * l[j] + s * rr[j] + (1.0 - tt) * b[i] + tt * t[i]
                - ((1.0 - s) * (1.0 - tt) * b[0]
                    + s * (1.0 - tt) * b[nu - 1]
                    + (1.0 - s) * tt * t[0]
                    + s * tt * t[nu - 1]);
            net[i * nv + j] = p;
        }
    }
    for i in 0..nu {
        net[i * nv] = b[i];
        net[i * nv + nv - 1] = t[i];
    }
    for j in 0..nv {
        net[j] = l[j];
        net[(nu - 1) * nv + j] = rr[j];
    }
    let ru = basis_rows(ku, nu, su);
    let rv = basis_rows(kv, nv, sv);
    // Residual E = D − A·net·Bᵀ.
    let mut y = vec![DVec3::ZERO; nu * cv]; // net·Bᵀ
    for i in 0..nu {
        for (bi, (f, v)) in rv.iter().enumerate() {
            y[i * cv + bi] = (0..=P).map(|k| v[k] * net[i * nv + f + k]).sum();
        }
    }
    let mut e = vec![DVec3::ZERO; cu * cv];
    for (a, (f, v)) in ru.iter().enumerate() {
        for bi in 0..cv {
            let s: DVec3 = (0..=P).map(|k| v[k] * y[(f + k) * cv + bi]).sum();
            e[a * cv + bi] = data[a * cv + bi] - s;
        }
    }
    // RHS = Aᵀ·E·B on the interior.
    let mut z = vec![DVec3::ZERO; cu * nv]; // E·B
    for a in 0..cu {
        for (bi, (f, v)) in rv.iter().enumerate() {
            for k in 0..=P {
                z[a * nv + f + k] += v[k] * e[a * cv + bi];
            }
        }
    }
    let mut rhs = vec![DVec3::ZERO; nu * nv];
    for (a, (f, v)) in ru.iter().enumerate() {
        for k in 0..=P {
            for j in 0..nv {
                rhs[(f + k) * nv + j] += v[k] * z[a * nv + j];
            }
        }
    }
    let gu_m = interior_gram(&ru, nu)?;
    let gv_m = interior_gram(&rv, nv)?;
    let (mu, mv) = (nu - 2, nv - 2);
    let mut x = vec![DVec3::ZERO; mu * mv];
    let mut col = vec![DVec3::ZERO; mu];
    for j in 0..mv {
        for i in 0..mu {
            col[i] = rhs[(i + 1) * nv + j + 1];
        }
        gu_m.solve_in_place(&mut col);
        for i in 0..mu {
            x[i * mv + j] = col[i];
        }
    }
    for i in 0..mu {
        gv_m.solve_in_place(&mut x[i * mv..(i + 1) * mv]);
    }
    for i in 0..mu {
        for j in 0..mv {
            net[(i + 1) * nv + j + 1] += x[i * mv + j];
        }
    }
    net.iter().all(|p| p.is_finite()).then_some(net)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knot_union_keeps_the_larger_multiplicity() {
        let a = [0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0];
        let b = [0.0, 0.0, 0.0, 0.0, 0.25, 0.5, 1.0, 1.0, 1.0, 1.0];
        let u = union_knots(&a, &b);
        assert_eq!(
            u,
            vec![0.0, 0.0, 0.0, 0.0, 0.25, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0]
        );
        assert_eq!(missing_knots(&b, &u), vec![0.5, 0.5]);
    }
}

#[cfg(test)]
mod line_tests {
    use super::*;

    #[test]
    fn the_polyline_curve_is_the_polyline_and_runs_forward() {
        let verts = [
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.05, 0.02, 0.0),
            DVec3::new(1.1, 1.0, 0.0),
        ];
        let c = polyline_curve(&verts).expect("curve");
        for (k, v) in verts.iter().enumerate() {
            assert!(c.point(k as f64 / 3.0).distance(*v) < 1e-12);
        }
        // Halfway along the second edge, on the chord.
        assert!(c.point(1.5 / 3.0).distance(0.5 * (verts[1] + verts[2])) < 1e-12);
        assert!(runs_forward(&c, &verts));
    }

    #[test]
    fn a_curve_that_overshoots_a_short_edge_does_not_run_forward() {
        // A short edge between two long ones, fitted as one smooth cubic with uniform parameters:
        // the curve overshoots the middle edge and comes back.
        let verts = [
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.01, 0.0, 0.0),
            DVec3::new(1.01, 1.0, 0.0),
        ];
        let c = interpolate_with_params(&verts, &uniform(3), 3).expect("curve");
        assert!(!runs_forward(&c, &verts));
    }
}

#[cfg(test)]
mod refine_tests {
    use super::*;

    #[test]
    fn refining_a_joined_curve_keeps_it() {
        // Two cubic pieces joined C0 at 1/6 (triple knot), as side curves are.
        let k = vec![
            0.0,
            0.0,
            0.0,
            0.0,
            1.0 / 6.0,
            1.0 / 6.0,
            1.0 / 6.0,
            0.5,
            1.0,
            1.0,
            1.0,
            1.0,
        ];
        let pts: Vec<DVec3> = (0..8)
            .map(|i| DVec3::new(i as f64, (i * i % 5) as f64, 0.0))
            .collect();
        let c = NurbsCurve::new(3, k, pts, None).expect("curve");
        let target = union_knots(
            c.knots(),
            &[
                0.0,
                0.0,
                0.0,
                0.0,
                1.0 / 24.0,
                2.0 / 24.0,
                3.0 / 24.0,
                5.0 / 24.0,
                0.25,
                1.0,
                1.0,
                1.0,
                1.0,
            ],
        );
        let r = refined(&c, &target).expect("refined");
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            assert!(
                r.point(t).distance(c.point(t)) < 1e-9,
                "t={t}: {} vs {}",
                r.point(t),
                c.point(t)
            );
        }
    }
}
