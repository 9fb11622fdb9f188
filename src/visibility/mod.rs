//! Exact per-direction visibility and per-cluster directional functions (DESIGN.md §2.3).
