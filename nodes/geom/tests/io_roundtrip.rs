//! Round trips through our writers are lossless: PLY clouds and meshes, OBJ, OFF, XYZ (bit-exact
//! absolute positions and attributes) and STL (triangles, `f32`-representable input).

use montedoro_geom::io::{Format, read_cloud, read_mesh, write_cloud, write_mesh};
use montedoro_geom::{DVec3, Faces, Mesh, PointCloud, ScalarField};
use proptest::prelude::*;

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1000.0..1000.0f64,
        Just(0.0),
        Just(-0.0),
        (-1000i32..1000).prop_map(f64::from),
        1e-300..1e-290f64,
    ]
}

fn vec3() -> impl Strategy<Value = DVec3> {
    (coord(), coord(), coord()).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn origin() -> impl Strategy<Value = DVec3> {
    prop_oneof![
        Just(DVec3::ZERO),
        Just(DVec3::new(500_000.0, 4_200_000.0, 100.0)),
        Just(DVec3::new(-2_000.0, 0.0, 3_000.0)),
    ]
}

fn cloud_strategy() -> impl Strategy<Value = PointCloud> {
    (0usize..40, origin(), any::<[bool; 6]>(), any::<u64>()).prop_flat_map(
        |(n, origin, on, seed)| {
            (
                proptest::collection::vec(vec3(), n),
                proptest::collection::vec(vec3(), n),
                proptest::collection::vec(any::<[u8; 3]>(), n),
                proptest::collection::vec(-1.0e6f32..1.0e6, n),
                proptest::collection::vec(any::<u8>(), n),
                proptest::collection::vec(any::<u32>(), n),
                proptest::collection::vec(-1e9f64..1e9, n),
            )
                .prop_map(move |(p, nr, c, i, cl, s, sc)| PointCloud {
                    origin,
                    positions: p,
                    normals: on[0].then_some(nr),
                    colors: on[1].then_some(c),
                    intensity: on[2].then_some(i),
                    classification: on[3].then_some(cl),
                    scan_id: on[4].then_some(s),
                    scalars: if on[5] {
                        vec![ScalarField {
                            name: format!("dist{}", seed % 3),
                            values: sc,
                        }]
                    } else {
                        Vec::new()
                    },
                })
        },
    )
}

fn mesh_strategy() -> impl Strategy<Value = Mesh> {
    (3usize..30, origin(), any::<[bool; 3]>()).prop_flat_map(|(n, origin, on)| {
        (
            proptest::collection::vec(vec3(), n),
            proptest::collection::vec(vec3(), n),
            proptest::collection::vec(any::<[u8; 3]>(), n),
            proptest::collection::vec(
                (proptest::collection::vec(0..n as u32, 3..7), 0u32..3),
                0..30,
            ),
        )
            .prop_map(move |(p, nr, c, fs)| {
                let mut faces = Faces::new();
                let mut groups = Vec::new();
                for (f, g) in &fs {
                    faces.push(f);
                    groups.push(*g);
                }
                Mesh {
                    origin,
                    positions: p,
                    faces,
                    normals: on[0].then_some(nr),
                    colors: on[1].then_some(c),
                    face_groups: on[2].then_some(groups),
                    group_names: if on[2] {
                        vec!["walls".into(), "roof".into(), "nave_3".into()]
                    } else {
                        Vec::new()
                    },
                }
            })
    })
}

fn abs_bits(origin: DVec3, p: &[DVec3]) -> Vec<[u64; 3]> {
    p.iter()
        .map(|q| {
            let a = origin + *q;
            [a.x.to_bits(), a.y.to_bits(), a.z.to_bits()]
        })
        .collect()
}

fn bits(v: &Option<Vec<DVec3>>) -> Option<Vec<[u64; 3]>> {
    v.as_ref().map(|v| {
        v.iter()
            .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .collect()
    })
}

fn check_cloud(a: &PointCloud, b: &PointCloud) -> Result<(), TestCaseError> {
    prop_assert_eq!(a.len(), b.len());
    prop_assert_eq!(b.origin, a.origin);
    prop_assert_eq!(
        abs_bits(a.origin, &a.positions),
        abs_bits(b.origin, &b.positions)
    );
    if a.origin == DVec3::ZERO {
        prop_assert_eq!(
            bits(&Some(a.positions.clone())),
            bits(&Some(b.positions.clone()))
        );
    }
    prop_assert_eq!(bits(&a.normals), bits(&b.normals));
    prop_assert_eq!(&a.colors, &b.colors);
    prop_assert_eq!(
        a.intensity
            .as_ref()
            .map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()),
        b.intensity
            .as_ref()
            .map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
    );
    prop_assert_eq!(&a.classification, &b.classification);
    prop_assert_eq!(&a.scan_id, &b.scan_id);
    prop_assert_eq!(&a.scalars, &b.scalars);
    Ok(())
}

