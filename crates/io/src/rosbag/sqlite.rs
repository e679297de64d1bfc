//! ROS 2's sqlite3 storage (`.db3`): the `topics` table (`id`, `name`, `type`,
//! `serialization_format`) and the `messages` table (`topic_id`, `timestamp`, `data`), read
//! with `rusqlite` (SQLite bundled). The database is opened read-only and the messages are
//! stepped through row by row in storage order (`ORDER BY id`), so memory stays bounded.

use std::path::Path;

use rusqlite::{Connection as Db, OpenFlags};

use super::cdr::Encoding;
use super::{BagError, Connection, Sink};

/// Streams one `.db3` file into `sink`; progress counts messages.
///
/// # Errors
/// [`BagError`] when the file is not a readable rosbag2 database.
pub fn read(path: &Path, sink: &mut dyn Sink) -> Result<(), BagError> {
    drop(super::open_bag_file(path)?);
    let bad = |e: rusqlite::Error| BagError::Corrupt {
        file: path.to_path_buf(),
        reason: format!("not a readable rosbag2 sqlite3 database: {e}"),
    };
    let db = Db::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(bad)?;
    let total: i64 = db
        .query_row("SELECT count(*) FROM messages", [], |r| r.get(0))
        .map_err(bad)?;
    sink.set_total(u64::try_from(total).unwrap_or(0));
    {
        let mut st = db
            .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
            .map_err(bad)?;
        let mut rows = st.query([]).map_err(bad)?;
        while let Some(row) = rows.next().map_err(bad)? {
            let id: i64 = row.get(0).map_err(bad)?;
            let topic: String = row.get(1).map_err(bad)?;
            let msg_type: String = row.get(2).map_err(bad)?;
            let format: String = row.get(3).map_err(bad)?;
            let encoding = match format.as_str() {
                "cdr" => Some(Encoding::Cdr),
                "ros1" => Some(Encoding::Ros1),
                _ => None,
            };
            sink.connection(Connection {
                id: u32::try_from(id).unwrap_or(u32::MAX),
                topic,
                msg_type,
                encoding,
                encoding_name: format,
            })?;
        }
    }
    let mut st = db
        .prepare("SELECT topic_id, data FROM messages ORDER BY id")
        .map_err(bad)?;
    let mut rows = st.query([]).map_err(bad)?;
    let mut done = 0u64;
    while let Some(row) = rows.next().map_err(bad)? {
        let id: i64 = row.get(0).map_err(bad)?;
        let data = row.get_ref(1).map_err(bad)?;
        let bytes = data.as_blob().map_err(|e| bad(e.into()))?;
        sink.message(u32::try_from(id).unwrap_or(u32::MAX), bytes)?;
        done += 1;
        sink.progress(done);
    }
    Ok(())
}
