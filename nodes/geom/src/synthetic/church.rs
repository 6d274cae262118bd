//! A small single-hall church modelled on San Nicola in Montedoro, as named closed solids with
//! their exact layout: limestone walls with a pointed portal, a lunette, a rose window and a
//! bell gable on the façade, a gabled roof, a floor slab, an altar and the ground around.
//!
//! Axes: x along the hall (façade at the x = 0 wall, apse wall at x = length), y across it,
//! z up; the interior floor is at z = 0 and the hall interior is
//! `[0, length] × [0, width]`. Every part is an extruded 2D outline (openings are holes of
//! the outline), so each is a closed, outward-oriented triangle mesh.

use super::extrude::{ExtrudeError, extrude};
use crate::{Aabb, Mesh};
use glam::{DVec2, DVec3};
use std::f64::consts::PI;

/// Parameters of the church. Lengths in metres, angles in degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct ChurchParams {
    /// Seed for scans made of this model by [`ChurchModel::scan`] callers that want one; the
    /// exact geometry itself does not depend on it. Default 1.
    pub seed: u64,
    /// Interior length of the hall along x. Default 5.95; range 3 – 30.
    pub hall_length: f64,
    /// Interior width of the hall along y. Default 5.20; range 3 – 20.
    pub hall_width: f64,
    /// Wall thickness (limestone). Default 0.6; range 0.2 – 1.5.
    pub wall_thickness: f64,
    /// Height of the side walls' outer top edge (the eaves) above the floor. Default 4.6;
    /// range 3 – 15.
    pub eaves_height: f64,
    /// Roof pitch. Default 27.5; range 10 – 50.
    pub roof_pitch_deg: f64,
    /// Roof slab thickness (perpendicular). Default 0.2; range 0.05 – 0.5.
    pub roof_thickness: f64,
    /// Roof overhang beyond the side walls and the apse wall. Default 0.3; range 0 – 1.
    pub roof_overhang: f64,
    /// Height of the façade above the roof top (raised gable). Default 0.1; range 0.02 – 1.
    pub parapet: f64,
    /// Door opening width. Default 1.4; range 0.8 – 3.
    pub door_width: f64,
    /// Door opening height above the floor. Default 2.3; range 1.8 – 4.
    pub door_height: f64,
    /// Lintel height between the door and the lunette. Default 0.3; range 0.1 – 0.6.
    pub lintel_height: f64,
    /// Radius of the two-centred portal arch as a multiple of its span (0.5 = round arch,
    /// 1 = equilateral). Default 0.6; range 0.5 – 1.
    pub arch_radius_factor: f64,
    /// Width of the archivolt (portal arch) band. Default 0.25; range 0.1 – 0.6.
    pub archivolt_width: f64,
    /// How far the archivolt stands out of the façade. Default 0.15; range 0.05 – 0.5.
    pub archivolt_depth: f64,
    /// Rose window radius. Default 0.35; range 0.1 – 1.
    pub rose_radius: f64,
    /// Height of the rose window centre above the floor. Default 4.75.
    pub rose_height: f64,
    /// Width of the bell gable. Default 1.6; range 0.6 – 4.
    pub bell_gable_width: f64,
    /// Height of the bell gable's vertical sides. Default 1.4; range 0.8 – 4.
    pub bell_gable_height: f64,
    /// Number of arched bell openings (1 or 2). Default 2.
    pub bell_openings: u32,
    /// Width of a bell opening. Default 0.45; range 0.2 – 1.
    pub bell_opening_width: f64,
    /// Altar block size (x, y, z). Default (0.9, 1.8, 1.0).
    pub altar_size: DVec3,
    /// Gap between the altar and the apse wall. Default 0.4.
    pub altar_gap: f64,
    /// Floor slab thickness (the walls stand on the ground at z = −floor_thickness).
    /// Default 0.2; range 0.05 – 0.5.
    pub floor_thickness: f64,
    /// How far the ground slab reaches beyond the walls (0: no ground). Default 10.
    pub ground_extent: f64,
    /// Segments per arc (arches, rose window). Default 24; range 4 – 256.
    pub arc_segments: u32,
}

