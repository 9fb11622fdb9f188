//! The container file format: a self-describing, checksummed, framed file of
//! serde records (docs/design.md §3; STYLE.md "Files that last").
//!
//! The root crate decides what a record holds (any `T: Serialize +
//! DeserializeOwned`); this module provides the framing. A container is a
//! fixed little-endian preamble (magic number, format version, flags), a
//! [`Header`] saying what the file holds, an index of frames and the frames
//! themselves. Each frame is an independently zstd-compressed run of records
//! encoded with [`crate::wire`], so a reader decompresses only the frames a
//! query touches ([`ContainerReader::read_frame`]). The exact byte layout is
//! the table in [`layout`].
//!
//! Reading is hardened against hostile input: every size taken from the file
//! is checked against [`Limits`] and the real file length before anything is
//! allocated, zstd gets an explicit capacity, every byte is under a CRC-32,
//! and any bad input is a [`StorageError`](crate::StorageError) (`Corrupt` with the byte offset
//! and frame number, `LimitExceeded`, `Unsupported` for a future version or
//! unknown flags, `Io` with the path) — never a panic.
//!
//! # Choosing frames
//!
//! A frame is the unit of reading: a query that needs one record pays for
//! checking and decompressing its whole frame (about 0.1 µs of fixed cost
//! plus zstd's speed, a few hundred MB/s, on this machine). Group records
//! that are read together (e.g. a subtree of clusters) into one frame of a
//! few KiB to a few hundred KiB; far smaller frames compress worse (each
//! costs a 32-byte index entry and zstd's ~13-byte frame overhead), far
//! larger ones make lazy reads slow. The caller keeps the map from its own
//! keys to frame numbers, e.g. in [`Header::metadata`] or a frame of its own.
//!
//! # Example
//! ```
//! use mrvis_storage::container::{ContainerReader, ContainerWriter, Header, Limits};
//!
//! let header = Header::new("example.points", "none").with_count("points", 3);
//! let mut writer = ContainerWriter::new(header);
//! writer.push_frame(&[(1.0f32, 2.0f32), (3.0, 4.0)])?;
//! writer.push_frame(&[(5.0f32, 6.0f32)])?;
//! let bytes = writer.to_bytes()?;
//!
//! let reader = ContainerReader::from_bytes(bytes, Limits::default())?;
//! assert_eq!(reader.header().count("points"), Some(3));
//! assert_eq!(reader.frame_count(), 2);
//! let second: Vec<(f32, f32)> = reader.read_frame(1)?; // frame 0 stays compressed
//! assert_eq!(second, vec![(5.0, 6.0)]);
//! # Ok::<(), mrvis_storage::StorageError>(())
//! ```

mod header;
pub mod layout;
mod limits;
mod reader;
mod writer;

pub use header::Header;
pub use layout::FrameInfo;
pub use limits::Limits;
pub use reader::ContainerReader;
pub use writer::{ContainerWriter, DEFAULT_ZSTD_LEVEL};
