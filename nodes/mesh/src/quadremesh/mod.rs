//! Field-aligned quad remeshing: triangle (or polygon) mesh in, quad mesh out, at a target face
//! count with optional curvature-adaptive density, preserved open boundaries and sharp creases.
//!
//! Pipeline ([`quad_remesh`]):
//! 1. **Prepare**: triangulate, check that the input is manifold and consistently oriented,
//!    detect features (boundary edges, and creases whose dihedral angle exceeds
//!    `crease_angle_deg`, keeping only crease chains long enough to be real), and a target edge
//!    length per input vertex from the target face count, the area and — with `adaptive > 0` —
//!    the curvature, capped at half the local thickness (a ray inward to the opposite sheet) so
//!    thin parts keep about six edges around.
//! 2. **Remesh**: a remesh of the input at that length (split long edges, collapse short ones
//!    with link-condition, normal and surface-deviation checks, flip towards valence 6,
//!    tangential relaxation with projection onto the input). From the second round on, lengths
//!    are measured in the L∞ norm of the orientation field and the relaxation pulls each vertex
//!    to the square lattice its neighbours predict, so that pairs of triangles approach
//!    field-aligned squares. Features are kept as edge chains; corners are never moved.
//! 3. **Orientation field**: a 4-RoSy field on the working mesh (breadth-first initialisation,
//!    Gauss–Seidel smoothing), held to feature tangents and pulled to principal curvature
//!    directions where curvature is anisotropic. The field that guides the remesh is smoothed
//!    coarse to fine on a hierarchy of matched neighbours, as in Instant Meshes, so its
//!    singular points settle where the surface turns (the corners of a plinth) rather than
//!    where the breadth-first fronts met.
//! 4. **Extraction**: triangles are paired into quads whose sides follow the field (greedy by
//!    score, then augmenting paths); edge rotations between quads and collapses of quads along a
//!    short diagonal then bring valences towards 4 (Tarini et al. 2010) and adjacent left-over
//!    triangles are merged. With `pure_quad` every face is then split
//!    once, Catmull–Clark style (a quad into four, a left-over triangle into three), so the
//!    output is 100 % quads; otherwise the paired mesh is the quad-dominant output. With
//!    `subdivisions: 2` the pairing runs at a quarter of that density and the split is done
//!    twice (projected and relaxed in between): splits add no singular vertex, so the output
//!    has about a third of them, in a coarser layout (`subdivisions: 0`, the default, picks
//!    by the target: [`auto_subdivisions`]). The working
//!    density is recalibrated until the final count is within [`FACE_COUNT_TOLERANCE`] of the
//!    target (the closest of at most six rounds is kept; thin-part caps hold, so a target too
//!    small for the thin parts gives more faces).
//! 5. **Relax**: output vertices are relaxed tangentially and projected onto the input, only
//!    onto a sheet facing like the vertex (never the far side of a thin part).
//!
//! Guarantees, by construction (every local operation preserves them) and checked by the tests:
//! a closed input gives a closed output, no non-manifold edges or vertices, orientation
//! consistent with the input, boundary loops map to boundary loops, genus is kept, and the output
//! is a pure function of the input and the options (no dependence on thread count).
//!
//! Unlike Instant Meshes this does not extract the quads from a 4-PoSy position field: the
//! quads come from pairing a field-guided triangulation, which is what makes the topological
//! guarantees hold on every input (see [`Method`]).

mod field;
mod optimize;
mod pairing;
mod snap;
mod work;

use glam::DVec3;
use montedoro_geom::mesh::MeshError;
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::spatial::TriangleBvh;
use montedoro_geom::{Faces, Mesh};
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};
use std::time::Instant;

use field::{Adjacency, orientation_field, vertex_normals};
use work::{CORNER, FEATURE, SMOOTH, Surface, WorkMesh, key};

/// Relative tolerance on the output face count that the calibration aims for.
pub const FACE_COUNT_TOLERANCE: f64 = 0.01;

/// Within this relative distance of the target, a calibration round adds or removes working
/// vertices directly instead of only rescaling the size.
const DIRECT_COUNT_RANGE: f64 = 0.05;

/// [`DIRECT_COUNT_RANGE`] once scales giving too many and too few faces are both known. The
/// working mesh remembers its rounds: a remesh leaves edges between 0.8 and 4/3 of the size
/// alone, so a scale that gave too many faces gives too few after a round at a coarser scale
/// has collapsed vertices, and rescaling alone drifted (the dragon at 39k quads, two splits:
/// 0.94, 0.93, … 0.84 of the target over sixteen rounds, between two known scales).
const BRACKETED_DIRECT_RANGE: f64 = 0.25;

/// A working mesh under this many vertices (a coarse two-split layout of a small target) barely
/// answers a size change: the remesh leaves edges between 0.8 and 4/3 of the size alone, so its
/// count sticks or jumps. There the count is set directly from further off the target.
const TINY_WORK: usize = 500;

/// [`DIRECT_COUNT_RANGE`] for a working mesh under [`TINY_WORK`] vertices.
const TINY_DIRECT_RANGE: f64 = 0.5;

/// Shortest crease chain kept, in working edge lengths (at one split about twice as many
/// output edges, at two splits four times). A shorter chain of sharp edges on a scan is noise
/// of the surface or of an earlier decimation: it cannot carry a line of quad edges, it only
/// pins vertices, and every pinned end is a singular vertex. Peer bench at 40k quads, creases
/// at 45° for both tools, two splits, valence-4 share: at 2 working edges Max Planck 98.59 %
/// and the dragon 96.52 % (Instant Meshes 98.82 and 97.02); at 3, 98.89 and 97.46, and their
/// max distances 4.28e-3 → 9.25e-4 and 7.84e-3 → 2.65e-3 of the diagonal. A network is also
/// dropped where it has more corners (ends, junctions, turns sharper than the crease angle)
/// than working edges along it: on the decimated Max Planck the kept chains zigzagged and made
/// 31 pinned corners; without them (inputs in canonical order) Max Planck 98.75 → 98.89 %, the
/// bunny 98.58 → 98.75 % and 3.9 → 1.3 s, the dragon 97.28 → 98.33 %.
pub const MIN_CREASE_CHAIN: f64 = 3.0;

/// Options of [`quad_remesh`].
#[derive(Debug, Clone, PartialEq)]
pub struct QuadRemeshOptions {
    /// Target number of output faces. Default 5000; at least 6.
    pub target_faces: usize,
    /// Adaptive density, 0–100. 0 (default) gives uniform quads; 100 makes quads much smaller
    /// where curvature is high (Rhino's "adaptive size"). Values outside are clamped.
    pub adaptive: f64,
    /// Convert every face to a quad (default `true`). When `false` the output is quad-dominant
    /// and keeps a few triangles.
    pub pure_quad: bool,
    /// Dihedral angle in degrees above which an edge is a sharp crease to preserve. Default 45;
    /// 180 or more disables crease detection (boundaries are always preserved).
    pub crease_angle_deg: f64,
    /// Gauss–Seidel sweeps of the orientation field. Default 30.
    pub smoothing_iterations: usize,
    /// Isotropic remeshing rounds. Default 6.
    pub remesh_iterations: usize,
    /// Tangential relaxation passes on the output. Default 3.
    pub relax_iterations: usize,
    /// Passes of valence-improving edge rotations on the quad-dominant mesh, at most (they
    /// stop at the first that changes nothing). Default 8: with 4, the passes were still
    /// finding changes on every bench scan; 8 took 0.01–0.23 points of valence-4 share more at
    /// 40k quads (the 1M-triangle statue at 100k: 930 → 856 singular vertices), for 0.05–0.1 s.
    pub valence_passes: usize,
    /// Remesh the working triangulation towards the orientation field's square lattice
    /// (sides and diagonals), so that pairs of triangles form squares. Default `true`.
    pub lattice_remesh: bool,
    /// Seed of the field's initial direction where nothing else fixes it. Default 0.
    pub seed: u64,
    /// Catmull–Clark-style splits of the paired quad layout for pure-quad output, 1 to
    /// [`MAX_SUBDIVISIONS`], or 0 (default) to choose by the target ([`auto_subdivisions`]).
    /// With 2, the layout is paired at a quarter of the density and split twice: about a third
    /// of the singular vertices (fewer, larger NURBS patches in ToNURBS), at the price of quads
    /// that follow fine detail less closely.
    pub subdivisions: u32,
}

/// Largest [`QuadRemeshOptions::subdivisions`].
pub const MAX_SUBDIVISIONS: u32 = 3;

impl Default for QuadRemeshOptions {
    fn default() -> Self {
        Self {
            target_faces: 5000,
            adaptive: 0.0,
            pure_quad: true,
            crease_angle_deg: 45.0,
            smoothing_iterations: 30,
            remesh_iterations: 6,
            relax_iterations: 3,
            valence_passes: 8,
            lattice_remesh: true,
            seed: 0,
            subdivisions: 0,
        }
    }
}

/// How the quads were extracted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Field-aligned triangle pairing of the working triangulation, then one Catmull–Clark-style
    /// split of every face (pure quad).
    PairedSplit,
    /// Field-aligned triangle pairing alone (quad dominant).
    Paired,
}

/// Wall-clock seconds per phase.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhaseTimes {
    /// Input checks, features and sizing.
    pub prepare: f64,
    /// Isotropic remeshing of the working triangulation.
    pub remesh: f64,
    /// Orientation field.
    pub field: f64,
    /// Pairing and splitting.
    pub extract: f64,
    /// Output relaxation and projection.
    pub relax: f64,
}

