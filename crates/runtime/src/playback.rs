//! A device that plays a recorded session back through the loop: each read returns the next
//! recorded sensor sample, tick for tick (the loop sees exactly the recorded sensor stream,
//! with its recorded times, at its own pace: a real-time recording with late ticks plays
//! back identically, stepped or in real time), and the torques written are kept for
//! comparison with the recorded ones.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;

use crate::error::RuntimeError;
use crate::record::{FAULTS_TOPIC, SUMMARY_TOPIC, TICKS_TOPIC};
use crate::telemetry::TickRecord;
use rcube_hal::{DeviceFault, DeviceOutput, HapticDevice, JointReading, OutputValue, Simulated};

/// What a recording holds: its metadata record (`rcube.session`) and its ticks.
pub struct RecordingFile {
    pub metadata: BTreeMap<String, String>,
    pub ticks: Vec<TickRecord>,
    /// Why the file ended early, None for a whole file: the ticks are those before the tear.
    pub torn: Option<String>,
    /// The faults it recorded (kind, session s) and its summary, if it has one.
    pub faults: Vec<(String, f64)>,
    pub summary: Option<Value>,
    /// Each fault as recorded (its whole JSON object).
    pub fault_records: Vec<Value>,
    /// The messages read per topic, and the tick columns the file has (an older format has
    /// fewer; `ticks` fills the others with their defaults).
    pub message_counts: BTreeMap<String, u64>,
    pub columns: std::collections::BTreeSet<String>,
    /// Every metadata record by name (`rcube.session` is `metadata`; a teleoperation's is
    /// `rcube`), and the raw messages of the topics asked for (log time ns, payload).
    pub metadata_records: BTreeMap<String, BTreeMap<String, String>>,
    pub messages: BTreeMap<String, Vec<(u64, Vec<u8>)>>,
}

/// The largest uncompressed chunk a recording may hold (bytes): the writer's chunks are under
/// a megabyte.
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;

/// Each message of an MCAP file in `bytes`, in file order: its topic, log time and data, to `f`;
/// the reading stops at the first error `f` returns. Every chunk's CRC is checked before any of
/// its records is used, and no record may claim more than `MAX_CHUNK_BYTES`: a damaged file is
/// read up to the damage (returned: what tore it), never trusted past it. (A damaged length read
/// unchecked would have the reader allocate it, exabytes from one flipped bit.)
fn for_each_message(
    bytes: &[u8],
    mut f: impl FnMut(&str, u64, &[u8]) -> Result<(), RuntimeError>,
) -> Result<Option<String>, RuntimeError> {
    use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let options = LinearReaderOptions::default()
        .with_skip_end_magic(true)
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(MAX_CHUNK_BYTES as usize);
    let mut reader = LinearReader::new_with_options(options);
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let mut rest = bytes;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            Ok(LinearReadEvent::Record { data, opcode }) => match mcap::parse_record(opcode, data) {
                Ok(mcap::records::Record::Channel(c)) => {
                    topics.insert(c.id, c.topic);
                }
                Ok(mcap::records::Record::Message { header, data }) => match topics.get(&header.channel_id) {
                    Some(topic) => f(topic, header.log_time, &data)?,
                    None => {
                        return Ok(Some(format!("a message on channel {}, which no channel record declares", header.channel_id)))
                    }
                },
                Ok(_) => {}
                Err(e) => return Ok(Some(e.to_string())),
            },
            Err(e) => return Ok(Some(e.to_string())),
        }
    }
    Ok(None)
}

impl RecordingFile {
    /// A session's recording: its metadata, ticks, faults and summary.
    pub fn read(path: &Path) -> Result<RecordingFile, RuntimeError> {
        RecordingFile::read_with(path, true, &[])
    }

