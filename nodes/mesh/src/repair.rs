//! Mesh repair: welding, degenerate and duplicate faces, non-manifold splitting, orientation, hole filling, self-intersections, small components.
//!
//! The steps run in this order, each counted in [`RepairReport`]:
//! 1. **Weld** vertices closer than [`RepairOptions::weld_tolerance`] (a [`PointIndex`] radius
//!    query; each cluster merges into its first vertex in canonical position order).
//! 2. **Degenerate faces** (fewer than 3 distinct corners after welding, or zero area) and
//!    **duplicate faces** (same vertex set) are removed.
//! 3. **Non-manifold edges** (3 or more faces): a face folded flat onto another face of the
//!    edge (within 10°) is an overlapping layer and is removed; then the edge is cut: two faces
//!    that traverse it in opposite directions stay glued, the others are detached. Then every
//!    vertex whose faces form more than one fan gets one copy per fan, so each edge has at most
//!    two faces and each vertex a single fan.
//! 4. **Self-intersections** (non-adjacent triangles that cross, found with a [`TriangleBvh`])
//!    and twisted quads (bow-ties and darts, whose corners do not all turn one way) are
//!    resolved by removing those faces; the holes they leave are filled in step 7. A hole
//!    pinched at a vertex (two removed faces that met at a corner) is filled as two holes.
//! 5. **Orientation** is made consistent by a breadth-first walk over each component; closed
//!    components are then turned outward (positive signed volume), open ones keep the
//!    orientation most of their faces had. After hole filling (step 7) this runs again, so a
//!    component closed by its patches is turned outward too.
//! 6. **Small components** (below [`RepairOptions::min_component_faces`] faces or
//!    [`RepairOptions::min_component_area`] of the total area) are dropped; the largest
//!    component always stays, so a non-empty mesh never comes out empty.
//! 7. **Holes** up to [`RepairOptions::max_hole_edges`] edges and
//!    [`RepairOptions::max_hole_diameter`] (fraction of the bounding-box diagonal) are filled
//!    with a minimum-area triangulation (Liepa 2003), refined to the loop's edge length and
//!    faired by umbrella smoothing of the new vertices. The longest loop of a component is its
//!    outer boundary (a façade's edge) and is never filled when its diameter is at least
//!    [`RepairOptions::outer_boundary_fraction`] of the component's size. In a pure quad mesh
//!    the patch is quads instead (rings inward closed by a ladder, faired the same way); odd
//!    holes are first made even in pairs by splitting a strip of quads between them, and a
//!    hole that no strip reaches keeps one triangle.

use crate::topology::{canonicalize, intersecting_faces, tri_normal};
use glam::DVec3;
use montedoro_geom::mesh::MeshError;
use montedoro_geom::spatial::{PointIndex, TriangleBvh};
use montedoro_geom::{Aabb, Faces, Mesh};

/// Parameters of [`repair`].
#[derive(Debug, Clone, PartialEq)]
pub struct RepairOptions {
    /// Weld distance, metres. Default 1e-7; range 0 – 0.01 (0 merges only exact duplicates).
    pub weld_tolerance: f64,
    /// Largest hole filled, in boundary edges. Default 1000; range 0 – 10⁵ (0 fills none).
    pub max_hole_edges: usize,
    /// Largest hole filled, diameter as a fraction of the bounding-box diagonal. Default 0.25;
    /// range 0 – 1.
    pub max_hole_diameter: f64,
    /// A component's longest loop is its outer boundary, kept open, when its diameter is at
    /// least this fraction of the component's bounding-box diagonal. Default 0.5; range 0 – 1.
    pub outer_boundary_fraction: f64,
    /// Find and resolve self-intersections. Default true.
    pub resolve_self_intersections: bool,
    /// Components with fewer faces are dropped. Default 10; range 0 – any.
    pub min_component_faces: usize,
    /// Components with less than this fraction of the total area are dropped. Default 0.001;
    /// range 0 – 1.
    pub min_component_area: f64,
}

impl Default for RepairOptions {
    fn default() -> Self {
        Self {
            weld_tolerance: 1e-7,
            max_hole_edges: 1000,
            max_hole_diameter: 0.25,
            outer_boundary_fraction: 0.5,
            resolve_self_intersections: true,
            min_component_faces: 10,
            min_component_area: 0.001,
        }
    }
}

/// What [`repair`] found and fixed, by kind and count.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RepairReport {
    /// Vertices merged into another by welding.
    pub welded_vertices: usize,
    /// Faces removed as degenerate.
    pub degenerate_faces: usize,
    /// Faces removed as duplicates.
    pub duplicate_faces: usize,
    /// Edges found with three or more faces.
    pub non_manifold_edges: usize,
    /// Faces removed because an edge still had more than two faces after cutting.
    pub non_manifold_faces_removed: usize,
    /// Faces removed at non-manifold edges because they lay flat on another face of the edge
    /// (an overlapping layer).
    pub overlapping_faces_removed: usize,
    /// Vertex copies made to split non-manifold vertices.
    pub split_vertices: usize,
    /// Pairs of crossing triangles found.
    pub self_intersections: usize,
    /// Quads with a corner that turns against the quad's own normal (bow-ties, darts): they
    /// cross themselves or their neighbours, and shell solvers reject them.
    pub twisted_quads: usize,
    /// Faces removed to resolve both (the holes left are filled like any other).
    pub intersecting_faces_removed: usize,
    /// Faces flipped to make orientation consistent (and outward for closed components).
    pub flipped_faces: usize,
    /// Edges where no consistent orientation exists (non-orientable parts).
    pub orientation_conflicts: usize,
    /// Components dropped as too small, and their faces.
    pub small_components: usize,
    /// Faces in the dropped components.
    pub small_component_faces: usize,
    /// Boundary loops found (after the steps above).
    pub boundary_loops: usize,
    /// Holes filled.
    pub holes_filled: usize,
    /// Loops left open because they exceed the size thresholds.
    pub holes_too_large: usize,
    /// Loops kept open as outer boundaries.
    pub outer_boundaries_kept: usize,
    /// Triangles added by hole filling.
    pub patch_faces: usize,
    /// Vertices added by hole filling.
    pub patch_vertices: usize,
    /// Odd holes of a pure quad mesh made even, in pairs, by splitting a strip of quads
    /// between them (or from one to a loop kept open), so that they too get all-quad patches.
    pub odd_holes_evened: usize,
}

/// Why [`repair`] refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RepairError {
    /// The mesh breaks an invariant (index out of range, NaN coordinate, attribute length).
    #[error("invalid mesh: {0}")]
    Invalid(#[from] MeshError),
    /// The mesh has more corners than 32-bit indices can hold.
    #[error("mesh too large: {0} corners")]
    TooLarge(usize),
}

