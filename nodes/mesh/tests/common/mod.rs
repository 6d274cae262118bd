//! Helpers shared by the mesh test suites.

use montedoro_geom::rng::Rng;
use montedoro_geom::{DVec3, Faces, Mesh};
use std::path::Path;

/// Same mesh with vertices permuted, faces permuted and each face's corners rotated.
pub fn shuffled(m: &Mesh, seed: u64) -> Mesh {
    let mut rng = Rng::new(seed);
    let n = m.positions.len();
    let mut perm: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        perm.swap(i, rng.below(i as u64 + 1) as usize);
    }
    let mut positions = vec![DVec3::ZERO; n];
    for (old, &new) in perm.iter().enumerate() {
        positions[new as usize] = m.positions[old];
    }
    let mut faces: Vec<Vec<u32>> = m
        .faces
        .iter()
        .map(|f| {
            let k = rng.below(f.len() as u64) as usize;
            (0..f.len())
                .map(|i| perm[f[(i + k) % f.len()] as usize])
                .collect()
        })
        .collect();
    for i in (1..faces.len()).rev() {
        faces.swap(i, rng.below(i as u64 + 1) as usize);
    }
    let mut out = Faces::new();
    for f in &faces {
        out.push(f);
    }
    Mesh {
        positions,
        faces: out,
        ..Default::default()
    }
}

/// A real scan from `../shared/data` (path below it), or `None` with a note when the data is
/// not there (a fresh clone).
pub fn shared_mesh(rel: &str) -> Option<Mesh> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    if !path.exists() {
        eprintln!("skipped: ../shared/data not present");
        return None;
    }
    Some(montedoro_geom::io::read_mesh(&path).expect("read"))
}