    /// Any rcube recording: the ticks decoded where `ticks`, and the raw messages of `topics`.
    pub fn read_with(path: &Path, ticks_too: bool, topics: &[String]) -> Result<RecordingFile, RuntimeError> {
        let err = |e: &dyn std::fmt::Display| RuntimeError::file(path, e);
        let bytes = std::fs::read(path).map_err(|e| err(&e))?;
        // The metadata records are written first, outside the chunks: read them by a linear
        // scan, which finds them in a file whose end is missing too.
        let mut metadata_records = BTreeMap::new();
        let records = mcap::read::LinearReader::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .map_err(|e| err(&e))?;
        for r in records {
            match r {
                Ok(mcap::records::Record::Metadata(m)) => {
                    metadata_records.insert(m.name, m.metadata);
                }
                // A damaged chunk header can claim any size: the reader would try to allocate
                // it (exabytes, from one flipped bit) and abort the process. Ours are under a
                // megabyte; a chunk that claims more than `MAX_CHUNK_BYTES` is damage.
                Ok(mcap::records::Record::Chunk { header, .. }) if header.uncompressed_size > MAX_CHUNK_BYTES => {
                    return Err(err(&format!(
                        "damaged: a chunk claims {} bytes uncompressed (an rcube recording's are under {MAX_CHUNK_BYTES})",
                        header.uncompressed_size
                    )));
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
        let metadata = metadata_records.get("rcube.session").cloned().unwrap_or_default();
        let mut messages: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
        let mut ticks = Vec::new();
        let (mut faults, mut summary, mut fault_records) = (Vec::new(), None, Vec::new());
        let (mut message_counts, mut columns) = (BTreeMap::new(), std::collections::BTreeSet::new());
        // A file cut short (a killed process, a full disk) or damaged is read up to the tear.
        let torn = for_each_message(&bytes, |topic, log_time, data| {
            *message_counts.entry(topic.to_string()).or_insert(0) += 1;
            if topics.iter().any(|t| t == topic) {
                messages.entry(topic.to_string()).or_default().push((log_time, data.to_vec()));
                return Ok(());
            }
            if topic == FAULTS_TOPIC || topic == SUMMARY_TOPIC {
                // What the run said of itself, for the playback to compare (unreadable: none).
                if let Ok(v) = serde_json::from_slice::<Value>(data) {
                    if topic == SUMMARY_TOPIC {
                        summary = Some(v);
                    } else {
                        if let (Some(k), Some(t)) = (v["kind"].as_str(), v["time_s"].as_f64()) {
                            faults.push((k.to_string(), t));
                        }
                        fault_records.push(v);
                    }
                }
                return Ok(());
            }
            if topic != TICKS_TOPIC || !ticks_too {
                return Ok(());
            }
            let v: Value = serde_json::from_slice(data).map_err(|e| err(&e))?;
            if let Some(o) = v.as_object() {
                columns.extend(o.keys().cloned());
            }
            let batch = TickRecord::from_batch_json(&v);
            // A recording from before the hall column: no hall sensors (not state 0).
            let halls = v.get("halls").is_some();
            // Nor a presence switch before the inputs' columns.
            let presence = v.get("presence").is_some();
            ticks.extend(batch.into_iter().map(|r| {
                let r = if halls { r } else { TickRecord { halls: [-1; 3], ..r } };
                if presence {
                    r
                } else {
                    TickRecord { presence: -1, ..r }
                }
            }));
            Ok(())
        })?;
        if torn.is_some() && metadata_records.is_empty() && ticks.is_empty() {
            return Err(err(&format!("not an rcube recording ({})", torn.unwrap_or_default())));
        }
        Ok(RecordingFile {
            metadata,
            ticks,
            torn,
            faults,
            summary,
            fault_records,
            message_counts,
            columns,
            metadata_records,
            messages,
        })
    }
}

pub struct Playback {
    readings: Vec<JointReading>,
    /// The torques the recording wrote, tick for tick.
    pub recorded_torque: Vec<[f64; 3]>,
    /// The session time each recorded tick was scheduled at, and how late it began (s).
    pub scheduled: Vec<f64>,
    pub lateness: Vec<f64>,
    /// What makes the recording unfaithful (lost ticks, metadata that disagrees with the
    /// ticks): a playback of it cannot be called identical.
    pub problems: Vec<String>,
    /// The faults the recording says its run raised (kind, session s), for the comparison.
    pub recorded_faults: Option<Vec<(String, f64)>>,
    /// The torques the loop wrote during playback.
    pub written: Vec<[f64; 3]>,
    next: usize,
    enabled: bool,
}

impl Playback {
    pub fn new(readings: Vec<JointReading>, recorded_torque: Vec<[f64; 3]>, scheduled: Vec<f64>) -> Playback {
        let n = readings.len();
        let lateness = vec![0.0; n];
        Playback {
            readings,
            recorded_torque,
            scheduled,
            lateness,
            problems: Vec::new(),
            recorded_faults: None,
            written: Vec::with_capacity(n),
            next: 0,
            enabled: false,
        }
    }

    /// The ticks of a recording, played back.
    pub fn from_ticks(ticks: &[TickRecord]) -> Playback {
        let readings = ticks
            .iter()
            .map(|r| JointReading {
                time: r.time,
                counts: r.counts,
                theta: r.theta,
                pots: r.pots,
                halls: halls_of(r),
                buttons: r.buttons,
                presence: (r.presence >= 0).then_some(r.presence == 1),
                index: [None; 3],
            })
            .collect();
        let mut pb =
            Playback::new(readings, ticks.iter().map(|r| r.torque).collect(), ticks.iter().map(|r| r.scheduled).collect());
        pb.lateness = ticks.iter().map(|r| if r.lateness.is_finite() { r.lateness.max(0.0) } else { 0.0 }).collect();
        pb
    }

    /// Load the `/rcube/ticks` messages of an rcube MCAP file; a torn one up to the tear, and
    /// then says so (the second value).
    pub fn from_mcap(path: &Path) -> Result<(Playback, Option<String>), RuntimeError> {
        let file = RecordingFile::read(path)?;
        if file.ticks.is_empty() {
            return Err(RuntimeError::file(path, format!("no {TICKS_TOPIC} messages to play back")));
        }
        let torn = file
            .torn
            .as_ref()
            .map(|e| format!("{}: torn ({e}): played up to the tear, {} ticks", path.display(), file.ticks.len()));
        let mut pb = Playback::from_ticks(&file.ticks);
        pb.problems = integrity(&file).into_iter().map(|p| format!("{}: {p}", path.display())).collect();
        // A whole recording says which faults its run raised: the replay must raise the same.
        pb.recorded_faults = file.torn.is_none().then(|| file.faults.clone());
        Ok((pb, torn))
    }

    pub fn len(&self) -> usize {
        self.readings.len()
    }

    pub fn is_empty(&self) -> bool {
        self.readings.is_empty()
    }

    /// Duration of the recording (s).
    pub fn duration(&self) -> f64 {
        self.readings.last().map(|r| r.time).unwrap_or(0.0) - self.readings[0].time
    }
}

impl HapticDevice for Playback {
    fn enable(&mut self) -> Result<(), DeviceFault> {
        self.enabled = true;
        Ok(())
    }

    fn disable(&mut self) {
        self.enabled = false;
    }

    fn read(&mut self) -> Result<JointReading, DeviceFault> {
        let r = self.readings.get(self.next).copied().ok_or(DeviceFault::EndOfRecording)?;
        self.next += 1;
        Ok(r)
    }

    fn write(&mut self, torque: &[f64; 3]) -> Result<(), DeviceFault> {
        if self.written.len() < self.written.capacity() {
            self.written.push(*torque);
        }
        Ok(())
    }

    fn simulation(&mut self) -> Option<&mut dyn Simulated> {
        Some(self)
    }

    fn simulation_ref(&self) -> Option<&dyn Simulated> {
        Some(self)
    }

    fn name(&self) -> &'static str {
        "playback"
    }

    fn drives_motors(&self) -> bool {
        false
    }
}

/// A recording replayed: its time is the recording's, and its output the recorded and the
/// replayed torques.
impl Simulated for Playback {
    fn output(&mut self) -> DeviceOutput {
        DeviceOutput::from([
            ("recorded", OutputValue::Rows(self.recorded_torque.clone())),
            ("written", OutputValue::Rows(self.written.clone())),
        ])
    }
}

/// The hall states a tick recorded: None without hall sensors (−1) or with a value no hall
/// sensor gives.
fn halls_of(r: &TickRecord) -> Option<[u8; 3]> {
    r.halls.iter().all(|h| (0..6).contains(h)).then(|| r.halls.map(|h| h as u8))
}

/// What in a recording contradicts itself: ticks missing from the numbering (a lost message),
/// and a rate in its metadata that its ticks' schedule (release points k T) does not keep.
pub fn integrity(file: &RecordingFile) -> Vec<String> {
    let mut problems = Vec::new();
    let ticks = &file.ticks;
    // A whole file ends with its summary, which counts its ticks.
    if file.torn.is_none() {
        match file.summary.as_ref().map(|s| s["ticks"].as_u64()) {
            None => problems.push("the recording has no summary (it was not finished)".to_string()),
            Some(Some(n)) if n != ticks.len() as u64 => {
                problems.push(format!("its summary counts {n} ticks, {} are in the file", ticks.len()))
            }
            Some(None) => problems.push("its summary does not count its ticks".to_string()),
            Some(Some(_)) => {}
        }
    }
    let mut expected = 0u64;
    for r in ticks {
        if r.tick != expected {
            if r.tick > expected {
                problems.push(format!("ticks {expected}..{} are missing ({} lost)", r.tick - 1, r.tick - expected));
            } else {
                problems.push(format!("tick {} comes after tick {}: out of order", r.tick, expected.saturating_sub(1)));
            }
            if problems.len() >= 10 {
                break;
            }
        }
        expected = r.tick.saturating_add(1);
    }
    let config_rate = file
        .metadata
        .get(crate::record::CONFIG_KEY)
        .and_then(|c| serde_json::from_str::<Value>(c).ok())
        .and_then(|v| v["servo"]["rate_hz"].as_f64());
    let plain_rate = file.metadata.get("rate_hz").and_then(|r| r.parse::<f64>().ok());
    // Release points are k T apart (T rounded to whole ns), k ≥ 1 (more after skipped ones),
    // and most ticks follow the one before by one period: the smallest step is T itself.
    let steps: Vec<f64> = ticks.windows(2).map(|w| w[1].scheduled - w[0].scheduled).collect();
    for (name, rate) in [("session_config servo.rate_hz", config_rate), ("rate_hz", plain_rate)] {
        let Some(rate) = rate else { continue };
        let period = (1e9 / rate).round() * 1e-9;
        let off = |d: f64| (d / period - (d / period).round()).abs() * period > 1e-7 || d < period - 1e-7;
        let smallest = steps.iter().copied().fold(f64::INFINITY, f64::min);
        let wrong = steps.iter().position(|&d| off(d)).map(|k| (k, steps[k])).or_else(|| {
            (smallest.is_finite() && (smallest - period).abs() > 1e-7)
                .then(|| (steps.iter().position(|&d| d == smallest).unwrap_or(0), smallest))
        });
        if let Some((k, d)) = wrong {
            problems.push(format!(
                "the metadata's {name} = {rate} Hz does not match the ticks' schedule (ticks {} and {} are {d} s apart, the period is {period} s)",
                ticks[k].tick,
                ticks[k + 1].tick
            ));
        }
    }
    problems
}

/// A playback as a backend (`{"playback": "FILE.mcap"}`): its setting is the recording's path.
pub struct PlaybackBackend;

impl rcube_hal::Backend for PlaybackBackend {
    fn name(&self) -> &'static str {
        "playback"
    }

    fn about(&self) -> &'static str {
        "Play an rcube MCAP recording back through the loop."
    }

