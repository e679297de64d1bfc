//! MCAP files (ROS 2's default storage; also ROS 1 messages in MCAP), read front to back with
//! the `mcap` crate's streaming (sans-io) reader: schemas give each channel's message type,
//! channels their topic and encoding (`cdr` or `ros1`), and messages are handed over one at a
//! time. Chunks compressed with zstd or lz4 are decompressed by the crate.

use std::io::Read as _;
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader};

use super::cdr::Encoding;
use super::{BagError, Connection, Sink};

/// Streams one MCAP file into `sink`.
///
/// # Errors
/// [`BagError`] when the file cannot be read or is not valid MCAP (a truncated file ends in
/// the middle of a record, or has no footer).
pub fn read(path: &Path, sink: &mut dyn Sink) -> Result<(), BagError> {
    let mut file = super::open_bag_file(path)?;
    let bad = |reason: String| BagError::Corrupt {
        file: path.to_path_buf(),
        reason,
    };
    let mut reader = LinearReader::new();
    let mut schemas: std::collections::BTreeMap<u16, String> = std::collections::BTreeMap::new();
    let mut done: u64 = 0;
    while let Some(event) = reader.next_event() {
        let event = event.map_err(|e| bad(mcap_reason(&e)))?;
        match event {
            LinearReadEvent::ReadRequest(need) => {
                let n = file.read(reader.insert(need)).map_err(|e| BagError::Io {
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
        e => e.to_string(),
    }
}
