//! IFC4 (ADD2 TC1) export of a heritage BIM model: project → site → building → storey, elements placed and
//! contained, NURBS bodies as IfcAdvancedBrep / IfcShellBasedSurfaceModel on IfcBSplineSurfaceWithKnots with a
//! tessellated 'Body-FallBack' (IfcTriangulatedFaceSet), meshes as IfcTriangulatedFaceSet or IfcPolygonalFaceSet
//! (quads stay quads), materials with mechanical properties, colours, property sets and catalogue links.
//!
//! GlobalIds are derived from the project name and each object's path (see [`crate::guid`]) and everything is
//! written in input order, so an unchanged model gives a byte-identical file.

use crate::brep::{self, Topology, TopologyError};
use crate::guid::global_id;
use crate::p21::{Header, P21Error, P21Writer, Params, Ref};
use crate::step::{knot_mults, uniform};
use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_nurbs::{NurbsCurve, NurbsError, NurbsSurface, tess};
use rayon::prelude::*;
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The IFC classes an element can have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IfcClass {
    /// IfcWall.
    Wall,
    /// IfcColumn.
    Column,
    /// IfcSlab.
    Slab,
    /// IfcRoof.
    Roof,
    /// IfcBeam.
    Beam,
    /// IfcDoor.
    Door,
    /// IfcWindow.
    Window,
    /// IfcCovering (plaster, frescoes, claddings).
    Covering,
    /// IfcFurniture (altars, pews; IfcFurnishingElement is not instantiated in IFC4).
    Furniture,
    /// IfcBuildingElementProxy.
    BuildingElementProxy,
    /// IfcStair.
    Stair,
    /// IfcRailing.
    Railing,
    /// IfcMember.
    Member,
    /// IfcPlate.
    Plate,
}