    fn schema(&self, _: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({"type": "string", "minLength": 1, "description": "The recording (an rcube MCAP file)."})
    }

    fn defaults(&self) -> Value {
        Value::from("")
    }

    fn read(&self, settings: &Value) -> Result<Value, rcube_model::SettingError> {
        rcube_hal::settings::read::<std::path::PathBuf>(settings).map(|_| settings.clone())
    }

    fn check(&self, _: &rcube_hal::Context, settings: &Value) -> Result<(), rcube_model::SettingError> {
        self.read(settings).map(drop)
    }

    fn open(
        &self,
        _: &rcube_hal::Context,
        _: &rcube_hal::Clock,
        settings: &Value,
    ) -> Result<rcube_hal::Opened, rcube_hal::OpenError> {
        let path: std::path::PathBuf = rcube_hal::settings::read(settings)?;
        let (pb, torn) = Playback::from_mcap(&path)?;
        let times: Vec<(f64, f64)> = pb.scheduled.iter().copied().zip(pb.lateness.iter().copied()).collect();
        let (ticks, recorded_ticks) = (Some(pb.len() as u64), pb.len());
        let (problems, recorded) = (pb.problems.clone(), pb.recorded_faults.clone());
        let finish = move |end: &rcube_hal::Ended| {
            let mut problems = problems;
            if let Some(want) = recorded {
                // (Only for a playback of the whole recording: a part raises only its own.)
                if end.faults != want && end.ticks as usize == recorded_ticks {
                    problems.push(format!(
                        "{}: the recording's faults ({}) are not the replay's ({})",
                        path.display(),
                        show_faults(&want),
                        show_faults(&end.faults)
                    ));
                }
            }
            let summary = playback_summary(end.output, torn.is_some(), &problems);
            rcube_hal::Finished { warnings: torn.into_iter().chain(problems).collect(), summary: Some(("playback", summary)) }
        };
        Ok(rcube_hal::Opened { device: Box::new(pb), ticks, times: Some(times), finish: Some(Box::new(finish)) })
    }
}