/// What [`quad_remesh`] produced.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadRemeshReport {
    /// Output faces.
    pub faces: usize,
    /// Output quads.
    pub quads: usize,
    /// Output triangles.
    pub triangles: usize,
    /// Output faces with more than four sides.
    pub other_polygons: usize,
    /// `quads / faces`.
    pub quad_share: f64,
    /// Share of interior vertices with exactly four edges.
    pub valence4_share: f64,
    /// Interior vertices whose valence is not 4.
    pub singularities: usize,
    /// Boundary edges of the output (0 when the input is closed).
    pub boundary_edges: usize,
    /// Feature edges (creases and boundary) of the input that were preserved.
    pub feature_edges: usize,
    /// Triangles of the final working triangulation.
    pub working_triangles: usize,
    /// Triangles left in the quad-dominant mesh after pairing and merging.
    pub unpaired_triangles: usize,
    /// Calibration rounds used to meet the face count.
    pub calibration_rounds: usize,
    /// Extraction method.
    pub method: Method,
    /// Splits of the paired layout that were used (fewer than asked when thin parts would have
    /// pushed the count past the target; 0 for quad-dominant output).
    pub subdivisions: u32,
    /// Faces still folded against the input (normal opposing the surface under them, or a
    /// corner with a non-positive Jacobian) after untangling and fold collapses.
    pub folded_faces: usize,
    /// Layouts made again with the field turned a little (see [`FOLD_RETRIES`]) because the
    /// first left folds.
    pub fold_retries: usize,
    /// Output vertices moved onto input points that the faces cut off (tips and rims thinner
    /// than a quad), so the output comes as close to every input point as to every vertex.
    pub snapped_vertices: usize,
    /// Output faces that cross a face they share no corner with (two sheets of a thin part, or
    /// a fold reaching through the surface). Checked, not resolved: a shell or solid mesher
    /// needs 0, and Repair removes such faces.
    pub self_intersecting_faces: usize,
    /// Time per phase.
    pub times: PhaseTimes,
}

/// Why [`quad_remesh`] refused an input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuadRemeshError {
    /// The mesh breaks a [`Mesh`] invariant (index out of range, NaN coordinate, …).
    #[error("invalid input mesh: {0}")]
    Invalid(#[from] MeshError),
    /// No face with three distinct vertices.
    #[error("the input mesh has no usable faces")]
    Empty,
    /// The surface has no area.
    #[error("the input mesh has zero surface area")]
    ZeroArea,
    /// Edges shared by more than two faces.
    #[error("the input has {count} non-manifold edges; repair it first")]
    NonManifoldEdges {
        /// Number of such edges.
        count: usize,
    },
    /// Vertices whose faces form more than one fan.
    #[error("the input has {count} non-manifold vertices; repair it first")]
    NonManifoldVertices {
        /// Number of such vertices.
        count: usize,
    },
    /// Neighbouring faces with opposite windings.
    #[error("the input faces are not consistently oriented; repair it first")]
    InconsistentOrientation,
    /// Target face count too small.
    #[error("target_faces is {target}, at least {min} is needed")]
    TargetTooSmall {
        /// Requested count.
        target: usize,
        /// Smallest accepted count.
        min: usize,
    },
}

/// Triangulated, compacted input.
struct Input {
    pos: Vec<DVec3>,
    tris: Vec<[u32; 3]>,
}

fn triangulate(mesh: &Mesh) -> Input {
    let mut map = vec![u32::MAX; mesh.positions.len()];
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    let mut id = |v: u32, pos: &mut Vec<DVec3>| {
        let m = &mut map[v as usize];
        if *m == u32::MAX {
            *m = pos.len() as u32;
            pos.push(mesh.positions[v as usize]);
        }
        *m
    };
    for f in mesh.faces.iter() {
        let mut local: Vec<[u32; 3]> = Vec::new();
        if f.len() == 4 {
            let p = |i: usize| mesh.positions[f[i] as usize];
            if p(0).distance_squared(p(2)) <= p(1).distance_squared(p(3)) {
                local.push([f[0], f[1], f[2]]);
                local.push([f[0], f[2], f[3]]);
            } else {
                local.push([f[1], f[2], f[3]]);
                local.push([f[1], f[3], f[0]]);
            }
        } else {
            for k in 1..f.len() - 1 {
                local.push([f[0], f[k], f[k + 1]]);
            }
        }
        for t in local {
            if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                tris.push([id(t[0], &mut pos), id(t[1], &mut pos), id(t[2], &mut pos)]);
            }
        }
    }
    Input { pos, tris }
}

/// Boundary edges of the input, and its crease edges in networks that are lines at the working
/// edge length `base` (see [`MIN_CREASE_CHAIN`]).
fn features(inp: &Input, crease_deg: f64, base: f64) -> (HashSet<(u32, u32)>, Vec<bool>) {
    let mut half: Vec<(u32, u32, u32)> = Vec::with_capacity(inp.tris.len() * 3);
    for (f, t) in inp.tris.iter().enumerate() {
        for k in 0..3 {
            half.push((t[k], t[(k + 1) % 3], f as u32));
        }
    }
    half.sort_unstable();
    let normal = |f: u32| {
        let [a, b, c] = inp.tris[f as usize].map(|v| inp.pos[v as usize]);
        (b - a).cross(c - a).normalize_or_zero()
    };
    let cos_t = crease_deg.to_radians().cos();
    let mut boundary_v = vec![false; inp.pos.len()];
    let mut feat = HashSet::new();
    let mut creases: Vec<(u32, u32)> = Vec::new();
    for &(a, b, f) in &half {
        match half.binary_search_by(|h| (h.0, h.1).cmp(&(b, a))) {
            Err(_) => {
                feat.insert(key(a, b));
                boundary_v[a as usize] = true;
                boundary_v[b as usize] = true;
            }
            Ok(j) => {
                if a < b && crease_deg < 180.0 && normal(f).dot(normal(half[j].2)) < cos_t {
                    creases.push((a, b));
                }
            }
        }
    }
    // Crease networks: chains connected through vertices.
    let n = inp.pos.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for &(a, b) in &creases {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb) as usize] = ra.min(rb);
        }
    }
    // Per network: its length, and its corners (ends, junctions and turns sharper than the
    // crease angle). A network with more corners than working edges along it zigzags: noise,
    // not a line.
    let mut network: HashMap<u32, (f64, f64)> = HashMap::new();
    let mut line: HashMap<u32, Vec<u32>> = HashMap::new();
    for &(a, b) in &creases {
        let r = find(&mut parent, a);
        network.entry(r).or_default().0 += inp.pos[a as usize].distance(inp.pos[b as usize]);
        line.entry(a).or_default().push(b);
        line.entry(b).or_default().push(a);
    }
    for (&v, nb) in &line {
        let p = inp.pos[v as usize];
        let corner = match nb.as_slice() {
            [a, b] => {
                let d0 = (inp.pos[*a as usize] - p).normalize_or_zero();
                let d1 = (p - inp.pos[*b as usize]).normalize_or_zero();
                d0.dot(d1) < cos_t
            }
            _ => true,
        };
        if corner {
            network.entry(find(&mut parent, v)).or_default().1 += 1.0;
        }
    }
    for &(a, b) in &creases {
        let (len, corners) = network[&find(&mut parent, a)];
        if len >= MIN_CREASE_CHAIN * base && corners * base <= len {
            feat.insert(key(a, b));
        }
    }
    (feat, boundary_v)
}

/// Target edge length per input vertex: `base` scaled by curvature when `adaptive > 0`, with
/// the same total face budget as the uniform length.
fn vertex_sizes(inp: &Input, base: f64, adaptive: f64) -> Vec<f64> {
    let n = inp.pos.len();
    let beta = 4.0 * (adaptive / 100.0).clamp(0.0, 1.0);
    if beta <= 0.0 {
        return vec![base; n];
    }
    let normals = vertex_normals(&inp.pos, &inp.tris);
    let adj = Adjacency::new(n, &inp.tris);
    let mut area = vec![0.0; n];
    for t in &inp.tris {
        let [a, b, c] = t.map(|v| inp.pos[v as usize]);
        let ar = 0.5 * (b - a).cross(c - a).length() / 3.0;
        for &v in t {
            area[v as usize] += ar;
        }
    }
    let mut k: Vec<f64> = (0..n)
        .map(|v| {
            let nb = adj.of(v);
            if nb.is_empty() {
                return 0.0;
            }
            nb.iter()
                .map(|&w| {
                    let d = inp.pos[w as usize].distance(inp.pos[v]).max(1e-300);
                    normals[v].dot(normals[w as usize]).clamp(-1.0, 1.0).acos() / d
                })
                .sum::<f64>()
                / nb.len() as f64
        })
        .collect();
    for _ in 0..4 {
        k = (0..n)
            .map(|v| {
                let nb = adj.of(v);
                (k[v] + nb.iter().map(|&w| k[w as usize]).sum::<f64>()) / (1 + nb.len()) as f64
            })
            .collect();
    }
    let s: Vec<f64> = k
        .iter()
        .map(|&kv| 1.0 / (1.0 + beta * kv * base).max(1.0))
        .map(|x| x.max(0.15))
        .collect();
    // Keep ∫ 1/L² dA equal to the uniform budget.
    let (mut num, mut den) = (0.0, 0.0);
    for v in 0..n {
        num += area[v] / (s[v] * s[v]);
        den += area[v];
    }
    let c = if den > 0.0 && num > 0.0 {
        (num / den).sqrt()
    } else {
        1.0
    };
    s.iter().map(|x| base * x * c).collect()
}

/// One calibration round's extraction: the round whose count comes closest to the target wins.
struct Round {
    /// Output count over target.
    off: f64,
    mesh: work::Compact,
    pos: Vec<DVec3>,
    polys: Vec<Vec<u32>>,
    unpaired: usize,
}

/// Smallest thickness cap, relative to the uniform working edge: thinner parts than this get no
/// finer quads (a budget guard against noise that overlaps itself).
const THIN_FLOOR: f64 = 0.2;

