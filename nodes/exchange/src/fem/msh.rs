//! Reader for the tetrahedra of gmsh MSH 2.2 ASCII files (the solid-element route: our STEP → gmsh → here).

use super::{FemError, TetElements, TetMesh};
use glam::DVec3;
use std::collections::HashMap;
use std::io::BufRead;
use std::path::Path;

/// gmsh element type numbers.
const TET4: u32 = 4;
const TET10: u32 = 11;

/// Reads the 4-node (gmsh type 4) or 10-node (type 11) tetrahedra of a gmsh MSH 2.2 ASCII file (write it with
/// `Mesh.MshFileVersion = 2.2`) into a [`TetMesh`] with origin zero; other element types (points, lines,
/// triangles) are skipped. Nodes are kept in file order (0-based), unused ones included. gmsh's 10-node order is
/// mapped to Abaqus C3D10 (gmsh's last two midside nodes swap), and a tetrahedron with negative volume is
/// reoriented (corners 1 and 2 swap, with their midside nodes). A mix of 4- and 10-node tetrahedra, binary
/// files, unknown node ids, NaN coordinates and malformed lines are errors naming the line.
pub fn read_msh_tets(path: &Path) -> Result<TetMesh, FemError> {
    let file = std::fs::File::open(path).map_err(|source| FemError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file_len = file.metadata().map(|m| m.len()).unwrap_or(0) as usize;
    let mut lines = std::io::BufReader::new(file).lines().enumerate();
    let err = |line: usize, message: String| FemError::Parse {
        path: path.to_path_buf(),
        line,
        message,
    };
    let next = |lines: &mut std::iter::Enumerate<std::io::Lines<_>>| -> Result<Option<(usize, String)>, FemError> {
        match lines.next() {
            None => Ok(None),
            Some((i, Ok(l))) => Ok(Some((i + 1, l))),
            Some((_, Err(source))) => Err(FemError::Io {
                path: path.to_path_buf(),
                source,
            }),
        }
    };
    let mut positions: Vec<DVec3> = Vec::new();
    let mut ids: HashMap<u64, u32> = HashMap::new();
    let mut tet4: Vec<[u32; 4]> = Vec::new();
    let mut tet10: Vec<[u32; 10]> = Vec::new();
    let mut seen_format = false;
    let mut last_line = 0;
    while let Some((no, line)) = next(&mut lines)? {
        last_line = no;
        let t = line.trim();
        match t {
            "$MeshFormat" => {
                let (no, l) =
                    next(&mut lines)?.ok_or_else(|| err(no, "missing format line".into()))?;
                let mut it = l.split_whitespace();
                let version = it.next().unwrap_or("");
                let binary = it.next().unwrap_or("");
                if !version.starts_with("2.") {
                    return Err(err(no, format!("MSH version {version} (need 2.2 ASCII)")));
                }
                if binary != "0" {
                    return Err(err(no, "binary MSH (need ASCII)".into()));
                }
                seen_format = true;
            }
            "$Nodes" => {
                let (no, l) =
                    next(&mut lines)?.ok_or_else(|| err(no, "missing node count".into()))?;
                let n: usize = l
                    .trim()
                    .parse()
                    .map_err(|_| err(no, format!("bad node count `{}`", l.trim())))?;
                let cap = n.min(file_len / 8);
                positions.reserve(cap);
                ids.reserve(cap);
                for _ in 0..n {
                    let (no, l) = next(&mut lines)?
                        .ok_or_else(|| err(no, "file ends inside $Nodes".into()))?;
                    let v: Vec<&str> = l.split_whitespace().collect();
                    let bad = || err(no, format!("bad node line `{}`", l.trim()));
                    if v.len() != 4 {
                        return Err(bad());
                    }
                    let id: u64 = v[0].parse().map_err(|_| bad())?;
                    let mut p = [0.0; 3];
                    for (c, s) in p.iter_mut().zip(&v[1..]) {
                        *c = s.parse().map_err(|_| bad())?;
                    }
                    let p = DVec3::from_array(p);
                    if !p.is_finite() {
                        return Err(err(no, format!("node {id} has a non-finite coordinate")));
                    }
                    if positions.len() >= u32::MAX as usize {
                        return Err(FemError::TooLarge);
                    }
                    if ids.insert(id, positions.len() as u32).is_some() {
                        return Err(err(no, format!("node {id} defined twice")));
                    }
                    positions.push(p);
                }
            }
            "$Elements" => {
                let (no, l) =
                    next(&mut lines)?.ok_or_else(|| err(no, "missing element count".into()))?;
                let n: usize = l
                    .trim()
                    .parse()
                    .map_err(|_| err(no, format!("bad element count `{}`", l.trim())))?;
                for _ in 0..n {
                    let (no, l) = next(&mut lines)?
                        .ok_or_else(|| err(no, "file ends inside $Elements".into()))?;
                    let bad =
                        |what: &str| err(no, format!("{what} in element line `{}`", l.trim()));
                    let v: Vec<u64> = l
                        .split_whitespace()
                        .map(|s| s.parse::<u64>())
                        .collect::<Result<_, _>>()
                        .map_err(|_| bad("a non-integer"))?;
                    if v.len() < 3 {
                        return Err(bad("too few values"));
                    }
                    let ty = v[1] as u32;
                    let want = match ty {
                        TET4 => 4,
                        TET10 => 10,
                        _ => continue,
                    };
                    let ntags = v[2] as usize;
                    let nodes = v.get(3 + ntags.min(v.len())..).unwrap_or(&[]);
                    if nodes.len() != want {
                        return Err(bad("wrong node count"));
                    }
                    let mut e = [0u32; 10];
                    for (k, id) in nodes.iter().enumerate() {
                        e[k] = *ids
                            .get(id)
                            .ok_or_else(|| err(no, format!("unknown node {id}")))?;
                    }
                    if ty == TET4 {
                        tet4.push([e[0], e[1], e[2], e[3]]);
                    } else {
                        // gmsh: 4:(0,1) 5:(1,2) 6:(0,2) 7:(0,3) 8:(2,3) 9:(1,3); Abaqus: … 8:(1,3) 9:(2,3).
                        e.swap(8, 9);
                        tet10.push(e);
                    }
                    if !tet4.is_empty() && !tet10.is_empty() {
                        return Err(err(no, "both 4- and 10-node tetrahedra".into()));
                    }
                }
            }
            _ => {}
        }
    }
    if !seen_format {
        return Err(err(last_line.max(1), "no $MeshFormat section".into()));
    }
    let vol = |e: &[u32]| {
        let p = [0, 1, 2, 3].map(|k| positions[e[k] as usize]);
        (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0])
    };
    for e in &mut tet4 {
        if vol(e) < 0.0 {
            e.swap(1, 2);
        }
    }
    for e in &mut tet10 {
        if vol(e) < 0.0 {
            // Swapping corners 1 and 2 exchanges edges 0-1 ↔ 0-2 and 1-3 ↔ 2-3; edge 1-2 stays.
            e.swap(1, 2);
            e.swap(4, 6);
            e.swap(8, 9);
        }
    }
    let tets = if tet10.is_empty() {
        TetElements::Linear(tet4)
    } else {
        TetElements::Quadratic(tet10)
    };
    Ok(TetMesh {
        origin: DVec3::ZERO,
        positions,
        tets,
    })
}
