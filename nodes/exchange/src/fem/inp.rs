//! The CalculiX / Abaqus `.inp` writer: validates and numbers a [`FemModel`], then streams the keyword blocks.

use super::{
    Boundary, ElementType, FemError, FemMaterial, FemModel, FemSummary, PartKind, PartSummary,
    ShellOrder, Step, TetElements,
};
use glam::DVec3;
use montedoro_geom::plane::newell_normal;
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

/// Largest node or element number the format allows.
const MAX_ID: usize = i32::MAX as usize;

/// Writes `model` to `path` as a CalculiX / Abaqus input file, atomically (temporary file in the same directory,
/// then rename). The model is validated before anything is written.
pub fn write_inp(path: &Path, model: &FemModel) -> Result<FemSummary, FemError> {
    let prepared = prepare(model)?;
    let mut bytes = 0u64;
    montedoro_geom::io::atomic::write_atomic(path, |w| {
        let mut cw = CountingWriter { inner: w, bytes: 0 };
        emit(&mut cw, model, &prepared)?;
        bytes = cw.bytes;
        Ok(())
    })
    .map_err(|source| FemError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(prepared.summary(bytes))
}

/// Writes `model` as a CalculiX / Abaqus input file to any writer (buffer it: the writer issues one small write
/// per line). The model is validated before anything is written; `path` only names the target in I/O errors.
pub fn write_inp_to<W: Write>(w: W, model: &FemModel, path: &Path) -> Result<FemSummary, FemError> {
    let prepared = prepare(model)?;
    let mut cw = CountingWriter { inner: w, bytes: 0 };
    emit(&mut cw, model, &prepared).map_err(|source| FemError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    cw.inner.flush().map_err(|source| FemError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(prepared.summary(cw.bytes))
}

struct CountingWriter<W> {
    inner: W,
    bytes: u64,
}

impl<W: Write> Write for CountingWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// One shell element cut from a face: its type and corner vertices (local indices).
#[derive(Clone, Copy)]
struct ShellElem {
    ty: ElementType,
    corners: [u32; 4],
}

impl ShellElem {
    fn corners(&self) -> &[u32] {
        if self.ty.nodes() == 3 || self.ty.nodes() == 6 {
            &self.corners[..3]
        } else {
            &self.corners[..]
        }
    }
}

/// The shell elements of one face: a triangle, a quad, or a fan of triangles for a larger polygon.
fn shell_elements(face: &[u32], quadratic: bool) -> impl Iterator<Item = ShellElem> + '_ {
    let (tri, quad) = if quadratic {
        (ElementType::S6, ElementType::S8R)
    } else {
        (ElementType::S3, ElementType::S4)
    };
    let n = face.len();
    let is_quad = n == 4;
    let count = if is_quad { 1 } else { n.saturating_sub(2) };
    (0..count).map(move |k| {
        if is_quad {
            ShellElem {
                ty: quad,
                corners: [face[0], face[1], face[2], face[3]],
            }
        } else {
            ShellElem {
                ty: tri,
                corners: [face[0], face[k + 1], face[k + 2], face[0]],
            }
        }
    })
}

fn is_quadratic_shell(t: ElementType) -> bool {
    matches!(t, ElementType::S6 | ElementType::S8R)
}

/// A part after validation and numbering.
struct Part {
    elset: String,
    material: usize,
    shell: Option<(f64, bool)>,
    /// Vertices of the parts before this one.
    offset: usize,
    /// Which local vertices some element uses.
    used: Vec<bool>,
    /// Local edge (min, max) → midside node number (quadratic shells).
    edges: HashMap<(u32, u32), u32>,
    first_element: u32,
    elements: usize,
    types: Vec<(ElementType, usize)>,
    area: f64,
    volume: f64,
    mass: f64,
}

struct Prepared {
    parts: Vec<Part>,
    materials: Vec<(String, FemMaterial)>,
    /// Midside nodes in number order: (part, local a, local b).
    mids: Vec<(usize, u32, u32)>,
    /// Vertices of all parts (first midside node number − 1).
    vertices: usize,
    nodes_written: usize,
    /// Fixed node numbers, ascending, each with "is a shell node".
    fixed: Vec<(u32, bool)>,
    fixed_name: String,
    fixed_mass: f64,
}

impl Prepared {
    fn summary(&self, bytes: u64) -> FemSummary {
        let mut by_type: std::collections::BTreeMap<ElementType, usize> = Default::default();
        for p in &self.parts {
            for &(t, n) in &p.types {
                *by_type.entry(t).or_default() += n;
            }
        }
        FemSummary {
            nodes: self.nodes_written,
            midside_nodes: self.mids.len(),
            elements: by_type.into_iter().filter(|(_, n)| *n > 0).collect(),
            fixed_nodes: self.fixed.len(),
            total_mass: self.parts.iter().map(|p| p.mass).sum(),
            fixed_mass: self.fixed_mass,
            parts: self
                .parts
                .iter()
                .map(|p| PartSummary {
                    elset: p.elset.clone(),
                    material: self.materials[p.material].0.clone(),
                    element_range: (p.elements > 0)
                        .then(|| (p.first_element, p.first_element + p.elements as u32 - 1)),
                    area: p.area,
                    volume: p.volume,
                    mass: p.mass,
                })
                .collect(),
            bytes,
        }
    }
}

/// Upper-case `[A-Z0-9_]` name, starting with a letter, at most 60 characters.
fn sanitize(name: &str, fallback: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_uppercase()
            } else {
                '_'
            }
        })
        .take(60)
        .collect();
    if s.is_empty() {
        s = fallback.to_string();
    }
    if !s.starts_with(|c: char| c.is_ascii_alphabetic()) {
        s.insert_str(0, "P_");
    }
    s
}

