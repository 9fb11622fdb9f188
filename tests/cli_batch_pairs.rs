//! The batch modes `mrvis eval --pairs` and `mrvis exact --pairs`: one
//! answer per pair, in file order, with the keys and values of the
//! single-pair form; comments and blank lines skipped; a bad line named,
//! with the answers before it already printed.

#[path = "support/cli.rs"]
mod cli_common;
use cli_common::{arg, assert_exit, mrvis, scratch, stderr, stdout, tiny_scene, tiny_vis};
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;
use std::process::Output;

/// The pairs of the tests: under, across and beside the tiny canopy, one of
/// them with negative coordinates.
const PAIRS: [(&str, &str); 4] = [
    ("0,0,1,0", "0,1,1,1"),
    ("0.2,0,0.4,0", "0.6,1,0.9,1.2"),
    ("-0.5,0.1,0.3,-0.2", "0.5,1,1.5,1.1"),
    ("0,0,1,0", "0.4,1,0.45,1"),
];

/// A pair file holding [`PAIRS`] between a comment, a blank line and a
/// tail comment.
fn pair_file(dir: &Path) -> std::path::PathBuf {
    let mut text = String::from("# S1 then S2\n\n");
    for (i, (s1, s2)) in PAIRS.iter().enumerate() {
        text.push_str(&format!("{s1}  {s2}"));
        text.push_str(if i == 1 { "   # across\n" } else { "\n" });
        if i == 2 {
            text.push('\n');
        }
    }
    let p = dir.join("pairs.txt");
    std::fs::write(&p, text).unwrap();
    p
}

/// `mrvis eval --vis VIS --pairs PAIRS --eps EPS EXTRA…`.
fn eval_pairs(vis: &Path, pairs: &Path, eps: &str, extra: &[&str]) -> Output {
    let mut a = vec![
        "eval",
        "--vis",
        arg(vis),
        "--pairs",
        arg(pairs),
        "--eps",
        eps,
    ];
    a.extend_from_slice(extra);
    mrvis(&a)
}

/// `mrvis exact --scene SCENE --pairs PAIRS --json`.
fn exact_pairs(scene: &Path, pairs: &Path) -> Output {
    mrvis(&[
        "exact",
        "--scene",
        arg(scene),
        "--pairs",
        arg(pairs),
        "--json",
    ])
}

/// The single-pair form's one JSON object for `ARGS… --json`, after
/// checking that it succeeded.
fn single_json(args: &[&str]) -> Value {
    let mut a = args.to_vec();
    a.push("--json");
    let o = mrvis(&a);
    assert_exit(&o, 0, "single-pair form");
    json_lines(&o).remove(0)
}