/// Largest working edge, relative to the thickness of a thin part: 0.5 gives a rod about six
/// working edges (twelve output quads) around. Measured on the synthetic statue's rods: 0.65 and
/// 0.8 still let some coarse targets (5k quads) flatten a rod and self-intersect.
const THIN_EDGES: f64 = 0.5;

/// Largest working edge at each input vertex that keeps a thin part round: [`THIN_EDGES`] times
/// the thickness under the vertex (a ray inward along the normal to the opposite sheet, which
/// must face the other way). Edges longer than that let the remesh
/// flatten a rod onto one side, which then self-intersects. Open sheets (no opposite side) get
/// no cap; caps are smoothed over neighbours and never below `floor`.
fn thickness_caps(inp: &Input, bvh: &TriangleBvh, floor: f64) -> Vec<f64> {
    let n = inp.pos.len();
    let normals = vertex_normals(&inp.pos, &inp.tris);
    let none = 1e3 * floor.max(1e-300);
    let raw: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|v| {
            let nv = normals[v];
            if nv == DVec3::ZERO {
                return none;
            }
            let eps = 1e-6 * floor;
            let origin = inp.pos[v] - nv * eps;
            match bvh.ray_cast(origin, -nv, f64::INFINITY) {
                Some(hit) if bvh.triangle_normal(hit.triangle).dot(nv) < 0.0 => {
                    (THIN_EDGES * (hit.t + eps)).clamp(floor, none)
                }
                _ => none,
            }
        })
        .collect();
    let adj = Adjacency::new(n, &inp.tris);
    let mut cap = raw;
    for _ in 0..2 {
        cap = (0..n)
            .map(|v| {
                let nb = adj.of(v);
                if nb.is_empty() {
                    return cap[v];
                }
                let mean = nb.iter().map(|&w| cap[w as usize]).sum::<f64>() / nb.len() as f64;
                cap[v].min(mean)
            })
            .collect();
    }
    cap
}

/// Output polygon mesh with per-vertex classes and feature edges, before relaxation.
struct Poly {
    pos: Vec<DVec3>,
    faces: Faces,
    class: Vec<u8>,
    feat: HashSet<(u32, u32)>,
}

impl Poly {
    /// The faces around each vertex, in face order.
    fn faces_of(&self) -> Vec<Vec<u32>> {
        let mut around: Vec<Vec<u32>> = vec![Vec::new(); self.pos.len()];
        for (fi, f) in self.faces.iter().enumerate() {
            for &v in f {
                around[v as usize].push(fi as u32);
            }
        }
        around
    }
}

/// One Catmull–Clark-style split: every face becomes quads around its centroid.
fn split_all(pos: &[DVec3], polys: &[Vec<u32>], class: &[u8], feat: &HashSet<(u32, u32)>) -> Poly {
    let mut out_pos = pos.to_vec();
    let mut out_class = class.to_vec();
    let mut out_feat = HashSet::new();
    let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
    let mut faces = Faces::with_capacity(polys.len() * 4, 4);
    for f in polys {
        let k = f.len();
        let c = out_pos.len() as u32;
        out_pos.push(f.iter().map(|&v| pos[v as usize]).sum::<DVec3>() / k as f64);
        out_class.push(SMOOTH);
        let mut m = Vec::with_capacity(k);
        for i in 0..k {
            let (a, b) = (f[i], f[(i + 1) % k]);
            let e = key(a, b);
            let id = *mid.entry(e).or_insert_with(|| {
                let id = out_pos.len() as u32;
                out_pos.push(0.5 * (pos[a as usize] + pos[b as usize]));
                if feat.contains(&e) {
                    out_class.push(FEATURE);
                    out_feat.insert(key(a, id));
                    out_feat.insert(key(id, b));
                } else {
                    out_class.push(SMOOTH);
                }
                id
            });
            m.push(id);
        }
        for i in 0..k {
            faces.push(&[f[i], m[i], c, m[(i + k - 1) % k]]);
        }
    }
    Poly {
        pos: out_pos,
        faces,
        class: out_class,
        feat: out_feat,
    }
}

/// Renumbers the vertices the polygons use (in index order) and drops the rest: corners merged
/// away by the valence optimisation.
fn drop_unreferenced(
    pos: &[DVec3],
    class: &[u8],
    feat: &HashSet<(u32, u32)>,
    polys: &mut [Vec<u32>],
) -> (Vec<DVec3>, Vec<u8>, HashSet<(u32, u32)>) {
    let mut new_id = vec![u32::MAX; pos.len()];
    for f in polys.iter() {
        for &v in f {
            new_id[v as usize] = 0;
        }
    }
    for (next, id) in new_id.iter_mut().filter(|id| **id == 0).enumerate() {
        *id = next as u32;
    }
    for f in polys.iter_mut() {
        for v in f.iter_mut() {
            *v = new_id[*v as usize];
        }
    }
    let keep = |v: usize| new_id[v] != u32::MAX;
    let (out_pos, out_class) = (0..pos.len())
        .filter(|&v| keep(v))
        .map(|v| (pos[v], class[v]))
        .unzip();
    let out_feat = feat
        .iter()
        .filter(|&&(a, b)| keep(a as usize) && keep(b as usize))
        .map(|&(a, b)| key(new_id[a as usize], new_id[b as usize]))
        .collect();
    (out_pos, out_class, out_feat)
}

/// Sum of the (area-weighted) Newell normals of the faces around each vertex.
fn vertex_normal_sums(pos: &[DVec3], faces: &Faces) -> Vec<DVec3> {
    let mut n = vec![DVec3::ZERO; pos.len()];
    for f in faces.iter() {
        let fnorm = newell(pos, f);
        for &v in f {
            n[v as usize] += fnorm;
        }
    }
    n
}

/// Mean over each triangle of a per-vertex value.
fn per_triangle_mean(tris: &[[u32; 3]], values: &[f64]) -> Vec<f64> {
    tris.iter()
        .map(|t| t.iter().map(|&v| values[v as usize]).sum::<f64>() / 3.0)
        .collect()
}

fn newell(pos: &[DVec3], f: &[u32]) -> DVec3 {
    let mut n = DVec3::ZERO;
    for i in 0..f.len() {
        n += pos[f[i] as usize].cross(pos[f[(i + 1) % f.len()] as usize]);
    }
    n
}