/// Repairs `mesh`; see the module docs for the steps. Per-vertex normals and colours and face
/// groups are dropped (repair changes the vertex set); positions of kept vertices are unchanged.
pub fn repair(mesh: &Mesh, opts: &RepairOptions) -> Result<(Mesh, RepairReport), RepairError> {
    mesh.validate()?;
    if mesh.faces.indices().len() >= u32::MAX as usize / 4 {
        return Err(RepairError::TooLarge(mesh.faces.indices().len()));
    }
    let mut rep = RepairReport::default();
    let canon = canonicalize(mesh).mesh;
    let mut pos = canon.positions.clone();
    let mut faces: Vec<Vec<u32>> = canon.faces.iter().map(|f| f.to_vec()).collect();
    let diag = canon.bbox().diagonal().max(f64::MIN_POSITIVE);

    // 1. Weld.
    let rep_of = weld(&pos, opts.weld_tolerance, &mut rep);
    for f in &mut faces {
        for v in f.iter_mut() {
            *v = rep_of[*v as usize];
        }
    }
    // 2. Degenerate and duplicate faces.
    // Faces smaller than a square of side 1e-6 of the diagonal carry no geometry; solvers and
    // exporters reject them (the FEM writer uses the same bound).
    let area_eps = (1e-6 * diag) * (1e-6 * diag);
    faces = faces
        .into_iter()
        .filter_map(|mut f| {
            f.dedup();
            while f.len() > 1 && f.first() == f.last() {
                f.pop();
            }
            let mut s = f.clone();
            s.sort_unstable();
            s.dedup();
            // `poly_area2` is (2·area)².
            if s.len() < 3
                || s.len() != f.len()
                || poly_area2(&pos, &f) <= 4.0 * area_eps * area_eps
            {
                rep.degenerate_faces += 1;
                None
            } else {
                Some(f)
            }
        })
        .collect();
    {
        let mut keyed: Vec<(Vec<u32>, usize)> = faces
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let mut s = f.clone();
                s.sort_unstable();
                (s, i)
            })
            .collect();
        keyed.sort();
        let mut keep = vec![true; faces.len()];
        for w in keyed.windows(2) {
            if w[0].0 == w[1].0 {
                keep[w[1].1] = false;
                rep.duplicate_faces += 1;
            }
        }
        let mut k = keep.iter();
        faces.retain(|_| *k.next().unwrap_or(&true));
    }
    // 3. Non-manifold edges and vertices.
    remove_overlapping(&pos, &mut faces, &mut rep);
    split_non_manifold(&mut pos, &mut faces, &mut rep);
    // 4. Self-intersections.
    if opts.resolve_self_intersections && !faces.is_empty() {
        // Faces touching a boundary stay (removing them would move an outer boundary).
        let mut on_boundary = vec![false; pos.len()];
        let e = edge_table(&faces);
        for (s, t) in groups(&e, |x| (x.0, x.1)) {
            if t - s == 1 {
                on_boundary[e[s].0 as usize] = true;
                on_boundary[e[s].1 as usize] = true;
            }
        }
        let mut polys = Faces::new();
        for f in &faces {
            polys.push(f);
        }
        let (mut bad, pairs) = intersecting_faces(&Mesh {
            positions: pos.clone(),
            faces: polys,
            ..Default::default()
        });
        rep.self_intersections += pairs;
        let twisted = twisted_quads(&pos, &faces);
        rep.twisted_quads = twisted.len();
        bad.extend(twisted);
        bad.sort_unstable();
        bad.dedup();
        bad.retain(|&f| faces[f].iter().all(|&v| !on_boundary[v as usize]));
        if !bad.is_empty() && bad.len() < faces.len() {
            rep.intersecting_faces_removed = bad.len();
            let mut k = 0;
            faces.retain(|_| {
                k += 1;
                bad.binary_search(&(k - 1)).is_err()
            });
            split_non_manifold(&mut pos, &mut faces, &mut rep);
        }
    }
    // 5. Orientation.
    orient(&pos, &mut faces, &mut rep);
    // 6. Small components.
    drop_small_components(&pos, &mut faces, opts, &mut rep);
    // 7. Holes (quad patches where every face is a quad).
    let quads = !faces.is_empty() && faces.iter().all(|f| f.len() == 4);
    fill_holes(&mut pos, &mut faces, opts, diag, quads, &mut rep);
    if rep.holes_filled > 0 {
        split_non_manifold(&mut pos, &mut faces, &mut rep);
        // A component closed by its patches is turned outward now.
        orient(&pos, &mut faces, &mut rep);
    }

    // Output: referenced vertices in order.
    let mut new_of = vec![u32::MAX; pos.len()];
    let mut positions = Vec::new();
    let mut out = Faces::with_capacity(faces.len(), 3);
    for f in &faces {
        for &v in f {
            if new_of[v as usize] == u32::MAX {
                new_of[v as usize] = 0;
            }
        }
    }
    for (v, n) in new_of.iter_mut().enumerate() {
        if *n == 0 {
            *n = positions.len() as u32;
            positions.push(pos[v]);
        }
    }
    for f in &faces {
        let g: Vec<u32> = f.iter().map(|&v| new_of[v as usize]).collect();
        out.push(&g);
    }
    Ok((
        Mesh {
            origin: mesh.origin,
            positions,
            faces: out,
            ..Default::default()
        },
        rep,
    ))
}

/// (2 · area)² of a polygon (fan of its corners).
fn poly_area2(pos: &[DVec3], f: &[u32]) -> f64 {
    let mut n = DVec3::ZERO;
    for k in 1..f.len().saturating_sub(1) {
        n += tri_normal(
            pos[f[0] as usize],
            pos[f[k] as usize],
            pos[f[k + 1] as usize],
        );
    }
    n.length_squared()
}

fn weld(pos: &[DVec3], tol: f64, rep: &mut RepairReport) -> Vec<u32> {
    let n = pos.len();
    let mut rep_of: Vec<u32> = (0..n as u32).collect();
    if n == 0 {
        return rep_of;
    }
    let mut assigned = vec![false; n];
    if tol > 0.0 {
        let index = PointIndex::new(pos);
        for v in 0..n {
            if assigned[v] {
                continue;
            }
            assigned[v] = true;
            for (w, _) in index.within_radius(pos[v], tol) {
                if !assigned[w] {
                    assigned[w] = true;
                    rep_of[w] = v as u32;
                    rep.welded_vertices += 1;
                }
            }
        }
    } else {
        // Exact duplicates are adjacent in canonical order (Morton code, then position).
        for v in 1..n {
            if pos[v] == pos[v - 1] {
                rep_of[v] = rep_of[v - 1];
                rep.welded_vertices += 1;
            }
        }
    }
    rep_of
}

