//! Tests of the CalculiX `.inp` writer: numbering, element types, sets, supports, masses, validation errors,
//! and the `.dat` and `.msh` readers.

use glam::DVec3;
use montedoro_exchange::fem::{
    Boundary, ElementType, FemError, FemMaterial, FemModel, FemPart, PartKind, ShellOrder,
    TetElements, TetMesh, read_dat_displacements, read_dat_totals, read_msh_tets, write_inp,
    write_inp_to,
};
use montedoro_geom::{Faces, Mesh};
use proptest::prelude::*;
use std::path::Path;

/// An nx × ny grid of unit quads in z = 0 starting at x = x0.
fn grid(nx: usize, ny: usize, x0: f64) -> Mesh {
    let mut pos = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            pos.push(DVec3::new(x0 + i as f64, j as f64, 0.0));
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut quads = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            quads.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::from_quads(pos, &quads)
}

fn shell(name: &str, mesh: Mesh, t: f64) -> FemPart {
    FemPart {
        name: name.into(),
        mesh,
        kind: PartKind::Shell { thickness: t },
        material: FemMaterial::steel(),
    }
}

fn inp(model: &FemModel) -> (String, montedoro_exchange::fem::FemSummary) {
    let mut buf = Vec::new();
    let s = write_inp_to(&mut buf, model, Path::new("mem.inp")).expect("writes");
    (String::from_utf8(buf).expect("utf8"), s)
}

/// Data lines of the keyword block that starts with `header`.
fn block<'a>(text: &'a str, header: &str) -> Vec<&'a str> {
    let mut out = Vec::new();
    let mut on = false;
    for l in text.lines() {
        if l.starts_with('*') {
            on = l == header;
            continue;
        }
        if on {
            out.push(l);
        }
    }
    out
}

fn fixed_below(parts: Vec<FemPart>, z: f64) -> FemModel {
    FemModel {
        parts,
        boundary: Boundary::FixedBelowZ(z),
        ..Default::default()
    }
}

#[test]
fn quad_plate_numbering_types_and_sets() {
    // Plate tilted so that z grows with x; fix x ≤ 0 (z ≤ 0).
    let mut m = grid(3, 2, 0.0);
    for p in &mut m.positions {
        p.z = p.x;
    }
    let model = fixed_below(vec![shell("Plate 1", m, 0.01)], 0.0);
    let (text, s) = inp(&model);
    assert_eq!(s.nodes, 12);
    assert_eq!(s.elements, vec![(ElementType::S4, 6)]);
    assert_eq!(s.fixed_nodes, 3);
    let nodes = block(&text, "*NODE, NSET=ALLNODES");
    assert_eq!(nodes.len(), 12);
    assert_eq!(nodes[0], "1, 0.0, 0.0, 0.0");
    assert_eq!(nodes[5], "6, 1.0, 1.0, 1.0");
    let els = block(&text, "*ELEMENT, TYPE=S4, ELSET=PLATE_1");
    assert_eq!(
        els,
        [
            "1, 1, 2, 6, 5",
            "2, 2, 3, 7, 6",
            "3, 3, 4, 8, 7",
            "4, 5, 6, 10, 9",
            "5, 6, 7, 11, 10",
            "6, 7, 8, 12, 11"
        ]
    );
    assert_eq!(block(&text, "*NSET, NSET=FIXED"), ["1,5,9,"]);
    assert_eq!(block(&text, "*BOUNDARY"), ["FIXED, 1, 6"]);
    assert_eq!(
        block(&text, "*SHELL SECTION, ELSET=PLATE_1, MATERIAL=STEEL"),
        ["0.01"]
    );
    assert_eq!(block(&text, "*ELASTIC"), ["210000000000.0, 0.3"]);
    assert_eq!(block(&text, "*DENSITY"), ["7850.0"]);
    assert_eq!(
        block(&text, "*DLOAD"),
        ["PLATE_1, GRAV, 9.81, 0.0, 0.0, -1.0"]
    );
    assert!(text.contains("*NODE PRINT, NSET=FIXED, TOTALS=YES\nRF\n"));
    assert!(text.contains("*NODE PRINT, NSET=ALLNODES\nU\n"));
    assert!(text.contains("*STEP\n*STATIC\n"));
    assert!(text.ends_with("*END STEP\n"));
    // Area of the tilted plate is 3·√2 × 2; mass = ρ t A.
    let area = 3.0 * 2f64.sqrt() * 2.0;
    assert!((s.parts[0].area - area).abs() < 1e-12);
    assert!((s.total_mass - 7850.0 * 0.01 * area).abs() < 1e-9);
    // Fixed column: corner nodes carry a quarter of each of the 2 elements that touch two fixed nodes.
    assert!((s.fixed_mass - 7850.0 * 0.01 * 2.0 * (2.0 * 2f64.sqrt() / 4.0)).abs() < 1e-9);
    assert_eq!(s.parts[0].element_range, Some((1, 6)));
}

