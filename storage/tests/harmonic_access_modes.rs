//! Access paths of the storage backends (the load-time query forms):
//! harmonic functions written before the table mode existed keep decoding
//! and answer bit for bit what they answered when they were written; new
//! builds use the table mode and obey the laws.

mod support;

use mrvis_storage::EvalMode;
use mrvis_storage::synthetic::canopy;
use mrvis_storage::{AnyFunction, CodecSpec, DirectionalFunction, encode, plan, wire};
use mrvis_storage::{Envelope, Target};

/// Written by the code of commit cbbf76d (mode byte 0 = the former
/// `continuous: false`): `canopy(40, 16, 3)`, harmonic, K = 3, blocks of 4
/// cells, two-sided; its upper and lower at the 16 cell centres (bits).
const LEGACY_TWO_SIDED: &str = "04100000034757123c078004000f00000000025fe8553d5841613b030402cd0d010f83493d0a617b3b0304028f0a00";
const LEGACY_TWO_SIDED_UP: [u64; 16] = [
    0x3fe2f63baad8d22e,
    0x3fe41d2dbb41db29,
    0x3fe5b4d23db23ddb,
    0x3fe6bcdd66879c6a,
    0x3fe61323486f6ce4,
    0x3fe4a1969b0dc5eb,
    0x3fe2b931e7fe2110,
    0x3fe1668c22302484,
    0x3fe20f7d24302484,
    0x3fe36222e9fe2110,
    0x3fe54a879d0dc5ea,
    0x3fe6bc144a6f6ce4,
    0x3fe6d90591879c6a,
    0x3fe5d0fa68b23ddb,
    0x3fe43955e641db29,
    0x3fe31263d5d8d22e,
];
const LEGACY_TWO_SIDED_LO: [u64; 16] = [
    0x3fdc9d4e1e31a45c,
    0x3fdeeb323f03b652,
    0x3fe10d3da1f23ddb,
    0x3fe21548cac79c6a,
    0x3fe298b8202f6ce4,
    0x3fe1272b72cdc5eb,
    0x3fde7d8d7f7c4220,
    0x3fdbd841f3e04909,
    0x3fdb9969b1604909,
    0x3fde3eb53cfc4220,
    0x3fe107bf518dc5ea,
    0x3fe2794bfeef6ce4,
    0x3fe254210d479c6a,
    0x3fe14c15e4723ddb,
    0x3fdf68e2c403b652,
    0x3fdd1afea331a45c,
];
/// The same, upper-only.
const LEGACY_UPPER_ONLY: &str =
    "0410000003cda61a3c078004000d000000000279cdb23ca0f2e23b020401f60001d1b8e03e";
const LEGACY_UPPER_ONLY_UP: [u64; 16] = [
    0x3fe31cba872a631a,
    0x3fe42a935b066ec0,
    0x3fe59e2f7ba1c917,
    0x3fe68b6026278b39,
    0x3fe6164bedbba22e,
    0x3fe4b99be2c77d22,
    0x3fe2f0a99a904b06,
    0x3fe1b4a1b8f26f7f,
    0x3fe2261b08f26f7f,
    0x3fe36222ea904b06,
    0x3fe52b1532c77d22,
    0x3fe687c53dbba22d,
    0x3fe6c41cce278b39,
    0x3fe5d6ec23a1c918,
    0x3fe4635003066ec0,
    0x3fe355772f2a631b,
];
const LEGACY_UPPER_ONLY_LO: [u64; 16] = [
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
    0x3fdc171a20000000,
];

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

fn spec() -> CodecSpec {
    CodecSpec::Harmonic {
        continuous: false,
        target: Target::Coefficients(3),
        block_shift: Some(2),
        coeff_step: None,
    }
}

