//! FEM solver input: CalculiX / Abaqus `.inp` models of shell and solid parts with materials, supports and
//! gravity, a reader for the displacement and reaction tables of CalculiX `.dat` output, and a reader for the
//! tetrahedra of gmsh `.msh` files (the solid route through gmsh).
//!
//! # The model
//! A [`FemModel`] is a list of [`FemPart`]s, each a surface [`Mesh`] meshed as shells ([`PartKind::Shell`]) or a
//! tetrahedral [`TetMesh`] ([`PartKind::Solid`]), with an isotropic linear-elastic [`FemMaterial`]; a
//! [`Boundary`] (nodes below a height, or a named node set, fixed), an optional gravity vector and a linear static
//! step. Units are SI throughout: metres, pascals, kg/m³, newtons. Parts do not share nodes: each part's mesh is
//! its own connected body (merge meshes that must act together before export).
//!
//! # Element types, and why
//! CalculiX expands every shell element into a 3D solid element through the thickness (S3 → C3D6, S4 → C3D8I,
//! S4R → C3D8R, S6 → C3D15, S8R → C3D20R). Measured on a clamped cantilever plate under its own weight
//! (`tests/interop/test_fem_calculix.py`), the expanded types behave very differently in bending:
//! - **S4** (→ C3D8I, incompatible modes) is accurate: 1.4 % from Euler–Bernoulli at 40 × 4 elements.
//! - **S4R** (→ C3D8R, one integration point) hourglasses: 3× to 10× too flexible. Never written.
//! - **S3** (→ C3D6, constant strain) locks: 25–65 % too stiff at practical densities. Written only on request.
//! - **S6** (→ C3D15) and **S8R** (→ C3D20R) are accurate (2–3 % at 20 × 2).
//!
//! So [`ShellOrder::Auto`] (the default) writes S4 for all-quad meshes and, as soon as a part has a triangle,
//! quadratic elements for that part (S6 for triangles, S8R for quads, midside nodes added at edge midpoints, shared
//! between neighbours). [`ShellOrder::Linear`] forces S4/S3, [`ShellOrder::Quadratic`] S8R/S6. Faces with more
//! than four vertices are fan-triangulated. Solid parts are C3D4 or C3D10 as their [`TetMesh`] says.
//!
//! # Numbering (deterministic)
//! Node numbers: the vertices of part 0, then part 1, …: vertex `i` of part `p` is node
//! `1 + (vertices of parts before p) + i` ([`FemModel::node_id`]); vertices no element uses are not written. Then
//! the midside nodes of quadratic shell parts, part by part, in order of first use by the elements. Element
//! numbers: faces (tetrahedra) in order, part after part, from 1; a fan-triangulated polygon takes consecutive
//! numbers. Each part is one `*ELSET` named after the part (upper case, `[A-Z0-9_]`, made unique).
//!
//! # Supports and loads
//! Fixed nodes form the node set `FIXED` (or the given name): all six degrees of freedom of shell nodes
//! (`*BOUNDARY` 1–6, a clamp), the three translations of solid nodes. A midside node
//! between two fixed corner nodes is fixed too, so a clamped edge of quadratic elements stays clamped. Gravity is a `*DLOAD … GRAV` on every part.
//! Every connected piece of every part must contain a fixed node, or the stiffness matrix is singular:
//! [`write_inp`] refuses such models with [`FemError::Unsupported`] (unless the boundary is [`Boundary::None`]).
//!
//! Output requests: `*NODE FILE` U and `*EL FILE` S (to `.frd`), `*NODE PRINT` U of all nodes (set `ALLNODES`)
//! and `*NODE PRINT, TOTALS=YES` RF of the fixed set (to `.dat`, read back by [`read_dat_displacements`] and
//! [`read_dat_totals`]).
//!
//! **Reactions and gravity.** CalculiX reports at fixed nodes the internal force, so the total reaction equals the
//! gravity load on the *free* nodes only: the load that the consistent load vector puts on fixed nodes goes
//! straight into the support and is missing from RF. [`FemSummary::fixed_mass`] is that share (from the consistent
//! shape-function integrals of the written element types), so the expected total reaction is
//! `(total_mass − fixed_mass) · |g|`.
//!
//! # Solid tetrahedra through gmsh
//! For a solid model of a closed object, write its STEP with [`crate::step`] and mesh the volume with gmsh:
//! `tests/interop/gmsh_tet_from_step.py IN.step OUT.msh SIZE [--order 2]` sets `Geometry.OCCTargetUnit = "M"`
//! before importing (gmsh reads STEP lengths as millimetres otherwise), imports the shapes, calls `generate(3)`
//! and writes MSH 2.2 ASCII. [`read_msh_tets`] reads that file into a [`TetMesh`] (gmsh's 10-node ordering mapped
//! to Abaqus C3D10), which becomes a [`PartKind::Solid`] part. The interop test runs this route on a column of
//! our STEP under its own weight and compares the shortening with ρ g L² / (2E).

