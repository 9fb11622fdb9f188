//! Every backend × parameter set × synthetic input kind through the one
//! shared conformance function (tests/support), with fixed seeds.

mod support;

use mrvis_storage::{CodecSpec, DirectionalFunction, StorageError, wire};
use mrvis_storage::{Envelope, Precision, Target};
use support::{ALL_KINDS, Kind, check_function, check_spec, enclosure};

fn specs() -> Vec<CodecSpec> {
    let slack = |s| Target::Slack(Precision::Absolute(s));
    let mut v = vec![
        CodecSpec::Exact,
        CodecSpec::Dense {
            bits: 0,
            downsample: 1,
        },
        CodecSpec::Dense {
            bits: 1,
            downsample: 1,
        },
        CodecSpec::Dense {
            bits: 5,
            downsample: 2,
        },
        CodecSpec::Dense {
            bits: 16,
            downsample: 1,
        },
        CodecSpec::Dense {
            bits: 8,
            downsample: 8,
        },
        CodecSpec::DenseFor {
            precision: Precision::Absolute(0.004),
            max_downsample: 4,
        },
        CodecSpec::DenseFor {
            precision: Precision::Relative(0.05),
            max_downsample: 1,
        },
        CodecSpec::DenseArith {
            precision: Precision::Absolute(0.004),
            max_downsample: 1,
        },
        CodecSpec::DenseArith {
            precision: Precision::Absolute(0.05),
            max_downsample: 8,
        },
        CodecSpec::DenseArith {
            precision: Precision::Relative(0.05),
            max_downsample: 2,
        },
    ];
    for t in [
        slack(0.004),
        slack(0.05),
        Target::Slack(Precision::Relative(0.02)),
        Target::Coefficients(5),
        Target::Bytes(60),
    ] {
        v.push(CodecSpec::Haar {
            target: t,
            block_shift: None,
            coeff_step: None,
        });
        v.push(CodecSpec::Daubechies {
            taps: 4,
            target: t,
            block_shift: None,
            coeff_step: None,
        });
    }
    v.push(CodecSpec::Daubechies {
        taps: 6,
        target: slack(0.01),
        block_shift: Some(3),
        coeff_step: None,
    });
    v.push(CodecSpec::Haar {
        target: Target::Coefficients(3),
        block_shift: Some(0),
        coeff_step: Some(0.5),
    });
    for t in [
        Target::Coefficients(0),
        Target::Coefficients(3),
        slack(0.05),
        Target::Bytes(80),
    ] {
        for continuous in [false, true] {
            v.push(CodecSpec::Harmonic {
                continuous,
                target: t,
                block_shift: None,
                coeff_step: None,
            });
        }
    }
    v
}

/// Errors a spec may legitimately return: wavelets on non-power-of-two N,
/// unreachable slack targets or budgets (harmonic Gibbs, tiny byte budgets),
/// harmonics that do not fit in N.
fn acceptable(spec: &CodecSpec, n: usize, e: &StorageError) -> bool {
    matches!(e, StorageError::BadParameter { .. })
        && match spec {
            CodecSpec::Haar { target, .. } | CodecSpec::Daubechies { target, .. } => {
                !n.is_power_of_two() || !matches!(target, Target::Coefficients(_))
            }
            CodecSpec::Harmonic { target, .. } => {
                !matches!(target, Target::Coefficients(0)) || n == 0
            }
            CodecSpec::DenseFor {
                precision: Precision::Relative(_),
                ..
            }
            | CodecSpec::DenseArith {
                precision: Precision::Relative(_),
                ..
            } => true,
            _ => false,
        }
}

#[test]
fn every_backend_on_every_kind() {
    let mut built = 0usize;
    for (ki, kind) in ALL_KINDS.iter().enumerate() {
        for &n in &[64usize, 256] {
            let enc = enclosure(*kind, n, 17 + ki as u64);
            for (si, spec) in specs().iter().enumerate() {
                for env in [Envelope::TwoSided, Envelope::UpperOnly] {
                    match check_spec(spec, &enc, env, (si * 31 + ki) as u64) {
                        Ok(_) => built += 1,
                        Err(e) => assert!(
                            acceptable(spec, n, &e),
                            "{spec:?} on {kind:?}/{n}/{env:?}: unexpected error {e}"
                        ),
                    }
                }
            }
        }
    }
    assert!(built > 600, "only {built} functions built");
}

