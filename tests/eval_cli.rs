//! `mrvis precompute` and `mrvis eval` end to end: negative coordinates,
//! JSON fields, and the contract against the exact reference.

use mrvis::formfactor::exact::exact_form_factor;
use mrvis::{DVec2, Scene, Segment};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mrvis"))
}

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
    let out = bin()
        .args(["precompute", "--scene"])
        .arg(&scene_path)
        .args(["--codec", "haar", "--cells", "64", "--out"])
        .arg(&vis)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (s1, s2) = (
        Segment::new(DVec2::new(-1.0, -0.1), DVec2::new(0.5, 0.0)),
        Segment::new(DVec2::new(1.0, 1.5), DVec2::new(-1.2, 1.4)),
    );
    let truth = exact_form_factor(s1, s2, &scene.occluders)
        .unwrap()
        .form_factor;
    for (source, eps) in [("--vis", "1e-3"), ("--scene", "0.5%")] {
        let mut cmd = bin();
        cmd.arg("eval").arg(source);
        cmd.arg(if source == "--vis" { &vis } else { &scene_path });
        let out = cmd
            .args([
                "--s1",
                "-1,-0.1,0.5,0",
                "--s2",
                "1,1.5,-1.2,1.4",
                "--eps",
                eps,
                "--json",
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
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
    let out = bin()
        .arg("eval")
        .arg("--vis")
        .arg(&vis)
        .args(["--s1", "0,0,1", "--s2", "0,1,1,1", "--eps", "0.01"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("s1"));
    std::fs::remove_dir_all(&dir).unwrap();
}
