//! Angular domains cut into cells.
//!
//! The 2D library stores functions of the line direction θ on the circle
//! `[0, π)` ([`Circle`]). The [`Domain`] trait keeps callers free of that
//! assumption so that a sphere domain (3D, docs/design.md §2.10) can be added
//! later: a domain only has to map points and windows to cells.

use serde::{Deserialize, Serialize};

/// A domain cut into a finite number of cells, on which enclosures live.
pub trait Domain: Copy + Send + Sync + std::fmt::Debug + PartialEq + 'static {
    /// A point of the domain (an angle θ on the circle).
    type Point: Copy + std::fmt::Debug;
    /// A window of the domain (an arc on the circle).
    type Window: Copy + std::fmt::Debug;
    /// Number of cells.
    fn cell_count(&self) -> usize;
    /// The cell that contains `p`. Total for every finite point.
    fn cell_of(&self, p: Self::Point) -> usize;
    /// Calls `f` with every cell that window `w` touches, each once.
    fn for_each_cell_in(&self, w: Self::Window, f: &mut dyn FnMut(usize));
}

/// The periodic interval `[0, period)` cut into `cells` equal, closed cells;
/// cell `i` covers `[i·w, (i+1)·w]` with `w = period / cells`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    cells: u32,
    period: f64,
}

impl Circle {
    /// The half-turn `[0, π)` on which 2D line directions live (docs/design.md §2.1).
    ///
    /// # Errors
    /// [`StorageError::BadParameter`](crate::StorageError::BadParameter) if `cells` is zero or above 2^20.
    pub fn half_turn(cells: usize) -> Result<Self, crate::error::StorageError> {
        Self::new(cells, std::f64::consts::PI)
    }

    /// A circle of any positive, finite `period`.
    ///
    /// # Errors
    /// [`StorageError::BadParameter`](crate::StorageError::BadParameter) if `cells` is zero or above 2^20,
    /// or the period is not finite and positive.
    pub fn new(cells: usize, period: f64) -> Result<Self, crate::error::StorageError> {
        if cells == 0 || cells > (1 << 20) {
            return Err(crate::error::StorageError::BadParameter {
                name: "cells",
                reason: format!("must be in 1..=1048576, found {cells}"),
            });
        }
        if !(period.is_finite() && period > 0.0) {
            return Err(crate::error::StorageError::BadParameter {
                name: "period",
                reason: format!("must be finite and positive, found {period}"),
            });
        }
        Ok(Self {
            cells: cells as u32,
            period,
        })
    }

    /// Number of cells.
    #[must_use]
    pub fn cells(&self) -> usize {
        self.cells as usize
    }

    /// The period of the circle (π for line directions).
    #[must_use]
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Width of one cell.
    #[must_use]
    pub fn cell_width(&self) -> f64 {
        self.period / f64::from(self.cells)
    }

    /// `theta` reduced into `[0, period)`.
    #[must_use]
    pub fn wrap(&self, theta: f64) -> f64 {
        let r = theta.rem_euclid(self.period);
        if r >= self.period { 0.0 } else { r }
    }

    /// The closed angular range `[start, end]` of cell `c`.
    #[must_use]
    pub fn cell_range(&self, c: usize) -> (f64, f64) {
        let w = self.cell_width();
        (c as f64 * w, (c + 1) as f64 * w)
    }

    /// The cell that contains `theta` (any finite real; wrapped). Non-finite
    /// angles map to cell 0; callers that care must reject them earlier.
    #[must_use]
    pub fn cell_of_angle(&self, theta: f64) -> usize {
        if !theta.is_finite() {
            return 0;
        }
        let c = (self.wrap(theta) / self.cell_width()).floor();
        (c.max(0.0) as usize).min(self.cells() - 1)
    }

    /// The cells that `window` touches, as a run that may wrap past the last
    /// cell. A window as long as the period (or longer) touches every cell.
    #[must_use]
    pub fn span(&self, window: ArcWindow) -> CellSpan {
        let n = self.cells();
        let len = window.end - window.start;
        if !(len.is_finite() && window.start.is_finite()) || len >= self.period {
            return CellSpan { first: 0, len: n };
        }
        let first = self.cell_of_angle(window.start);
        let last = self.cell_of_angle(window.end);
        // Ends in one cell: the window stays in it, or it wraps all the way
        // round back into it (it is then longer than a cell, or its wrapped
        // end lies before its start) and touches every cell; counting the
        // second case as one cell broke laws 3 and 4 (regression test
        // `window_just_shorter_than_a_period_touches_every_cell`).
        let wrapped_round = last == first
            && (len > self.cell_width() || self.wrap(window.end) < self.wrap(window.start));
        let count = if wrapped_round {
            n
        } else if last >= first {
            last - first + 1
        } else {
            n - first + last + 1
        };
        CellSpan {
            first,
            len: count.min(n),
        }
    }
}

impl Domain for Circle {
    type Point = f64;
    type Window = ArcWindow;

    fn cell_count(&self) -> usize {
        self.cells()
    }

    fn cell_of(&self, p: f64) -> usize {
        self.cell_of_angle(p)
    }

    fn for_each_cell_in(&self, w: ArcWindow, f: &mut dyn FnMut(usize)) {
        for c in self.span(w).cells(self.cells()) {
            f(c);
        }
    }
}

/// A closed arc `[start, end]` of the circle, `end ≥ start`. The ends may be
/// any reals: they are taken modulo the period, so windows may wrap.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArcWindow {
    /// First angle of the window.
    pub start: f64,
    /// Last angle of the window (≥ `start`).
    pub end: f64,
}

impl ArcWindow {
    /// The arc from `start` to `end`; the two are swapped if given in reverse.
    #[must_use]
    pub fn new(start: f64, end: f64) -> Self {
        if end >= start {
            Self { start, end }
        } else {
            Self {
                start: end,
                end: start,
            }
        }
    }
}

/// A run of `len` consecutive cells starting at `first`, wrapping modulo the
/// cell count `n` it was made for. Iterating yields cell indices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellSpan {
    /// First cell of the run.
    pub first: usize,
    /// Number of cells in the run (1 ≤ len ≤ n).
    pub len: usize,
}

impl CellSpan {
    /// The cell indices of the run, for a domain of `n` cells.
    pub fn cells(self, n: usize) -> impl Iterator<Item = usize> {
        (0..self.len).map(move |k| (self.first + k) % n)
    }
}
