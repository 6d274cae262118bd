//! Decimation: quadric error metric edge collapse for triangles, quad-preserving decimation for quads.
