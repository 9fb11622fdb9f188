//! An independent exact reference for the two-sided 2D form factor
//! (docs/design.md §2.2), written without the library's `Beam`, integrator or
//! kinetic sweep:
//!
//! `F = (1/(2 L1)) ∫_0^π ∫_{W(θ)} v(θ, ρ) dρ dθ`, with `W(θ) = proj_θ S1 ∩ proj_θ S2`
//! and `v = 0` iff some occluder meets the *open* chord of `L(θ, ρ)` between
//! its crossings with S1 and S2 (the library's documented convention: an
//! occluder lying along S1 or S2 blocks a null set only).
//!
//! # Method
//!
//! At fixed θ, a point of `L(θ, ρ)` is `x = ρ n + t n⊥` (docs/design.md §2.1;
//! `n⊥ = (−sin θ, cos θ)`). A segment crosses `L(θ, ρ)` for ρ in its
//! projection interval, at a `t` that is linear in ρ there. For occluder i the
//! differences `d1(ρ) = t_i − t_1` and `d2(ρ) = t_i − t_2` are linear on
//! `I = W ∩ proj_θ(occluder)`, and the line is blocked iff `d1`, `d2` have
//! strictly opposite signs: a union of two intervals, computed in closed form
//! from the values at the ends of `I`. The visible length at θ is `|W|` minus
//! the length of the union of all blocked intervals (sorted and merged).
//!
//! The θ integral is adaptive Gauss–Kronrod 7/15 (QUADPACK's nodes), started
//! on the pieces between the angles where two points among {end points of
//! all segments, crossings of occluders with S1 or S2} project to the same ρ
//! (between those angles the integrand is `a cos θ + b sin θ`); adaptivity
//! guards against any break this list misses.

// QUADPACK publishes the Gauss–Kronrod constants to 33 digits; they are kept verbatim.
#![allow(clippy::excessive_precision)]

use mrvis::{DVec2, Segment};
use std::f64::consts::PI;

/// Gauss–Kronrod 15-point abscissae on [−1, 1] (non-negative half, QUADPACK `qk15`).
const XGK: [f64; 8] = [
    0.991_455_371_120_812_639_206_854_697_526_329,
    0.949_107_912_342_758_524_526_189_684_047_851,
    0.864_864_423_359_769_072_789_712_788_640_926,
    0.741_531_185_599_394_439_863_864_773_280_788,
    0.586_087_235_467_691_130_294_144_845_693_013,
    0.405_845_151_377_397_166_906_606_412_076_961,
    0.207_784_955_007_898_467_600_689_403_773_245,
    0.0,
];
/// Kronrod weights matching [`XGK`] (QUADPACK `qk15`).
const WGK: [f64; 8] = [
    0.022_935_322_010_529_224_963_732_008_058_970,
    0.063_092_092_629_978_553_290_700_663_189_204,
    0.104_790_010_322_250_183_839_876_322_541_518,
    0.140_653_259_715_525_918_745_189_590_510_238,
    0.169_004_726_639_267_902_826_583_426_598_550,
    0.190_350_578_064_785_409_913_256_402_421_014,
    0.204_432_940_075_298_892_414_161_999_234_649,
    0.209_482_141_084_727_828_012_999_174_891_714,
];
/// 7-point Gauss weights at `XGK[1], XGK[3], XGK[5], XGK[7]` (QUADPACK `qk15`).
const WG: [f64; 4] = [
    0.129_484_966_168_869_693_270_611_432_679_082,
    0.279_705_391_489_276_667_901_467_771_423_780,
    0.381_830_050_505_118_944_950_369_775_488_975,
    0.417_959_183_673_469_387_755_102_040_816_327,
];