#[test]
fn legacy_harmonic_files_answer_as_written() {
    let enc = canopy(40, 16, 3).unwrap();
    let d = *enc.domain();
    let mut r = support::Rng(3);
    for (bytes, up, lo, env) in [
        (
            LEGACY_TWO_SIDED,
            LEGACY_TWO_SIDED_UP,
            LEGACY_TWO_SIDED_LO,
            Envelope::TwoSided,
        ),
        (
            LEGACY_UPPER_ONLY,
            LEGACY_UPPER_ONLY_UP,
            LEGACY_UPPER_ONLY_LO,
            Envelope::UpperOnly,
        ),
    ] {
        let b = hex(bytes);
        let (f, used): (AnyFunction, usize) = wire::from_bytes(&b).unwrap();
        assert_eq!(used, b.len());
        let AnyFunction::Harmonic(h) = &f else {
            panic!("not harmonic: {f:?}")
        };
        assert_eq!(h.mode(), EvalMode::CentreClenshaw);
        assert!(!h.continuous());
        // Re-serialising gives the same bytes (the mode byte is still 0).
        assert_eq!(wire::to_bytes(&f).unwrap(), b);
        for c in 0..16 {
            for t in support::probe_angles(&d, c, &mut r) {
                let cell = d.cell_of_angle(t);
                assert_eq!(f.upper(t).to_bits(), up[cell], "{env:?} upper({t})");
                assert_eq!(f.lower(t).to_bits(), lo[cell], "{env:?} lower({t})");
            }
        }
        support::check_function(&f, &enc, 9, "legacy harmonic");
        // A new build of the same plan writes the table mode: same size,
        // mode byte 2, and the laws hold.
        let g = encode(&plan(&spec(), &enc, env).unwrap(), &enc).unwrap();
        let gb = wire::to_bytes(&g).unwrap();
        assert_eq!(gb.len(), b.len());
        // Variant tag, N = 16, period None, then the mode byte.
        assert_eq!((gb[3], b[3]), (2, 0));
        let AnyFunction::Harmonic(gh) = &g else {
            panic!("not harmonic")
        };
        assert_eq!(gh.mode(), EvalMode::CentreTable);
        support::check_function(&g, &enc, 10, "table harmonic");
    }
}

/// Mode bytes beyond the three variants are corrupt input, not a panic.
#[test]
fn unknown_mode_byte_is_an_error() {
    let mut b = hex(LEGACY_TWO_SIDED);
    for m in [3u8, 4, 0x7f, 0xff] {
        b[3] = m;
        assert!(wire::from_bytes::<AnyFunction>(&b).is_err(), "mode {m}");
    }
}

/// The opt-in cell cache changes no answer (bit for bit, at every probe
/// angle of every cell and on random windows), costs exactly `8 N`
/// resident bytes, and leaves continuous-mode functions alone.
#[test]
fn cell_cache_answers_identically() {
    use support::{ALL_KINDS, enclosure};
    let mut r = support::Rng(17);
    for (i, kind) in ALL_KINDS.iter().enumerate() {
        for n in [16usize, 100, 256] {
            for continuous in [false, true] {
                let enc = enclosure(*kind, n, 40 + i as u64);
                let env = if i % 2 == 0 {
                    Envelope::TwoSided
                } else {
                    Envelope::UpperOnly
                };
                let spec = CodecSpec::Harmonic {
                    continuous,
                    target: Target::Coefficients((n / 4) as u32),
                    block_shift: None,
                    coeff_step: None,
                };
                let AnyFunction::Harmonic(f) =
                    encode(&plan(&spec, &enc, env).unwrap(), &enc).unwrap()
                else {
                    panic!("not harmonic")
                };
                let g = f.clone().with_cell_cache();
                assert_eq!(g.has_cell_cache(), !continuous);
                let extra = if continuous { 0 } else { 8 * n };
                assert_eq!(g.resident_bytes(), f.resident_bytes() + extra);
                assert_eq!(g.serialized_bytes(), f.serialized_bytes());
                let d = *enc.domain();
                let same = |x: f64, y: f64| x.to_bits() == y.to_bits();
                for c in 0..n {
                    for t in support::probe_angles(&d, c, &mut r) {
                        assert!(same(f.upper(t), g.upper(t)), "{kind:?} {n} upper({t})");
                        assert!(same(f.lower(t), g.lower(t)), "{kind:?} {n} lower({t})");
                    }
                }
                for _ in 0..100 {
                    let w = support::random_window(&d, &mut r);
                    assert!(same(f.max_over(w), g.max_over(w)));
                    assert!(same(f.min_over(w), g.min_over(w)));
                }
                support::check_function(&g, &enc, 5, "cached harmonic");
            }
        }
    }
}
