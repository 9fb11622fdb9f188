//! The exact reference against an independent Monte Carlo line-sampling
//! estimate (docs/design.md §2.2): 10⁶ lines per configuration, within 4σ.

mod support;

use mrvis::formfactor::exact_form_factor;
use mrvis::scene::rng::Rng;
use mrvis::{DVec2, Segment};
use support::{monte_carlo_form_factor, seg};

fn random_canopy(rng: &mut Rng, n: usize, lo: DVec2, hi: DVec2, leaf: f64) -> Vec<Segment> {
    (0..n)
        .map(|_| {
            let c = DVec2::new(rng.uniform(lo.x, hi.x), rng.uniform(lo.y, hi.y));
            let a = rng.uniform(0.0, std::f64::consts::PI);
            let h = DVec2::new(a.cos(), a.sin()) * (0.5 * leaf * rng.uniform(0.3, 1.0));
            Segment::new(c - h, c + h)
        })
        .collect()
}

fn check(name: &str, s1: Segment, s2: Segment, occ: &[Segment], seed: u64) {
    let exact = exact_form_factor(s1, s2, occ).unwrap();
    let (mc, sigma) = monte_carlo_form_factor(s1, s2, occ, 1_000_000, seed);
    let dev = (exact.form_factor - mc).abs();
    eprintln!(
        "{name}: exact {} F0 {} mc {mc} ± {sigma} ({:.2} σ)",
        exact.form_factor,
        exact.unoccluded,
        dev / sigma
    );
    assert!(
        dev <= 4.0 * sigma + 1e-12,
        "{name}: exact {} vs Monte Carlo {mc} ± {sigma} ({:.2} σ); F0 {}",
        exact.form_factor,
        dev / sigma,
        exact.unoccluded
    );
    assert!(exact.form_factor <= exact.unoccluded + 1e-12);
}

#[test]
fn canopy_between_facing_plates() {
    let mut rng = Rng::new(11);
    let occ = random_canopy(
        &mut rng,
        40,
        DVec2::new(0.1, 0.2),
        DVec2::new(0.9, 0.8),
        0.15,
    );
    check(
        "facing",
        seg(0.0, 0.0, 1.0, 0.0),
        seg(0.0, 1.0, 1.0, 1.0),
        &occ,
        1,
    );
}

#[test]
fn canopy_straddling_non_parallel_pair() {
    // Leaves spill outside the hull and across both segments.
    let mut rng = Rng::new(12);
    let occ = random_canopy(
        &mut rng,
        60,
        DVec2::new(-0.5, -0.2),
        DVec2::new(1.8, 1.6),
        0.3,
    );
    check(
        "straddling",
        seg(0.0, 0.0, 1.2, 0.3),
        seg(-0.2, 1.1, 0.9, 1.4),
        &occ,
        2,
    );
}

#[test]
fn leaves_very_close_to_s1() {
    let mut rng = Rng::new(13);
    let occ = random_canopy(
        &mut rng,
        30,
        DVec2::new(0.0, 0.001),
        DVec2::new(1.0, 0.02),
        0.05,
    );
    check(
        "near S1",
        seg(0.0, 0.0, 1.0, 0.0),
        seg(0.3, 0.8, 1.3, 1.2),
        &occ,
        3,
    );
}

#[test]
fn perpendicular_plates_sharing_an_edge_with_clumps() {
    let mut rng = Rng::new(14);
    let mut occ = random_canopy(
        &mut rng,
        25,
        DVec2::new(0.2, 0.2),
        DVec2::new(0.4, 0.4),
        0.1,
    );
    occ.extend(random_canopy(
        &mut rng,
        25,
        DVec2::new(0.5, 0.1),
        DVec2::new(0.7, 0.3),
        0.1,
    ));
    check(
        "perpendicular",
        seg(0.0, 0.0, 1.0, 0.0),
        seg(0.0, 0.0, 0.0, 1.0),
        &occ,
        4,
    );
}

#[test]
fn grille_between_side_by_side_plates() {
    let mut occ = Vec::new();
    for (x, phase) in [(0.8, 0.0), (1.2, 0.3)] {
        for i in 0..8 {
            let y0 = (f64::from(i) + phase) / 8.0;
            occ.push(seg(x, y0, x, y0 + 1.0 / 16.0));
        }
    }
    check(
        "grille",
        seg(0.0, 0.0, 0.0, 1.0),
        seg(2.0, 0.0, 2.0, 1.0),
        &occ,
        5,
    );
}

#[test]
fn t_junction_split_pair() {
    // S2 stands on the middle of S1: the pair is split at the foot.
    let mut rng = Rng::new(15);
    let occ = random_canopy(
        &mut rng,
        30,
        DVec2::new(-0.8, 0.1),
        DVec2::new(0.8, 0.9),
        0.2,
    );
    check(
        "T",
        seg(-1.0, 0.0, 1.0, 0.0),
        seg(0.0, 0.0, 0.0, 1.0),
        &occ,
        6,
    );
}

#[test]
fn generated_paper_setup_and_layered_canopy() {
    use mrvis::scene::generate::{CanopyParams, DensityProfile, PaperParams, canopy, paper};
    let setup = paper(&PaperParams {
        leaves: 80,
        ..PaperParams::default()
    })
    .unwrap();
    check("paper", setup.s1, setup.s2, &setup.scene.occluders, 7);
    let layered = canopy(&CanopyParams {
        count: 60,
        leaf_length: 0.1,
        region: mrvis::Aabb::new(DVec2::new(-0.5, 0.1), DVec2::new(1.5, 0.9)),
        profile: DensityProfile::Layered {
            layers: 3,
            thickness: 0.2,
        },
        ..CanopyParams::default()
    })
    .unwrap();
    check(
        "layered",
        seg(0.0, 0.0, 1.0, 0.0),
        seg(1.0, 1.0, 0.0, 1.0),
        &layered.occluders,
        8,
    );
}