/// Tangential relaxation of a polygon mesh with projection; feature vertices slide along their
/// feature line, corners stay; moves that flip a face are undone.
fn relax_polys(poly: &mut Poly, surface: &Surface<'_>, iterations: usize) {
    let n = poly.pos.len();
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    for f in poly.faces.iter() {
        for i in 0..f.len() {
            let (a, b) = (f[i], f[(i + 1) % f.len()]);
            pairs.push((a, b));
            pairs.push((b, a));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    let mut off = vec![0usize; n + 1];
    for &(a, _) in &pairs {
        off[a as usize + 1] += 1;
    }
    for i in 0..n {
        off[i + 1] += off[i];
    }
    let nbr: Vec<u32> = pairs.iter().map(|p| p.1).collect();
    for _ in 0..iterations {
        let vn = vertex_normal_sums(&poly.pos, &poly.faces);
        let p = &poly.pos;
        let (class, feat) = (&poly.class, &poly.feat);
        let new: Vec<DVec3> = (0..n)
            .into_par_iter()
            .map(|v| {
                let nb = &nbr[off[v]..off[v + 1]];
                if nb.is_empty() || class[v] == CORNER {
                    return p[v];
                }
                let target = if class[v] == FEATURE {
                    let f: Vec<DVec3> = nb
                        .iter()
                        .filter(|&&w| feat.contains(&key(v as u32, w)))
                        .map(|&w| p[w as usize])
                        .collect();
                    if f.len() != 2 {
                        return p[v];
                    }
                    let dir = (f[1] - f[0]).normalize_or_zero();
                    p[v] + dir * dir.dot(0.5 * (f[0] + f[1]) - p[v])
                } else {
                    let c = nb.iter().map(|&w| p[w as usize]).sum::<DVec3>() / nb.len() as f64;
                    let nv = vn[v].normalize_or_zero();
                    let d = c - p[v];
                    p[v] + d - nv * nv.dot(d)
                };
                // A move that lands on a sheet facing away (across a thin rod) is not taken:
                // repeated, it folds the rod's ring flat onto one side.
                surface.project_facing(target, vn[v]).unwrap_or(p[v])
            })
            .collect();
        let old = std::mem::replace(&mut poly.pos, new);
        for _ in 0..3 {
            let mut bad = Vec::new();
            for f in poly.faces.iter() {
                let (o, m) = (newell(&old, f), newell(&poly.pos, f));
                // A quad that a move turned into a dart (a corner turning against its own
                // normal) is undone too: at a wide boundary corner, which stays where it is,
                // the smooth neighbours drift until the quad there folds, and untangling then
                // moved the corner itself (a sheet's square hole lost two of its corners).
                if m.dot(o) <= 0.1 * m.length() * o.length()
                    || is_dart(&poly.pos, f, m) && !is_dart(&old, f, o)
                {
                    bad.extend_from_slice(f);
                }
            }
            if bad.is_empty() {
                break;
            }
            for v in bad {
                poly.pos[v as usize] = old[v as usize];
            }
        }
    }
}

/// Whether quad `f` has a corner that turns against its normal `n` (not positive Jacobian).
fn is_dart(pos: &[DVec3], f: &[u32], n: DVec3) -> bool {
    let k = f.len();
    k == 4
        && (0..k).any(|i| {
            let p = pos[f[i] as usize];
            let next = pos[f[(i + 1) % k] as usize] - p;
            let prev = pos[f[(i + k - 1) % k] as usize] - p;
            next.cross(prev).dot(n) <= 0.0
        })
}

/// Area-weighted normal of the input within `r` of `c`, over the triangles facing the same
/// side as the sheet of the closest one (so the far side of a thin part does not count, nor a
/// sliver folded over).
fn surface_normal_near(surface: &Surface<'_>, c: DVec3, r: f64) -> DVec3 {
    let bvh = surface.bvh;
    let Some(hit) = bvh.closest(c) else {
        return DVec3::ZERO;
    };
    let n0 = surface.sheet_normal(hit.triangle);
    let mut n = DVec3::ZERO;
    for t in bvh.triangles_within(c, r) {
        if let Some([a, b, d]) = bvh.triangle(t) {
            let nt = (b - a).cross(d - a);
            if nt.dot(n0) > 0.0 {
                n += nt;
            }
        }
    }
    if n == DVec3::ZERO { n0 } else { n }
}

/// Faces whose normal opposes the input surface beneath them, and quads with a corner whose
/// Jacobian (the cross product of its two sides, against the surface normal or the quad's own) is not positive:
/// bow-ties and darts, which shell solvers reject and which make the mesh cross itself.
fn folded_faces(poly: &Poly, surface: &Surface<'_>) -> Vec<usize> {
    folded_among(poly, surface, (0..poly.faces.len()).collect())
}

/// The faces of `faces` (in increasing order) that [`folded_faces`] would list.
fn folded_among(poly: &Poly, surface: &Surface<'_>, faces: Vec<usize>) -> Vec<usize> {
    faces
        .into_par_iter()
        .filter(|&fi| face_folded(poly, surface, fi))
        .collect()
}

/// Cosine of the fold-over angle: two faces on one edge more than 150° apart (the conventional
/// threshold, as in Decimate and the peer benchmarks).
const FOLD_OVER_COS: f64 = -0.866_025_403_784_438_6;

/// `bad` (increasing) and every face turned more than 150° from a face across one of its edges,
/// in increasing order. The surface test of [`face_folded`] misses such a pair where a quad
/// wraps round a part thinner than itself: each face then lies on a sheet facing like it.
fn with_fold_overs(poly: &Poly, mut bad: Vec<usize>) -> Vec<usize> {
    let edges = crate::topology::edge_faces(&poly.faces);
    let normal = |f: u32| newell(&poly.pos, poly.faces.face(f as usize)).normalize_or_zero();
    let before = bad.len();
    for run in edges.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
        if let [(_, _, f), (_, _, g)] = run
            && f != g
            && normal(*f).dot(normal(*g)) < FOLD_OVER_COS
        {
            bad.push(*f as usize);
            bad.push(*g as usize);
        }
    }
    if bad.len() > before {
        bad.sort_unstable();
        bad.dedup();
    }
    bad
}

/// Area below which a face counts as squashed flat, as a share of the square of its radius
/// (a square's area is 2 r²).
const FLAT_FACE: f64 = 1e-6;

/// Whether face `fi` opposes the surface under it or has a corner whose Jacobian is not
/// positive (see [`folded_faces`]).
fn face_folded(poly: &Poly, surface: &Surface<'_>, fi: usize) -> bool {
    let f = poly.faces.face(fi);
    let c = f.iter().map(|&v| poly.pos[v as usize]).sum::<DVec3>() / f.len() as f64;
    let r = f
        .iter()
        .map(|&v| poly.pos[v as usize].distance(c))
        .fold(0.0, f64::max);
    let n = newell(&poly.pos, f);
    // A face squashed flat (all its corners on one crease line, where feature vertices slide)
    // has no normal to test: it counts as folded. Newell's vector is twice the area.
    if n.length() <= FLAT_FACE * r * r {
        return true;
    }
    let ns = surface_normal_near(surface, c, r);
    // Against the surface, and against the quad's own normal: at a crease the surface normal
    // is the mean of both sides and misses a dart there.
    n.dot(ns) <= 0.0 || is_dart(&poly.pos, f, ns) || is_dart(&poly.pos, f, n)
}

/// Input triangles turned over against all three neighbours (more than 120° from each): a
/// vertex pulled through the surface, so the triangle lies across its neighbours facing the
/// other way (Max Planck has 20, the dragon 55); output points projected onto one land inside
/// a fold.
fn flipped_triangles(mesh: &Mesh) -> Vec<usize> {
    let normal = |f: u32| newell(&mesh.positions, mesh.faces.face(f as usize)).normalize_or_zero();
    // Edges with exactly two faces turned more than 120° apart, counted per face.
    let edges = crate::topology::edge_faces(&mesh.faces);
    let mut opposed = vec![0u8; mesh.faces.len()];
    for run in edges.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
        if let [(_, _, f), (_, _, g)] = run
            && normal(*f).dot(normal(*g)) < -0.5
        {
            opposed[*f as usize] += 1;
            opposed[*g as usize] += 1;
        }
    }
    (0..mesh.faces.len()).filter(|&f| opposed[f] == 3).collect()
}

/// Puts back onto the surface the smooth vertices left farther from it than half their shortest
/// edge: projections and relaxation steps that would flip a face are undone, and the snap's
/// own pull only moves where no face folds, so in a fold a vertex can stay off the surface (on the dragon at 40k quads, one vertex 1.5 quads off, 8e-3
/// of the diagonal, the max distance, with 6.7e-4 the next). A vertex moves to its closest
/// surface point where that folds no more of its faces than before. Returns the folded faces,
/// given those of `bad` before (only faces at a moved vertex are tested again).
fn land_strays(poly: &mut Poly, surface: &Surface<'_>, bad: Vec<usize>) -> Vec<usize> {
    let bvh = surface.bvh;
    let faces_of = poly.faces_of();
    let stray: Vec<(usize, DVec3)> = (0..poly.pos.len())
        .into_par_iter()
        .filter(|&v| poly.class[v] == SMOOTH && !faces_of[v].is_empty())
        .filter_map(|v| {
            let p = poly.pos[v];
            let q = bvh.closest(p)?.point;
            (p.distance(q) > 0.5 * shortest_edge(poly, &faces_of[v], v)).then_some((v, q))
        })
        .collect();
    let mut moved = Vec::new();
    let mut refused = Vec::new();
    for (v, q) in stray {
        let folded = |poly: &Poly| {
            faces_of[v]
                .iter()
                .filter(|&&f| face_folded(poly, surface, f as usize))
                .count()
        };
        let before = folded(poly);
        let p = std::mem::replace(&mut poly.pos[v], q);
        if folded(poly) > before {
            poly.pos[v] = p;
            refused.push((v, q));
        } else {
            moved.push(v);
        }
    }
    if moved.is_empty() && refused.is_empty() {
        return bad;
    }
    let mut check: Vec<usize> = moved
        .iter()
        .flat_map(|&v| faces_of[v].iter().map(|&f| f as usize))
        .chain(bad)
        .collect();
    check.sort_unstable();
    check.dedup();
    let mut bad = folded_among(poly, surface, check);
    // A vertex whose faces stand almost on edge to the surface (a quad wrapped round a part
    // thinner than it) folds them when it lands alone: there it lands and its neighbourhood is
    // untangled, kept where that leaves no more folds and the vertex on the surface (the
    // dragon at 39.5k quads: one vertex 7.4e-3 of the diagonal off, three times the next).
    for (v, q) in refused {
        let saved = poly.pos.clone();
        poly.pos[v] = q;
        let mut changed: Vec<usize> = faces_of[v]
            .iter()
            .map(|&f| f as usize)
            .chain(bad.iter().copied())
            .collect();
        changed.sort_unstable();
        changed.dedup();
        let after = untangle(poly, surface, Some(changed));
        let p = poly.pos[v];
        let landed = bvh
            .closest(p)
            .is_some_and(|h| h.point.distance(p) <= 0.5 * shortest_edge(poly, &faces_of[v], v));
        if landed && after.len() <= bad.len() {
            bad = after;
        } else {
            poly.pos = saved;
        }
    }
    bad
}

/// Length of the shortest edge at vertex `v` (faces `around`).
fn shortest_edge(poly: &Poly, around: &[u32], v: usize) -> f64 {
    let p = poly.pos[v];
    around
        .iter()
        .flat_map(|&f| {
            let f = poly.faces.face(f as usize);
            let i = f.iter().position(|&w| w as usize == v).unwrap_or(0);
            [f[(i + 1) % f.len()], f[(i + f.len() - 1) % f.len()]]
        })
        .map(|w| poly.pos[w as usize].distance(p))
        .fold(f64::INFINITY, f64::min)
}

