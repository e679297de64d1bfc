//! MCAP files (ROS 2's default storage; also ROS 1 messages in MCAP), read front to back with
//! the `mcap` crate's streaming (sans-io) reader: schemas give each channel's message type,
//! channels their topic and encoding (`cdr` or `ros1`), and messages are handed over one at a
//! time. Chunks compressed with zstd or lz4 are decompressed by the crate.

use std::io::Read as _;
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::cdr::Encoding;
use super::{BagError, Connection, Sink};

/// Streams one MCAP file into `sink`.
///
/// # Errors
/// [`BagError`] when the file cannot be read or is not valid MCAP (a truncated file ends in
/// the middle of a record, or has no footer).
///
/// Chunk CRCs are checked; a record longer than the file is refused before it is allocated.
pub fn read(path: &Path, sink: &mut dyn Sink) -> Result<(), BagError> {
    let mut file = super::open_bag_file(path)?;
    let bad = |reason: String| BagError::Corrupt {
        file: path.to_path_buf(),
        reason,
    };
    let len = file.metadata().map_or(0, |m| m.len());
    // A record is never longer than the file (nor than 1 GiB): a corrupt length is refused
    // before it is allocated.
    let limit = usize::try_from(len.min(1 << 30)).unwrap_or(1 << 30);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(limit),
    );
    let mut schemas: std::collections::BTreeMap<u16, String> = std::collections::BTreeMap::new();
    let mut done: u64 = 0;
    while let Some(event) = reader.next_event() {
        let event = event.map_err(|e| bad(mcap_reason(&e)))?;
        match event {
            LinearReadEvent::ReadRequest(need) => {
                // Never ask for more than the file still holds (a corrupt length would otherwise
                // allocate it); at the end, a read of 0 bytes tells the reader the file ended.
                let left = usize::try_from(len.saturating_sub(done)).unwrap_or(usize::MAX);
                let n = file
                    .read(reader.insert(need.min(left).max(1)))
                    .map_err(|e| BagError::Io {
                        file: path.to_path_buf(),
                        cause: e,
                    })?;
                reader.notify_read(n);
                done += n as u64;
                sink.progress(done);
            }
            LinearReadEvent::Record { data, opcode } => {
                let record = mcap::parse_record(opcode, data).map_err(|e| bad(e.to_string()))?;
                match record {
                    Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    Record::Channel(ch) => {
                        let encoding = match ch.message_encoding.as_str() {
                            "cdr" => Some(Encoding::Cdr),
                            "ros1" => Some(Encoding::Ros1),
                            _ => None,
                        };
                        let msg_type = schemas.get(&ch.schema_id).cloned().unwrap_or_default();
                        sink.connection(Connection {
                            id: u32::from(ch.id),
                            topic: ch.topic,
                            msg_type,
                            encoding,
                            encoding_name: ch.message_encoding,
                        })?;
                    }
                    Record::Message { header, data } => {
                        sink.message(u32::from(header.channel_id), &data)?;
                    }
                    _ => {}
                }
            }
        }
    }
    Ok(())
}

fn mcap_reason(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::UnexpectedEof => {
            "the file ends in the middle of a record (truncated?)".to_string()
        }
        mcap::McapError::BadMagic => "not an MCAP file (expected it to begin with the MCAP \
                                      magic bytes 0x89 \"MCAP0\\r\\n\")"
            .to_string(),
        e => e.to_string(),
    }
}