fn unique(base: String, taken: &mut Vec<String>) -> String {
    let mut name = base.clone();
    let mut k = 2;
    while taken.contains(&name) {
        name = format!("{base}_{k}");
        k += 1;
    }
    taken.push(name.clone());
    name
}

fn check_value(part: &str, what: &'static str, value: f64, ok: bool) -> Result<(), FemError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(FemError::BadValue {
            part: part.to_string(),
            what,
            value,
        })
    }
}

/// Gauss points and weights on [-1, 1].
const GAUSS2: [(f64, f64); 2] = [
    (-0.577_350_269_189_625_8, 1.0),
    (0.577_350_269_189_625_8, 1.0),
];
const GAUSS3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

/// Area of a bilinear quad and the integrals of its nodal shape functions: `(area, corner integrals,
/// midside integrals)`, the midside ones for the 8-node serendipity element on the same geometry.
fn quad_integrals(p: [DVec3; 4], serendipity: bool) -> (f64, [f64; 4], [f64; 4]) {
    const XI: [(f64, f64); 4] = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let mut area = 0.0;
    let mut corner = [0.0; 4];
    let mut mid = [0.0; 4];
    let rule: &[(f64, f64)] = if serendipity { &GAUSS3 } else { &GAUSS2 };
    for &(x, wx) in rule {
        for &(y, wy) in rule {
            let mut dxi = DVec3::ZERO;
            let mut deta = DVec3::ZERO;
            for (i, &(a, b)) in XI.iter().enumerate() {
                dxi += p[i] * (0.25 * a * (1.0 + b * y));
                deta += p[i] * (0.25 * b * (1.0 + a * x));
            }
            let w = wx * wy * dxi.cross(deta).length();
            area += w;
            for (i, &(a, b)) in XI.iter().enumerate() {
                let bilinear = 0.25 * (1.0 + a * x) * (1.0 + b * y);
                corner[i] += w * if serendipity {
                    bilinear * (a * x + b * y - 1.0)
                } else {
                    bilinear
                };
            }
            if serendipity {
                // Midsides of edges 0-1 (η = −1), 1-2 (ξ = 1), 2-3 (η = 1), 3-0 (ξ = −1).
                mid[0] += w * 0.5 * (1.0 - x * x) * (1.0 - y);
                mid[1] += w * 0.5 * (1.0 + x) * (1.0 - y * y);
                mid[2] += w * 0.5 * (1.0 - x * x) * (1.0 + y);
                mid[3] += w * 0.5 * (1.0 - x) * (1.0 - y * y);
            }
        }
    }
    (area, corner, mid)
}