impl IfcClass {
    /// The entity name in upper case as written in the file.
    pub fn entity(self) -> &'static str {
        match self {
            Self::Wall => "IFCWALL",
            Self::Column => "IFCCOLUMN",
            Self::Slab => "IFCSLAB",
            Self::Roof => "IFCROOF",
            Self::Beam => "IFCBEAM",
            Self::Door => "IFCDOOR",
            Self::Window => "IFCWINDOW",
            Self::Covering => "IFCCOVERING",
            Self::Furniture => "IFCFURNITURE",
            Self::BuildingElementProxy => "IFCBUILDINGELEMENTPROXY",
            Self::Stair => "IFCSTAIR",
            Self::Railing => "IFCRAILING",
            Self::Member => "IFCMEMBER",
            Self::Plate => "IFCPLATE",
        }
    }

    /// The values of the class's PredefinedType enumeration (IFC4).
    pub fn predefined_types(self) -> &'static [&'static str] {
        match self {
            Self::Wall => &[
                "MOVABLE",
                "PARAPET",
                "PARTITIONING",
                "PLUMBINGWALL",
                "SHEAR",
                "SOLIDWALL",
                "STANDARD",
                "POLYGONAL",
                "ELEMENTEDWALL",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::Column => &["COLUMN", "PILASTER", "USERDEFINED", "NOTDEFINED"],
            Self::Slab => &[
                "FLOOR",
                "ROOF",
                "LANDING",
                "BASESLAB",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::Roof => &[
                "FLAT_ROOF",
                "SHED_ROOF",
                "GABLE_ROOF",
                "HIP_ROOF",
                "HIPPED_GABLE_ROOF",
                "GAMBREL_ROOF",
                "MANSARD_ROOF",
                "BARREL_ROOF",
                "RAINBOW_ROOF",
                "BUTTERFLY_ROOF",
                "PAVILION_ROOF",
                "DOME_ROOF",
                "FREEFORM",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::Beam => &[
                "BEAM",
                "JOIST",
                "HOLLOWCORE",
                "LINTEL",
                "SPANDREL",
                "T_BEAM",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::Door => &["DOOR", "GATE", "TRAPDOOR", "USERDEFINED", "NOTDEFINED"],
            Self::Window => &[
                "WINDOW",
                "SKYLIGHT",
                "LIGHTDOME",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::Covering => &[
                "CEILING",
                "FLOORING",
                "CLADDING",
                "ROOFING",
                "MOLDING",
                "SKIRTINGBOARD",
                "INSULATION",
                "MEMBRANE",
                "SLEEVING",
                "WRAPPING",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::Furniture => &[
                "CHAIR",
                "TABLE",
                "DESK",
                "BED",
                "FILECABINET",
                "SHELF",
                "SOFA",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::BuildingElementProxy => &[
                "COMPLEX",
                "ELEMENT",
                "PARTIAL",
                "PROVISIONFORVOID",
                "PROVISIONFORSPACE",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::Stair => &[
                "STRAIGHT_RUN_STAIR",
                "TWO_STRAIGHT_RUN_STAIR",
                "QUARTER_WINDING_STAIR",
                "QUARTER_TURN_STAIR",
                "HALF_WINDING_STAIR",
                "HALF_TURN_STAIR",
                "TWO_QUARTER_WINDING_STAIR",
                "TWO_QUARTER_TURN_STAIR",
                "THREE_QUARTER_WINDING_STAIR",
                "THREE_QUARTER_TURN_STAIR",
                "SPIRAL_STAIR",
                "DOUBLE_RETURN_STAIR",
                "CURVED_RUN_STAIR",
                "TWO_CURVED_RUN_STAIR",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::Railing => &[
                "HANDRAIL",
                "GUARDRAIL",
                "BALUSTRADE",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::Member => &[
                "BRACE",
                "CHORD",
                "COLLAR",
                "MEMBER",
                "MULLION",
                "PLATE",
                "POST",
                "PURLIN",
                "RAFTER",
                "STRINGER",
                "STRUT",
                "STUD",
                "USERDEFINED",
                "NOTDEFINED",
            ],
            Self::Plate => &["CURTAIN_PANEL", "SHEET", "USERDEFINED", "NOTDEFINED"],
        }
    }
}

/// A material with appearance and mechanical properties (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Name (e.g. "Limestone").
    pub name: String,
    /// IfcMaterial.Category (e.g. "stone", "plaster").
    pub category: String,
    /// Surface colour, red/green/blue in `[0, 1]`.
    pub colour: [f64; 3],
    /// Young's modulus (Pa), `Pset_MaterialMechanical.YoungModulus`.
    pub young_modulus: Option<f64>,
    /// Poisson ratio, `Pset_MaterialMechanical.PoissonRatio`.
    pub poisson_ratio: Option<f64>,
    /// Density (kg/m³), `Pset_MaterialCommon.MassDensity`.
    pub density: Option<f64>,
    /// Compressive strength (Pa), `Montedoro_MaterialStrength.CompressiveStrength`.
    pub compressive_strength: Option<f64>,
}

/// A property value with its IFC measure type.
#[derive(Debug, Clone, PartialEq)]
pub enum PropValue {
    /// IfcText.
    Text(String),
    /// IfcLabel.
    Label(String),
    /// IfcIdentifier.
    Identifier(String),
    /// IfcReal.
    Real(f64),
    /// IfcInteger.
    Integer(i64),
    /// IfcBoolean.
    Bool(bool),
    /// IfcLengthMeasure (m).
    Length(f64),
    /// IfcAreaMeasure (m²).
    Area(f64),
    /// IfcVolumeMeasure (m³).
    Volume(f64),
    /// IfcPressureMeasure (Pa).
    Pressure(f64),
}

/// A link to an external (heritage catalogue) record.
#[derive(Debug, Clone, PartialEq)]
pub struct CatalogueLink {
    /// URL of the record (IfcLibraryReference.Location).
    pub url: String,
    /// Record identifier (Identification).
    pub identifier: String,
    /// Record title (Name).
    pub name: String,
}

/// An element's geometry: NURBS patches and/or a polygon mesh.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Body {
    /// NURBS patches; written as an advanced B-rep when they weld into closed shells, a surface model otherwise,
    /// plus a tessellated fallback.
    pub surfaces: Vec<NurbsSurface>,
    /// A polygon mesh (triangles and quads), absolute coordinates `origin + positions`.
    pub mesh: Option<Mesh>,
}

/// One building element.
#[derive(Debug, Clone, PartialEq)]
pub struct BimElement {
    /// Name (unique names keep GlobalIds stable when other elements change).
    pub name: String,
    /// IFC class.
    pub class: IfcClass,
    /// PredefinedType; a value outside the class's enumeration is written as USERDEFINED with it as ObjectType.
    pub predefined_type: Option<String>,
    /// Geometry.
    pub body: Body,
    /// Material.
    pub material: Option<Material>,
    /// Property sets: set name and (property name, value) pairs.
    pub psets: Vec<(String, Vec<(String, PropValue)>)>,
    /// External catalogue record.
    pub catalogue: Option<CatalogueLink>,
}

/// A model to export.
#[derive(Debug, Clone, PartialEq)]
pub struct BimModel {
    /// IfcProject name (also the GlobalId namespace).
    pub project: String,
    /// IfcSite name.
    pub site: String,
    /// IfcBuilding name.
    pub building: String,
    /// IfcBuildingStorey name.
    pub storey: String,
    /// Elements, written in this order.
    pub elements: Vec<BimElement>,
}

/// Export settings.
#[derive(Debug, Clone, PartialEq)]
pub struct IfcOptions {
    /// Chordal tolerance of the NURBS fallback tessellation (m). Default `0.002`, range `(0, ∞)`.
    pub tessellation_tolerance: f64,
    /// Weld tolerance for patch boundaries (m). Default `1e-6`.
    pub weld_tolerance: f64,
    /// FILE_NAME.name in the header. Default `"model.ifc"`.
    pub file_name: String,
}

impl Default for IfcOptions {
    fn default() -> Self {
        Self {
            tessellation_tolerance: 0.002,
            weld_tolerance: 1e-6,
            file_name: "model.ifc".to_string(),
        }
    }
}

/// What was written for one element (world coordinates).
#[derive(Debug, Clone, PartialEq)]
pub struct ElementReport {
    /// Element name.
    pub name: String,
    /// Its GlobalId.
    pub global_id: String,
    /// Enclosed volume (m³) when the body is closed (NURBS: exact quadrature; mesh: divergence theorem).
    pub volume: Option<f64>,
    /// Surface area (m²).
    pub area: f64,
    /// Bounding box of the written tessellation / mesh vertices.
    pub bbox: [DVec3; 2],
    /// Triangles in the NURBS fallback.
    pub fallback_triangles: usize,
    /// Faces of the mesh body.
    pub mesh_faces: usize,
}

/// What was written.
#[derive(Debug, Clone, PartialEq)]
pub struct IfcReport {
    /// Per element, in input order.
    pub elements: Vec<ElementReport>,
    /// Entity instances in the DATA section.
    pub entities: u64,
}

/// Errors of the IFC export.
#[derive(Debug, thiserror::Error)]
pub enum IfcError {
    /// Part 21 encoding or writing failed.
    #[error(transparent)]
    P21(#[from] P21Error),
    /// Writing the file failed.
    #[error("writing {path}: {source}")]
    Io {
        /// The target file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Welding an element's patches failed.
    #[error("element {element}: {source}")]
    Topology {
        /// Element index.
        element: usize,
        /// The error.
        source: TopologyError,
    },
    /// Tessellating a patch failed.
    #[error("element {element}, surface {surface}: {source}")]
    Tessellation {
        /// Element index.
        element: usize,
        /// Surface index.
        surface: usize,
        /// The error.
        source: NurbsError,
    },
    /// The mesh is invalid (index out of range, non-finite coordinate…).
    #[error("element {element}: {source}")]
    Mesh {
        /// Element index.
        element: usize,
        /// The error.
        source: montedoro_geom::mesh::MeshError,
    },
}

/// Fallback tessellation and measures of one element, computed before writing (in parallel).
struct Prepared {
    topo: Option<Topology>,
    tess_points: Vec<DVec3>,
    tess_tris: Vec<[u32; 3]>,
    tess_closed: bool,
    report: ElementReport,
}

/// True when every undirected edge of the faces is used exactly twice.
fn faces_closed<'a>(faces: impl Iterator<Item = &'a [u32]>) -> bool {
    let mut count: HashMap<(u32, u32), u32> = HashMap::new();
    let mut any = false;
    for f in faces {
        any = true;
        for i in 0..f.len() {
            let (a, b) = (f[i], f[(i + 1) % f.len()]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    any && count.values().all(|&c| c == 2)
}

fn mesh_measures(points: &[DVec3], faces: &mut dyn Iterator<Item = &[u32]>) -> (f64, f64) {
    let (mut vol, mut area) = (0.0, 0.0);
    for f in faces {
        let Some(&a) = f.first() else { continue };
        let pa = points[a as usize];
        for w in f[1..].windows(2) {
            let (pb, pc) = (points[w[0] as usize], points[w[1] as usize]);
            vol += pa.dot(pb.cross(pc)) / 6.0;
            area += 0.5 * (pb - pa).cross(pc - pa).length();
        }
    }
    (vol, area)
}

fn prepare(
    i: usize,
    e: &BimElement,
    model: &BimModel,
    opts: &IfcOptions,
    path: &str,
) -> Result<Prepared, IfcError> {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    let mut volume = None;
    let mut area = 0.0;
    let mut topo = None;
    let mut tess_points = Vec::new();
    let mut tess_tris = Vec::new();
    let mut tess_closed = false;
    if !e.body.surfaces.is_empty() {
        let t = brep::build(&e.body.surfaces, opts.weld_tolerance)
            .map_err(|source| IfcError::Topology { element: i, source })?;
        let meshes: Vec<_> = e
            .body
            .surfaces
            .par_iter()
            .enumerate()
            .map(|(si, s)| {
                tess::tessellate_surface(s, opts.tessellation_tolerance).map_err(|source| {
                    IfcError::Tessellation {
                        element: i,
                        surface: si,
                        source,
                    }
                })
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<_, _>>()?;
        // Merge the patch tessellations, welding bit-identical boundary vertices.
        let mut index: HashMap<[u64; 3], u32> = HashMap::new();
        for (face, m) in t.faces.iter().zip(&meshes) {
            let map: Vec<u32> = m
                .positions
                .iter()
                .map(|p| {
                    let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
                    *index.entry(key).or_insert_with(|| {
                        tess_points.push(*p);
                        (tess_points.len() - 1) as u32
                    })
                })
                .collect();
            for tri in &m.triangles {
                let [a, b, c] = tri.map(|v| map[v as usize]);
                if a == b || b == c || a == c {
                    continue;
                }
                tess_tris.push(if face.same_sense {
                    [a, b, c]
                } else {
                    [a, c, b]
                });
            }
        }
        tess_closed = faces_closed(tess_tris.iter().map(|t| &t[..]));
        for p in &tess_points {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        if t.shells.iter().all(|s| s.closed) {
            volume = Some(t.volume(&e.body.surfaces));
        }
        area += brep::total_area(&e.body.surfaces);
        topo = Some(t);
    }
    let mut mesh_faces = 0;
    if let Some(m) = &e.body.mesh {
        m.validate()
            .map_err(|source| IfcError::Mesh { element: i, source })?;
        let world: Vec<DVec3> = m.positions.iter().map(|p| m.origin + *p).collect();
        for p in &world {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        // Local positions: volume and area do not depend on the origin, and survey-grid offsets would cost digits.
        let (v, a) = mesh_measures(&m.positions, &mut m.faces.iter());
        area += a;
        mesh_faces = m.faces.len();
        // The mesh and the surfaces describe the same body: a closed B-rep already gave its volume.
        if volume.is_none() && faces_closed(m.faces.iter()) {
            volume = Some(v);
        }
    }
    if lo.x > hi.x {
        lo = DVec3::ZERO;
        hi = DVec3::ZERO;
    }
    Ok(Prepared {
        topo,
        report: ElementReport {
            name: e.name.clone(),
            global_id: global_id(&model.project, path),
            volume,
            area,
            bbox: [lo, hi],
            fallback_triangles: tess_tris.len(),
            mesh_faces,
        },
        tess_points,
        tess_tris,
        tess_closed,
    })
}

struct Ctx<W: Write> {
    w: P21Writer<W>,
    points: HashMap<[u64; 3], Ref>,
}

fn prop_value(p: &mut Params<'_>, v: &PropValue) {
    match v {
        PropValue::Text(s) => p.typed("IFCTEXT", |p| {
            p.string(s);
        }),
        PropValue::Label(s) => p.typed("IFCLABEL", |p| {
            p.string(s);
        }),
        PropValue::Identifier(s) => p.typed("IFCIDENTIFIER", |p| {
            p.string(s);
        }),
        PropValue::Real(x) => p.typed("IFCREAL", |p| {
            p.real(*x);
        }),
        PropValue::Integer(x) => p.typed("IFCINTEGER", |p| {
            p.int(*x);
        }),
        PropValue::Bool(x) => p.typed("IFCBOOLEAN", |p| {
            p.boolean(*x);
        }),
        PropValue::Length(x) => p.typed("IFCLENGTHMEASURE", |p| {
            p.real(*x);
        }),
        PropValue::Area(x) => p.typed("IFCAREAMEASURE", |p| {
            p.real(*x);
        }),
        PropValue::Volume(x) => p.typed("IFCVOLUMEMEASURE", |p| {
            p.real(*x);
        }),
        PropValue::Pressure(x) => p.typed("IFCPRESSUREMEASURE", |p| {
            p.real(*x);
        }),
    };
}

impl<W: Write> Ctx<W> {
    fn point(&mut self, p: DVec3) -> Result<Ref, P21Error> {
        let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        if let Some(&r) = self.points.get(&key) {
            return Ok(r);
        }
        let r = self.w.entity("IFCCARTESIANPOINT", |e| {
            e.reals(&[p.x, p.y, p.z]);
        })?;
        self.points.insert(key, r);
        Ok(r)
    }

    fn curve(&mut self, c: &NurbsCurve) -> Result<Ref, P21Error> {
        let pts = c
            .control_points()
            .iter()
            .map(|&p| self.point(p))
            .collect::<Result<Vec<_>, _>>()?;
        let (m, k) = knot_mults(c.knots());
        let deg = c.degree() as i64;
        let weights = c.weights().filter(|w| !uniform(w));
        let name = if weights.is_some() {
            "IFCRATIONALBSPLINECURVEWITHKNOTS"
        } else {
            "IFCBSPLINECURVEWITHKNOTS"
        };
        self.w.entity(name, |e| {
            e.int(deg)
                .refs(&pts)
                .enumeration("UNSPECIFIED")
                .boolean(false)
                .boolean(false)
                .ints(m.iter().copied())
                .reals(&k)
                .enumeration("UNSPECIFIED");
            if let Some(w) = weights {
                e.reals(w);
            }
        })
    }

    fn surface(&mut self, s: &NurbsSurface) -> Result<Ref, P21Error> {
        let (cu, cv) = (s.count_u(), s.count_v());
        let pts = s
            .control_points()
            .iter()
            .map(|&p| self.point(p))
            .collect::<Result<Vec<_>, _>>()?;
        let (mu, ku) = knot_mults(s.knots_u());
        let (mv, kv) = knot_mults(s.knots_v());
        let weights = s.weights().filter(|w| !uniform(w));
        let name = if weights.is_some() {
            "IFCRATIONALBSPLINESURFACEWITHKNOTS"
        } else {
            "IFCBSPLINESURFACEWITHKNOTS"
        };
        self.w.entity(name, |e| {
            e.int(s.degree_u() as i64).int(s.degree_v() as i64);
            e.list(|e| {
                for row in pts.chunks(cv.max(1)).take(cu) {
                    e.refs(row);
                }
            });
            e.enumeration("UNSPECIFIED")
                .boolean(false)
                .boolean(false)
                .boolean(false);
            e.ints(mu.iter().copied())
                .ints(mv.iter().copied())
                .reals(&ku)
                .reals(&kv)
                .enumeration("UNSPECIFIED");
            if let Some(w) = weights {
                e.list(|e| {
                    for row in w.chunks(cv.max(1)).take(cu) {
                        e.reals(row);
                    }
                });
            }
        })
    }

    /// Advanced faces grouped into shells; returns (shell refs, all closed).
    fn brep_items(
        &mut self,
        surfaces: &[NurbsSurface],
        topo: &Topology,
    ) -> Result<Vec<Ref>, P21Error> {
        let mut vrefs = Vec::with_capacity(topo.vertices.len());
        for &p in &topo.vertices {
            let pr = self.point(p)?;
            vrefs.push(self.w.entity("IFCVERTEXPOINT", |e| {
                e.reference(pr);
            })?);
        }
        let mut erefs = Vec::with_capacity(topo.edges.len());
        for ed in &topo.edges {
            let c = self.curve(&ed.curve)?;
            let (a, b) = (vrefs[ed.start], vrefs[ed.end]);
            erefs.push(self.w.entity("IFCEDGECURVE", |e| {
                e.reference(a).reference(b).reference(c).boolean(true);
            })?);
        }
        let mut frefs = Vec::with_capacity(topo.faces.len());
        for f in &topo.faces {
            let Some(s) = surfaces.get(f.surface) else {
                continue;
            };
            let sr = self.surface(s)?;
            let mut oes = Vec::with_capacity(f.bound.len());
            for u in &f.bound {
                let er = erefs[u.edge];
                oes.push(self.w.entity("IFCORIENTEDEDGE", |e| {
                    e.derived().derived().reference(er).boolean(u.forward);
                })?);
            }
            let lp = self.w.entity("IFCEDGELOOP", |e| {
                e.refs(&oes);
            })?;
            let fb = self.w.entity("IFCFACEOUTERBOUND", |e| {
                e.reference(lp).boolean(true);
            })?;
            frefs.push(self.w.entity("IFCADVANCEDFACE", |e| {
                e.refs(&[fb]).reference(sr).boolean(f.same_sense);
            })?);
        }
        let all_closed = topo.shells.iter().all(|s| s.closed);
        let mut out = Vec::new();
        for sh in &topo.shells {
            let faces: Vec<Ref> = sh
                .faces
                .iter()
                .filter_map(|&i| frefs.get(i).copied())
                .collect();
            let kind = if sh.closed {
                "IFCCLOSEDSHELL"
            } else {
                "IFCOPENSHELL"
            };
            let shell = self.w.entity(kind, |e| {
                e.refs(&faces);
            })?;
            if all_closed {
                out.push(self.w.entity("IFCADVANCEDBREP", |e| {
                    e.reference(shell);
                })?);
            } else {
                out.push(shell);
            }
        }
        if !all_closed {
            let shells = std::mem::take(&mut out);
            out.push(self.w.entity("IFCSHELLBASEDSURFACEMODEL", |e| {
                e.refs(&shells);
            })?);
        }
        Ok(out)
    }

    fn point_list(&mut self, pts: &[DVec3], shift: DVec3) -> Result<Ref, P21Error> {
        self.w.entity("IFCCARTESIANPOINTLIST3D", |e| {
            e.list(|e| {
                for p in pts {
                    let q = *p - shift;
                    e.reals(&[q.x, q.y, q.z]);
                }
            });
        })
    }

    fn triangulated(
        &mut self,
        pts: &[DVec3],
        shift: DVec3,
        tris: &[[u32; 3]],
        closed: bool,
    ) -> Result<Ref, P21Error> {
        let pl = self.point_list(pts, shift)?;
        self.w.entity("IFCTRIANGULATEDFACESET", |e| {
            e.reference(pl).unset().boolean(closed).list(|e| {
                for t in tris {
                    e.ints(t.iter().map(|&i| i as i64 + 1));
                }
            });
            e.unset();
        })
    }

    fn mesh_item(&mut self, m: &Mesh, shift: DVec3) -> Result<Ref, P21Error> {
        let world: Vec<DVec3> = m.positions.iter().map(|p| m.origin + *p).collect();
        let closed = faces_closed(m.faces.iter());
        if m.faces.uniform_arity() == Some(3) {
            let tris: Vec<[u32; 3]> = m.faces.iter().map(|f| [f[0], f[1], f[2]]).collect();
            return self.triangulated(&world, shift, &tris, closed);
        }
        let pl = self.point_list(&world, shift)?;
        let mut faces = Vec::with_capacity(m.faces.len());
        for f in m.faces.iter() {
            faces.push(self.w.entity("IFCINDEXEDPOLYGONALFACE", |e| {
                e.ints(f.iter().map(|&i| i as i64 + 1));
            })?);
        }
        self.w.entity("IFCPOLYGONALFACESET", |e| {
            e.reference(pl).boolean(closed).refs(&faces).unset();
        })
    }
}

/// Writes `model` as IFC4 to `w` (see the module docs).
pub fn write_ifc<W: Write>(
    w: W,
    model: &BimModel,
    opts: &IfcOptions,
) -> Result<IfcReport, IfcError> {
    // Stable element paths: class and name, with a counter for repeated names.
    let mut seen: HashMap<(&str, &str), usize> = HashMap::new();
    let paths: Vec<String> = model
        .elements
        .iter()
        .map(|e| {
            let n = seen.entry((e.class.entity(), e.name.as_str())).or_default();
            *n += 1;
            if *n == 1 {
                format!("element/{}/{}", e.class.entity(), e.name)
            } else {
                format!("element/{}/{}#{}", e.class.entity(), e.name, n)
            }
        })
        .collect();
    let prepared = model
        .elements
        .iter()
        .enumerate()
        .map(|(i, e)| prepare(i, e, model, opts, &paths[i]))
        .collect::<Result<Vec<_>, _>>()?;

    let gid = |path: &str| global_id(&model.project, path);
    let header = Header::new(
        &opts.file_name,
        "ViewDefinition [DesignTransferView]",
        "IFC4",
    );
    let mut cx = Ctx {
        w: P21Writer::new(w, &header)?,
        points: HashMap::new(),
    };
    let origin = cx.point(DVec3::ZERO)?;
    let w = &mut cx.w;
    let axis = w.entity("IFCAXIS2PLACEMENT3D", |e| {
        e.reference(origin).unset().unset();
    })?;
    let ctx = w.entity("IFCGEOMETRICREPRESENTATIONCONTEXT", |e| {
        e.unset()
            .string("Model")
            .int(3)
            .real(1e-5)
            .reference(axis)
            .unset();
    })?;
    let body_ctx = w.entity("IFCGEOMETRICREPRESENTATIONSUBCONTEXT", |e| {
        e.string("Body")
            .string("Model")
            .derived()
            .derived()
            .derived()
            .derived()
            .reference(ctx)
            .unset();
        e.enumeration("MODEL_VIEW").unset();
    })?;
    let si = |w: &mut P21Writer<W>, kind: &str, prefix: Option<&str>, name: &str| {
        w.entity("IFCSIUNIT", |e| {
            e.derived().enumeration(kind);
            match prefix {
                Some(p) => e.enumeration(p),
                None => e.unset(),
            };
            e.enumeration(name);
        })
    };
    let length = si(w, "LENGTHUNIT", None, "METRE")?;
    let area_u = si(w, "AREAUNIT", None, "SQUARE_METRE")?;
    let volume_u = si(w, "VOLUMEUNIT", None, "CUBIC_METRE")?;
    let angle = si(w, "PLANEANGLEUNIT", None, "RADIAN")?;
    let solid_angle = si(w, "SOLIDANGLEUNIT", None, "STERADIAN")?;
    let mass = si(w, "MASSUNIT", Some("KILO"), "GRAM")?;
    let time = si(w, "TIMEUNIT", None, "SECOND")?;
    let pressure = si(w, "PRESSUREUNIT", None, "PASCAL")?;
    let force = si(w, "FORCEUNIT", None, "NEWTON")?;
    let el = |w: &mut P21Writer<W>, unit: Ref, exp: i64| {
        w.entity("IFCDERIVEDUNITELEMENT", |e| {
            e.reference(unit).int(exp);
        })
    };
    let d_mass = el(w, mass, 1)?;
    let d_len = el(w, length, -3)?;
    let density_u = w.entity("IFCDERIVEDUNIT", |e| {
        e.refs(&[d_mass, d_len])
            .enumeration("MASSDENSITYUNIT")
            .unset();
    })?;
    // N/m² = kg m⁻¹ s⁻² (a derived unit needs more than one element or an exponent other than 1).
    let d_mass1 = el(w, mass, 1)?;
    let d_len1 = el(w, length, -1)?;
    let d_time2 = el(w, time, -2)?;
    let modulus_u = w.entity("IFCDERIVEDUNIT", |e| {
        e.refs(&[d_mass1, d_len1, d_time2])
            .enumeration("MODULUSOFELASTICITYUNIT")
            .unset();
    })?;
    let units = w.entity("IFCUNITASSIGNMENT", |e| {
        e.refs(&[
            length,
            area_u,
            volume_u,
            angle,
            solid_angle,
            mass,
            time,
            pressure,
            force,
            density_u,
            modulus_u,
        ]);
    })?;
    let project = w.entity("IFCPROJECT", |e| {
        e.string(&gid("project"))
            .unset()
            .string(&model.project)
            .unset()
            .unset()
            .unset()
            .unset();
        e.refs(&[ctx]).reference(units);
    })?;
    let site_pl = w.entity("IFCLOCALPLACEMENT", |e| {
        e.unset().reference(axis);
    })?;
    let site = w.entity("IFCSITE", |e| {
        e.string(&gid("site"))
            .unset()
            .string(&model.site)
            .unset()
            .unset()
            .reference(site_pl)
            .unset()
            .unset();
        e.enumeration("ELEMENT")
            .unset()
            .unset()
            .unset()
            .unset()
            .unset();
    })?;
    let bldg_pl = w.entity("IFCLOCALPLACEMENT", |e| {
        e.reference(site_pl).reference(axis);
    })?;
    let building = w.entity("IFCBUILDING", |e| {
        e.string(&gid("building"))
            .unset()
            .string(&model.building)
            .unset()
            .unset()
            .reference(bldg_pl)
            .unset()
            .unset();
        e.enumeration("ELEMENT").unset().unset().unset();
    })?;
    let storey_pl = w.entity("IFCLOCALPLACEMENT", |e| {
        e.reference(bldg_pl).reference(axis);
    })?;
    let storey = w.entity("IFCBUILDINGSTOREY", |e| {
        e.string(&gid("storey"))
            .unset()
            .string(&model.storey)
            .unset()
            .unset()
            .reference(storey_pl)
            .unset()
            .unset();
        e.enumeration("ELEMENT").real(0.0);
    })?;
    for (path, from, to) in [
        ("rel/project-site", project, site),
        ("rel/site-building", site, building),
        ("rel/building-storey", building, storey),
    ] {
        w.entity("IFCRELAGGREGATES", |e| {
            e.string(&gid(path))
                .unset()
                .unset()
                .unset()
                .reference(from)
                .refs(&[to]);
        })?;
    }

    // Materials: one IfcMaterial per distinct material, in order of first use.
    let mut materials: Vec<(&Material, Ref, Ref, Vec<Ref>)> = Vec::new();
    let mut elements = Vec::with_capacity(model.elements.len());
    let mut libraries = Vec::new();
    for ((e, prep), path) in model.elements.iter().zip(&prepared).zip(&paths) {
        let style = match &e.material {
            Some(m) => {
                if let Some(entry) = materials.iter().find(|x| x.0 == m) {
                    Some(entry.2)
                } else {
                    let w = &mut cx.w;
                    let mat = w.entity("IFCMATERIAL", |p| {
                        p.string(&m.name).unset().string(&m.category);
                    })?;
                    let [r, g, b] = m.colour.map(|c| c.clamp(0.0, 1.0));
                    let colour = w.entity("IFCCOLOURRGB", |p| {
                        p.string(&m.name).real(r).real(g).real(b);
                    })?;
                    let shading = w.entity("IFCSURFACESTYLESHADING", |p| {
                        p.reference(colour).real(0.0);
                    })?;
                    let style = w.entity("IFCSURFACESTYLE", |p| {
                        p.string(&m.name).enumeration("BOTH").refs(&[shading]);
                    })?;
                    let material_props =
                        |w: &mut P21Writer<W>, pset: &str, props: &[(&str, &str, Option<f64>)]| {
                            let mut refs = Vec::new();
                            for &(name, ty, v) in props {
                                if let Some(v) = v {
                                    refs.push(w.entity("IFCPROPERTYSINGLEVALUE", |p| {
                                        p.string(name).unset().typed(ty, |p| {
                                            p.real(v);
                                        });
                                        p.unset();
                                    })?);
                                }
                            }
                            if !refs.is_empty() {
                                w.entity("IFCMATERIALPROPERTIES", |p| {
                                    p.string(pset).unset().refs(&refs).reference(mat);
                                })?;
                            }
                            Ok::<(), P21Error>(())
                        };
                    material_props(
                        w,
                        "Pset_MaterialMechanical",
                        &[
                            (
                                "YoungModulus",
                                "IFCMODULUSOFELASTICITYMEASURE",
                                m.young_modulus,
                            ),
                            ("PoissonRatio", "IFCPOSITIVERATIOMEASURE", m.poisson_ratio),
                        ],
                    )?;
                    material_props(
                        w,
                        "Pset_MaterialCommon",
                        &[("MassDensity", "IFCMASSDENSITYMEASURE", m.density)],
                    )?;
                    material_props(
                        w,
                        "Montedoro_MaterialStrength",
                        &[(
                            "CompressiveStrength",
                            "IFCPRESSUREMEASURE",
                            m.compressive_strength,
                        )],
                    )?;
                    materials.push((m, mat, style, Vec::new()));
                    Some(style)
                }
            }
            None => None,
        };

        // Geometry relative to the element placement: the mesh origin for mesh-only bodies.
        let shift = match (&e.body.mesh, e.body.surfaces.is_empty()) {
            (Some(m), true) => m.origin,
            _ => DVec3::ZERO,
        };
        let mut reps = Vec::new();
        let styled = |w: &mut P21Writer<W>, item: Ref| -> Result<(), P21Error> {
            if let Some(s) = style {
                w.entity("IFCSTYLEDITEM", |p| {
                    p.reference(item).refs(&[s]).unset();
                })?;
            }
            Ok(())
        };
        let mut body_items = Vec::new();
        let mut body_type = "Tessellation";
        // Open NURBS faces with a closed mesh of the whole solid (walls with planar caps, an
        // arch): the solid is the Body, and the NURBS faces go to a 'Surface' representation, so
        // BIM tools that mesh the Body get the closed element, not its open faces.
        let open_nurbs = prep
            .topo
            .as_ref()
            .is_some_and(|t| !t.shells.iter().all(|s| s.closed));
        let closed_mesh = e
            .body
            .mesh
            .as_ref()
            .is_some_and(|m| faces_closed(m.faces.iter()));
        let solid_from_mesh = open_nurbs && closed_mesh;
        let mut surface_items = Vec::new();
        if let Some(topo) = &prep.topo {
            let items = cx.brep_items(&e.body.surfaces, topo)?;
            if solid_from_mesh {
                surface_items.extend(items);
            } else {
                body_type = if topo.shells.iter().all(|s| s.closed) {
                    "AdvancedBrep"
                } else {
                    "SurfaceModel"
                };
                body_items.extend(items);
            }
        }
        let mut fallback_items = Vec::new();
        if let Some(m) = &e.body.mesh {
            let item = cx.mesh_item(m, shift)?;
            if prep.topo.is_some() && !solid_from_mesh {
                fallback_items.push(item);
            } else {
                body_items.push(item);
            }
        }
        if !prep.tess_tris.is_empty() && !solid_from_mesh {
            let item =
                cx.triangulated(&prep.tess_points, shift, &prep.tess_tris, prep.tess_closed)?;
            fallback_items.push(item);
        }
        let w = &mut cx.w;
        for &it in body_items
            .iter()
            .chain(&fallback_items)
            .chain(&surface_items)
        {
            styled(w, it)?;
        }
        if !surface_items.is_empty() {
            reps.push(w.entity("IFCSHAPEREPRESENTATION", |p| {
                p.reference(body_ctx)
                    .string("Surface")
                    .string("SurfaceModel")
                    .refs(&surface_items);
            })?);
        }
        if !body_items.is_empty() {
            reps.push(w.entity("IFCSHAPEREPRESENTATION", |p| {
                p.reference(body_ctx)
                    .string("Body")
                    .string(body_type)
                    .refs(&body_items);
            })?);
        }
        if !fallback_items.is_empty() {
            reps.push(w.entity("IFCSHAPEREPRESENTATION", |p| {
                p.reference(body_ctx)
                    .string("Body-FallBack")
                    .string("Tessellation")
                    .refs(&fallback_items);
            })?);
        }
        let shape = if reps.is_empty() {
            None
        } else {
            Some(w.entity("IFCPRODUCTDEFINITIONSHAPE", |p| {
                p.unset().unset().refs(&reps);
            })?)
        };
        let loc = cx.point(shift)?;
        let w = &mut cx.w;
        let el_axis = if shift == DVec3::ZERO {
            axis
        } else {
            w.entity("IFCAXIS2PLACEMENT3D", |p| {
                p.reference(loc).unset().unset();
            })?
        };
        let placement = w.entity("IFCLOCALPLACEMENT", |p| {
            p.reference(storey_pl).reference(el_axis);
        })?;
        let known = e.predefined_type.as_deref().map(|t| t.to_ascii_uppercase());
        let (ptype, object_type) = match known {
            None => (None, None),
            Some(t) if e.class.predefined_types().contains(&t.as_str()) => (Some(t), None),
            Some(_) => (Some("USERDEFINED".to_string()), e.predefined_type.clone()),
        };
        let element = w.entity(e.class.entity(), |p| {
            p.string(&prep.report.global_id)
                .unset()
                .string(&e.name)
                .unset()
                .opt_string(object_type.as_deref());
            p.reference(placement);
            match shape {
                Some(s) => p.reference(s),
                None => p.unset(),
            };
            p.unset(); // Tag
            if matches!(e.class, IfcClass::Door | IfcClass::Window) {
                p.unset().unset(); // OverallHeight, OverallWidth
            }
            match &ptype {
                Some(t) => p.enumeration(t),
                None => p.unset(),
            };
            if matches!(e.class, IfcClass::Door | IfcClass::Window) {
                p.unset().unset(); // Operation/partitioning type and its user-defined text
            }
        })?;
        elements.push(element);
        if let Some(m) = &e.material
            && let Some(entry) = materials.iter_mut().find(|x| x.0 == m)
        {
            entry.3.push(element);
        }
        for (pset, props) in &e.psets {
            let mut refs = Vec::with_capacity(props.len());
            for (name, v) in props {
                refs.push(w.entity("IFCPROPERTYSINGLEVALUE", |p| {
                    p.string(name).unset();
                    prop_value(p, v);
                    p.unset();
                })?);
            }
            let ps = w.entity("IFCPROPERTYSET", |p| {
                p.string(&gid(&format!("pset/{path}/{pset}")))
                    .unset()
                    .string(pset)
                    .unset()
                    .refs(&refs);
            })?;
            w.entity("IFCRELDEFINESBYPROPERTIES", |p| {
                p.string(&gid(&format!("rel/pset/{path}/{pset}")))
                    .unset()
                    .unset()
                    .unset()
                    .refs(&[element])
                    .reference(ps);
            })?;
        }
        if let Some(c) = &e.catalogue {
            let lib = w.entity("IFCLIBRARYREFERENCE", |p| {
                p.string(&c.url)
                    .string(&c.identifier)
                    .string(&c.name)
                    .unset()
                    .unset()
                    .unset();
            })?;
            libraries.push((path.clone(), element, lib));
        }
    }
    let w = &mut cx.w;
    if !elements.is_empty() {
        w.entity("IFCRELCONTAINEDINSPATIALSTRUCTURE", |p| {
            p.string(&gid("rel/storey-contains"))
                .unset()
                .unset()
                .unset()
                .refs(&elements)
                .reference(storey);
        })?;
    }
    for (m, mat, _, related) in &materials {
        w.entity("IFCRELASSOCIATESMATERIAL", |p| {
            p.string(&gid(&format!("rel/material/{}", m.name)))
                .unset()
                .unset()
                .unset()
                .refs(related)
                .reference(*mat);
        })?;
    }
    for (path, element, lib) in &libraries {
        w.entity("IFCRELASSOCIATESLIBRARY", |p| {
            p.string(&gid(&format!("rel/library/{path}")))
                .unset()
                .unset()
                .unset()
                .refs(&[*element])
                .reference(*lib);
        })?;
    }
    let entities = w.count();
    cx.w.finish()?;
    Ok(IfcReport {
        elements: prepared.into_iter().map(|p| p.report).collect(),
        entities,
    })
}

/// Writes `model` to `path` atomically (temporary file in the same directory, then rename).
pub fn export_ifc(path: &Path, model: &BimModel, opts: &IfcOptions) -> Result<IfcReport, IfcError> {
    let io = |source| IfcError::Io {
        path: path.to_path_buf(),
        source,
    };
    crate::p21::export_atomic(
        path,
        |w| write_ifc(w, model, opts),
        |e| match e {
            IfcError::P21(P21Error::Io(e)) => Ok(e),
            e => Err(e),
        },
    )
    .map_err(io)?
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    fn model(mesh: Mesh) -> BimModel {
        BimModel {
            project: "P".into(),
            site: "S".into(),
            building: "B".into(),
            storey: "G".into(),
            elements: vec![
                BimElement {
                    name: "wall".into(),
                    class: IfcClass::Wall,
                    predefined_type: Some("solidwall".into()),
                    body: Body {
                        surfaces: shapes::box_patches(DVec3::ZERO, DVec3::new(2.0, 0.5, 3.0), 3),
                        mesh: None,
                    },
                    material: None,
                    psets: vec![(
                        "Pset_WallCommon".into(),
                        vec![("IsExternal".into(), PropValue::Bool(true))],
                    )],
                    catalogue: None,
                },
                BimElement {
                    name: "altar".into(),
                    class: IfcClass::Furniture,
                    predefined_type: Some("altar".into()),
                    body: Body {
                        surfaces: vec![],
                        mesh: Some(mesh),
                    },
                    material: None,
                    psets: vec![],
                    catalogue: Some(CatalogueLink {
                        url: "https://example.org/r/1".into(),
                        identifier: "R1".into(),
                        name: "Record".into(),
                    }),
                },
            ],
        }
    }

    fn quad() -> Mesh {
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        Mesh::from_quads(p, &[[0, 1, 2, 3]])
    }

    fn write(m: &BimModel) -> Result<(String, IfcReport), IfcError> {
        let mut buf = Vec::new();
        let r = write_ifc(&mut buf, m, &IfcOptions::default())?;
        Ok((String::from_utf8(buf).unwrap_or_default(), r))
    }

    #[test]
    fn entity_counts_and_structure() {
        let (s, r) = write(&model(quad())).unwrap_or_else(|e| panic!("{e}"));
        let count = |pat: &str| s.matches(pat).count();
        assert!(s.contains("FILE_SCHEMA(('IFC4'));"));
        assert_eq!(count("=IFCPROJECT("), 1);
        assert_eq!(count("=IFCRELAGGREGATES("), 3);
        assert_eq!(count("=IFCRELCONTAINEDINSPATIALSTRUCTURE("), 1);
        assert_eq!(count("=IFCADVANCEDFACE("), 6);
        assert_eq!(count("=IFCEDGECURVE("), 12);
        assert_eq!(count("=IFCVERTEXPOINT("), 8);
        assert_eq!(count("=IFCADVANCEDBREP("), 1);
        assert_eq!(count("=IFCBSPLINESURFACEWITHKNOTS("), 6);
        assert_eq!(count("=IFCTRIANGULATEDFACESET("), 1, "the NURBS fallback");
        assert_eq!(count("=IFCPOLYGONALFACESET("), 1, "the quad stays a quad");
        assert_eq!(count("=IFCINDEXEDPOLYGONALFACE((1,2,3,4))"), 1);
        assert_eq!(count("'Body-FallBack','Tessellation'"), 1);
        assert_eq!(
            count("=IFCLIBRARYREFERENCE('https://example.org/r/1','R1','Record',$,$,$);"),
            1
        );
        // Known predefined types are upper-cased, unknown ones become USERDEFINED with an ObjectType.
        assert!(s.contains("'wall',$,$,#"));
        assert!(s.contains(",.SOLIDWALL.);"));
        assert!(s.contains("'altar',$,'altar',#"));
        assert!(s.contains(",$,.USERDEFINED.);"));
        assert_eq!(
            r.elements[0].volume.map(|v| (v - 3.0).abs() < 1e-12),
            Some(true)
        );
        assert_eq!(r.elements[1].volume, None, "an open mesh has no volume");
        assert!((r.elements[1].area - 1.0).abs() < 1e-15);
    }

    #[test]
    fn global_ids_are_deterministic_and_name_based() {
        let (a, ra) = write(&model(quad())).unwrap_or_else(|e| panic!("{e}"));
        let (b, _) = write(&model(quad())).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(a, b);
        assert_eq!(
            ra.elements[0].global_id,
            global_id("P", "element/IFCWALL/wall")
        );
        // Removing the first element keeps the second element's GlobalId.
        let mut m = model(quad());
        m.elements.remove(0);
        let (_, rm) = write(&m).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(rm.elements[0].global_id, ra.elements[1].global_id);
        // Two elements of the same class and name get distinct ids.
        let mut m = model(quad());
        m.elements.push(m.elements[1].clone());
        let (_, r2) = write(&m).unwrap_or_else(|e| panic!("{e}"));
        assert_ne!(r2.elements[1].global_id, r2.elements[2].global_id);
    }

    #[test]
    fn bad_meshes_are_errors_not_panics() {
        let mut m = quad();
        m.positions[2].x = f64::NAN;
        assert!(matches!(
            write(&model(m)),
            Err(IfcError::Mesh { element: 1, .. })
        ));
        let mut m = quad();
        m.faces = montedoro_geom::Faces::from_triangles(&[[0, 1, 9]]);
        assert!(matches!(
            write(&model(m)),
            Err(IfcError::Mesh { element: 1, .. })
        ));
        let mut bad = model(quad());
        bad.elements[0].psets[0]
            .1
            .push(("X".into(), PropValue::Real(f64::INFINITY)));
        assert!(matches!(
            write(&bad),
            Err(IfcError::P21(P21Error::NonFinite { .. }))
        ));
    }
}
