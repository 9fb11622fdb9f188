//! `mrvis precompute` without options chooses the codec and the profile
//! from the scene and says why; each option overrides its part of the
//! choice.

#[path = "support/cli.rs"]
mod cli_common;
use cli_common::{assert_exit, inspect_json, precompute, scratch, stderr, tiny_scene};

fn chosen(o: &std::process::Output) -> Vec<String> {
    stderr(o)
        .lines()
        .filter_map(|l| l.strip_prefix("chose: ").map(str::to_owned))
        .collect()
}

#[test]
fn without_options_the_scene_decides_and_the_reasons_are_printed() {
    let dir = scratch("choice-default");
    let scene = tiny_scene(&dir);
    let out = dir.join("t.mrvis");
    let o = precompute(&scene, &out, &[]);
    assert_exit(&o, 0, "precompute");
    let why = chosen(&o);
    assert!(why.iter().any(|l| l == "uses codec dense"), "{why:?}");
    assert!(
        why.iter().any(|l| l.starts_with("no profile: 16 leaves")),
        "{why:?}"
    );
    assert!(stderr(&o).contains("bytes on file"), "{}", stderr(&o));
    assert_eq!(inspect_json(&out)["backend"], "dense");
    // A small scene gets a small file.
    assert!(std::fs::metadata(&out).unwrap().len() < 200_000);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn options_override_their_part_of_the_choice() {
    let dir = scratch("choice-override");
    let scene = tiny_scene(&dir);
    let out = dir.join("t.mrvis");
    // An explicit codec: only the profile is still chosen.
    let o = precompute(&scene, &out, &["--codec", "haar", "--cells", "64"]);
    assert_exit(&o, 0, "precompute --codec haar");
    let why = chosen(&o);
    assert!(why.iter().all(|l| !l.contains("codec")), "{why:?}");
    assert_eq!(why.len(), 1, "{why:?}");
    assert_eq!(inspect_json(&out)["backend"], "haar");
    // A slack target names the codec's precision: the codec is not chosen.
    let o = precompute(&scene, &out, &["--slack", "0.01", "--cells", "64"]);
    assert_exit(&o, 0, "precompute --slack");
    assert!(
        chosen(&o).iter().all(|l| !l.contains("codec")),
        "{}",
        stderr(&o)
    );
    // Codec and profile both given: nothing is chosen.
    let o = precompute(&scene, &out, &["--codec", "dense", "--no-profile"]);
    assert_exit(&o, 0, "precompute --codec dense --no-profile");
    assert!(chosen(&o).is_empty(), "{}", stderr(&o));
    let o = precompute(
        &scene,
        &out,
        &[
            "--codec",
            "dense",
            "--cells",
            "64",
            "--profile-top",
            "0",
            "--profile-bins",
            "64",
            "--profile-factor",
            "2",
        ],
    );
    assert_exit(&o, 0, "precompute --profile-top 0");
    assert!(chosen(&o).is_empty(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("profiles of 1 cluster(s) (64 bins, 2 fine cells"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_tight_budget_picks_a_smaller_codec() {
    let dir = scratch("choice-budget");
    let scene = tiny_scene(&dir);
    let out = dir.join("t.mrvis");
    let o = precompute(&scene, &out, &["--budget", "10k"]);
    assert_exit(&o, 0, "precompute --budget 10k");
    let why = chosen(&o);
    assert!(
        why[0].starts_with("codec dense:") && why[0].contains("over"),
        "{why:?}"
    );
    assert_ne!(inspect_json(&out)["backend"], "dense", "{why:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_budgets_and_contradictions_are_usage_errors() {
    let dir = scratch("choice-usage");
    let scene = tiny_scene(&dir);
    let out = dir.join("t.mrvis");
    for extra in [
        &["--budget", "lots"][..],
        &["--budget", "-5M"],
        &["--budget", "0"],
        &["--no-profile", "--profile-top", "0"],
    ] {
        let o = precompute(&scene, &out, extra);
        assert_exit(&o, 2, &format!("{extra:?}"));
        assert!(!out.exists(), "{extra:?} wrote a file");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
