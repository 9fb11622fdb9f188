//! The kinetic sweep over θ ([`super`] module docs): the end points kept
//! sorted by projection, the depth of every gap, and the swaps of neighbours
//! taken from an indexed priority queue.

use mrvis_storage::ArcWindow;
use std::f64::consts::PI;

use super::beam::Beam;
use super::heap::IndexedHeap;
use super::integrate;
use super::sum::CompensatedSum;
use crate::{DVec2, Segment};

/// Owner of a point: S1 (0), S2 (1) or occluder `i` (`i + 2`).
const OWNER_S1: u32 = 0;
const OWNER_S2: u32 = 1;

#[derive(Clone, Copy, Default, PartialEq, Eq, Debug)]
struct Depth {
    s1: i32,
    s2: i32,
    occ: i32,
}

impl Depth {
    fn visible(self) -> bool {
        self.s1 == 1 && self.s2 == 1 && self.occ == 0
    }
}

pub(super) struct Sweep {
    pts: Vec<DVec2>,
    owner: Vec<u32>,
    /// Whether the point is currently the lower end of its owner's projection.
    lower: Vec<bool>,
    /// Point at each sorted position.
    order: Vec<u32>,
    /// Depth of the gap after each position (`gap[g]` between `g` and `g+1`).
    gap: Vec<Depth>,
    /// Σ over visible gaps of (right point − left point): the integrand is `c·n(θ)`.
    c: DVec2,
    heap: IndexedHeap,
    now: f64,
    pub(super) sum: CompensatedSum,
    pub(super) events: u64,
    since_refresh: usize,
    /// End of the arc and `n(end)`, for the cheap no-swap test.
    end: f64,
    n_end: DVec2,
}

impl Sweep {
    pub(super) fn new(beam: &Beam, clipped: &[Segment], range: ArcWindow) -> Self {
        let s1 = beam.s1();
        // S1's first end: a short S1's projections are then not O(R)
        // numbers differing by O(L1) (see `Beam::unoccluded`).
        let origin = s1.a;
        Self::with_origin(beam, clipped, range, origin)
    }

    pub(super) fn with_origin(
        beam: &Beam,
        clipped: &[Segment],
        range: ArcWindow,
        origin: DVec2,
    ) -> Self {
        let (s1, s2) = (beam.s1(), beam.s2());
        let mut pts = vec![s1.a - origin, s1.b - origin, s2.a - origin, s2.b - origin];
        let mut owner = vec![OWNER_S1, OWNER_S1, OWNER_S2, OWNER_S2];
        for (i, o) in clipped.iter().enumerate() {
            pts.push(o.a - origin);
            pts.push(o.b - origin);
            owner.push(i as u32 + 2);
            owner.push(i as u32 + 2);
        }
        let m = pts.len();
        // Sort at the start of Θ; ties by the order just after it (the derivative
        // of p·n(θ) is p·n'(θ)), then by index.
        let t0 = range.start;
        let n0 = crate::geometry::normal(t0);
        let dn0 = DVec2::new(-n0.y, n0.x);
        let mut order: Vec<u32> = (0..m as u32).collect();
        order.sort_by(|&i, &j| {
            let (p, q) = (pts[i as usize], pts[j as usize]);
            p.dot(n0)
                .total_cmp(&q.dot(n0))
                .then(p.dot(dn0).total_cmp(&q.dot(dn0)))
                .then(i.cmp(&j))
        });
        let mut lower = vec![false; m];
        let mut seen = vec![false; clipped.len() + 2];
        for &k in &order {
            let o = owner[k as usize] as usize;
            if !seen[o] {
                seen[o] = true;
                lower[k as usize] = true;
            }
        }
        let mut s = Self {
            pts,
            owner,
            lower,
            order,
            gap: vec![Depth::default(); m.saturating_sub(1)],
            c: DVec2::ZERO,
            heap: IndexedHeap::new(m.saturating_sub(1)),
            now: t0,
            sum: CompensatedSum::default(),
            events: 0,
            since_refresh: 0,
            end: range.end,
            n_end: crate::geometry::normal(range.end),
        };
        let mut d = Depth::default();
        for g in 0..m.saturating_sub(1) {
            d = s.add(d, s.order[g]);
            s.gap[g] = d;
        }
        s.refresh_c();
        for g in 0..m.saturating_sub(1) {
            s.schedule(g, range.end);
        }
        s
    }

