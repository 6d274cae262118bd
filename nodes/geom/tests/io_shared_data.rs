//! Every readable file in `../shared/data` opens with exactly the counts its README table states.
//! Skips (and says so) when the data folder is absent.

use montedoro_geom::io::{read_cloud, read_mesh};
use std::path::{Path, PathBuf};

fn data_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    dir.join("README.md").is_file().then_some(dir)
}

macro_rules! need_data {
    () => {
        match data_dir() {
            Some(d) => d,
            None => {
                println!("skipped: ../shared/data not present");
                return;
            }
        }
    };
}

/// (file, vertices/points, faces) — faces `None` for clouds.
const TABLE: &[(&str, usize, Option<usize>)] = &[
    ("buildings/cgal_building.ply", 100_000, None),
    (
        "buildings/sceaux_castle_mesh_refine.ply",
        87_685,
        Some(174_899),
    ),
    ("buildings/sceaux_castle_mesh.ply", 7_378, Some(14_709)),
    ("buildings/sceaux_castle_sparse_sfm.ply", 12_683, None),
    ("buildings/pcl_room_scan1.pcd", 112_586, None),
    ("buildings/lone-star_tls_riegl.laz", 518_862, None),
    ("buildings/autzen_trim.las", 110_000, None),
    ("buildings/laspy_als_with_buildings.las", 25_408, None),
    ("buildings/laspy_simple.las", 1_065, None),
    ("statues/fertility.off", 4_494, Some(9_000)),
    ("statues/decimated-max.obj", 5_272, Some(10_540)),
    ("meshes/armadillo_libigl.obj", 43_243, Some(86_482)),
    ("meshes/cgal_ChineseDragon-10kv.off", 10_000, Some(19_994)),
    (
        "meshes/pymeshfix_StanfordBunny_holes.ply",
        50_000,
        Some(99_785),
    ),
    (
        "meshes/pymeshlab_rangemap_face000.ply",
        85_849,
        Some(166_259),
    ),
    ("meshes/bunnyDouble.e57", 30_571, None),
    (
        "stanford_bunny/reconstruction/bun_zipper.ply",
        35_947,
        Some(69_451),
    ),
    (
        "stanford_bunny/reconstruction/bun_zipper_res2.ply",
        8_171,
        None,
    ),
    (
        "stanford_bunny/reconstruction/bun_zipper_res3.ply",
        1_889,
        None,
    ),
    (
        "stanford_bunny/reconstruction/bun_zipper_res4.ply",
        453,
        None,
    ),
];

#[test]
fn readme_counts() {
    let dir = need_data!();
    let mut failures = Vec::new();
    for &(file, n, faces) in TABLE {
        let path = dir.join(file);
        match read_cloud(&path) {
            Ok(c) if c.len() == n => {
                assert!(c.validate().is_ok(), "{file}: invalid cloud");
            }
            Ok(c) => failures.push(format!("{file}: {} points, README says {n}", c.len())),
            Err(e) => failures.push(format!("{file}: {e}")),
        }
        if let Some(f) = faces {
            match read_mesh(&path) {
                Ok(m) if m.vertex_count() == n && m.face_count() == f => {
                    assert!(m.validate().is_ok(), "{file}: invalid mesh");
                }
                Ok(m) => failures.push(format!(
                    "{file}: {} v / {} f, README says {n} / {f}",
                    m.vertex_count(),
                    m.face_count()
                )),
                Err(e) => failures.push(format!("{file}: {e}")),
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn bunny_raw_scans_total() {
    let dir = need_data!();
    let scans = dir.join("stanford_bunny/data");
    let mut total = 0;
    let mut files = 0;
    let mut names: Vec<PathBuf> = std::fs::read_dir(&scans)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    names.sort();
    for p in names
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "ply"))
    {
        let c = read_cloud(p).unwrap_or_else(|e| panic!("{e}"));
        assert!(c.validate().is_ok());
        total += c.len();
        files += 1;
        // The range grid triangulates into a mesh over the same vertices.
        let m = read_mesh(p).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.vertex_count(), c.len());
        assert!(
            m.face_count() > c.len(),
            "{}: grid gave too few faces",
            p.display()
        );
        assert!(m.validate().is_ok());
    }
    assert_eq!(files, 10);
    assert_eq!(total, 362_272);
}

#[test]
fn attributes_of_known_files() {
    let dir = need_data!();
    let c = read_cloud(&dir.join("buildings/cgal_building.ply")).unwrap_or_else(|e| panic!("{e}"));
    let n = c.normals.as_ref().expect("cgal_building has normals");
    let len = n[0].length();
    assert!((len - 1.0).abs() < 1e-3, "normal length {len}");
    assert!(c.scalar("segment_index").is_some());
    let bb = c.bbox();
    let size = bb.max - bb.min;
    // README: 15.8 × 54.8 × 17.9 m (axis order as in the file).
    let mut dims = size.to_array();
    dims.sort_by(f64::total_cmp);
    assert!((dims[2] - 54.8).abs() < 0.1, "{size:?}");

    let s = read_cloud(&dir.join("buildings/sceaux_castle_sparse_sfm.ply"))
        .unwrap_or_else(|e| panic!("{e}"));
    let cols = s.colors.as_ref().expect("sparse SfM has colours");
    assert!(cols.iter().any(|c| c != &cols[0]));

    let z = read_cloud(&dir.join("stanford_bunny/reconstruction/bun_zipper.ply"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(z.intensity.is_some());
    assert!(z.scalar("confidence").is_some());

    let f = read_mesh(&dir.join("meshes/pymeshlab_rangemap_face000.ply"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(f.vertex_count(), 85_849);
}
