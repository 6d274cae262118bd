//! pcd reader.

use super::IoError;
use crate::PointCloud;
use std::path::Path;

pub(crate) fn read(_bytes: &[u8], path: &Path) -> Result<PointCloud, IoError> {
    Err(IoError::unsupported(path, "not yet"))
}
