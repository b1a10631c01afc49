//! A live session: the servo running in its own thread (real time) while its handle reads the
//! latest state and sends commands, from any thread. Commands reach the loop the way the
//! schedule's changes do, through the loop's lock-free parameters; scenes are loaded and
//! checked here, outside the loop, and handed to it through a ring (`link`). Nothing a client
//! does blocks or allocates in a tick. Every command is checked here first (finite, within
//! what the device can do), and then goes through the servo's safety like the scene's force.

mod poses;

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use rcube_model::{Device, Vector3};

use crate::config::SessionConfig;
use crate::control::{ControlParams, External, Hold, Mode};
use crate::error::RuntimeError;
use crate::servo::ports::{Install, LiveEnds, MAX_SCENES};
use crate::session::plan::{self, Table};
use crate::session::{launch, Running, SessionOutput, Stop};
use rcube_hal::clock::Clock;
use rcube_hal::HapticDevice;
use rcube_render::{passivity, FieldParams, PassivityPolicy, Scene, SceneState};

pub use crate::servo::latest::{LiveState, OperatingState, LATE_WINDOW, STATE_KEYS};
/// The servo's ports a live session drives: scene installs, pose updates, the latest state.
pub use crate::servo::ports as link;

/// A force command beyond this many times the force limit is not a request the device could
/// meet: it is refused, not clamped (it is a bug or an attack on the sender's side).
pub const ABSURD_FORCE_FACTOR: f64 = 10.0;
/// The hold's spring and damper by default (the `spring` scene's), and how fast its anchor
/// moves to a new target (m/s).
pub const HOLD_STIFFNESS: f64 = 200.0;
pub const HOLD_DAMPING: f64 = 2.0;
pub const HOLD_SPEED: f64 = 0.05;
/// How long a scene waits for room in the ring to the loop.
const INSTALL_WAIT: Duration = Duration::from_millis(100);
/// How long `start` waits for the loop's first tick.
const FIRST_TICK_WAIT: Duration = Duration::from_secs(2);
/// How long `clear` waits for the loop's answer.
const CLEAR_WAIT: Duration = Duration::from_millis(500);

/// Why a command was refused: its cause (counted by the service) and a message naming it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct CommandError {
    pub cause: Cause,
    pub message: String,
}

/// The causes a command is refused for, as the service counts them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Cause {
    /// A value that is not a finite number.
    NonFinite,
    /// A value beyond what the device can do (a force over ten times the limit, a stiffness
    /// over the passivity bound).
    Absurd,
    /// A point outside the workspace.
    OutOfReach,
    /// A scene that does not load, or that the session may not render.
    BadScene,
    /// What the session cannot do now (a fault that may not be cleared, a full scene table,
    /// a session that has ended).
    Refused,
}

impl Cause {
    pub const ALL: [Cause; 5] = [Cause::NonFinite, Cause::Absurd, Cause::OutOfReach, Cause::BadScene, Cause::Refused];

    pub fn name(self) -> &'static str {
        match self {
            Cause::NonFinite => "non_finite",
            Cause::Absurd => "absurd",
            Cause::OutOfReach => "out_of_reach",
            Cause::BadScene => "bad_scene",
            Cause::Refused => "refused",
        }
    }
}

fn refuse(cause: Cause, message: impl Into<String>) -> CommandError {
    CommandError { cause, message: message.into() }
}

/// A force command is finite and within `ABSURD_FORCE_FACTOR` times the force limit.
fn check_force(force: [f64; 3], max_force: f64) -> Result<(), CommandError> {
    if force.iter().any(|x| !x.is_finite()) {
        return Err(refuse(Cause::NonFinite, format!("force {force:?} N: not finite")));
    }
    let n = Vector3::from(force).norm();
    let most = ABSURD_FORCE_FACTOR * max_force;
    if n > most {
        return Err(refuse(
            Cause::Absurd,
            format!("force of {n:.1} N: over {ABSURD_FORCE_FACTOR} times the force limit ({most:.1} N)"),
        ));
    }
    Ok(())
}

