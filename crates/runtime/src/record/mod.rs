//! The recording thread: drains the loop's SPSC telemetry ring, keeps the records for the
//! caller if asked, and writes them to an MCAP file as JSON messages of 100 ticks each
//! (topic `/rcube/ticks`, columnar arrays per field, in zstd-compressed chunks), with the session's metadata, its faults
//! (`/rcube/faults`) and summary (`/rcube/summary`), and beside them Foxglove's channels
//! (`foxglove.rs`: the bodies, the scene, the handle at about 200 Hz). The file is finished with
//! MCAP's summary section and statistics record, so any MCAP reader (the `mcap` Python package,
//! Foxglove) reads it.

/// The `rcube.session` metadata keys of a recording's configuration (the session schema,
/// `config::SessionConfig`, as JSON) and of its format.
pub const CONFIG_KEY: &str = "session_config";
pub const FORMAT_KEY: &str = "format_version";
/// The recording format this runtime writes, 4: the feed-forward's θ̈ low-passed
/// (`servo.acceleration_cutoff_hz`). Older files replay as they ran: 3, the velocity estimator
/// in `servo.velocity`, without the θ̈ filter; 2, the velocity cutoff alone; 1, the session schema
/// under `session_config`, with the force ramped in over `ramp_in` (`start_force = inf`); 0, no
/// `format_version`, the Python API's settings under `config`.
pub const FORMAT_VERSION: u32 = 4;

pub mod foxglove;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

use serde_json::{json, Value};

use crate::error::RuntimeError;

use crate::telemetry::TickRecord;

pub const TICKS_TOPIC: &str = "/rcube/ticks";
pub const FAULTS_TOPIC: &str = "/rcube/faults";
pub const SUMMARY_TOPIC: &str = "/rcube/summary";
pub const BATCH: usize = 100;

type McapWriter = mcap::Writer<BufWriter<File>>;

/// An open MCAP file with the rcube channels.
pub struct McapFile {
    writer: McapWriter,
    path: PathBuf,
    ticks: u16,
    faults: u16,
    summary: u16,
    seq: u32,
    fox: Option<foxglove::Channels>,
}

fn err(path: &Path, e: impl std::fmt::Display) -> RuntimeError {
    RuntimeError::file(path, e)
}