#[test]
fn triangles_go_quadratic_with_shared_midside_nodes() {
    // Two triangles sharing the diagonal: 4 corners + 5 distinct edges.
    let pos = vec![
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
    ];
    let m = Mesh::from_triangles(pos, &[[0, 1, 2], [0, 2, 3]]);
    let model = fixed_below(vec![shell("t", m.clone(), 0.1)], 0.0);
    let (text, s) = inp(&model);
    assert_eq!(s.elements, vec![(ElementType::S6, 2)]);
    assert_eq!(s.midside_nodes, 5);
    assert_eq!(s.nodes, 9);
    let els = block(&text, "*ELEMENT, TYPE=S6, ELSET=T");
    // Midside numbers after the 4 corners in order of first use: 0-1, 1-2, 2-0, then 2-3, 3-0.
    assert_eq!(els, ["1, 1, 2, 3, 5, 6, 7", "2, 1, 3, 4, 7, 8, 9"]);
    let nodes = block(&text, "*NODE, NSET=ALLNODES");
    assert_eq!(nodes[4], "5, 0.5, 0.0, 0.0");
    assert_eq!(nodes[6], "7, 0.5, 0.5, 0.0");
    // All nodes are at z = 0: all fixed; S6 corner shares are 0, midside 1/3.
    assert_eq!(s.fixed_nodes, 9);
    assert!((s.fixed_mass - s.total_mass).abs() < 1e-12);
    // Linear on request: S3, no midside nodes.
    let lin = FemModel {
        shell_order: ShellOrder::Linear,
        ..model.clone()
    };
    let (text, s) = inp(&lin);
    assert_eq!(s.elements, vec![(ElementType::S3, 2)]);
    assert_eq!(s.midside_nodes, 0);
    assert_eq!(
        block(&text, "*ELEMENT, TYPE=S3, ELSET=T"),
        ["1, 1, 2, 3", "2, 1, 3, 4"]
    );
}

#[test]
fn quadratic_quads_and_clamped_midsides() {
    // One unit quad, S8R; fix its two corners at x = 0 by node set: the midside between them is fixed too.
    let m = grid(1, 1, 0.0);
    let mut model = FemModel {
        parts: vec![shell("q", m, 0.1)],
        shell_order: ShellOrder::Quadratic,
        ..Default::default()
    };
    let ids = vec![
        model.node_id(0, 0).expect("node"),
        model.node_id(0, 2).expect("node"),
    ];
    assert_eq!(ids, [1, 3]);
    model.boundary = Boundary::FixedNodeSet("clamp".into(), ids);
    let (text, s) = inp(&model);
    assert_eq!(s.elements, vec![(ElementType::S8R, 1)]);
    assert_eq!(
        block(&text, "*ELEMENT, TYPE=S8R, ELSET=Q"),
        ["1, 1, 2, 4, 3, 5, 6, 7, 8"]
    );
    // Edges 0-1, 1-3, 3-2, 2-0: the last (x = 0) is node 8.
    assert_eq!(block(&text, "*NSET, NSET=CLAMP"), ["1,3,8,"]);
    assert_eq!(s.fixed_nodes, 3);
    // Serendipity shares on a square: corners −1/12, midsides 1/3 → fixed: 2·(−1/12) + 1/3 = 1/6.
    assert!((s.fixed_mass - s.total_mass / 6.0).abs() < 1e-12);
}