/// Undirected edge table: `(lo, hi, face, forward)` sorted.
fn edge_table(faces: &[Vec<u32>]) -> Vec<(u32, u32, u32, bool)> {
    let mut e = Vec::with_capacity(faces.len() * 3);
    for (fi, f) in faces.iter().enumerate() {
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            e.push((a.min(b), a.max(b), fi as u32, a < b));
        }
    }
    e.sort_unstable();
    e
}

fn groups<T, K: PartialEq>(v: &[T], key: impl Fn(&T) -> K) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    while s < v.len() {
        let mut e = s + 1;
        while e < v.len() && key(&v[e]) == key(&v[s]) {
            e += 1;
        }
        out.push((s, e));
        s = e;
    }
    out
}

struct Uf(Vec<u32>);
impl Uf {
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let p = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = p;
            x = p;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            let (lo, hi) = (a.min(b), a.max(b));
            self.0[hi as usize] = lo;
        }
    }
}

/// Removes faces that lie folded flat onto another face of the same non-manifold edge (their
/// third corners on the same side of the edge, in the same plane): an overlapping copy of the
/// surface there, as retriangulated patches leave them. Cutting such an edge instead would keep
/// both layers, and they overlap again once the cut is welded. Of each overlapping pair the face
/// with more non-manifold edges goes (the cover lying across the others), the later one on a tie.
fn remove_overlapping(pos: &[DVec3], faces: &mut Vec<Vec<u32>>, rep: &mut RepairReport) {
    // The faces fold onto each other within 10° (their other corners' directions from the
    // edge): a surface continues across an edge; a fold that sharp is a second layer.
    const SAME_SIDE_COS: f64 = 0.984_807_7;
    let e = edge_table(faces);
    let spans = groups(&e, |x| (x.0, x.1));
    let mut nm_edges = vec![0u32; faces.len()];
    for &(s, t) in &spans {
        if t - s > 2 {
            rep.non_manifold_edges += 1;
            for x in &e[s..t] {
                nm_edges[x.2 as usize] += 1;
            }
        }
    }
    let mut drop = vec![false; faces.len()];
    for &(s, t) in &spans {
        if t - s <= 2 {
            continue;
        }
        let (lo, hi) = (e[s].0, e[s].1);
        let a = pos[lo as usize];
        let axis = (pos[hi as usize] - a).normalize_or_zero();
        // Direction from the edge to the face's other corners, across the edge.
        let side = |f: u32| -> DVec3 {
            let f = &faces[f as usize];
            let others: Vec<DVec3> = f
                .iter()
                .filter(|&&v| v != lo && v != hi)
                .map(|&v| pos[v as usize])
                .collect();
            let d = others.iter().sum::<DVec3>() / others.len().max(1) as f64 - a;
            (d - axis * d.dot(axis)).normalize_or_zero()
        };
        let g = &e[s..t];
        for i in 0..g.len() {
            for j in i + 1..g.len() {
                let (f, h) = (g[i].2, g[j].2);
                if f == h || drop[f as usize] || drop[h as usize] {
                    continue;
                }
                if side(f).dot(side(h)) > SAME_SIDE_COS {
                    let worse = match nm_edges[f as usize].cmp(&nm_edges[h as usize]) {
                        std::cmp::Ordering::Greater => f,
                        std::cmp::Ordering::Less => h,
                        std::cmp::Ordering::Equal => f.max(h),
                    };
                    drop[worse as usize] = true;
                }
            }
        }
    }
    let removed = drop.iter().filter(|&&d| d).count();
    if removed > 0 {
        rep.overlapping_faces_removed += removed;
        let mut k = drop.iter();
        faces.retain(|_| !*k.next().unwrap_or(&false));
    }
}

/// Cuts non-manifold edges and splits multi-fan vertices (see the module docs).
fn split_non_manifold(pos: &mut Vec<DVec3>, faces: &mut Vec<Vec<u32>>, rep: &mut RepairReport) {
    for _ in 0..3 {
        let e = edge_table(faces);
        let mut corner_base = Vec::with_capacity(faces.len() + 1);
        let mut acc = 0u32;
        for f in faces.iter() {
            corner_base.push(acc);
            acc += f.len() as u32;
        }
        let corner = |f: u32, v: u32| -> u32 {
            let k = faces[f as usize].iter().position(|&x| x == v).unwrap_or(0);
            corner_base[f as usize] + k as u32
        };
        let mut uf = Uf((0..acc).collect());
        for (s, t) in groups(&e, |x| (x.0, x.1)) {
            let g = &e[s..t];
            let pairs: Vec<(u32, u32)> = if g.len() == 2 {
                vec![(g[0].2, g[1].2)]
            } else if g.len() > 2 {
                // Glue the first forward face to the first backward face.
                match (g.iter().find(|x| x.3), g.iter().find(|x| !x.3)) {
                    (Some(a), Some(b)) => vec![(a.2, b.2)],
                    _ => vec![],
                }
            } else {
                vec![]
            };
            for (f, h) in pairs {
                let (a, b) = (g[0].0, g[0].1);
                uf.union(corner(f, a), corner(h, a));
                uf.union(corner(f, b), corner(h, b));
            }
        }
        // One vertex per (vertex, fan root).
        let mut keyed: Vec<(u32, u32, u32)> = Vec::with_capacity(acc as usize);
        for (fi, f) in faces.iter().enumerate() {
            for (k, &v) in f.iter().enumerate() {
                let c = corner_base[fi] + k as u32;
                keyed.push((v, uf.find(c), c));
            }
        }
        keyed.sort_unstable();
        let mut new_corner = vec![0u32; acc as usize];
        let mut split = 0;
        for (s, t) in groups(&keyed, |x| x.0) {
            let g = &keyed[s..t];
            let mut first = true;
            for (s2, t2) in groups(g, |x| x.1) {
                let id = if first {
                    g[0].0
                } else {
                    pos.push(pos[g[0].0 as usize]);
                    split += 1;
                    pos.len() as u32 - 1
                };
                first = false;
                for x in &g[s2..t2] {
                    new_corner[x.2 as usize] = id;
                }
            }
        }
        rep.split_vertices += split;
        for (fi, f) in faces.iter_mut().enumerate() {
            for (k, v) in f.iter_mut().enumerate() {
                *v = new_corner[(corner_base[fi] + k as u32) as usize];
            }
        }
        // Edges that still have more than two faces lose the extra faces.
        let e = edge_table(faces);
        let mut drop = vec![false; faces.len()];
        let mut any = false;
        for (s, t) in groups(&e, |x| (x.0, x.1)) {
            if t - s > 2 {
                for x in &e[s + 2..t] {
                    if !drop[x.2 as usize] {
                        drop[x.2 as usize] = true;
                        rep.non_manifold_faces_removed += 1;
                        any = true;
                    }
                }
            }
        }
        if !any && split == 0 {
            return;
        }
        let mut k = drop.iter();
        faces.retain(|_| !*k.next().unwrap_or(&false));
        if !any {
            return;
        }
    }
}

