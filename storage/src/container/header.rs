//! The [`Header`]: what a container holds.

use serde::{Deserialize, Serialize};

/// What a container holds, stored (bincode via [`crate::wire`]) right after
/// the fixed preamble and under the header checksum.
///
/// The fields are free-form for this crate; the root crate gives them
/// meaning. Adding a field changes the byte layout, which takes a new format
/// version.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    /// What the records are, e.g. `"mrvis.stored-hierarchy"`; readers should
    /// check it before decoding frames.
    pub kind: String,
    /// Which storage backend (codec) produced the records.
    pub backend: String,
    /// The parameters that produced the file, as JSON text (not validated here).
    pub params_json: String,
    /// Named counts (clusters, cells, levels, ...), in the writer's order.
    pub counts: Vec<(String, u64)>,
    /// Opaque extra bytes for the root crate.
    pub metadata: Vec<u8>,
}

impl Header {
    /// A header with the given `kind` and `backend` and nothing else.
    #[must_use]
    pub fn new(kind: impl Into<String>, backend: impl Into<String>) -> Self {
        Self {
            kind: kind.into(),
            backend: backend.into(),
            ..Self::default()
        }
    }

    /// Returns `self` with `params_json` set.
    #[must_use]
    pub fn with_params_json(mut self, params_json: impl Into<String>) -> Self {
        self.params_json = params_json.into();
        self
    }

    /// Returns `self` with the named count appended.
    #[must_use]
    pub fn with_count(mut self, name: impl Into<String>, value: u64) -> Self {
        self.counts.push((name.into(), value));
        self
    }

    /// Returns `self` with `metadata` set.
    #[must_use]
    pub fn with_metadata(mut self, metadata: Vec<u8>) -> Self {
        self.metadata = metadata;
        self
    }

    /// The first count called `name`, if any.
    #[must_use]
    pub fn count(&self, name: &str) -> Option<u64> {
        self.counts
            .iter()
            .find(|(n, _)| n == name)
            .map(|&(_, value)| value)
    }
}