#[test]
fn small_and_odd_cell_counts() {
    for &n in &[1usize, 2, 3, 5, 8, 12] {
        for kind in [Kind::Smooth, Kind::RandomWidth, Kind::Steps] {
            let enc = enclosure(kind, n, 5);
            for spec in specs() {
                for env in [Envelope::TwoSided, Envelope::UpperOnly] {
                    if let Err(e) = check_spec(&spec, &enc, env, 9) {
                        assert!(acceptable(&spec, n, &e), "{spec:?} n={n}: {e}");
                    }
                }
            }
        }
    }
    // Wavelets refuse N that is not a power of two, with a parameter error.
    let enc = enclosure(Kind::Smooth, 12, 1);
    let spec = CodecSpec::default_for("haar").unwrap();
    assert!(matches!(
        mrvis_storage::plan(&spec, &enc, Envelope::TwoSided),
        Err(StorageError::BadParameter { .. })
    ));
}

#[test]
fn large_n_named_codecs() {
    for kind in [Kind::Canopy(300), Kind::Smooth] {
        let enc = enclosure(kind, 1024, 3);
        for name in [
            "dense",
            "dense-f32",
            "dense-auto",
            "dense-rice",
            "dense-arith",
            "haar",
            "d4",
            "d6",
        ] {
            let spec: CodecSpec = name.parse().unwrap();
            check_spec(&spec, &enc, Envelope::TwoSided, 2).unwrap();
        }
        let spec = CodecSpec::Harmonic {
            continuous: false,
            target: Target::Coefficients(16),
            block_shift: None,
            coeff_step: None,
        };
        check_spec(&spec, &enc, Envelope::UpperOnly, 4).unwrap();
    }
}

#[test]
fn exact_enclosure_is_its_own_baseline() {
    let enc = enclosure(Kind::RandomWidth, 64, 8);
    check_function(&enc, &enc, 1, "exact enclosure");
    assert_eq!(enc.serialized_bytes(), wire::to_bytes(&enc).unwrap().len());
    assert_eq!(
        enc.resident_bytes(),
        std::mem::size_of::<mrvis_storage::Enclosure<mrvis_storage::Circle>>() + 64 * 16
    );
}

#[test]
fn truncated_and_flipped_bytes_never_panic() {
    let mut r = support::Rng(99);
    for name in [
        "dense",
        "dense-f32",
        "dense-rice",
        "dense-arith",
        "haar",
        "d4",
        "harmonic:0.1",
        "exact",
    ] {
        let enc = enclosure(Kind::Canopy(60), 64, 4);
        let spec: CodecSpec = name.parse().unwrap();
        let f = mrvis_storage::encode(
            &mrvis_storage::plan(&spec, &enc, Envelope::TwoSided).unwrap(),
            &enc,
        )
        .unwrap();
        let bytes = wire::to_bytes(&f).unwrap();
        for cut in 0..bytes.len() {
            let res: Result<(mrvis_storage::AnyFunction, usize), _> =
                wire::from_bytes(&bytes[..cut]);
            assert!(res.is_err(), "{name}: prefix {cut} decoded");
        }
        for _ in 0..500 {
            let mut b = bytes.clone();
            let i = r.below(b.len());
            b[i] ^= 1 << r.below(8);
            if let Ok((g, _)) = wire::from_bytes::<mrvis_storage::AnyFunction>(&b) {
                // A flipped value that still decodes must answer without panicking.
                let d = *g.domain();
                for k in 0..8 {
                    let t = k as f64 * 0.4 - 0.3;
                    let _ = (g.upper(t), g.lower(t));
                    let w = mrvis_storage::ArcWindow::new(t, t + 0.3 * k as f64);
                    let _ = (g.max_over(w), g.min_over(w));
                }
                let _ = (g.serialized_bytes(), g.resident_bytes(), d.cells());
            }
        }
    }
}

#[test]
fn slack_targets_give_fewest_bytes_monotonically() {
    // Looser targets never cost more bytes (the planner minimises bytes).
    let enc = enclosure(Kind::Canopy(300), 256, 11);
    for name in ["dense-auto", "dense-rice", "dense-arith", "haar", "d4"] {
        let mut last = usize::MAX;
        for s in [0.001, 0.004, 0.01, 0.05] {
            let spec: CodecSpec = format!("{name}:{s}").parse().unwrap();
            let p = mrvis_storage::plan(&spec, &enc, Envelope::UpperOnly).unwrap();
            assert!(p.predicted_slack <= s, "{name}: {}", p);
            assert!(
                p.predicted_bytes <= last.saturating_add(8),
                "{name} at {s}: {p}"
            );
            last = p.predicted_bytes;
        }
    }
}