/// Quads (of four distinct corners) with a corner whose turn, the cross product of its two
/// sides, opposes the quad's Newell normal. Non-planar quads of a curved surface turn the same
/// way at every corner; a bow-tie turns the other way at two, a dart at one.
fn twisted_quads(pos: &[DVec3], faces: &[Vec<u32>]) -> Vec<usize> {
    faces
        .iter()
        .enumerate()
        .filter(|(_, f)| {
            if f.len() != 4 {
                return false;
            }
            let p = f.iter().map(|&v| pos[v as usize]).collect::<Vec<_>>();
            let n = (0..4).fold(DVec3::ZERO, |n, k| n + p[k].cross(p[(k + 1) % 4]));
            (0..4).any(|k| (p[(k + 1) % 4] - p[k]).cross(p[(k + 3) % 4] - p[k]).dot(n) < 0.0)
        })
        .map(|(i, _)| i)
        .collect()
}

/// Breadth-first orientation per component, then outward for closed components; an open
/// component keeps the orientation most of its faces had (the walk starts at its first face,
/// which may be one of the few turned over). Runs again after hole filling, when a component
/// the holes kept open has become closed.
fn orient(pos: &[DVec3], faces: &mut [Vec<u32>], rep: &mut RepairReport) {
    let e = edge_table(faces);
    let nf = faces.len();
    let mut adj: Vec<Vec<(u32, bool)>> = vec![Vec::new(); nf];
    let mut has_boundary = vec![false; nf];
    for (s, t) in groups(&e, |x| (x.0, x.1)) {
        if t - s == 2 {
            let (a, b) = (e[s], e[s + 1]);
            // `same`: both traverse the edge the same way (one must flip relative to the other).
            let same = a.3 == b.3;
            adj[a.2 as usize].push((b.2, same));
            adj[b.2 as usize].push((a.2, same));
        } else {
            for x in &e[s..t] {
                has_boundary[x.2 as usize] = true;
            }
        }
    }
    let mut flip: Vec<Option<bool>> = vec![None; nf];
    let mut conflicts = 0;
    let mut queue = std::collections::VecDeque::new();
    for start in 0..nf {
        if flip[start].is_some() {
            continue;
        }
        let mut comp = Vec::new();
        flip[start] = Some(false);
        queue.push_back(start);
        while let Some(f) = queue.pop_front() {
            comp.push(f);
            let ff = flip[f].unwrap_or(false);
            for &(g, same) in &adj[f] {
                let want = ff ^ same;
                match flip[g as usize] {
                    None => {
                        flip[g as usize] = Some(want);
                        queue.push_back(g as usize);
                    }
                    Some(x) if x != want => conflicts += 1,
                    _ => {}
                }
            }
        }
        let closed = comp.iter().all(|&f| !has_boundary[f]);
        if !closed {
            let flipped = comp.iter().filter(|&&f| flip[f] == Some(true)).count();
            if 2 * flipped > comp.len() {
                for &f in &comp {
                    flip[f] = flip[f].map(|x| !x);
                }
            }
        } else {
            let c = comp
                .iter()
                .flat_map(|&f| faces[f].iter())
                .fold(Aabb::empty(), |mut b, &v| {
                    b.grow(pos[v as usize]);
                    b
                })
                .center();
            let mut vol = 0.0;
            for &f in &comp {
                let fv = &faces[f];
                let sign = if flip[f] == Some(true) { -1.0 } else { 1.0 };
                for k in 1..fv.len() - 1 {
                    let (p0, p1, p2) = (
                        pos[fv[0] as usize] - c,
                        pos[fv[k] as usize] - c,
                        pos[fv[k + 1] as usize] - c,
                    );
                    vol += sign * p0.dot(p1.cross(p2));
                }
            }
            if vol < 0.0 {
                for &f in &comp {
                    flip[f] = flip[f].map(|x| !x);
                }
            }
        }
    }
    // Each conflict is seen from both of its faces.
    rep.orientation_conflicts += conflicts / 2;
    for (f, fl) in faces.iter_mut().zip(flip) {
        if fl == Some(true) {
            f.reverse();
            rep.flipped_faces += 1;
        }
    }
}

/// Face components (sharing a vertex joins them), as a component id per face.
fn components(nv: usize, faces: &[Vec<u32>]) -> Vec<u32> {
    let mut uf = Uf((0..nv as u32).collect());
    for f in faces {
        for w in f.windows(2) {
            uf.union(w[0], w[1]);
        }
    }
    faces.iter().map(|f| uf.find(f[0])).collect()
}

fn drop_small_components(
    pos: &[DVec3],
    faces: &mut Vec<Vec<u32>>,
    opts: &RepairOptions,
    rep: &mut RepairReport,
) {
    if faces.is_empty() {
        return;
    }
    let comp = components(pos.len(), faces);
    let mut stats: std::collections::BTreeMap<u32, (usize, f64)> = Default::default();
    let mut total = 0.0;
    for (f, &c) in faces.iter().zip(&comp) {
        let a = poly_area2(pos, f).sqrt() * 0.5;
        let s = stats.entry(c).or_default();
        s.0 += 1;
        s.1 += a;
        total += a;
    }
    let largest = stats
        .iter()
        .max_by(|a, b| a.1.1.total_cmp(&b.1.1).then(b.0.cmp(a.0)))
        .map(|(c, _)| *c);
    let small: std::collections::BTreeSet<u32> = stats
        .iter()
        .filter(|(c, s)| {
            Some(**c) != largest
                && (s.0 < opts.min_component_faces || s.1 < opts.min_component_area * total)
        })
        .map(|(c, _)| *c)
        .collect();
    rep.small_components = small.len();
    let mut k = comp.iter();
    faces.retain(|_| {
        let drop = k.next().is_some_and(|c| small.contains(c));
        if drop {
            rep.small_component_faces += 1;
        }
        !drop
    });
}

/// Boundary loops as vertex sequences in hole order (the reverse of the faces' traversal).
fn boundary_loops(faces: &[Vec<u32>]) -> Vec<Vec<u32>> {
    let e = edge_table(faces);
    // Hole edge b→a for every face edge a→b that has no twin.
    let mut next: std::collections::BTreeMap<u32, u32> = Default::default();
    for (s, t) in groups(&e, |x| (x.0, x.1)) {
        if t - s == 1 {
            let x = e[s];
            let (a, b) = if x.3 { (x.0, x.1) } else { (x.1, x.0) };
            next.insert(b, a);
        }
    }
    let mut loops = Vec::new();
    let mut used: std::collections::BTreeSet<u32> = Default::default();
    for (&start, _) in next.iter() {
        if used.contains(&start) {
            continue;
        }
        let mut lp = vec![start];
        used.insert(start);
        let mut cur = start;
        let mut closed = false;
        while let Some(&n) = next.get(&cur) {
            if n == start {
                closed = true;
                break;
            }
            if !used.insert(n) {
                break;
            }
            lp.push(n);
            cur = n;
        }
        if closed && lp.len() >= 3 {
            loops.push(lp);
        }
    }
    loops
}

