//! Quad mesh to NURBS: per-face bicubic patches from the Catmull–Clark limit surface, and regular regions merged into large fitted B-spline patches.