/// The client side of the loop's inputs: the parameters as last written, the scene table.
struct Commander {
    input: triple_buffer::Input<ControlParams>,
    params: ControlParams,
    table: Table,
    installs: rtrb::Producer<Install>,
    retired: rtrb::Consumer<link::Retired>,
    /// Objects the loop's scene working state has room for.
    capacity: usize,
    seq: u64,
    /// Pose updates for the driven objects, and when each object (scene id, index) was last
    /// moved (`poses`).
    poses: rtrb::Producer<link::PoseCommand>,
    moved: Vec<(u64, u16, Instant)>,
}

impl Commander {
    fn send(&mut self) {
        self.input.write(self.params);
    }
}

/// What a live session's commands are checked against.
#[derive(Clone, Debug)]
pub struct Limits {
    pub max_force: f64,
    pub rate_hz: f64,
    /// The workspace cube in R ([min, max] per axis, m).
    pub bounds_r: [[f64; 2]; 3],
    /// The stiffness a spring may have and stay passive at the servo rate (N/m), from the
    /// device's damping (infinite when the device file gives no friction).
    pub k_max: f64,
    pub policy: PassivityPolicy,
    /// The velocity estimator the loop runs.
    pub velocity: crate::velocity::VelocityConfig,
    /// The Z-width measured at the servo rate, if the session was given one.
    pub zwidth: Option<rcube_render::MeasuredZWidth>,
}

/// A running live session. Dropping it stops the session (its ramps run) and waits for it.
pub struct LiveSession {
    dev: Arc<Device>,
    cmd: Mutex<Commander>,
    latest: Mutex<triple_buffer::Output<LiveState>>,
    stop: Stop,
    running: Mutex<Option<Running<Box<dyn HapticDevice>>>>,
    pub limits: Limits,
    safety: crate::safety::SafetyConfig,
    backend: &'static str,
    simulated_hand: bool,
    telemetry: Mutex<Option<rtrb::Consumer<crate::telemetry::TickRecord>>>,
    /// What views show of the commands (the scene last set, the hold's target), apart from the
    /// command lock: a view reads it at 60 Hz while a scene's checks hold that lock.
    shown: Mutex<Shown>,
}

#[derive(Clone, Default)]
struct Shown {
    scene: Option<Arc<Scene>>,
    hold_target: Option<[f64; 3]>,
}

/// Start a live session on the backend its configuration names; returns once its first tick has
/// run (its state is then the loop's). It runs in real time, for at most its `duration`, until `stop`; it takes its changes from its commands, so it has no
/// schedule, and it keeps no telemetry in memory (record it to a file instead).
pub fn start(dev: Arc<Device>, cfg: SessionConfig) -> Result<LiveSession, RuntimeError> {
    start_with(dev, cfg, LiveOptions::default())
}

/// How a live session starts beyond its configuration.
#[derive(Clone, Copy, Debug, Default)]
pub struct LiveOptions {
    /// Hand every tick's record out too (`LiveSession::take_telemetry`).
    pub telemetry: bool,
    /// The mode of the first tick (a service started disabled waits for an `enable`).
    pub mode: Mode,
}