/// An undirected edge as (smaller, larger) vertex.
fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// What happens to a boundary loop.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Hole {
    Fill,
    TooLarge,
    OuterBoundary,
}

/// The decision for every loop: a component's longest loop is its outer boundary when it spans
/// enough of the component; the others are filled unless too large.
fn hole_decisions(
    pos: &[DVec3],
    faces: &[Vec<u32>],
    loops: &[Vec<u32>],
    opts: &RepairOptions,
    diag: f64,
) -> Vec<Hole> {
    // Component of each loop (by its first vertex) and component sizes.
    let comp_of_face = components(pos.len(), faces);
    let mut comp_of_vertex = vec![u32::MAX; pos.len()];
    let mut comp_box: std::collections::BTreeMap<u32, Aabb> = Default::default();
    for (f, &c) in faces.iter().zip(&comp_of_face) {
        let b = comp_box.entry(c).or_insert_with(Aabb::empty);
        for &v in f {
            comp_of_vertex[v as usize] = c;
            b.grow(pos[v as usize]);
        }
    }
    let length = |lp: &[u32]| -> f64 {
        (0..lp.len())
            .map(|k| (pos[lp[(k + 1) % lp.len()] as usize] - pos[lp[k] as usize]).length())
            .sum()
    };
    // Longest loop per component.
    let mut longest: std::collections::BTreeMap<u32, (f64, usize)> = Default::default();
    for (i, lp) in loops.iter().enumerate() {
        let c = comp_of_vertex[lp[0] as usize];
        let l = length(lp);
        let e = longest.entry(c).or_insert((l, i));
        if l > e.0 {
            *e = (l, i);
        }
    }
    loops
        .iter()
        .enumerate()
        .map(|(i, lp)| {
            let c = comp_of_vertex[lp[0] as usize];
            let d = Aabb::from_points(&lp.iter().map(|&v| pos[v as usize]).collect::<Vec<_>>())
                .diagonal();
            if longest.get(&c).map(|x| x.1) == Some(i) {
                let size = comp_box.get(&c).map_or(0.0, |b| b.diagonal());
                if d >= opts.outer_boundary_fraction * size {
                    return Hole::OuterBoundary;
                }
            }
            if lp.len() > opts.max_hole_edges || d > opts.max_hole_diameter * diag {
                Hole::TooLarge
            } else {
                Hole::Fill
            }
        })
        .collect()
}

fn fill_holes(
    pos: &mut Vec<DVec3>,
    faces: &mut Vec<Vec<u32>>,
    opts: &RepairOptions,
    diag: f64,
    quads: bool,
    rep: &mut RepairReport,
) {
    let mut loops = boundary_loops(faces);
    let mut decisions = hole_decisions(pos, faces, &loops, opts, diag);
    if quads {
        rep.odd_holes_evened = even_out_odd_holes(pos, faces, &loops, &decisions);
        if rep.odd_holes_evened > 0 {
            loops = boundary_loops(faces);
            decisions = hole_decisions(pos, faces, &loops, opts, diag);
        }
    }
    rep.boundary_loops = loops.len();
    let mut edges: std::collections::HashSet<(u32, u32)> =
        edge_table(faces).iter().map(|x| (x.0, x.1)).collect();
    for (lp, decision) in loops.iter().zip(decisions) {
        match decision {
            Hole::OuterBoundary => {
                rep.outer_boundaries_kept += 1;
                continue;
            }
            Hole::TooLarge => {
                rep.holes_too_large += 1;
                continue;
            }
            Hole::Fill => {}
        }
        let (nf0, nv0) = (faces.len(), pos.len());
        for part in unpinch(pos, faces, &mut edges, lp.clone()) {
            if !(quads && fill_quads(pos, faces, &part, &mut edges)) {
                fill_one(pos, faces, &part, &mut edges);
            }
            rep.holes_filled += 1;
        }
        rep.patch_faces += faces.len() - nf0;
        rep.patch_vertices += pos.len() - nv0;
    }
}

/// Longest quad strip [`even_out_odd_holes`] walks.
const MAX_STRIP: usize = 20_000;

/// Makes the odd holes of a pure quad mesh even, so that they get all-quad patches: a quad patch
/// of a loop has an even number of boundary edges, so an odd hole needs one more vertex on its
/// loop, and that vertex must not leave a five-sided face behind. From each odd hole to be
/// filled, the shortest strip of quads (entered at a loop edge, left by the opposite edge, on
/// to the next quad) that ends on another odd hole to be filled — or else on a loop kept open
/// (an outer boundary, a hole too large) — is split lengthwise: a vertex in the middle of every
/// edge it crosses, each of its quads cut in two. Both ends' loops gain one vertex; every face
/// stays a quad. (Odd holes come in pairs, with an odd outer boundary, in a quad mesh: the
/// boundary edges of all its loops add up to an even number.) Returns the holes made even.
fn even_out_odd_holes(
    pos: &mut Vec<DVec3>,
    faces: &mut Vec<Vec<u32>>,
    loops: &[Vec<u32>],
    decisions: &[Hole],
) -> usize {
    let mut odd: Vec<bool> = loops
        .iter()
        .zip(decisions)
        .map(|(lp, d)| lp.len() % 2 == 1 && *d == Hole::Fill)
        .collect();
    if !odd.contains(&true) {
        return 0;
    }
    let mut loop_of_edge: std::collections::HashMap<(u32, u32), usize> = Default::default();
    for (i, lp) in loops.iter().enumerate() {
        for k in 0..lp.len() {
            loop_of_edge.insert(key(lp[k], lp[(k + 1) % lp.len()]), i);
        }
    }
    // Faces by edge, kept up to date as strips are split.
    let mut edge_faces: EdgeFaces = Default::default();
    for f in 0..faces.len() {
        index_face(&mut edge_faces, faces, f as u32, true);
    }
    let mut evened = 0;
    for i in 0..loops.len() {
        if !odd[i] {
            continue;
        }
        let lp = &loops[i];
        // (rank: 0 to an odd hole, 1 to a loop kept open; length; strip; far loop)
        let mut best: Option<(u8, usize, Strip, usize)> = None;
        for k in 0..lp.len() {
            let start = key(lp[k], lp[(k + 1) % lp.len()]);
            let Some(found) = walk_strip(faces, &edge_faces, start) else {
                continue;
            };
            let (strip, end) = found;
            let Some(&j) = loop_of_edge.get(&end) else {
                continue;
            };
            let rank = if j == i {
                continue;
            } else if odd[j] {
                0
            } else if decisions[j] != Hole::Fill {
                1
            } else {
                continue;
            };
            if best
                .as_ref()
                .is_none_or(|b| (rank, strip.len()) < (b.0, b.1))
            {
                best = Some((rank, strip.len(), strip, j));
            }
        }
        let Some((_, _, strip, j)) = best else {
            continue;
        };
        split_strip(pos, faces, &mut edge_faces, &strip);
        odd[i] = false;
        evened += 1;
        if odd[j] {
            odd[j] = false;
            evened += 1;
        }
    }
    evened
}

