//! The range-coded dense backend (`dense-arith`): hostile bytes (every
//! truncated prefix, random bit flips, both envelopes), its re-checked
//! build, and its size against the Rice-coded stream on the same inputs.

mod support;

use mrvis_storage::synthetic::{canopy, smooth};
use mrvis_storage::{AnyFunction, ArcWindow, CodecSpec, DirectionalFunction, wire};
use mrvis_storage::{Envelope, Precision};
use support::{Kind, check_spec, enclosure};

fn arith(p: Precision) -> CodecSpec {
    CodecSpec::DenseArith {
        precision: p,
        max_downsample: 4,
    }
}

fn encoded(
    spec: &CodecSpec,
    enc: &mrvis_storage::Enclosure<mrvis_storage::Circle>,
    env: Envelope,
) -> AnyFunction {
    let p = mrvis_storage::plan(spec, enc, env).unwrap();
    let f = mrvis_storage::encode(&p, enc).unwrap();
    assert_eq!(f.serialized_bytes(), p.predicted_bytes);
    assert!(matches!(f, AnyFunction::Arith(_)), "{p}");
    f
}

#[test]
fn every_truncated_prefix_and_random_flips_are_safe() {
    let mut r = support::Rng(2024);
    let inputs = [
        enclosure(Kind::Canopy(300), 256, 7),
        enclosure(Kind::Smooth, 64, 3),
        enclosure(Kind::Constant, 16, 1),
    ];
    for enc in &inputs {
        for env in [Envelope::TwoSided, Envelope::UpperOnly] {
            let f = encoded(&arith(Precision::Absolute(0.002)), enc, env);
            let bytes = wire::to_bytes(&f).unwrap();
            let (g, used): (AnyFunction, usize) = wire::from_bytes(&bytes).unwrap();
            assert_eq!((used, &g), (bytes.len(), &f));
            for cut in 0..bytes.len() {
                let res: Result<(AnyFunction, usize), _> = wire::from_bytes(&bytes[..cut]);
                assert!(
                    res.is_err(),
                    "{env:?}: prefix {cut} of {} decoded",
                    bytes.len()
                );
            }
            let mut decoded_ok = 0usize;
            for _ in 0..1500 {
                let mut b = bytes.clone();
                for _ in 0..=r.below(3) {
                    let i = r.below(b.len());
                    b[i] ^= 1 << r.below(8);
                }
                if let Ok((g, _)) = wire::from_bytes::<AnyFunction>(&b) {
                    decoded_ok += 1;
                    // A flipped stream that still decodes is a valid function
                    // of some other enclosure: it answers, without panicking,
                    // with values that are not NaN.
                    let d = *g.domain();
                    for k in 0..16 {
                        let t = k as f64 * 0.23 - 0.5;
                        assert!(!g.upper(t).is_nan() && !g.lower(t).is_nan());
                        let w = ArcWindow::new(t, t + 0.2 * k as f64);
                        assert!(!g.max_over(w).is_nan() && !g.min_over(w).is_nan());
                    }
                    let _ = (g.serialized_bytes(), g.resident_bytes(), d.cells());
                }
            }
            // Most flips must be caught (grid bounds, predictor byte, the
            // range coder's `code < range` invariant, unread bytes); the
            // container's checksum catches the rest.
            assert!(decoded_ok < 1500, "{env:?}: every flip decoded");
        }
    }
}

#[test]
fn arbitrary_bytes_never_panic_or_allocate_wildly() {
    // Random byte strings behind a valid AnyFunction::Arith tag and domain.
    let f = encoded(
        &arith(Precision::Absolute(0.01)),
        &enclosure(Kind::Canopy(60), 64, 9),
        Envelope::TwoSided,
    );
    let bytes = wire::to_bytes(&f).unwrap();
    let mut r = support::Rng(77);
    for len in [0usize, 1, 5, 12, 40, 200] {
        for _ in 0..200 {
            let mut b = bytes[..6.min(bytes.len())].to_vec();
            b.extend((0..len).map(|_| r.next_u64() as u8));
            let _ = wire::from_bytes::<AnyFunction>(&b);
        }
    }
    // A huge cell count with a tiny payload is refused before allocating:
    // bytes[1] is the cell count (varint 64); make it 2^20 (varint 252 + u32).
    assert_eq!(bytes[1], 64);
    let mut b = vec![bytes[0], 252, 0x00, 0x00, 0x10, 0x00];
    b.extend_from_slice(&bytes[2..]);
    match wire::from_bytes::<AnyFunction>(&b) {
        Err(mrvis_storage::StorageError::Corrupt { reason, .. }) => {
            assert!(reason.contains("cannot fit"), "{reason}");
        }
        other => panic!("huge cell count not refused: {other:?}"),
    }
    // A long run of zero residuals costs a fraction of a bit per cell.
    let enc = enclosure(Kind::Constant, 1 << 16, 1);
    let big = encoded(&arith(Precision::Absolute(0.01)), &enc, Envelope::TwoSided);
    let b = wire::to_bytes(&big).unwrap();
    assert!(b.len() < 400, "{} bytes for a constant", b.len());
}

#[test]
fn conformance_on_canopy_and_smooth_inputs() {
    for (i, kind) in [
        Kind::Canopy(30),
        Kind::Canopy(300),
        Kind::Canopy(3000),
        Kind::Smooth,
    ]
    .into_iter()
    .enumerate()
    {
        let enc = enclosure(kind, 256, 40 + i as u64);
        for s in [
            Precision::Absolute(0.001),
            Precision::Absolute(0.01),
            Precision::Relative(0.02),
        ] {
            for env in [Envelope::TwoSided, Envelope::UpperOnly] {
                check_spec(&arith(s), &enc, env, i as u64).unwrap();
            }
        }
    }
}

/// The claim of the module docs, measured: on canopy τ̄ the range-coded
/// stream with the edge predictor is smaller than the Rice-coded one at
/// the same slack, and two-sided costs much less than twice upper-only.
#[test]
fn smaller_than_rice_on_the_same_inputs() {
    for leaves in [30usize, 300, 3000] {
        let enc = canopy(leaves, 256, 11).unwrap();
        for s in [0.001, 0.004, 0.01] {
            let p = Precision::Absolute(s);
            let rice = CodecSpec::DenseRice {
                precision: p,
                max_downsample: 4,
            };
            let bytes = |spec: &CodecSpec, env| {
                mrvis_storage::plan(spec, &enc, env)
                    .unwrap()
                    .predicted_bytes
            };
            let (a2, r2) = (
                bytes(&arith(p), Envelope::TwoSided),
                bytes(&rice, Envelope::TwoSided),
            );
            let a1 = bytes(&arith(p), Envelope::UpperOnly);
            assert!(
                a2 < r2,
                "canopy-{leaves} @ {s}: arith {a2} vs rice {r2} two-sided"
            );
            assert!(
                a2 * 10 < a1 * 17,
                "canopy-{leaves} @ {s}: two-sided {a2} vs upper-only {a1}"
            );
        }
    }
    let enc = smooth(256, 5).unwrap();
    let p = Precision::Absolute(0.004);
    let a = mrvis_storage::plan(&arith(p), &enc, Envelope::TwoSided).unwrap();
    let r = mrvis_storage::plan(
        &CodecSpec::DenseRice {
            precision: p,
            max_downsample: 4,
        },
        &enc,
        Envelope::TwoSided,
    )
    .unwrap();
    assert!(a.predicted_bytes < r.predicted_bytes, "{a} vs {r}");
}
