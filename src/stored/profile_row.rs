//! One fine cell's cumulative blocked profile row as the evaluator reads it
//! (the data of [`super::profiles`], the input of the evaluator's profile
//! form).

/// One sequence `X_0..=X_K` of a fine cell's profile, read with a stride:
/// decoded chunks are stored edge-major (for each edge, the chunk's cells
/// in order), so that the pieces of Θ, which walk the cells in order with
/// window ends that drift slowly across the edges, read memory almost
/// sequentially.
#[derive(Clone, Copy)]
pub(crate) struct Seq<'a> {
    pub data: &'a [f32],
    pub base: usize,
    pub stride: usize,
    /// `K`.
    pub last: usize,
}

impl Seq<'_> {
    /// `X_k` as f64.
    #[inline]
    pub(crate) fn at(&self, k: usize) -> f64 {
        f64::from(self.data[self.base + k * self.stride])
    }

    /// `X_0..=X_K` (for reports and validation).
    #[must_use]
    pub fn to_vec(self) -> Vec<f32> {
        (0..=self.last)
            .map(|k| self.data[self.base + k * self.stride])
            .collect()
    }
}

/// One fine cell's profile row ([`crate::visibility::profile`]):
/// `O_0..=O_K` and `I_0..=I_K`, lower and upper ends.
pub(crate) struct ProfileRow<'a> {
    pub o_lo: Seq<'a>,
    pub o_hi: Seq<'a>,
    pub i_lo: Seq<'a>,
    pub i_hi: Seq<'a>,
}