/// A strip of quads: each with the corner where it is entered (its entering edge runs from
/// that corner to the next).
type Strip = Vec<(u32, usize)>;

/// The faces of every edge.
type EdgeFaces = std::collections::HashMap<(u32, u32), Vec<u32>>;

/// Adds face `f`'s edges to `edge_faces`, or takes them out.
fn index_face(edge_faces: &mut EdgeFaces, faces: &[Vec<u32>], f: u32, add: bool) {
    let q = &faces[f as usize];
    for k in 0..q.len() {
        let (a, b) = (q[k], q[(k + 1) % q.len()]);
        let around = edge_faces.entry(key(a, b)).or_default();
        if add {
            around.push(f);
        } else {
            around.retain(|&x| x != f);
        }
    }
}

/// The quads of the strip entered at boundary edge `start` (each with the corner where it is
/// entered) and the boundary edge it leaves by; `None` when it meets a face that is not a quad,
/// passes a quad twice or runs past [`MAX_STRIP`].
fn walk_strip(
    faces: &[Vec<u32>],
    edge_faces: &EdgeFaces,
    start: (u32, u32),
) -> Option<(Strip, (u32, u32))> {
    let mut strip = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut edge = start;
    let mut from = u32::MAX;
    loop {
        let around = edge_faces.get(&edge)?;
        let next = around
            .iter()
            .copied()
            .filter(|&f| f != from)
            .collect::<Vec<_>>();
        match next.as_slice() {
            [] => return (!strip.is_empty()).then_some((strip, edge)),
            [f] => {
                let q = &faces[*f as usize];
                if q.len() != 4 || !seen.insert(*f) || strip.len() >= MAX_STRIP {
                    return None;
                }
                let at = (0..4).find(|&c| key(q[c], q[(c + 1) % 4]) == edge)?;
                strip.push((*f, at));
                edge = key(q[(at + 2) % 4], q[(at + 3) % 4]);
                from = *f;
            }
            _ => return None,
        }
    }
}

/// Splits a strip of quads lengthwise (see [`even_out_odd_holes`]): quad `[x0, x1, x2, x3]`
/// entered by edge x0 x1 becomes `[x0, m, m', x3]` and `[m, x1, x2, m']`, `m` and `m'` the
/// middles of the edges it is entered and left by, shared with the quads before and after.
fn split_strip(
    pos: &mut Vec<DVec3>,
    faces: &mut Vec<Vec<u32>>,
    edge_faces: &mut EdgeFaces,
    strip: &[(u32, usize)],
) {
    let middle = |pos: &mut Vec<DVec3>, a: u32, b: u32| {
        pos.push(0.5 * (pos[a as usize] + pos[b as usize]));
        pos.len() as u32 - 1
    };
    let (f0, c0) = strip[0];
    let q0 = &faces[f0 as usize];
    let mut m_in = middle(pos, q0[c0], q0[(c0 + 1) % 4]);
    for &(f, c) in strip {
        let q = faces[f as usize].clone();
        let x = [0, 1, 2, 3].map(|k| q[(c + k) % 4]);
        let m_out = middle(pos, x[2], x[3]);
        index_face(edge_faces, faces, f, false);
        faces[f as usize] = vec![x[0], m_in, m_out, x[3]];
        faces.push(vec![m_in, x[1], x[2], m_out]);
        index_face(edge_faces, faces, f, true);
        index_face(edge_faces, faces, faces.len() as u32 - 1, true);
        m_in = m_out;
    }
}

/// The parts of a loop that passes twice through one point: a hole pinched at a vertex, as
/// removing faces that met at a corner leaves it (the vertex was split into copies there).
/// The copies are merged again and each part is a hole of its own, so no patch face spans the
/// pinch with zero area; filling both parts makes the merged vertex manifold (where one is
/// not filled, the final non-manifold split separates it again). Parts of fewer than three
/// vertices have no area and are dropped.
fn unpinch(
    pos: &[DVec3],
    faces: &mut [Vec<u32>],
    edges: &mut std::collections::HashSet<(u32, u32)>,
    lp: Vec<u32>,
) -> Vec<Vec<u32>> {
    let n = lp.len();
    let pinch = (0..n).find_map(|a| {
        (a + 1..n)
            .find(|&b| pos[lp[a] as usize] == pos[lp[b] as usize])
            .map(|b| (a, b))
    });
    let Some((a, b)) = pinch else {
        return if n >= 3 { vec![lp] } else { Vec::new() };
    };
    let (keep, gone) = (lp[a], lp[b]);
    for f in faces.iter_mut().filter(|f| f.contains(&gone)) {
        for k in 0..f.len() {
            let (x, y) = (f[k], f[(k + 1) % f.len()]);
            edges.remove(&key(x, y));
        }
        for v in f.iter_mut().filter(|v| **v == gone) {
            *v = keep;
        }
        for k in 0..f.len() {
            edges.insert(key(f[k], f[(k + 1) % f.len()]));
        }
    }
    let first = lp[a..b].to_vec();
    let second: Vec<u32> = std::iter::once(keep)
        .chain(lp[b + 1..].iter().copied())
        .chain(lp[..a].iter().copied())
        .collect();
    let mut parts = unpinch(pos, faces, edges, first);
    parts.extend(unpinch(pos, faces, edges, second));
    parts
}