mod dat;
mod inp;
mod msh;

pub use dat::{read_dat_displacements, read_dat_totals};
pub use inp::{write_inp, write_inp_to};
pub use msh::read_msh_tets;

use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_geom::mesh::MeshError;
use std::path::PathBuf;

/// A finite-element model: parts, supports, gravity and the analysis step.
#[derive(Debug, Clone, PartialEq)]
pub struct FemModel {
    /// The parts, in output order.
    pub parts: Vec<FemPart>,
    /// Which nodes are fixed.
    pub boundary: Boundary,
    /// Gravitational acceleration, m/s² (`None`: no gravity load). Default `(0, 0, -9.81)`.
    pub gravity: Option<DVec3>,
    /// The analysis step.
    pub step: Step,
    /// Linear or quadratic shell elements.
    pub shell_order: ShellOrder,
    /// Heading line of the input file (one line; line breaks become spaces).
    pub heading: String,
}

impl Default for FemModel {
    fn default() -> Self {
        Self {
            parts: Vec::new(),
            boundary: Boundary::None,
            gravity: Some(DVec3::new(0.0, 0.0, -9.81)),
            step: Step::StaticLinear,
            shell_order: ShellOrder::Auto,
            heading: "Montedoro FEM model".into(),
        }
    }
}

impl FemModel {
    /// The node number of vertex `vertex` of part `part` (see the module docs), or `None` when either is out of
    /// range. Vertices no element uses have a number but are not written.
    pub fn node_id(&self, part: usize, vertex: usize) -> Option<u32> {
        let p = self.parts.get(part)?;
        if vertex >= p.vertex_count() {
            return None;
        }
        let before: usize = self.parts[..part].iter().map(FemPart::vertex_count).sum();
        u32::try_from(1 + before + vertex).ok()
    }
}

/// One body of the model: a mesh, how to mesh it, and its material.
#[derive(Debug, Clone, PartialEq)]
pub struct FemPart {
    /// Name; becomes the element set name (upper-cased, sanitised, made unique).
    pub name: String,
    /// The surface (absolute coordinates `origin + positions`). Its faces are the shell elements of a shell part;
    /// a solid part ignores it (it may hold the boundary surface for reference).
    pub mesh: Mesh,
    /// Shell with a thickness, or solid tetrahedra.
    pub kind: PartKind,
    /// Isotropic linear-elastic material.
    pub material: FemMaterial,
}

impl FemPart {
    /// Number of vertices whose node numbers this part takes (mesh vertices for shells, tetrahedral mesh nodes
    /// for solids).
    pub fn vertex_count(&self) -> usize {
        match &self.kind {
            PartKind::Shell { .. } => self.mesh.positions.len(),
            PartKind::Solid { volume } => volume.positions.len(),
        }
    }
}

/// How a part is meshed.
#[derive(Debug, Clone, PartialEq)]
pub enum PartKind {
    /// Shell elements on the faces of [`FemPart::mesh`], with the mid-surface on the mesh.
    Shell {
        /// Shell thickness, metres (> 0).
        thickness: f64,
    },
    /// Solid tetrahedra.
    Solid {
        /// The volume mesh.
        volume: TetMesh,
    },
}

/// A tetrahedral volume mesh. Absolute coordinates are `origin + positions[i]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TetMesh {
    /// Origin in absolute coordinates, metres.
    pub origin: DVec3,
    /// Local node positions, metres.
    pub positions: Vec<DVec3>,
    /// The tetrahedra, indexing `positions`.
    pub tets: TetElements,
}

/// Tetrahedra of a [`TetMesh`], with positive volume (`(p1 − p0) × (p2 − p0) · (p3 − p0) > 0`).
#[derive(Debug, Clone, PartialEq)]
pub enum TetElements {
    /// 4-node tetrahedra (C3D4).
    Linear(Vec<[u32; 4]>),
    /// 10-node tetrahedra (C3D10) in Abaqus order: corners 0–3, then midside nodes of edges 0–1, 1–2, 2–0, 0–3,
    /// 1–3, 2–3.
    Quadratic(Vec<[u32; 10]>),
}