fn group_of_faces(m: &Mesh) -> Option<Vec<String>> {
    m.face_groups.as_ref().map(|g| {
        g.iter()
            .map(|&i| m.group_names[i as usize].clone())
            .collect()
    })
}

fn check_mesh(a: &Mesh, b: &Mesh, groups: bool) -> Result<(), TestCaseError> {
    prop_assert_eq!(a.vertex_count(), b.vertex_count());
    prop_assert_eq!(
        abs_bits(a.origin, &a.positions),
        abs_bits(b.origin, &b.positions)
    );
    prop_assert_eq!(&a.faces, &b.faces);
    prop_assert_eq!(bits(&a.normals), bits(&b.normals));
    prop_assert_eq!(&a.colors, &b.colors);
    if groups && !a.faces.is_empty() {
        prop_assert_eq!(group_of_faces(a), group_of_faces(b));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn ply_cloud_roundtrip(c in cloud_strategy()) {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("c.ply");
        write_cloud(&path, &c).expect("write");
        let back = read_cloud(&path).expect("read");
        check_cloud(&c, &back)?;
    }

    #[test]
    fn xyz_cloud_roundtrip(c in cloud_strategy()) {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("c.xyz");
        write_cloud(&path, &c).expect("write");
        let back = read_cloud(&path).expect("read");
        if c.is_empty() {
            prop_assert!(back.is_empty());
        } else {
            check_cloud(&c, &back)?;
        }
    }

    #[test]
    fn ply_mesh_roundtrip(m in mesh_strategy()) {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("m.ply");
        write_mesh(&path, &m).expect("write");
        let back = read_mesh(&path).expect("read");
        check_mesh(&m, &back, true)?;
        prop_assert_eq!(back.origin, m.origin);
    }

    #[test]
    fn obj_mesh_roundtrip(m in mesh_strategy()) {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("m.obj");
        write_mesh(&path, &m).expect("write");
        let back = read_mesh(&path).expect("read");
        check_mesh(&m, &back, true)?;
    }

    #[test]
    fn off_mesh_roundtrip(m in mesh_strategy()) {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("m.off");
        write_mesh(&path, &m).expect("write");
        let back = read_mesh(&path).expect("read");
        check_mesh(&m, &back, false)?;
    }

    #[test]
    fn stl_triangles_roundtrip(
        pts in proptest::collection::vec((-1000i32..1000, -1000i32..1000, -1000i32..1000), 3..20),
        tris in proptest::collection::vec((0usize..100, 0usize..100, 0usize..100), 1..30),
    ) {
        // f32-representable coordinates (multiples of 1/8), origin zero: STL keeps them exactly.
        let positions: Vec<DVec3> = pts
            .iter()
            .map(|&(x, y, z)| DVec3::new(f64::from(x) / 8.0, f64::from(y) / 8.0, f64::from(z) / 8.0))
            .collect();
        let n = positions.len();
        let tris: Vec<[u32; 3]> =
            tris.iter().map(|&(a, b, c)| [(a % n) as u32, (b % n) as u32, (c % n) as u32]).collect();
        let m = Mesh::from_triangles(positions, &tris);
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("m.stl");
        write_mesh(&path, &m).expect("write");
        let back = read_mesh(&path).expect("read");
        prop_assert_eq!(back.face_count(), m.face_count());
        let a: Vec<[DVec3; 3]> = m.triangle_positions().collect();
        let b: Vec<[DVec3; 3]> = back.triangle_positions().collect();
        prop_assert_eq!(a, b);
        // Welding: no two vertices share a position.
        let mut keys: Vec<[u64; 3]> = abs_bits(back.origin, &back.positions);
        keys.sort_unstable();
        keys.dedup();
        prop_assert_eq!(keys.len(), back.vertex_count());
    }
}

#[test]
fn large_coordinates_get_an_origin_and_keep_precision() {
    // A national-grid survey point read from a PLY written by another tool (no origin comment).
    let mut ply = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\nend_header\n".to_vec();
    ply.extend_from_slice(
        b"512345.678901 4212345.123456 123.5\n512346.678901 4212345.123456 123.5\n",
    );
    let c = montedoro_geom::io::read_cloud_bytes(&ply, Format::Ply).expect("read");
    assert_eq!(c.origin, DVec3::new(512_000.0, 4_212_000.0, 0.0));
    assert!((c.positions[0].x - 345.678901).abs() < 1e-9);
    assert!((c.positions[1].x - c.positions[0].x - 1.0).abs() < 1e-9);
}

#[test]
fn writes_are_atomic_and_leave_no_temp_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("a.ply");
    let c = PointCloud::from_positions(vec![DVec3::new(1.0, 2.0, 3.0)]);
    write_cloud(&path, &c).expect("write");
    // A failing write (NaN is refused) must leave the previous file intact.
    let bad = PointCloud::from_positions(vec![DVec3::new(f64::NAN, 0.0, 0.0)]);
    assert!(write_cloud(&path, &bad).is_err());
    assert_eq!(read_cloud(&path).expect("read").positions, c.positions);
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .expect("readdir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}
