//! The stored hierarchy through the container: save/load round trip, lazy
//! per-frame decoding, identical answers after reloading, and damaged files
//! rejected with an error (never a panic).

#[path = "support/eval.rs"]
mod eval_support;

use eval_support::{Kind, case, store_params};
use mrvis::formfactor::{BoundForm, EvalParams, evaluate};
use mrvis::stored::{StoreParams, StoredHierarchy, build_stored};
use mrvis_storage::AnyFunction;

fn params(codec: &str) -> StoreParams {
    let mut p = store_params(codec, 64, 4);
    p.frame_nodes = 8;
    p
}

#[test]
fn round_trip_is_lazy_and_answers_the_same() {
    let (scene, s1, s2) = case(Kind::Canopy, 7, 400);
    for codec in ["dense", "haar"] {
        let stored = build_stored(&scene, &params(codec), None).unwrap();
        let bytes = stored.to_bytes().unwrap();
        let loaded: StoredHierarchy<AnyFunction> = StoredHierarchy::from_bytes(bytes).unwrap();
        assert_eq!(loaded.meta(), stored.meta());
        assert_eq!(loaded.decoded_frames(), 0, "load must not decode frames");
        let p = EvalParams::new(0.05 * 0.3, BoundForm::Tight);
        let a = evaluate(&stored, s1, s2, &p).unwrap();
        let b = evaluate(&loaded, s1, s2, &p).unwrap();
        assert_eq!(a.form_factor, b.form_factor);
        assert_eq!(a.bound, b.bound);
        assert!(loaded.decoded_frames() >= 1);
        // A query that stops high in the tree decodes only part of the file.
        assert!(
            loaded.decoded_frames() < loaded.frame_count(),
            "{} of {} frames decoded",
            loaded.decoded_frames(),
            loaded.frame_count()
        );
        // Saving a partly decoded hierarchy writes the same file.
        assert_eq!(loaded.to_bytes().unwrap(), stored.to_bytes().unwrap());
    }
}

#[test]
fn file_round_trip_through_path() {
    let (scene, s1, s2) = case(Kind::Tilted, 3, 100);
    let stored = build_stored(&scene, &params("dense"), None).unwrap();
    let dir = std::env::temp_dir().join(format!("mrvis-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("t.mrvis");
    stored.save(&path).unwrap();
    let loaded: StoredHierarchy<AnyFunction> = StoredHierarchy::load(&path).unwrap();
    let p = EvalParams::new(1e-3, BoundForm::Paper);
    assert_eq!(
        evaluate(&stored, s1, s2, &p).unwrap().form_factor,
        evaluate(&loaded, s1, s2, &p).unwrap().form_factor
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn damaged_files_are_errors() {
    let (scene, s1, s2) = case(Kind::Canopy, 11, 60);
    let bytes = build_stored(&scene, &params("dense"), None)
        .unwrap()
        .to_bytes()
        .unwrap();
    let p = EvalParams::new(1e-6, BoundForm::Tight);
    let mut failures = 0;
    // Every 97th byte flipped; and every prefix length on a coarse grid.
    for i in (0..bytes.len()).step_by(97) {
        let mut b = bytes.clone();
        b[i] ^= 0x5a;
        match StoredHierarchy::<AnyFunction>::from_bytes(b) {
            Err(_) => failures += 1,
            Ok(h) => {
                if evaluate(&h, s1, s2, &p).is_err() {
                    failures += 1;
                }
            }
        }
    }
    assert!(failures > 0);
    for len in (0..bytes.len()).step_by(131) {
        assert!(StoredHierarchy::<AnyFunction>::from_bytes(bytes[..len].to_vec()).is_err());
    }
}

#[test]
fn a_ladder_that_is_not_two_to_the_j_cell_widths_is_refused() {
    // The evaluator picks R1 levels by the ladder's widths: a narrower
    // recorded width would make it use an R1 of too small a window.
    let (scene, _, _) = case(Kind::Canopy, 3, 60);
    let stored = build_stored(&scene, &params("dense"), None).unwrap();
    let nodes: Vec<_> = (0..stored.len() as u32)
        .map(|id| stored.node(id).unwrap().clone())
        .collect();
    let mut meta = stored.meta().clone();
    assert!(StoredHierarchy::from_nodes(meta.clone(), nodes.clone()).is_ok());
    meta.r1_deltas[2] *= 0.5;
    let e = StoredHierarchy::from_nodes(meta, nodes)
        .unwrap_err()
        .to_string();
    assert!(e.contains("R1 width 2"), "{e}");
}
