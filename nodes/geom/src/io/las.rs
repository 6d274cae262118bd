//! las reader.

use super::{Format, IoError};
use crate::PointCloud;
use std::path::Path;

pub(crate) fn read(_bytes: &[u8], path: &Path, _format: Format) -> Result<PointCloud, IoError> {
    Err(IoError::unsupported(path, "not yet"))
}
