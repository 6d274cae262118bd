//! Fuzz target: the Obj reader must return Ok or an error for any bytes, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use montedoro_geom::io::{self, Format};

fuzz_target!(|data: &[u8]| {
    let _ = io::read_cloud_bytes(data, Format::Obj);
    let _ = io::read_mesh_bytes(data, Format::Obj);
});