/// Smooths the neighbourhood of folded faces (full Laplacian, then projection) until no face
/// opposes the surface, a few rounds at most. Returns the faces still folded. `changed`, when
/// given, holds every face that may have folded since the last look, in increasing order: the
/// others are not tested again (a whole-mesh test is most of the time of a call).
fn untangle(poly: &mut Poly, surface: &Surface<'_>, changed: Option<Vec<usize>>) -> Vec<usize> {
    let n = poly.pos.len();
    let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); n];
    for f in poly.faces.iter() {
        for i in 0..f.len() {
            let (a, b) = (f[i], f[(i + 1) % f.len()]);
            nbrs[a as usize].push(b);
            nbrs[b as usize].push(a);
        }
    }
    for l in nbrs.iter_mut() {
        l.sort_unstable();
        l.dedup();
    }
    let faces_of = poly.faces_of();
    let mut bad = match changed {
        Some(faces) => folded_among(poly, surface, faces),
        None => folded_faces(poly, surface),
    };
    for round in 0..10 {
        if bad.is_empty() {
            break;
        }
        let mut verts: Vec<u32> = bad
            .iter()
            .flat_map(|&f| poly.faces.face(f).to_vec())
            .collect();
        // Widen the smoothed region in later rounds.
        for _ in 0..round / 3 {
            let extra: Vec<u32> = verts
                .iter()
                .flat_map(|&v| nbrs[v as usize].clone())
                .collect();
            verts.extend(extra);
        }
        verts.sort_unstable();
        verts.dedup();
        let moved: Vec<(u32, DVec3)> = verts
            .iter()
            .filter(|&&v| {
                // Feature vertices join in the later rounds, corners last: a fold is worse
                // than a feature point moved along the surface.
                let c = poly.class[v as usize];
                let allowed = c == SMOOTH || (c == FEATURE && round >= 3) || round >= 5;
                allowed && !nbrs[v as usize].is_empty()
            })
            .map(|&v| {
                let nb = &nbrs[v as usize];
                let c = nb.iter().map(|&w| poly.pos[w as usize]).sum::<DVec3>() / nb.len() as f64;
                // The centroid of a thin rod's ring lies on its axis: land on the sheet the
                // vertex is on (facing like the input under it), or stay.
                let p = poly.pos[v as usize];
                let facing = surface
                    .bvh
                    .closest(p)
                    .map_or(DVec3::ZERO, |h| surface.sheet_normal(h.triangle));
                (v, surface.project_facing(c, facing).unwrap_or(p))
            })
            .collect();
        // Only faces around a moved vertex can change.
        let mut recheck: Vec<usize> = moved
            .iter()
            .flat_map(|&(v, _)| faces_of[v as usize].iter().map(|&f| f as usize))
            .chain(bad.iter().copied())
            .collect();
        for (v, p) in moved {
            poly.pos[v as usize] = p;
        }
        recheck.sort_unstable();
        recheck.dedup();
        bad = folded_among(poly, surface, recheck);
    }
    bad
}

/// Removes folded quads that smoothing could not unfold (squashed quads bent over the rim of a
/// part thinner than them) by merging the corners of their short diagonal, which keeps the mesh
/// pure quad: a fold becomes a singular vertex. Only smooth corners merge, never two whose
/// quads share another edge or vertex (that would pinch the mesh), and never where a side
/// corner has three edges (it would be left with two). Returns `None` when no quad was
/// removed, else the faces that may fold now, in the new face order: those at a merged corner
/// and those of `bad` that stay.
fn collapse_folds(poly: &mut Poly, surface: &Surface<'_>, bad: &[usize]) -> Option<Vec<usize>> {
    let mut faces: Vec<Vec<u32>> = poly.faces.iter().map(<[u32]>::to_vec).collect();
    let around = poly.faces_of();
    let mut touched = vec![false; poly.pos.len()];
    let mut changed = vec![false; faces.len()];
    for &fi in bad {
        changed[fi] = true;
    }
    let mut removed = 0;
    for &fi in bad {
        let f = faces[fi].clone();
        if f.len() != 4 || f.iter().any(|&v| touched[v as usize]) {
            continue;
        }
        let d = |i: usize| poly.pos[f[i] as usize].distance(poly.pos[f[i + 2] as usize]);
        let short = if d(0) <= d(1) { 0 } else { 1 };
        // Only a squashed quad (a diagonal no longer than its mean side) goes: merging the
        // corners of a full one cuts across the part it folds over (on a coarse statue that
        // doubled the worst cloud distance).
        let side = (0..4)
            .map(|i| poly.pos[f[i] as usize].distance(poly.pos[f[(i + 1) % 4] as usize]))
            .sum::<f64>()
            / 4.0;
        let Some((a, b, c, e)) = [short, 1 - short]
            .into_iter()
            .filter(|&k| d(k) <= side)
            .find_map(|k| fold_collapse_plan(poly, &faces, &around, fi, k))
        else {
            continue;
        };
        if poly.class[a as usize] == SMOOTH {
            let mid = 0.5 * (poly.pos[a as usize] + poly.pos[b as usize]);
            let n = newell(&poly.pos, &f);
            let facing = surface
                .bvh
                .closest(mid)
                .map_or(n, |h| surface.sheet_normal(h.triangle));
            poly.pos[a as usize] = surface.project_facing(mid, facing).unwrap_or(mid);
        }
        for &g in &around[b as usize] {
            for x in faces[g as usize].iter_mut() {
                if *x == b {
                    *x = a;
                }
            }
        }
        for &g in around[a as usize].iter().chain(&around[b as usize]) {
            changed[g as usize] = true;
        }
        faces[fi].clear();
        for v in [a, b, c, e] {
            touched[v as usize] = true;
        }
        removed += 1;
    }
    if removed == 0 {
        return None;
    }
    // Faces keep their order; the ones that may fold get their new indices.
    let mut recheck = Vec::new();
    let mut next = 0;
    for (f, &c) in faces.iter().zip(&changed) {
        if !f.is_empty() {
            if c {
                recheck.push(next);
            }
            next += 1;
        }
    }
    faces.retain(|f| !f.is_empty());
    let (pos, class, feat) = drop_unreferenced(&poly.pos, &poly.class, &poly.feat, &mut faces);
    let mut flat = Faces::with_capacity(faces.len(), 4);
    for f in &faces {
        flat.push(f);
    }
    *poly = Poly {
        pos,
        faces: flat,
        class,
        feat,
    };
    Some(recheck)
}

/// The merge of the corners of diagonal `k` (0: corners 0 and 2; 1: corners 1 and 3) of quad `fi`
/// for [`collapse_folds`]: `(kept, removed, side, side)`, or `None` where it would pinch the
/// mesh, leave a two-edged vertex or merge two feature vertices. A smooth corner merges into
/// the other; a feature or corner vertex stays where it is (the crease keeps its line).
fn fold_collapse_plan(
    poly: &Poly,
    faces: &[Vec<u32>],
    around: &[Vec<u32>],
    fi: usize,
    k: usize,
) -> Option<(u32, u32, u32, u32)> {
    let f = &faces[fi];
    let (a, b, c, e) = (f[k], f[k + 2], f[k + 1], f[(k + 3) % 4]);
    let (a, b) = match (
        poly.class[a as usize] == SMOOTH,
        poly.class[b as usize] == SMOOTH,
    ) {
        (true, _) => (b, a),
        (false, true) => (a, b),
        (false, false) => return None,
    };
    // Neighbours of a and b (through faces other than f) must not meet.
    let ring = |v: u32| -> Vec<u32> {
        let mut r: Vec<u32> = around[v as usize]
            .iter()
            .filter(|&&g| g as usize != fi)
            .flat_map(|&g| faces[g as usize].iter().copied())
            .filter(|&w| w != v)
            .collect();
        r.sort_unstable();
        r.dedup();
        r
    };
    let (ra, rb) = (ring(a), ring(b));
    let shared: Vec<u32> = ra.iter().copied().filter(|w| rb.contains(w)).collect();
    if shared.iter().any(|&w| w != c && w != e) || shared.contains(&a) {
        return None;
    }
    let edges = |v: u32| {
        let mut r: Vec<u32> = around[v as usize]
            .iter()
            .flat_map(|&g| {
                let g = &faces[g as usize];
                let i = g.iter().position(|&x| x == v).unwrap_or(0);
                [g[(i + 1) % g.len()], g[(i + g.len() - 1) % g.len()]]
            })
            .collect();
        r.sort_unstable();
        r.dedup();
        r.len()
    };
    (edges(c) > 3 && edges(e) > 3).then_some((a, b, c, e))
}

/// Orientation field on the alive part of the working mesh, indexed like its vertices. It is
/// computed on the compacted mesh: after the first collapse most of the working arrays are dead
/// input vertices, and sweeping them every iteration cost as much as the field itself.
fn work_field(work: &WorkMesh, opts: &QuadRemeshOptions) -> (Vec<DVec3>, Vec<DVec3>) {
    let (c, map) = work.compact_map();
    let alive: Vec<f64> = work
        .size
        .iter()
        .zip(&work.vert_alive)
        .filter(|(_, a)| **a)
        .map(|(s, _)| *s)
        .collect();
    let h = alive.iter().sum::<f64>() / alive.len().max(1) as f64;
    let f = compact_field(&c, h, opts.smoothing_iterations.min(10), true);
    let mut dir = vec![DVec3::ZERO; work.pos.len()];
    let mut normal = vec![DVec3::ZERO; work.pos.len()];
    for (v, &m) in map.iter().enumerate() {
        if m != u32::MAX {
            dir[v] = f.dir[m as usize];
            normal[v] = f.normal[m as usize];
        }
    }
    (dir, normal)
}

/// Further layouts tried when one leaves a handful of folded faces (at most
/// [`FOLD_RETRY_MAX`]): folds that untangling and collapses cannot undo depend on where the
/// singular vertices fall. First the working mesh is smoothed once more and laid out again
/// (the 1 M-triangle statue at 100k quads: one fold, none after one retry); then, on a small
/// working mesh from a small input only ([`SMALL_WORK`], [`SMALL_INPUT`]), whole runs with the
/// next seeds follow, whose calibration takes other
/// paths (the statue graph's quad decimation: two folds after both smoothed layouts, none with
/// seeds 1 to 5). The layout with fewest folds is kept. Tens of folds come from parts
/// thinner than the quads and stay whatever the layout; retrying them tripled the time, so
/// they are not retried. (Whole runs first, without the smoothed layouts, took the dragon at
/// 39.5k quads from 8.9 to 5.8 s but the armadillo at 40k without creases from 3.9 to 8.6 s.)
pub const FOLD_RETRIES: usize = 2;

/// The field's turn for `seed`, radians: a quarter degree a unit, modulo 90°.
fn seed_angle(seed: u64) -> f64 {
    (seed % 360) as f64 * std::f64::consts::PI / 720.0
}

/// Working meshes under this many vertices are small: their calibration rounds and whole
/// runs are cheap.
pub const SMALL_WORK: usize = 20_000;

