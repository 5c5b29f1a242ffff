//! Exact save and restore of the whole state, generator included (feature `serde`).
//!
//! Format: the magic `RLPF` (`RLPS` from a build with the feature `f32`), a
//! format version (u16, little endian), the payload length (u64), an FNV-1a
//! 64 checksum of the payload (u64), then the payload,
//! [postcard](https://docs.rs/postcard) of [`Rlpf`]. A restored optimiser
//! continues bit-identically. Restoring checks the header, the checksum and
//! every invariant of the state, so foreign, truncated, corrupted,
//! wrong-version or wrong-width bytes give [`Error::Decode`] saying which.
//!
//! | bytes | field |
//! |---|---|
//! | 0..4 | magic: `RLPF` for `f64`, `RLPS` for `f32` ([`MAGIC`]) |
//! | 4..6 | format version, u16 LE ([`FORMAT_VERSION`]) |
//! | 6..14 | payload length, u64 LE |
//! | 14..22 | FNV-1a 64 of the payload, u64 LE |
//! | 22.. | payload (postcard) |
//!
//! The version changes with every change of the payload's layout; a build
//! reads its own version and refuses any other by name ("older" or
//! "newer"), never guessing at a layout. The float width is in the magic, not
//! in the version, because the two widths are two layouts of every version:
//! an `f64` build refuses an `f32` checkpoint, and the other way round, by
//! name, before it reads the version. Decoding allocates in proportion to
//! the input: a length that claims more elements than bytes remain is not
//! trusted for preallocation, and the checksum is verified first.
//!
//! # Example
//! ```
//! let mut a = rlpf::Rlpf::new(rlpf::Config::new(&[(0.0, 1.0)]).unwrap().seed(3)).unwrap();
//! let mut t = [0.0];
//! for _ in 0..50 {
//!     a.ask_into(&mut t).unwrap();
//!     a.tell(&t, t[0] * t[0]).unwrap();
//! }
//! let mut b = rlpf::Rlpf::from_bytes(&a.to_bytes()).unwrap();
//! let (mut x, mut y) = ([0.0], [0.0]);
//! a.ask_into(&mut x).unwrap();
//! b.ask_into(&mut y).unwrap();
//! assert_eq!(x, y);
//! ```

use alloc::vec::Vec;

use crate::error::{Error, Result};
use crate::rlpf::Rlpf;

/// The first bytes of every checkpoint of this build: `RLPF` when
/// [`Real`](crate::Real) is `f64`, `RLPS` (single precision) when it is `f32`.
#[cfg(not(feature = "f32"))]
pub const MAGIC: [u8; 4] = *b"RLPF";
/// The first bytes of every checkpoint of this build: `RLPF` when
/// [`Real`](crate::Real) is `f64`, `RLPS` (single precision) when it is `f32`.
#[cfg(feature = "f32")]
pub const MAGIC: [u8; 4] = *b"RLPS";
// The magic of the other float width, refused by name.
#[cfg(not(feature = "f32"))]
const OTHER_WIDTH: ([u8; 4], &str) = (
    *b"RLPS",
    "checkpoint of an f32 build (feature f32); this build's floats are f64",
);
#[cfg(feature = "f32")]
const OTHER_WIDTH: ([u8; 4], &str) = (
    *b"RLPF",
    "checkpoint of an f64 build; this build's floats are f32 (feature f32)",
);
/// The format version written by this build.
pub const FORMAT_VERSION: u16 = 12;
const HEADER: usize = 4 + 2 + 8 + 8;

use crate::hash::fnv1a_bytes as fnv1a;

