//! The committed file `tests/fixtures/container_v1.bin` is a container of
//! format version 1. It must keep decoding to the records below for as long
//! as version 1 is supported: change the reader, never the fixture.
//!
//! The fixture was written once by [`write_fixture`]. To write it again
//! (only for a deliberate, reviewed change of the test records, never to
//! make a failing reader pass), run
//! `MRVIS_REGENERATE_FIXTURES=1 cargo test -p mrvis-storage --test container_fixture`
//! and commit the file.

use mrvis_storage::container::{ContainerReader, ContainerWriter, Header, Limits, layout};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Record types of the fixture. Their serde shape is part of the fixture:
/// do not reorder fields or variants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct FixtureCluster {
    id: u32,
    lo: Vec<f32>,
    hi: Vec<f32>,
    label: String,
    children: Option<(u32, u32)>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum FixtureEvent {
    Start,
    Count(u64),
    Named { name: String, delta: i32 },
}

fn fixture_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/container_v1.bin")
}

fn expected_header() -> Header {
    Header::new("mrvis.fixture", "dense-f32")
        .with_params_json(r#"{"cells":8,"note":"format v1 fixture"}"#)
        .with_count("clusters", 3)
        .with_count("cells", 8)
        .with_metadata(vec![0xde, 0xad, 0xbe, 0xef])
}

fn expected_clusters() -> Vec<FixtureCluster> {
    (0..3u32)
        .map(|i| FixtureCluster {
            id: i,
            lo: (0..8).map(|c| (c as f32) / 8.0 - i as f32).collect(),
            hi: (0..8).map(|c| (c as f32) / 8.0 + 0.125).collect(),
            label: format!("cluster {i} — τ̄"),
            children: (i == 0).then_some((1, 2)),
        })
        .collect()
}

fn expected_events() -> Vec<FixtureEvent> {
    vec![
        FixtureEvent::Start,
        FixtureEvent::Count(0),
        FixtureEvent::Count(u64::MAX),
        FixtureEvent::Named {
            name: "leaf".into(),
            delta: -7,
        },
    ]
}

/// Special values, compared by their bits.
fn expected_floats() -> Vec<f64> {
    vec![
        0.0,
        -0.0,
        1.0,
        f64::MIN_POSITIVE,
        f64::MAX,
        f64::INFINITY,
        f64::NAN,
        1e-310,
    ]
}

/// Writes the fixture (the one-time generator; see the module doc).
fn write_fixture() {
    let mut w = ContainerWriter::new(expected_header());
    w.push_frame(&expected_clusters()).unwrap();
    w.push_frame(&expected_events()).unwrap();
    w.push_frame::<u64>(&[]).unwrap();
    w.push_frame(&expected_floats()).unwrap();
    w.finish_to(&fixture_path()).unwrap();
}

/// The committed fixture, first rewritten (once per run, before any test
/// reads it) if `MRVIS_REGENERATE_FIXTURES=1`.
fn fixture_bytes() -> Vec<u8> {
    static REGENERATE: std::sync::Once = std::sync::Once::new();
    REGENERATE.call_once(|| {
        if std::env::var_os("MRVIS_REGENERATE_FIXTURES").is_some_and(|v| v == "1") {
            write_fixture();
        }
    });
    std::fs::read(fixture_path()).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; the fixture is committed, restore it with git",
            fixture_path().display()
        )
    })
}

#[test]
fn fixture_v1_keeps_decoding_to_the_known_records() {
    let bytes = fixture_bytes();
    let r = ContainerReader::open(&fixture_path(), Limits::default()).unwrap();
    assert_eq!(r.file_len(), bytes.len() as u64);
    assert_eq!(r.version(), 1);
    assert_eq!(r.header(), &expected_header());
    assert_eq!(r.frame_count(), 4);
    r.verify_checksums().unwrap();
    assert_eq!(
        r.read_frame::<FixtureCluster>(0).unwrap(),
        expected_clusters()
    );
    assert_eq!(r.read_frame::<FixtureEvent>(1).unwrap(), expected_events());
    assert!(r.read_frame::<u64>(2).unwrap().is_empty());
    let floats: Vec<u64> = r
        .read_frame::<f64>(3)
        .unwrap()
        .iter()
        .map(|f| f.to_bits())
        .collect();
    let expected: Vec<u64> = expected_floats().iter().map(|f| f.to_bits()).collect();
    assert_eq!(floats, expected);
}

#[test]
fn fixture_v1_has_the_documented_fixed_fields() {
    let bytes = fixture_bytes();
    assert_eq!(&bytes[..8], b"\x89MRVC\r\n\x1a");
    assert_eq!(&bytes[8..12], &[1, 0, 0, 0], "version 1, no flags");
    let h = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let body = mrvis_storage::wire::to_bytes(&expected_header()).unwrap();
    assert_eq!(
        &bytes[16..16 + h],
        &body[..],
        "the header body is bincode of Header"
    );
    let crc = u32::from_le_bytes(bytes[16 + h..20 + h].try_into().unwrap());
    assert_eq!(crc, layout::checksum(&bytes[..16 + h]));
    let frames = u32::from_le_bytes(bytes[20 + h..24 + h].try_into().unwrap());
    assert_eq!(frames, 4);
    // The fixture stays small.
    assert!(bytes.len() < 1024, "fixture is {} bytes", bytes.len());
}

#[test]
fn truncated_or_flipped_fixture_is_an_error() {
    let bytes = fixture_bytes();
    for n in 0..bytes.len() {
        assert!(ContainerReader::from_bytes(bytes[..n].to_vec(), Limits::default()).is_err());
    }
    for at in 0..bytes.len() {
        let mut bad = bytes.clone();
        bad[at] ^= 0x01;
        let failed = match ContainerReader::from_bytes(bad, Limits::default()) {
            Err(_) => true,
            Ok(r) => r.verify_checksums().is_err(),
        };
        assert!(failed, "bit flip at byte {at} went unnoticed");
    }
}