fn json_lines(o: &std::process::Output) -> Vec<Value> {
    stdout(o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect()
}

fn keys(v: &Value) -> BTreeSet<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

fn segment_numbers(s: &str) -> Vec<f64> {
    s.split(',').map(|x| x.parse().unwrap()).collect()
}

#[test]
fn eval_batch_answers_every_pair_in_order_as_the_single_form_does() {
    let dir = scratch("batch-eval");
    let vis = tiny_vis(&dir, "dense", "t.mrvis");
    let pairs = pair_file(&dir);
    let o = eval_pairs(&vis, &pairs, "1%", &["--json"]);
    assert_exit(&o, 0, "eval --pairs");
    let batch = json_lines(&o);
    assert_eq!(batch.len(), PAIRS.len(), "{}", stdout(&o));
    for ((s1, s2), b) in PAIRS.iter().zip(&batch) {
        let single = single_json(&[
            "eval",
            "--vis",
            arg(&vis),
            "--s1",
            s1,
            "--s2",
            s2,
            "--eps",
            "1%",
        ]);
        assert_eq!(keys(b), keys(&single));
        // The same pair, in file order, and the same answer to the bit.
        let s1_out: Vec<f64> = serde_json::from_value(b["s1"].clone()).unwrap();
        assert_eq!(s1_out, segment_numbers(s1));
        for key in ["form_factor", "bound", "eps", "unoccluded", "certified"] {
            assert_eq!(b[key], single[key], "{key} of {s1} {s2}");
        }
        assert!(b["elapsed_us"].as_u64().is_some());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn eval_batch_answers_are_honest_against_the_exact_batch() {
    let dir = scratch("batch-honest");
    let scene = tiny_scene(&dir);
    let pairs = pair_file(&dir);
    let eval = mrvis(&[
        "eval",
        "--scene",
        arg(&scene),
        "--cells",
        "64",
        "--pairs",
        arg(&pairs),
        "--eps",
        "2%",
        "--json",
    ]);
    assert_exit(&eval, 0, "eval --scene --pairs");
    let exact = exact_pairs(&scene, &pairs);
    assert_exit(&exact, 0, "exact --pairs");
    let (eval, exact) = (json_lines(&eval), json_lines(&exact));
    assert_eq!((eval.len(), exact.len()), (PAIRS.len(), PAIRS.len()));
    for ((e, x), (s1, s2)) in eval.iter().zip(&exact).zip(PAIRS) {
        let (f, b) = (
            e["form_factor"].as_f64().unwrap(),
            e["bound"].as_f64().unwrap(),
        );
        let truth = x["form_factor"].as_f64().unwrap();
        assert!(
            (f - truth).abs() <= b,
            "{s1} {s2}: {f} ± {b} vs exact {truth}"
        );
        assert!(b <= e["eps"].as_f64().unwrap() || !e["certified"].as_bool().unwrap());
        assert_eq!(e["s2"], x["s2"]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn exact_batch_matches_the_single_form_and_times_each_pair() {
    let dir = scratch("batch-exact");
    let scene = tiny_scene(&dir);
    let pairs = pair_file(&dir);
    let o = exact_pairs(&scene, &pairs);
    assert_exit(&o, 0, "exact --pairs");
    let batch = json_lines(&o);
    assert_eq!(batch.len(), PAIRS.len());
    for ((s1, s2), b) in PAIRS.iter().zip(&batch) {
        let single = single_json(&["exact", "--scene", arg(&scene), "--s1", s1, "--s2", s2]);
        assert_eq!(keys(b), keys(&single));
        for key in ["form_factor", "unoccluded", "events", "s1", "s2"] {
            assert_eq!(b[key], single[key], "{key} of {s1} {s2}");
        }
        assert!(b["elapsed_us"].as_u64().is_some());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_line_is_named_after_the_answers_before_it() {
    let dir = scratch("batch-bad-line");
    let vis = tiny_vis(&dir, "dense", "t.mrvis");
    let scene = tiny_scene(&dir);
    let pairs = dir.join("bad.txt");
    let good = "0,0,1,0 0,1,1,1\n";
    std::fs::write(
        &pairs,
        format!("{good}# fine so far\n{good}0,0,1,0 0,1,one,1\n{good}"),
    )
    .unwrap();
    for (what, o) in [
        ("eval", eval_pairs(&vis, &pairs, "1%", &["--json"])),
        ("eval text", eval_pairs(&vis, &pairs, "1%", &[])),
        ("exact", exact_pairs(&scene, &pairs)),
    ] {
        assert_exit(&o, 1, what);
        assert_eq!(stdout(&o).lines().count(), 2, "{what}: {}", stdout(&o));
        let e = stderr(&o);
        assert!(e.contains("bad.txt:4:") && e.contains("S2"), "{what}: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn text_batch_prints_one_line_per_pair_named_by_its_line() {
    let dir = scratch("batch-text");
    let vis = tiny_vis(&dir, "haar", "t.mrvis");
    let pairs = pair_file(&dir);
    let o = eval_pairs(&vis, &pairs, "1%", &[]);
    assert_exit(&o, 0, "eval --pairs text");
    let lines: Vec<String> = stdout(&o).lines().map(str::to_owned).collect();
    let numbers: Vec<&str> = lines
        .iter()
        .map(|l| l.split_whitespace().nth(1).unwrap())
        .collect();
    // The comment and blank lines of the file are lines 1, 2 and 6.
    assert_eq!(numbers, ["3", "4", "5", "7"], "{lines:?}");
    assert!(
        lines
            .iter()
            .all(|l| l.contains("bound") && l.contains("µs"))
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn pairs_and_single_segments_exclude_each_other() {
    let dir = scratch("batch-usage");
    let vis = tiny_vis(&dir, "dense", "t.mrvis");
    let pairs = pair_file(&dir);
    let both = eval_pairs(&vis, &pairs, "1%", &["--s1", "0,0,1,0", "--s2", "0,1,1,1"]);
    assert_exit(&both, 2, "--pairs with --s1");
    let neither = mrvis(&["eval", "--vis", arg(&vis), "--eps", "1%"]);
    assert_exit(&neither, 2, "neither --pairs nor --s1");
    assert_exit(&mrvis(&["exact"]), 2, "exact without a pair");
    let missing = dir.join("no-such-pairs.txt");
    let o = eval_pairs(&vis, &missing, "1%", &[]);
    assert_exit(&o, 1, "missing pair file");
    assert!(stderr(&o).contains("no-such-pairs.txt"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}
