//! Seeded, deterministic scene generators: `canopy` (random leaves in a box),
//! `periodic` (the paper's Fig. 2 grille) and `paper` (our approximation of
//! the paper's §8.2 / Fig. 4 experiment). The same parameters and seed give
//! the same scene, bit for bit, on every platform ([`super::rng::Rng`]).

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use super::Scene;
use super::parse::MAX_OCCLUDERS;
use super::rng::Rng;
use crate::{Aabb, DVec2, MrvisError, Segment};

/// How leaf centres are distributed in the canopy box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum DensityProfile {
    /// Uniform in the box.
    Uniform,
    /// Around `clumps` centres drawn uniformly in the box, with a Gaussian
    /// spread of standard deviation `spread` × the box side, per axis.
    Clumped {
        /// Number of clumps (≥ 1).
        clumps: usize,
        /// Standard deviation of a clump, relative to the box side (> 0).
        spread: f64,
    },
    /// In `layers` horizontal bands equally spaced in y, each of relative
    /// thickness `thickness` ∈ (0, 1] of the band spacing; x uniform.
    Layered {
        /// Number of layers (≥ 1).
        layers: usize,
        /// Thickness of a layer relative to the layer spacing.
        thickness: f64,
    },
}

/// Parameters of [`canopy`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CanopyParams {
    /// Seed of the generator.
    pub seed: u64,
    /// Number of leaves (1 ..= [`MAX_OCCLUDERS`]).
    pub count: usize,
    /// The box the leaves lie in (every leaf lies wholly inside it).
    pub region: Aabb,
    /// Nominal leaf length (> 0).
    pub leaf_length: f64,
    /// Relative jitter of the length: uniform in `leaf_length · [1 − j, 1 + j]`, `j ∈ [0, 1)`.
    pub length_jitter: f64,
    /// Mean direction of the leaves (radians; 0 = along x).
    pub orientation: f64,
    /// Full width of the uniform spread of directions around the mean, in `[0, π]`
    /// (π = isotropic).
    pub orientation_spread: f64,
    /// Distribution of leaf centres.
    pub profile: DensityProfile,
}

impl Default for CanopyParams {
    /// 1000 isotropic leaves of length 0.05 (±50 %) in `[0, 1] × [0.25, 0.75]`.
    fn default() -> Self {
        Self {
            seed: 1,
            count: 1000,
            region: Aabb::new(DVec2::new(0.0, 0.25), DVec2::new(1.0, 0.75)),
            leaf_length: 0.05,
            length_jitter: 0.5,
            orientation: 0.0,
            orientation_spread: PI,
            profile: DensityProfile::Uniform,
        }
    }
}

fn bad(name: &'static str, reason: String) -> MrvisError {
    MrvisError::BadParameter { name, reason }
}

fn check_count(count: usize, name: &'static str) -> Result<(), MrvisError> {
    if count == 0 || count > MAX_OCCLUDERS {
        return Err(bad(
            name,
            format!("must be in 1..={MAX_OCCLUDERS}, found {count}"),
        ));
    }
    Ok(())
}

fn check_finite(v: f64, name: &'static str) -> Result<(), MrvisError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(name, format!("must be finite, found {v}")))
    }
}

