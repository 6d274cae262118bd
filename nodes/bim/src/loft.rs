//! Surfaces and solids from profiles: lofting (skinning) ordered sections into a NURBS surface,
//! extruding a profile along a direction or between two heights, planar caps by constrained
//! Delaunay triangulation (`spade`), and closed prismatic solids (walls with openings) made of
//! NURBS side faces and planar caps. Every result carries a tessellated mesh for preview, C2M
//! and fallback export.

use crate::geom2d::Rect2;
use crate::slice::Profile;
use glam::{DVec2, DVec3};
use montedoro_geom::plane::newell_normal;
use montedoro_geom::rings::{RingError, orient_rings, triangulate_rings};
use montedoro_geom::{Mesh, Plane, Polyline};
use montedoro_nurbs::fit::approximate_sections_to_tolerance;
use montedoro_nurbs::skin::loft;
use montedoro_nurbs::tess::tessellate_surface;
use montedoro_nurbs::{NurbsCurve, NurbsError, NurbsSurface, Parametrization};

/// A planar face bounded by polygon loops (a cap of a solid), for exporters that write planar
/// faces with bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarFace {
    /// Supporting plane; its normal points out of the solid.
    pub plane: Plane,
    /// Outer boundary (counter-clockwise seen from the normal's side).
    pub outer: Vec<DVec3>,
    /// Hole boundaries (clockwise seen from the normal's side).
    pub holes: Vec<Vec<DVec3>>,
}

/// Geometry of a surface or solid: its NURBS patches, planar faces, and a tessellation.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Surface {
    /// NURBS patches (lofted or extruded faces; planar caps appear here as untrimmed bilinear
    /// patches over the cap's bounding rectangle, their exact bounds are in `planar_faces`).
    pub nurbs: Vec<NurbsSurface>,
    /// Planar faces with polygon bounds (caps of solids); empty for open surfaces.
    pub planar_faces: Vec<PlanarFace>,
    /// Tessellation: for solids a closed, outward-oriented mesh.
    pub mesh: Mesh,
    /// Whether `mesh` bounds a closed solid.
    pub closed: bool,
}

