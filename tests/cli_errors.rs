//! Bad files and bad inputs: exit 1 with a message naming the file and the
//! problem; outputs never replace inputs, and writes are atomic.

#[path = "support/cli.rs"]
mod cli_common;
use cli_common::{
    UNIT_S1, UNIT_S2, arg, assert_refused, compare, files, mrvis, scratch, stderr, stdout,
    tiny_scene, tiny_vis, validate,
};
use mrvis::stored::{StoredHierarchy, StoredMeta, encode_enclosures};
use mrvis_storage::AnyFunction;
use mrvis_storage::{Circle, Enclosure};

#[test]
fn truncated_and_flipped_files_are_refused_by_inspect_and_validate() {
    let d = scratch("corrupt");
    let vis = tiny_vis(&d, "dense", "good.mrvis");
    let scene = d.join("scene.txt");
    let bytes = std::fs::read(&vis).unwrap();
    let mut cases = Vec::new();
    for cut in [0, 7, 40, bytes.len() / 2, bytes.len() - 1] {
        cases.push((format!("cut{cut}.mrvis"), bytes[..cut].to_vec()));
    }
    for at in [3, 60, bytes.len() / 2, bytes.len() - 2] {
        let mut b = bytes.clone();
        b[at] ^= 0x5A;
        cases.push((format!("flip{at}.mrvis"), b));
    }
    for (name, b) in cases {
        let p = d.join(&name);
        std::fs::write(&p, &b).unwrap();
        let o = mrvis(&["inspect", p.to_str().unwrap()]);
        assert_refused(
            &o,
            1,
            &[name.as_str()],
            &format!("inspect {name}: {}", stdout(&o)),
        );
        let o = validate(&p, &scene, &[]);
        assert_refused(&o, 1, &["mrvis: error:"], &format!("validate {name}"));
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_scene_files_name_the_file_and_line() {
    let d = scratch("bad-scene");
    let bad = d.join("bad.txt");
    std::fs::write(&bad, "0 0 1 1\n0.5 0.5 oops 1\n").unwrap();
    let missing = d.join("missing.txt");
    for args in [
        vec![
            "compare",
            "--scene",
            bad.to_str().unwrap(),
            "--codecs",
            "exact",
        ],
        vec![
            "choose",
            "--scene",
            bad.to_str().unwrap(),
            "--max-ns",
            "100",
        ],
        vec![
            "sweep",
            "--scene",
            bad.to_str().unwrap(),
            "--s1",
            UNIT_S1,
            "--s2",
            UNIT_S2,
            "--out",
            arg(&d),
        ],
    ] {
        let o = mrvis(&args);
        assert_refused(&o, 1, &["bad.txt:2"], &format!("{args:?}"));
    }
    let o = mrvis(&["compare", "--scene", missing.to_str().unwrap()]);
    assert_refused(&o, 1, &["missing.txt"], "compare --scene missing.txt");
    let o = mrvis(&[
        "compare",
        "--scene",
        tiny_scene(&d).to_str().unwrap(),
        "--codecs",
        "exact,zip",
    ]);
    // A malformed codec is a usage error (2), like `precompute --codec bogus`.
    assert_refused(&o, 2, &["zip"], "compare --codecs exact,zip");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn validate_refuses_the_wrong_scene_and_impossible_limits_are_explained() {
    let d = scratch("wrong-scene");
    let vis = tiny_vis(&d, "dense", "t.mrvis");
    let other = d.join("other.txt");
    std::fs::write(&other, "0 0 1 1\n").unwrap();
    let o = validate(&vis, &other, &[]);
    assert_refused(&o, 1, &["was not built from"], "validate --scene other.txt");
    let scene = d.join("scene.txt");
    let o = mrvis(&[
        "choose",
        "--scene",
        scene.to_str().unwrap(),
        "--cells",
        "64",
        "--codecs",
        "exact,dense:8",
        "--max-bytes",
        "1",
    ]);
    assert_refused(
        &o,
        1,
        &["no configuration satisfies"],
        "choose --max-bytes 1",
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn validate_catches_a_file_whose_functions_are_not_conservative() {
    let d = scratch("tampered");
    let scene_path = tiny_scene(&d);
    let scene = mrvis::scene::load_scene(&scene_path).unwrap();
    let mut params = mrvis::stored::StoreParams::new(mrvis_storage::CodecSpec::Exact);
    params.cells = 64;
    params.leaf_size = 2;
    let p = mrvis::stored::prepare(&scene, &params, None).unwrap();
    let meta = StoredMeta {
        cells: 64,
        r1_deltas: p.precomputed.r1_deltas.clone(),
        node_count: p.hierarchy.len(),
        occluder_count: scene.occluders.len(),
        frame_nodes: 8,
        leaf_size: 2,
        backend: "exact".into(),
        codec_json: "\"Exact\"".into(),
        codec_fallbacks: 0,
        refine: None,
        profile: None,
    };
    // Every stored upper envelope lowered by 1e-3 below the true enclosure.
    let stored: StoredHierarchy<AnyFunction> = encode_enclosures(
        &p.hierarchy,
        &p.precomputed,
        meta,
        |e: &Enclosure<Circle>, _| {
            let hi: Vec<f64> = e.hi().iter().map(|h| h - 1e-3).collect();
            let lo: Vec<f64> = e.lo().iter().zip(&hi).map(|(l, h)| l.min(*h)).collect();
            Ok(AnyFunction::Exact(
                Enclosure::try_new(*e.domain(), lo, hi).unwrap(),
            ))
        },
        |_, _| {},
    )
    .unwrap();
    let vis = d.join("tampered.mrvis");
    stored.save(&vis).unwrap();
    let o = validate(&vis, &scene_path, &["--queries", "2"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let t = stdout(&o);
    assert!(t.contains("Violations"), "{t}");
    assert!(t.contains("upper at θ"), "{t}");
    assert!(stderr(&o).contains("violations in"), "{}", stderr(&o));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn outputs_never_replace_inputs_and_leave_no_temporaries() {
    let d = scratch("no-overwrite");
    // A scene whose name collides with an output of `compare`.
    let scene = d.join("comparison.csv");
    std::fs::copy(tiny_scene(&d), &scene).unwrap();
    let before = std::fs::read(&scene).unwrap();
    let o = compare(&scene, "exact", &d);
    assert_refused(
        &o,
        1,
        &["is an input file"],
        "compare into the scene's folder",
    );
    assert_eq!(
        std::fs::read(&scene).unwrap(),
        before,
        "the input is untouched"
    );
    // A successful run leaves only its outputs (atomic writes clean up).
    let out = d.join("out");
    let o = compare(&scene, "exact", &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        files(&out).iter().all(|f| !f.ends_with(".tmp")),
        "{:?}",
        files(&out)
    );
    // An output folder that cannot be created is an error naming it.
    let blocked = d.join("scene.txt").join("sub");
    let o = compare(&scene, "exact", &blocked);
    assert_refused(&o, 1, &["scene.txt"], "compare into scene.txt/sub");
    std::fs::remove_dir_all(&d).unwrap();
}
