//! STEP AP214 (AUTOMOTIVE_DESIGN) export of NURBS patch sets: each object becomes a top-level product with the
//! full PRODUCT … SHAPE_DEFINITION_REPRESENTATION chain; welded closed shells become MANIFOLD_SOLID_BREPs in an
//! ADVANCED_BREP_SHAPE_REPRESENTATION, open ones a SHELL_BASED_SURFACE_MODEL in a
//! MANIFOLD_SURFACE_SHAPE_REPRESENTATION; faces are ADVANCED_FACEs on B_SPLINE_SURFACE_WITH_KNOTS (the rational
//! complex instance when weighted) bounded by EDGE_CURVEs on B_SPLINE_CURVE_WITH_KNOTS. Lengths in metres.

use crate::brep::{self, Topology, TopologyError};
use crate::p21::{Header, P21Error, P21Writer, Params, Ref};
use glam::DVec3;
use montedoro_nurbs::{NurbsCurve, NurbsSurface};
use rayon::prelude::*;
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What shell an object should become.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShellKind {
    /// Closed (a solid) when the welded patches are watertight, open otherwise.
    #[default]
    Auto,
    /// Must be closed: export fails with [`StepError::NotClosed`] when it is not watertight.
    Closed,
    /// Always written as a surface model, even when watertight.
    Open,
}

/// One object (a product) to export.
#[derive(Debug, Clone)]
pub struct StepObject {
    /// Product name.
    pub name: String,
    /// Its NURBS patches.
    pub surfaces: Vec<NurbsSurface>,
    /// Closed solid or open surface model.
    pub shell: ShellKind,
}

/// Export settings.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOptions {
    /// Distance within which patch corners and boundary curves are welded (m). Default `1e-6`, range `(0, ∞)`.
    pub weld_tolerance: f64,
    /// FILE_NAME.name in the header. Default `"model.step"`.
    pub file_name: String,
    /// Resolution of CARTESIAN_POINT coordinates relative to the diagonal of all objects' control points:
    /// coordinates are written with the decimals that resolve `precision × diagonal` (1e-10 of a 3 m statue:
    /// 10 decimals, 0.1 nm), about a third fewer characters than exact shortest round-trip reals. `0` writes
    /// every coordinate exactly. Knots and weights are always exact. Default `1e-10`, range `[0, 1e-3]`.
    pub precision: f64,
}

impl Default for StepOptions {
    fn default() -> Self {
        Self {
            weld_tolerance: 1e-6,
            file_name: "model.step".to_string(),
            precision: 1e-10,
        }
    }
}

/// What was written for one object.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectReport {
    /// Product name.
    pub name: String,
    /// Faces (one per surface).
    pub faces: usize,
    /// Distinct edges after welding.
    pub edges: usize,
    /// Distinct vertices after welding.
    pub vertices: usize,
    /// Shells (connected components).
    pub shells: usize,
    /// True when written as solids (every shell closed).
    pub solid: bool,
    /// Enclosed volume of the closed shells (m³).
    pub volume: f64,
    /// Total surface area (m²).
    pub area: f64,
}

/// What was written.
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport {
    /// Per object, in input order.
    pub objects: Vec<ObjectReport>,
    /// Entity instances in the DATA section.
    pub entities: u64,
}

/// Errors of the STEP export.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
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
    /// The object has no surfaces.
    #[error("object {object} has no surfaces")]
    Empty {
        /// Object index.
        object: usize,
    },
    /// Welding the object's patches failed.
    #[error("object {object}: {source}")]
    Topology {
        /// Object index.
        object: usize,
        /// The topology error.
        source: TopologyError,
    },
    /// The object was required to be closed but has open edges.
    #[error(
        "object {object} must be closed but {open_edges} edges are used by only one face (or by more than two)"
    )]
    NotClosed {
        /// Object index.
        object: usize,
        /// Count of open edges.
        open_edges: usize,
    },
}

/// Distinct knot values and multiplicities.
pub(crate) fn knot_mults(knots: &[f64]) -> (Vec<i64>, Vec<f64>) {
    let mut mults = Vec::new();
    let mut vals: Vec<f64> = Vec::new();
    for &k in knots {
        match vals.last() {
            Some(&l) if l == k => {
                if let Some(m) = mults.last_mut() {
                    *m += 1;
                }
            }
            _ => {
                vals.push(k);
                mults.push(1);
            }
        }
    }
    (mults, vals)
}