/// Why a loft, extrusion or cap failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoftError {
    /// Fewer sections than needed.
    #[error("{count} sections given, at least {needed} needed")]
    TooFewSections {
        /// Sections given.
        count: usize,
        /// Needed.
        needed: usize,
    },
    /// A section has too few points.
    #[error("section {section} has {count} points, at least {needed} needed")]
    TooFewPoints {
        /// Section index.
        section: usize,
        /// Points in it.
        count: usize,
        /// Needed.
        needed: usize,
    },
    /// Some sections are closed and others open.
    #[error("sections mix closed and open profiles (section {section} differs)")]
    MixedClosure {
        /// First section that differs from the first one.
        section: usize,
    },
    /// An option is out of range.
    #[error("option `{name}` = {value} is out of range")]
    Option {
        /// Option name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A coordinate or direction is not finite or is degenerate.
    #[error("degenerate input: {what}")]
    Degenerate {
        /// What was degenerate.
        what: &'static str,
    },
    /// A ring of an outline is degenerate or rings cross each other.
    #[error("outline ring {ring} is degenerate or crosses another ring (vertex {vertex})")]
    Outline {
        /// Ring index (0 = outer).
        ring: usize,
        /// Vertex index.
        vertex: usize,
    },
    /// The NURBS kernel failed.
    #[error(transparent)]
    Nurbs(#[from] NurbsError),
}

/// Loft options.
#[derive(Debug, Clone, PartialEq)]
pub struct LoftOptions {
    /// Degree across the sections; clamped to `sections − 1`. Default 3; range 1 – 15.
    pub degree_across: usize,
    /// Degree of the section curves fitted to point sections. Default 3; range 1 – 15.
    pub degree_along: usize,
    /// Tolerance of the common-knot fit of point sections (metres). Default 0.005; > 0.
    pub fit_tolerance: f64,
    /// Treat sections as closed rings: `None` (default) decides from the profiles (all closed).
    pub closed: Option<bool>,
    /// Rotate closed rings so each starts nearest the previous one's start and reverse sections
    /// that run the other way. Default true.
    pub align: bool,
    /// Chordal tolerance of the preview tessellation (metres). Default 0.005; > 0.
    pub mesh_tolerance: f64,
}

impl Default for LoftOptions {
    fn default() -> Self {
        Self {
            degree_across: 3,
            degree_along: 3,
            fit_tolerance: 0.005,
            closed: None,
            align: true,
            mesh_tolerance: 0.005,
        }
    }
}

/// A lofted surface with the parameters of its sections.
#[derive(Debug, Clone, PartialEq)]
pub struct Loft {
    /// The surface (one NURBS patch; u along the sections, v across them).
    pub surface: Surface,
    /// Parameter `v_k` of section `k`: the iso-curve `S(·, v_k)` is the fitted section curve.
    pub section_params: Vec<f64>,
    /// Largest deviation of a section point from its fitted curve.
    pub fit_max_deviation: f64,
}

/// Orients and rotates sections so consecutive ones correspond: closed rings (no repeated end
/// point) wind like the first ring and start at the point nearest the previous start; open
/// sections are reversed when that brings their ends nearer the previous section's ends.
pub fn align_sections(sections: &mut [Vec<DVec3>], closed: bool) {
    let Some(first) = sections.first() else {
        return;
    };
    let n0 = newell_normal(first);
    for k in 1..sections.len() {
        let (prev, rest) = sections.split_at_mut(k);
        let (prev, cur) = (&prev[k - 1], &mut rest[0]);
        if cur.is_empty() || prev.is_empty() {
            continue;
        }
        if closed {
            if newell_normal(cur).dot(n0) < 0.0 {
                cur.reverse();
            }
            let s = prev[0];
            let start = (0..cur.len())
                .min_by(|&i, &j| {
                    cur[i]
                        .distance_squared(s)
                        .total_cmp(&cur[j].distance_squared(s))
                        .then(i.cmp(&j))
                })
                .unwrap_or(0);
            cur.rotate_left(start);
        } else {
            let (ps, pe) = (prev[0], prev[prev.len() - 1]);
            let (cs, ce) = (cur[0], cur[cur.len() - 1]);
            if cs.distance(pe) + ce.distance(ps) < cs.distance(ps) + ce.distance(pe) {
                cur.reverse();
            }
        }
    }
}

fn check_opt(name: &'static str, value: f64, ok: bool) -> Result<(), LoftError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(LoftError::Option { name, value })
    }
}

/// Tessellation of `s` to `tol` as a mesh; with `closed_u` the last grid row (u = end) is
/// welded onto the first, so a surface closed in u gives a seamless mesh.
pub fn surface_mesh(s: &NurbsSurface, tol: f64, closed_u: bool) -> Result<Mesh, LoftError> {
    let m = tessellate_surface(s, tol)?;
    if !closed_u {
        return Ok(Mesh::from_triangles(m.positions, &m.triangles));
    }
    let (nu, nv) = (m.grid_u.len() - 1, m.grid_v.len());
    let seam = (nu * nv) as u32;
    let remap = |i: u32| if i >= seam { i - seam } else { i };
    let tris: Vec<[u32; 3]> = m
        .triangles
        .iter()
        .map(|t| t.map(remap))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    let mut positions = m.positions;
    positions.truncate(seam as usize);
    Ok(Mesh::from_triangles(positions, &tris))
}

