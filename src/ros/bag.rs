//! rosbag2 recordings, read without ROS: an MCAP file, a sqlite3 `.db3`
//! file, or a bag folder (its `metadata.yaml` names the storage and files).
//! Messages must be CDR (`serialization_format: cdr`), as rosbag2 records.
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// One topic of a bag: its name, message type and message count.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Topic {
    /// Its name, e.g. `/camera/depth/image_raw`.
    pub name: String,
    /// `sensor_msgs/msg/Image` and the like.
    pub kind: String,
    /// Messages on it.
    pub count: u64,
}

/// An open bag (read-only).
pub struct Bag {
    path: PathBuf,
    files: Vec<Storage>,
    topics: Vec<Topic>,
}

/// What [`Bag::read`] calls: topic, log time (ns), CDR bytes.
type EachMessage<'f> = dyn FnMut(&str, u64, &[u8]) -> Result<()> + 'f;

enum Storage {
    Mcap { path: PathBuf, map: memmap2::Mmap },
    Sqlite { path: PathBuf, db: rusqlite::Connection },
}

/// Whether `path` names a bag: a `.mcap` or `.db3` file, or a folder with
/// a `metadata.yaml`.
pub fn is_bag(path: &Path) -> bool {
    matches!(crate::io::extension_of(path).as_str(), "mcap" | "db3") || path.join("metadata.yaml").is_file()
}

impl Bag {
    /// Opens a bag folder (metadata.yaml), a bare `.mcap` or a bare `.db3`.
    pub fn open(path: &Path) -> Result<Bag> {
        let files =
            if path.is_dir() { folder_files(path)? } else { vec![open_file(path, &crate::io::extension_of(path))?] };
        let mut topics: Vec<Topic> = vec![];
        for file in &files {
            for t in file.topics()? {
                match topics.iter_mut().find(|have| have.name == t.name) {
                    Some(have) if have.kind != t.kind => {
                        return Err(Error::format(
                            path.display().to_string(),
                            format!("topic {} has two types: {} and {}", t.name, have.kind, t.kind),
                        ))
                    }
                    Some(have) => have.count += t.count,
                    None => topics.push(t),
                }
            }
        }
        topics.sort_by(|a, b| a.name.cmp(&b.name));
        Ok(Bag { path: path.to_path_buf(), files, topics })
    }

    /// The path it was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Every topic, by name.
    pub fn topics(&self) -> &[Topic] {
        &self.topics
    }

    /// The topic named `name`.
    pub fn topic(&self, name: &str) -> Option<&Topic> {
        self.topics.iter().find(|t| t.name == name)
    }

    /// Calls `each(topic, log_time_ns, cdr_bytes)` for every message on
    /// `topics`, file by file in the order recorded (a `.db3` by time stamp).
    pub fn read(&self, topics: &[&str], mut each: impl FnMut(&str, u64, &[u8]) -> Result<()>) -> Result<()> {
        for file in &self.files {
            file.read(topics, &mut each)?;
        }
        Ok(())
    }
}

fn bad(path: &Path, message: impl Into<String>) -> Error {
    Error::format(path.display().to_string(), message)
}

fn open_file(path: &Path, kind: &str) -> Result<Storage> {
    match kind {
        "mcap" => {
            let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
            // SAFETY: what it buys: an MCAP reader takes one byte slice, and
            // a recording can be many gigabytes: mapped, only the pages read
            // are loaded, where reading the file would hold all of it. Why it
            // is sound: the map is read-only and lives in this Storage, which
            // borrows no other memory; the one hazard, another process
            // truncating the file while it is mapped, is outside what a
            // reader of a finished recording guards against (documented in
            // docs/ros.md).
            let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
            if !map.starts_with(mcap::MAGIC) {
                return Err(bad(path, "not an MCAP file (no MCAP magic at its start)"));
            }
            Ok(Storage::Mcap { path: path.to_path_buf(), map })
        }
        "db3" => {
            if !path.is_file() {
                return Err(Error::io(path, std::io::Error::new(std::io::ErrorKind::NotFound, "no such file")));
            }
            let flags = rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY | rusqlite::OpenFlags::SQLITE_OPEN_NO_MUTEX;
            let db =
                rusqlite::Connection::open_with_flags(path, flags).map_err(|e| bad(path, format!("sqlite3: {e}")))?;
            Ok(Storage::Sqlite { path: path.to_path_buf(), db })
        }
        other => Err(bad(path, format!("unknown bag storage {other:?}: expected .mcap or .db3"))),
    }
}

/// The files of a bag folder, from its `metadata.yaml`.
fn folder_files(dir: &Path) -> Result<Vec<Storage>> {
    let meta = dir.join("metadata.yaml");
    let text = std::fs::read_to_string(&meta).map_err(|e| Error::io(&meta, e))?;
    let docs = yaml_rust2::YamlLoader::load_from_str(&text).map_err(|e| bad(&meta, format!("YAML: {e}")))?;
    let info = &docs.first().ok_or_else(|| bad(&meta, "empty"))?["rosbag2_bagfile_information"];
    if info.is_badvalue() {
        return Err(bad(&meta, "no rosbag2_bagfile_information: not a rosbag2 metadata file"));
    }
    if let Some(mode) = info["compression_mode"].as_str().filter(|m| !m.is_empty() && *m != "NONE") {
        if mode != "MESSAGE" {
            return Err(bad(
                &meta,
                format!(
                    "compression_mode {mode}: file-compressed bags are not read; decompress them (ros2 bag convert)"
                ),
            ));
        }
    }
    let storage = info["storage_identifier"].as_str().ok_or_else(|| bad(&meta, "no storage_identifier"))?;
    let kind = match storage {
        "mcap" => "mcap",
        "sqlite3" => "db3",
        other => return Err(bad(&meta, format!("storage_identifier {other:?}: expected mcap or sqlite3"))),
    };
    let paths = info["relative_file_paths"].as_vec().ok_or_else(|| bad(&meta, "no relative_file_paths"))?;
    if paths.is_empty() {
        return Err(bad(&meta, "relative_file_paths is empty"));
    }
    paths
        .iter()
        .map(|p| {
            let rel = p.as_str().ok_or_else(|| bad(&meta, "a relative_file_paths entry is not a string"))?;
            open_file(&dir.join(rel), kind)
        })
        .collect()
}

