//! Quad mesh to NURBS: per-face bicubic patches from the Catmull–Clark limit surface, and regular regions merged into large fitted B-spline patches.
//!
//! Entry point: [`to_nurbs`] with [`ToNurbsOptions`]. Two modes:
//! - [`ToNurbsMode::PerFace`]: one bicubic Bézier patch per quad ([`per_face`]), exact on regular parts of the
//!   Catmull–Clark limit surface, ACC geometry patches around extraordinary vertices, shared boundary curves
//!   identical between neighbours;
//! - [`ToNurbsMode::Patches`]: the quad layout is cut along the grid lines traced from its singularities into
//!   rectangular regions ([`layout`]; sharp creases are region boundaries too), and each region's mesh (its
//!   vertices, edge midpoints and quad centres) is fitted by one bicubic B-spline surface to the tolerance
//!   ([`patches`], [`watertight`]).
//!
//! Every result carries a [`ToNurbsReport`]: surface and control point counts, deviations between the surfaces
//! and the mesh in both directions ([`deviation`]), and timings. Surfaces are in the mesh's local frame
//! (absolute = `origin + local`).

pub mod deviation;
pub mod layout;
pub mod patches;
pub mod per_face;
pub mod shapes;
pub mod subdivide;
pub mod topology;
pub mod watertight;

use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_nurbs::{NurbsError, NurbsSurface};
use std::time::Instant;
use topology::QuadTopology;

pub use deviation::surfaces_to_mesh;

/// How quads become surfaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ToNurbsMode {
    /// One bicubic patch per quad from the Catmull–Clark limit surface.
    PerFace,
    /// Rectangular regions of the quad layout, each fitted by one B-spline surface to the tolerance. Default.
    #[default]
    Patches,
}

/// Options of [`to_nurbs`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToNurbsOptions {
    /// Conversion mode. Default [`ToNurbsMode::Patches`].
    pub mode: ToNurbsMode,
    /// Patches mode: largest deviation of a fitted surface from the region's mesh (its vertices, edge midpoints
    /// and quad centres), metres; where the mesh's own faceting exceeds it, the fit is the least-squares
    /// compromise between corners and faces (neighbours share their boundary curves exactly, so there is no gap
    /// to budget for). Default 0.001 (1 mm); range: finite, > 0.
    pub tolerance: f64,
    /// Patches mode: merge neighbouring rectangles that share a whole side into one when the result is still a
    /// rectangle. Default true.
    pub merge: bool,
    /// Measure deviations between surfaces and mesh (both directions) for the report. Default true.
    pub measure: bool,
}

impl Default for ToNurbsOptions {
    fn default() -> Self {
        Self {
            mode: ToNurbsMode::Patches,
            tolerance: 1e-3,
            merge: true,
            measure: true,
        }
    }
}

/// Which part of the mesh a surface stands for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PatchInfo {
    /// Mesh vertices at the surface's corners `(u0, v0)`, `(u1, v0)`, `(u1, v1)`, `(u0, v1)`.
    pub corners: [u32; 4],
    /// Quads along u and along v.
    pub size: [u32; 2],
    /// The quads covered (face indices of the input mesh).
    pub faces: Vec<u32>,
}

/// What a conversion produced and how close it is to the mesh.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ToNurbsReport {
    /// The mode used.
    pub mode: ToNurbsMode,
    /// Input quads.
    pub quads: usize,
    /// Singular vertices of the quad layout (interior valence ≠ 4, boundary with ≠ 2 faces, non-manifold).
    pub singular_vertices: usize,
    /// Surfaces produced.
    pub surfaces: usize,
    /// Control points over all surfaces.
    pub control_points: usize,
    /// Largest of the deviations below (0 when not measured).
    pub max_deviation: f64,
    /// Mean of the surface-to-mesh and mesh-to-surface means.
    pub mean_deviation: f64,
    /// Largest distance from sampled surface points to the mesh.
    pub surface_to_mesh_max: f64,
    /// Mean distance from sampled surface points to the mesh.
    pub surface_to_mesh_mean: f64,
    /// Largest distance from a mesh vertex to the surfaces.
    pub mesh_to_surface_max: f64,
    /// Mean distance from mesh vertices to the surfaces.
    pub mesh_to_surface_mean: f64,
    /// Largest distance between neighbouring surfaces at the mesh vertices and edge midpoints of their shared
    /// boundaries.
    pub max_boundary_gap: f64,
    /// Seconds spent converting (topology, layout, fitting).
    pub convert_seconds: f64,
    /// Seconds spent measuring deviations.
    pub measure_seconds: f64,
}

/// Where a quad of the input lies on the surfaces: its corner `rot` is at `(u[0], v[0])`, corner `rot + 1` at
/// `(u[1], v[0])`, corner `rot + 2` at `(u[1], v[1])` and corner `rot + 3` at `(u[0], v[1])` (corners mod 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceCell {
    /// Index of the surface.
    pub surface: u32,
    /// Which corner of the quad sits at `(u[0], v[0])`.
    pub rot: u8,
    /// Parameter interval in u.
    pub u: [f64; 2],
    /// Parameter interval in v.
    pub v: [f64; 2],
}