impl McapFile {
    /// Create the file; an existing one is replaced only when `overwrite` says so.
    pub fn create(path: &Path, metadata: &BTreeMap<String, String>, overwrite: bool) -> Result<McapFile, RuntimeError> {
        let file =
            if overwrite { File::create(path) } else { std::fs::OpenOptions::new().write(true).create_new(true).open(path) };
        let file = file.map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                err(path, "the file exists: record elsewhere, or overwrite it (--overwrite, overwrite=True)")
            } else {
                err(path, e)
            }
        })?;
        // zstd chunks (a fifth of the JSON's size), compressed in the recording thread itself:
        // the writer's default worker threads would compete with the servo thread for cores.
        let mut writer = mcap::WriteOptions::new()
            .library("rcube")
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(|e| err(path, e))?;
        let schema = |title: &str| json!({"type": "object", "title": title}).to_string();
        let s_ticks =
            writer.add_schema("rcube.TickBatch", "jsonschema", schema("rcube.TickBatch").as_bytes()).map_err(|e| err(path, e))?;
        let s_fault =
            writer.add_schema("rcube.Fault", "jsonschema", schema("rcube.Fault").as_bytes()).map_err(|e| err(path, e))?;
        let s_sum =
            writer.add_schema("rcube.Summary", "jsonschema", schema("rcube.Summary").as_bytes()).map_err(|e| err(path, e))?;
        let none = BTreeMap::new();
        let ticks = writer.add_channel(s_ticks, TICKS_TOPIC, "json", &none).map_err(|e| err(path, e))?;
        let faults = writer.add_channel(s_fault, FAULTS_TOPIC, "json", &none).map_err(|e| err(path, e))?;
        let summary = writer.add_channel(s_sum, SUMMARY_TOPIC, "json", &none).map_err(|e| err(path, e))?;
        writer
            .write_metadata(&mcap::records::Metadata { name: "rcube.session".into(), metadata: metadata.clone() })
            .map_err(|e| err(path, e))?;
        Ok(McapFile { writer, path: path.to_path_buf(), ticks, faults, summary, seq: 0, fox: None })
    }

    /// Add Foxglove's channels (`foxglove.rs`), drawn from `src`, written with the ticks.
    pub fn with_foxglove(mut self, src: foxglove::FoxgloveSource) -> Result<McapFile, RuntimeError> {
        use ::foxglove::messages::{FrameTransforms, PoseInFrame, SceneUpdate};
        let path = self.path.clone();
        let none = BTreeMap::new();
        let mut channel = |(name, encoding, data): (String, String, Vec<u8>), topic: &str| -> Result<u16, RuntimeError> {
            let s = self.writer.add_schema(&name, &encoding, &data).map_err(|e| err(&path, e))?;
            self.writer.add_channel(s, topic, &encoding, &none).map_err(|e| err(&path, e))
        };
        let tf = channel(foxglove::schema::<FrameTransforms>(), foxglove::TF_TOPIC)?;
        let scene = channel(foxglove::schema::<SceneUpdate>(), foxglove::SCENE_TOPIC)?;
        let handle = channel(foxglove::schema::<PoseInFrame>(), foxglove::HANDLE_TOPIC)?;
        self.fox = Some(foxglove::Channels::new(src, tf, scene, handle));
        Ok(self)
    }

    fn put_bytes(&mut self, channel: u16, time: f64, data: &[u8]) -> Result<(), RuntimeError> {
        let ns = (time.max(0.0) * 1e9) as u64;
        let header = mcap::records::MessageHeader { channel_id: channel, sequence: self.seq, log_time: ns, publish_time: ns };
        self.seq += 1;
        self.writer.write_to_known_channel(&header, data).map_err(|e| err(&self.path, e))
    }

    fn put(&mut self, channel: u16, time: f64, data: &Value) -> Result<(), RuntimeError> {
        self.put_bytes(channel, time, data.to_string().as_bytes())
    }

    pub fn write_ticks(&mut self, batch: &[TickRecord]) -> Result<(), RuntimeError> {
        if batch.is_empty() {
            return Ok(());
        }
        self.put(self.ticks, batch[0].time, &TickRecord::batch_json(batch))?;
        if let Some(mut fox) = self.fox.take() {
            let written = batch.iter().try_for_each(|r| {
                fox.messages(r).into_iter().try_for_each(|(channel, bytes)| self.put_bytes(channel, r.time, &bytes))
            });
            self.fox = Some(fox);
            written?;
        }
        Ok(())
    }

    pub fn write_fault(&mut self, time: f64, fault: &Value) -> Result<(), RuntimeError> {
        self.put(self.faults, time, fault)
    }

    /// Write the summary and finish the file (summary section, statistics, footer).
    pub fn finish(mut self, time: f64, summary: &Value) -> Result<(), RuntimeError> {
        self.put(self.summary, time, summary)?;
        self.writer.finish().map_err(|e| err(&self.path, e))?;
        Ok(())
    }
}

/// What the recording thread hands back: the records (if kept) and the open file.
pub struct Recorded {
    pub records: Vec<TickRecord>,
    pub file: Option<McapFile>,
    pub error: Option<RuntimeError>,
}

/// Start the recording thread. It stops once `done` is set and the ring is empty.
pub fn spawn(
    mut ring: rtrb::Consumer<TickRecord>,
    mut file: Option<McapFile>,
    keep: bool,
    expected: usize,
    done: Arc<AtomicBool>,
) -> JoinHandle<Recorded> {
    std::thread::Builder::new()
        .name("rcube-record".into())
        .spawn(move || {
            // Reserved up to a million records (about 230 MB); a longer session grows the buffer.
            let mut records = Vec::with_capacity(if keep { expected.min(1 << 20) } else { 0 });
            let mut batch = Vec::with_capacity(BATCH);
            let mut error = None;
            loop {
                let finished = done.load(Ordering::Acquire);
                let mut got = false;
                while let Ok(r) = ring.pop() {
                    got = true;
                    if keep {
                        records.push(r);
                    }
                    batch.push(r);
                    if batch.len() == BATCH {
                        if let (Some(f), None) = (file.as_mut(), &error) {
                            error = f.write_ticks(&batch).err();
                        }
                        batch.clear();
                    }
                }
                if finished && !got && ring.is_empty() {
                    break;
                }
                if !got {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
            }
            if let (Some(f), None) = (file.as_mut(), &error) {
                error = f.write_ticks(&batch).err();
            }
            Recorded { records, file, error }
        })
        .expect("spawn the recording thread")
}