/// Quad patch of the loop, for quad meshes, placed on the faired triangle patch of the same
/// loop (see [`fill_one`]): a small loop is closed by a ladder of quads straight across it; a
/// larger one (or one whose ladders would repeat a mesh edge or make a bad quad) first takes
/// rings of quads inward, each offset by about one loop edge into the patch, and the ladder
/// closes the innermost ring. An even loop gets only quads; an odd one (one that
/// [`even_out_odd_holes`] could not pair) ends its ladder in one triangle. Every patch face must be convex-cornered against the triangle patch's normal
/// (shell solvers reject a corner whose Jacobian is not positive); where no layout is, the
/// triangle patch is used instead. Returns whether quads were used.
fn fill_quads(
    pos: &mut Vec<DVec3>,
    faces: &mut Vec<Vec<u32>>,
    lp: &[u32],
    edges: &mut std::collections::HashSet<(u32, u32)>,
) -> bool {
    let n = lp.len();
    let reference = triangle_patch(pos, lp, edges);
    if reference.faces.is_empty() {
        return false;
    }
    let bvh = TriangleBvh::new(&reference);
    let normal_at = |p: DVec3| {
        bvh.closest(p)
            .map_or(DVec3::ZERO, |h| bvh.triangle_normal(h.triangle))
    };
    // Every corner turns the patch's way.
    let good = |pos: &[DVec3], f: &[u32]| {
        let c = f.iter().map(|&v| pos[v as usize]).sum::<DVec3>() / f.len() as f64;
        let nrm = normal_at(c);
        (0..f.len()).all(|k| {
            let (a, b, d) = (
                pos[f[(k + f.len() - 1) % f.len()] as usize],
                pos[f[k] as usize],
                pos[f[(k + 1) % f.len()] as usize],
            );
            (d - b).cross(a - b).dot(nrm) > 1e-3 * (d - b).length() * (a - b).length()
        })
    };
    // The ladder across `ring` from offset `s`: quads from both ends inward, then a triangle
    // if the ring is odd.
    let ladder = |ring: &[u32], s: usize| -> Vec<Vec<u32>> {
        let m = ring.len();
        let at = |i: usize| ring[(s + i) % m];
        let mut out = Vec::new();
        let mut i = 0;
        while i + 3 < m - i {
            out.push(vec![at(i), at(i + 1), at(m - 2 - i), at(m - 1 - i)]);
            i += 1;
        }
        if m - 2 * i == 3 {
            out.push(vec![at(i), at(i + 1), at(i + 2)]);
        }
        out
    };
    // The ladder offset with the shortest rungs whose faces are all good and repeat no mesh
    // edge (the ring's own edges aside).
    let best_ladder =
        |ring: &[u32], pos: &[DVec3], edges: &std::collections::HashSet<(u32, u32)>| {
            let m = ring.len();
            let own: std::collections::HashSet<(u32, u32)> =
                (0..m).map(|k| key(ring[k], ring[(k + 1) % m])).collect();
            (0..m.div_ceil(2))
                .filter_map(|s| {
                    let quads = ladder(ring, s);
                    let mut rung = 0.0;
                    for f in &quads {
                        if !good(pos, f) {
                            return None;
                        }
                        for k in 0..f.len() {
                            let e = key(f[k], f[(k + 1) % f.len()]);
                            if !own.contains(&e) {
                                if edges.contains(&e) {
                                    return None;
                                }
                                rung += pos[e.0 as usize].distance(pos[e.1 as usize]);
                            }
                        }
                    }
                    Some((rung, s, quads))
                })
                .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
                .map(|(_, _, q)| q)
        };
    let p: Vec<DVec3> = lp.iter().map(|&v| pos[v as usize]).collect();
    let centre = p.iter().copied().sum::<DVec3>() / n as f64;
    let mean_edge = (0..n).map(|k| p[k].distance(p[(k + 1) % n])).sum::<f64>() / n as f64;
    let radius = p.iter().map(|q| q.distance(centre)).sum::<f64>() / n as f64;
    if n <= 12
        && let Some(quads) = best_ladder(lp, pos, edges)
    {
        return finish_patch(faces, edges, quads);
    }
    let rings = ((radius / mean_edge.max(f64::MIN_POSITIVE)).round() as usize).clamp(2, 9) - 1;
    let nv0 = pos.len();
    let mut patch: Vec<Vec<u32>> = Vec::new();
    let mut outer: Vec<u32> = lp.to_vec();
    let step = (radius / (rings + 1) as f64).min(mean_edge);
    for _ in 0..rings {
        // Offset each ring vertex into the patch (left of the loop, seen along the normal).
        let inner: Vec<u32> = (0..n)
            .map(|k| {
                let (a, b, c) = (
                    pos[outer[(k + n - 1) % n] as usize],
                    pos[outer[k] as usize],
                    pos[outer[(k + 1) % n] as usize],
                );
                let along = (b - a).normalize_or_zero() + (c - b).normalize_or_zero();
                let inward = normal_at(b).cross(along).normalize_or_zero();
                let q = b + inward * step;
                let q = bvh.closest(q).map_or(q, |h| h.point);
                pos.push(q);
                pos.len() as u32 - 1
            })
            .collect();
        // The loop's order is the hole's order, which the patch faces follow.
        for k in 0..n {
            let k1 = (k + 1) % n;
            patch.push(vec![outer[k], outer[k1], inner[k1], inner[k]]);
        }
        outer = inner;
    }
    let new_vertices: Vec<u32> = (nv0 as u32..pos.len() as u32).collect();
    // Umbrella fairing of the ring vertices on the triangle patch (the loop fixed).
    umbrella_fair(pos, &patch, &new_vertices, 10, |q| {
        bvh.closest(q).map_or(q, |h| h.point)
    });
    let closing = best_ladder(&outer, pos, edges);
    match closing {
        Some(quads) if patch.iter().all(|f| good(pos, f)) => {
            patch.extend(quads);
            finish_patch(faces, edges, patch)
        }
        _ => {
            pos.truncate(nv0);
            false
        }
    }
}

/// Adds the patch's faces and edges; returns true.
fn finish_patch(
    faces: &mut Vec<Vec<u32>>,
    edges: &mut std::collections::HashSet<(u32, u32)>,
    patch: Vec<Vec<u32>>,
) -> bool {
    for f in &patch {
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            edges.insert(key(a, b));
        }
    }
    faces.extend(patch);
    true
}

/// The faired triangle patch [`fill_one`] would make for `lp`, as a mesh of its own; `pos` and
/// `edges` come back as they were.
fn triangle_patch(
    pos: &mut Vec<DVec3>,
    lp: &[u32],
    edges: &mut std::collections::HashSet<(u32, u32)>,
) -> Mesh {
    let nv = pos.len();
    let mut tris: Vec<Vec<u32>> = Vec::new();
    fill_one(pos, &mut tris, lp, edges);
    let n = lp.len();
    let loop_edges: std::collections::HashSet<(u32, u32)> =
        (0..n).map(|k| key(lp[k], lp[(k + 1) % n])).collect();
    for t in &tris {
        for k in 0..3 {
            let e = key(t[k], t[(k + 1) % 3]);
            if !loop_edges.contains(&e) {
                edges.remove(&e);
            }
        }
    }
    // Compacted to the patch's vertices.
    let mut index: std::collections::BTreeMap<u32, u32> = Default::default();
    let mut positions = Vec::new();
    let mut faces = Faces::new();
    for t in &tris {
        let f: Vec<u32> = t
            .iter()
            .map(|&v| {
                *index.entry(v).or_insert_with(|| {
                    positions.push(pos[v as usize]);
                    positions.len() as u32 - 1
                })
            })
            .collect();
        faces.push(&f);
    }
    pos.truncate(nv);
    Mesh {
        positions,
        faces,
        ..Default::default()
    }
}

