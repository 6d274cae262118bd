//! Decimation: quadric error metric edge collapse for triangles, quad-preserving decimation for quads.
//!
//! Triangle meshes go through Garland–Heckbert edge collapse ([`tri`]): area-weighted plane
//! quadrics (10 `f64` per vertex), optimal placement from the 3×3 system with an endpoint /
//! midpoint fallback when it is ill-conditioned or lands far from the edge, and a versioned
//! min-heap whose ties are broken by vertex ids. A collapse is only taken when it keeps the
//! mesh sound: the link condition (with the virtual boundary vertex, so no new boundary and no
//! pinched boundary), no face normal turning by more than [`DecimateOptions::max_normal_angle`],
//! no fold-over (adjacent faces more than 150° apart) and no triangle worse than
//! [`DecimateOptions::min_quality`] unless it was already worse.
//!
//! Pure quad meshes go through quad-preserving decimation ([`quad`]): diagonal collapses of
//! quads (the two opposite corners merge), which keep every face a quad, followed by tangent
//! smoothing of the moved vertices.
//!
//! **Order independence.** The input is first brought to a canonical order (vertices sorted by
//! Morton code, then position, faces rotated to start at their smallest vertex and sorted), so
//! the output does not depend on the input's vertex or face order; only exactly coincident
//! vertices keep their input order among themselves. The output vertices are in that canonical
//! order.
//!
//! **Non-manifold input.** Vertices on non-manifold edges or with more than one face fan are
//! frozen (never moved or merged), so decimation never adds non-manifold elements; run
//! [`crate::repair`] first to clean such input.

pub mod quad;
pub mod tri;

pub use crate::topology::{count_boundary_edges, count_foldovers};
use montedoro_geom::Mesh;
use montedoro_geom::mesh::MeshError;

/// How many faces to keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// Keep this many faces (at least 1).
    Faces(usize),
    /// Keep this fraction of the input's faces, in `(0, 1]`.
    Ratio(f64),
}

/// What to do with open boundaries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BoundaryMode {
    /// Boundary edges get constraint quadrics (planes through the edge, perpendicular to its
    /// face) of this weight relative to the surface quadrics; boundaries may still simplify.
    Weighted(f64),
    /// Boundary vertices never move and boundary edges are never collapsed.
    Locked,
}

/// Parameters of [`decimate`].
#[derive(Debug, Clone, PartialEq)]
pub struct DecimateOptions {
    /// Target face count. Default `Ratio(0.5)`.
    pub target: Target,
    /// Boundary handling. Default `Weighted(100.0)`; weights 1 – 10⁴ are sensible.
    pub boundary: BoundaryMode,
    /// Sharp-edge preservation: edges whose dihedral angle exceeds this many degrees get
    /// constraint quadrics like boundaries. Default `None` (off); range 10 – 170.
    pub feature_angle: Option<f64>,
    /// Weight of the feature-edge quadrics. Default 10; range 1 – 10⁴.
    pub feature_weight: f64,
    /// Largest rotation of a face normal one collapse may cause, degrees. Default 60;
    /// range 1 – 90.
    pub max_normal_angle: f64,
    /// Triangles worse than this shape quality (`4√3·area/Σ edge²`, 1 = equilateral) are not
    /// created unless the collapse improves on the face it replaces, while anything cheaper than
    /// four times its cost is left (a penalty, not a refusal). Default 0.05; range 0 – 0.5.
    pub min_quality: f64,
    /// Weight each face's plane quadric by its area (and constraint quadrics by the squared
    /// edge length). Default false: unweighted quadrics, which measured lower maximum error
    /// on the real scans (area weighting lowers the mean slightly instead).
    pub area_weighted: bool,
    /// Interpolate per-vertex normals and colours along collapsed edges (otherwise the
    /// surviving vertex keeps its own). Default true.
    pub preserve_attributes: bool,
    /// Pure quad input only: the [`crate::quadremesh::QuadRemeshOptions::subdivisions`] of the
    /// quad layout it is re-meshed into. Default 0 (chosen by the target).
    pub quad_subdivisions: u32,
}

impl Default for DecimateOptions {
    fn default() -> Self {
        Self {
            target: Target::Ratio(0.5),
            boundary: BoundaryMode::Weighted(100.0),
            feature_angle: None,
            feature_weight: 10.0,
            max_normal_angle: 60.0,
            min_quality: 0.05,
            area_weighted: false,
            preserve_attributes: true,
            quad_subdivisions: 0,
        }
    }
}

