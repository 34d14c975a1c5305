//! `MotionDb`: opening, reading and editing the motion database.

use std::path::{Path, PathBuf};

use rusqlite::{Connection, OpenFlags, OptionalExtension as _, Row};

use super::codec::{self, FRAMES_ENCODING};
use super::schema::{self, SCHEMA_VERSION};
use super::{DbError, StoredClipError};
use crate::motion::features::FEATURE_DIMS;
use crate::motion::{Category, Clip, ClipMeta};
use crate::skeleton::{JOINT_COUNT, Skeleton};

/// The database's identifier of a clip (SQLite rowid; never reused while the clip exists).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ClipId(pub i64);

impl std::fmt::Display for ClipId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// How a database is opened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OpenMode {
    /// Reads and writes; upgrades an older schema and switches the file to WAL mode.
    ReadWrite,
    /// Reads only (the museum kiosk, listing, export): the file is never modified and every write
    /// fails with [`DbError::ReadOnly`].
    ReadOnly,
}

/// One clip's metadata as listed by [`MotionDb::clips`].
#[derive(Clone, Debug, PartialEq)]
pub struct ClipSummary {
    pub clip_id: ClipId,
    /// Display name, e.g. "05_02".
    pub name: String,
    pub category: Category,
    /// Where the motion came from (file, capture session).
    pub source: String,
    /// Terms of use, as stated by the data's provider.
    pub licence: String,
    /// What import did to the data, one line per step.
    pub notes: String,
    /// Frames per second.
    pub fps: f32,
    pub frame_count: u32,
    /// Estimated standing height of the dancer, metres.
    pub standing_height_m: f32,
    /// BLAKE3 over the stored motion (see [`codec::content_hash`]).
    pub content_hash: [u8; 32],
    /// When the clip was imported, seconds since the Unix epoch.
    pub created_unix_s: i64,
}

impl ClipSummary {
    /// Duration in seconds: frames × frame time.
    pub fn duration_s(&self) -> f32 {
        self.frame_count as f32 / self.fps
    }

    /// The content hash as lowercase hex.
    pub fn content_hash_hex(&self) -> String {
        self.content_hash
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}

/// A category with the number of clips in it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CategorySummary {
    pub category: Category,
    pub clip_count: u32,
}

/// One clip's per-frame search features, dimension-major.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredFeatures {
    pub clip_id: ClipId,
    pub category: Category,
    pub frame_count: u32,
    /// Frames per second.
    pub fps: f32,
    /// `columns[dim * frame_count + frame]`, `FEATURE_DIMS` dimensions in
    /// [`crate::motion::features::PostureFeatures::to_array`] order.
    pub columns: Vec<f32>,
}

impl StoredFeatures {
    /// The values of one feature dimension over all frames.
    pub fn column(&self, dim: usize) -> &[f32] {
        let frames = self.frame_count as usize;
        &self.columns[dim * frames..(dim + 1) * frames]
    }
}

/// Totals for a session summary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DbStats {
    pub clip_count: u32,
    /// Frames over all clips.
    pub frame_count: u64,
    /// Duration over all clips, seconds.
    pub duration_s: f64,
    /// Size of the database file (without a WAL file), bytes.
    pub file_bytes: u64,
}

/// What [`MotionDb::check`] found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CheckReport {
    pub clips_checked: u32,
    pub frames_checked: u64,
    /// One line per problem; empty when the database is sound.
    pub problems: Vec<String>,
}

impl CheckReport {
    /// Whether no problem was found.
    pub fn is_ok(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Where a test can make an import fail between its inserts.
#[cfg(test)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailPoint {
    AfterClipRow,
    AfterFrames,
    BeforeCommit,
}

/// A test's reaction to reaching a fail point.
#[cfg(test)]
pub type FailHook = Box<dyn FnMut(FailPoint) -> Result<(), DbError>>;

/// The motion database: clips with metadata, compact frames and column-wise search features.
pub struct MotionDb {
    pub(super) conn: Connection,
    path: PathBuf,
    mode: OpenMode,
    /// Fixed import time for reproducible builds (`None`: the clock).
    pub(super) fixed_created_unix_s: Option<i64>,
    #[cfg(test)]
    pub(super) fail_hook: Option<FailHook>,
}

impl std::fmt::Debug for MotionDb {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MotionDb")
            .field("path", &self.path)
            .field("mode", &self.mode)
            .finish_non_exhaustive()
    }
}