/// Minimum-area triangulation of the loop, refinement and umbrella fairing.
fn fill_one(
    pos: &mut Vec<DVec3>,
    faces: &mut Vec<Vec<u32>>,
    lp: &[u32],
    edges: &mut std::collections::HashSet<(u32, u32)>,
) {
    let n = lp.len();
    let p: Vec<DVec3> = lp.iter().map(|&v| pos[v as usize]).collect();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    // Minimum-area triangulation; diagonals that already exist as mesh edges are forbidden.
    let dp = if n <= 200 {
        let area = |i: usize, j: usize, k: usize| tri_normal(p[i], p[j], p[k]).length();
        let mut w = vec![0.0f64; n * n];
        let mut arg = vec![0u32; n * n];
        for len in 2..n {
            for i in 0..n - len {
                let j = i + len;
                if !(i == 0 && j == n - 1) && edges.contains(&key(lp[i], lp[j])) {
                    w[i * n + j] = f64::INFINITY;
                    continue;
                }
                let mut best = f64::INFINITY;
                let mut bk = i + 1;
                for k in i + 1..j {
                    let v = w[i * n + k] + w[k * n + j] + area(i, k, j);
                    if v < best {
                        best = v;
                        bk = k;
                    }
                }
                w[i * n + j] = best;
                arg[i * n + j] = bk as u32;
            }
        }
        w[n - 1].is_finite().then_some(arg)
    } else {
        None
    };
    if let Some(arg) = dp {
        let mut stack = vec![(0usize, n - 1)];
        while let Some((i, j)) = stack.pop() {
            if j < i + 2 {
                continue;
            }
            let k = arg[i * n + j] as usize;
            // Loop order is the hole's order, which the patch faces follow.
            tris.push([lp[i], lp[k], lp[j]]);
            stack.push((i, k));
            stack.push((k, j));
        }
    }
    let fan = tris.is_empty();
    if fan {
        // Large loops: fan from a new centre vertex (then refined and faired below).
        let c = p.iter().copied().sum::<DVec3>() / n as f64;
        pos.push(c);
        let ci = pos.len() as u32 - 1;
        for k in 0..n {
            tris.push([lp[k], lp[(k + 1) % n], ci]);
        }
    }
    // Refinement: split patch triangles much larger than the loop's edge length.
    let mean_edge = (0..n)
        .map(|k| (p[(k + 1) % n] - p[k]).length())
        .sum::<f64>()
        / n as f64;
    let target_area = 0.5 * (3f64.sqrt() / 4.0) * mean_edge * mean_edge * 2.0;
    let fixed = pos.len();
    let mut new_vertices: Vec<u32> = Vec::new();
    if tris.len() > 1 || fan {
        for _ in 0..6 {
            let mut next = Vec::with_capacity(tris.len());
            let mut changed = false;
            for t in &tris {
                let q = t.map(|v| pos[v as usize]);
                let a = 0.5 * tri_normal(q[0], q[1], q[2]).length();
                if a > 2.0 * target_area {
                    pos.push((q[0] + q[1] + q[2]) / 3.0);
                    let c = pos.len() as u32 - 1;
                    new_vertices.push(c);
                    next.push([t[0], t[1], c]);
                    next.push([t[1], t[2], c]);
                    next.push([t[2], t[0], c]);
                    changed = true;
                } else {
                    next.push(*t);
                }
            }
            tris = next;
            flip_patch(pos, &mut tris, lp);
            if !changed {
                break;
            }
        }
    }
    if fan {
        new_vertices.push(fixed as u32 - 1);
    }
    // Umbrella fairing of the new vertices (loop vertices fixed).
    let tris: Vec<Vec<u32>> = tris.iter().map(|t| t.to_vec()).collect();
    umbrella_fair(pos, &tris, &new_vertices, 30, |q| q);
    finish_patch(faces, edges, tris);
}

/// Umbrella fairing: `iterations` times, each of `movable` moves halfway to the mean of its
/// neighbours along the edges of `patch` (every edge at a movable vertex is interior, so each
/// neighbour counts twice, alike), and is then put where `place` says (a projection, or
/// where it is).
fn umbrella_fair(
    pos: &mut [DVec3],
    patch: &[Vec<u32>],
    movable: &[u32],
    iterations: usize,
    place: impl Fn(DVec3) -> DVec3,
) {
    if movable.is_empty() {
        return;
    }
    let mut nbrs: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
    for f in patch {
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            nbrs.entry(a).or_default().push(b);
            nbrs.entry(b).or_default().push(a);
        }
    }
    for _ in 0..iterations {
        for &v in movable {
            if let Some(ns) = nbrs.get(&v) {
                let avg = ns.iter().map(|&u| pos[u as usize]).sum::<DVec3>() / ns.len() as f64;
                pos[v as usize] = place(pos[v as usize].lerp(avg, 0.5));
            }
        }
    }
}

/// Delaunay-style flips of interior patch edges (maximise the smaller opposite angle sum).
fn flip_patch(pos: &[DVec3], tris: &mut [[u32; 3]], lp: &[u32]) {
    let on_loop = |a: u32, b: u32| {
        let n = lp.len();
        (0..n).any(|k| {
            let (x, y) = (lp[k], lp[(k + 1) % n]);
            (x == a && y == b) || (x == b && y == a)
        })
    };
    for _ in 0..4 {
        let mut flipped = false;
        let mut map: std::collections::BTreeMap<(u32, u32), Vec<(usize, u32)>> = Default::default();
        for (ti, t) in tris.iter().enumerate() {
            for k in 0..3 {
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                map.entry((a.min(b), a.max(b))).or_default().push((ti, c));
            }
        }
        let existing: std::collections::BTreeSet<(u32, u32)> = map.keys().copied().collect();
        let mut touched = vec![false; tris.len()];
        for ((a, b), v) in map {
            if v.len() != 2 || on_loop(a, b) {
                continue;
            }
            let ((t0, c0), (t1, c1)) = (v[0], v[1]);
            if touched[t0]
                || touched[t1]
                || existing.contains(&(c0.min(c1), c0.max(c1)))
                || (lp.contains(&c0) && lp.contains(&c1))
            {
                continue;
            }
            let ang = |c: u32| {
                let (u, w) = (
                    pos[a as usize] - pos[c as usize],
                    pos[b as usize] - pos[c as usize],
                );
                u.angle_between(w)
            };
            if ang(c0) + ang(c1) > std::f64::consts::PI + 1e-9 {
                // New edge c0–c1; keep orientation of t0 (which runs a→b or b→a).
                let t = tris[t0];
                let k = (0..3).position(|k| t[k] == c0).unwrap_or(0);
                let (x, y) = (t[(k + 1) % 3], t[(k + 2) % 3]);
                tris[t0] = [c0, x, c1];
                tris[t1] = [c1, y, c0];
                touched[t0] = true;
                touched[t1] = true;
                flipped = true;
            }
        }
        if !flipped {
            break;
        }
    }
}