/// `start` with options.
pub fn start_with(dev: Arc<Device>, cfg: SessionConfig, opts: LiveOptions) -> Result<LiveSession, RuntimeError> {
    let telemetry = opts.telemetry;
    if cfg.realtime.is_none() {
        return Err(rcube_model::SettingError::new(
            "realtime",
            "null",
            "a live session runs in real time (realtime must be set)",
        )
        .into());
    }
    if !cfg.schedule.is_empty() {
        return Err(rcube_model::SettingError::new(
            "schedule",
            format!("{} entries", cfg.schedule.len()),
            "a live session takes its changes from its commands: give no schedule",
        )
        .into());
    }
    if cfg.keep_telemetry {
        return Err(rcube_model::SettingError::new(
            "keep_telemetry",
            true,
            "a live session keeps no telemetry in memory (it may run for hours): record it to a file",
        )
        .into());
    }
    let mut plan = plan::plan(&dev, &cfg)?;
    plan.initial.mode = opts.mode;
    let clock = Clock::monotonic();
    // A live session runs on the device as opened: it takes its changes from its commands.
    let device = cfg.backend.open(&dev, cfg.servo.rate_hz, cfg.duration, &clock)?.device;
    let backend = device.name();
    let simulated_hand = device.simulation_ref().is_some_and(|s| s.simulated_hand());
    let table = Table::of(&plan);
    let capacity = plan.scenes.iter().map(|s| s.objects().len()).max().unwrap_or(0);
    let initial = plan.initial;
    let shown = Shown { scene: plan.scenes.get(initial.scene as usize).cloned(), hold_target: initial.hold.map(|h| h.target) };
    let (link, LiveEnds { latest, installs, retired, poses, telemetry }) = link::link(telemetry);
    let stop = Stop::new();
    let mut input = None;
    let ticks = cfg.ticks();
    let running = launch(dev.clone(), &cfg, plan, ticks, clock, device, None, &stop, Some((link, &mut input)))?;
    let input = input.expect("launch hands a live session the parameters' input");
    let bounds_r = dev.workspace_bounds();
    let k_max = passivity::handle_damping(&dev).map_or(f64::INFINITY, |b| passivity::k_max(b, 0.0, cfg.servo.rate_hz));
    let limits = Limits {
        max_force: cfg.safety.max_force,
        rate_hz: cfg.servo.rate_hz,
        bounds_r,
        k_max,
        policy: cfg.passivity,
        velocity: cfg.servo.estimator(),
        zwidth: cfg.zwidth.clone(),
    };
    // Returned once the loop runs: its first state is there to read.
    let mut latest = latest;
    let t0 = Instant::now();
    while latest.read().written_ns == 0 && !running.finished() && t0.elapsed() < FIRST_TICK_WAIT {
        std::thread::sleep(Duration::from_micros(200));
    }
    Ok(LiveSession {
        latest: Mutex::new(latest),
        cmd: Mutex::new(Commander {
            input,
            params: initial,
            table,
            installs,
            retired,
            capacity,
            seq: 0,
            poses,
            moved: Vec::new(),
        }),
        dev,
        stop,
        running: Mutex::new(Some(running)),
        limits,
        safety: cfg.safety,
        backend,
        simulated_hand,
        telemetry: Mutex::new(telemetry),
        shown: Mutex::new(shown),
    })
}