impl Default for ChurchParams {
    fn default() -> Self {
        Self {
            seed: 1,
            hall_length: 5.95,
            hall_width: 5.20,
            wall_thickness: 0.6,
            eaves_height: 4.6,
            roof_pitch_deg: 27.5,
            roof_thickness: 0.2,
            roof_overhang: 0.3,
            parapet: 0.1,
            door_width: 1.4,
            door_height: 2.3,
            lintel_height: 0.3,
            arch_radius_factor: 0.6,
            archivolt_width: 0.25,
            archivolt_depth: 0.15,
            rose_radius: 0.35,
            rose_height: 4.75,
            bell_gable_width: 1.6,
            bell_gable_height: 1.4,
            bell_openings: 2,
            bell_opening_width: 0.45,
            altar_size: DVec3::new(0.9, 1.8, 1.0),
            altar_gap: 0.4,
            floor_thickness: 0.2,
            ground_extent: 10.0,
            arc_segments: 24,
        }
    }
}

/// What a part is, for BIM classes and scan intensities.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PartKind {
    /// A wall (IfcWall).
    Wall,
    /// A roof slab (IfcRoof / IfcSlab roof).
    Roof,
    /// A floor slab (IfcSlab).
    Slab,
    /// An arch or archivolt (IfcBuildingElementProxy).
    Arch,
    /// Furniture such as the altar (IfcFurniture).
    Furniture,
    /// The ground around the building (not a building element).
    Site,
}

impl PartKind {
    /// Diffuse reflectance used for scan intensities (limestone bright, tiles darker).
    pub fn reflectance(self) -> f32 {
        match self {
            PartKind::Wall => 0.55,
            PartKind::Roof => 0.3,
            PartKind::Slab => 0.45,
            PartKind::Arch => 0.6,
            PartKind::Furniture => 0.5,
            PartKind::Site => 0.25,
        }
    }
}

/// One named solid of the church.
#[derive(Debug, Clone, PartialEq)]
pub struct ChurchPart {
    /// Stable name (`wall_facade`, `wall_north`, `wall_south`, `wall_apse`, `roof_north`,
    /// `roof_south`, `portal_arch`, `bell_gable`, `altar`, `floor`, `ground`).
    pub name: String,
    /// What the part is.
    pub kind: PartKind,
    /// Closed, outward-oriented triangle mesh of the solid.
    pub mesh: Mesh,
}

/// The church: its parts and the exact layout they were built from.
#[derive(Debug, Clone, PartialEq)]
pub struct ChurchModel {
    /// The solids.
    pub parts: Vec<ChurchPart>,
    /// Exact analytic description (planes, openings) for tests.
    pub layout: ChurchLayout,
}

/// Exact description of the church, derived from [`ChurchParams`]. Outlines on the façade are
/// in (y, z) coordinates of the façade plane (x from `-wall_thickness` to 0).
#[derive(Debug, Clone, PartialEq)]
pub struct ChurchLayout {
    /// The hall interior: `[0, L] × [0, W] × [0, eaves_height]`.
    pub interior: Aabb,
    /// Wall thickness.
    pub wall_thickness: f64,
    /// The four walls: name, inner-face x or y value, outer-face value, and axis (0 = x, 1 = y).
    pub walls: Vec<WallFace>,
    /// Door opening (rectangle) in (y, z).
    pub door: Vec<DVec2>,
    /// Lunette opening above the lintel (pointed-arch segment) in (y, z).
    pub lunette: Vec<DVec2>,
    /// Rose window centre (3D, on the façade's mid-plane) and radius.
    pub rose_center: DVec3,
    /// Rose window radius.
    pub rose_radius: f64,
    /// Bell openings in (y, z) of the bell gable (same plane as the façade).
    pub bell_openings: Vec<Vec<DVec2>>,
    /// Façade outline (outer ring, without openings) in (y, z).
    pub facade_outline: Vec<DVec2>,
    /// Height of the roof underside at the ridge.
    pub ridge_underside: f64,
    /// Height of the roof top at the ridge.
    pub ridge_top: f64,
    /// Springing height of the portal arch and its apex height.
    pub arch_springing: f64,
    /// Apex height of the portal arch (inner edge).
    pub arch_apex: f64,
}