#[test]
fn polygons_are_fanned_and_numbering_spans_parts() {
    // A pentagon (3 triangles) in part A; a quad grid in part B; mixed triangle/quad part C.
    let pent: Vec<DVec3> = (0..5)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 5.0;
            DVec3::new(a.cos(), a.sin(), 0.0)
        })
        .collect();
    let mut faces = Faces::new();
    faces.push(&[0, 1, 2, 3, 4]);
    let a = Mesh {
        positions: pent,
        faces,
        ..Default::default()
    };
    let b = grid(2, 1, 5.0);
    let mut c = grid(1, 1, 10.0);
    c.positions.push(DVec3::new(12.0, 0.5, 0.0));
    c.faces.push(&[1, 4, 3]);
    let model = FemModel {
        shell_order: ShellOrder::Linear,
        ..fixed_below(
            vec![shell("A", a, 0.1), shell("B", b, 0.1), shell("C", c, 0.1)],
            0.0,
        )
    };
    let (text, s) = inp(&model);
    assert_eq!(s.count(ElementType::S3), 4);
    assert_eq!(s.count(ElementType::S4), 3);
    assert_eq!(s.parts[0].element_range, Some((1, 3)));
    assert_eq!(s.parts[1].element_range, Some((4, 5)));
    assert_eq!(s.parts[2].element_range, Some((6, 7)));
    assert_eq!(
        block(&text, "*ELEMENT, TYPE=S3, ELSET=A"),
        ["1, 1, 2, 3", "2, 1, 3, 4", "3, 1, 4, 5"]
    );
    assert_eq!(
        block(&text, "*ELEMENT, TYPE=S4, ELSET=B"),
        ["4, 6, 7, 10, 9", "5, 7, 8, 11, 10"]
    );
    // Part C: vertices start at 1 + 5 + 6 = 12.
    assert_eq!(
        block(&text, "*ELEMENT, TYPE=S4, ELSET=C"),
        ["6, 12, 13, 15, 14"]
    );
    assert_eq!(
        block(&text, "*ELEMENT, TYPE=S3, ELSET=C"),
        ["7, 13, 16, 15"]
    );
    assert_eq!(model.node_id(2, 4), Some(16));
    assert_eq!(model.node_id(2, 5), None);
    // Pentagon area 5/2 sin(72°).
    let area = 2.5 * (72f64.to_radians()).sin();
    assert!((s.parts[0].area - area).abs() < 1e-12);
}

#[test]
fn duplicate_names_and_shared_materials() {
    let model = fixed_below(
        vec![
            shell("wall", grid(1, 1, 0.0), 0.1),
            shell("wall", grid(1, 1, 3.0), 0.2),
        ],
        0.0,
    );
    let (text, s) = inp(&model);
    assert_eq!(s.parts[0].elset, "WALL");
    assert_eq!(s.parts[1].elset, "WALL_2");
    assert_eq!(text.matches("*MATERIAL, NAME=STEEL").count(), 1);
    assert_eq!(
        block(&text, "*SHELL SECTION, ELSET=WALL_2, MATERIAL=STEEL"),
        ["0.2"]
    );
    let mut bad = model.clone();
    bad.parts[1].material.young_modulus = 1e9;
    assert!(matches!(
        write_inp_to(Vec::new(), &bad, Path::new("x")),
        Err(FemError::MaterialConflict { .. })
    ));
}

fn unit_tets() -> TetMesh {
    // A unit cube split into 6 positive tetrahedra around the 0–6 diagonal.
    let mut positions = Vec::new();
    for k in 0..8u32 {
        positions.push(DVec3::new(
            (k & 1) as f64,
            ((k >> 1) & 1) as f64,
            ((k >> 2) & 1) as f64,
        ));
    }
    let paths = [[1, 3], [3, 2], [2, 6], [6, 4], [4, 5], [5, 1]];
    let mut tets = Vec::new();
    for [a, b] in paths {
        let mut t = [0u32, a, b, 7];
        let p = t.map(|i| positions[i as usize]);
        if (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]) < 0.0 {
            t.swap(1, 2);
        }
        tets.push(t);
    }
    TetMesh {
        origin: DVec3::new(0.0, 0.0, 10.0),
        positions,
        tets: TetElements::Linear(tets),
    }
}

