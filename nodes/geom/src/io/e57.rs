//! E57 through the `e57` crate: every `data3d` scan, each scan's pose applied, Cartesian or
//! spherical coordinates (converted), intensity as stored (not normalised), colours (normalised
//! by the scan's colour limits, then 0..255), `scan_id` = index of the scan in the file.
//! Points marked invalid (no valid Cartesian or spherical coordinate, or only a direction) are
//! skipped. The origin comes from the first valid point.

use super::{Format, IoError, Position};
use crate::PointCloud;
use crate::tolerance::suggested_origin;
use glam::DVec3;
use std::path::Path;

fn eerr(path: &Path, e: e57::Error) -> IoError {
    IoError::E57 {
        path: path.to_path_buf(),
        source: Box::new(e),
    }
}

/// Reads every scan of an E57 file into one cloud.
pub(crate) fn read(bytes: &[u8], path: &Path) -> Result<PointCloud, IoError> {
    let mut reader = e57::E57Reader::new(std::io::Cursor::new(bytes)).map_err(|e| eerr(path, e))?;
    let scans = reader.pointclouds();
    let any_color = scans.iter().any(|s| s.has_color());
    let any_intensity = scans.iter().any(|s| s.has_intensity());
    let cap = scans
        .iter()
        .map(|s| s.records)
        .fold(0u64, u64::saturating_add)
        .min(bytes.len() as u64 / 2) as usize;
    let mut cloud = PointCloud {
        positions: Vec::with_capacity(cap),
        scan_id: Some(Vec::with_capacity(cap)),
        colors: any_color.then(|| Vec::with_capacity(cap)),
        intensity: any_intensity.then(|| Vec::with_capacity(cap)),
        ..Default::default()
    };
    let mut origin: Option<DVec3> = None;
    let mut index = 0u64;
    for (si, scan) in scans.iter().enumerate() {
        let mut it = reader.pointcloud_simple(scan).map_err(|e| eerr(path, e))?;
        it.apply_pose(true);
        it.spherical_to_cartesian(true);
        it.intensity_to_color(false);
        it.normalize_intensity(false);
        it.normalize_color(true);
        for p in it {
            let p = p.map_err(|e| eerr(path, e))?;
            index += 1;
            let e57::CartesianCoordinate::Valid { x, y, z } = p.cartesian else {
                continue;
            };
            let a = DVec3::new(x, y, z);
            if !a.is_finite() {
                return Err(IoError::parse(
                    path,
                    Format::E57,
                    Position::Point(index - 1),
                    format!("scan {si}: point {} has a non-finite coordinate", index - 1),
                ));
            }
            let o = *origin.get_or_insert_with(|| suggested_origin(a));
            cloud.positions.push(a - o);
            if let Some(s) = cloud.scan_id.as_mut() {
                s.push(si as u32);
            }
            if let Some(c) = cloud.colors.as_mut() {
                let col = p.color.map_or([0; 3], |c| {
                    [c.red, c.green, c.blue].map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8)
                });
                c.push(col);
            }
            if let Some(v) = cloud.intensity.as_mut() {
                v.push(p.intensity.unwrap_or(0.0));
            }
        }
    }
    cloud.origin = origin.unwrap_or(DVec3::ZERO);
    Ok(cloud)
}