const SUMMARY_COLUMNS: &str = "c.clip_id, c.name, k.key, k.built_in, c.source, c.licence, c.notes, \
     c.fps, c.frame_count, c.standing_height_m, c.content_hash, c.created_unix_s";

impl MotionDb {
    /// Creates a new, empty database at `path`; fails if anything exists there.
    pub fn create(path: &Path) -> Result<Self, DbError> {
        std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|source| match source.kind() {
                std::io::ErrorKind::AlreadyExists => DbError::AlreadyExists {
                    path: path.to_path_buf(),
                },
                _ => DbError::Io {
                    path: path.to_path_buf(),
                    io: source,
                },
            })?;
        let result = Self::open_writable(path, 0);
        if result.is_err() {
            // Only our own empty file can be here; leave no half-made database behind.
            std::fs::remove_file(path).ok();
        }
        result
    }

    /// Opens an existing database. Files that are not Choreo databases, are damaged, or come from a
    /// newer version are refused before anything writes to them.
    pub fn open(path: &Path, mode: OpenMode) -> Result<Self, DbError> {
        let probe = schema::probe(path)?;
        match mode {
            OpenMode::ReadWrite => Self::open_writable(path, probe.user_version),
            OpenMode::ReadOnly => {
                if probe.user_version < SCHEMA_VERSION {
                    return Err(DbError::NeedsUpgrade {
                        path: path.to_path_buf(),
                        found: probe.user_version,
                        supported: SCHEMA_VERSION,
                    });
                }
                let conn = Connection::open_with_flags(
                    path,
                    OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
                )
                .map_err(|e| schema::classify(path, e))?;
                // Wait for a writer's commit rather than failing (rollback-journal files lock).
                conn.busy_timeout(std::time::Duration::from_secs(5))?;
                conn.pragma_update(None, "query_only", true)?;
                Ok(Self::from_connection(conn, path, mode))
            }
        }
    }

    /// Opens `path` read-write, creating the database if the file does not exist.
    pub fn open_or_create(path: &Path) -> Result<Self, DbError> {
        if path.exists() {
            Self::open(path, OpenMode::ReadWrite)
        } else {
            Self::create(path)
        }
    }

    fn open_writable(path: &Path, user_version: i32) -> Result<Self, DbError> {
        let mut conn = Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(|e| schema::classify(path, e))?;
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        let journal_mode: String = conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
        debug_assert_eq!(journal_mode, "wal", "bundled SQLite supports WAL");
        // With WAL, NORMAL keeps every commit atomic; only the last commits before a power cut may
        // be lost, never half of one.
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.pragma_update(None, "foreign_keys", true)?;
        if user_version < SCHEMA_VERSION {
            schema::migrate(&mut conn, user_version).map_err(|e| schema::classify(path, e))?;
        }
        Ok(Self::from_connection(conn, path, OpenMode::ReadWrite))
    }

    fn from_connection(conn: Connection, path: &Path, mode: OpenMode) -> Self {
        Self {
            conn,
            path: path.to_path_buf(),
            mode,
            fixed_created_unix_s: None,
            #[cfg(test)]
            fail_hook: None,
        }
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How the database was opened.
    pub fn mode(&self) -> OpenMode {
        self.mode
    }

    /// Stamps clips imported from now on with this time instead of the clock (reproducible
    /// builds such as the sample database).
    pub fn set_fixed_created_time(&mut self, created_unix_s: Option<i64>) {
        self.fixed_created_unix_s = created_unix_s;
    }

    pub(super) fn require_writable(&self, action: &'static str) -> Result<(), DbError> {
        match self.mode {
            OpenMode::ReadWrite => Ok(()),
            OpenMode::ReadOnly => Err(DbError::ReadOnly {
                path: self.path.clone(),
                action,
            }),
        }
    }

    /// All clips, sorted by category (display order) then name then id.
    pub fn clips(&self) -> Result<Vec<ClipSummary>, DbError> {
        let mut stmt = self.conn.prepare(&format!(
            "SELECT {SUMMARY_COLUMNS} FROM clips c JOIN categories k USING (category_id)
             ORDER BY k.sort_order, k.label, c.name, c.clip_id"
        ))?;
        let rows = stmt.query_map([], read_summary)?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// One clip's metadata.
    pub fn clip_summary(&self, clip_id: ClipId) -> Result<ClipSummary, DbError> {
        self.conn
            .query_row(
                &format!(
                    "SELECT {SUMMARY_COLUMNS} FROM clips c JOIN categories k USING (category_id)
                     WHERE c.clip_id = ?1"
                ),
                [clip_id.0],
                read_summary,
            )
            .optional()?
            .ok_or(DbError::NoSuchClip(clip_id))
    }

    /// The clip a user means by `name_or_id`: an id (`12` or `#12`) if such a clip exists, else the
    /// one clip with that exact name, else the one whose name matches ignoring case.
    pub fn find_clip(&self, name_or_id: &str) -> Result<ClipSummary, DbError> {
        let text = name_or_id.trim();
        if let Ok(id) = text.trim_start_matches('#').parse::<i64>()
            && let Ok(summary) = self.clip_summary(ClipId(id))
        {
            return Ok(summary);
        }
        for query in [
            "SELECT clip_id FROM clips WHERE name = ?1 ORDER BY clip_id",
            "SELECT clip_id FROM clips WHERE name = ?1 COLLATE NOCASE ORDER BY clip_id",
        ] {
            let mut stmt = self.conn.prepare(query)?;
            let clip_ids = stmt
                .query_map([text], |r| r.get(0).map(ClipId))?
                .collect::<Result<Vec<_>, _>>()?;
            match clip_ids.as_slice() {
                [] => {}
                [clip_id] => return self.clip_summary(*clip_id),
                _ => {
                    return Err(DbError::AmbiguousName {
                        name: text.to_owned(),
                        clip_ids,
                    });
                }
            }
        }
        Err(DbError::NoClipNamed(text.to_owned()))
    }

    /// Loads a clip with its metadata and decoded frames.
    pub fn load_clip(&self, clip_id: ClipId) -> Result<Clip, DbError> {
        let summary = self.clip_summary(clip_id)?;
        let (bone_blob, encoding, frames): (Vec<u8>, i64, Vec<u8>) = self
            .conn
            .query_row(
                "SELECT c.bone_lengths_m, f.encoding, f.frames
                 FROM clips c JOIN clip_frames f USING (clip_id) WHERE clip_id = ?1",
                [clip_id.0],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .optional()?
            .ok_or(DbError::NoSuchClip(clip_id))?;
        let bad = |source: StoredClipError| DbError::BadStoredClip { clip_id, source };
        if encoding != FRAMES_ENCODING {
            return Err(bad(StoredClipError::UnknownEncoding(encoding)));
        }
        let skeleton = decode_skeleton(&bone_blob).map_err(|e| bad(e.into()))?;
        let meta = ClipMeta {
            name: summary.name,
            category: summary.category,
            source: summary.source,
            licence: summary.licence,
            notes: summary.notes,
        };
        codec::decode_clip(
            meta,
            summary.fps,
            skeleton,
            &frames,
            summary.frame_count as usize,
        )
        .map_err(bad)
    }

    /// Deletes a clip with its frames and features.
    pub fn delete_clip(&mut self, clip_id: ClipId) -> Result<(), DbError> {
        self.require_writable("delete clips")?;
        let tx = self.conn.transaction()?;
        if tx.execute("DELETE FROM clips WHERE clip_id = ?1", [clip_id.0])? == 0 {
            return Err(DbError::NoSuchClip(clip_id));
        }
        prune_user_categories(&tx)?;
        tx.commit()?;
        Ok(())
    }

    /// Moves a clip to another category (a new user category is created as needed).
    pub fn set_category(&mut self, clip_id: ClipId, category: &Category) -> Result<(), DbError> {
        self.require_writable("change categories")?;
        let tx = self.conn.transaction()?;
        let category_id = category_id(&tx, category)?;
        if tx.execute(
            "UPDATE clips SET category_id = ?1 WHERE clip_id = ?2",
            [category_id, clip_id.0],
        )? == 0
        {
            return Err(DbError::NoSuchClip(clip_id));
        }
        prune_user_categories(&tx)?;
        tx.commit()?;
        Ok(())
    }

    /// The built-in categories and the user categories in use, in display order, with clip counts.
    pub fn categories(&self) -> Result<Vec<CategorySummary>, DbError> {
        let mut stmt = self.conn.prepare(
            "SELECT k.key, k.built_in, count(c.clip_id) FROM categories k
             LEFT JOIN clips c USING (category_id)
             GROUP BY k.category_id ORDER BY k.sort_order, k.label",
        )?;
        let rows = stmt.query_map([], |r| {
            Ok(CategorySummary {
                category: parse_category(r.get(0)?, r.get(1)?),
                clip_count: r.get(2)?,
            })
        })?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// Per-frame search features of every clip, in [`MotionDb::clips`] order, read straight from
    /// the column blobs (no clip is decoded).
    pub fn feature_columns(&self) -> Result<Vec<StoredFeatures>, DbError> {
        self.read_features("", [])
    }

    /// Per-frame search features of one clip.
    pub fn clip_features(&self, clip_id: ClipId) -> Result<StoredFeatures, DbError> {
        self.read_features("WHERE c.clip_id = ?1", [clip_id.0])?
            .pop()
            .ok_or(DbError::NoSuchClip(clip_id))
    }

    fn read_features<P: rusqlite::Params>(
        &self,
        filter: &str,
        params: P,
    ) -> Result<Vec<StoredFeatures>, DbError> {
        let mut stmt = self.conn.prepare(&format!(
            "SELECT c.clip_id, k.key, k.built_in, c.frame_count, c.fps, f.dims, f.columns
             FROM clips c JOIN categories k USING (category_id) JOIN clip_features f USING (clip_id)
             {filter} ORDER BY k.sort_order, k.label, c.name, c.clip_id"
        ))?;
        let mut rows = stmt.query(params)?;
        let mut out = Vec::new();
        while let Some(row) = rows.next()? {
            let clip_id = ClipId(row.get(0)?);
            let frame_count: u32 = row.get(3)?;
            let dims: i64 = row.get(5)?;
            let bad = |source: StoredClipError| DbError::BadStoredClip { clip_id, source };
            if dims != FEATURE_DIMS as i64 {
                return Err(bad(StoredClipError::FeatureDims(dims)));
            }
            let blob = row.get_ref(6)?.as_blob()?;
            let columns = codec::bytes_to_f32s(blob, FEATURE_DIMS * frame_count as usize)
                .map_err(|e| bad(e.into()))?;
            out.push(StoredFeatures {
                clip_id,
                category: parse_category(row.get(1)?, row.get(2)?),
                frame_count,
                fps: row.get(4)?,
                columns,
            });
        }
        Ok(out)
    }

    /// Totals for a session summary.
    pub fn stats(&self) -> Result<DbStats, DbError> {
        let (clip_count, frame_count, duration_s): (u32, i64, f64) = self.conn.query_row(
            "SELECT count(*), coalesce(sum(frame_count), 0), coalesce(sum(frame_count / fps), 0.0)
             FROM clips",
            [],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
        )?;
        let file_bytes = std::fs::metadata(&self.path)
            .map_err(|io| DbError::Io {
                path: self.path.clone(),
                io,
            })?
            .len();
        Ok(DbStats {
            clip_count,
            frame_count: frame_count.max(0) as u64,
            duration_s,
            file_bytes,
        })
    }

    /// Makes the file compact and self-contained for shipping (the sample database): checkpoints the
    /// WAL, switches to rollback-journal mode so read-only readers need no side files, VACUUMs and
    /// closes. Opening it read-write later switches it back to WAL.
    pub fn finish_for_distribution(self) -> Result<(), DbError> {
        self.require_writable("compact the database")?;
        self.conn
            .query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()))?;
        let journal_mode: String =
            self.conn
                .query_row("PRAGMA journal_mode = DELETE", [], |r| r.get(0))?;
        debug_assert_eq!(journal_mode, "delete", "no other connection holds the file");
        self.conn.execute_batch("VACUUM")?;
        self.conn
            .close()
            .map_err(|(_, error)| DbError::Sqlite(error))
    }

    /// Writes a consistent copy of the whole database to `dest`, which must not exist (seeding a
    /// user's library from the bundled sample). The copy is made beside `dest`, synced and renamed
    /// into place, so `dest` is either absent or complete, even after a crash.
    pub fn copy_to(&self, dest: &Path) -> Result<(), DbError> {
        if dest.exists() {
            return Err(DbError::AlreadyExists {
                path: dest.to_path_buf(),
            });
        }
        let io_error = |path: &Path| {
            let path = path.to_path_buf();
            move |io| DbError::Io { path, io }
        };
        let mut partial = dest.as_os_str().to_owned();
        partial.push(format!(".partial-{}", std::process::id()));
        let partial = PathBuf::from(partial);
        std::fs::remove_file(&partial).ok();
        let result = (|| {
            // SQLite's online backup copies page by page and restarts if a writer elsewhere
            // changes the source, so the copy is one consistent state.
            self.conn
                .backup(rusqlite::MAIN_DB, &partial, rusqlite::backup::NO_PROGRESS)?;
            std::fs::File::open(&partial)
                .and_then(|file| file.sync_all())
                .map_err(io_error(&partial))?;
            std::fs::rename(&partial, dest).map_err(io_error(dest))
        })();
        if result.is_err() {
            std::fs::remove_file(&partial).ok();
        }
        result
    }

    /// Checks the whole database: SQLite's integrity and foreign-key checks, then every clip's
    /// blobs (sizes, decodable frames), content hash and features against its frames.
    pub fn check(&self) -> Result<CheckReport, DbError> {
        let mut report = CheckReport::default();
        let mut stmt = self.conn.prepare("PRAGMA integrity_check")?;
        for line in stmt.query_map([], |r| r.get::<_, String>(0))? {
            let line = line?;
            if line != "ok" {
                report.problems.push(format!("integrity: {line}"));
            }
        }
        let mut stmt = self.conn.prepare("PRAGMA foreign_key_check")?;
        let mut rows = stmt.query([])?;
        while let Some(row) = rows.next()? {
            let table: String = row.get(0)?;
            let rowid: Option<i64> = row.get(1)?;
            let parent: String = row.get(2)?;
            report.problems.push(format!(
                "foreign key: {table} row {} points to a missing {parent} row",
                rowid.map_or_else(|| "?".to_owned(), |r| r.to_string())
            ));
        }
        for (table, column) in [("clip_frames", "frames"), ("clip_features", "columns")] {
            let mut stmt = self.conn.prepare(&format!(
                "SELECT clip_id FROM clips WHERE clip_id NOT IN (SELECT clip_id FROM {table})"
            ))?;
            for clip_id in stmt.query_map([], |r| r.get::<_, i64>(0))? {
                report
                    .problems
                    .push(format!("clip {}: no {column} row in {table}", clip_id?));
            }
        }
        let mut stmt = self.conn.prepare(
            "SELECT c.clip_id, c.fps, c.frame_count, c.bone_lengths_m, c.content_hash, f.frames,
                 c.standing_height_m
             FROM clips c JOIN clip_frames f USING (clip_id) ORDER BY c.clip_id",
        )?;
        let mut rows = stmt.query([])?;
        while let Some(row) = rows.next()? {
            let clip_id = ClipId(row.get(0)?);
            let fps: f32 = row.get(1)?;
            let frame_count: u32 = row.get(2)?;
            let bones = row.get_ref(3)?.as_blob()?;
            let stored_hash = row.get_ref(4)?.as_blob()?;
            let frames = row.get_ref(5)?.as_blob()?;
            report.clips_checked += 1;
            report.frames_checked += u64::from(frame_count);
            let bone_lengths = codec::bytes_to_f32s(bones, JOINT_COUNT).unwrap_or_default();
            let hash = codec::content_hash(fps, &bone_lengths, frame_count as usize, frames);
            if stored_hash != hash {
                report.problems.push(format!(
                    "clip {clip_id}: content hash does not match its frames"
                ));
            }
            let height_m: f32 = row.get(6)?;
            if let Ok(skeleton) = decode_skeleton(bones) {
                let expected_m = skeleton.standing_height_m();
                if (expected_m - height_m).abs() > 1e-4 {
                    report.problems.push(format!(
                        "clip {clip_id}: standing height {height_m} m does not match its bone \
                         lengths ({expected_m} m)"
                    ));
                }
            }
            if let Err(problem) = self.check_clip_features(clip_id) {
                report.problems.push(format!("clip {clip_id}: {problem}"));
            }
        }
        Ok(report)
    }

    /// Decodes one clip and compares its stored features with features recomputed from it.
    fn check_clip_features(&self, clip_id: ClipId) -> Result<(), DbError> {
        let clip = self.load_clip(clip_id)?;
        let stored = self.clip_features(clip_id)?;
        let recomputed = codec::feature_columns(&clip);
        let worst = stored
            .columns
            .iter()
            .zip(&recomputed)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0_f32, f32::max);
        if worst > FEATURE_TOLERANCE {
            return Err(DbError::BadStoredClip {
                clip_id,
                source: StoredClipError::FeaturesDiffer { worst },
            });
        }
        Ok(())
    }
}