#[test]
fn solid_part_with_shell_part() {
    let solid = FemPart {
        name: "block".into(),
        mesh: Mesh::default(),
        kind: PartKind::Solid {
            volume: unit_tets(),
        },
        material: FemMaterial::bronze(),
    };
    // Shell below z = 10.5 fully; the block's bottom face (z = 10) fixed.
    let model = fixed_below(vec![shell("slab", grid(1, 1, 0.0), 0.1), solid], 10.0);
    let (text, s) = inp(&model);
    assert_eq!(s.count(ElementType::C3D4), 6);
    assert_eq!(s.count(ElementType::S4), 1);
    assert!((s.parts[1].volume - 1.0).abs() < 1e-12);
    assert!((s.parts[1].mass - 8800.0).abs() < 1e-9);
    assert!(text.contains("*SOLID SECTION, ELSET=BLOCK, MATERIAL=BRONZE\n"));
    // Slab nodes 1–4 (shell), block bottom nodes 5, 6, 7, 8 (local 0–3).
    assert_eq!(block(&text, "*NSET, NSET=FIXED_SHELL"), ["1,2,3,4,"]);
    assert_eq!(block(&text, "*NSET, NSET=FIXED_SOLID"), ["5,6,7,8,"]);
    assert_eq!(
        block(&text, "*BOUNDARY"),
        ["FIXED_SHELL, 1, 6", "FIXED_SOLID, 1, 3"]
    );
    assert_eq!(
        block(&text, "*ELEMENT, TYPE=C3D4, ELSET=BLOCK")[0],
        "2, 5, 6, 8, 12"
    );
    assert_eq!(block(&text, "*NODE, NSET=ALLNODES")[4], "5, 0.0, 0.0, 10.0");
}

#[test]
fn validation_errors() {
    let w = |m: &FemModel| write_inp_to(Vec::new(), m, Path::new("x"));
    // Unsupported piece: two disjoint quads, only one touches the fixed height.
    let mut m = grid(1, 1, 0.0);
    m.positions.extend([
        DVec3::new(5.0, 0.0, 1.0),
        DVec3::new(6.0, 0.0, 1.0),
        DVec3::new(6.0, 1.0, 1.0),
        DVec3::new(5.0, 1.0, 1.0),
    ]);
    m.faces.push(&[4, 5, 6, 7]);
    let model = fixed_below(vec![shell("p", m, 0.1)], 0.5);
    assert!(matches!(
        w(&model),
        Err(FemError::Unsupported {
            nodes: 4,
            node: 5,
            ..
        })
    ));
    // Boundary::None writes it.
    let free = FemModel {
        boundary: Boundary::None,
        ..model.clone()
    };
    let (text, _) = inp(&free);
    assert!(!text.contains("*BOUNDARY"));
    // NaN coordinate.
    let mut m = grid(1, 1, 0.0);
    m.positions[2].x = f64::NAN;
    assert!(matches!(
        w(&fixed_below(vec![shell("p", m, 0.1)], 0.0)),
        Err(FemError::Mesh { .. })
    ));
    // Degenerate quad (repeated vertex) and zero thickness.
    let m = Mesh::from_quads(grid(1, 1, 0.0).positions, &[[0, 1, 1, 2]]);
    assert!(matches!(
        w(&fixed_below(vec![shell("p", m, 0.1)], 0.0)),
        Err(FemError::DegenerateFace { face: 0, .. })
    ));
    assert!(matches!(
        w(&fixed_below(vec![shell("p", grid(1, 1, 0.0), 0.0)], 0.0)),
        Err(FemError::BadValue {
            what: "thickness",
            ..
        })
    ));
    let mut bad = fixed_below(vec![shell("p", grid(1, 1, 0.0), 0.1)], 0.0);
    bad.parts[0].material.poisson_ratio = 0.5;
    assert!(matches!(
        w(&bad),
        Err(FemError::BadValue {
            what: "poisson_ratio",
            ..
        })
    ));
    bad.parts[0].material.poisson_ratio = 0.3;
    bad.gravity = Some(DVec3::new(0.0, f64::INFINITY, 0.0));
    assert!(matches!(w(&bad), Err(FemError::NonFinite { .. })));
    // Unknown node in a set.
    let set = FemModel {
        boundary: Boundary::FixedNodeSet("s".into(), vec![1, 99]),
        ..fixed_below(vec![shell("p", grid(1, 1, 0.0), 0.1)], 0.0)
    };
    assert!(matches!(
        w(&set),
        Err(FemError::UnknownNode { node: 99, .. })
    ));
    // Inverted tetrahedron and out-of-range index.
    let mut tets = unit_tets();
    if let TetElements::Linear(t) = &mut tets.tets {
        t[3].swap(1, 2);
    }
    let solid = |v: TetMesh| {
        fixed_below(
            vec![FemPart {
                name: "s".into(),
                mesh: Mesh::default(),
                kind: PartKind::Solid { volume: v },
                material: FemMaterial::steel(),
            }],
            10.0,
        )
    };
    assert!(matches!(
        w(&solid(tets)),
        Err(FemError::InvertedTet { element: 3, .. })
    ));
    let mut tets = unit_tets();
    if let TetElements::Linear(t) = &mut tets.tets {
        t[1][2] = 8;
    }
    assert!(matches!(
        w(&solid(tets)),
        Err(FemError::TetIndex {
            element: 1,
            node: 8,
            ..
        })
    ));
    assert!(matches!(w(&FemModel::default()), Err(FemError::Empty)));
}