#[test]
fn plan_budget_spreads_bytes() {
    let encs: Vec<_> = (0..6)
        .map(|i| enclosure(ALL_KINDS[i], 64, i as u64))
        .collect();
    let items: Vec<_> = encs
        .iter()
        .map(|e| mrvis_storage::BudgetItem {
            spec: CodecSpec::default_for("haar").unwrap(),
            enclosure: e,
            envelope: Envelope::TwoSided,
        })
        .collect();
    let tight = mrvis_storage::plan_budget(&items, 1).unwrap_err();
    assert!(matches!(tight, StorageError::LimitExceeded { .. }));
    let mut prev_total_slack = f64::INFINITY;
    for budget in [600usize, 1200, 2400] {
        let plans = mrvis_storage::plan_budget(&items, budget).unwrap();
        let bytes: usize = plans.iter().map(|p| p.predicted_bytes).sum();
        let slack: f64 = plans.iter().map(|p| p.predicted_slack).sum();
        assert!(bytes <= budget, "{bytes} > {budget}");
        assert!(slack <= prev_total_slack + 1e-12);
        prev_total_slack = slack;
        for (p, e) in plans.iter().zip(&encs) {
            let f = mrvis_storage::encode(p, e).unwrap();
            assert_eq!(f.serialized_bytes(), p.predicted_bytes);
            check_function(&f, e, 3, "budget");
        }
    }
}

#[test]
fn codec_names_parse() {
    for n in [
        "exact",
        "dense",
        "dense-f32",
        "dense-auto",
        "dense-rice",
        "dense-arith",
        "haar",
        "daubechies",
        "d4",
        "d6",
        "harmonic",
        "HAAR",
    ] {
        let s: CodecSpec = n.parse().unwrap();
        let json = wire::to_bytes(&s).unwrap();
        let (back, _): (CodecSpec, usize) = wire::from_bytes(&json).unwrap();
        assert_eq!(back, s);
    }
    assert!("dense:7".parse::<CodecSpec>().is_ok());
    assert!("dense:17".parse::<CodecSpec>().is_err());
    assert!("haar:-1".parse::<CodecSpec>().is_err());
    assert!("haar:abc".parse::<CodecSpec>().is_err());
    assert!("zfp".parse::<CodecSpec>().is_err());
    let p = mrvis_storage::plan(
        &"haar".parse().unwrap(),
        &enclosure(Kind::Steps, 64, 1),
        Envelope::TwoSided,
    )
    .unwrap();
    let text = p.to_string();
    assert!(text.contains("haar") && text.contains("bytes"), "{text}");
}

#[test]
fn relative_precision_uses_a_log_grid_for_upper_envelopes() {
    // An R2-like envelope: ≥ 0, zero on part of the circle, scale ~20.
    for n in [64usize, 256] {
        let enc = enclosure(Kind::Scaled, n, 21);
        let spec = CodecSpec::DenseFor {
            precision: Precision::Relative(0.05),
            max_downsample: 1,
        };
        let f = check_spec(&spec, &enc, Envelope::UpperOnly, 5).unwrap();
        let p = mrvis_storage::plan(&spec, &enc, Envelope::UpperOnly).unwrap();
        assert!(
            matches!(p.choice, mrvis_storage::PlanChoice::DenseLog { .. }),
            "{p}"
        );
        // The linear grid meeting the same relative target is larger.
        let lin = mrvis_storage::plan(
            &CodecSpec::DenseRice {
                precision: Precision::Relative(0.05),
                max_downsample: 1,
            },
            &enc,
            Envelope::UpperOnly,
        );
        if let Ok(l) = lin {
            assert!(p.predicted_bytes < l.predicted_bytes + 64, "log {p} vs {l}");
        }
        // Exactly-zero cells stay exactly zero.
        let d = enc.domain();
        for c in 0..n {
            if enc.hi()[c] == 0.0 {
                assert_eq!(f.upper((c as f64 + 0.5) * d.cell_width()), 0.0);
            }
        }
    }
}
