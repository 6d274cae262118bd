//! Partition of a quad layout into rectangular grids of quads (a motorcycle graph): grid lines (separatrices) are
//! traced from every singular vertex in lock step until they reach another line, a singularity or the boundary;
//! the cells between lines are rectangles. Cells that are not discs (a torus or cylinder without singularities)
//! get extra lines through one of their vertices, cells touching themselves are halved, and, optionally,
//! neighbouring rectangles sharing a whole side are merged while the union stays a rectangle. Sharp creases
//! (quads meeting at more than [`CREASE_ANGLE_DEG`]) are region boundaries like the mesh boundary.
//! Everything runs in index order, so the result depends only on the mesh.

use crate::topology::{NONE, QuadTopology, face, next};
use std::collections::VecDeque;

/// A rectangular `w x h` grid of quads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Region {
    /// Quads along u.
    pub w: u32,
    /// Quads along v.
    pub h: u32,
    /// Mesh vertex at grid point `(a, b)` (`a` in `0..=w` along u, `b` in `0..=h` along v): `grid[a * (h + 1) + b]`.
    pub grid: Vec<u32>,
    /// The quads: `(face, rot, i, j)`, the quad at cell `(i, j)` with its corner `rot` at grid point `(i, j)` and
    /// its corners `rot + 1`, `rot + 2`, `rot + 3` at `(i + 1, j)`, `(i + 1, j + 1)`, `(i, j + 1)`.
    pub faces: Vec<(u32, u8, u32, u32)>,
}

/// Side offsets: bottom, right, top, left.
const DI: [i64; 4] = [0, 1, 0, -1];
const DJ: [i64; 4] = [-1, 0, 1, 0];

struct State<'a> {
    topo: &'a QuadTopology,
    cut: Vec<bool>,
    on_line: Vec<bool>,
    /// Half-edges on a sharp crease: always region boundaries, never merged across.
    crease: Vec<bool>,
}

/// Dihedral angle (degrees) between neighbouring quads above which their edge is a sharp crease:
/// a smooth B-spline across it would overshoot and fold. 60° takes box edges and sharp folds and
/// leaves the 40–60° bends of a scan's detail inside patches (measured: at 40° the armadillo's
/// claws and ridges cut it into 40 % more patches).
pub const CREASE_ANGLE_DEG: f64 = 60.0;

/// Half-edges whose two quads meet at more than [`CREASE_ANGLE_DEG`].
pub fn crease_half_edges(topo: &QuadTopology) -> Vec<bool> {
    let cos = CREASE_ANGLE_DEG.to_radians().cos();
    (0..topo.twin.len() as u32)
        .map(|h| {
            topo.twin_of(h).is_some_and(|t| {
                let (a, b) = (quad_normal(topo, face(h)), quad_normal(topo, face(t)));
                match (a.try_normalize(), b.try_normalize()) {
                    (Some(a), Some(b)) => a.dot(b) < cos,
                    _ => false,
                }
            })
        })
        .collect()
}

enum Param {
    /// A valid rectangle; `touching` when one mesh vertex sits at two grid points.
    Rect { region: Region, touching: bool },
    /// Not a disc or not a rectangle.
    Invalid,
}

impl<'a> State<'a> {
    fn new(topo: &'a QuadTopology) -> Self {
        let nh = topo.twin.len();
        let crease = crease_half_edges(topo);
        let mut cut = vec![false; nh];
        for (h, c) in cut.iter_mut().enumerate() {
            *c = topo.twin[h] == NONE || crease[h];
        }
        let mut on_line: Vec<bool> = (0..topo.positions.len() as u32)
            .map(|v| {
                topo.is_singular(v)
                    || !matches!(
                        topo.kind[v as usize],
                        crate::topology::VertexKind::Interior { .. }
                    )
            })
            .collect();
        for h in (0..nh as u32).filter(|&h| crease[h as usize]) {
            on_line[topo.origin(h) as usize] = true;
            on_line[topo.dest(h) as usize] = true;
        }
        Self {
            topo,
            cut,
            on_line,
            crease,
        }
    }

