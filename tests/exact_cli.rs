//! The `mrvis exact` and `mrvis generate` commands, run as the built binary.

#[path = "support/cli.rs"]
mod cli_common;
use cli_common::{UNIT_S1, UNIT_S2, arg, exact, mrvis, stderr, stdout};

#[test]
fn generate_then_exact_with_negative_coordinates_and_json() {
    let dir = std::env::temp_dir().join(format!("mrvis-exact-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("c.scene");
    let out = mrvis(&[
        "generate",
        "canopy",
        "--seed",
        "3",
        "--count",
        "50",
        "--box",
        "-0.9,0.2,-0.1,1.8",
        "--out",
        arg(&scene),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let out = exact(&scene, "-1,0,-1,2", "0,0,0,2", &["--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let f = v["form_factor"].as_f64().unwrap();
    let f0 = v["unoccluded"].as_f64().unwrap();
    // Howell for H = 1/2: √(1 + 1/4) − 1/2.
    assert!((f0 - (1.25f64.sqrt() - 0.5)).abs() < 1e-12, "{v}");
    assert!(f > 0.0 && f < f0, "{v}");

    // A bad scene: exit 1, message naming file and line.
    let bad = dir.join("bad.scene");
    std::fs::write(&bad, "0 0 1 1\n0 0 1 1 0.5\n").unwrap();
    let out = exact(&bad, UNIT_S1, UNIT_S2, &[]);
    assert_eq!(out.status.code(), Some(1));
    let msg = stderr(&out);
    assert!(
        msg.contains("bad.scene:2:") && msg.contains("translucent"),
        "{msg}"
    );

    // Generator parameters that do not apply are refused, not ignored.
    let out = mrvis(&[
        "generate",
        "canopy",
        "--layers",
        "2",
        "--out",
        arg(&dir.join("x.scene")),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("--profile layered"));
    assert!(!dir.join("x.scene").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