/// Surfaces made from a quad mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct NurbsResult {
    /// Origin of the local frame (the mesh's origin).
    pub origin: DVec3,
    /// The surfaces, in the local frame, outward normals (`S_u × S_v`) where the quads are counter-clockwise.
    pub surfaces: Vec<NurbsSurface>,
    /// For each surface, the part of the mesh it stands for.
    pub patches: Vec<PatchInfo>,
    /// For each input quad, where it lies on which surface.
    pub face_cells: Vec<FaceCell>,
    /// Counts, deviations and timings.
    pub report: ToNurbsReport,
}

/// Why a mesh could not be converted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ToNurbsError {
    /// A face is not a quad.
    #[error("face {face} has {vertices} vertices; ToNURBS needs an all-quad mesh")]
    NotQuad {
        /// Face index.
        face: usize,
        /// Its vertex count.
        vertices: usize,
    },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to missing vertex {vertex}")]
    IndexOutOfRange {
        /// Face index.
        face: usize,
        /// The vertex index.
        vertex: u32,
    },
    /// A quad repeats a vertex on one of its edges.
    #[error("face {face} has a zero-length edge (repeated vertex)")]
    DegenerateFace {
        /// Face index.
        face: usize,
    },
    /// A vertex position is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFinite {
        /// Vertex index.
        vertex: usize,
    },
    /// More than two faces share an edge.
    #[error("edge {a}-{b} is shared by {faces} faces")]
    NonManifoldEdge {
        /// First vertex.
        a: u32,
        /// Second vertex.
        b: u32,
        /// Number of faces on it.
        faces: usize,
    },
    /// Two faces on an edge run it in the same direction.
    #[error("the two faces on edge {a}-{b} have opposite orientations")]
    InconsistentOrientation {
        /// First vertex.
        a: u32,
        /// Second vertex.
        b: u32,
    },
    /// Too many faces for 32-bit half-edge indices.
    #[error("{faces} faces are too many")]
    TooLarge {
        /// Face count.
        faces: usize,
    },
    /// The tolerance is not a finite positive number.
    #[error("tolerance {value} is not a finite positive number")]
    InvalidTolerance {
        /// The value given.
        value: f64,
    },
    /// Building or fitting a surface failed.
    #[error("surface {surface}: {source}")]
    Surface {
        /// Index of the surface (face in per-face mode, region in patches mode).
        surface: usize,
        /// The NURBS error.
        source: NurbsError,
    },
}

/// Converts an all-quad mesh to NURBS surfaces (see the crate docs for the modes). Empty meshes give no surfaces.
pub fn to_nurbs(mesh: &Mesh, opts: &ToNurbsOptions) -> Result<NurbsResult, ToNurbsError> {
    if opts.mode == ToNurbsMode::Patches && !(opts.tolerance.is_finite() && opts.tolerance > 0.0) {
        return Err(ToNurbsError::InvalidTolerance {
            value: opts.tolerance,
        });
    }
    let t0 = Instant::now();
    let topo = QuadTopology::new(mesh)?;
    let (surfaces, patches, face_cells) = match opts.mode {
        ToNurbsMode::PerFace => {
            let s = per_face::per_face_surfaces(&topo)?;
            let p = topo
                .quads
                .iter()
                .enumerate()
                .map(|(f, q)| PatchInfo {
                    corners: *q,
                    size: [1, 1],
                    faces: vec![f as u32],
                })
                .collect();
            let c = (0..topo.quads.len() as u32)
                .map(|f| FaceCell {
                    surface: f,
                    rot: 0,
                    u: [0.0, 1.0],
                    v: [0.0, 1.0],
                })
                .collect();
            (s, p, c)
        }
        ToNurbsMode::Patches => {
            let regions = layout::partition(&topo, opts.merge);
            patches::fit_regions(&topo, &regions, opts.tolerance)?
        }
    };
    let convert_seconds = t0.elapsed().as_secs_f64();
    let mut report = ToNurbsReport {
        mode: opts.mode,
        quads: topo.quads.len(),
        singular_vertices: (0..topo.positions.len() as u32)
            .filter(|&v| topo.is_singular(v))
            .count(),
        surfaces: surfaces.len(),
        control_points: surfaces.iter().map(|s| s.control_points().len()).sum(),
        convert_seconds,
        ..Default::default()
    };
    if opts.measure {
        let t1 = Instant::now();
        let d = deviation::measure(mesh, &topo, &surfaces, &face_cells);
        report.surface_to_mesh_max = d.surface_to_mesh_max;
        report.surface_to_mesh_mean = d.surface_to_mesh_mean;
        report.mesh_to_surface_max = d.mesh_to_surface_max;
        report.mesh_to_surface_mean = d.mesh_to_surface_mean;
        report.max_boundary_gap = d.max_boundary_gap;
        report.max_deviation = d.surface_to_mesh_max.max(d.mesh_to_surface_max);
        report.mean_deviation = 0.5 * (d.surface_to_mesh_mean + d.mesh_to_surface_mean);
        report.measure_seconds = t1.elapsed().as_secs_f64();
    }
    Ok(NurbsResult {
        origin: mesh.origin,
        surfaces,
        patches,
        face_cells,
        report,
    })
}
