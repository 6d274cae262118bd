//! Scan-to-BIM geometry: slicing a cloud into ordered section profiles, fitting them, and lofting, extruding and capping them into surfaces and solids.