/// Inputs under this many triangles are small: their preparation (the distance tree, the
/// thickness caps) is cheap enough to repeat in a whole run.
pub const SMALL_INPUT: usize = 100_000;

/// Most folded faces for which [`FOLD_RETRIES`] applies.
pub const FOLD_RETRY_MAX: usize = 8;

/// Remeshes `mesh` into a (pure or dominant) quad mesh; see the module docs. The input is
/// first brought to canonical vertex and face order, so the output does not depend on the
/// order of the input's vertices, faces or face corners (before, shuffling fertility's
/// vertices and faces gave 9,970 faces instead of 10,050 and another layout).
pub fn quad_remesh(
    mesh: &Mesh,
    opts: &QuadRemeshOptions,
) -> Result<(Mesh, QuadRemeshReport), QuadRemeshError> {
    remesh(&crate::topology::canonicalize(mesh).mesh, opts)
}

/// [`quad_remesh`] of a mesh in canonical order.
fn remesh(
    mesh: &Mesh,
    opts: &QuadRemeshOptions,
) -> Result<(Mesh, QuadRemeshReport), QuadRemeshError> {
    if opts.subdivisions == 0 {
        let chosen = QuadRemeshOptions {
            subdivisions: auto_subdivisions(opts),
            ..opts.clone()
        };
        return remesh(mesh, &chosen);
    }
    let mut best = quad_remesh_once(mesh, opts)?;
    // Folds left on a small working mesh: whole runs again with the field turned by the next
    // seeds, which take other calibration paths and so other working meshes (smoothing the
    // same one again did not clear the statue graph's quad decimation; seeds 1 to 5 all did).
    // Small working meshes of small inputs only, where a whole run is cheap.
    let mut runs = 0;
    let mut tries = best.1.fold_retries;
    while (1..=FOLD_RETRY_MAX).contains(&best.1.folded_faces)
        && best.1.working_triangles < 2 * SMALL_WORK
        && mesh.faces.indices().len() < 3 * SMALL_INPUT
        && runs < FOLD_RETRIES
    {
        runs += 1;
        let turned = QuadRemeshOptions {
            seed: opts.seed.wrapping_add(runs as u64),
            ..opts.clone()
        };
        let next = quad_remesh_once(mesh, &turned)?;
        tries += 1 + next.1.fold_retries;
        // Fewer folds, at a count no further from the target (or within the tolerance).
        let off = |r: &QuadRemeshReport| (r.faces as f64 / opts.target_faces as f64 - 1.0).abs();
        if next.1.folded_faces < best.1.folded_faces
            && off(&next.1) <= off(&best.1).max(FACE_COUNT_TOLERANCE)
        {
            best = next;
        }
    }
    best.1.fold_retries = tries;
    Ok(best)
}

/// Layout triangles that the automatic choice of splits keeps at least: two splits from about
/// 33k faces, three from about 131k. Measured: at 1.2k layout triangles (the peer bench's 40k
/// quads with three splits) the dragon's thin parts folded (154 faces) and Max Planck came out
/// 1.8× farther off than with two; at 3k (the 1M-triangle statue at 100k quads, three splits)
/// the max distance was 1.2× Instant Meshes' (1.00e-3 against 8.23e-4 of the diagonal; 6.09e-4
/// with two); at 4.9k (40k quads, two splits) all five bench scans stay closer than Instant
/// Meshes with a higher valence-4 share.
pub const MIN_LAYOUT_TRIANGLES: f64 = 4000.0;

/// The splits [`QuadRemeshOptions::subdivisions`] 0 stands for: the most whose layout keeps
/// [`MIN_LAYOUT_TRIANGLES`]. (Trying one split fewer where the layout left folds was measured
/// too: on the dragon and Max Planck at 40k quads it doubled the time and kept the folds.)
pub fn auto_subdivisions(opts: &QuadRemeshOptions) -> u32 {
    let target = opts.target_faces as f64;
    let mut levels = 1;
    while opts.pure_quad
        && levels < MAX_SUBDIVISIONS
        && layout_triangles(target, levels + 1) >= MIN_LAYOUT_TRIANGLES
    {
        levels += 1;
    }
    levels
}

/// Working triangles of a pure quad layout for `target` faces after `levels` splits: about
/// half a triangle per quad of the paired layout, which each split multiplies by 4.
fn layout_triangles(target: f64, levels: u32) -> f64 {
    target * (1.0 / (2.05 * 4f64.powi(levels as i32 - 1)))
}