/// Lofts ordered point sections (each an ordered point sequence; closed rings without a
/// repeated end point when `closed`): aligns them (see [`align_sections`]), fits them with one
/// common knot vector to `fit_tolerance`, skins the curves and tessellates the surface.
pub fn loft_point_sections(
    sections: &[Vec<DVec3>],
    closed: bool,
    o: &LoftOptions,
) -> Result<Loft, LoftError> {
    check_opt(
        "fit_tolerance",
        o.fit_tolerance,
        o.fit_tolerance > 0.0 && o.fit_tolerance < 1e3,
    )?;
    check_opt(
        "mesh_tolerance",
        o.mesh_tolerance,
        o.mesh_tolerance > 0.0 && o.mesh_tolerance < 1e3,
    )?;
    if sections.len() < 2 {
        return Err(LoftError::TooFewSections {
            count: sections.len(),
            needed: 2,
        });
    }
    let mut secs: Vec<Vec<DVec3>> = sections
        .iter()
        .map(|s| {
            let mut v = s.clone();
            v.dedup();
            if closed && v.len() > 1 && v.first() == v.last() {
                v.pop();
            }
            v
        })
        .collect();
    for (k, s) in secs.iter().enumerate() {
        let needed = if closed { 3 } else { 2 };
        if s.len() < needed {
            return Err(LoftError::TooFewPoints {
                section: k,
                count: s.len(),
                needed,
            });
        }
        if s.iter().any(|p| !p.is_finite()) {
            return Err(LoftError::Degenerate {
                what: "non-finite section point",
            });
        }
    }
    if o.align {
        align_sections(&mut secs, closed);
    }
    if closed {
        for s in &mut secs {
            let f = s[0];
            s.push(f);
        }
    }
    let fits = approximate_sections_to_tolerance(
        &secs,
        o.degree_along,
        o.fit_tolerance,
        Parametrization::ChordLength,
    )?;
    let fit_max_deviation = fits.iter().map(|f| f.max_deviation).fold(0.0, f64::max);
    let curves: Vec<NurbsCurve> = fits.into_iter().map(|f| f.curve).collect();
    let (s, section_params) = loft(&curves, o.degree_across)?;
    let mesh = surface_mesh(&s, o.mesh_tolerance, closed)?;
    Ok(Loft {
        surface: Surface {
            nurbs: vec![s],
            planar_faces: Vec::new(),
            mesh,
            closed: false,
        },
        section_params,
        fit_max_deviation,
    })
}

/// Lofts profiles from slicing (their dense skeletons); closed unless `o.closed` says otherwise
/// when every profile is closed.
pub fn loft_profiles(profiles: &[&Profile], o: &LoftOptions) -> Result<Loft, LoftError> {
    let closed = match o.closed {
        Some(c) => c,
        None => {
            let c0 = profiles.first().is_some_and(|p| p.closed);
            if let Some(k) = profiles.iter().position(|p| p.closed != c0) {
                return Err(LoftError::MixedClosure { section: k });
            }
            c0
        }
    };
    let secs: Vec<Vec<DVec3>> = profiles
        .iter()
        .map(|p| {
            let mut s = p.skeleton_3d();
            if p.closed && s.len() > 1 {
                s.pop();
            }
            s
        })
        .collect();
    loft_point_sections(&secs, closed, o)
}

/// Lofts NURBS section curves as they are (made compatible inside; no alignment).
pub fn loft_curves(curves: &[NurbsCurve], o: &LoftOptions) -> Result<Loft, LoftError> {
    if curves.len() < 2 {
        return Err(LoftError::TooFewSections {
            count: curves.len(),
            needed: 2,
        });
    }
    check_opt(
        "mesh_tolerance",
        o.mesh_tolerance,
        o.mesh_tolerance > 0.0 && o.mesh_tolerance < 1e3,
    )?;
    let (s, section_params) = loft(curves, o.degree_across)?;
    let closed_u = curves
        .iter()
        .all(|c| c.point(c.domain().0).distance(c.point(c.domain().1)) <= 1e-9);
    let mesh = surface_mesh(&s, o.mesh_tolerance, closed_u)?;
    Ok(Loft {
        surface: Surface {
            nurbs: vec![s],
            planar_faces: Vec::new(),
            mesh,
            closed: false,
        },
        section_params,
        fit_max_deviation: 0.0,
    })
}

/// How far an extrusion goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ExtrudeSpan {
    /// Along this vector from the profile.
    Direction(DVec3),
    /// Vertically from `z = from` to `z = to` (the profile's z is replaced).
    Heights {
        /// Bottom height.
        from: f64,
        /// Top height (≠ from).
        to: f64,
    },
}

fn span_base(p: DVec3, span: ExtrudeSpan) -> (DVec3, DVec3) {
    match span {
        ExtrudeSpan::Direction(d) => (p, d),
        ExtrudeSpan::Heights { from, to } => (DVec3::new(p.x, p.y, from), DVec3::Z * (to - from)),
    }
}

fn check_span(span: ExtrudeSpan) -> Result<DVec3, LoftError> {
    let d = span_base(DVec3::ZERO, span).1;
    if !d.is_finite() || d.length() < 1e-12 {
        return Err(LoftError::Degenerate {
            what: "extrusion span",
        });
    }
    Ok(d)
}