    /// Depth after passing point `k` from left to right.
    fn add(&self, mut d: Depth, k: u32) -> Depth {
        let k = k as usize;
        let delta = if self.lower[k] { 1 } else { -1 };
        match self.owner[k] {
            OWNER_S1 => d.s1 += delta,
            OWNER_S2 => d.s2 += delta,
            _ => d.occ += delta,
        }
        d
    }

    fn gap_term(&self, g: usize) -> DVec2 {
        if self.gap[g].visible() {
            self.pts[self.order[g + 1] as usize] - self.pts[self.order[g] as usize]
        } else {
            DVec2::ZERO
        }
    }

    fn refresh_c(&mut self) {
        self.c = (0..self.gap.len()).fold(DVec2::ZERO, |acc, g| acc + self.gap_term(g));
        self.since_refresh = 0;
    }

    /// Schedules the next swap of the pair at positions `g, g+1`, if before `end`.
    fn schedule(&mut self, g: usize, end: f64) {
        let d = self.pts[self.order[g + 1] as usize] - self.pts[self.order[g] as usize];
        if d == DVec2::ZERO {
            self.heap.remove(g);
            return;
        }
        // Two zeros of d·n(θ) are π apart, so on an arc shorter than π/2 a pair
        // in order now that is still in order at the end does not swap in between.
        if end - self.now < 0.5 * PI && end == self.end && d.dot(self.n_end) > 0.0 {
            self.heap.remove(g);
            return;
        }
        // f(θ) = d·n(θ) = |d| cos(θ − φ) falls through 0 at θ* = φ + π/2 (mod 2π):
        // there the right point passes below the left one.
        let star = d.y.atan2(d.x) + 0.5 * PI;
        let lo = self.now - 0.5 * PI;
        let s = star - 2.0 * PI * ((star - lo) / (2.0 * PI)).floor();
        // s ∈ [now − π/2, now + 3π/2); s < now means the pair is already out of
        // order (a tie broken by rounding): swap it at once.
        let s = s.max(self.now);
        if s <= end {
            self.heap.set(g, s);
        } else {
            self.heap.remove(g);
        }
    }

    fn accumulate(&mut self, to: f64) {
        if to > self.now {
            self.sum
                .add(integrate::integrate_projection(self.c, self.now, to));
            self.now = to;
        }
    }

    pub(super) fn run(&mut self, end: f64) {
        let m = self.pts.len();
        while let Some((g, t)) = self.heap.peek() {
            if t > end {
                break;
            }
            self.accumulate(t);
            // Remove the old terms of the gaps around positions g, g+1.
            let lo = g.saturating_sub(1);
            let hi = (g + 1).min(self.gap.len() - 1);
            for h in lo..=hi {
                self.c -= self.gap_term(h);
            }
            let (x, y) = (self.order[g], self.order[g + 1]);
            self.order.swap(g, g + 1);
            if self.owner[x as usize] == self.owner[y as usize] {
                self.lower[x as usize] = !self.lower[x as usize];
                self.lower[y as usize] = !self.lower[y as usize];
            }
            let base = if g == 0 {
                Depth::default()
            } else {
                self.gap[g - 1]
            };
            self.gap[g] = self.add(base, self.order[g]);
            for h in lo..=hi {
                self.c += self.gap_term(h);
            }
            self.events += 1;
            self.since_refresh += 1;
            if self.since_refresh >= m {
                self.refresh_c();
            }
            for h in lo..=hi {
                if h == g && self.now + PI > end + 1e-9 {
                    // The pair just swapped swaps back only half a turn later,
                    // beyond the end of this arc.
                    self.heap.remove(g);
                } else {
                    self.schedule(h, end);
                }
            }
        }
        self.accumulate(end);
    }
}
