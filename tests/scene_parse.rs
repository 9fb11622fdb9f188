//! Scene files: the text format, its errors (line-numbered, never a panic),
//! exact round trips, size limits, and the generators.

mod support;

use mrvis::MrvisError;
use mrvis::scene::generate::{CanopyParams, DensityProfile, PeriodicParams, canopy, periodic};
use mrvis::scene::parse::{MAX_SCENE_BYTES, parse_scene};
use mrvis::scene::{Scene, load_scene, parse_bytes, write_scene};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mrvis-scene-tests-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn err_of(text: &str) -> (usize, String) {
    match parse_scene(text, Path::new("bad.scene")) {
        Err(MrvisError::SceneSyntax { path, line, reason }) => {
            assert_eq!(path, Path::new("bad.scene"));
            (line, reason)
        }
        other => panic!("expected a syntax error for {text:?}, got {other:?}"),
    }
}

#[test]
fn every_kind_of_bad_line_names_its_line() {
    let good = "# header\n0 0 1 1\n\n";
    let cases: [(&str, &str); 9] = [
        ("0 0 1.5.2 1", "\"1.5.2\""),
        ("0 0 1", "found 3"),
        ("0 0 1 1 0 7", "found more than 5"),
        ("0 inf 1 1", "not finite"),
        ("0 0 NaN 1", "not finite"),
        ("2 3 2 3", "zero-length"),
        (
            "0 0 1 1 0.25",
            "translucent occluders are not supported yet",
        ),
        ("0 0 1 1 -1", "transmittance must be in [0, 1]"),
        ("0 0 1 1 opaque", "\"opaque\""),
    ];
    for (bad, needle) in cases {
        let (line, reason) = err_of(&format!("{good}{bad}\n0 0 2 2\n"));
        assert_eq!(line, 4, "{bad}: {reason}");
        assert!(reason.contains(needle), "{bad}: {reason}");
    }
    assert_eq!(err_of("# only comments\n\n   \n").0, 0);
    assert!(err_of("").1.contains("empty scene"));
}

#[test]
fn comments_and_transmittance_zero_are_accepted() {
    let s = parse_scene("0 0 1 1 0   # opaque\r\n\t-1e-3 2 3 4#x\n", Path::new("x")).unwrap();
    assert_eq!(s.occluders.len(), 2);
    assert_eq!(s.occluders[1].a.x, -1e-3);
}

#[test]
fn invalid_utf8_is_a_line_numbered_error() {
    let e = parse_bytes(b"0 0 1 1\n0 0 \xff 1\n", Path::new("u.scene")).unwrap_err();
    assert!(matches!(e, MrvisError::SceneSyntax { line: 2, .. }), "{e}");
}

#[test]
fn files_above_the_limit_are_refused_before_reading() {
    let p = tmp("huge.scene");
    let f = std::fs::File::create(&p).unwrap();
    f.set_len(MAX_SCENE_BYTES + 1).unwrap(); // sparse: no disk, no memory
    drop(f);
    let e = load_scene(&p).unwrap_err();
    assert!(matches!(e, MrvisError::SceneSyntax { line: 0, .. }), "{e}");
    assert!(e.to_string().contains("limit"), "{e}");
    std::fs::remove_file(&p).unwrap();
    let missing = load_scene(&tmp("missing.scene")).unwrap_err();
    assert!(matches!(missing, MrvisError::Io { .. }));
}

#[test]
fn generated_scenes_round_trip_through_files() {
    let p = tmp("round.scene");
    for profile in [
        DensityProfile::Uniform,
        DensityProfile::Clumped {
            clumps: 5,
            spread: 0.05,
        },
        DensityProfile::Layered {
            layers: 4,
            thickness: 0.2,
        },
    ] {
        let s = canopy(&CanopyParams {
            profile,
            count: 300,
            ..CanopyParams::default()
        })
        .unwrap();
        write_scene(&p, &s).unwrap();
        assert_eq!(load_scene(&p).unwrap(), s);
    }
    let g = periodic(&PeriodicParams {
        phase: 0.37,
        tilt: 0.2,
        ..PeriodicParams::default()
    })
    .unwrap();
    write_scene(&p, &g).unwrap();
    assert_eq!(load_scene(&p).unwrap(), g);
    std::fs::remove_file(&p).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any text: parsing returns a scene or a syntax error, never panics.
    #[test]
    fn arbitrary_text_never_panics(t in "[0-9a-z .eE+#\\-\n\t]{0,200}") {
        match parse_scene(&t, Path::new("p")) {
            Ok(s) => prop_assert!(!s.occluders.is_empty()),
            Err(MrvisError::SceneSyntax { .. }) => {}
            Err(e) => prop_assert!(false, "unexpected error {}", e),
        }
    }

    /// Arbitrary finite coordinates survive write + parse bit for bit.
    #[test]
    fn coordinates_round_trip_exactly(
        v in prop::collection::vec((any::<f64>(), any::<f64>(), any::<f64>(), any::<f64>()), 1..20)
    ) {
        let occluders: Vec<_> = v.into_iter()
            .filter(|(a, b, c, d)| [a, b, c, d].iter().all(|x| x.is_finite()) && (a, b) != (c, d))
            .map(|(a, b, c, d)| support::seg(a, b, c, d))
            .collect();
        prop_assume!(!occluders.is_empty());
        let s = Scene { occluders };
        let text = mrvis::scene::parse::write_scene_text(&s, &[]);
        prop_assert_eq!(parse_scene(&text, Path::new("p")).unwrap(), s);
    }
}