/// One run of [`quad_remesh`] (with its own retried layouts).
fn quad_remesh_once(
    mesh: &Mesh,
    opts: &QuadRemeshOptions,
) -> Result<(Mesh, QuadRemeshReport), QuadRemeshError> {
    const MIN_TARGET: usize = 6;
    if opts.target_faces < MIN_TARGET {
        return Err(QuadRemeshError::TargetTooSmall {
            target: opts.target_faces,
            min: MIN_TARGET,
        });
    }
    let t0 = Instant::now();
    let mut times = PhaseTimes::default();
    mesh.validate()?;
    let inp = triangulate(mesh);
    if inp.tris.is_empty() {
        return Err(QuadRemeshError::Empty);
    }
    let tri_mesh = Mesh::from_triangles(inp.pos.clone(), &inp.tris);
    let stats = mesh_stats(&tri_mesh)?;
    if stats.non_manifold_edges > 0 {
        return Err(QuadRemeshError::NonManifoldEdges {
            count: stats.non_manifold_edges,
        });
    }
    if stats.non_manifold_vertices > 0 {
        return Err(QuadRemeshError::NonManifoldVertices {
            count: stats.non_manifold_vertices,
        });
    }
    if !stats.is_consistently_oriented {
        return Err(QuadRemeshError::InconsistentOrientation);
    }
    if stats.area.is_nan() || stats.area <= 0.0 {
        return Err(QuadRemeshError::ZeroArea);
    }
    let target = opts.target_faces as f64;
    // Working triangles: pure quad, see `layout_triangles`; quad dominant ≈ 2 per output face
    // (plus the unpaired ones).
    let levels = opts.subdivisions.clamp(1, MAX_SUBDIVISIONS);
    let n_work = if opts.pure_quad {
        layout_triangles(target, levels)
    } else {
        target * 1.98
    }
    .max(4.0);
    // Square lattice: two triangles per square of side L; equilateral: √3/4 L² per triangle.
    let base = if opts.lattice_remesh {
        (2.0 * stats.area / n_work).sqrt()
    } else {
        (4.0 * stats.area / (3f64.sqrt() * n_work)).sqrt()
    };
    let (feat, boundary) = features(&inp, opts.crease_angle_deg, base);
    let feature_edges = feat.len();
    let mut on_feature = vec![false; inp.pos.len()];
    for &(a, b) in &feat {
        on_feature[a as usize] = true;
        on_feature[b as usize] = true;
    }
    // The surface that points are projected onto and thickness rays hit leaves out input
    // triangles turned over against all their neighbours (collapsed to a point, so triangle
    // ids stay): on Max Planck at 40k quads, quads projected onto one folded there, two onto
    // the same spot, and the fold stayed through eight retries.
    let flipped = flipped_triangles(&tri_mesh);
    let bvh = if flipped.is_empty() {
        TriangleBvh::new(&tri_mesh)
    } else {
        let mut tris = inp.tris.clone();
        for &t in &flipped {
            tris[t] = [tris[t][0]; 3];
        }
        TriangleBvh::new(&Mesh::from_triangles(inp.pos.clone(), &tris))
    };
    let sheet = work::sheet_normals(&inp.pos, &inp.tris);
    let cap = thickness_caps(&inp, &bvh, THIN_FLOOR * base);
    let sizes: Vec<f64> = vertex_sizes(&inp, base, opts.adaptive)
        .iter()
        .zip(&cap)
        .map(|(s, c)| s.min(*c))
        .collect();
    let tri_cap = per_triangle_mean(&inp.tris, &cap);
    let mut tri_size = per_triangle_mean(&inp.tris, &sizes);
    let corner_cos = (opts.crease_angle_deg.min(179.0)).to_radians().cos();
    let mut work = WorkMesh::new(
        inp.pos.clone(),
        inp.tris.clone(),
        feat,
        boundary,
        sizes,
        corner_cos,
    );
    times.prepare = t0.elapsed().as_secs_f64();

    let mut rounds = 0;
    // Calibration: the log of the size scale applied so far, and the last (log scale, log off).
    let mut scale_log = 0.0f64;
    let mut last: Option<(f64, f64)> = None;
    // The bracket: the largest log scale seen to give too many faces, the smallest seen to
    // give too few.
    let (mut too_many, mut too_few): (Option<f64>, Option<f64>) = (None, None);
    // Vertices to add (remove, when negative) to the working mesh in the next round.
    let mut adjust: i64 = 0;
    // Rounds on a small working mesh are cheap and its count scatters by a few faces a
    // round (pairing, valence collapses), so it gets more tries at the tolerance.
    const MAX_ROUNDS: usize = 6;
    const MAX_ROUNDS_SMALL: usize = 16;
    let mut best: Option<Round> = None;
    let result = loop {
        rounds += 1;
        let t1 = Instant::now();
        {
            let surface = Surface {
                bvh: &bvh,
                tri_size: &tri_size,
                sheet: &sheet,
            };
            if rounds == 1 {
                work.split_long(4.0 / 3.0, 16);
                work.collapse_short(0.8, 4.0 / 3.0);
            }
            let iters = if rounds == 1 {
                opts.remesh_iterations
            } else {
                opts.remesh_iterations.div_ceil(2)
            };
            // Near the target the count is set directly and the remesh only evens the
            // vertices out: its split and collapse would undo the adjustment.
            if adjust != 0 {
                work.adjust_count(adjust, 4.0 / 3.0);
            }
            for _ in 0..iters {
                if opts.lattice_remesh {
                    let (dir, normal) = work_field(&work, opts);
                    work.set_field(dir, normal);
                }
                if adjust == 0 {
                    work.split_long(4.0 / 3.0, 1);
                    work.collapse_short(0.8, 4.0 / 3.0);
                }
                work.flip_valence();
                work.relax(&surface);
            }
        }
        times.remesh += t1.elapsed().as_secs_f64();
        let t2 = Instant::now();
        let (c, base_field) = compact_with_field(&work, opts.smoothing_iterations);
        times.field += t2.elapsed().as_secs_f64();
        let work_vertices = c.pos.len() as f64;
        let t3 = Instant::now();
        let (pos, polys) = layout(&c, &base_field, seed_angle(opts.seed), opts.valence_passes);
        let (predicted, t) = predicted_faces(&polys, opts.pure_quad, levels);
        times.extract += t3.elapsed().as_secs_f64();
        let off = predicted / target;
        if best
            .as_ref()
            .is_none_or(|b| (off - 1.0).abs() < (b.off - 1.0).abs())
        {
            best = Some(Round {
                off,
                mesh: c,
                pos,
                polys,
                unpaired: t,
            });
        }
        if (off - 1.0).abs() <= FACE_COUNT_TOLERANCE * 0.8
            || rounds >= MAX_ROUNDS && work_vertices as usize > SMALL_WORK
            || rounds >= MAX_ROUNDS_SMALL
        {
            break best.take();
        }
        // The count is about proportional to the working vertices; near the target they are
        // added or removed directly (the sizes follow below, so a later full round agrees).
        let direct = if (work_vertices as usize) < TINY_WORK {
            TINY_DIRECT_RANGE
        } else if too_many.is_some() && too_few.is_some() {
            BRACKETED_DIRECT_RANGE
        } else {
            DIRECT_COUNT_RANGE
        };
        adjust = if (off - 1.0).abs() < direct {
            (work_vertices * (1.0 / off - 1.0)).round() as i64
        } else {
            0
        };
        // Count ∝ size⁻² where nothing is capped; capped thin parts respond less, so while the
        // count is far off, the measured response (a secant in log–log) sets the step. Near the
        // target the count's own scatter (a few per cent) would make the secant wander.
        let slope = match last {
            Some((log_scale, log_off))
                if (scale_log - log_scale).abs() > 1e-9 && off.ln().abs() > 0.05 =>
            {
                ((off.ln() - log_off) / (scale_log - log_scale)).clamp(-2.0, -0.5)
            }
            _ => -2.0,
        };
        last = Some((scale_log, off.ln()));
        if off > 1.0 {
            too_many = Some(too_many.map_or(scale_log, |l: f64| l.max(scale_log)));
        } else if off < 1.0 {
            too_few = Some(too_few.map_or(scale_log, |h: f64| h.min(scale_log)));
        }
        let mut next = scale_log + (-off.ln() / slope).exp().clamp(0.5, 2.0).ln();
        // A safeguarded secant: once scales on both sides are known, the step stays inside
        // them, and bisects where it would land near an end or outside. A working mesh of a
        // few dozen vertices (a coarse two-split layout) answers a size change by chance, and
        // the bare secant swung between half and twice the target there.
        if let (Some(l), Some(h)) = (too_many, too_few)
            && l < h
        {
            let margin = 0.1 * (h - l);
            if next <= l + margin || next >= h - margin {
                next = 0.5 * (l + h);
            }
        }
        let ratio = (next - scale_log).exp();
        scale_log = next;
        for s in work.size.iter_mut() {
            *s *= ratio;
        }
        // Thin parts keep their cap whatever the calibration does to the rest.
        for (s, c) in tri_size.iter_mut().zip(&tri_cap) {
            *s = (*s * ratio).min(*c);
        }
    };
    let Some(Round {
        mesh: c,
        pos,
        polys,
        mut unpaired,
        off,
    }) = result
    else {
        unreachable!("the last round is always kept")
    };
    // Thin parts hold their working edge whatever the calibration does, and every split makes
    // four quads of each: when they push a coarser layout past the target, one split fewer
    // meets it.
    if levels > 1 && off > 1.0 + 2.0 * FACE_COUNT_TOLERANCE {
        let fewer = QuadRemeshOptions {
            subdivisions: levels - 1,
            ..opts.clone()
        };
        return remesh(mesh, &fewer);
    }
    let surface = Surface {
        bvh: &bvh,
        tri_size: &tri_size,
        sheet: &sheet,
    };
    let mut extract =
        |c: &work::Compact, pos: Vec<DVec3>, mut polys: Vec<Vec<u32>>| -> (Poly, Vec<usize>) {
            let t3 = Instant::now();
            let (pos, class, feat) = drop_unreferenced(&pos, &c.class, &c.feat, &mut polys);
            let mut poly = if opts.pure_quad {
                let mut poly = split_all(&pos, &polys, &class, &feat);
                // Further splits start from the projected, lightly relaxed level before.
                for _ in 1..levels {
                    project_split(&mut poly, &surface);
                    relax_polys(&mut poly, &surface, 1);
                    let faces: Vec<Vec<u32>> = poly.faces.iter().map(|f| f.to_vec()).collect();
                    poly = split_all(&poly.pos, &faces, &poly.class, &poly.feat);
                }
                poly
            } else {
                let mut faces = Faces::with_capacity(polys.len(), 4);
                for f in &polys {
                    faces.push(f);
                }
                Poly {
                    pos,
                    faces,
                    class,
                    feat,
                }
            };
            times.extract += t3.elapsed().as_secs_f64();
            let t4 = Instant::now();
            // Project the split points first, then relax. Each point goes to the sheet that faces like
            // its faces: the centre of a coarse quad wrapped around a thin rod lies near the axis, and
            // the plain closest point could be on the far side (the ring then folds flat); such a point
            // stays where it is and the relaxation brings it to the surface.
            project_split(&mut poly, &surface);
            relax_polys(&mut poly, &surface, opts.relax_iterations);
            // Folds that smoothing cannot undo are collapsed away, and the rest smoothed again.
            let untangled = untangle(&mut poly, &surface, None);
            let mut bad = with_fold_overs(&poly, untangled);
            for _ in 0..8 {
                if bad.is_empty() {
                    break;
                }
                let Some(changed) = collapse_folds(&mut poly, &surface, &bad) else {
                    break;
                };
                let untangled = untangle(&mut poly, &surface, Some(changed));
                bad = with_fold_overs(&poly, untangled);
            }
            times.relax += t4.elapsed().as_secs_f64();
            (poly, bad)
        };
    let (mut poly, mut bad) = extract(&c, pos, polys);
    // A handful of folds: the working mesh is smoothed once more and laid out again (see
    // FOLD_RETRIES), keeping a count no further from the target.
    let mut fold_retries = 0;
    if bad.len() <= FOLD_RETRY_MAX {
        while !bad.is_empty() && fold_retries < FOLD_RETRIES {
            fold_retries += 1;
            work.flip_valence();
            work.relax(&surface);
            let (c2, f2) = compact_with_field(&work, opts.smoothing_iterations);
            let (pos, polys) = layout(&c2, &f2, seed_angle(opts.seed), opts.valence_passes);
            let (predicted, t) = predicted_faces(&polys, opts.pure_quad, levels);
            let off2 = predicted / target;
            if (off2 - 1.0).abs() > (off - 1.0).abs().max(FACE_COUNT_TOLERANCE) {
                continue;
            }
            let (p2, b2) = extract(&c2, pos, polys);
            if b2.len() < bad.len() {
                (poly, bad, unpaired) = (p2, b2, t);
            }
        }
    }
    // Tips and rims thinner than a quad that the faces cut off get a vertex (on the layout
    // kept only: the snap is the costliest step of an extraction, and it folds nothing).
    let t6 = Instant::now();
    let snapped = snap::snap_missed(&mut poly, &inp.pos, &inp.tris, &on_feature, &surface);
    let landed = land_strays(&mut poly, &surface, bad);
    bad = with_fold_overs(&poly, landed);
    times.relax += t6.elapsed().as_secs_f64();
    let out = Mesh {
        origin: mesh.origin,
        positions: poly.pos,
        faces: poly.faces,
        ..Default::default()
    };
    let t5 = Instant::now();
    let (crossing, _) = crate::topology::intersecting_faces(&out);
    times.relax += t5.elapsed().as_secs_f64();
    let mut report = summarize(&out, feature_edges, &c, unpaired, rounds, opts, times);
    report.folded_faces = bad.len();
    report.fold_retries = fold_retries;
    report.snapped_vertices = snapped;
    report.self_intersecting_faces = crossing.len();
    Ok((out, report))
}

/// The alive part of the working mesh, compacted, and its orientation field (unturned).
fn compact_with_field(
    work: &WorkMesh,
    smoothing_iterations: usize,
) -> (work::Compact, field::OrientationField) {
    let c = work.compact();
    let h = c.size.iter().sum::<f64>() / c.size.len().max(1) as f64;
    let fld = compact_field(&c, h, smoothing_iterations, false);
    (c, fld)
}

/// The orientation field of a compacted working mesh at mean edge length `h`, smoothed coarse
/// to fine when `hierarchy` (see [`field::orientation_field`]). The remesh's field uses the
/// hierarchy and the pairing's does not. On the 1M-triangle statue at 100k quads, the
/// hierarchy on the remesh's field took the singular vertices from 824 to 794 and the max
/// distance from 7.20e-4 to 5.36e-4 of the diagonal (Instant Meshes: 6.60e-4). On the
/// pairing's field as well, the statue came out with 759, but the armadillo without creases
/// ended farther than Instant Meshes (2.33e-3 against 2.19e-3) and two scans kept a fold.
fn compact_field(
    c: &work::Compact,
    h: f64,
    iterations: usize,
    hierarchy: bool,
) -> field::OrientationField {
    let adj = Adjacency::new(c.pos.len(), &c.tris);
    orientation_field(
        &c.pos, &c.tris, &c.class, &c.feat, &adj, h, iterations, 1.0, hierarchy,
    )
}

