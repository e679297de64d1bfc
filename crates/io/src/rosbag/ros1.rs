//! ROS 1 bag files (format 2.0), read by a small decoder of the format since no kept Rust
//! crate reads them.
//!
//! The file is the line `#ROSBAG V2.0\n` and then records. Each record is a `uint32` header
//! length, the header (fields, each a `uint32` length then `name=value` with a binary value),
//! a `uint32` data length and the data. The header field `op` (one byte) gives the record:
//!
//! | op | record | used |
//! |---|---|---|
//! | 0x03 | bag header (`index_pos`: where the index starts) | to detect a truncated file |
//! | 0x05 | chunk (`compression`: `none`, `lz4` or `bz2`; `size`: uncompressed bytes) | its data holds connection and message records |
//! | 0x07 | connection (`conn`, `topic`; data: a header with `type`, `md5sum`, …) | topic and type |
//! | 0x02 | message data (`conn`, `time`); data: the serialized message | yes |
//! | 0x04, 0x06 | index data, chunk info | skipped |
//!
//! Integers are little-endian. The reader goes through the file once with a buffered reader;
//! one chunk at a time is held in memory (its stated sizes are checked against the bytes left in
//! the file and a 1 GiB limit before anything is allocated). lz4 chunks (the LZ4 frame format)
//! are decompressed with the `lz4` crate, bz2 chunks with the `bzip2` crate.

use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::cdr::Encoding;
use super::{BagError, Connection, Sink};

const MAGIC: &[u8] = b"#ROSBAG V2.0\n";
const MAX_RECORD: u64 = 1 << 30;

struct Input<R> {
    file: PathBuf,
    inner: R,
    pos: u64,
    len: u64,
}

impl<R: Read> Input<R> {
    fn corrupt(&self, reason: String) -> BagError {
        BagError::Corrupt {
            file: self.file.clone(),
            reason,
        }
    }

    /// Reads exactly `buf.len()` bytes; `Ok(false)` at a clean end of file before the first byte.
    fn fill(&mut self, buf: &mut [u8], what: &str, eof_ok: bool) -> Result<bool, BagError> {
        let mut got = 0;
        while got < buf.len() {
            let n = self.inner.read(&mut buf[got..]).map_err(|e| BagError::Io {
                file: self.file.clone(),
                cause: e,
            })?;
            if n == 0 {
                if got == 0 && eof_ok {
                    return Ok(false);
                }
                return Err(self.corrupt(format!(
                    "the file ends at byte {} inside {what} (truncated?)",
                    self.pos + got as u64
                )));
            }
            got += n;
        }
        self.pos += got as u64;
        Ok(true)
    }

    fn u32(&mut self, what: &str, eof_ok: bool) -> Result<Option<u32>, BagError> {
        let mut b = [0u8; 4];
        Ok(self
            .fill(&mut b, what, eof_ok)?
            .then(|| u32::from_le_bytes(b)))
    }

    fn block(&mut self, what: &str) -> Result<Vec<u8>, BagError> {
        let Some(len) = self.u32(what, false)? else {
            return Err(self.corrupt(format!("missing {what}")));
        };
        let len = u64::from(len);
        let left = self.len.saturating_sub(self.pos);
        if len > left || len > MAX_RECORD {
            return Err(self.corrupt(format!(
                "{what} at byte {} claims {len} bytes but only {left} are left (truncated?)",
                self.pos
            )));
        }
        let mut v = vec![0u8; len as usize];
        self.fill(&mut v, what, false)?;
        Ok(v)
    }
}

/// The fields of a record header (or of a connection record's data).
/// A header field: its name and value.
type Field<'a> = (&'a [u8], &'a [u8]);

fn fields(bytes: &[u8]) -> Result<Vec<Field<'_>>, String> {
    let mut out = Vec::new();
    let mut rest = bytes;
    while !rest.is_empty() {
        let Some((len, tail)) = rest.split_first_chunk::<4>() else {
            return Err("a header field's length is cut short".into());
        };
        let len = u32::from_le_bytes(*len) as usize;
        let Some(field) = tail.get(..len) else {
            return Err(format!(
                "a header field claims {len} bytes, {} are left",
                tail.len()
            ));
        };
        let Some(eq) = field.iter().position(|b| *b == b'=') else {
            return Err("a header field has no '='".into());
        };
        out.push((&field[..eq], &field[eq + 1..]));
        rest = &tail[len..];
    }
    Ok(out)
}

fn field<'a>(fs: &[Field<'a>], name: &str) -> Option<&'a [u8]> {
    fs.iter()
        .find(|(n, _)| *n == name.as_bytes())
        .map(|(_, v)| *v)
}

fn le_u32(v: Option<&[u8]>) -> Option<u32> {
    v.and_then(|b| b.try_into().ok()).map(u32::from_le_bytes)
}

fn le_u64(v: Option<&[u8]>) -> Option<u64> {
    v.and_then(|b| b.try_into().ok()).map(u64::from_le_bytes)
}