/// Which algorithm ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecimateMode {
    /// Triangle edge collapse.
    Triangles,
    /// Quad-preserving diagonal collapse.
    Quads,
}

/// What [`decimate`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct DecimateReport {
    /// Algorithm used.
    pub mode: DecimateMode,
    /// Faces in the input (after fan-triangulating mixed polygons).
    pub input_faces: usize,
    /// Faces asked for.
    pub target_faces: usize,
    /// Faces in the output.
    pub output_faces: usize,
    /// Whether the output is within 1 % of the target (or below it).
    pub target_met: bool,
    /// Collapses performed.
    pub collapses: usize,
    /// Candidate collapses refused by the link condition or a valence rule.
    pub rejected_topology: usize,
    /// Candidates refused because a normal would turn too far or a fold-over would form.
    pub rejected_normal: usize,
    /// Candidates refused because a triangle would be too poor.
    pub rejected_quality: usize,
    /// Candidates refused because of locked or frozen (boundary, non-manifold) vertices.
    pub rejected_locked: usize,
    /// Vertices frozen because the input is not manifold there.
    pub frozen_vertices: usize,
    /// Largest quadric error of a performed collapse (squared metres, area weighted).
    pub max_error: f64,
    /// Peak bytes of the working arrays (positions, faces, adjacency, quadrics, heap).
    pub working_bytes: usize,
    /// Quad mode: faces the remesh left folded against the input (see
    /// [`crate::quadremesh::QuadRemeshReport::folded_faces`]); 0 for triangles.
    pub folded_faces: usize,
}

/// Why [`decimate`] refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecimateError {
    /// The mesh breaks an invariant (index out of range, NaN coordinate, attribute length).
    #[error("invalid mesh: {0}")]
    Invalid(#[from] MeshError),
    /// The ratio is not in `(0, 1]` or not finite.
    #[error("target ratio {0} is not in (0, 1]")]
    BadRatio(f64),
    /// The mesh has more vertices or corners than 32-bit indices can hold.
    #[error("mesh too large: {0} corners")]
    TooLarge(usize),
}

/// Decimates `mesh` to `opts.target`. Pure quad meshes stay pure quad; triangle meshes (and
/// mixed meshes, fan-triangulated first) use quadric edge collapse. An empty mesh comes back
/// empty. See the module docs for the guarantees.
pub fn decimate(
    mesh: &Mesh,
    opts: &DecimateOptions,
) -> Result<(Mesh, DecimateReport), DecimateError> {
    mesh.validate()?;
    if mesh.faces.indices().len() >= u32::MAX as usize / 2 {
        return Err(DecimateError::TooLarge(mesh.faces.indices().len()));
    }
    if let Target::Ratio(r) = opts.target
        && !(r.is_finite() && r > 0.0 && r <= 1.0)
    {
        return Err(DecimateError::BadRatio(r));
    }
    let canon = crate::topology::canonicalize(mesh).mesh;
    if canon.faces.uniform_arity() == Some(4) {
        return Ok(quad::decimate_quads(&canon, opts));
    }
    let tri_mesh = if canon.faces.uniform_arity() == Some(3) || canon.faces.is_empty() {
        canon
    } else {
        let tris: Vec<[u32; 3]> = canon.faces.triangles().map(|(t, _)| t).collect();
        let groups = canon.face_groups.as_ref().map(|g| {
            canon
                .faces
                .triangles()
                .map(|(_, f)| g[f])
                .collect::<Vec<u32>>()
        });
        let mut m = Mesh::from_triangles(canon.positions.clone(), &tris);
        m.origin = canon.origin;
        m.normals = canon.normals.clone();
        m.colors = canon.colors.clone();
        m.face_groups = groups;
        m.group_names = canon.group_names.clone();
        m
    };
    Ok(tri::decimate_triangles(&tri_mesh, opts))
}

/// Face count asked for by `target` for an input of `faces` faces (at least 1 when the input
/// has faces).
pub fn target_faces(target: Target, faces: usize) -> usize {
    let t = match target {
        Target::Faces(n) => n,
        Target::Ratio(r) => (faces as f64 * r).round() as usize,
    };
    t.clamp(faces.min(1), faces)
}

/// Whether `got` faces meet a target of `want` (at or below it, or within 1 % above it).
pub(crate) fn within_target(got: usize, want: usize) -> bool {
    got <= want || (got - want) as f64 <= 0.01 * want as f64
}