#[test]
fn deterministic_and_atomic_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("a.inp");
    let model = fixed_below(vec![shell("p", grid(4, 3, 0.0), 0.1)], 0.0);
    let s1 = write_inp(&path, &model).expect("write");
    let a = std::fs::read(&path).expect("read");
    write_inp(&path, &model).expect("write");
    let b = std::fs::read(&path).expect("read");
    assert_eq!(a, b);
    assert_eq!(s1.bytes, a.len() as u64);
    let names: Vec<_> = std::fs::read_dir(dir.path()).expect("dir").collect();
    assert_eq!(names.len(), 1, "no temporary files left behind");
    // A failed validation leaves the existing file untouched.
    let bad = fixed_below(vec![shell("p", grid(4, 3, 0.0), -1.0)], 0.0);
    assert!(write_inp(&path, &bad).is_err());
    assert_eq!(std::fs::read(&path).expect("read"), a);
}

#[test]
fn long_reals_fit_calculix_fields() {
    let mut m = grid(1, 1, 0.0);
    m.positions[3] = DVec3::new(
        -3.885780586188048e-16,
        1.0000000000000002,
        -0.12345678901234568,
    );
    let (text, _) = inp(&fixed_below(vec![shell("p", m, 0.1)], 0.0));
    for l in block(&text, "*NODE, NSET=ALLNODES") {
        for field in l.split(", ").skip(1) {
            assert!(field.len() <= 20, "field `{field}` too long for CalculiX");
            let v: f64 = field.parse().expect("number");
            assert!(v.is_finite());
        }
    }
    let node4 = block(&text, "*NODE, NSET=ALLNODES")[3];
    let x: f64 = node4
        .split(", ")
        .nth(1)
        .expect("x")
        .parse()
        .expect("number");
    assert!((x / -3.885780586188048e-16 - 1.0).abs() < 1e-12);
    assert!(node4.ends_with(", 1.0000000000000002, -0.12345678901234568"));
}

const DAT: &str = "
 displacements (vx,vy,vz) for set ALLNODES and time  0.1000000E+01

         1  0.000000E+00  0.000000E+00  0.000000E+00
         2 -7.475167E-16 -4.955515E-16 -9.132113E-05
        21 -5.151383E-15 -7.981533E-14 -2.153120-102

 forces (fx,fy,fz) for set FIXED and time  0.1000000E+01

         1  1.133144E-06  1.976719E-07 -7.963029E+02

 total force (fx,fy,fz) for set FIXED and time  0.1000000E+01

        1.284507E-07  1.741088E-07  6.006663E+02
";

#[test]
fn dat_reader() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("job.dat");
    std::fs::write(&path, DAT).expect("write");
    let u = read_dat_displacements(&path).expect("read");
    assert_eq!(u.len(), 3);
    assert_eq!(u[1], (2, [-7.475167e-16, -4.955515e-16, -9.132113e-05]));
    assert_eq!(u[2].0, 21);
    assert_eq!(u[2].1[2], -2.153120e-102);
    let t = read_dat_totals(&path).expect("totals");
    assert_eq!(
        t,
        vec![(
            "FIXED".to_string(),
            [1.284507e-07, 1.741088e-07, 6.006663e+02]
        )]
    );
    std::fs::write(&path, DAT.replace("-9.132113E-05", "-9.13x")).expect("write");
    assert!(matches!(
        read_dat_displacements(&path),
        Err(FemError::Parse { line: 5, .. })
    ));
    assert!(matches!(
        read_dat_displacements(&dir.path().join("missing.dat")),
        Err(FemError::Io { .. })
    ));
}