/// Handles one connection or message record (at the top level or inside a chunk).
fn record(
    file: &Path,
    op: u8,
    fs: &[Field<'_>],
    data: &[u8],
    sink: &mut dyn Sink,
) -> Result<(), BagError> {
    let bad = |reason: String| BagError::Corrupt {
        file: file.to_path_buf(),
        reason,
    };
    match op {
        0x07 => {
            let conn = le_u32(field(fs, "conn"))
                .ok_or_else(|| bad("a connection record has no 4-byte `conn` field".to_string()))?;
            let topic = field(fs, "topic").unwrap_or_default();
            let info = fields(data).map_err(|r| bad(format!("connection {conn}: {r}")))?;
            let msg_type = field(&info, "type").unwrap_or_default();
            sink.connection(Connection {
                id: conn,
                topic: String::from_utf8_lossy(topic).into_owned(),
                msg_type: String::from_utf8_lossy(msg_type).into_owned(),
                encoding: Some(Encoding::Ros1),
                encoding_name: "ros1".to_string(),
            })
        }
        0x02 => {
            let conn = le_u32(field(fs, "conn"))
                .ok_or_else(|| bad("a message record has no 4-byte `conn` field".to_string()))?;
            sink.message(conn, data)
        }
        _ => Ok(()),
    }
}

fn decompress(
    file: &Path,
    compression: &[u8],
    data: &[u8],
    size: u64,
) -> Result<Vec<u8>, BagError> {
    let bad = |reason: String| BagError::Corrupt {
        file: file.to_path_buf(),
        reason,
    };
    if size > MAX_RECORD {
        return Err(bad(format!(
            "a chunk claims {size} uncompressed bytes, over the 1 GiB limit"
        )));
    }
    // The stated size is only a hint for the allocation (a corrupt one must not reserve 1 GiB
    // for a few bytes of data): grow as the data decompresses.
    let mut out = Vec::with_capacity((size as usize).min(data.len().saturating_mul(16)));
    let result = match compression {
        b"none" => return Ok(data.to_vec()),
        b"lz4" => lz4::Decoder::new(data).and_then(|d| d.take(size + 1).read_to_end(&mut out)),
        b"bz2" => bzip2::read::BzDecoder::new(data)
            .take(size + 1)
            .read_to_end(&mut out),
        other => {
            return Err(bad(format!(
                "a chunk uses the compression {:?}; supported: none, lz4, bz2",
                String::from_utf8_lossy(other)
            )));
        }
    };
    let name = String::from_utf8_lossy(compression);
    result.map_err(|e| bad(format!("a {name} chunk cannot be decompressed: {e}")))?;
    if out.len() as u64 != size {
        return Err(bad(format!(
            "a {name} chunk decompresses to {} bytes, its header says {size}",
            out.len()
        )));
    }
    Ok(out)
}

/// Streams one ROS 1 bag into `sink`; progress counts bytes.
///
/// # Errors
/// [`BagError`] when the file cannot be read, is not a version 2.0 bag, or is truncated or
/// corrupt.
pub fn read(path: &Path, sink: &mut dyn Sink) -> Result<(), BagError> {
    let f = super::open_bag_file(path)?;
    let len = f.metadata().map_or(0, |m| m.len());
    let mut input = Input {
        file: path.to_path_buf(),
        inner: BufReader::with_capacity(1 << 16, f),
        pos: 0,
        len,
    };
    let mut magic = [0u8; 13];
    input.fill(&mut magic, "the `#ROSBAG V2.0` line", false)?;
    if magic != MAGIC {
        return Err(input.corrupt(format!(
            "not a ROS 1 bag of format 2.0 (starts with {:?})",
            String::from_utf8_lossy(&magic)
        )));
    }
    let mut index_pos = 0u64;
    loop {
        let start = input.pos;
        let Some(hlen) = input.u32("a record header length", true)? else {
            break;
        };
        let hlen = u64::from(hlen);
        if hlen > input.len.saturating_sub(input.pos) || hlen > MAX_RECORD {
            return Err(input.corrupt(format!(
                "the record at byte {start} claims a {hlen}-byte header, past the end of the file \
                 (truncated?)"
            )));
        }
        let mut header = vec![0u8; hlen as usize];
        input.fill(&mut header, "a record header", false)?;
        let data = input.block("a record's data")?;
        let fs = fields(&header)
            .map_err(|r| input.corrupt(format!("the record at byte {start}: {r}")))?;
        let op = match field(&fs, "op") {
            Some([op]) => *op,
            _ => {
                return Err(input.corrupt(format!(
                    "the record at byte {start} has no one-byte `op` field"
                )));
            }
        };
        match op {
            0x03 => index_pos = le_u64(field(&fs, "index_pos")).unwrap_or(0),
            0x05 => {
                let compression = field(&fs, "compression").unwrap_or(b"none");
                let size = le_u32(field(&fs, "size")).ok_or_else(|| {
                    input.corrupt(format!(
                        "the chunk at byte {start} has no 4-byte `size` field"
                    ))
                })?;
                let body = decompress(path, compression, &data, u64::from(size))?;
                let mut rest = &body[..];
                while !rest.is_empty() {
                    let (h, d, tail) = split_record(rest).ok_or_else(|| {
                        input.corrupt(format!(
                            "the chunk at byte {start} holds a record cut short"
                        ))
                    })?;
                    let fs = fields(h).map_err(|r| {
                        input.corrupt(format!("a record in the chunk at byte {start}: {r}"))
                    })?;
                    if let Some([op]) = field(&fs, "op") {
                        record(path, *op, &fs, d, sink)?;
                    }
                    rest = tail;
                }
            }
            op => record(path, op, &fs, &data, sink)?,
        }
        sink.progress(input.pos);
    }
    if index_pos > input.pos {
        return Err(input.corrupt(format!(
            "the bag header puts the index at byte {index_pos}, but the file ends at byte {} \
             (truncated?)",
            input.pos
        )));
    }
    Ok(())
}

/// Splits `header_len, header, data_len, data` off the front of `b`.
fn split_record(b: &[u8]) -> Option<(&[u8], &[u8], &[u8])> {
    let (hl, rest) = b.split_first_chunk::<4>()?;
    let hl = u32::from_le_bytes(*hl) as usize;
    let h = rest.get(..hl)?;
    let rest = &rest[hl..];
    let (dl, rest) = rest.split_first_chunk::<4>()?;
    let dl = u32::from_le_bytes(*dl) as usize;
    let d = rest.get(..dl)?;
    Some((h, d, &rest[dl..]))
}
