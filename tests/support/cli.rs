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

/// A path as the `&str` an argument list takes (every scratch path is UTF-8).
pub fn arg(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// S1 of the unit pair: the segment (0, 0)–(1, 0).
pub const UNIT_S1: &str = "0,0,1,0";

/// S2 of the unit pair: the segment (0, 1)–(1, 1), facing [`UNIT_S1`].
pub const UNIT_S2: &str = "0,1,1,1";

/// Runs `mrvis HEAD… EXTRA…`: a command's fixed arguments, then the
/// arguments a test varies.
pub fn mrvis_with(head: &[&str], extra: &[&str]) -> Output {
    let mut a = head.to_vec();
    a.extend_from_slice(extra);
    mrvis(&a)
}

/// `mrvis precompute --scene SCENE EXTRA… --out OUT`.
pub fn precompute(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut a = vec!["precompute", "--scene", arg(scene)];
    a.extend_from_slice(extra);
    a.extend(["--out", arg(out)]);
    mrvis(&a)
}

/// `mrvis eval SOURCE… --s1 S1 --s2 S2 --eps EPS EXTRA…`, where `source`
/// names the hierarchy to evaluate (`--vis FILE`, or `--scene FILE` with
/// the options that build a store in memory).
fn eval_from(source: &[&str], s1: &str, s2: &str, eps: &str, extra: &[&str]) -> Output {
    let mut a = vec!["eval"];
    a.extend_from_slice(source);
    a.extend(["--s1", s1, "--s2", s2, "--eps", eps]);
    a.extend_from_slice(extra);
    mrvis(&a)
}

/// `mrvis eval --vis VIS --s1 S1 --s2 S2 --eps EPS EXTRA…`.
pub fn eval_vis(vis: &Path, s1: &str, s2: &str, eps: &str, extra: &[&str]) -> Output {
    eval_from(&["--vis", arg(vis)], s1, s2, eps, extra)
}

/// `mrvis eval --scene SCENE --cells 64 --s1 S1 --s2 S2 --eps EPS EXTRA…`:
/// the evaluator on a store built in memory at 64 cells.
pub fn eval_scene(scene: &Path, s1: &str, s2: &str, eps: &str, extra: &[&str]) -> Output {
    eval_from(
        &["--scene", arg(scene), "--cells", "64"],
        s1,
        s2,
        eps,
        extra,
    )
}

/// `mrvis exact --scene SCENE --s1 S1 --s2 S2 EXTRA…`.
pub fn exact(scene: &Path, s1: &str, s2: &str, extra: &[&str]) -> Output {
    mrvis_with(
        &["exact", "--scene", arg(scene), "--s1", s1, "--s2", s2],
        extra,
    )
}

/// `mrvis validate --vis VIS --scene SCENE EXTRA…`.
pub fn validate(vis: &Path, scene: &Path, extra: &[&str]) -> Output {
    mrvis_with(
        &["validate", "--vis", arg(vis), "--scene", arg(scene)],
        extra,
    )
}

/// `mrvis sweep --scene SCENE --s1 S1 --s2 S2 EXTRA… --out OUT`.
pub fn sweep(scene: &Path, s1: &str, s2: &str, out: &Path, extra: &[&str]) -> Output {
    let mut a = vec!["sweep", "--scene", arg(scene), "--s1", s1, "--s2", s2];
    a.extend_from_slice(extra);
    a.extend(["--out", arg(out)]);
    mrvis(&a)
}

/// `mrvis compare --scene SCENE --cells 64 --codecs CODECS --out OUT`.
pub fn compare(scene: &Path, codecs: &str, out: &Path) -> Output {
    mrvis(&[
        "compare",
        "--scene",
        arg(scene),
        "--cells",
        "64",
        "--codecs",
        codecs,
        "--out",
        arg(out),
    ])
}

/// `mrvis inspect VIS --json` as one JSON object.
pub fn inspect_json(vis: &Path) -> serde_json::Value {
    let o = mrvis(&["inspect", arg(vis), "--json"]);
    serde_json::from_str(&stdout(&o)).expect("one JSON object")
}

/// The number printed under `key` by a command's `--json` output (`None`
/// for a JSON `null`, which is how serde_json prints NaN).
pub fn json_f(o: &Output, key: &str) -> Option<f64> {
    let v: serde_json::Value = serde_json::from_str(stdout(o).trim())
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(o)));
    v[key].as_f64()
}

/// Asserts that the command exited with `code`, showing its stderr.
pub fn assert_exit(o: &Output, code: i32, what: &str) {
    assert_eq!(o.status.code(), Some(code), "{what}: {}", stderr(o));
}

/// Asserts that the command exited with `code` and that its stderr names
/// every one of `needles` (a file, an option, the reason), showing stderr.
pub fn assert_refused(o: &Output, code: i32, needles: &[&str], what: &str) {
    assert_exit(o, code, what);
    let e = stderr(o);
    for needle in needles {
        assert!(
            e.contains(needle),
            "{what}: the message names {needle:?}: {e}"
        );
    }
}

/// Whether the command answered (exit 0); otherwise asserts that it
/// refused with exit 1 (an error, never a crash or a usage code), showing
/// its stderr.
pub fn answered(o: &Output, what: &str) -> bool {
    if o.status.code() == Some(0) {
        return true;
    }
    assert_exit(o, 1, what);
    false
}

/// `precompute` the tiny scene with `codec` into `dir/<name>`.
pub fn tiny_vis(dir: &Path, codec: &str, name: &str) -> PathBuf {
    let scene = tiny_scene(dir);
    let out = dir.join(name);
    let o = precompute(
        &scene,
        &out,
        &["--codec", codec, "--cells", "64", "--leaf-size", "2"],
    );
    assert_exit(&o, 0, "precompute failed");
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