impl CanopyParams {
    /// Checks every parameter.
    ///
    /// # Errors
    /// [`MrvisError::BadParameter`] naming the first bad one.
    pub fn validate(&self) -> Result<(), MrvisError> {
        check_count(self.count, "count")?;
        let e = self.region.extent();
        if !(self.region.min.is_finite()
            && self.region.max.is_finite()
            && e.is_finite()
            && e.x > 0.0
            && e.y > 0.0)
        {
            return Err(bad(
                "region",
                format!(
                    "must be a finite box of positive size, found {:?}–{:?}",
                    self.region.min, self.region.max
                ),
            ));
        }
        if !(self.leaf_length.is_finite() && self.leaf_length > 0.0) {
            return Err(bad(
                "leaf_length",
                format!("must be > 0, found {}", self.leaf_length),
            ));
        }
        if !(0.0..1.0).contains(&self.length_jitter) {
            return Err(bad(
                "length_jitter",
                format!("must be in [0, 1), found {}", self.length_jitter),
            ));
        }
        check_finite(self.orientation, "orientation")?;
        if !(0.0..=PI).contains(&self.orientation_spread) {
            return Err(bad(
                "orientation_spread",
                format!("must be in [0, π], found {}", self.orientation_spread),
            ));
        }
        match self.profile {
            DensityProfile::Uniform => {}
            DensityProfile::Clumped { clumps, spread } => {
                check_count(clumps, "clumps")?;
                if !(spread.is_finite() && spread > 0.0) {
                    return Err(bad("spread", format!("must be > 0, found {spread}")));
                }
            }
            DensityProfile::Layered { layers, thickness } => {
                check_count(layers, "layers")?;
                if !(thickness > 0.0 && thickness <= 1.0) {
                    return Err(bad(
                        "thickness",
                        format!("must be in (0, 1], found {thickness}"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A canopy: `count` random leaves (segments) in `region`.
///
/// Each leaf: a centre drawn from the density profile (clamped into the
/// box), a direction uniform in `orientation ± orientation_spread/2`, a length
/// uniform in `leaf_length · (1 ± length_jitter)`. A leaf that would stick out
/// of the box is moved inside it, and shortened (keeping its direction and
/// centre) if it is longer than the box allows, so every leaf lies in `region`.
///
/// # Errors
/// [`MrvisError::BadParameter`] for invalid parameters ([`CanopyParams::validate`]),
/// and `leaf_length` when a leaf rounds to a point (a leaf length too small
/// for the magnitude of the box's coordinates): never fewer leaves than asked.
pub fn canopy(p: &CanopyParams) -> Result<Scene, MrvisError> {
    p.validate()?;
    let mut rng = Rng::new(p.seed);
    let (lo, hi) = (p.region.min, p.region.max);
    let ext = p.region.extent();
    let clump_centres: Vec<DVec2> = match p.profile {
        DensityProfile::Clumped { clumps, .. } => (0..clumps)
            .map(|_| DVec2::new(rng.uniform(lo.x, hi.x), rng.uniform(lo.y, hi.y)))
            .collect(),
        _ => Vec::new(),
    };
    let mut occluders = Vec::with_capacity(p.count);
    for _ in 0..p.count {
        let centre = match p.profile {
            DensityProfile::Uniform => DVec2::new(rng.uniform(lo.x, hi.x), rng.uniform(lo.y, hi.y)),
            DensityProfile::Clumped { spread, .. } => {
                let c = clump_centres[rng.below(clump_centres.len() as u64) as usize];
                c + DVec2::new(rng.normal() * spread * ext.x, rng.normal() * spread * ext.y)
            }
            DensityProfile::Layered { layers, thickness } => {
                let k = rng.below(layers as u64) as f64;
                let band = ext.y / layers as f64;
                let y = lo.y + (k + 0.5) * band + (rng.next_f64() - 0.5) * thickness * band;
                DVec2::new(rng.uniform(lo.x, hi.x), y)
            }
        };
        let angle = p.orientation + (rng.next_f64() - 0.5) * p.orientation_spread;
        let mut len = p.leaf_length * (1.0 + p.length_jitter * (2.0 * rng.next_f64() - 1.0));
        let dir = DVec2::new(angle.cos(), angle.sin());
        // Shorten to fit the box (half extents |dir|·len/2 ≤ ext/2).
        for (d, e) in [(dir.x.abs(), ext.x), (dir.y.abs(), ext.y)] {
            if d * len > e {
                len = e / d;
            }
        }
        let h = dir * (0.5 * len);
        let ha = h.abs();
        let c = DVec2::new(
            centre.x.clamp(lo.x + ha.x, (hi.x - ha.x).max(lo.x + ha.x)),
            centre.y.clamp(lo.y + ha.y, (hi.y - ha.y).max(lo.y + ha.y)),
        );
        // Clamp the ends too: c ± h may round out of the box by an ulp.
        let (a, b) = ((c - h).clamp(lo, hi), (c + h).clamp(lo, hi));
        if a == b {
            // The leaf rounds to a point: asked for `count` leaves, the
            // scene would silently hold fewer (or none).
            let magnitude = lo.abs().max(hi.abs()).max_element();
            return Err(bad(
                "leaf_length",
                format!(
                    "leaf {} of length {len:e} rounds to a point at coordinates of magnitude \
                     {magnitude:e} (box {:?},{:?},{:?},{:?}); use a longer leaf length or a box \
                     nearer the origin",
                    occluders.len() + 1,
                    lo.x,
                    lo.y,
                    hi.x,
                    hi.y
                ),
            ));
        }
        occluders.push(Segment::new(a, b));
    }
    Ok(Scene { occluders })
}

/// Parameters of [`periodic`], the paper's Fig. 2 grille: two groups of
/// regularly spaced parallel slats, one behind the other along x (the beam
/// between two vertical segments runs along x).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeriodicParams {
    /// Slats per group (1 ..= [`MAX_OCCLUDERS`]/2).
    pub slats: usize,
    /// Spacing of the slat centres along y (> 0).
    pub period: f64,
    /// Slat length as a fraction of the period, in (0, 1] (1/2: each group
    /// lets about half the light through along x).
    pub duty: f64,
    /// x of the two columns of slats.
    pub columns: [f64; 2],
    /// y of the bottom of the first slat of the first group.
    pub y0: f64,
    /// Shift of the second group along y, in periods (0: aligned, F ≈ F0/2;
    /// 1/2 with duty 1/2: staggered, F ≈ 0 for a beam along x).
    pub phase: f64,
    /// Rotation of every slat about its centre, radians (0: slats along y,
    /// the dashed columns of Fig. 2).
    pub tilt: f64,
}

impl Default for PeriodicParams {
    /// 10 slats per group, period 0.1, duty 1/2, columns at x = 0.4 and 0.6, from y = 0.
    fn default() -> Self {
        Self {
            slats: 10,
            period: 0.1,
            duty: 0.5,
            columns: [0.4, 0.6],
            y0: 0.0,
            phase: 0.0,
            tilt: 0.0,
        }
    }
}

/// The grille of the paper's Fig. 2 (a bad configuration for recombination,
/// docs/design.md §2.8): `2 · slats` segments.
///
/// # Errors
/// [`MrvisError::BadParameter`] for invalid parameters.
pub fn periodic(p: &PeriodicParams) -> Result<Scene, MrvisError> {
    if p.slats == 0 || p.slats > MAX_OCCLUDERS / 2 {
        return Err(bad(
            "slats",
            format!("must be in 1..={}, found {}", MAX_OCCLUDERS / 2, p.slats),
        ));
    }
    if !(p.period.is_finite() && p.period > 0.0) {
        return Err(bad("period", format!("must be > 0, found {}", p.period)));
    }
    if !(p.duty > 0.0 && p.duty <= 1.0) {
        return Err(bad("duty", format!("must be in (0, 1], found {}", p.duty)));
    }
    for (v, n) in [
        (p.columns[0], "columns"),
        (p.columns[1], "columns"),
        (p.y0, "y0"),
        (p.phase, "phase"),
        (p.tilt, "tilt"),
    ] {
        check_finite(v, n)?;
    }
    let len = p.duty * p.period;
    let dir = DVec2::new(-p.tilt.sin(), p.tilt.cos()); // tilt 0 → along +y
    let h = dir * (0.5 * len);
    let mut occluders = Vec::with_capacity(2 * p.slats);
    for (g, &x) in p.columns.iter().enumerate() {
        let shift = if g == 0 { 0.0 } else { p.phase * p.period };
        for i in 0..p.slats {
            let c = DVec2::new(x, p.y0 + shift + i as f64 * p.period + 0.5 * len);
            occluders.push(Segment::new(c - h, c + h));
        }
    }
    Ok(Scene { occluders })
}

/// Parameters of [`paper`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperParams {
    /// Seed of the canopy.
    pub seed: u64,
    /// Number of leaves.
    pub leaves: usize,
    /// Nominal leaf length.
    pub leaf_length: f64,
}

impl Default for PaperParams {
    /// 300 leaves of length 0.06.
    fn default() -> Self {
        Self {
            seed: 1,
            leaves: 300,
            leaf_length: 0.06,
        }
    }
}

/// The paper's §8.2 experiment: S1, S2 and the occluders between them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperSetup {
    /// The emitting segment (the form factor is normalised by its length).
    pub s1: Segment,
    /// The receiving segment.
    pub s2: Segment,
    /// The cluster of occluders between them.
    pub scene: Scene,
}

/// Our documented approximation of the paper's §8.2 / Fig. 4 configuration.
/// The text of the paper only says "two segments S1 and S2, occluded by a
/// cluster hierarchy of root C"; the figure did not survive conversion. We
/// take two facing horizontal unit segments, S1 = (−0.5, 0)–(0.5, 0) and
/// S2 = (−0.5, 2)–(0.5, 2) (F0 = √5 − 2 ≈ 0.236), and between them a clumped
/// canopy (4 clumps, spread 0.15, isotropic leaves, length jitter 50 %) in the
/// box [−0.6, 0.6] × [0.6, 1.4], which is wider than the beam so that the
/// root cluster straddles the hull.
///
/// # Errors
/// [`MrvisError::BadParameter`] for invalid parameters.
pub fn paper(p: &PaperParams) -> Result<PaperSetup, MrvisError> {
    // Named as the caller knows it (the canopy would say `count`).
    check_count(p.leaves, "leaves")?;
    let params = CanopyParams {
        seed: p.seed,
        count: p.leaves,
        region: Aabb::new(DVec2::new(-0.6, 0.6), DVec2::new(0.6, 1.4)),
        leaf_length: p.leaf_length,
        length_jitter: 0.5,
        orientation: 0.0,
        orientation_spread: PI,
        profile: DensityProfile::Clumped {
            clumps: 4,
            spread: 0.15,
        },
    };
    Ok(PaperSetup {
        s1: Segment::new(DVec2::new(-0.5, 0.0), DVec2::new(0.5, 0.0)),
        s2: Segment::new(DVec2::new(-0.5, 2.0), DVec2::new(0.5, 2.0)),
        scene: canopy(&params)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canopy_is_deterministic_and_inside_its_box() {
        for profile in [
            DensityProfile::Uniform,
            DensityProfile::Clumped {
                clumps: 3,
                spread: 0.1,
            },
            DensityProfile::Layered {
                layers: 3,
                thickness: 0.3,
            },
        ] {
            let p = CanopyParams {
                profile,
                count: 500,
                ..CanopyParams::default()
            };
            let a = canopy(&p).unwrap();
            assert_eq!(a, canopy(&p).unwrap());
            assert_eq!(a.occluders.len(), 500);
            let bx = p.region;
            for s in &a.occluders {
                assert!(bx.contains_box(&s.bounding_box()), "{s:?}");
            }
            let other = canopy(&CanopyParams { seed: 2, ..p }).unwrap();
            assert_ne!(a, other);
        }
    }

    #[test]
    fn long_leaves_are_shortened_to_fit() {
        let p = CanopyParams {
            region: Aabb::new(DVec2::ZERO, DVec2::new(1.0, 0.01)),
            leaf_length: 0.5,
            ..CanopyParams::default()
        };
        for s in canopy(&p).unwrap().occluders {
            assert!(p.region.contains_box(&s.bounding_box()));
        }
    }

    #[test]
    fn leaves_that_round_to_points_are_an_error_naming_leaf_length() {
        for p in [
            CanopyParams {
                count: 3,
                region: Aabb::new(DVec2::ZERO, DVec2::splat(1e300)),
                ..CanopyParams::default()
            },
            CanopyParams {
                count: 3,
                leaf_length: 1e-320,
                ..CanopyParams::default()
            },
        ] {
            match canopy(&p) {
                Err(MrvisError::BadParameter { name, .. }) => assert_eq!(name, "leaf_length"),
                other => panic!("{p:?}: {other:?}"),
            }
        }
        let e = paper(&PaperParams {
            leaves: 0,
            ..PaperParams::default()
        });
        assert!(
            matches!(e, Err(MrvisError::BadParameter { name: "leaves", .. })),
            "{e:?}"
        );
    }

    #[test]
    fn bad_parameters_are_errors() {
        let bads = [
            CanopyParams {
                count: 0,
                ..CanopyParams::default()
            },
            CanopyParams {
                leaf_length: -1.0,
                ..CanopyParams::default()
            },
            CanopyParams {
                orientation_spread: 4.0,
                ..CanopyParams::default()
            },
            CanopyParams {
                profile: DensityProfile::Layered {
                    layers: 2,
                    thickness: 0.0,
                },
                ..CanopyParams::default()
            },
        ];
        for b in bads {
            assert!(matches!(canopy(&b), Err(MrvisError::BadParameter { .. })));
        }
        assert!(
            periodic(&PeriodicParams {
                duty: 1.5,
                ..PeriodicParams::default()
            })
            .is_err()
        );
    }

    #[test]
    fn grille_has_two_groups_of_slats() {
        let s = periodic(&PeriodicParams::default()).unwrap();
        assert_eq!(s.occluders.len(), 20);
        assert!(
            s.occluders
                .iter()
                .all(|o| (o.length() - 0.05).abs() < 1e-15)
        );
        let setup = paper(&PaperParams::default()).unwrap();
        assert_eq!(setup.scene.occluders.len(), 300);
    }
}