/// A wall's two faces as axis-aligned planes.
#[derive(Debug, Clone, PartialEq)]
pub struct WallFace {
    /// Part name.
    pub name: String,
    /// Axis the faces are normal to (0 = x, 1 = y).
    pub axis: usize,
    /// Coordinate of the face towards the hall.
    pub inner: f64,
    /// Coordinate of the outer face.
    pub outer: f64,
}

/// Why the church could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChurchError {
    /// A parameter is out of its range or inconsistent with others.
    #[error("parameter `{name}` = {value} is out of range")]
    Parameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// An outline could not be extruded (openings overlapping each other).
    #[error("part `{part}`: {source}")]
    Outline {
        /// Part name.
        part: &'static str,
        /// Why.
        source: ExtrudeError,
    },
}

/// Two-centred (pointed) arch from the left springing point `(yl, z)` to `(yr, z)` with
/// radius `r` (≥ half the span), `n` segments per side, apex included once, left to right.
fn pointed_arch(yl: f64, yr: f64, z: f64, r: f64, n: u32) -> Vec<DVec2> {
    let span = yr - yl;
    let cl = yl + r; // centre of the left arc
    let cr = yr - r;
    let mid = 0.5 * (yl + yr);
    let theta_apex = ((mid - cl) / r).clamp(-1.0, 1.0).acos();
    let _ = span;
    let mut pts = Vec::new();
    for i in 0..=n {
        let a = PI + (theta_apex - PI) * f64::from(i) / f64::from(n);
        pts.push(DVec2::new(cl + r * a.cos(), z + r * a.sin()));
    }
    let right_apex = PI - theta_apex;
    for i in 1..=n {
        let a = right_apex * (1.0 - f64::from(i) / f64::from(n));
        pts.push(DVec2::new(cr + r * a.cos(), z + r * a.sin()));
    }
    // The two arcs meet at the apex exactly; keep one copy.
    pts.dedup_by(|a, b| (*a - *b).length() < 1e-12);
    pts
}

fn check(name: &'static str, value: f64, lo: f64, hi: f64) -> Result<(), ChurchError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ChurchError::Parameter { name, value })
    }
}

fn rect(y0: f64, y1: f64, z0: f64, z1: f64) -> Vec<DVec2> {
    vec![
        DVec2::new(y0, z0),
        DVec2::new(y1, z0),
        DVec2::new(y1, z1),
        DVec2::new(y0, z1),
    ]
}

/// Outline in (y, z) extruded along x from `x0` to `x1`.
fn along_x(
    part: &'static str,
    outer: &[DVec2],
    holes: &[Vec<DVec2>],
    x0: f64,
    x1: f64,
) -> Result<Mesh, ChurchError> {
    extrude(outer, holes, x0, x1, |q, d| DVec3::new(d, q.x, q.y))
        .map_err(|source| ChurchError::Outline { part, source })
}

fn block(part: &'static str, min: DVec3, max: DVec3) -> Result<Mesh, ChurchError> {
    along_x(part, &rect(min.y, max.y, min.z, max.z), &[], min.x, max.x)
}