/// Output faces a layout will give after `levels` splits (pure quad: a quad makes 4, a
/// triangle 3, and each further split multiplies by 4), and its polygons that are not quads.
fn predicted_faces(polys: &[Vec<u32>], pure_quad: bool, levels: u32) -> (f64, usize) {
    let q = polys.iter().filter(|f| f.len() == 4).count();
    let t = polys.len() - q;
    let n = if pure_quad {
        (4 * q + 3 * t) * 4usize.pow(levels - 1)
    } else {
        q + t
    };
    (n as f64, t)
}

/// The quad-dominant layout of the working mesh `c`: the field turned by `ang` radians,
/// triangles paired along it, valences improved. Emptied polygons are dropped.
fn layout(
    c: &work::Compact,
    base: &field::OrientationField,
    ang: f64,
    valence_passes: usize,
) -> (Vec<DVec3>, Vec<Vec<u32>>) {
    let turned;
    let fld = if ang == 0.0 {
        base
    } else {
        turned = field::OrientationField {
            dir: base
                .dir
                .iter()
                .zip(&base.normal)
                .map(|(d, n)| (*d * ang.cos() + n.cross(*d) * ang.sin()).normalize_or_zero())
                .collect(),
            normal: base.normal.clone(),
        };
        &turned
    };
    let paired = pairing::pair_triangles(&c.pos, &c.tris, &c.feat, fld);
    let mut polys: Vec<Vec<u32>> = paired
        .quads
        .iter()
        .map(|q| q.to_vec())
        .chain(paired.tris.iter().map(|t| t.to_vec()))
        .collect();
    let mut pos = c.pos.clone();
    optimize::improve_valence(&mut pos, &mut polys, &c.feat, &c.class, valence_passes);
    polys.retain(|f| !f.is_empty());
    (pos, polys)
}

/// Projects split points onto the input, each to the sheet that faces like its faces; a point
/// whose move would flip a face stays.
fn project_split(poly: &mut Poly, surface: &Surface<'_>) {
    let normals = vertex_normal_sums(&poly.pos, &poly.faces);
    let projected: Vec<DVec3> = poly
        .pos
        .par_iter()
        .zip(&normals)
        .map(|(&p, &n)| surface.project_facing(p, n).unwrap_or(p))
        .collect();
    let before = std::mem::replace(&mut poly.pos, projected);
    let flipped: Vec<u32> = poly
        .faces
        .iter()
        .filter(|f| {
            let (o, m) = (newell(&before, f), newell(&poly.pos, f));
            m.dot(o) <= 0.1 * m.length() * o.length()
        })
        .flat_map(|f| f.to_vec())
        .collect();
    for v in flipped {
        poly.pos[v as usize] = before[v as usize];
    }
}

fn summarize(
    out: &Mesh,
    feature_edges: usize,
    c: &work::Compact,
    unpaired: usize,
    rounds: usize,
    opts: &QuadRemeshOptions,
    times: PhaseTimes,
) -> QuadRemeshReport {
    let (mut quads, mut triangles, mut other) = (0, 0, 0);
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(out.faces.indices().len());
    for f in out.faces.iter() {
        match f.len() {
            3 => triangles += 1,
            4 => quads += 1,
            _ => other += 1,
        }
        for i in 0..f.len() {
            edges.push(key(f[i], f[(i + 1) % f.len()]));
        }
    }
    edges.sort_unstable();
    let n = out.positions.len();
    let mut valence = vec![0usize; n];
    let mut on_boundary = vec![false; n];
    let mut boundary_edges = 0;
    let mut i = 0;
    while i < edges.len() {
        let mut j = i;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        let (a, b) = edges[i];
        valence[a as usize] += 1;
        valence[b as usize] += 1;
        if j - i == 1 {
            boundary_edges += 1;
            on_boundary[a as usize] = true;
            on_boundary[b as usize] = true;
        }
        i = j;
    }
    let interior: Vec<usize> = (0..n)
        .filter(|&v| valence[v] > 0 && !on_boundary[v])
        .collect();
    let regular = interior.iter().filter(|&&v| valence[v] == 4).count();
    let faces = out.faces.len();
    QuadRemeshReport {
        faces,
        quads,
        triangles,
        other_polygons: other,
        quad_share: quads as f64 / faces.max(1) as f64,
        valence4_share: regular as f64 / interior.len().max(1) as f64,
        singularities: interior.len() - regular,
        boundary_edges,
        feature_edges,
        working_triangles: c.tris.len(),
        unpaired_triangles: unpaired,
        calibration_rounds: rounds,
        method: if opts.pure_quad {
            Method::PairedSplit
        } else {
            Method::Paired
        },
        subdivisions: if opts.pure_quad {
            opts.subdivisions.clamp(1, MAX_SUBDIVISIONS)
        } else {
            0
        },
        folded_faces: 0,
        fold_retries: 0,
        snapped_vertices: 0,
        self_intersecting_faces: 0,
        times,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two quads on one edge: the second hinged about it by `angle` degrees from flat.
    fn hinge(angle: f64) -> Poly {
        let a = angle.to_radians();
        let pos = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(1.0 + a.cos(), 0.0, a.sin()),
            DVec3::new(1.0 + a.cos(), 1.0, a.sin()),
        ];
        let mut faces = Faces::with_capacity(2, 4);
        faces.push(&[0, 1, 2, 3]);
        faces.push(&[1, 4, 5, 2]);
        Poly {
            pos,
            class: vec![SMOOTH; 6],
            feat: HashSet::new(),
            faces,
        }
    }

    /// Faces on one edge more than 150° apart are folds, whichever way each faces; a sharp
    /// crease of 140° is not. The list stays in increasing order with what it had.
    #[test]
    fn a_quad_folded_back_over_its_neighbour_is_a_fold() {
        assert_eq!(
            with_fold_overs(&hinge(0.0), Vec::new()),
            Vec::<usize>::new()
        );
        assert_eq!(
            with_fold_overs(&hinge(140.0), Vec::new()),
            Vec::<usize>::new()
        );
        assert_eq!(with_fold_overs(&hinge(160.0), Vec::new()), vec![0, 1]);
        assert_eq!(with_fold_overs(&hinge(-170.0), vec![1]), vec![0, 1]);
    }

    #[test]
    fn a_triangle_turned_over_all_its_neighbours_is_flipped() {
        // A flat triangle whose three neighbours' far corners lie inside it: the neighbours
        // cover it facing down, it faces up. With the far corners outside, nothing is flipped.
        let tris = vec![[0, 1, 2], [1, 0, 3], [2, 1, 4], [0, 2, 5]];
        let corners = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(4.0, 0.0, 0.0),
            DVec3::new(0.0, 4.0, 0.0),
        ];
        let centre = (corners[0] + corners[1] + corners[2]) / 3.0;
        let mids = [
            0.5 * (corners[0] + corners[1]),
            0.5 * (corners[1] + corners[2]),
            0.5 * (corners[2] + corners[0]),
        ];
        let with = |outside: f64| {
            let mut pos = corners.to_vec();
            pos.extend(mids.iter().map(|&m| m + outside * (m - centre)));
            pos
        };
        let flipped = |outside| flipped_triangles(&Mesh::from_triangles(with(outside), &tris));
        assert_eq!(flipped(-0.5), vec![0]);
        assert!(flipped(0.5).is_empty());
    }

    /// A roof of 20 segments along a ridge, straight or zigzagging by `zig` a step between
    /// straight eaves: slopes of about 56°, so every ridge edge is a crease.
    fn roof(zig: f64) -> (Input, Vec<(u32, u32)>) {
        let (segments, w, k) = (20u32, 10.0, 1.5);
        let mut pos = Vec::new();
        for j in 0..=segments {
            let x = if j % 2 == 1 { zig } else { -zig };
            let y = j as f64;
            pos.extend([
                DVec3::new(-w, y, -w * k),
                DVec3::new(x, y, 0.0),
                DVec3::new(w, y, -w * k),
            ]);
        }
        let (l, p, r) = (|j: u32| 3 * j, |j: u32| 3 * j + 1, |j: u32| 3 * j + 2);
        let mut tris = Vec::new();
        let mut ridge = Vec::new();
        for j in 0..segments {
            tris.extend([
                [l(j), p(j + 1), l(j + 1)],
                [l(j), p(j), p(j + 1)],
                [p(j), r(j + 1), p(j + 1)],
                [p(j), r(j), r(j + 1)],
            ]);
            ridge.push(key(p(j), p(j + 1)));
        }
        (Input { pos, tris }, ridge)
    }

    #[test]
    fn a_straight_crease_is_kept_and_a_zigzag_one_is_noise() {
        // Working edges of 4 steps: the straight ridge is 5 of them long with 2 ends; the
        // zigzag one turns 62° at each of its 21 vertices, more corners than working edges.
        let (straight, ridge) = roof(0.0);
        let (feat, _) = features(&straight, 45.0, 4.0);
        assert!(
            ridge.iter().all(|e| feat.contains(e)),
            "straight ridge kept"
        );
        let (zigzag, ridge) = roof(0.3);
        let (feat, _) = features(&zigzag, 45.0, 4.0);
        assert!(
            ridge.iter().all(|e| !feat.contains(e)),
            "zigzag ridge dropped"
        );
        // The same zigzag at a working edge of one step is a line: 1.17 edges a corner.
        let (feat, _) = features(&zigzag, 45.0, 1.0);
        assert!(
            ridge.iter().all(|e| feat.contains(e)),
            "zigzag ridge at a fine scale kept"
        );
    }
}