impl Default for TetElements {
    fn default() -> Self {
        TetElements::Linear(Vec::new())
    }
}

impl TetElements {
    /// Number of tetrahedra.
    pub fn len(&self) -> usize {
        match self {
            TetElements::Linear(t) => t.len(),
            TetElements::Quadratic(t) => t.len(),
        }
    }
    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Node indices of tetrahedron `i` (4 or 10 of them).
    pub fn element(&self, i: usize) -> Option<&[u32]> {
        match self {
            TetElements::Linear(t) => t.get(i).map(|e| &e[..]),
            TetElements::Quadratic(t) => t.get(i).map(|e| &e[..]),
        }
    }
}

/// An isotropic linear-elastic material.
#[derive(Debug, Clone, PartialEq)]
pub struct FemMaterial {
    /// Name; becomes the `*MATERIAL` name (upper-cased, sanitised). Parts with the same name share it and must
    /// agree on the values.
    pub name: String,
    /// Young's modulus, Pa (> 0).
    pub young_modulus: f64,
    /// Poisson's ratio (−1 < ν < 0.5).
    pub poisson_ratio: f64,
    /// Density, kg/m³ (≥ 0).
    pub density: f64,
}

impl FemMaterial {
    /// Structural steel: E = 210 GPa, ν = 0.3, ρ = 7850 kg/m³.
    pub fn steel() -> Self {
        Self {
            name: "steel".into(),
            young_modulus: 210e9,
            poisson_ratio: 0.3,
            density: 7850.0,
        }
    }
    /// Cast bronze: E = 110 GPa, ν = 0.34, ρ = 8800 kg/m³.
    pub fn bronze() -> Self {
        Self {
            name: "bronze".into(),
            young_modulus: 110e9,
            poisson_ratio: 0.34,
            density: 8800.0,
        }
    }
}

/// Which nodes are fixed.
#[derive(Debug, Clone, PartialEq)]
pub enum Boundary {
    /// Every written node with absolute z ≤ the height is fixed (set `FIXED`).
    FixedBelowZ(f64),
    /// The named set of node numbers (see [`FemModel::node_id`]) is fixed.
    FixedNodeSet(String, Vec<u32>),
    /// No supports (a model for a pre-processor; a static solve of it is singular).
    None,
}

/// The analysis step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Step {
    /// One linear static step (`*STATIC`).
    #[default]
    StaticLinear,
}

/// Linear or quadratic shell elements (see the module docs for why the default is what it is).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShellOrder {
    /// S4 for an all-quad part; S8R/S6 for a part with triangles.
    #[default]
    Auto,
    /// S4 and S3 (S3 locks in bending).
    Linear,
    /// S8R and S6, midside nodes at edge midpoints.
    Quadratic,
}

/// An element type this writer produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ElementType {
    /// 3-node triangular shell.
    S3,
    /// 4-node quadrilateral shell.
    S4,
    /// 6-node triangular shell.
    S6,
    /// 8-node quadrilateral shell, reduced integration.
    S8R,
    /// 4-node tetrahedron.
    C3D4,
    /// 10-node tetrahedron.
    C3D10,
}

impl ElementType {
    /// The Abaqus / CalculiX type name.
    pub fn as_str(self) -> &'static str {
        match self {
            ElementType::S3 => "S3",
            ElementType::S4 => "S4",
            ElementType::S6 => "S6",
            ElementType::S8R => "S8R",
            ElementType::C3D4 => "C3D4",
            ElementType::C3D10 => "C3D10",
        }
    }
    /// Nodes per element.
    pub fn nodes(self) -> usize {
        match self {
            ElementType::S3 => 3,
            ElementType::S4 | ElementType::C3D4 => 4,
            ElementType::S6 => 6,
            ElementType::S8R => 8,
            ElementType::C3D10 => 10,
        }
    }
}

/// What [`write_inp`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct FemSummary {
    /// Nodes written (corner and midside).
    pub nodes: usize,
    /// Of these, midside nodes added for quadratic shells.
    pub midside_nodes: usize,
    /// Elements by type, in [`ElementType`] order, types with none left out.
    pub elements: Vec<(ElementType, usize)>,
    /// Fixed nodes.
    pub fixed_nodes: usize,
    /// Total mass, kg: density × area × thickness for shells, density × volume for solids.
    pub total_mass: f64,
    /// The part of the mass whose gravity load the consistent load vector puts on fixed nodes, kg; the total
    /// reaction a solver reports is `(total_mass − fixed_mass) · |g|` (see the module docs).
    pub fixed_mass: f64,
    /// Per part, in model order.
    pub parts: Vec<PartSummary>,
    /// Bytes written.
    pub bytes: u64,
}