impl Storage {
    fn topics(&self) -> Result<Vec<Topic>> {
        match self {
            Storage::Mcap { path, map } => mcap_topics(path, map),
            Storage::Sqlite { path, db } => sqlite_topics(path, db),
        }
    }

    fn read(&self, topics: &[&str], each: &mut EachMessage) -> Result<()> {
        match self {
            Storage::Mcap { path, map } => {
                for message in mcap::MessageStream::new(map).map_err(|e| bad(path, format!("MCAP: {e}")))? {
                    let m = message.map_err(|e| bad(path, format!("MCAP: {e}")))?;
                    if topics.contains(&m.channel.topic.as_str()) {
                        if m.channel.message_encoding != "cdr" {
                            return Err(bad(
                                path,
                                format!(
                                    "{}: message encoding {:?}, not cdr",
                                    m.channel.topic, m.channel.message_encoding
                                ),
                            ));
                        }
                        each(&m.channel.topic, m.log_time, &m.data)?;
                    }
                }
                Ok(())
            }
            Storage::Sqlite { path, db } => {
                let marks = vec!["?"; topics.len()].join(",");
                let sql = format!(
                    "SELECT t.name, m.timestamp, m.data FROM messages m JOIN topics t ON m.topic_id = t.id \
                     WHERE t.name IN ({marks}) ORDER BY m.timestamp, m.id"
                );
                let sql_err = |e: rusqlite::Error| bad(path, format!("sqlite3: {e}"));
                let mut query = db.prepare(&sql).map_err(sql_err)?;
                let mut rows = query.query(rusqlite::params_from_iter(topics.iter())).map_err(sql_err)?;
                while let Some(row) = rows.next().map_err(sql_err)? {
                    let topic: String = row.get(0).map_err(sql_err)?;
                    let time: i64 = row.get(1).map_err(sql_err)?;
                    let data =
                        row.get_ref(2).map_err(sql_err)?.as_blob().map_err(|e| bad(path, format!("sqlite3: {e}")))?;
                    each(&topic, time.max(0) as u64, data)?;
                }
                Ok(())
            }
        }
    }
}

fn mcap_topics(path: &Path, map: &[u8]) -> Result<Vec<Topic>> {
    let mcap_err = |e: mcap::McapError| bad(path, format!("MCAP: {e}"));
    let summary = mcap::Summary::read(map).map_err(mcap_err)?;
    let mut topics: Vec<(u16, Topic)> = vec![];
    let counted = summary.as_ref().and_then(|s| s.stats.as_ref().map(|st| (s, st)));
    if let Some((summary, stats)) = counted {
        for (id, c) in &summary.channels {
            let kind = c.schema.as_ref().map_or(String::new(), |s| s.name.clone());
            let count = stats.channel_message_counts.get(id).copied().unwrap_or(0);
            topics.push((*id, Topic { name: c.topic.clone(), kind, count }));
        }
    } else {
        // No summary (a recording cut short): count by reading it through.
        for message in mcap::MessageStream::new(map).map_err(mcap_err)? {
            let m = message.map_err(mcap_err)?;
            match topics.iter_mut().find(|(id, _)| *id == m.channel.id) {
                Some((_, t)) => t.count += 1,
                None => {
                    let kind = m.channel.schema.as_ref().map_or(String::new(), |s| s.name.clone());
                    topics.push((m.channel.id, Topic { name: m.channel.topic.clone(), kind, count: 1 }));
                }
            }
        }
    }
    Ok(topics.into_iter().map(|(_, t)| t).collect())
}

fn sqlite_topics(path: &Path, db: &rusqlite::Connection) -> Result<Vec<Topic>> {
    let sql_err = |e: rusqlite::Error| bad(path, format!("sqlite3: {e}"));
    let mut q = db
        .prepare(
            "SELECT t.name, t.type, t.serialization_format, \
             (SELECT COUNT(*) FROM messages m WHERE m.topic_id = t.id) FROM topics t ORDER BY t.name",
        )
        .map_err(sql_err)?;
    let rows = q
        .query_map([], |r| {
            let topic = Topic { name: r.get(0)?, kind: r.get(1)?, count: r.get::<_, i64>(3)?.max(0) as u64 };
            Ok((topic, r.get::<_, String>(2)?))
        })
        .map_err(sql_err)?;
    let mut topics = vec![];
    for row in rows {
        let (topic, format) = row.map_err(sql_err)?;
        if format != "cdr" {
            return Err(bad(path, format!("topic {} is serialized as {format:?}, not cdr", topic.name)));
        }
        topics.push(topic);
    }
    Ok(topics)
}