impl ChurchModel {
    /// Builds the church for `p`.
    pub fn new(p: &ChurchParams) -> Result<Self, ChurchError> {
        check("hall_length", p.hall_length, 3.0, 30.0)?;
        check("hall_width", p.hall_width, 3.0, 20.0)?;
        check("wall_thickness", p.wall_thickness, 0.2, 1.5)?;
        check("eaves_height", p.eaves_height, 3.0, 15.0)?;
        check("roof_pitch_deg", p.roof_pitch_deg, 10.0, 50.0)?;
        check("roof_thickness", p.roof_thickness, 0.05, 0.5)?;
        check("roof_overhang", p.roof_overhang, 0.0, 1.0)?;
        check("parapet", p.parapet, 0.02, 1.0)?;
        check("door_width", p.door_width, 0.8, p.hall_width - 1.0)?;
        check("door_height", p.door_height, 1.8, 4.0)?;
        check("lintel_height", p.lintel_height, 0.1, 0.6)?;
        check("arch_radius_factor", p.arch_radius_factor, 0.5, 1.0)?;
        check("archivolt_width", p.archivolt_width, 0.1, 0.6)?;
        check("archivolt_depth", p.archivolt_depth, 0.05, 0.5)?;
        check("rose_radius", p.rose_radius, 0.1, 1.0)?;
        check("bell_gable_width", p.bell_gable_width, 0.6, 4.0)?;
        check("bell_gable_height", p.bell_gable_height, 0.8, 4.0)?;
        check("bell_openings", f64::from(p.bell_openings), 1.0, 2.0)?;
        check("bell_opening_width", p.bell_opening_width, 0.2, 1.0)?;
        check("floor_thickness", p.floor_thickness, 0.05, 0.5)?;
        check("ground_extent", p.ground_extent, 0.0, 200.0)?;
        check("arc_segments", f64::from(p.arc_segments), 4.0, 256.0)?;
        check(
            "altar_gap",
            p.altar_gap,
            0.0,
            p.hall_length - p.altar_size.x,
        )?;
        for (name, v) in [
            ("altar_size.x", p.altar_size.x),
            ("altar_size.y", p.altar_size.y),
        ] {
            check(name, v, 0.1, p.hall_width.min(p.hall_length) - 0.1)?;
        }
        check("altar_size.z", p.altar_size.z, 0.1, p.eaves_height - 0.5)?;

        let (l, w, t) = (p.hall_length, p.hall_width, p.wall_thickness);
        let (h, ft) = (p.eaves_height, p.floor_thickness);
        let tan = p.roof_pitch_deg.to_radians().tan();
        let dv = p.roof_thickness / p.roof_pitch_deg.to_radians().cos();
        let mid = 0.5 * w;
        let o = p.roof_overhang;
        let n = p.arc_segments;
        // Roof underside heights (south and north pitch).
        let zu_s = |y: f64| h + (y + t) * tan;
        let zu_n = |y: f64| h + (w + t - y) * tan;
        let ridge_underside = zu_s(mid);
        let ridge_top = ridge_underside + dv;

        // Façade: gable raised `parapet` above the roof top, flat top under the bell gable.
        let bw = p.bell_gable_width;
        check("bell_gable_width", bw, 0.6, w + 2.0 * t - 1.0)?;
        let z_flat = zu_s(mid - 0.5 * bw) + dv + p.parapet;
        let facade_outline = vec![
            DVec2::new(-t, -ft),
            DVec2::new(w + t, -ft),
            DVec2::new(w + t, h + dv + p.parapet),
            DVec2::new(mid + 0.5 * bw, z_flat),
            DVec2::new(mid - 0.5 * bw, z_flat),
            DVec2::new(-t, h + dv + p.parapet),
        ];
        let (yl, yr) = (mid - 0.5 * p.door_width, mid + 0.5 * p.door_width);
        let door = rect(yl, yr, 0.0, p.door_height);
        let z_s = p.door_height + p.lintel_height;
        let r = p.arch_radius_factor * p.door_width;
        let mut lunette = pointed_arch(yl, yr, z_s, r, n);
        let arch_apex = lunette
            .iter()
            .map(|q| q.y)
            .fold(f64::NEG_INFINITY, f64::max);
        lunette.dedup();
        let rose_center = DVec3::new(-0.5 * t, mid, p.rose_height);
        let rose: Vec<DVec2> = (0..4 * n)
            .map(|i| {
                let a = 2.0 * PI * f64::from(i) / f64::from(4 * n);
                DVec2::new(
                    mid + p.rose_radius * a.cos(),
                    p.rose_height + p.rose_radius * a.sin(),
                )
            })
            .collect();
        let aw = p.archivolt_width;
        let outer_apex = arch_apex + aw; // approximately; checked below against the rose
        check(
            "rose_height",
            p.rose_height,
            outer_apex + p.rose_radius + 0.1,
            h + dv + p.parapet - p.rose_radius - 0.1 + (mid + t) * tan,
        )?;
        let facade = along_x(
            "wall_facade",
            &facade_outline,
            &[door.clone(), lunette.clone(), rose],
            -t,
            0.0,
        )?;

        // Archivolt: a pointed band framing the door and lunette, standing on the ground.
        let mut portal = vec![DVec2::new(yl - aw, -ft)];
        portal.extend(pointed_arch(yl - aw, yr + aw, z_s, r + aw, n));
        portal.push(DVec2::new(yr + aw, -ft));
        portal.push(DVec2::new(yr, -ft));
        let mut inner = pointed_arch(yl, yr, z_s, r, n);
        inner.reverse();
        portal.extend(inner);
        portal.push(DVec2::new(yl, -ft));
        let portal_arch = along_x("portal_arch", &portal, &[], -t - p.archivolt_depth, -t)?;

        // Bell gable on the façade's flat top, with round-arched openings.
        let bh = p.bell_gable_height;
        let bell_outline = vec![
            DVec2::new(mid - 0.5 * bw, z_flat),
            DVec2::new(mid + 0.5 * bw, z_flat),
            DVec2::new(mid + 0.5 * bw, z_flat + bh),
            DVec2::new(mid, z_flat + bh + 0.5 * bw * tan),
            DVec2::new(mid - 0.5 * bw, z_flat + bh),
        ];
        let bo = p.bell_opening_width;
        let k = p.bell_openings;
        let pier = (bw - f64::from(k) * bo) / f64::from(k + 1);
        check(
            "bell_opening_width",
            bo,
            0.2,
            (bw - 0.2 * f64::from(k + 1)) / f64::from(k),
        )?;
        let (z0, z1) = (z_flat + 0.25, z_flat + bh - 0.15 - 0.5 * bo);
        check("bell_gable_height", bh, 0.8, 4.0)?;
        if z1 <= z0 + 0.2 {
            return Err(ChurchError::Parameter {
                name: "bell_gable_height",
                value: bh,
            });
        }
        let bell_openings: Vec<Vec<DVec2>> = (0..k)
            .map(|i| {
                let y0 = mid - 0.5 * bw + pier + f64::from(i) * (bo + pier);
                let mut ring = vec![DVec2::new(y0, z0), DVec2::new(y0 + bo, z0)];
                for s in 0..=n {
                    let a = PI * f64::from(s) / f64::from(n);
                    ring.push(DVec2::new(
                        y0 + 0.5 * bo + 0.5 * bo * a.cos(),
                        z1 + 0.5 * bo * a.sin(),
                    ));
                }
                ring
            })
            .collect();
        let bell_gable = along_x("bell_gable", &bell_outline, &bell_openings, -t, 0.0)?;

        // Side walls with tops sloping under the roof, apse wall with its gable.
        let south = vec![
            DVec2::new(-t, -ft),
            DVec2::new(0.0, -ft),
            DVec2::new(0.0, zu_s(0.0)),
            DVec2::new(-t, h),
        ];
        let north = vec![
            DVec2::new(w, -ft),
            DVec2::new(w + t, -ft),
            DVec2::new(w + t, h),
            DVec2::new(w, zu_n(w)),
        ];
        let apse = vec![
            DVec2::new(-t, -ft),
            DVec2::new(w + t, -ft),
            DVec2::new(w + t, h),
            DVec2::new(mid, ridge_underside),
            DVec2::new(-t, h),
        ];
        let roof_s = vec![
            DVec2::new(-t - o, zu_s(-t - o)),
            DVec2::new(mid, ridge_underside),
            DVec2::new(mid, ridge_top),
            DVec2::new(-t - o, zu_s(-t - o) + dv),
        ];
        let roof_n = vec![
            DVec2::new(mid, ridge_underside),
            DVec2::new(w + t + o, zu_n(w + t + o)),
            DVec2::new(w + t + o, zu_n(w + t + o) + dv),
            DVec2::new(mid, ridge_top),
        ];
        let roof_end = l + t + o;
        let a = p.altar_size;
        let altar_min = DVec3::new(l - p.altar_gap - a.x, mid - 0.5 * a.y, 0.0);

        let mut parts = vec![
            ("wall_facade", PartKind::Wall, facade),
            (
                "wall_south",
                PartKind::Wall,
                along_x("wall_south", &south, &[], 0.0, l)?,
            ),
            (
                "wall_north",
                PartKind::Wall,
                along_x("wall_north", &north, &[], 0.0, l)?,
            ),
            (
                "wall_apse",
                PartKind::Wall,
                along_x("wall_apse", &apse, &[], l, l + t)?,
            ),
            (
                "roof_south",
                PartKind::Roof,
                along_x("roof_south", &roof_s, &[], 0.0, roof_end)?,
            ),
            (
                "roof_north",
                PartKind::Roof,
                along_x("roof_north", &roof_n, &[], 0.0, roof_end)?,
            ),
            ("portal_arch", PartKind::Arch, portal_arch),
            ("bell_gable", PartKind::Wall, bell_gable),
            (
                "altar",
                PartKind::Furniture,
                block("altar", altar_min, altar_min + a)?,
            ),
            (
                "floor",
                PartKind::Slab,
                block("floor", DVec3::new(0.0, 0.0, -ft), DVec3::new(l, w, 0.0))?,
            ),
        ];
        if p.ground_extent > 0.0 {
            let g = p.ground_extent;
            parts.push((
                "ground",
                PartKind::Site,
                block(
                    "ground",
                    DVec3::new(-t - g, -t - g, -ft - 0.3),
                    DVec3::new(l + t + g, w + t + g, -ft),
                )?,
            ));
        }
        let walls = vec![
            WallFace {
                name: "wall_facade".into(),
                axis: 0,
                inner: 0.0,
                outer: -t,
            },
            WallFace {
                name: "wall_apse".into(),
                axis: 0,
                inner: l,
                outer: l + t,
            },
            WallFace {
                name: "wall_south".into(),
                axis: 1,
                inner: 0.0,
                outer: -t,
            },
            WallFace {
                name: "wall_north".into(),
                axis: 1,
                inner: w,
                outer: w + t,
            },
        ];
        Ok(Self {
            parts: parts
                .into_iter()
                .map(|(name, kind, mesh)| ChurchPart {
                    name: name.to_string(),
                    kind,
                    mesh,
                })
                .collect(),
            layout: ChurchLayout {
                interior: Aabb::new(DVec3::ZERO, DVec3::new(l, w, h)),
                wall_thickness: t,
                walls,
                door,
                lunette,
                rose_center,
                rose_radius: p.rose_radius,
                bell_openings,
                facade_outline,
                ridge_underside,
                ridge_top,
                arch_springing: z_s,
                arch_apex,
            },
        })
    }

    /// The part called `name`.
    pub fn part(&self, name: &str) -> Option<&ChurchPart> {
        self.parts.iter().find(|p| p.name == name)
    }

    /// Default scanner stations: two inside the hall and four outside (in front, at the front
    /// corners and behind one side), 1.6 m above the floor or the ground.
    pub fn default_stations(&self) -> Vec<DVec3> {
        let i = self.layout.interior;
        let (l, w) = (i.max.x, i.max.y);
        let ground = self.part("floor").map_or(0.0, |f| f.mesh.bbox().min.z);
        let zo = ground + 1.6;
        vec![
            DVec3::new(0.3 * l, 0.5 * w, 1.6),
            DVec3::new(0.7 * l, 0.3 * w, 1.6),
            DVec3::new(-6.0, 0.5 * w, zo),
            DVec3::new(-4.0, -4.0, zo),
            DVec3::new(-4.0, w + 4.0, zo),
            DVec3::new(l + 4.0, -3.0, zo),
        ]
    }
}
