//! Malformed inputs give clear errors naming file and position, never a panic or an allocation
//! sized by a lying header: truncations, wrong counts, bad headers, NaN coordinates, a header
//! declaring 10^15 vertices, and random byte mutations of valid files for every reader.

use montedoro_geom::io::{
    Format, IoError, Position, read_cloud_bytes, read_mesh_bytes, write_cloud, write_mesh,
};
use montedoro_geom::{DVec3, Mesh, PointCloud, ScalarField};
use proptest::prelude::*;

fn sample_cloud() -> PointCloud {
    let positions: Vec<DVec3> = (0..12)
        .map(|i| DVec3::new(i as f64 * 0.5, (i * i) as f64 * 0.25, 1.0 - i as f64))
        .collect();
    let n = positions.len();
    PointCloud {
        origin: DVec3::ZERO,
        normals: Some(vec![DVec3::Z; n]),
        colors: Some((0..n).map(|i| [i as u8, 2 * i as u8, 255]).collect()),
        intensity: Some((0..n).map(|i| i as f32).collect()),
        scalars: vec![ScalarField {
            name: "d".into(),
            values: (0..n).map(|i| i as f64 * 0.1).collect(),
        }],
        positions,
        ..Default::default()
    }
}

fn sample_mesh() -> Mesh {
    let p = vec![
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(0.5, 0.5, 1.0),
    ];
    let mut m = Mesh::from_triangles(p, &[[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [0, 2, 1]]);
    m.face_groups = Some(vec![0, 0, 1, 1, 1]);
    m.group_names = vec!["a".into(), "b".into()];
    m
}

fn written(name: &str, cloud: Option<&PointCloud>, mesh: Option<&Mesh>) -> Vec<u8> {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join(name);
    if let Some(c) = cloud {
        write_cloud(&path, c).expect("write cloud");
    }
    if let Some(m) = mesh {
        write_mesh(&path, m).expect("write mesh");
    }
    std::fs::read(&path).expect("read back")
}

fn las_bytes() -> Vec<u8> {
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(2).expect("format 2");
    let header = builder.into_header().expect("header");
    let cur = std::io::Cursor::new(Vec::new());
    {
        let mut w = las::Writer::new(cur, header).expect("writer");
        for i in 0..20 {
            let p = las::Point {
                x: 1000.0 + i as f64,
                y: 2000.0,
                z: 3.0,
                intensity: 7,
                color: Some(las::Color::new(10, 20, 30)),
                ..Default::default()
            };
            w.write_point(p).expect("point");
        }
        w.into_inner().expect("close").into_inner()
    }
}

const ASCII_PLY: &[u8] = b"ply\nformat ascii 1.0\ncomment test\nelement camera 1\nproperty float f\nproperty list uchar int ids\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float red\nproperty float green\nproperty float blue\nelement face 1\nproperty list uchar int vertex_indices\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n1.5 3 7 8 9\n0 0 0 1 0 0\n1 0 0 0 1 0\n1 1 0 0 0 1\n0 1 0 0.5 0.5 0.5\n4 0 1 2 3\n6 0 1 2 3 -1 1 2 3\n";

const OBJ: &[u8] = b"# obj\nv 0 0 0\nv 1 0 0\nv 1 1 0 \\\n\nv 0 1 0\nvn 0 0 1\ng wall\nf 1//1 2//1 3//1\no roof\nf -4 -2 -1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n";
const OFF: &[u8] = b"OFF\n# c\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n4 0 1 2 3\n";
const STL_ASCII: &[u8] = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nendloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
const XYZ: &[u8] = b"//X Y Z R G B Dist\n1 2 3 10 20 30 0.5\n4 5 6 40 50 60 -0.25\n";
const PTS: &[u8] = b"2\n1 2 3 -100 10 20 30\n4 5 6 200 40 50 60\n";
const PCD_ASCII: &[u8] = b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3 16711680\n4 5 6 65280\n";

fn pcd_binary(compressed: bool) -> Vec<u8> {
    let pts = [[1.0f32, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]];
    let mut h = format!(
        "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA {}\n",
        if compressed { "binary_compressed" } else { "binary" }
    )
    .into_bytes();
    let mut raw = Vec::new();
    if compressed {
        for k in 0..4 {
            for p in &pts {
                let v = if k < 3 { p[k] } else { 0.5 };
                raw.extend_from_slice(&v.to_le_bytes());
            }
        }
        // Literal-only LZF: runs of up to 32 bytes, each preceded by (len - 1).
        let mut comp = Vec::new();
        for chunk in raw.chunks(32) {
            comp.push((chunk.len() - 1) as u8);
            comp.extend_from_slice(chunk);
        }
        h.extend_from_slice(&(comp.len() as u32).to_le_bytes());
        h.extend_from_slice(&(raw.len() as u32).to_le_bytes());
        h.extend_from_slice(&comp);
    } else {
        for p in &pts {
            for v in p.iter().chain([0.5f32].iter()) {
                h.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    h
}

/// Every valid sample with its format and whether it is a mesh.
fn samples() -> Vec<Sample> {
    vec![
        (
            "ply-bin-cloud",
            Format::Ply,
            false,
            written("c.ply", Some(&sample_cloud()), None),
        ),
        (
            "ply-bin-mesh",
            Format::Ply,
            true,
            written("m.ply", None, Some(&sample_mesh())),
        ),
        ("ply-ascii", Format::Ply, true, ASCII_PLY.to_vec()),
        ("obj", Format::Obj, true, OBJ.to_vec()),
        (
            "obj-written",
            Format::Obj,
            true,
            written("m.obj", None, Some(&sample_mesh())),
        ),
        ("off", Format::Off, true, OFF.to_vec()),
        (
            "stl-bin",
            Format::Stl,
            true,
            written("m.stl", None, Some(&sample_mesh())),
        ),
        ("stl-ascii", Format::Stl, true, STL_ASCII.to_vec()),
        ("xyz", Format::Xyz, false, XYZ.to_vec()),
        (
            "xyz-written",
            Format::Xyz,
            false,
            written("c.xyz", Some(&sample_cloud()), None),
        ),
        ("pts", Format::Pts, false, PTS.to_vec()),
        ("pcd-ascii", Format::Pcd, false, PCD_ASCII.to_vec()),
        ("pcd-bin", Format::Pcd, false, pcd_binary(false)),
        ("pcd-lzf", Format::Pcd, false, pcd_binary(true)),
        ("las", Format::Las, false, las_bytes()),
    ]
}

type Sample = (&'static str, Format, bool, Vec<u8>);

fn cached_samples() -> &'static [Sample] {
    static CELL: std::sync::OnceLock<Vec<Sample>> = std::sync::OnceLock::new();
    CELL.get_or_init(samples)
}

fn read_any(bytes: &[u8], format: Format, mesh: bool) -> Result<usize, IoError> {
    if mesh {
        read_mesh_bytes(bytes, format).map(|m| {
            assert!(m.validate().is_ok(), "reader returned an invalid mesh");
            m.vertex_count()
        })
    } else {
        read_cloud_bytes(bytes, format).map(|c| {
            assert!(c.validate().is_ok(), "reader returned an invalid cloud");
            c.len()
        })
    }
}

#[test]
fn samples_are_valid() {
    for (name, format, mesh, bytes) in cached_samples().iter().cloned() {
        let n = read_any(&bytes, format, mesh).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(n >= 2, "{name}: {n} points");
    }
}

#[test]
fn truncations_never_panic_and_binary_ones_fail() {
    for (name, format, mesh, bytes) in cached_samples().iter().cloned() {
        let step = (bytes.len() / 60).max(1);
        for cut in (0..bytes.len()).step_by(step) {
            let r = read_any(&bytes[..cut], format, mesh);
            let binary = matches!(
                name,
                "ply-bin-cloud" | "ply-bin-mesh" | "stl-bin" | "pcd-bin" | "pcd-lzf" | "las"
            );
            if binary {
                let e = r.expect_err(&format!("{name} cut at {cut} read fine"));
                assert!(e.to_string().starts_with("<memory>: "), "{name}: {e}");
            }
        }
    }
}

#[test]
fn truncated_binary_ply_names_the_byte() {
    let bytes = written("c.ply", Some(&sample_cloud()), None);
    let e = read_cloud_bytes(&bytes[..bytes.len() - 5], Format::Ply).expect_err("truncated");
    match &e {
        IoError::Parse {
            position: Position::Byte(b),
            message,
            ..
        } => {
            assert!(*b as usize <= bytes.len(), "{e}");
            assert!(message.contains("vertex 11"), "{e}");
            assert!(message.contains("file ends"), "{e}");
        }
        other => panic!("unexpected {other}"),
    }
    // A mesh whose last face is cut: the message names the face and the missing indices.
    let m = written("m.ply", None, Some(&sample_mesh()));
    let e = read_mesh_bytes(&m[..m.len() - 6], Format::Ply).expect_err("truncated");
    let s = e.to_string();
    assert!(s.starts_with("<memory>: byte "), "{s}");
    assert!(s.contains("face 4"), "{s}");
}

#[test]
fn huge_declared_counts_fail_without_allocating() {
    let cases: Vec<(Format, Vec<u8>, &str)> = vec![
        (
            Format::Ply,
            b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            "byte",
        ),
        (
            Format::Ply,
            b"ply\nformat ascii 1.0\nelement vertex 1000000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n".to_vec(),
            "line",
        ),
        (
            Format::Ply,
            b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1000000000000000\nproperty list uchar int vertex_indices\nend_header\n\0\0\0\0\0\0\0\0\0\0\0\0\x03\0\0\0\0".to_vec(),
            "byte",
        ),
        (Format::Off, b"OFF\n1000000000000000 1000000000000000 0\n0 0 0\n".to_vec(), "line"),
        (
            Format::Pcd,
            b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000000000000000\nHEIGHT 1\nPOINTS 1000000000000000\nDATA binary\n\0\0\0\0".to_vec(),
            "byte",
        ),
        (Format::Pts, b"1000000000000000\n1 2 3\n".to_vec(), ""),
    ];
    for (format, bytes, pos) in cases {
        match read_cloud_bytes(&bytes, format) {
            Err(e) => assert!(e.to_string().contains(pos), "{e}"),
            Ok(c) => assert_eq!(
                format,
                Format::Pts,
                "{format} accepted ({} points)",
                c.len()
            ),
        }
    }
    let mut stl = vec![0u8; 84 + 50];
    stl[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = read_mesh_bytes(&stl, Format::Stl).expect_err("stl");
    assert!(e.to_string().contains("4294967295"), "{e}");
    // LAS header claiming 10^15 points (the 1.4 64-bit count and the legacy count).
    let mut las = las_bytes();
    las[107..111].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(read_cloud_bytes(&las, Format::Las).is_err());
}

#[test]
fn nan_coordinates_are_errors_with_the_index() {
    let ply = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 nan 0\n2 2 2\n";
    let e = read_cloud_bytes(ply, Format::Ply).expect_err("nan");
    assert!(
        e.to_string().contains("line 9") && e.to_string().contains("vertex 1"),
        "{e}"
    );
    let mut bin =
        b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec();
    let body = bin.len();
    for v in [0.0f32, 0.0, 0.0, 1.0, f32::INFINITY, 0.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    let e = read_cloud_bytes(&bin, Format::Ply).expect_err("inf");
    assert!(
        e.to_string().contains(&format!("byte {}", body + 12)),
        "{e}"
    );
    assert!(e.to_string().contains("vertex 1"), "{e}");
    for (f, b) in [
        (Format::Obj, &b"v 0 0 0\nv NaN 1 1\n"[..]),
        (Format::Off, &b"OFF\n2 0 0\n0 0 0\ninf 0 0\n"[..]),
        (Format::Xyz, &b"0 0 0\n1 1 nan\n"[..]),
    ] {
        let e = read_cloud_bytes(b, f).expect_err("nan");
        assert!(
            e.to_string().contains("line 2") || e.to_string().contains("line 4"),
            "{f}: {e}"
        );
        assert!(e.to_string().contains("1 has a non-finite"), "{f}: {e}");
    }
    // Organised PCD clouds mark missing returns with NaN: those are skipped.
    let pcd = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 2\nPOINTS 4\nDATA ascii\n0 0 0\nnan nan nan\n1 1 1\n2 2 2\n";
    assert_eq!(read_cloud_bytes(pcd, Format::Pcd).expect("pcd").len(), 3);
}

#[test]
fn nan_in_a_large_binary_cloud_names_the_first_bad_vertex() {
    // Large enough for the parallel fast path (x y z float + uchar rgb).
    let n = 300_000usize;
    let mut bin = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )
    .into_bytes();
    let body = bin.len();
    for i in 0..n {
        let x = if i == 250_001 || i == 299_000 {
            f32::NAN
        } else {
            i as f32
        };
        for v in [x, 1.0, 2.0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        bin.extend_from_slice(&[1, 2, 3]);
    }
    let e = read_cloud_bytes(&bin, Format::Ply).expect_err("nan");
    assert!(e.to_string().contains("vertex 250001"), "{e}");
    assert!(
        e.to_string()
            .contains(&format!("byte {}", body + 250_001 * 15)),
        "{e}"
    );
    // Without the NaNs the same layout reads back exactly.
    for i in [250_001usize, 299_000] {
        bin[body + i * 15..body + i * 15 + 4].copy_from_slice(&(i as f32).to_le_bytes());
    }
    let c = read_cloud_bytes(&bin, Format::Ply).expect("clean");
    assert_eq!(c.len(), n);
    let p = c.positions[123_457] + c.origin;
    assert_eq!(p, DVec3::new(123_457.0, 1.0, 2.0));
    assert_eq!(c.colors.as_ref().map(|v| v[299_999]), Some([1, 2, 3]));
}

#[test]
fn bad_headers_and_counts() {
    let cases: &[(&[u8], &str)] = &[
        (b"ply\nformat foo 1.0\nend_header\n", "line 2: unknown PLY format"),
        (b"ply\nformat ascii 1.0\nproperty float x\nend_header\n", "line 3"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n", "float128"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "end_header"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n", "x, y, z"),
        (b"ply\nformat ascii 1.0\nelement vertex -3\nend_header\n", "count"),
        (
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
            "vertex index 7 out of range",
        ),
        (
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 x\n",
            "line 9: vertex 1: property `z`: expected a number, found `x`",
        ),
    ];
    for (bytes, want) in cases {
        let e = read_mesh_bytes(bytes, Format::Ply).expect_err("bad");
        assert!(e.to_string().contains(want), "{e} (wanted {want})");
    }
    let e = read_mesh_bytes(b"v 0 0 0\nf 1 2 3\n", Format::Obj).expect_err("obj");
    assert!(e.to_string().contains("line 2"), "{e}");
    let e = read_mesh_bytes(b"OFF\n3 1 0\n0 0 0\n1 0 0\n", Format::Off).expect_err("off");
    assert!(e.to_string().contains("expected 3 vertices"), "{e}");
}

fn mutate(bytes: &[u8], ops: &[(u8, usize, u8)]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for &(op, at, v) in ops {
        if b.is_empty() {
            b.push(v);
            continue;
        }
        let i = at % b.len();
        match op % 4 {
            0 => b[i] = v,
            1 => b[i] ^= 1 << (v % 8),
            2 => b.insert(i, v),
            _ => {
                b.remove(i);
            }
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn random_mutations_never_panic(
        which in 0usize..15,
        ops in proptest::collection::vec((any::<u8>(), any::<usize>(), any::<u8>()), 1..8),
    ) {
        let all = cached_samples();
        let (_, format, mesh, bytes) = &all[which % all.len()];
        let m = mutate(bytes, &ops);
        let _ = read_any(&m, *format, *mesh);
        let _ = read_cloud_bytes(&m, *format);
        if format.is_mesh() {
            let _ = read_mesh_bytes(&m, *format);
        }
    }
}

/// Found by `cargo fuzz run read_las`: a LAS header with a huge point record length made each
/// read batch allocate gigabytes. Batches are now capped in bytes and uncompressed point counts
/// by the file size.
#[test]
fn fuzz_las_huge_record_length() {
    const INPUT: &[u8] = &[
        0x4c, 0x41, 0x53, 0x46, 0x00, 0x00, 0x5f, 0x5f, 0x5f, 0x5f, 0xff, 0xff, 0xff, 0xff, 0xff,
        0xff, 0xff, 0x0a, 0x00, 0x00, 0x00, 0x00, 0x00, 0x20, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0xea, 0x00, 0x00, 0xff, 0xff, 0x5d, 0xff, 0xff, 0xff, 0xff, 0xff, 0x30,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x04, 0x00, 0x00, 0x00, 0x05, 0xd9, 0xd9, 0xd9, 0xd9, 0xd9,
        0xd9, 0xd9, 0xd9, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
        0xff, 0xff, 0xff, 0xff, 0xff, 0x2c, 0xff, 0xff, 0xff, 0xff, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0a, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x20, 0xfd, 0xff, 0x09, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x4c, 0x41, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x5b, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x01, 0x00, 0x00, 0x09, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x0a, 0x00, 0x00, 0x00, 0x00, 0x3b, 0x00, 0x00, 0x00, 0x47, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0xe0, 0xdc, 0x55, 0xad,
    ];
    assert!(read_cloud_bytes(INPUT, Format::Las).is_err());
}
