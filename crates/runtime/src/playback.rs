//! A device that plays a recorded session back through the loop: each read returns the next
//! recorded sensor sample, tick for tick (the loop sees exactly the recorded sensor stream,
//! with its recorded times, at its own pace: a real-time recording with late ticks plays
//! back identically, stepped or in real time), and the torques written are kept for
//! comparison with the recorded ones.

use std::path::Path;

use serde_json::Value;

use crate::clock::Clock;
use crate::device::{DeviceFault, HapticDevice, JointReading};
use crate::record::TICKS_TOPIC;

pub struct Playback {
    readings: Vec<JointReading>,
    /// The torques the recording wrote, tick for tick.
    pub recorded_torque: Vec<[f64; 3]>,
    /// The session time each recorded tick was scheduled at (s).
    pub scheduled: Vec<f64>,
    /// The torques the loop wrote during playback.
    pub written: Vec<[f64; 3]>,
    /// The session's clock: playback follows the recording sample by sample, not the clock.
    #[allow(dead_code)]
    clock: Clock,
    next: usize,
    enabled: bool,
    counts_per_turn: u32,
}

impl Playback {
    pub fn new(
        readings: Vec<JointReading>,
        recorded_torque: Vec<[f64; 3]>,
        scheduled: Vec<f64>,
        counts_per_turn: u32,
        clock: Clock,
    ) -> Playback {
        let n = readings.len();
        Playback {
            readings,
            recorded_torque,
            scheduled,
            written: Vec::with_capacity(n),
            clock,
            next: 0,
            enabled: false,
            counts_per_turn,
        }
    }

    /// Load the `/rcube/ticks` messages of an rcube MCAP file.
    pub fn from_mcap(path: &Path, counts_per_turn: u32, clock: Clock) -> Result<Playback, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let stream = mcap::MessageStream::new(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut readings = Vec::new();
        let mut torques = Vec::new();
        let mut scheduled = Vec::new();
        for msg in stream {
            let msg = msg.map_err(|e| format!("{}: {e}", path.display()))?;
            if msg.channel.topic != TICKS_TOPIC {
                continue;
            }
            let v: Value = serde_json::from_slice(&msg.data).map_err(|e| format!("{}: {e}", path.display()))?;
            let col = |k: &str| v[k].as_array().cloned().unwrap_or_default();
            let f3 = |x: &Value| -> [f64; 3] { std::array::from_fn(|i| x[i].as_f64().unwrap_or(f64::NAN)) };
            let (time, counts, theta, pots, torque) = (col("time"), col("counts"), col("theta"), col("pots"), col("torque"));
            let sched = col("scheduled");
            for k in 0..time.len() {
                readings.push(JointReading {
                    time: time[k].as_f64().unwrap_or(f64::NAN),
                    counts: std::array::from_fn(|i| counts[k][i].as_i64().unwrap_or(0)),
                    theta: f3(&theta[k]),
                    pots: f3(&pots[k]),
                });
                torques.push(f3(&torque[k]));
                scheduled.push(sched.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN));
            }
        }
        if readings.is_empty() {
            return Err(format!("{}: no {TICKS_TOPIC} messages to play back", path.display()));
        }
        Ok(Playback::new(readings, torques, scheduled, counts_per_turn, clock))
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

    fn is_enabled(&self) -> bool {
        self.enabled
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

    fn counts_per_turn(&self) -> u32 {
        self.counts_per_turn
    }

    fn name(&self) -> &'static str {
        "playback"
    }
}
