//! Scenes of opaque occluder segments: the text format ([`parse`]), loading
//! and atomic writing, and seeded generators ([`generate`]).

use serde::{Deserialize, Serialize};

use crate::Segment;

pub mod rng;

/// A scene: opaque occluder segments (transmittance 0, the paper's case).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The occluders.
    pub occluders: Vec<Segment>,
}
