//! Shared helpers of the `cli_*` tests: run the built binary, make scratch
//! folders and tiny scenes.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `mrvis` with `args` in the working directory `dir`.
pub fn mrvis_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mrvis"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the mrvis binary runs")
}

/// Runs `mrvis` with `args`.
pub fn mrvis(args: &[&str]) -> Output {
    mrvis_in(&std::env::temp_dir(), args)
}

/// stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh scratch folder unique to this test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mrvis-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A hand-written scene: a small canopy of 16 leaves in [0, 1] × [0.4, 0.6].
pub const TINY_SCENE: &str = "\
# a hand-written canopy of 16 leaves
0.02 0.45 0.08 0.47
0.10 0.52 0.15 0.49
0.18 0.41 0.22 0.46
0.25 0.55 0.31 0.56
0.33 0.44 0.36 0.50
0.40 0.58 0.46 0.55
0.47 0.42 0.52 0.43
0.55 0.50 0.58 0.56
0.60 0.45 0.66 0.44
0.68 0.53 0.71 0.59
0.73 0.40 0.78 0.43
0.80 0.51 0.86 0.50
0.87 0.46 0.90 0.52
0.92 0.57 0.98 0.55
0.50 0.47 0.54 0.52
0.30 0.48 0.27 0.53
";

/// Writes [`TINY_SCENE`] to `dir/scene.txt` and returns its path.
pub fn tiny_scene(dir: &Path) -> PathBuf {
    let p = dir.join("scene.txt");
    std::fs::write(&p, TINY_SCENE).unwrap();
    p
}

/// `precompute` the tiny scene with `codec` into `dir/<name>`.
pub fn tiny_vis(dir: &Path, codec: &str, name: &str) -> PathBuf {
    let scene = tiny_scene(dir);
    let out = dir.join(name);
    let o = mrvis(&[
        "precompute",
        "--scene",
        scene.to_str().unwrap(),
        "--codec",
        codec,
        "--cells",
        "64",
        "--leaf-size",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "precompute failed: {}",
        stderr(&o)
    );
    out
}

/// The paths of the files in `dir`, sorted.
pub fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}