    fn set_cut(&mut self, h: u32) {
        self.cut[h as usize] = true;
        if let Some(t) = self.topo.twin_of(h) {
            self.cut[t as usize] = true;
        }
    }

    /// Traces grid lines from the half-edges `starts` in lock step.
    fn trace(&mut self, starts: Vec<u32>) {
        let mut active: Vec<u32> = starts;
        while !active.is_empty() {
            let mut next_active = Vec::with_capacity(active.len());
            for h in active {
                if self.cut[h as usize] {
                    continue;
                }
                self.set_cut(h);
                let b = self.topo.dest(h);
                if self.on_line[b as usize] {
                    continue;
                }
                self.on_line[b as usize] = true;
                // b is a regular interior vertex: continue to the opposite edge.
                if let Some(t) = self.topo.twin_of(next(h)) {
                    next_active.push(next(t));
                }
            }
            active = next_active;
        }
    }

    /// Connected components of faces across uncut edges, numbered by smallest face.
    fn components(&self) -> Vec<Vec<u32>> {
        let nf = self.topo.quads.len();
        let mut comp = vec![NONE; nf];
        let mut out = Vec::new();
        let mut queue = VecDeque::new();
        for f0 in 0..nf {
            if comp[f0] != NONE {
                continue;
            }
            let id = out.len() as u32;
            let mut faces = vec![f0 as u32];
            comp[f0] = id;
            queue.push_back(f0 as u32);
            while let Some(f) = queue.pop_front() {
                for k in 0..4 {
                    let h = 4 * f + k;
                    if self.cut[h as usize] {
                        continue;
                    }
                    let Some(t) = self.topo.twin_of(h) else {
                        continue;
                    };
                    let g = face(t);
                    if comp[g as usize] == NONE {
                        comp[g as usize] = id;
                        faces.push(g);
                        queue.push_back(g);
                    }
                }
            }
            faces.sort_unstable();
            out.push(faces);
        }
        out
    }