/// A lock whose holder panicked is still usable: the values it guards are plain data.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl LiveSession {
    /// The latest tick's state, without blocking the loop (a default state before the first).
    pub fn state(&self) -> LiveState {
        *lock(&self.latest).read()
    }

    pub fn device(&self) -> &Arc<Device> {
        &self.dev
    }

    /// The session's safety settings.
    pub fn safety(&self) -> &crate::safety::SafetyConfig {
        &self.safety
    }

    /// The backend's name (`twin`, `playback`).
    pub fn backend(&self) -> &'static str {
        self.backend
    }

    /// Whether the session has ended (stopped, or its duration run out).
    pub fn finished(&self) -> bool {
        lock(&self.running).as_ref().is_none_or(|r| r.finished())
    }

    fn commander(&self) -> Result<MutexGuard<'_, Commander>, CommandError> {
        if self.finished() {
            return Err(refuse(Cause::Refused, "the session has ended"));
        }
        Ok(lock(&self.cmd))
    }

    /// An external force on the hand (W, N), added to the scene's under the same limits and
    /// watched by the watchdog: send it again within `safety.watchdog_timeout`, or it ramps
    /// out. Returns the update's sequence number.
    pub fn set_force(&self, force: [f64; 3]) -> Result<u64, CommandError> {
        check_force(force, self.limits.max_force)?;
        let mut c = self.commander()?;
        c.seq += 1;
        c.params.external = Some(External { force, seq: c.seq, watchdog: None });
        c.send();
        Ok(c.seq)
    }

    /// A teleoperation link's force on the hand (W, N): checked as `set_force`'s, but the loop's
    /// watchdog sees a new update only when `link_seq` changes (a new sample from the slave, not
    /// the master port's own refresh), and uses the link's tighter `watchdog` (timeout, ramp; s).
    pub fn set_link_force(&self, force: [f64; 3], link_seq: u64, watchdog: [f64; 2]) -> Result<(), CommandError> {
        check_force(force, self.limits.max_force)?;
        let mut c = self.commander()?;
        c.params.external = Some(External { force, seq: link_seq, watchdog: Some(watchdog) });
        c.send();
        Ok(())
    }

    /// The external force goes to another commander (a lease taken over): the loop blends from
    /// the force it applies now to the next one's over `control::TAKEOVER_RAMP`.
    pub fn hand_over(&self) -> Result<(), CommandError> {
        let mut c = self.commander()?;
        c.params.takeover = c.params.takeover.wrapping_add(1);
        c.send();
        Ok(())
    }

    /// No external force (and no watchdog on it).
    pub fn clear_force(&self) -> Result<(), CommandError> {
        let mut c = self.commander()?;
        c.params.external = None;
        c.send();
        Ok(())
    }

    /// Switch to a scene: a built-in one with its parameters, a shipped one, a scene file's
    /// path or a scene file's text (TOML). It is loaded and checked here (the tick's budget, the
    /// passivity condition under `policy`), then handed to the loop, which switches at its next
    /// tick. Returns the warnings the check gave.
    pub fn set_scene(&self, spec: &str, params: FieldParams, policy: PassivityPolicy) -> Result<Vec<String>, CommandError> {
        let bad = |e: RuntimeError| refuse(Cause::BadScene, e.to_string());
        let is_text = spec.contains('\n') || spec.trim_start().starts_with('[');
        // Parsed before the command lock: a large scene does not hold the other commands up.
        let parsed = if is_text {
            Some(Scene::from_toml_str(spec, "scene command").map_err(|e| refuse(Cause::BadScene, e.to_string()))?)
        } else {
            None
        };
        let mut c = self.commander()?;
        let known = c.table.find(spec, &params);
        if known.is_none() && c.table.len() >= MAX_SCENES {
            // Full: the least recently used scene other than the one rendered gives up its slot.
            let keep = c.params.scene;
            match c.table.least_used(keep) {
                Some(i) => c.table.forget(i),
                None => return Err(refuse(Cause::Refused, format!("the session's scene table is full ({MAX_SCENES} scenes)"))),
            }
        }
        let slot = match (known, parsed) {
            (Some(i), _) => i,
            (None, Some(scene)) => c.table.insert_text(spec, scene),
            (None, None) => c.table.index(spec, params).map_err(bad)?,
        };
        let scene = c.table.plan_scenes[slot as usize].clone();
        // (The built-in force fields are not checked, as in a planned session.)
        let checked = c.table.checked[slot as usize];
        let warnings = match if checked { self.check_scene(&scene, policy) } else { Ok(Vec::new()) } {
            Ok(w) => w,
            Err(e) => {
                if known.is_none() {
                    c.table.forget(slot);
                }
                return Err(e);
            }
        };
        if known.is_none() {
            // A new scene for the slot: the loop appends it or replaces what the slot held. A
            // larger working state goes with it if needed.
            while c.retired.pop().is_ok() {}
            let n = scene.objects().len();
            let state = (n > c.capacity).then(|| SceneState::with_capacity(n));
            // The loop takes what is in the ring every tick: wait a little for room.
            let mut install = Install { slot, scene: scene.clone(), state };
            let deadline = Instant::now() + INSTALL_WAIT;
            loop {
                match c.installs.push(install) {
                    Ok(()) => break,
                    Err(rtrb::PushError::Full(back)) if Instant::now() < deadline && !self.finished() => {
                        install = back;
                        std::thread::sleep(Duration::from_micros(100));
                    }
                    Err(_) => {
                        c.table.forget(slot);
                        return Err(refuse(Cause::Refused, "the loop has not taken the scenes sent before: try again"));
                    }
                }
            }
            // (Raised only once the loop has the larger working state on its way.)
            c.capacity = c.capacity.max(n);
        }
        c.params.scene = slot;
        c.send();
        lock(&self.shown).scene = Some(scene.clone());
        Ok(warnings)
    }

    fn check_scene(&self, scene: &Scene, policy: PassivityPolicy) -> Result<Vec<String>, CommandError> {
        rcube_render::cost::check_budget(scene, self.limits.rate_hz).map_err(|e| refuse(Cause::BadScene, e))?;
        let r = passivity::check_device(
            scene,
            &self.dev,
            self.limits.rate_hz,
            self.limits.velocity.damping_factor(self.limits.rate_hz),
            self.limits.zwidth.as_ref(),
        );
        r.enforce(policy).map_err(|e| refuse(Cause::BadScene, format!("scene {} is not passive (refused): {e}", scene.name())))
    }

    /// The scene last set (the loop renders it from its next tick), for views: `render::drawing`
    /// draws it. Takes no command lock.
    pub fn scene(&self) -> Option<Arc<Scene>> {
        lock(&self.shown).scene.clone()
    }

    /// The hold's target (W, m) as last set, for views. Takes no command lock.
    pub fn hold_target(&self) -> Option<[f64; 3]> {
        lock(&self.shown).hold_target
    }

    pub fn set_gravity_compensation(&self, on: bool) -> Result<(), CommandError> {
        let mut c = self.commander()?;
        c.params.gravity_compensation = on;
        c.send();
        Ok(())
    }

    /// Hold the handle at `target` (W, absolute, m) through a spring (`stiffness`, N/m) and a
    /// damper (`damping`, N·s/m), its anchor moving there from the handle at `HOLD_SPEED`.
    /// None keeps the defaults. The target must be inside the workspace cube, the stiffness
    /// within the passivity bound at the servo rate.
    pub fn hold(&self, target: [f64; 3], stiffness: Option<f64>, damping: Option<f64>) -> Result<(), CommandError> {
        let k = stiffness.unwrap_or(HOLD_STIFFNESS);
        let b = damping.unwrap_or(HOLD_DAMPING);
        if target.iter().chain([&k, &b]).any(|x| !x.is_finite()) {
            return Err(refuse(Cause::NonFinite, format!("hold at {target:?} m, {k} N/m, {b} N·s/m: not finite")));
        }
        if k < 0.0 || b < 0.0 {
            return Err(refuse(Cause::Absurd, format!("hold: stiffness {k} N/m and damping {b} N·s/m must not be negative")));
        }
        // The stiffness against the bound with no virtual damping. The hold's own damping (2 N·s/m
        // by default) breaks the damping's condition b > |B| g with an estimator of g above 0.12
        // (the FOAW's, the tracker's); with the device's mass alone or a hand on the handle it is
        // stable (the measured Z-width).
        if k > self.limits.k_max {
            return Err(refuse(
                Cause::Absurd,
                format!(
                    "hold: stiffness {k} N/m is over the passivity bound at {} Hz, {:.0} N/m",
                    self.limits.rate_hz, self.limits.k_max
                ),
            ));
        }
        let r = self.dev.c_wr.transpose() * Vector3::from(target);
        // (A nanometre of slack: a point on the published cube's face, turned from R to W and
        // back, lands a rounding error outside it.)
        let slack = 1e-9;
        if let Some(i) =
            (0..3).find(|&i| !((self.limits.bounds_r[i][0] - slack)..=(self.limits.bounds_r[i][1] + slack)).contains(&r[i]))
        {
            let [lo, hi] = self.limits.bounds_r[i];
            return Err(refuse(
                Cause::OutOfReach,
                format!(
                    "hold target {target:?} m is outside the workspace: along the device's axis {} it is at {:.4} m, the cube spans {lo:.4} to {hi:.4} m",
                    i + 1,
                    r[i]
                ),
            ));
        }
        let mut c = self.commander()?;
        c.params.hold = Some(Hold { target, stiffness: k, damping: b, speed: HOLD_SPEED });
        c.send();
        lock(&self.shown).hold_target = Some(target);
        Ok(())
    }

    /// Press these buttons on the twin's handle (1 pressed, in the device file's order), as
    /// its hand's fingers would, until the next call: a real device's buttons are its hand's.
    pub fn press(&self, buttons: &[bool]) -> Result<(), CommandError> {
        if !self.simulated_hand {
            return Err(refuse(
                Cause::Refused,
                format!("buttons are pressed on a simulated device only: {} has a hand of its own", self.backend),
            ));
        }
        let n = self.dev.params.inputs.as_ref().map_or(0, |i| i.buttons) as usize;
        if buttons.len() > n {
            return Err(refuse(Cause::OutOfReach, format!("{} buttons pressed: the device has {n}", buttons.len())));
        }
        let mask = buttons.iter().enumerate().fold(0u32, |m, (k, &b)| m | (u32::from(b) << k));
        let mut c = self.commander()?;
        c.params.press = mask;
        c.send();
        Ok(())
    }

    /// Let go of the hold.
    pub fn release(&self) -> Result<(), CommandError> {
        let mut c = self.commander()?;
        c.params.hold = None;
        c.send();
        lock(&self.shown).hold_target = None;
        Ok(())
    }

    /// ENABLED, DISABLED (zero torque) or PAUSED (gravity compensation only). Back to ENABLED,
    /// the force starts afresh as at the session's start.
    pub fn set_mode(&self, mode: Mode) -> Result<(), CommandError> {
        let mut c = self.commander()?;
        c.params.mode = mode;
        c.send();
        Ok(())
    }

    /// Clear the latched faults, if all of them may be cleared (`FaultKind::clearable`);
    /// waits for the loop's answer. A fault whose cause remains latches again.
    pub fn clear(&self) -> Result<(), CommandError> {
        let want = {
            let mut c = self.commander()?;
            c.params.clear = c.params.clear.wrapping_add(1);
            c.send();
            c.params.clear
        };
        let deadline = Instant::now() + CLEAR_WAIT;
        loop {
            let s = self.state();
            if s.cleared == want {
                return match crate::safety::FaultKind::from_bits(s.clear_refused).next() {
                    None => Ok(()),
                    Some(k) => Err(refuse(
                        Cause::Refused,
                        format!("fault {} may not be cleared: the device must be restarted", k.name()),
                    )),
                };
            }
            if Instant::now() > deadline || self.finished() {
                return Err(refuse(Cause::Refused, "the loop did not answer the clear"));
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// The full-rate telemetry's reader, once (None without telemetry, or taken before).
    pub fn take_telemetry(&self) -> Option<rtrb::Consumer<crate::telemetry::TickRecord>> {
        lock(&self.telemetry).take()
    }

    /// The parameters as the clients last set them.
    pub fn params(&self) -> ControlParams {
        lock(&self.cmd).params
    }

    /// Stop: the force ramps off, the compensation is held and ramped out, the device is
    /// disabled; the session's output and summary.
    pub fn stop(self) -> Result<SessionOutput, RuntimeError> {
        self.shutdown()
    }

    /// `stop` from a shared handle (a service whose clients still hold the session): the same
    /// ramps; commands after it are refused. Needs no command lock, so a client stuck in one
    /// cannot hold the stop up.
    pub fn shutdown(&self) -> Result<SessionOutput, RuntimeError> {
        self.stop.request();
        let running = lock(&self.running).take();
        match running {
            Some(r) => r.wait(),
            None => Err(RuntimeError::Thread("the session was already stopped".into())),
        }
    }
}

impl Drop for LiveSession {
    fn drop(&mut self) {
        self.stop.request();
        if let Some(r) = lock(&self.running).take() {
            let _ = r.wait();
        }
    }
}