/// Largest difference between stored and recomputed features that `check` accepts (both come from
/// the same decoded frames, so only float evaluation order can differ).
pub const FEATURE_TOLERANCE: f32 = 1e-5;

fn read_summary(r: &Row<'_>) -> rusqlite::Result<ClipSummary> {
    let hash_blob: Vec<u8> = r.get(10)?;
    let mut content_hash = [0; 32];
    if hash_blob.len() == 32 {
        content_hash.copy_from_slice(&hash_blob);
    }
    Ok(ClipSummary {
        clip_id: ClipId(r.get(0)?),
        name: r.get(1)?,
        category: parse_category(r.get(2)?, r.get(3)?),
        source: r.get(4)?,
        licence: r.get(5)?,
        notes: r.get(6)?,
        fps: r.get(7)?,
        frame_count: r.get(8)?,
        standing_height_m: r.get(9)?,
        content_hash,
        created_unix_s: r.get(11)?,
    })
}

/// The category a `categories` row describes; user keys are taken as written, not parsed.
fn parse_category(key: String, built_in: bool) -> Category {
    if built_in {
        Category::parse(&key)
    } else {
        Category::User(key)
    }
}

/// The row id of a category, inserting a user category that is not there yet.
pub(super) fn category_id(conn: &Connection, category: &Category) -> rusqlite::Result<i64> {
    let key = category.as_str().trim();
    if let Some(id) = conn
        .query_row(
            "SELECT category_id FROM categories WHERE key = ?1 COLLATE NOCASE",
            [key],
            |r| r.get(0),
        )
        .optional()?
    {
        return Ok(id);
    }
    // User categories sort after the built-in ones, alphabetically by label.
    conn.execute(
        "INSERT INTO categories (key, label, built_in, sort_order) VALUES (?1, ?1, 0, 1000)",
        [key],
    )?;
    Ok(conn.last_insert_rowid())
}

/// Removes user categories that no clip uses any more.
fn prune_user_categories(conn: &Connection) -> rusqlite::Result<()> {
    conn.execute(
        "DELETE FROM categories WHERE built_in = 0
         AND category_id NOT IN (SELECT category_id FROM clips)",
        [],
    )?;
    Ok(())
}

fn decode_skeleton(blob: &[u8]) -> Result<Skeleton, codec::CodecError> {
    let lengths = codec::bytes_to_f32s(blob, JOINT_COUNT)?;
    let mut bone_lengths_m = [0.0; JOINT_COUNT];
    bone_lengths_m.copy_from_slice(&lengths);
    Ok(Skeleton::from_bone_lengths(bone_lengths_m))
}
