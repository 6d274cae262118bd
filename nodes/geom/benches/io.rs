//! Reader throughput: a generated 10M-point binary PLY (`x y z` float + `uchar` rgb, the usual
//! scanner export) and a generated 2M-point LAZ, both written to a temporary folder at start.
//! `tests/interop/bench_io_peers.py` times open3d and laspy on the same kind of files.

use divan::Bencher;
use montedoro_geom::io::read_cloud;
use montedoro_geom::rng::Rng;
use std::io::Write;
use std::path::PathBuf;
use std::sync::OnceLock;

const PLY_POINTS: usize = 10_000_000;
const LAZ_POINTS: usize = 2_000_000;

struct Files {
    _dir: tempfile::TempDir,
    ply: PathBuf,
    laz: PathBuf,
}

fn files() -> &'static Files {
    static F: OnceLock<Files> = OnceLock::new();
    F.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let ply = dir.path().join("bench.ply");
        let laz = dir.path().join("bench.laz");
        write_ply(&ply).expect("write ply");
        write_laz(&laz).expect("write laz");
        Files {
            _dir: dir,
            ply,
            laz,
        }
    })
}

fn write_ply(path: &std::path::Path) -> std::io::Result<()> {
    let mut rng = Rng::new(7);
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\nelement vertex {PLY_POINTS}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )?;
    for _ in 0..PLY_POINTS {
        for _ in 0..3 {
            w.write_all(&(rng.range(-50.0, 50.0) as f32).to_le_bytes())?;
        }
        w.write_all(&[
            rng.below(256) as u8,
            rng.below(256) as u8,
            rng.below(256) as u8,
        ])?;
    }
    w.flush()
}

fn write_laz(path: &std::path::Path) -> Result<(), las::Error> {
    let mut rng = Rng::new(8);
    let mut b = las::Builder::from((1, 2));
    b.point_format = las::point::Format::new(3)?;
    b.point_format.is_compressed = true;
    b.transforms = las::Vector {
        x: las::Transform {
            scale: 0.001,
            offset: 500_000.0,
        },
        y: las::Transform {
            scale: 0.001,
            offset: 4_200_000.0,
        },
        z: las::Transform {
            scale: 0.001,
            offset: 0.0,
        },
    };
    let header = b.into_header()?;
    let mut w = las::Writer::from_path(path, header)?;
    for _ in 0..LAZ_POINTS {
        w.write_point(las::Point {
            x: 500_000.0 + rng.range(0.0, 100.0),
            y: 4_200_000.0 + rng.range(0.0, 100.0),
            z: rng.range(0.0, 30.0),
            intensity: rng.below(4096) as u16,
            gps_time: Some(rng.range(0.0, 1e5)),
            color: Some(las::Color::new(
                rng.below(65536) as u16,
                rng.below(65536) as u16,
                rng.below(65536) as u16,
            )),
            ..Default::default()
        })?;
    }
    w.close()
}

fn main() {
    files();
    divan::main();
}

#[divan::bench(sample_count = 5, sample_size = 1)]
fn read_binary_ply_10m(b: Bencher) {
    let f = files();
    b.bench(|| read_cloud(&f.ply).expect("read ply").len());
}

#[divan::bench(sample_count = 5, sample_size = 1)]
fn read_laz_2m(b: Bencher) {
    let f = files();
    b.bench(|| read_cloud(&f.laz).expect("read laz").len());
}
