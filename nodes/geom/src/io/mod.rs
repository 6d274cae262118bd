//! Survey file formats: readers and writers.