impl Rlpf {
    /// The whole state as bytes (see the module docs for the format).
    pub fn to_bytes(&self) -> Vec<u8> {
        // Serialising plain data into a Vec cannot fail.
        let payload = postcard::to_allocvec(self).unwrap_or_default();
        let mut out = Vec::with_capacity(HEADER + payload.len());
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv1a(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Restores a state written by [`Rlpf::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let header = bytes.get(..HEADER.min(bytes.len())).unwrap_or(&[]);
        let (len, sum) = check_header(header)?;
        let payload = &bytes[HEADER..];
        if (payload.len() as u64) < len {
            return Err(decode("truncated payload"));
        }
        if (payload.len() as u64) > len {
            return Err(decode("trailing bytes after the payload"));
        }
        decode_payload(payload, sum)
    }

    /// Writes [`Rlpf::to_bytes`] to `path` atomically, see [`write_atomic`].
    #[cfg(feature = "std")]
    #[cfg_attr(docsrs, doc(cfg(feature = "std")))]
    pub fn save<P: AsRef<std::path::Path>>(&self, path: P) -> Result<()> {
        write_atomic(path.as_ref(), &self.to_bytes())
    }

    /// Reads a checkpoint written by [`Rlpf::save`]. Only a regular file is
    /// read (never a device or a pipe, which could block or never end), and
    /// only as far as its header allows: the header is checked first, then
    /// exactly the payload length it states is read, so a foreign or huge
    /// file is refused after 22 bytes.
    #[cfg(feature = "std")]
    #[cfg_attr(docsrs, doc(cfg(feature = "std")))]
    pub fn load<P: AsRef<std::path::Path>>(path: P) -> Result<Self> {
        use std::io::Read;
        let path = path.as_ref();
        let io = |e: std::io::Error| io_error(path, &e);
        // Checked before opening: opening a pipe blocks until it has a writer.
        if !std::fs::metadata(path).map_err(io)?.is_file() {
            return Err(not_a_file(path));
        }
        let file = std::fs::File::open(path).map_err(io)?;
        let size = file.metadata().map_err(io)?;
        if !size.is_file() {
            return Err(not_a_file(path));
        }
        let mut reader = std::io::BufReader::new(file);
        let mut header = Vec::with_capacity(HEADER);
        (&mut reader)
            .take(HEADER as u64)
            .read_to_end(&mut header)
            .map_err(io)?;
        let (len, sum) = check_header(&header)?;
        let available = size.len().saturating_sub(HEADER as u64);
        if available < len {
            return Err(decode("truncated payload"));
        }
        // The file may still change under us: read at most what the header
        // states, then refuse whatever follows.
        let mut payload = Vec::new();
        payload
            .try_reserve_exact(len as usize)
            .map_err(|_| decode("payload length exceeds the memory available"))?;
        (&mut reader)
            .take(len)
            .read_to_end(&mut payload)
            .map_err(io)?;
        if (payload.len() as u64) < len {
            return Err(decode("truncated payload"));
        }
        let mut extra = [0u8; 1];
        if reader.read(&mut extra).map_err(io)? > 0 {
            return Err(decode("trailing bytes after the payload"));
        }
        decode_payload(&payload, sum)
    }
}

fn decode(reason: &'static str) -> Error {
    Error::Decode { reason }
}

/// Checks the magic and the version of a header (`HEADER` bytes, or fewer
/// when the input is shorter) and returns the payload length and checksum.
fn check_header(bytes: &[u8]) -> Result<(u64, u64)> {
    if bytes.len() >= 4 && bytes[..4] == OTHER_WIDTH.0 {
        return Err(decode(OTHER_WIDTH.1));
    }
    if bytes.len() < 4 || bytes[..4] != MAGIC {
        return Err(decode("not an rlpf checkpoint (bad magic)"));
    }
    if bytes.len() < HEADER {
        return Err(decode("truncated header"));
    }
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version != FORMAT_VERSION {
        return Err(decode(if version > FORMAT_VERSION {
            "format version is newer than this build reads"
        } else {
            "unknown older format version"
        }));
    }
    let word = |at: usize| {
        let mut w = [0u8; 8];
        w.copy_from_slice(&bytes[at..at + 8]);
        u64::from_le_bytes(w)
    };
    Ok((word(6), word(14)))
}

/// Verifies the checksum, decodes the state and checks it.
fn decode_payload(payload: &[u8], sum: u64) -> Result<Rlpf> {
    if fnv1a(payload) != sum {
        return Err(decode("checksum mismatch (corrupted bytes)"));
    }
    let (state, rest): (Rlpf, &[u8]) =
        postcard::take_from_bytes(payload).map_err(|_| decode("payload does not decode"))?;
    if !rest.is_empty() {
        return Err(decode("payload has bytes after the state"));
    }
    state.restored()
}

#[cfg(feature = "std")]
fn not_a_file(path: &std::path::Path) -> Error {
    Error::Io {
        kind: crate::error::IoKind::Other,
        reason: alloc::format!("{}: not a regular file", path.display()),
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same
/// folder, flushed to disk, then renamed over `path`. A crash leaves either
/// the old file or the new one, never a partial file. Concurrent writers to
/// one path (threads or processes) each use their own temporary file, and
/// the last rename wins.
#[cfg(feature = "std")]
#[cfg_attr(docsrs, doc(cfg(feature = "std")))]
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    use core::sync::atomic::{AtomicU64, Ordering};
    use std::io::Write;
    static WRITES: AtomicU64 = AtomicU64::new(0);
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    let n = WRITES.fetch_add(1, Ordering::Relaxed);
    name.push(alloc::format!(".tmp{}-{n}", std::process::id()));
    let tmp = path.with_file_name(name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // Persist the rename itself where the platform allows opening folders.
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e: std::io::Error| io_error(path, &e))
}

#[cfg(feature = "std")]
fn io_error(path: &std::path::Path, e: &std::io::Error) -> Error {
    Error::Io {
        kind: e.into(),
        reason: alloc::format!("{}: {e}", path.display()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Config;

    fn trained() -> Rlpf {
        let mut opt = Rlpf::new(Config::new(&[(0.0, 1.0), (-1.0, 1.0)]).unwrap().seed(5)).unwrap();
        let mut t = [0.0; 2];
        for _ in 0..100 {
            opt.ask_into(&mut t).unwrap();
            opt.tell(&t, -(t[0] - 0.3).powi(2) - t[1].powi(2)).unwrap();
        }
        opt
    }

    #[test]
    fn roundtrip_is_exact() {
        let opt = trained();
        assert_eq!(Rlpf::from_bytes(&opt.to_bytes()).unwrap(), opt);
    }

    #[test]
    fn damaged_bytes_say_what_is_wrong() {
        let bytes = trained().to_bytes();
        let reason = |b: &[u8]| match Rlpf::from_bytes(b) {
            Err(Error::Decode { reason }) => reason,
            other => panic!("expected a decode error, got {other:?}"),
        };
        assert!(reason(b"PK\x03\x04 zip").contains("magic"));
        assert!(reason(&bytes[..10]).contains("truncated"));
        assert!(reason(&bytes[..bytes.len() - 1]).contains("truncated"));
        let mut flipped = bytes.clone();
        flipped[HEADER + 7] ^= 0x10;
        assert!(reason(&flipped).contains("checksum"));
        let mut newer = bytes.clone();
        newer[4] = 99;
        assert!(reason(&newer).contains("newer"));
        let mut older = bytes.clone();
        older[4..6].copy_from_slice(&(FORMAT_VERSION - 1).to_le_bytes());
        assert!(reason(&older).contains("older"));
        assert!(reason(b"").contains("magic"));
        // The other float width, whatever follows its magic.
        let mut other = bytes.clone();
        other[..4].copy_from_slice(&OTHER_WIDTH.0);
        let other_width = if cfg!(feature = "f32") {
            "an f64 build"
        } else {
            "an f32 build"
        };
        assert!(reason(&other).contains(other_width));
        assert!(reason(&other[..4]).contains(other_width));
        assert!(reason(&MAGIC).contains("truncated header"));
        assert!(reason(&[bytes.as_slice(), b"x"].concat()).contains("trailing"));
    }

    /// `payload` behind a valid header, as a damaged writer would frame it.
    fn framed(payload: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv1a(payload).to_le_bytes());
        out.extend_from_slice(payload);
        out
    }

    #[test]
    fn a_valid_frame_around_a_bad_payload_is_refused() {
        let bytes = trained().to_bytes();
        let payload = &bytes[HEADER..];
        let reason = |b: &[u8]| match Rlpf::from_bytes(b) {
            Err(Error::Decode { reason }) => reason,
            other => panic!("expected a decode error, got {other:?}"),
        };
        assert!(reason(&framed(&[payload, &[0]].concat())).contains("after the state"));
        assert!(reason(&framed(&payload[..payload.len() / 2])).contains("decode"));
        // A vector length far beyond the input neither allocates it nor decodes.
        assert!(reason(&framed(&[0xff; 12])).contains("decode"));
        // Every single-byte change under a matching checksum: an error or a valid state.
        for at in 0..payload.len() {
            for delta in [1u8, 0x80] {
                let mut p = payload.to_vec();
                p[at] = p[at].wrapping_add(delta);
                if let Ok(state) = Rlpf::from_bytes(&framed(&p)) {
                    assert!(state.check_state().is_ok());
                }
            }
        }
    }

    #[test]
    fn restored_weights_match_their_cdf() {
        let opt = trained();
        assert!(opt.check_state().is_ok());
        let back = Rlpf::from_bytes(&opt.to_bytes()).unwrap();
        for i in 0..back.len() {
            assert_eq!(back.weight(i), opt.weight(i));
        }
    }

    #[cfg(feature = "std")]
    #[test]
    fn save_and_load_a_file() {
        let opt = trained();
        let path =
            std::env::temp_dir().join(alloc::format!("rlpf-unit-{}.ckpt", std::process::id()));
        opt.save(&path).unwrap();
        assert_eq!(Rlpf::load(&path).unwrap(), opt);
        std::fs::remove_file(&path).unwrap();
        assert!(matches!(
            Rlpf::load(&path),
            Err(Error::Io {
                kind: crate::error::IoKind::NotFound,
                ..
            })
        ));
    }
}