/// One Gauss–Kronrod 7/15 step on `[a, b]`: (Kronrod value, |Kronrod − Gauss|).
pub fn gk15(f: &mut impl FnMut(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = WGK[7] * fc;
    let mut g = WG[3] * fc;
    for j in 0..7 {
        let x = h * XGK[j];
        let s = f(c - x) + f(c + x);
        k += WGK[j] * s;
        if j % 2 == 1 {
            g += WG[j / 2] * s;
        }
    }
    (k * h, ((k - g) * h).abs())
}

/// Adaptive Gauss–Kronrod on `[a, b]` to absolute tolerance `tol`; returns
/// (integral, summed error estimate).
pub fn adaptive(
    f: &mut impl FnMut(f64) -> f64,
    a: f64,
    b: f64,
    tol: f64,
    depth: u32,
) -> (f64, f64) {
    let (k, e) = gk15(f, a, b);
    if e <= tol || depth == 0 || b - a <= 1e-14 {
        return (k, e);
    }
    let m = 0.5 * (a + b);
    let (k1, e1) = adaptive(f, a, m, 0.5 * tol, depth - 1);
    let (k2, e2) = adaptive(f, m, b, 0.5 * tol, depth - 1);
    (k1 + k2, e1 + e2)
}

/// A segment in the frame of the reference, with its end points.
#[derive(Clone, Copy)]
struct Seg {
    a: DVec2,
    b: DVec2,
}

impl Seg {
    /// (ρ interval, t(ρ) evaluator data) at direction `(n, u)`.
    fn proj(&self, n: DVec2) -> (f64, f64) {
        (self.a.dot(n), self.b.dot(n))
    }
    /// `t` of the crossing of `L(θ, ρ)` with this segment (`x·n⊥`), linear in ρ.
    fn t_at(&self, n: DVec2, u: DVec2, rho: f64) -> f64 {
        let (pa, pb) = self.proj(n);
        let ta = self.a.dot(u);
        if pa == pb {
            return ta;
        }
        let s = ((rho - pa) / (pb - pa)).clamp(0.0, 1.0);
        ta + s * (self.b - self.a).dot(u)
    }
}

/// Crossing point of two closed segments, if they cross at a single point.
fn crossing(p: &Seg, q: &Seg) -> Option<DVec2> {
    let r = p.b - p.a;
    let s = q.b - q.a;
    let den = r.perp_dot(s);
    if den == 0.0 {
        return None;
    }
    let w = q.a - p.a;
    let tp = w.perp_dot(s) / den;
    let tq = w.perp_dot(r) / den;
    if (-1e-12..=1.0 + 1e-12).contains(&tp) && (-1e-12..=1.0 + 1e-12).contains(&tq) {
        Some(p.a + r * tp)
    } else {
        None
    }
}

/// The sub-interval of `[lo, hi]` where the linear function with values
/// `e_lo`, `e_hi` at the ends is `> 0`.
fn positive_part(lo: f64, hi: f64, e_lo: f64, e_hi: f64) -> Option<(f64, f64)> {
    match (e_lo > 0.0, e_hi > 0.0) {
        (true, true) => Some((lo, hi)),
        (false, false) => None,
        (true, false) => Some((lo, lo + (hi - lo) * (e_lo / (e_lo - e_hi)))),
        (false, true) => Some((lo + (hi - lo) * (e_lo / (e_lo - e_hi)), hi)),
    }
}

fn intersect(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<(f64, f64)> {
    let (a, b) = (a?, b?);
    let lo = a.0.max(b.0);
    let hi = a.1.min(b.1);
    (hi > lo).then_some((lo, hi))
}

/// The reference evaluator for one configuration.
pub struct Reference {
    s1: Seg,
    s2: Seg,
    occ: Vec<Seg>,
    /// Tolerance on the along-line distances `d1`, `d2` (below it an occluder
    /// counts as lying on S1 or S2): 1e-15 × scale only absorbs the rounding
    /// noise of `d` for an occluder lying exactly on S1/S2; for any other
    /// occluder it moves a blocked-interval end by O(tol), i.e. F by ~1e-15.
    tol: f64,
    scratch: Vec<(f64, f64)>,
}

/// Result of the reference: F, F0 (same integrator, no occluders), and the
/// Gauss–Kronrod error estimate of F.
#[derive(Clone, Copy, Debug)]
pub struct RefResult {
    /// F.
    pub form_factor: f64,
    /// The summed |Kronrod − Gauss| estimate, in units of F.
    pub error_estimate: f64,
    /// Number of starting pieces.
    pub pieces: usize,
}

impl Reference {
    /// Sets up the reference; all points are taken relative to the centre of
    /// the bounding box of S1 ∪ S2 (translation invariance).
    pub fn new(s1: Segment, s2: Segment, occluders: &[Segment]) -> Self {
        let lo = s1.a.min(s1.b).min(s2.a).min(s2.b);
        let hi = s1.a.max(s1.b).max(s2.a).max(s2.b);
        let c = 0.5 * (lo + hi);
        let scale = (hi - lo).max_element();
        let m = |s: &Segment| Seg {
            a: s.a - c,
            b: s.b - c,
        };
        Self {
            s1: m(&s1),
            s2: m(&s2),
            occ: occluders.iter().filter(|o| o.a != o.b).map(m).collect(),
            tol: 1e-15 * scale,
            scratch: Vec::new(),
        }
    }

    /// Visible length `|W(θ) ∩ {v = 1}|` at direction θ.
    pub fn visible_length(&mut self, theta: f64) -> f64 {
        let (sn, cs) = theta.sin_cos();
        let n = DVec2::new(cs, sn);
        let u = DVec2::new(-sn, cs);
        let (a1, b1) = self.s1.proj(n);
        let (a2, b2) = self.s2.proj(n);
        let wlo = a1.min(b1).max(a2.min(b2));
        let whi = a1.max(b1).min(a2.max(b2));
        if whi <= wlo {
            return 0.0;
        }
        self.scratch.clear();
        let tol = self.tol;
        for o in &self.occ {
            let (pa, pb) = o.proj(n);
            let lo = wlo.max(pa.min(pb));
            let hi = whi.min(pa.max(pb));
            if hi <= lo {
                continue;
            }
            let to = (o.t_at(n, u, lo), o.t_at(n, u, hi));
            let t1 = (self.s1.t_at(n, u, lo), self.s1.t_at(n, u, hi));
            let t2 = (self.s2.t_at(n, u, lo), self.s2.t_at(n, u, hi));
            let d1 = (to.0 - t1.0, to.1 - t1.1);
            let d2 = (to.0 - t2.0, to.1 - t2.1);
            // Blocked iff d1 > 0 > d2 or d1 < 0 < d2 (strictly, beyond `tol`).
            let p1 = positive_part(lo, hi, d1.0 - tol, d1.1 - tol);
            let n1 = positive_part(lo, hi, -d1.0 - tol, -d1.1 - tol);
            let p2 = positive_part(lo, hi, d2.0 - tol, d2.1 - tol);
            let n2 = positive_part(lo, hi, -d2.0 - tol, -d2.1 - tol);
            if let Some(iv) = intersect(p1, n2) {
                self.scratch.push(iv);
            }
            if let Some(iv) = intersect(n1, p2) {
                self.scratch.push(iv);
            }
        }
        self.scratch.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut blocked = 0.0;
        let mut cur: Option<(f64, f64)> = None;
        for &(lo, hi) in &self.scratch {
            match cur {
                Some((clo, chi)) if lo <= chi => cur = Some((clo, chi.max(hi))),
                Some((clo, chi)) => {
                    blocked += chi - clo;
                    cur = Some((lo, hi));
                }
                None => cur = Some((lo, hi)),
            }
        }
        if let Some((clo, chi)) = cur {
            blocked += chi - clo;
        }
        (whi - wlo - blocked).max(0.0)
    }

    /// The break angles in `[0, π]`.
    fn breaks(&self) -> Vec<f64> {
        let mut pts = vec![self.s1.a, self.s1.b, self.s2.a, self.s2.b];
        for o in &self.occ {
            pts.push(o.a);
            pts.push(o.b);
            for s in [&self.s1, &self.s2] {
                if let Some(x) = crossing(o, s) {
                    pts.push(x);
                }
            }
        }
        let mut th = vec![0.0, PI];
        for i in 0..pts.len() {
            for j in 0..i {
                let d = pts[i] - pts[j];
                if d == DVec2::ZERO {
                    continue;
                }
                // p·n(θ) = q·n(θ) iff n(θ) ⊥ (p − q) (docs/design.md §2.1).
                let mut t = d.y.atan2(d.x) + 0.5 * PI;
                while t >= PI {
                    t -= PI;
                }
                while t < 0.0 {
                    t += PI;
                }
                th.push(t);
            }
        }
        th.sort_by(f64::total_cmp);
        th.dedup_by(|a, b| (*a - *b).abs() < 1e-15);
        th
    }

    /// F to an absolute Gauss–Kronrod estimate of about 1e-12 or better.
    pub fn form_factor(&mut self) -> RefResult {
        let l1 = (self.s1.b - self.s1.a).length();
        let th = self.breaks();
        // Absolute tolerance on ∫|visible| dθ: 1e-13 of 2 L1 F units, shared by width.
        let total_tol = 1e-13 * 2.0 * l1;
        let mut sum = 0.0;
        let mut comp = 0.0;
        let mut err = 0.0;
        let pieces = th.len() - 1;
        for w in th.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b <= a {
                continue;
            }
            let mut f = |t: f64| self.visible_length(t);
            let (v, e) = adaptive(&mut f, a, b, total_tol * (b - a) / PI, 30);
            // Kahan–Babuška summation of the pieces.
            let s = sum + v;
            comp += if sum.abs() >= v.abs() {
                (sum - s) + v
            } else {
                (v - s) + sum
            };
            sum = s;
            err += e;
        }
        RefResult {
            form_factor: (sum + comp) / (2.0 * l1),
            error_estimate: err / (2.0 * l1),
            pieces,
        }
    }
}

/// Convenience: the reference F for a configuration.
pub fn reference(s1: Segment, s2: Segment, occluders: &[Segment]) -> RefResult {
    Reference::new(s1, s2, occluders).form_factor()
}