#[test]
fn msh_reader_maps_gmsh_tet10_order() {
    // One quadratic tetrahedron in gmsh order (midsides 0-1, 1-2, 0-2, 0-3, 2-3, 1-3), negative orientation
    // avoided: corners (0,0,0), (1,0,0), (0,1,0), (0,0,1).
    let c = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let mid = |a: usize, b: usize| [0, 1, 2].map(|k| 0.5 * (c[a][k] + c[b][k]));
    let pts = [
        c[0],
        c[1],
        c[2],
        c[3],
        mid(0, 1),
        mid(1, 2),
        mid(0, 2),
        mid(0, 3),
        mid(2, 3),
        mid(1, 3),
    ];
    let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n10\n");
    for (i, p) in pts.iter().enumerate() {
        s.push_str(&format!("{} {} {} {}\n", 101 + i, p[0], p[1], p[2]));
    }
    s.push_str("$EndNodes\n$Elements\n2\n1 15 2 0 1 101\n2 11 2 0 1 101 102 103 104 105 106 107 108 109 110\n$EndElements\n");
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("t.msh");
    std::fs::write(&path, &s).expect("write");
    let t = read_msh_tets(&path).expect("read");
    let TetElements::Quadratic(e) = &t.tets else {
        panic!("expected quadratic tets")
    };
    assert_eq!(e.len(), 1);
    // Abaqus order: midsides of 0-1, 1-2, 2-0, 0-3, 1-3, 2-3 at the edge midpoints.
    let abaqus_edges = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)];
    for (k, (a, b)) in abaqus_edges.iter().enumerate() {
        let m = t.positions[e[0][4 + k] as usize];
        let want = 0.5 * (t.positions[e[0][*a] as usize] + t.positions[e[0][*b] as usize]);
        assert!((m - want).length() < 1e-15, "midside {k}");
    }
    // Unknown node and NaN are errors naming the line.
    std::fs::write(&path, s.replace("1 101 102 103", "1 101 199 103")).expect("write");
    assert!(matches!(
        read_msh_tets(&path),
        Err(FemError::Parse { line: 20, .. })
    ));
    std::fs::write(&path, s.replace("101 0 0 0", "101 NaN 0 0")).expect("write");
    assert!(matches!(
        read_msh_tets(&path),
        Err(FemError::Parse { line: 6, .. })
    ));
    // A huge declared node count does not allocate it.
    std::fs::write(
        &path,
        "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n999999999999\n1 0 0 0\n",
    )
    .expect("write");
    assert!(matches!(read_msh_tets(&path), Err(FemError::Parse { .. })));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    /// Node count, element count and mass of random grids; the output does not depend on anything but the model.
    #[test]
    fn grid_counts(nx in 1usize..6, ny in 1usize..6, t in 0.001f64..0.5, tri in any::<bool>()) {
        let mut m = grid(nx, ny, 0.0);
        if tri {
            let mut f = Faces::new();
            for q in m.faces.iter() {
                f.push(&[q[0], q[1], q[2]]);
                f.push(&[q[0], q[2], q[3]]);
            }
            m.faces = f;
        }
        let model = fixed_below(vec![shell("g", m, t)], 0.0);
        let (a, s) = inp(&model);
        let (b, _) = inp(&model);
        prop_assert_eq!(&a, &b);
        let corners = (nx + 1) * (ny + 1);
        let faces = nx * ny * if tri { 2 } else { 1 };
        prop_assert_eq!(s.element_count(), faces);
        let edges = nx * (ny + 1) + ny * (nx + 1) + nx * ny;
        prop_assert_eq!(s.nodes, if tri { corners + edges } else { corners });
        prop_assert!((s.total_mass - 7850.0 * t * (nx * ny) as f64).abs() < 1e-9 * s.total_mass);
        // Everything is at z = 0: every node fixed, all mass on fixed nodes.
        prop_assert_eq!(s.fixed_nodes, s.nodes);
        prop_assert!((s.fixed_mass - s.total_mass).abs() < 1e-9 * s.total_mass);
    }
}
