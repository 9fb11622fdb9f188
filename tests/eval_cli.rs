//! `mrvis precompute` and `mrvis eval` end to end: negative coordinates,
//! JSON fields, and the contract against the exact reference.

#[path = "support/cli.rs"]
mod cli_common;
use cli_common::{eval_vis, mrvis_with, precompute, stderr};
use mrvis::formfactor::exact_form_factor;
use mrvis::{DVec2, Scene, Segment};

#[test]
fn precompute_then_eval_json() {
    let dir = std::env::temp_dir().join(format!("mrvis-eval-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut occ = Vec::new();
    for i in 0..40 {
        let x = -1.0 + 0.05 * i as f64;
        let y = 0.5 + 0.1 * ((i * 7) % 5) as f64;
        occ.push(Segment::new(
            DVec2::new(x, y),
            DVec2::new(x + 0.04, y + 0.03),
        ));
    }
    let scene = Scene { occluders: occ };
    let scene_path = dir.join("s.txt");
    mrvis::scene::write_scene(&scene_path, &scene).unwrap();
    let vis = dir.join("s.mrvis");
    let out = precompute(&scene_path, &vis, &["--codec", "haar", "--cells", "64"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (s1, s2) = (
        Segment::new(DVec2::new(-1.0, -0.1), DVec2::new(0.5, 0.0)),
        Segment::new(DVec2::new(1.0, 1.5), DVec2::new(-1.2, 1.4)),
    );
    let truth = exact_form_factor(s1, s2, &scene.occluders)
        .unwrap()
        .form_factor;
    for (source, eps) in [("--vis", "1e-3"), ("--scene", "0.5%")] {
        let input = if source == "--vis" { &vis } else { &scene_path };
        let out = mrvis_with(
            &["eval", source, input.to_str().unwrap()],
            &[
                "--s1",
                "-1,-0.1,0.5,0",
                "--s2",
                "1,1.5,-1.2,1.4",
                "--eps",
                eps,
                "--json",
            ],
        );
        assert!(out.status.success(), "{}", stderr(&out));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for key in [
            "form_factor",
            "bound",
            "unoccluded",
            "clusters_visited",
            "elapsed_us",
            "certified",
        ] {
            assert!(v.get(key).is_some(), "missing {key} in {v}");
        }
        let f = v["form_factor"].as_f64().unwrap();
        let b = v["bound"].as_f64().unwrap();
        let e = v["eps"].as_f64().unwrap();
        assert!((f - truth).abs() <= b + 1e-12 && b <= e, "{v} vs {truth}");
    }
    // Bad usage: a segment with three numbers is a usage error (exit code 2,
    // as for every malformed argument) with a message.
    let out = eval_vis(&vis, "0,0,1", "0,1,1,1", "0.01", &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("s1"));
    std::fs::remove_dir_all(&dir).unwrap();
}