fn edge_key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// Edges of a shell element in Abaqus midside order.
fn element_edges(corners: &[u32]) -> impl Iterator<Item = (u32, u32)> + '_ {
    let n = corners.len();
    (0..n).map(move |k| (corners[k], corners[(k + 1) % n]))
}

/// Disjoint-set forest over local vertices.
struct Dsu(Vec<u32>);

impl Dsu {
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let up = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = up;
            x = up;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.0[hi as usize] = lo;
        }
    }
}

fn tet_volume(p: [DVec3; 4]) -> f64 {
    (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]) / 6.0
}

fn prepare(model: &FemModel) -> Result<Prepared, FemError> {
    let Step::StaticLinear = model.step;
    if let Some(g) = model.gravity
        && !g.is_finite()
    {
        return Err(FemError::NonFinite { what: "gravity" });
    }
    if let Boundary::FixedBelowZ(z) = model.boundary
        && !z.is_finite()
    {
        return Err(FemError::NonFinite {
            what: "fixing height",
        });
    }
    let mut taken = Vec::new();
    let mut materials: Vec<(String, FemMaterial, String)> = Vec::new();
    let mut parts = Vec::with_capacity(model.parts.len());
    let mut offset = 0usize;
    let mut next_element = 1usize;
    let mut mids: Vec<(usize, u32, u32)> = Vec::new();
    let vertices: usize = model.parts.iter().map(|p| p.vertex_count()).sum();
    if vertices >= MAX_ID {
        return Err(FemError::TooLarge);
    }
    for (pi, fp) in model.parts.iter().enumerate() {
        let name = &fp.name;
        let m = &fp.material;
        check_value(
            name,
            "young_modulus",
            m.young_modulus,
            m.young_modulus > 0.0,
        )?;
        check_value(
            name,
            "poisson_ratio",
            m.poisson_ratio,
            m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5,
        )?;
        check_value(name, "density", m.density, m.density >= 0.0)?;
        let mat_name = sanitize(&m.name, "MATERIAL");
        let material = match materials.iter().position(|(n, _, _)| *n == mat_name) {
            Some(i) => {
                let (_, known, first) = &materials[i];
                if known.young_modulus != m.young_modulus
                    || known.poisson_ratio != m.poisson_ratio
                    || known.density != m.density
                {
                    return Err(FemError::MaterialConflict {
                        name: mat_name,
                        first: first.clone(),
                        second: name.clone(),
                    });
                }
                i
            }
            None => {
                materials.push((mat_name, m.clone(), name.clone()));
                materials.len() - 1
            }
        };
        let elset = unique(sanitize(name, "PART"), &mut taken);
        let first_element = next_element as u32;
        let mut part = Part {
            elset,
            material,
            shell: None,
            offset,
            used: vec![false; fp.vertex_count()],
            edges: HashMap::new(),
            first_element,
            elements: 0,
            types: Vec::new(),
            area: 0.0,
            volume: 0.0,
            mass: 0.0,
        };
        match &fp.kind {
            PartKind::Shell { thickness } => {
                check_value(name, "thickness", *thickness, *thickness > 0.0)?;
                let mesh = &fp.mesh;
                mesh.validate().map_err(|source| FemError::Mesh {
                    part: name.clone(),
                    source,
                })?;
                if !mesh.origin.is_finite() {
                    return Err(FemError::NonFiniteNode {
                        part: name.clone(),
                        index: 0,
                    });
                }
                let quadratic = match model.shell_order {
                    ShellOrder::Linear => false,
                    ShellOrder::Quadratic => true,
                    ShellOrder::Auto => mesh.faces.iter().any(|f| f.len() != 4),
                };
                let diag = mesh.bbox().diagonal();
                let tiny = 1e-12 * diag * diag;
                let mut counts = [0usize; 2];
                for (fi, face) in mesh.faces.iter().enumerate() {
                    for e in shell_elements(face, quadratic) {
                        let c = e.corners();
                        let p: Vec<DVec3> = c.iter().map(|&v| mesh.positions[v as usize]).collect();
                        let area = if c.len() == 3 {
                            0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length()
                        } else {
                            quad_integrals([p[0], p[1], p[2], p[3]], false).0
                        };
                        let repeated = (1..c.len()).any(|i| c[..i].contains(&c[i]));
                        if repeated || area.is_nan() || area <= tiny {
                            return Err(FemError::DegenerateFace {
                                part: name.clone(),
                                face: fi,
                                area,
                            });
                        }
                        part.area += area;
                        counts[usize::from(c.len() == 4)] += 1;
                        for &v in c {
                            part.used[v as usize] = true;
                        }
                        if quadratic {
                            for (a, b) in element_edges(c) {
                                let key = edge_key(a, b);
                                if let std::collections::hash_map::Entry::Vacant(slot) =
                                    part.edges.entry(key)
                                {
                                    let id = 1 + vertices + mids.len();
                                    if id > MAX_ID {
                                        return Err(FemError::TooLarge);
                                    }
                                    slot.insert(id as u32);
                                    mids.push((pi, key.0, key.1));
                                }
                            }
                        }
                    }
                }
                let (tri, quad) = if quadratic {
                    (ElementType::S6, ElementType::S8R)
                } else {
                    (ElementType::S3, ElementType::S4)
                };
                part.types = vec![(quad, counts[1]), (tri, counts[0])];
                part.elements = counts[0] + counts[1];
                part.volume = part.area * thickness;
                part.shell = Some((*thickness, quadratic));
            }
            PartKind::Solid { volume } => {
                if let Some(index) = volume.positions.iter().position(|p| !p.is_finite()) {
                    return Err(FemError::NonFiniteNode {
                        part: name.clone(),
                        index,
                    });
                }
                if !volume.origin.is_finite() {
                    return Err(FemError::NonFiniteNode {
                        part: name.clone(),
                        index: 0,
                    });
                }
                let n = volume.positions.len();
                for ei in 0..volume.tets.len() {
                    let Some(e) = volume.tets.element(ei) else {
                        break;
                    };
                    if let Some(&bad) = e.iter().find(|&&v| v as usize >= n) {
                        return Err(FemError::TetIndex {
                            part: name.clone(),
                            element: ei,
                            node: bad,
                            nodes: n,
                        });
                    }
                    let p = [0, 1, 2, 3].map(|k| volume.positions[e[k] as usize]);
                    let v = tet_volume(p);
                    let scale = (p[1] - p[0])
                        .length()
                        .max((p[2] - p[0]).length())
                        .max((p[3] - p[0]).length());
                    if v.is_nan() || v <= 1e-12 * scale * scale * scale {
                        return Err(FemError::InvertedTet {
                            part: name.clone(),
                            element: ei,
                            volume: v,
                        });
                    }
                    part.volume += v;
                    for &k in e {
                        part.used[k as usize] = true;
                    }
                }
                let ty = match volume.tets {
                    TetElements::Linear(_) => ElementType::C3D4,
                    TetElements::Quadratic(_) => ElementType::C3D10,
                };
                part.elements = volume.tets.len();
                part.types = vec![(ty, part.elements)];
            }
        }
        part.mass = part.volume * m.density;
        next_element += part.elements;
        if next_element > MAX_ID + 1 {
            return Err(FemError::TooLarge);
        }
        offset += fp.vertex_count();
        parts.push(part);
    }
    let materials: Vec<(String, FemMaterial)> =
        materials.into_iter().map(|(n, m, _)| (n, m)).collect();
    if parts.iter().all(|p| p.elements == 0) {
        return Err(FemError::Empty);
    }
    let nodes_written = parts
        .iter()
        .map(|p| p.used.iter().filter(|&&u| u).count())
        .sum::<usize>()
        + mids.len();

    // Fixed nodes.
    let abs_pos = |pi: usize, v: u32| -> DVec3 {
        let fp = &model.parts[pi];
        match &fp.kind {
            PartKind::Shell { .. } => fp.mesh.origin + fp.mesh.positions[v as usize],
            PartKind::Solid { volume } => volume.origin + volume.positions[v as usize],
        }
    };
    let mut fixed: Vec<(u32, bool)> = Vec::new();
    let fixed_name;
    match &model.boundary {
        Boundary::None => fixed_name = String::from("FIXED"),
        Boundary::FixedBelowZ(z) => {
            fixed_name = String::from("FIXED");
            for (pi, p) in parts.iter().enumerate() {
                for (v, _) in p.used.iter().enumerate().filter(|(_, u)| **u) {
                    if abs_pos(pi, v as u32).z <= *z {
                        fixed.push(((1 + p.offset + v) as u32, p.shell.is_some()));
                    }
                }
            }
            for (k, &(pi, a, b)) in mids.iter().enumerate() {
                let mid = 0.5 * (abs_pos(pi, a) + abs_pos(pi, b));
                if mid.z <= *z {
                    fixed.push(((1 + vertices + k) as u32, true));
                }
            }
        }
        Boundary::FixedNodeSet(name, ids) => {
            fixed_name = sanitize(name, "FIXED");
            let mut ids = ids.clone();
            ids.sort_unstable();
            ids.dedup();
            for id in ids {
                let unknown = || FemError::UnknownNode {
                    set: name.clone(),
                    node: id,
                };
                let idx = (id as usize).checked_sub(1).ok_or_else(unknown)?;
                if idx < vertices {
                    let pi = parts.partition_point(|p| p.offset <= idx) - 1;
                    let p = &parts[pi];
                    if !p.used.get(idx - p.offset).copied().unwrap_or(false) {
                        return Err(unknown());
                    }
                    fixed.push((id, p.shell.is_some()));
                } else if idx - vertices < mids.len() {
                    fixed.push((id, true));
                } else {
                    return Err(unknown());
                }
            }
        }
    }
    fixed.sort_unstable();
    // A midside node between two fixed corners is fixed too (a clamped edge stays clamped).
    if !fixed.is_empty() {
        let mut extra = Vec::new();
        for (k, &(pi, a, b)) in mids.iter().enumerate() {
            let id = (1 + vertices + k) as u32;
            let corner = |v: u32| (1 + parts[pi].offset + v as usize) as u32;
            let has = |id: u32| fixed.binary_search_by_key(&id, |f| f.0).is_ok();
            if !has(id) && has(corner(a)) && has(corner(b)) {
                extra.push((id, true));
            }
        }
        fixed.extend(extra);
        fixed.sort_unstable();
    }

    // Every connected piece needs a fixed node; and the consistent gravity share of the fixed nodes.
    let is_fixed = |id: usize| fixed.binary_search_by_key(&(id as u32), |f| f.0).is_ok();
    let mut fixed_mass = 0.0;
    for (pi, p) in parts.iter().enumerate() {
        let fp = &model.parts[pi];
        let density = fp.material.density;
        let mut dsu = Dsu((0..p.used.len() as u32).collect());
        let mut anchored = vec![false; p.used.len()];
        let corner_fixed = |v: u32| is_fixed(1 + p.offset + v as usize);
        match &fp.kind {
            PartKind::Shell { thickness } => {
                let quadratic = p.shell.is_some_and(|(_, q)| q);
                let mesh = &fp.mesh;
                for face in mesh.faces.iter() {
                    for e in shell_elements(face, quadratic) {
                        let c = e.corners();
                        for w in c.windows(2) {
                            dsu.union(w[0], w[1]);
                        }
                        let pos: Vec<DVec3> =
                            c.iter().map(|&v| mesh.positions[v as usize]).collect();
                        let mid_ids: Vec<usize> = if quadratic {
                            element_edges(c)
                                .map(|(a, b)| {
                                    p.edges.get(&edge_key(a, b)).map_or(0, |&id| id as usize)
                                })
                                .collect()
                        } else {
                            Vec::new()
                        };
                        for (k, &id) in mid_ids.iter().enumerate() {
                            if is_fixed(id) {
                                anchored[c[k] as usize] = true;
                            }
                        }
                        let rho_t = density * thickness;
                        let (corner, mid): (Vec<f64>, Vec<f64>) = match e.ty {
                            ElementType::S3 | ElementType::S6 => {
                                let a = 0.5 * (pos[1] - pos[0]).cross(pos[2] - pos[0]).length();
                                if e.ty == ElementType::S3 {
                                    (vec![a / 3.0; 3], Vec::new())
                                } else {
                                    (vec![0.0; 3], vec![a / 3.0; 3])
                                }
                            }
                            _ => {
                                let (_, cq, mq) = quad_integrals(
                                    [pos[0], pos[1], pos[2], pos[3]],
                                    e.ty == ElementType::S8R,
                                );
                                (cq.to_vec(), mq.to_vec())
                            }
                        };
                        for (k, &v) in c.iter().enumerate() {
                            if corner_fixed(v) {
                                fixed_mass += rho_t * corner[k];
                            }
                        }
                        for (k, &id) in mid_ids.iter().enumerate() {
                            if is_fixed(id) {
                                fixed_mass += rho_t * mid.get(k).copied().unwrap_or(0.0);
                            }
                        }
                    }
                }
            }
            PartKind::Solid { volume } => {
                for ei in 0..volume.tets.len() {
                    let Some(e) = volume.tets.element(ei) else {
                        break;
                    };
                    for w in e.windows(2) {
                        dsu.union(w[0], w[1]);
                    }
                    let pos = [0, 1, 2, 3].map(|k| volume.positions[e[k] as usize]);
                    let v = tet_volume(pos) * density;
                    let (corner, mid) = if e.len() == 4 {
                        (0.25, 0.0)
                    } else {
                        (-0.05, 0.2)
                    };
                    for (k, &n) in e.iter().enumerate() {
                        if corner_fixed(n) {
                            fixed_mass += v * if k < 4 { corner } else { mid };
                        }
                    }
                }
            }
        }
        if matches!(model.boundary, Boundary::None) {
            continue;
        }
        for v in 0..p.used.len() as u32 {
            if p.used[v as usize] && (corner_fixed(v) || anchored[v as usize]) {
                let r = dsu.find(v);
                anchored[r as usize] = true;
            }
        }
        let mut sizes: HashMap<u32, (usize, u32)> = HashMap::new();
        for v in 0..p.used.len() as u32 {
            if p.used[v as usize] {
                let r = dsu.find(v);
                let e = sizes.entry(r).or_insert((0, v));
                e.0 += 1;
            }
        }
        let mut roots: Vec<(u32, (usize, u32))> = sizes.into_iter().collect();
        roots.sort_unstable();
        if let Some((_, (nodes, v))) = roots.iter().find(|(r, _)| !anchored[*r as usize]) {
            return Err(FemError::Unsupported {
                part: fp.name.clone(),
                nodes: *nodes,
                node: (1 + p.offset + *v as usize) as u32,
            });
        }
    }

    Ok(Prepared {
        parts,
        materials,
        mids,
        vertices,
        nodes_written,
        fixed,
        fixed_name,
        fixed_mass,
    })
}