/// True when all weights are equal, so the rational form is the polynomial one.
pub(crate) fn uniform(w: &[f64]) -> bool {
    w.first().is_none_or(|&a| w.iter().all(|&b| b == a))
}

struct Ctx<W: Write> {
    w: P21Writer<W>,
    points: HashMap<[u64; 3], Ref>,
    /// Decimals of coordinates; `None` for exact reals.
    decimals: Option<usize>,
}

impl<W: Write> Ctx<W> {
    fn point(&mut self, p: DVec3) -> Result<Ref, P21Error> {
        // Points that would be written the same are one entity: neighbouring surfaces' shared
        // boundary rows often differ only in the last bits, far below the written resolution.
        let key = match self.decimals {
            Some(d) => {
                let scale = 10f64.powi(d as i32);
                [p.x, p.y, p.z].map(|v| ((v * scale).round() as i64) as u64)
            }
            None => [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()],
        };
        if let Some(&r) = self.points.get(&key) {
            return Ok(r);
        }
        let decimals = self.decimals;
        let r = self.w.entity("CARTESIAN_POINT", |e| {
            e.string("");
            match decimals {
                Some(d) => {
                    e.list(|l| {
                        for v in [p.x, p.y, p.z] {
                            l.real_fixed(v, d);
                        }
                    });
                }
                None => {
                    e.reals(&[p.x, p.y, p.z]);
                }
            }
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
        match c.weights().filter(|w| !uniform(w)) {
            None => self.w.entity("B_SPLINE_CURVE_WITH_KNOTS", |e| {
                e.string("")
                    .int(deg)
                    .refs(&pts)
                    .enumeration("UNSPECIFIED")
                    .boolean(false)
                    .boolean(false)
                    .ints(m.iter().copied())
                    .reals(&k)
                    .enumeration("UNSPECIFIED");
            }),
            Some(wts) => self.w.complex("RATIONAL_B_SPLINE_CURVE", |e| {
                e.partial("BOUNDED_CURVE", |_| {})
                    .partial("B_SPLINE_CURVE", |e| {
                        e.int(deg)
                            .refs(&pts)
                            .enumeration("UNSPECIFIED")
                            .boolean(false)
                            .boolean(false);
                    })
                    .partial("B_SPLINE_CURVE_WITH_KNOTS", |e| {
                        e.ints(m.iter().copied())
                            .reals(&k)
                            .enumeration("UNSPECIFIED");
                    })
                    .partial("CURVE", |_| {})
                    .partial("GEOMETRIC_REPRESENTATION_ITEM", |_| {})
                    .partial("RATIONAL_B_SPLINE_CURVE", |e| {
                        e.reals(wts);
                    })
                    .partial("REPRESENTATION_ITEM", |e| {
                        e.string("");
                    });
            }),
        }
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
        let (du, dv) = (s.degree_u() as i64, s.degree_v() as i64);
        let grid = |e: &mut Params<'_>| {
            e.list(|e| {
                for row in pts.chunks(cv.max(1)).take(cu) {
                    e.refs(row);
                }
            });
        };
        let knots = |e: &mut Params<'_>| {
            e.ints(mu.iter().copied())
                .ints(mv.iter().copied())
                .reals(&ku)
                .reals(&kv)
                .enumeration("UNSPECIFIED");
        };
        match s.weights().filter(|w| !uniform(w)) {
            None => self.w.entity("B_SPLINE_SURFACE_WITH_KNOTS", |e| {
                e.string("").int(du).int(dv);
                grid(e);
                e.enumeration("UNSPECIFIED")
                    .boolean(false)
                    .boolean(false)
                    .boolean(false);
                knots(e);
            }),
            Some(wts) => self.w.complex("RATIONAL_B_SPLINE_SURFACE", |e| {
                e.partial("BOUNDED_SURFACE", |_| {})
                    .partial("B_SPLINE_SURFACE", |e| {
                        e.int(du).int(dv);
                        grid(e);
                        e.enumeration("UNSPECIFIED")
                            .boolean(false)
                            .boolean(false)
                            .boolean(false);
                    })
                    .partial("B_SPLINE_SURFACE_WITH_KNOTS", |e| knots(e))
                    .partial("GEOMETRIC_REPRESENTATION_ITEM", |_| {})
                    .partial("RATIONAL_B_SPLINE_SURFACE", |e| {
                        e.list(|e| {
                            for row in wts.chunks(cv.max(1)).take(cu) {
                                e.reals(row);
                            }
                        });
                    })
                    .partial("REPRESENTATION_ITEM", |e| {
                        e.string("");
                    })
                    .partial("SURFACE", |_| {});
            }),
        }
    }

