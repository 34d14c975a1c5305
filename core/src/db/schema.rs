//! The SQL schema, its `PRAGMA user_version` migrations, and the read-only probe that decides
//! whether a file may be opened before anything writes to it.

use std::io::Read as _;
use std::path::Path;

use rusqlite::{Connection, OpenFlags};

use super::DbError;
use crate::motion::Category;

/// `PRAGMA application_id` of a Choreo motion database ("CHOR" in ASCII).
pub const APPLICATION_ID: i32 = 0x4348_4f52;

/// Migrations in order: `MIGRATIONS[i]` takes `user_version` from `i` to `i + 1`.
///
/// Never edit a released migration; append a new one.
const MIGRATIONS: &[&str] = &[
    // 1: clips, categories, compact frames and column-wise features.
    "CREATE TABLE categories (
        category_id INTEGER PRIMARY KEY,
        key         TEXT NOT NULL UNIQUE COLLATE NOCASE,
        label       TEXT NOT NULL,
        built_in    INTEGER NOT NULL CHECK (built_in IN (0, 1)),
        sort_order  INTEGER NOT NULL
    ) STRICT;
    CREATE TABLE clips (
        clip_id           INTEGER PRIMARY KEY,
        name              TEXT NOT NULL,
        category_id       INTEGER NOT NULL REFERENCES categories (category_id),
        source            TEXT NOT NULL,
        licence           TEXT NOT NULL,
        notes             TEXT NOT NULL,
        fps               REAL NOT NULL CHECK (fps > 0),
        frame_count       INTEGER NOT NULL CHECK (frame_count > 0),
        bone_lengths_m    BLOB NOT NULL CHECK (length(bone_lengths_m) = 84),
        standing_height_m REAL NOT NULL,
        content_hash      BLOB NOT NULL UNIQUE CHECK (length(content_hash) = 32),
        created_unix_s    INTEGER NOT NULL
    ) STRICT;
    CREATE INDEX clips_by_category ON clips (category_id, name);
    CREATE INDEX clips_by_name ON clips (name);
    CREATE TABLE clip_frames (
        clip_id  INTEGER PRIMARY KEY REFERENCES clips (clip_id) ON DELETE CASCADE,
        encoding INTEGER NOT NULL,
        frames   BLOB NOT NULL
    ) STRICT;
    CREATE TABLE clip_features (
        clip_id INTEGER PRIMARY KEY REFERENCES clips (clip_id) ON DELETE CASCADE,
        dims    INTEGER NOT NULL,
        columns BLOB NOT NULL
    ) STRICT;",
];

/// The schema version this build writes and the newest it reads.
pub const SCHEMA_VERSION: i32 = MIGRATIONS.len() as i32;

/// What the read-only probe found in an existing file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Probe {
    /// `PRAGMA user_version` of the file.
    pub user_version: i32,
}

/// Inspects an existing file without modifying it and decides whether Choreo may open it.
///
/// The header is read with plain file I/O first (magic string), then a read-only SQLite connection
/// (which never writes the database file) reads `application_id`, `user_version` and the schema.
pub fn probe(path: &Path) -> Result<Probe, DbError> {
    let io_error = |io| DbError::Io {
        path: path.to_path_buf(),
        io,
    };
    let mut header = Vec::with_capacity(100);
    std::fs::File::open(path)
        .map_err(io_error)?
        .take(100)
        .read_to_end(&mut header)
        .map_err(io_error)?;
    if header.is_empty() {
        return Err(DbError::NotSqlite {
            path: path.to_path_buf(),
            reason: "the file is empty".to_owned(),
        });
    }
    if header.len() < 100 || !header.starts_with(b"SQLite format 3\0") {
        return Err(DbError::NotSqlite {
            path: path.to_path_buf(),
            reason: "no SQLite header".to_owned(),
        });
    }
    let conn = Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|e| classify(path, e))?;
    let read = || -> rusqlite::Result<(i32, i32, i64)> {
        let application_id = conn.pragma_query_value(None, "application_id", |r| r.get(0))?;
        let user_version = conn.pragma_query_value(None, "user_version", |r| r.get(0))?;
        let tables = conn.query_row("SELECT count(*) FROM sqlite_schema", [], |r| r.get(0))?;
        Ok((application_id, user_version, tables))
    };
    let (application_id, user_version, tables) = read().map_err(|e| classify(path, e))?;
    if application_id != APPLICATION_ID || tables == 0 {
        return Err(DbError::ForeignDatabase {
            path: path.to_path_buf(),
            application_id,
        });
    }
    if user_version > SCHEMA_VERSION {
        return Err(DbError::NewerVersion {
            path: path.to_path_buf(),
            found: user_version,
            supported: SCHEMA_VERSION,
        });
    }
    Ok(Probe { user_version })
}

/// Maps SQLite's "not a database" and "corrupt" codes to the errors that name the file.
pub fn classify(path: &Path, error: rusqlite::Error) -> DbError {
    match error.sqlite_error_code() {
        Some(rusqlite::ErrorCode::NotADatabase) => DbError::NotSqlite {
            path: path.to_path_buf(),
            reason: error.to_string(),
        },
        Some(rusqlite::ErrorCode::DatabaseCorrupt) => DbError::Corrupt {
            path: path.to_path_buf(),
            detail: error.to_string(),
        },
        _ => DbError::Sqlite(error),
    }
}

/// Brings a writable connection's schema from `from_version` to [`SCHEMA_VERSION`], in one
/// transaction, and seeds the built-in categories.
pub fn migrate(conn: &mut Connection, from_version: i32) -> rusqlite::Result<()> {
    let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
    for (index, sql) in MIGRATIONS
        .iter()
        .enumerate()
        .skip(from_version.max(0) as usize)
    {
        tx.execute_batch(sql)?;
        if index == 0 {
            tx.pragma_update(None, "application_id", APPLICATION_ID)?;
            seed_categories(&tx)?;
        }
    }
    tx.pragma_update(None, "user_version", SCHEMA_VERSION)?;
    tx.commit()
}

/// Inserts the built-in categories in display order.
fn seed_categories(conn: &Connection) -> rusqlite::Result<()> {
    let mut insert = conn.prepare(
        "INSERT INTO categories (key, label, built_in, sort_order) VALUES (?1, ?2, 1, ?3)",
    )?;
    for (order, category) in Category::BUILT_IN.iter().enumerate() {
        insert.execute((category.as_str(), category.label(), order as i64))?;
    }
    Ok(())
}
