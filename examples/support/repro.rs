//! The scene and pair of README's "Speed at tight ε" repro, shared by the
//! budget examples: the canopy of `mrvis generate canopy --seed 11 --count
//! 10000 --box=-4,1,4,1.6 --leaf-length 0.0012`, a ground segment
//! `(-1,0)–(1,0)` under it and a sky segment `(-1,3)–(1,3)` above.

use mrvis::scene::generate::{CanopyParams, canopy};
use mrvis::{Aabb, DVec2, MrvisError, Scene, Segment};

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