/// Degree-1 NURBS curve through the polyline's vertices (closed: back to the first), chord-length
/// knots on `[0, 1]`.
pub fn polyline_curve(points: &[DVec3], closed: bool) -> Result<NurbsCurve, LoftError> {
    let mut pts = points.to_vec();
    pts.dedup();
    if closed && pts.len() > 2 && pts.first() != pts.last() {
        pts.push(pts[0]);
    }
    if pts.len() < 2 {
        return Err(LoftError::TooFewPoints {
            section: 0,
            count: pts.len(),
            needed: 2,
        });
    }
    let mut t = vec![0.0];
    for w in pts.windows(2) {
        let l = t[t.len() - 1] + w[0].distance(w[1]);
        t.push(l);
    }
    let total = t[t.len() - 1];
    let mut knots = vec![0.0];
    knots.extend(t.iter().map(|x| x / total));
    knots.push(1.0);
    Ok(NurbsCurve::new(1, knots, pts, None)?)
}

/// Extrudes a polyline (a wall face, a jamb): an exact degree-1 NURBS extrusion and a quad mesh.
pub fn extrude_polyline(poly: &Polyline, span: ExtrudeSpan) -> Result<Surface, LoftError> {
    let d = check_span(span)?;
    let base: Vec<DVec3> = poly.points.iter().map(|&p| span_base(p, span).0).collect();
    let curve = polyline_curve(&base, poly.closed)?;
    let nurbs = NurbsSurface::extrude(&curve, d)?;
    let ring = curve.control_points();
    let n = if poly.closed {
        ring.len() - 1
    } else {
        ring.len()
    };
    let mut positions: Vec<DVec3> = ring[..n].to_vec();
    positions.extend(ring[..n].iter().map(|&p| p + d));
    let segs = if poly.closed { n } else { n - 1 };
    let quads: Vec<[u32; 4]> = (0..segs)
        .map(|i| {
            let (a, b) = (i as u32, ((i + 1) % n) as u32);
            [a, b, b + n as u32, a + n as u32]
        })
        .collect();
    Ok(Surface {
        nurbs: vec![nurbs],
        planar_faces: Vec::new(),
        mesh: Mesh::from_quads(positions, &quads),
        closed: false,
    })
}

/// Extrudes a NURBS curve along the span, tessellated to `mesh_tolerance`.
pub fn extrude_curve(
    curve: &NurbsCurve,
    span: ExtrudeSpan,
    mesh_tolerance: f64,
) -> Result<Surface, LoftError> {
    let d = check_span(span)?;
    let c = match span {
        ExtrudeSpan::Direction(_) => curve.clone(),
        ExtrudeSpan::Heights { from, .. } => {
            let (p, k, pts, w) = curve.clone().into_parts();
            let pts = pts
                .into_iter()
                .map(|q| DVec3::new(q.x, q.y, from))
                .collect();
            NurbsCurve::new(p, k, pts, w)?
        }
    };
    let s = NurbsSurface::extrude(&c, d)?;
    let (a, b) = c.domain();
    let mesh = surface_mesh(&s, mesh_tolerance, c.point(a).distance(c.point(b)) <= 1e-9)?;
    Ok(Surface {
        nurbs: vec![s],
        planar_faces: Vec::new(),
        mesh,
        closed: false,
    })
}

fn prepare_rings(outer: &[DVec2], holes: &[Vec<DVec2>]) -> Result<Vec<Vec<DVec2>>, LoftError> {
    Ok(orient_rings(outer, holes)?)
}

fn triangulate(rings: &[Vec<DVec2>]) -> Result<Vec<[u32; 3]>, LoftError> {
    Ok(triangulate_rings(rings)?)
}

impl From<RingError> for LoftError {
    fn from(e: RingError) -> Self {
        let (ring, vertex) = match e {
            RingError::DegenerateRing { ring } | RingError::NonFinite { ring } => (ring, 0),
            RingError::Intersecting { ring, vertex } => (ring, vertex),
        };
        LoftError::Outline { ring, vertex }
    }
}

/// A planar cap: the region of `plane` inside `outer` and outside `holes` (plane coordinates;
/// ring orientation does not matter), triangulated by constrained Delaunay with its triangles
/// facing the plane's normal.
pub fn cap_planar(plane: &Plane, outer: &[DVec2], holes: &[Vec<DVec2>]) -> Result<Mesh, LoftError> {
    let rings = prepare_rings(outer, holes)?;
    let tris = triangulate(&rings)?;
    let positions = rings.iter().flatten().map(|&q| plane.to_3d(q)).collect();
    Ok(Mesh::from_triangles(positions, &tris))
}

