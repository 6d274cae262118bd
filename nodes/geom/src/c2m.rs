//! Cloud-to-mesh (C2M) distances and their statistics.
