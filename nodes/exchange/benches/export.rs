//! Export benchmarks: IFC with 1,000 mesh elements and 1M triangles; STEP with 30k bicubic patches (one per quad)
//! and the same area as a merged layout of a few large bicubic surfaces. Sizes are printed once.

use glam::DVec3;
use montedoro_exchange::ifc::{BimElement, BimModel, Body, IfcClass, IfcOptions, write_ifc};
use montedoro_exchange::shapes;
use montedoro_exchange::step::{ShellKind, StepObject, StepOptions, write_step};
use montedoro_geom::Mesh;
use std::io::Write;

fn main() {
    divan::main();
}

/// Counts bytes and drops them (the benchmark measures encoding, not the disk).
#[derive(Default)]
struct Count(u64);
impl Write for Count {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0 += b.len() as u64;
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn grid_mesh(offset: DVec3, n: usize) -> Mesh {
    let mut pts = Vec::with_capacity((n + 1) * (n + 1));
    for i in 0..=n {
        for j in 0..=n {
            let (x, y) = (i as f64 * 0.01, j as f64 * 0.01);
            pts.push(offset + DVec3::new(x, y, 0.05 * (7.0 * x).sin() * (5.0 * y).cos()));
        }
    }
    let id = |i: usize, j: usize| (i * (n + 1) + j) as u32;
    let mut tris = Vec::with_capacity(2 * n * n);
    for i in 0..n {
        for j in 0..n {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::from_triangles(pts, &tris)
}

fn ifc_model() -> BimModel {
    // 1,000 elements x 2 * 22 * 22 = 968 triangles ≈ 0.97M triangles; 10 of them with 3,200 more to reach 1M.
    let elements = (0..1000)
        .map(|k| {
            let n = if k < 10 { 44 } else { 22 };
            BimElement {
                name: format!("element {k}"),
                class: IfcClass::BuildingElementProxy,
                predefined_type: None,
                body: Body {
                    surfaces: vec![],
                    mesh: Some(grid_mesh(
                        DVec3::new((k % 40) as f64, (k / 40) as f64, 0.0),
                        n,
                    )),
                },
                material: None,
                psets: vec![],
                catalogue: None,
            }
        })
        .collect();
    BimModel {
        project: "bench".into(),
        site: "site".into(),
        building: "building".into(),
        storey: "storey".into(),
        elements,
    }
}

#[divan::bench(sample_count = 5)]
fn ifc_1000_elements_1m_triangles(b: divan::Bencher) {
    let model = ifc_model();
    let tris: usize = model
        .elements
        .iter()
        .filter_map(|e| e.body.mesh.as_ref())
        .map(|m| m.face_count())
        .sum();
    let mut c = Count::default();
    if write_ifc(&mut c, &model, &IfcOptions::default()).is_ok() {
        println!(
            "IFC: {} elements, {tris} triangles, {:.1} MB",
            model.elements.len(),
            c.0 as f64 / 1e6
        );
    }
    b.bench(|| {
        let mut c = Count::default();
        let r = write_ifc(&mut c, &model, &IfcOptions::default());
        divan::black_box((r.is_ok(), c.0))
    });
}

fn step_bench(b: divan::Bencher, objects: Vec<StepObject>, label: &str) {
    let n: usize = objects.iter().map(|o| o.surfaces.len()).sum();
    let mut c = Count::default();
    if write_step(&mut c, &objects, &StepOptions::default()).is_ok() {
        println!(
            "STEP {label}: {n} surfaces, {:.2} MB, {:.0} bytes/surface",
            c.0 as f64 / 1e6,
            c.0 as f64 / n as f64
        );
    }
    b.bench(|| {
        let mut c = Count::default();
        let r = write_step(&mut c, &objects, &StepOptions::default());
        divan::black_box((r.is_ok(), c.0))
    });
}

#[divan::bench(sample_count = 5)]
fn step_30k_bicubic_patches(b: divan::Bencher) {
    let objects = vec![StepObject {
        name: "per-face".into(),
        surfaces: shapes::wavy_sheet(200, 150, 0.01),
        shell: ShellKind::Auto,
    }];
    step_bench(b, objects, "per-face");
}

#[divan::bench(sample_count = 5)]
fn step_merged_layout_30k_spans(b: divan::Bencher) {
    // The same 200 x 150 spans as 12 merged bicubic surfaces of 50 x 50 spans.
    let surfaces = (0..4)
        .flat_map(|i| (0..3).map(move |j| (i, j)))
        .filter_map(|(i, j)| {
            shapes::merged_sheet(
                50,
                50,
                0.01,
                DVec3::new(i as f64 * 0.5, j as f64 * 0.5, 0.0),
            )
        })
        .collect();
    let objects = vec![StepObject {
        name: "patches".into(),
        surfaces,
        shell: ShellKind::Auto,
    }];
    step_bench(b, objects, "merged");
}
