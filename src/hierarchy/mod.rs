//! The binary cluster hierarchy over occluders (DESIGN.md §1, stage 1).