fn show_faults(v: &[(String, f64)]) -> String {
    if v.is_empty() {
        "none".to_string()
    } else {
        v.iter().map(|(k, t)| format!("{k} at {t} s")).collect::<Vec<_>>().join(", ")
    }
}

/// How a playback compared with its recording: identical only if every recorded tick was
/// played, each torque equal to the bit, and the recording whole and self-consistent.
fn playback_summary(output: &DeviceOutput, torn: bool, problems: &[String]) -> Value {
    let rows = |k: &str| match output.get(k) {
        Some(OutputValue::Rows(r)) => r.as_slice(),
        _ => &[],
    };
    let (rec, wr) = (rows("recorded"), rows("written"));
    let n = rec.len().min(wr.len());
    let diff = rec
        .iter()
        .zip(wr)
        .flat_map(|(a, b)| (0..3).map(move |i| (a[i] - b[i]).abs()))
        .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.max(d))));
    let same = n == rec.len() && rec.iter().zip(wr).all(|(a, b)| a == b);
    serde_json::json!({
        "ticks_compared": n,
        "recorded_ticks": rec.len(),
        "max_abs_torque_diff_nm": diff,
        "torques_equal": same,
        "torn": torn,
        "problems": problems,
        "identical": same && !torn && problems.is_empty(),
    })
}