impl FemSummary {
    /// Total number of elements.
    pub fn element_count(&self) -> usize {
        self.elements.iter().map(|(_, n)| n).sum()
    }
    /// Number of elements of one type.
    pub fn count(&self, t: ElementType) -> usize {
        self.elements
            .iter()
            .find(|(e, _)| *e == t)
            .map_or(0, |(_, n)| *n)
    }
}

/// One part of a [`FemSummary`].
#[derive(Debug, Clone, PartialEq)]
pub struct PartSummary {
    /// The element set name written.
    pub elset: String,
    /// The material name written.
    pub material: String,
    /// First and last element number (inclusive); `None` for a part without elements.
    pub element_range: Option<(u32, u32)>,
    /// Mid-surface area (shells) in m², or 0 for solids.
    pub area: f64,
    /// Volume in m³ (area × thickness for shells).
    pub volume: f64,
    /// Mass in kg.
    pub mass: f64,
}

/// Why a model could not be written or a result file not read.
#[derive(Debug, thiserror::Error)]
pub enum FemError {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// The model has no elements at all.
    #[error("the model has no elements")]
    Empty,
    /// A part's surface mesh is broken (index out of range, NaN coordinate, …).
    #[error("part `{part}`: {source}")]
    Mesh {
        /// Part name.
        part: String,
        /// The broken invariant.
        #[source]
        source: MeshError,
    },
    /// A tetrahedral mesh node is NaN or infinite, or its origin is.
    #[error("part `{part}`: tetrahedral mesh node {index} has a non-finite coordinate")]
    NonFiniteNode {
        /// Part name.
        part: String,
        /// Node index (0-based, in the part).
        index: usize,
    },
    /// A tetrahedron refers to a node that does not exist.
    #[error("part `{part}`: tetrahedron {element} refers to node {node}, but there are {nodes}")]
    TetIndex {
        /// Part name.
        part: String,
        /// Element index (0-based, in the part).
        element: usize,
        /// The bad node index.
        node: u32,
        /// Node count.
        nodes: usize,
    },
    /// A tetrahedron has zero or negative volume (wrong node order or collapsed).
    #[error("part `{part}`: tetrahedron {element} has volume {volume:e} m³ (must be positive)")]
    InvertedTet {
        /// Part name.
        part: String,
        /// Element index (0-based, in the part).
        element: usize,
        /// Its signed volume.
        volume: f64,
    },
    /// A shell face has (next to) zero area.
    #[error("part `{part}`: face {face} is degenerate (area {area:e} m²)")]
    DegenerateFace {
        /// Part name.
        part: String,
        /// Face index (0-based, in the part's mesh).
        face: usize,
        /// Its area.
        area: f64,
    },
    /// A material or section value is out of range or not finite.
    #[error("part `{part}`: {what} = {value} is out of range")]
    BadValue {
        /// Part name.
        part: String,
        /// Which value (`thickness`, `young_modulus`, …).
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// Two parts use the same material name with different values.
    #[error("material `{name}` is given with different values by parts `{first}` and `{second}`")]
    MaterialConflict {
        /// Material name as written.
        name: String,
        /// First part using it.
        first: String,
        /// The part that disagrees.
        second: String,
    },
    /// The gravity vector or the fixing height is not finite.
    #[error("{what} is not finite")]
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// A fixed node set names a node that is not written.
    #[error("node set `{set}` names node {node}, which is not in the model")]
    UnknownNode {
        /// Set name.
        set: String,
        /// The node number.
        node: u32,
    },
    /// A connected piece of a part has no fixed node: a static solve would be singular.
    #[error(
        "part `{part}`: a connected piece of {nodes} nodes (node {node} among them) has no fixed node"
    )]
    Unsupported {
        /// Part name.
        part: String,
        /// Nodes in the unsupported piece.
        nodes: usize,
        /// One node number in it.
        node: u32,
    },
    /// Node or element numbers would exceed the format's range (2³¹ − 1).
    #[error("the model needs more than 2^31 - 1 node or element numbers")]
    TooLarge,
    /// A result or mesh file is malformed.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}
