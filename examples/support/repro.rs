//! The scene and pair of README's "Speed at tight ε" repro, shared by the
//! budget examples: the canopy of `mrvis generate canopy --seed 11 --count
//! 10000 --box=-4,1,4,1.6 --leaf-length 0.0012`, a ground segment
//! `(-1,0)–(1,0)` under it and a sky segment `(-1,3)–(1,3)` above.

use std::time::{Duration, Instant};

use mrvis::scene::generate::{CanopyParams, canopy};
use mrvis::{Aabb, DVec2, ExactFormFactor, MrvisError, Scene, Segment, exact_form_factor};

/// `(scene, ground, sky)`.
pub fn repro() -> Result<(Scene, Segment, Segment), MrvisError> {
    let scene = canopy(&CanopyParams {
        seed: 11,
        count: 10_000,
        region: Aabb::new(DVec2::new(-4.0, 1.0), DVec2::new(4.0, 1.6)),
        leaf_length: 0.0012,
        ..CanopyParams::default()
    })?;
    let s1 = Segment::new(DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0));
    let s2 = Segment::new(DVec2::new(-1.0, 3.0), DVec2::new(1.0, 3.0));
    Ok((scene, s1, s2))
}

/// The repro's scene and pair with the exact reference and its time,
/// printed as the examples' first line.
pub fn repro_with_exact() -> Result<(Scene, Segment, Segment, ExactFormFactor, Duration), MrvisError>
{
    let (scene, s1, s2) = repro()?;
    let t = Instant::now();
    let exact = exact_form_factor(s1, s2, &scene.occluders)?;
    let time = t.elapsed();
    println!(
        "exact reference: F = {:.6}, F0 = {:.6}, {} events, {time:.2?}",
        exact.form_factor, exact.unoccluded, exact.events
    );
    Ok((scene, s1, s2, exact, time))
}