/// A closed prism: the outline (`outer` minus `holes`, in `plane` coordinates) swept along the
/// plane's normal from offset `depth.0` to `depth.1 > depth.0`. Side faces are exact degree-1
/// NURBS extrusions (one per ring), caps are planar faces (plus untrimmed bilinear support
/// patches); the mesh is closed and outward-oriented, with volume `area · (depth.1 − depth.0)`.
pub fn solid_from_profile(
    plane: &Plane,
    outer: &[DVec2],
    holes: &[Vec<DVec2>],
    depth: (f64, f64),
) -> Result<Surface, LoftError> {
    let (d0, d1) = depth;
    if !(d0.is_finite() && d1.is_finite() && d1 > d0) {
        return Err(LoftError::Degenerate {
            what: "solid depth range",
        });
    }
    let rings = prepare_rings(outer, holes)?;
    let cap = triangulate(&rings)?;
    let n = plane.normal;
    let at = |q: DVec2, d: f64| plane.to_3d(q) + n * d;
    let all: Vec<DVec2> = rings.iter().flatten().copied().collect();
    let m = all.len() as u32;
    let mut positions: Vec<DVec3> = all.iter().map(|&q| at(q, d0)).collect();
    positions.extend(all.iter().map(|&q| at(q, d1)));
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(cap.len() * 2 + all.len() * 2);
    for t in &cap {
        tris.push([t[0], t[2], t[1]]);
        tris.push([t[0] + m, t[1] + m, t[2] + m]);
    }
    let mut nurbs = Vec::new();
    let mut base = 0u32;
    for r in &rings {
        let len = r.len() as u32;
        for i in 0..len {
            let (a, b) = (base + i, base + (i + 1) % len);
            tris.push([a, b, b + m]);
            tris.push([a, b + m, a + m]);
        }
        let ring3: Vec<DVec3> = r.iter().map(|&q| at(q, d0)).collect();
        let c = polyline_curve(&ring3, true)?;
        nurbs.push(NurbsSurface::extrude(&c, n * (d1 - d0))?);
        base += len;
    }
    let bb = Rect2::from_points(&rings[0]);
    let corners = |d: f64| {
        [
            at(bb.min, d),
            at(DVec2::new(bb.max.x, bb.min.y), d),
            at(DVec2::new(bb.min.x, bb.max.y), d),
            at(bb.max, d),
        ]
    };
    let [a, b, c, e] = corners(d0);
    nurbs.push(NurbsSurface::bilinear(a, b, c, e)?);
    let [a, b, c, e] = corners(d1);
    nurbs.push(NurbsSurface::bilinear(a, b, c, e)?);
    let ring3 = |r: &Vec<DVec2>, d: f64, rev: bool| {
        let mut v: Vec<DVec3> = r.iter().map(|&q| at(q, d)).collect();
        if rev {
            v.reverse();
        }
        v
    };
    let bottom = Plane {
        origin: plane.origin + n * d0,
        normal: -n,
        u: plane.v,
        v: plane.u,
    };
    let top = Plane {
        origin: plane.origin + n * d1,
        ..*plane
    };
    let planar_faces = vec![
        PlanarFace {
            plane: bottom,
            outer: ring3(&rings[0], d0, true),
            holes: rings[1..].iter().map(|r| ring3(r, d0, true)).collect(),
        },
        PlanarFace {
            plane: top,
            outer: ring3(&rings[0], d1, false),
            holes: rings[1..].iter().map(|r| ring3(r, d1, false)).collect(),
        },
    ];
    Ok(Surface {
        nurbs,
        planar_faces,
        mesh: Mesh::from_triangles(positions, &tris),
        closed: true,
    })
}

/// A closed box from a base rectangle (4 corners counter-clockwise seen from above, any z) and
/// a height range: [`solid_from_profile`] on a horizontal plane.
pub fn box_solid(corners: &[DVec2; 4], z_from: f64, z_to: f64) -> Result<Surface, LoftError> {
    let plane = Plane::new(DVec3::ZERO, DVec3::Z).ok_or(LoftError::Degenerate { what: "plane" })?;
    solid_from_profile(&plane, corners, &[], (z_from, z_to))
}