/// A real in at most 20 characters (CalculiX reads numeric fields of up to 20 characters): the shortest
/// round-trip form when it fits, else scientific notation with as many digits as fit.
struct Real(f64);

impl std::fmt::Display for Real {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let short = format!("{:?}", self.0);
        if short.len() <= 20 {
            return f.write_str(&short);
        }
        for digits in (1..=16).rev() {
            let s = format!("{:.digits$e}", self.0);
            if s.len() <= 20 {
                return f.write_str(&s);
            }
        }
        write!(f, "{:e}", self.0)
    }
}

/// Writes node numbers 16 to a line, each line ending in a comma.
fn write_id_list(w: &mut impl Write, ids: impl Iterator<Item = u32>) -> std::io::Result<()> {
    let mut k = 0;
    for id in ids {
        if k > 0 && k % 16 == 0 {
            writeln!(w)?;
        }
        write!(w, "{id},")?;
        k += 1;
    }
    if k > 0 {
        writeln!(w)?;
    }
    Ok(())
}

fn emit(w: &mut impl Write, model: &FemModel, pr: &Prepared) -> std::io::Result<()> {
    let heading: String = model
        .heading
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    writeln!(w, "*HEADING")?;
    writeln!(w, "{heading}")?;
    writeln!(
        w,
        "** Units: m, Pa, kg/m^3, N. {} nodes, {} elements.",
        pr.nodes_written,
        pr.parts.iter().map(|p| p.elements).sum::<usize>()
    )?;
    writeln!(w, "*NODE, NSET=ALLNODES")?;
    for (pi, p) in pr.parts.iter().enumerate() {
        let fp = &model.parts[pi];
        let (origin, positions) = match &fp.kind {
            PartKind::Shell { .. } => (fp.mesh.origin, &fp.mesh.positions),
            PartKind::Solid { volume } => (volume.origin, &volume.positions),
        };
        for (v, q) in positions.iter().enumerate() {
            if p.used[v] {
                let a = origin + *q;
                writeln!(
                    w,
                    "{}, {}, {}, {}",
                    1 + p.offset + v,
                    Real(a.x),
                    Real(a.y),
                    Real(a.z)
                )?;
            }
        }
    }
    for (k, &(pi, a, b)) in pr.mids.iter().enumerate() {
        let fp = &model.parts[pi];
        let m =
            fp.mesh.origin + 0.5 * (fp.mesh.positions[a as usize] + fp.mesh.positions[b as usize]);
        writeln!(
            w,
            "{}, {}, {}, {}",
            1 + pr.vertices + k,
            Real(m.x),
            Real(m.y),
            Real(m.z)
        )?;
    }
    for (pi, p) in pr.parts.iter().enumerate() {
        let fp = &model.parts[pi];
        let node = |v: u32| 1 + p.offset + v as usize;
        match &fp.kind {
            PartKind::Shell { .. } => {
                let quadratic = p.shell.is_some_and(|(_, q)| q);
                for &(ty, count) in &p.types {
                    if count == 0 {
                        continue;
                    }
                    writeln!(w, "*ELEMENT, TYPE={}, ELSET={}", ty.as_str(), p.elset)?;
                    let mut id = p.first_element as usize;
                    for face in fp.mesh.faces.iter() {
                        for e in shell_elements(face, quadratic) {
                            if e.ty == ty {
                                write!(w, "{id}")?;
                                let c = e.corners();
                                for &v in c {
                                    write!(w, ", {}", node(v))?;
                                }
                                if is_quadratic_shell(ty) {
                                    for (a, b) in element_edges(c) {
                                        let mid = p.edges.get(&edge_key(a, b)).copied();
                                        write!(w, ", {}", mid.unwrap_or(0))?;
                                    }
                                }
                                writeln!(w)?;
                            }
                            id += 1;
                        }
                    }
                }
                // Every element node gets its element's own normal. CalculiX expands shells into
                // bricks along nodal normals; averaged normals invert the bricks where a thin, sharply
                // curved surface (a statue's fingers and folds) turns within a thickness, and it splits
                // nodes whose element normals differ itself.
                writeln!(w, "*NORMAL")?;
                let mut id = p.first_element as usize;
                for face in fp.mesh.faces.iter() {
                    for e in shell_elements(face, quadratic) {
                        let c = e.corners();
                        let corners: Vec<DVec3> =
                            c.iter().map(|&v| fp.mesh.positions[v as usize]).collect();
                        let n = newell_normal(&corners);
                        if n.length() > 0.0 {
                            let n = n.normalize();
                            let mids: Vec<u32> = if is_quadratic_shell(e.ty) {
                                element_edges(c)
                                    .filter_map(|(a, b)| p.edges.get(&edge_key(a, b)).copied())
                                    .collect()
                            } else {
                                Vec::new()
                            };
                            let ids = c
                                .iter()
                                .map(|&v| node(v))
                                .chain(mids.iter().map(|&m| m as usize));
                            for nid in ids {
                                writeln!(
                                    w,
                                    "{id}, {nid}, {}, {}, {}",
                                    Real(n.x),
                                    Real(n.y),
                                    Real(n.z)
                                )?;
                            }
                        }
                        id += 1;
                    }
                }
            }
            PartKind::Solid { volume } => {
                if volume.tets.is_empty() {
                    continue;
                }
                let ty = p.types.first().map_or(ElementType::C3D4, |t| t.0);
                writeln!(w, "*ELEMENT, TYPE={}, ELSET={}", ty.as_str(), p.elset)?;
                for ei in 0..volume.tets.len() {
                    let Some(e) = volume.tets.element(ei) else {
                        break;
                    };
                    write!(w, "{}", p.first_element as usize + ei)?;
                    for &v in e {
                        write!(w, ", {}", node(v))?;
                    }
                    writeln!(w)?;
                }
            }
        }
    }
    for (name, m) in &pr.materials {
        writeln!(w, "*MATERIAL, NAME={name}")?;
        writeln!(w, "*ELASTIC")?;
        writeln!(w, "{}, {}", Real(m.young_modulus), Real(m.poisson_ratio))?;
        writeln!(w, "*DENSITY")?;
        writeln!(w, "{}", Real(m.density))?;
    }
    for p in &pr.parts {
        if p.elements == 0 {
            continue;
        }
        let mat = &pr.materials[p.material].0;
        match p.shell {
            Some((t, _)) => {
                writeln!(w, "*SHELL SECTION, ELSET={}, MATERIAL={mat}", p.elset)?;
                writeln!(w, "{}", Real(t))?;
            }
            None => writeln!(w, "*SOLID SECTION, ELSET={}, MATERIAL={mat}", p.elset)?,
        }
    }
    let supported = !matches!(model.boundary, Boundary::None) && !pr.fixed.is_empty();
    if supported {
        let name = &pr.fixed_name;
        writeln!(w, "*NSET, NSET={name}")?;
        write_id_list(w, pr.fixed.iter().map(|f| f.0))?;
        let shells = pr.fixed.iter().filter(|f| f.1).count();
        let mixed = shells > 0 && shells < pr.fixed.len();
        if mixed {
            writeln!(w, "*NSET, NSET={name}_SHELL")?;
            write_id_list(w, pr.fixed.iter().filter(|f| f.1).map(|f| f.0))?;
            writeln!(w, "*NSET, NSET={name}_SOLID")?;
            write_id_list(w, pr.fixed.iter().filter(|f| !f.1).map(|f| f.0))?;
            writeln!(w, "*BOUNDARY")?;
            writeln!(w, "{name}_SHELL, 1, 6")?;
            writeln!(w, "{name}_SOLID, 1, 3")?;
        } else {
            writeln!(w, "*BOUNDARY")?;
            writeln!(w, "{name}, 1, {}", if shells > 0 { 6 } else { 3 })?;
        }
    }
    writeln!(w, "*STEP")?;
    writeln!(w, "*STATIC")?;
    if let Some(g) = model.gravity {
        let mag = g.length();
        if mag > 0.0 {
            let d = g / mag;
            writeln!(w, "*DLOAD")?;
            for p in pr.parts.iter().filter(|p| p.elements > 0) {
                writeln!(
                    w,
                    "{}, GRAV, {}, {}, {}, {}",
                    p.elset,
                    Real(mag),
                    Real(d.x),
                    Real(d.y),
                    Real(d.z)
                )?;
            }
        }
    }
    writeln!(w, "*NODE FILE")?;
    writeln!(w, "U")?;
    writeln!(w, "*EL FILE")?;
    writeln!(w, "S")?;
    writeln!(w, "*NODE PRINT, NSET=ALLNODES")?;
    writeln!(w, "U")?;
    if supported {
        writeln!(w, "*NODE PRINT, NSET={}, TOTALS=YES", pr.fixed_name)?;
        writeln!(w, "RF")?;
    }
    writeln!(w, "*END STEP")?;
    Ok(())
}