    /// Grid coordinates of a component by walking from its first face.
    fn parametrize(&self, faces: &[u32]) -> Param {
        use std::collections::HashMap;
        let Some(&f0) = faces.first() else {
            return Param::Invalid;
        };
        let mut at: HashMap<u32, (i64, i64, u8)> = HashMap::with_capacity(faces.len());
        at.insert(f0, (0, 0, 0));
        let mut queue = VecDeque::from([f0]);
        while let Some(f) = queue.pop_front() {
            let (i, j, r) = at[&f];
            for s in 0..4u32 {
                let h = 4 * f + (u32::from(r) + s) % 4;
                if self.cut[h as usize] {
                    continue;
                }
                let Some(t) = self.topo.twin_of(h) else {
                    continue;
                };
                let g = face(t);
                let kt = t & 3;
                let rg = ((kt + 4 - (s + 2) % 4) % 4) as u8;
                let want = (i + DI[s as usize], j + DJ[s as usize], rg);
                match at.get(&g) {
                    Some(&have) if have != want => return Param::Invalid,
                    Some(_) => {}
                    None => {
                        at.insert(g, want);
                        queue.push_back(g);
                    }
                }
            }
        }
        if at.len() != faces.len() {
            return Param::Invalid;
        }
        let (mut i0, mut j0, mut i1, mut j1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for &(i, j, _) in at.values() {
            i0 = i0.min(i);
            j0 = j0.min(j);
            i1 = i1.max(i);
            j1 = j1.max(j);
        }
        let (w, h) = ((i1 - i0 + 1) as usize, (j1 - j0 + 1) as usize);
        if w.checked_mul(h) != Some(faces.len()) {
            return Param::Invalid;
        }
        let mut cell = vec![false; w * h];
        let mut grid = vec![NONE; (w + 1) * (h + 1)];
        let mut out_faces = Vec::with_capacity(faces.len());
        for &f in faces {
            let (i, j, r) = at[&f];
            let (i, j) = ((i - i0) as usize, (j - j0) as usize);
            if std::mem::replace(&mut cell[i * h + j], true) {
                return Param::Invalid;
            }
            let q = self.topo.quads[f as usize];
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            for (c, &(a, b)) in corners.iter().enumerate() {
                let v = q[(usize::from(r) + c) % 4];
                let g = &mut grid[a * (h + 1) + b];
                if *g == NONE {
                    *g = v;
                } else if *g != v {
                    return Param::Invalid;
                }
            }
            out_faces.push((f, r, i as u32, j as u32));
        }
        let mut sorted = grid.clone();
        sorted.sort_unstable();
        let touching = sorted.windows(2).any(|p| p[0] == p[1]);
        Param::Rect {
            region: Region {
                w: w as u32,
                h: h as u32,
                grid,
                faces: out_faces,
            },
            touching,
        }
    }

    /// Cuts a rectangle in half across its longer direction.
    fn halve(&mut self, r: &Region) -> bool {
        let (w, h) = (r.w, r.h);
        let (side, mid, along_i) = if w >= 2 && w >= h {
            (3u32, w / 2, true)
        } else if h >= 2 {
            (0u32, h / 2, false)
        } else {
            return false;
        };
        for &(f, rot, i, j) in &r.faces {
            if (along_i && i == mid) || (!along_i && j == mid) {
                let he = 4 * f + (u32::from(rot) + side) % 4;
                self.set_cut(he);
                let (a, b) = (self.topo.origin(he), self.topo.dest(he));
                self.on_line[a as usize] = true;
                self.on_line[b as usize] = true;
            }
        }
        true
    }

    /// Cuts every interior edge of the faces (each becomes its own 1 x 1 cell).
    fn explode(&mut self, faces: &[u32]) {
        for &f in faces {
            for k in 0..4 {
                self.set_cut(4 * f + k);
            }
            for &v in &self.topo.quads[f as usize] {
                self.on_line[v as usize] = true;
            }
        }
    }
}

/// Splits the quad layout into rectangles of quads. `merge`: join neighbouring rectangles sharing a whole side
/// while the union is still a rectangle that does not touch itself and no quad normal of the union turns more than
/// [`MERGE_MAX_ANGLE`] from the union's mean normal (so a cube-like layout keeps its six sides).
pub fn partition(topo: &QuadTopology, merge: bool) -> Vec<Region> {
    let mut st = State::new(topo);
    let starts: Vec<u32> = (0..topo.twin.len() as u32)
        .filter(|&h| topo.is_singular(topo.origin(h)) && !st.cut[h as usize])
        .collect();
    st.trace(starts);
    let mut regions = Vec::new();
    for round in 0..64 {
        regions.clear();
        let mut changed = false;
        for faces in st.components() {
            match st.parametrize(&faces) {
                Param::Rect {
                    region,
                    touching: false,
                } => regions.push(region),
                Param::Rect { region, .. } => {
                    if st.halve(&region) {
                        changed = true;
                    } else {
                        regions.push(region);
                    }
                }
                Param::Invalid => {
                    let seed = faces.iter().find_map(|&f| {
                        topo.quads[f as usize]
                            .iter()
                            .copied()
                            .find(|&v| !st.on_line[v as usize])
                    });
                    match seed {
                        Some(v) if round < 32 => {
                            st.on_line[v as usize] = true;
                            st.trace(topo.ring(v));
                        }
                        _ => st.explode(&faces),
                    }
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    if merge {
        merge_regions(&mut st, &mut regions);
    }
    regions
}

/// Largest angle (radians, 60°) between a quad's normal and the mean normal of a merged region.
pub const MERGE_MAX_ANGLE: f64 = std::f64::consts::FRAC_PI_3;

/// Area-weighted normal of a quad (twice its vector area).
pub(crate) fn quad_normal(topo: &QuadTopology, f: u32) -> glam::DVec3 {
    let q = topo.quads[f as usize];
    let p = |k: usize| topo.positions[q[k] as usize];
    (p(2) - p(0)).cross(p(3) - p(1))
}

/// True when every quad normal lies within [`MERGE_MAX_ANGLE`] of the mean normal.
fn flat_enough(topo: &QuadTopology, faces: &[u32]) -> bool {
    let normals: Vec<glam::DVec3> = faces.iter().map(|&f| quad_normal(topo, f)).collect();
    let Some(mean) = normals.iter().copied().sum::<glam::DVec3>().try_normalize() else {
        return false;
    };
    let c = MERGE_MAX_ANGLE.cos();
    normals
        .iter()
        .all(|n| n.try_normalize().is_some_and(|n| n.dot(mean) >= c))
}

/// Greedy merging of rectangles across shared whole sides, in region order, repeated until nothing merges.
fn merge_regions(st: &mut State, regions: &mut Vec<Region>) {
    let nf = st.topo.quads.len();
    loop {
        let mut region_of = vec![NONE; nf];
        for (r, reg) in regions.iter().enumerate() {
            for &(f, ..) in &reg.faces {
                region_of[f as usize] = r as u32;
            }
        }
        let mut dead = vec![false; regions.len()];
        let mut merged_any = false;
        let mut new_regions: Vec<Region> = Vec::new();
        for a in 0..regions.len() {
            if dead[a] {
                continue;
            }
            let mut done = false;
            for side in 0..4u32 {
                if done {
                    break;
                }
                let ra = &regions[a];
                // Half-edges of A's side `side`.
                let edges: Vec<u32> = ra
                    .faces
                    .iter()
                    .filter(|&&(_, _, i, j)| match side {
                        0 => j == 0,
                        1 => i + 1 == ra.w,
                        2 => j + 1 == ra.h,
                        _ => i == 0,
                    })
                    .map(|&(f, rot, ..)| 4 * f + (u32::from(rot) + side) % 4)
                    .collect();
                let mut nb = None;
                let mut ok = true;
                for &h in &edges {
                    match st.topo.twin_of(h).map(|t| region_of[face(t) as usize]) {
                        Some(b) if b as usize != a && !dead[b as usize] => {
                            if nb.is_some_and(|x| x != b) {
                                ok = false;
                                break;
                            }
                            nb = Some(b);
                        }
                        _ => {
                            ok = false;
                            break;
                        }
                    }
                }
                let Some(b) = nb.filter(|_| ok && !edges.iter().any(|&h| st.crease[h as usize]))
                else {
                    continue;
                };
                let rb = &regions[b as usize];
                let side_len = edges.len() as u32;
                if side_len != rb.w && side_len != rb.h {
                    continue;
                }
                // Try the union.
                let saved: Vec<(u32, bool)> =
                    edges.iter().map(|&h| (h, st.cut[h as usize])).collect();
                for &h in &edges {
                    st.cut[h as usize] = false;
                    if let Some(t) = st.topo.twin_of(h) {
                        st.cut[t as usize] = false;
                    }
                }
                let mut faces: Vec<u32> = ra
                    .faces
                    .iter()
                    .chain(rb.faces.iter())
                    .map(|&(f, ..)| f)
                    .collect();
                faces.sort_unstable();
                let param = if flat_enough(st.topo, &faces) {
                    st.parametrize(&faces)
                } else {
                    Param::Invalid
                };
                match param {
                    Param::Rect {
                        region,
                        touching: false,
                    } => {
                        dead[a] = true;
                        dead[b as usize] = true;
                        new_regions.push(region);
                        merged_any = true;
                        done = true;
                    }
                    _ => {
                        for (h, c) in saved {
                            st.cut[h as usize] = c;
                            if let Some(t) = st.topo.twin_of(h) {
                                st.cut[t as usize] = c;
                            }
                        }
                    }
                }
            }
        }
        if !merged_any {
            return;
        }
        let mut keep: Vec<Region> = regions
            .drain(..)
            .enumerate()
            .filter(|(r, _)| !dead[*r])
            .map(|(_, reg)| reg)
            .collect();
        keep.extend(new_regions);
        keep.sort_by_key(|r| r.faces.iter().map(|f| f.0).min().unwrap_or(0));
        *regions = keep;
    }
}
