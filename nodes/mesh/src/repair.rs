//! Mesh repair: welding, degenerate and duplicate faces, non-manifold splitting, orientation, hole filling, self-intersections, small components.