    fn direction(&mut self, d: DVec3) -> Result<Ref, P21Error> {
        self.w.entity("DIRECTION", |e| {
            e.string("").reals(&[d.x, d.y, d.z]);
        })
    }

    /// The faces of one object; returns one shell entity per topology shell.
    fn shells(
        &mut self,
        surfaces: &[NurbsSurface],
        topo: &Topology,
        solid: bool,
    ) -> Result<Vec<Ref>, P21Error> {
        let mut vrefs = Vec::with_capacity(topo.vertices.len());
        for &p in &topo.vertices {
            let pr = self.point(p)?;
            vrefs.push(self.w.entity("VERTEX_POINT", |e| {
                e.string("").reference(pr);
            })?);
        }
        let mut erefs = Vec::with_capacity(topo.edges.len());
        for ed in &topo.edges {
            let c = self.curve(&ed.curve)?;
            let (a, b) = (vrefs[ed.start], vrefs[ed.end]);
            erefs.push(self.w.entity("EDGE_CURVE", |e| {
                e.string("")
                    .reference(a)
                    .reference(b)
                    .reference(c)
                    .boolean(true);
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
                oes.push(self.w.entity("ORIENTED_EDGE", |e| {
                    e.string("")
                        .derived()
                        .derived()
                        .reference(er)
                        .boolean(u.forward);
                })?);
            }
            let lp = self.w.entity("EDGE_LOOP", |e| {
                e.string("").refs(&oes);
            })?;
            let fb = self.w.entity("FACE_OUTER_BOUND", |e| {
                e.string("").reference(lp).boolean(true);
            })?;
            frefs.push(self.w.entity("ADVANCED_FACE", |e| {
                e.string("").refs(&[fb]).reference(sr).boolean(f.same_sense);
            })?);
        }
        let mut out = Vec::new();
        for sh in &topo.shells {
            let faces: Vec<Ref> = sh
                .faces
                .iter()
                .filter_map(|&i| frefs.get(i).copied())
                .collect();
            let kind = if solid || sh.closed {
                "CLOSED_SHELL"
            } else {
                "OPEN_SHELL"
            };
            out.push(self.w.entity(kind, |e| {
                e.string("").refs(&faces);
            })?);
        }
        Ok(out)
    }
}

/// Decimals resolving `precision` × the diagonal of every control point (see [`StepOptions::precision`]).
fn coordinate_decimals(objects: &[StepObject], precision: f64) -> Option<usize> {
    if !(precision.is_finite() && precision > 0.0) {
        return None;
    }
    let diag = montedoro_geom::Aabb::from_points(
        objects
            .iter()
            .flat_map(|o| o.surfaces.iter())
            .flat_map(|s| s.control_points().iter()),
    )
    .diagonal();
    if !(diag.is_finite() && diag > 0.0) {
        return None;
    }
    let d = (-(precision * diag).log10()).ceil();
    Some(d.clamp(0.0, 17.0) as usize)
}

/// Writes `objects` as one AP214 file to `w` (see the module docs). Deterministic: the same input gives the same
/// bytes.
pub fn write_step<W: Write>(
    w: W,
    objects: &[StepObject],
    opts: &StepOptions,
) -> Result<StepReport, StepError> {
    // Topology and measures per object, in parallel (each result depends only on its object).
    let topos: Vec<Result<(Topology, f64), StepError>> = objects
        .par_iter()
        .enumerate()
        .map(|(oi, o)| {
            if o.surfaces.is_empty() {
                return Err(StepError::Empty { object: oi });
            }
            let t = brep::build(&o.surfaces, opts.weld_tolerance)
                .map_err(|source| StepError::Topology { object: oi, source })?;
            if o.shell == ShellKind::Closed
                && (t.open_edges > 0 || t.shells.iter().any(|s| !s.closed))
            {
                return Err(StepError::NotClosed {
                    object: oi,
                    open_edges: t.open_edges,
                });
            }
            let area = brep::total_area(&o.surfaces);
            Ok((t, area))
        })
        .collect();
    let topos = topos.into_iter().collect::<Result<Vec<_>, _>>()?;

    let header = Header::new(
        &opts.file_name,
        "Montedoro NURBS export",
        "AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }",
    );
    let mut cx = Ctx {
        w: P21Writer::new(w, &header)?,
        points: HashMap::new(),
        decimals: coordinate_decimals(objects, opts.precision),
    };
    let w = &mut cx.w;
    let app = w.entity("APPLICATION_CONTEXT", |e| {
        e.string("core data for automotive mechanical design processes");
    })?;
    w.entity("APPLICATION_PROTOCOL_DEFINITION", |e| {
        e.string("international standard")
            .string("automotive_design")
            .int(2000)
            .reference(app);
    })?;
    let pctx = w.entity("PRODUCT_CONTEXT", |e| {
        e.string("").reference(app).string("mechanical");
    })?;
    let pdctx = w.entity("PRODUCT_DEFINITION_CONTEXT", |e| {
        e.string("part definition").reference(app).string("design");
    })?;
    let len = w.complex("SI_UNIT", |e| {
        e.partial("LENGTH_UNIT", |_| {}).partial("NAMED_UNIT", |e| {
            e.derived();
        });
        e.partial("SI_UNIT", |e| {
            e.unset().enumeration("METRE");
        });
    })?;
    let ang = w.complex("SI_UNIT", |e| {
        e.partial("NAMED_UNIT", |e| {
            e.derived();
        })
        .partial("PLANE_ANGLE_UNIT", |_| {})
        .partial("SI_UNIT", |e| {
            e.unset().enumeration("RADIAN");
        });
    })?;
    let sol = w.complex("SI_UNIT", |e| {
        e.partial("NAMED_UNIT", |e| {
            e.derived();
        })
        .partial("SI_UNIT", |e| {
            e.unset().enumeration("STERADIAN");
        })
        .partial("SOLID_ANGLE_UNIT", |_| {});
    })?;
    let tol = opts.weld_tolerance;
    let unc = w.entity("UNCERTAINTY_MEASURE_WITH_UNIT", |e| {
        e.typed("LENGTH_MEASURE", |e| {
            e.real(tol);
        })
        .reference(len)
        .string("distance_accuracy_value")
        .string("maximum gap between welded patch boundaries");
    })?;
    let gctx = w.complex("GEOMETRIC_REPRESENTATION_CONTEXT", |e| {
        e.partial("GEOMETRIC_REPRESENTATION_CONTEXT", |e| {
            e.int(3);
        })
        .partial("GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT", |e| {
            e.refs(&[unc]);
        })
        .partial("GLOBAL_UNIT_ASSIGNED_CONTEXT", |e| {
            e.refs(&[len, ang, sol]);
        })
        .partial("REPRESENTATION_CONTEXT", |e| {
            e.string("3D").string("3D context, metres");
        });
    })?;
    let origin = cx.point(DVec3::ZERO)?;
    let z = cx.direction(DVec3::Z)?;
    let x = cx.direction(DVec3::X)?;
    let axis = cx.w.entity("AXIS2_PLACEMENT_3D", |e| {
        e.string("").reference(origin).reference(z).reference(x);
    })?;

    let mut report = StepReport {
        objects: Vec::with_capacity(objects.len()),
        entities: 0,
    };
    for (o, (topo, area)) in objects.iter().zip(&topos) {
        let solid = o.shell != ShellKind::Open && topo.shells.iter().all(|s| s.closed);
        let shells = cx.shells(&o.surfaces, topo, solid)?;
        let w = &mut cx.w;
        let mut items = vec![axis];
        let rep = if solid {
            for (i, &sh) in shells.iter().enumerate() {
                let name = if shells.len() == 1 {
                    o.name.clone()
                } else {
                    format!("{} {}", o.name, i + 1)
                };
                items.push(w.entity("MANIFOLD_SOLID_BREP", |e| {
                    e.string(&name).reference(sh);
                })?);
            }
            w.entity("ADVANCED_BREP_SHAPE_REPRESENTATION", |e| {
                e.string(&o.name).refs(&items).reference(gctx);
            })?
        } else {
            items.push(w.entity("SHELL_BASED_SURFACE_MODEL", |e| {
                e.string(&o.name).refs(&shells);
            })?);
            w.entity("MANIFOLD_SURFACE_SHAPE_REPRESENTATION", |e| {
                e.string(&o.name).refs(&items).reference(gctx);
            })?
        };
        let product = w.entity("PRODUCT", |e| {
            e.string(&o.name).string(&o.name).string("").refs(&[pctx]);
        })?;
        w.entity("PRODUCT_RELATED_PRODUCT_CATEGORY", |e| {
            e.string("part").unset().refs(&[product]);
        })?;
        let pdf = w.entity("PRODUCT_DEFINITION_FORMATION", |e| {
            e.string("").string("").reference(product);
        })?;
        let pd = w.entity("PRODUCT_DEFINITION", |e| {
            e.string("design")
                .string("")
                .reference(pdf)
                .reference(pdctx);
        })?;
        let pds = w.entity("PRODUCT_DEFINITION_SHAPE", |e| {
            e.string("").string("").reference(pd);
        })?;
        w.entity("SHAPE_DEFINITION_REPRESENTATION", |e| {
            e.reference(pds).reference(rep);
        })?;
        report.objects.push(ObjectReport {
            name: o.name.clone(),
            faces: topo.faces.len(),
            edges: topo.edges.len(),
            vertices: topo.vertices.len(),
            shells: topo.shells.len(),
            solid,
            volume: topo.volume(&o.surfaces),
            area: *area,
        });
    }
    report.entities = cx.w.count();
    cx.w.finish()?;
    Ok(report)
}

/// Writes `objects` to `path` atomically (temporary file in the same directory, then rename).
pub fn export_step(
    path: &Path,
    objects: &[StepObject],
    opts: &StepOptions,
) -> Result<StepReport, StepError> {
    let io = |source| StepError::Io {
        path: path.to_path_buf(),
        source,
    };
    crate::p21::export_atomic(
        path,
        |w| write_step(w, objects, opts),
        |e| match e {
            StepError::P21(P21Error::Io(e)) => Ok(e),
            e => Err(e),
        },
    )
    .map_err(io)?
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    fn write(objects: &[StepObject]) -> (String, StepReport) {
        let mut buf = Vec::new();
        let r = write_step(&mut buf, objects, &StepOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        (String::from_utf8(buf).unwrap_or_default(), r)
    }

    fn count(s: &str, pat: &str) -> usize {
        s.matches(pat).count()
    }

    #[test]
    fn box_is_a_manifold_solid_with_shared_topology() {
        let obj = StepObject {
            name: "box".into(),
            surfaces: shapes::box_patches(DVec3::ZERO, DVec3::new(2.0, 1.0, 0.5), 3),
            shell: ShellKind::Closed,
        };
        let (s, r) = write(&[obj]);
        assert!(s.contains("FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));"));
        assert_eq!(count(&s, "=ADVANCED_FACE("), 6);
        assert_eq!(count(&s, "=EDGE_CURVE("), 12);
        assert_eq!(count(&s, "=VERTEX_POINT("), 8);
        assert_eq!(count(&s, "=ORIENTED_EDGE("), 24);
        assert_eq!(count(&s, "=CLOSED_SHELL("), 1);
        assert_eq!(count(&s, "=MANIFOLD_SOLID_BREP('box'"), 1);
        assert_eq!(count(&s, "=B_SPLINE_SURFACE_WITH_KNOTS(''"), 6);
        assert_eq!(count(&s, "=SHAPE_DEFINITION_REPRESENTATION("), 1);
        // Bicubic with one interior knot: multiplicities (4,1,4).
        assert!(s.contains(",(4,1,4),(4,1,4),(0.,0.5,1.),(0.,0.5,1.),.UNSPECIFIED.);"));
        assert!(r.objects[0].solid);
        assert!((r.objects[0].volume - 1.0).abs() < 1e-12);
        // Shared control points are written once: a box of 6 bicubic 4x4-span faces has 8 corners shared 3 ways.
        let pts = count(&s, "=CARTESIAN_POINT(");
        assert!(pts < 6 * 25, "{pts}");
    }

    #[test]
    fn points_written_the_same_are_one_entity() {
        // Shared corners and boundary rows that differ in the last bits (as neighbouring fitted
        // patches' do) are still written once.
        let exact = shapes::box_patches(DVec3::ZERO, DVec3::new(2.0, 1.0, 0.5), 3);
        let nudged: Vec<NurbsSurface> = exact
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let eps = 1e-15 * i as f64;
                let pts = f
                    .control_points()
                    .iter()
                    .map(|&p| p + DVec3::splat(eps))
                    .collect();
                NurbsSurface::new(
                    f.degree_u(),
                    f.degree_v(),
                    f.knots_u().to_vec(),
                    f.knots_v().to_vec(),
                    pts,
                    f.count_u(),
                    f.count_v(),
                    None,
                )
                .unwrap_or_else(|e| panic!("{e}"))
            })
            .collect();
        let points = |surfaces: Vec<NurbsSurface>| {
            let obj = StepObject {
                name: "box".into(),
                surfaces,
                shell: ShellKind::Closed,
            };
            count(&write(&[obj]).0, "=CARTESIAN_POINT(")
        };
        assert_eq!(points(nudged), points(exact));
    }

    #[test]
    fn rational_cylinder_uses_complex_instances() {
        let obj = StepObject {
            name: "column".into(),
            surfaces: shapes::cylinder_patches(DVec3::ZERO, 0.3, 2.0),
            shell: ShellKind::Auto,
        };
        let (s, r) = write(&[obj]);
        assert_eq!(count(&s, "(BOUNDED_SURFACE()B_SPLINE_SURFACE(2,"), 6);
        assert_eq!(count(&s, "(BOUNDED_CURVE()B_SPLINE_CURVE(2,"), 8);
        assert!(r.objects[0].solid);
        assert!((r.objects[0].volume - std::f64::consts::PI * 0.09 * 2.0).abs() < 1e-10);
    }

    #[test]
    fn open_sets_and_several_objects() {
        let objs = vec![
            StepObject {
                name: "sheet".into(),
                surfaces: shapes::wavy_sheet(3, 2, 1.0),
                shell: ShellKind::Auto,
            },
            StepObject {
                name: "box".into(),
                surfaces: shapes::box_patches(DVec3::ZERO, DVec3::ONE, 3),
                shell: ShellKind::Open,
            },
        ];
        let (s, r) = write(&objs);
        assert_eq!(count(&s, "=OPEN_SHELL("), 1);
        assert_eq!(count(&s, "=SHELL_BASED_SURFACE_MODEL("), 2);
        assert_eq!(count(&s, "=MANIFOLD_SURFACE_SHAPE_REPRESENTATION("), 2);
        assert_eq!(count(&s, "=PRODUCT('"), 2);
        assert!(!r.objects[0].solid && !r.objects[1].solid);
        let (s2, _) = write(&objs);
        assert_eq!(s, s2, "output must be deterministic");
    }

    #[test]
    fn closed_required_but_open_fails() {
        let objs = vec![StepObject {
            name: "sheet".into(),
            surfaces: shapes::wavy_sheet(2, 2, 1.0),
            shell: ShellKind::Closed,
        }];
        let e = write_step(Vec::new(), &objs, &StepOptions::default());
        assert!(matches!(
            e,
            Err(StepError::NotClosed {
                object: 0,
                open_edges: 8
            })
        ));
        let e = write_step(
            Vec::new(),
            &[StepObject {
                name: "e".into(),
                surfaces: vec![],
                shell: ShellKind::Auto,
            }],
            &StepOptions::default(),
        );
        assert!(matches!(e, Err(StepError::Empty { object: 0 })));
    }

    #[test]
    fn export_is_atomic_and_keeps_old_file_on_error() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let path = dir.path().join("m.step");
        let objs = vec![StepObject {
            name: "box".into(),
            surfaces: shapes::box_patches(DVec3::ZERO, DVec3::ONE, 2),
            shell: ShellKind::Auto,
        }];
        export_step(&path, &objs, &StepOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let before = std::fs::read(&path).unwrap_or_default();
        let bad = vec![StepObject {
            name: "e".into(),
            surfaces: vec![],
            shell: ShellKind::Auto,
        }];
        assert!(export_step(&path, &bad, &StepOptions::default()).is_err());
        assert_eq!(std::fs::read(&path).unwrap_or_default(), before);
        assert_eq!(
            std::fs::read_dir(dir.path())
                .map(|d| d.count())
                .unwrap_or(0),
            1
        );
    }
}
