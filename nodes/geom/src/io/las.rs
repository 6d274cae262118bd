//! LAS 1.0–1.4 and LAZ (point formats 0–10) through the `las` crate.
//!
//! Coordinates are the scaled `f64` values; the origin is the header offset rounded by
//! [`crate::tolerance::suggested_origin`] (or, when the offset is small, the first point's).
//! Intensity, classification and point source id (→ `scan_id`) are kept. RGB is 16-bit in LAS:
//! when every channel value fits in 8 bits the file stored 8-bit values and they are kept as
//! they are, otherwise values are shifted down by 8 bits. GPS time, when present, becomes the
//! scalar field `gps_time`. COPC files are read as plain LAZ (the hierarchy is ignored).
//! Points are read in batches, so a header declaring more points than the file holds fails
//! with an error instead of allocating for the declared count.

use super::{Format, IoError, Position};
use crate::tolerance::suggested_origin;
use crate::{PointCloud, ScalarField};
use glam::DVec3;
use std::path::Path;

const BATCH: u64 = 1 << 18;

fn lerr(path: &Path, e: las::Error) -> IoError {
    IoError::Las {
        path: path.to_path_buf(),
        source: Box::new(e),
    }
}

/// Reads a LAS or LAZ cloud from borrowed bytes (copied: the las reader owns its source).
pub(crate) fn read(bytes: &[u8], path: &Path, format: Format) -> Result<PointCloud, IoError> {
    read_owned(bytes.to_vec(), path, format)
}

/// Reads a LAS or LAZ cloud from the file's bytes.
pub(crate) fn read_owned(
    bytes: Vec<u8>,
    path: &Path,
    format: Format,
) -> Result<PointCloud, IoError> {
    let len = bytes.len();
    let mut reader = las::Reader::new(std::io::Cursor::new(bytes)).map_err(|e| lerr(path, e))?;
    let header = reader.header().clone();
    let declared = header.number_of_points();
    let pf = header.point_format();
    let has_color = pf.has_color;
    let has_gps = pf.has_gps_time;
    let t = header.transforms();
    let mut origin = suggested_origin(DVec3::new(t.x.offset, t.y.offset, t.z.offset));
    // Cap the pre-allocation by what the file can hold (LAZ compresses ~10×).
    let min_record = if pf.is_compressed {
        1
    } else {
        pf.len().max(1) as usize
    };
    let cap = (declared as usize).min(len / min_record);
    let mut cloud = PointCloud {
        positions: Vec::with_capacity(cap),
        intensity: Some(Vec::with_capacity(cap)),
        classification: Some(Vec::with_capacity(cap)),
        scan_id: Some(Vec::with_capacity(cap)),
        ..Default::default()
    };
    let mut colors16: Vec<[u16; 3]> = Vec::with_capacity(if has_color { cap } else { 0 });
    let mut gps: Vec<f64> = Vec::with_capacity(if has_gps { cap } else { 0 });
    let mut first = true;
    let mut read = 0u64;
    let record_len = u64::from(pf.len()).max(1);
    if !pf.is_compressed && declared > len as u64 / record_len {
        return Err(IoError::parse(
            path,
            format,
            Position::Point(0),
            format!(
                "header declares {declared} points of {record_len} bytes, the file holds at most {}",
                len as u64 / record_len
            ),
        ));
    }
    // Batches of at most ~8 MiB of records, whatever the declared record length; LAZ batches
    // are larger (~128 MiB) so that the parallel decompressor gets whole chunks to share out.
    let budget = if pf.is_compressed { 128 << 20 } else { 8 << 20 };
    let batch = if pf.is_compressed { BATCH << 4 } else { BATCH }.min((budget / record_len).max(1));
    while read < declared {
        let pd = reader
            .read_points(batch.min(declared - read))
            .map_err(|e| lerr(path, e))?;
        if pd.is_empty() {
            return Err(IoError::parse(
                path,
                format,
                Position::Point(read),
                format!("header declares {declared} points, file ends after {read}"),
            ));
        }
        let start = cloud.positions.len();
        if first {
            if let (Some(x), Some(y), Some(z)) = (pd.x().next(), pd.y().next(), pd.z().next())
                && origin == DVec3::ZERO
            {
                let a = DVec3::new(x, y, z);
                if a.is_finite() {
                    origin = suggested_origin(a);
                }
            }
            first = false;
        }
        // Positions (relative to the origin, straight into the cloud) on one thread, the other
        // columns on another.
        let PointCloud {
            positions,
            intensity,
            classification,
            scan_id,
            ..
        } = &mut cloud;
        let (bad, ()) = rayon::join(
            || -> Option<u64> {
                positions.reserve(pd.len());
                for (i, ((x, y), z)) in pd.x().zip(pd.y()).zip(pd.z()).enumerate() {
                    let a = DVec3::new(x, y, z);
                    if !a.is_finite() {
                        return Some(read + i as u64);
                    }
                    positions.push(a - origin);
                }
                None
            },
            || {
                if let Some(v) = intensity.as_mut() {
                    v.extend(pd.intensity().map(f32::from));
                }
                if let Some(v) = classification.as_mut() {
                    v.extend(pd.classification());
                }
                if let Some(v) = scan_id.as_mut() {
                    v.extend(pd.point_source_id().map(u32::from));
                }
                if has_color && let Some(rgb) = pd.rgb() {
                    colors16.extend(rgb.map(|(r, g, b)| [r, g, b]));
                }
                if has_gps && let Some(t) = pd.gps_time() {
                    gps.extend(t);
                }
            },
        );
        if let Some(at) = bad {
            return Err(IoError::parse(
                path,
                format,
                Position::Point(at),
                format!("point {at} has a non-finite coordinate"),
            ));
        }
        read += (cloud.positions.len() - start) as u64;
    }
    cloud.origin = origin;
    let n = cloud.positions.len();
    colors16.resize(if has_color { n } else { 0 }, [0; 3]);
    gps.resize(if has_gps { n } else { 0 }, 0.0);
    if has_color {
        let wide = colors16.iter().any(|c| c.iter().any(|&v| v > 255));
        cloud.colors = Some(
            colors16
                .iter()
                .map(|c| c.map(|v| if wide { (v >> 8) as u8 } else { v as u8 }))
                .collect(),
        );
    }
    if has_gps {
        cloud.scalars.push(ScalarField {
            name: "gps_time".to_string(),
            values: gps,
        });
    }
    Ok(cloud)
}
