//! The service: a live session exposed on Zenoh. A publishing thread puts the latest state at
//! the publish rate (and, if asked, every tick in batches); subscriber callbacks on Zenoh's
//! own threads check each command (decodes, frame, order, lease) and hand it to the live
//! session, which checks it again and sends it through the servo's safety; queryables answer
//! `info`, `model`, `lease` and `stats`. None of it runs on the servo thread, whose only link to
//! it is the live session's lock-free buffers.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rcube_model::Vector3;
use rcube_runtime::control::Mode;
use rcube_runtime::live::{CommandError, LiveSession};
use rcube_runtime::render::{FieldParams, PassivityPolicy, Quaternion};
use rcube_runtime::session::SessionOutput;
use rcube_runtime::telemetry::TickRecord;
use rcube_runtime::teleop::Refused;
use rcube_runtime::FaultKind;
use serde_json::{json, Value};
use zenoh::bytes::Encoding;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::query::{Query, Queryable};
use zenoh::sample::Sample;
use zenoh::session::ZenohId;
use zenoh::{Config, Session, Wait};

use crate::checks::{self, Frame, Order};
use crate::identity::{self, Senders};
use crate::info::{self, InfoArgs};
use crate::keys::{self, key};
use crate::lease::{Lease, LEASE_TIMEOUT};
use crate::msgs::{self, Joy, PoseStamped, StringMsg, Time, WrenchStamped};
use crate::publish::{self, view_every};
use crate::stats::{DropCause, Stats};
use crate::teleop::SampleDrop;

/// The endpoint a service listens on unless told otherwise: loopback only.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";
/// Zenoh's threads for a service, as `ZENOH_RUNTIME` gives them: three workers in all, few
/// blocking threads (its default is six workers and up to 50 blocking threads per runtime).
/// Zenoh reads the variable once, at its first use in the process: the program sets it before
/// (a library does not change its process's environment); the Python package does.
pub const DEFAULT_ZENOH_RUNTIME: &str = "(app: (worker_threads: 1, max_blocking_threads: 2), acc: (handover: app), \
     tx: (worker_threads: 1, max_blocking_threads: 2), rx: (worker_threads: 1, max_blocking_threads: 2), net: (handover: app))";
/// The largest payload each command takes (bytes): a stamped command is about 100 bytes; a
/// scene's text is capped, so that a message cannot fill the host's memory.
pub const MAX_COMMAND_BYTES: usize = 1024;
pub const MAX_SCENE_BYTES: usize = 4 << 20;

/// Text a refusal echoes back, at most this many characters.
const ECHO_CHARS: usize = 40;

fn shown(s: &str) -> String {
    let mut out: String = s.chars().take(ECHO_CHARS).collect();
    if s.chars().count() > ECHO_CHARS {
        out.push('…');
    }
    out
}

/// The highest publish rate (Hz): no faster than a 10 kHz servo produces states.
pub const MAX_PUBLISH_HZ: f64 = 10_000.0;
/// The lowest (Hz): the publishing thread waits a period between states, and a stop must not
/// wait longer than a second for it.
pub const MIN_PUBLISH_HZ: f64 = 1.0;
/// The longest lease timeout (s): a holder gone silent keeps the device no longer.
pub const MAX_LEASE_TIMEOUT: f64 = 10.0;

#[derive(Clone, Debug)]
pub struct ServiceOptions {
    pub name: String,
    pub listen: Vec<String>,
    /// Endpoints to connect to as well (a router, another host's service).
    pub connect: Vec<String>,
    pub publish_hz: f64,
    /// Listen on endpoints other than loopback (the service then warns).
    pub allow_remote: bool,
    /// Publish every tick, in batches, on `telemetry`.
    pub telemetry: bool,
    pub lease_timeout: f64,
    /// The servo's CPU, to keep Zenoh's threads off it.
    pub servo_cpu: Option<usize>,
    /// A Zenoh configuration file (JSON5) to start from: TLS, access control.
    pub zenoh_config: Option<std::path::PathBuf>,
    /// Run a teleoperation link's master port (`teleop/master`, `teleop/slave`).
    pub teleop: Option<rcube_runtime::teleop::TeleopConfig>,
    /// The measured Z-width's bound at the servo rate with no virtual damping (N/m), from the
    /// caller's cache of `rcube zwidth`; `info` quotes it beside the analytic one.
    pub measured_stiffness: Option<f64>,
    /// How a command's sender is named: by the name it gives (loopback only), or by the
    /// principal of its key, which the Zenoh configuration's access control binds to an
    /// authenticated identity (`identity`).
    pub senders: Senders,
}

impl ServiceOptions {
    pub fn new(name: &str) -> ServiceOptions {
        ServiceOptions {
            name: name.to_string(),
            listen: vec![DEFAULT_LISTEN.to_string()],
            connect: Vec::new(),
            publish_hz: 1000.0,
            allow_remote: false,
            telemetry: false,
            lease_timeout: LEASE_TIMEOUT,
            servo_cpu: None,
            zenoh_config: None,
            teleop: None,
            measured_stiffness: None,
            senders: Senders::Named,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error("{0}")]
    Options(String),
    #[error("zenoh: {0}")]
    Zenoh(String),
}

fn zerr(e: impl std::fmt::Display) -> ServiceError {
    ServiceError::Zenoh(zenoh_message(e))
}

/// A Zenoh error's message without the source locations it appends (" at
/// /…/zenoh-config-1.10.2/src/lib.rs:1475."): the build machine's paths say nothing to a user.
pub fn zenoh_message(e: impl std::fmt::Display) -> String {
    let text = e.to_string();
    let mut out = String::with_capacity(text.len());
    let mut rest = text.as_str();
    while let Some(i) = rest.find(" at ") {
        let after = &rest[i + 4..];
        let token = after.split_whitespace().next().unwrap_or("");
        let located = token
            .trim_end_matches('.')
            .rsplit_once(".rs:")
            .is_some_and(|(_, n)| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
        if located {
            out.push_str(&rest[..i]);
            rest = &after[token.len()..];
        } else {
            out.push_str(&rest[..i + 4]);
            rest = after;
        }
    }
    out.push_str(rest);
    out
}

/// An endpoint to listen on or connect to (`role`: "listen", "connect"), parsed
/// (`endpoint::parse`): on loopback, or elsewhere only where `allow_remote` says so (then a
/// warning). Refused otherwise, naming it.
pub fn check_endpoint(e: &str, role: &str, allow_remote: bool) -> Result<Option<String>, ServiceError> {
    let ep = crate::endpoint::parse(e).map_err(|m| ServiceError::Options(format!("--{role}: {m}")))?;
    if ep.is_loopback() {
        return Ok(None);
    }
    if !allow_remote {
        return Err(ServiceError::Options(format!(
            "--{role} {e}: not loopback ({}); the device is reached beyond this host only when asked (--allow-remote), \
             and then anyone who reaches it can command the device: use TLS and access control (docs/SERVICE.md)",
            ep.ip
        )));
    }
    Ok(Some(format!(
        "{role} {e}: anyone who reaches this endpoint can read and command the device unless TLS and access control are set (docs/SERVICE.md)"
    )))
}

/// The options checked: a name a key can hold, a publish rate, endpoints (listened on and
/// connected to) on loopback unless remote ones are allowed (each other one is then a warning,
/// and its senders must be authenticated), and the Zenoh configuration.
pub fn check_options(o: &ServiceOptions) -> Result<Vec<String>, ServiceError> {
    keys::check_name(&o.name).map_err(ServiceError::Options)?;
    if !(MIN_PUBLISH_HZ..=MAX_PUBLISH_HZ).contains(&o.publish_hz) {
        return Err(ServiceError::Options(format!(
            "publish rate {} Hz: must be at least {MIN_PUBLISH_HZ} and at most {MAX_PUBLISH_HZ} Hz",
            rcube_model::shown(o.publish_hz)
        )));
    }
    if !(o.lease_timeout > 0.0 && o.lease_timeout <= MAX_LEASE_TIMEOUT) {
        return Err(ServiceError::Options(format!(
            "lease timeout {} s: must be above 0 and at most {MAX_LEASE_TIMEOUT} s",
            rcube_model::shown(o.lease_timeout)
        )));
    }
    if let Some(t) = &o.teleop {
        t.check().map_err(ServiceError::Options)?;
    }
    if o.listen.is_empty() {
        return Err(ServiceError::Options("no endpoint to listen on".into()));
    }
    let mut warnings = Vec::new();
    for (role, list) in [("listen", &o.listen), ("connect", &o.connect)] {
        for e in list {
            let remote = check_endpoint(e, role, o.allow_remote)?;
            if remote.is_some() && o.senders == Senders::Named {
                return Err(ServiceError::Options(format!(
                    "--{role} {e}: not loopback, and senders are named by themselves: beyond this host a sender must be \
                     who the transport says it is (--senders authenticated, with a Zenoh configuration of authentication \
                     and access control: docs/SERVICE.md)"
                )));
            }
            warnings.extend(remote);
        }
    }
    if o.senders == Senders::Authenticated && o.zenoh_config.is_none() {
        return Err(ServiceError::Options(
            "--senders authenticated needs a Zenoh configuration (--zenoh-config) with authentication and access control".into(),
        ));
    }
    // The Zenoh configuration too (its file, its dictionary, the identity rules): refused
    // here, before the caller starts the device, never after.
    zenoh_config(o)?;
    Ok(warnings)
}

fn zenoh_config(o: &ServiceOptions) -> Result<Config, ServiceError> {
    let mut c = match &o.zenoh_config {
        Some(p) => Config::from_file(p).map_err(|e| ServiceError::Options(format!("{}: {}", p.display(), zenoh_message(e))))?,
        None => Config::default(),
    };
    let list = |v: &[String]| serde_json::to_string(v).expect("a list of strings");
    for (k, v) in [
        // A message larger than the largest command (a scene's text) is dropped by Zenoh itself.
        ("transport/link/rx/max_message_size", (2 * MAX_SCENE_BYTES).to_string()),
        ("mode", "\"peer\"".to_string()),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
        ("listen/endpoints", list(&o.listen)),
        ("connect/endpoints", list(&o.connect)),
    ] {
        c.insert_json5(k, &v).map_err(zerr)?;
    }
    let file = o.zenoh_config.as_ref().map_or_else(String::new, |p| format!("{}: ", p.display()));
    // Zenoh's own message for a missing dictionary names neither the file nor where it looked.
    if let Some(dict) = c
        .get_json("transport/auth/usrpwd/dictionary_file")
        .ok()
        .and_then(|j| serde_json::from_str::<Option<String>>(&j).ok().flatten())
    {
        std::fs::File::open(&dict).map_err(|e| {
            ServiceError::Options(format!(
                "{file}transport.auth.usrpwd.dictionary_file {dict:?}: {e} (Zenoh reads it from the working folder)"
            ))
        })?;
    }
    if o.senders == Senders::Authenticated {
        identity::check_config(&c, &o.name, &o.listen).map_err(|m| ServiceError::Options(format!("{file}{m}")))?;
    }
    Ok(c)
}

/// What the callbacks and the publishing thread share.
struct Shared {
    name: String,
    live: Arc<LiveSession>,
    stats: Mutex<Stats>,
    lease: Mutex<Lease>,
    order: Mutex<Order>,
    /// servo_cf updates waiting to reach the motors: (sequence, the put's stamp, s).
    pending: Mutex<VecDeque<(u64, f64)>>,
    status: Publisher<'static>,
    offset: f64,
    publish_hz: f64,
    telemetry: bool,
    lease_timeout: f64,
    measured_stiffness: Option<f64>,
    /// Scene commands go to a worker thread: loading and checking a scene can take a while,
    /// and Zenoh's callback thread must go on with the other commands meanwhile.
    scenes: Mutex<Option<std::sync::mpsc::SyncSender<(String, String)>>>,
    teleop: Option<Arc<crate::teleop::Teleop>>,
    senders: Senders,
    /// Held from a command's admission to its grant of the lease: two senders on a free lease
    /// would otherwise both be admitted and both applied, the second refused only afterwards.
    commanding: Mutex<()>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A running service. `stop` ends it and its session.
pub struct Service {
    shared: Arc<Shared>,
    session: Session,
    publisher: Option<JoinHandle<()>>,
    teleop_thread: Option<JoinHandle<()>>,
    halt: Arc<AtomicBool>,
    _subscribers: Vec<Subscriber<()>>,
    _queryables: Vec<Queryable<()>>,
    _token: zenoh::liveliness::LivelinessToken,
    pub warnings: Vec<String>,
    pub zid: String,
}

/// What a stopped service did, and its session's output.
pub struct Stopped {
    pub output: SessionOutput,
    pub summary: Value,
}

impl Service {
    /// Expose `live` on Zenoh.
    pub fn start(live: Arc<LiveSession>, o: &ServiceOptions) -> Result<Service, ServiceError> {
        let warnings = check_options(o)?;
        if let Some(cpu) = o.servo_cpu {
            // Threads inherit the mask of the thread that starts them: Zenoh's start from here.
            rcube_runtime::rt::avoid_cpu(cpu).map_err(|e| ServiceError::Options(format!("keeping off CPU {cpu}: {e}")))?;
        }
        let session = zenoh::open(zenoh_config(o)?).wait().map_err(zerr)?;
        let zid = session.zid().to_string();
        let k = |suffix: &str| key(&o.name, suffix);
        let status = session
            .declare_publisher(k(keys::STATUS))
            .encoding(Encoding::APPLICATION_JSON)
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(zerr)?;
        let teleop = match &o.teleop {
            Some(tc) => {
                // Express: each sample leaves at once, not batched with others.
                let p = session
                    .declare_publisher(k(keys::TELEOP_MASTER))
                    .congestion_control(CongestionControl::Drop)
                    .priority(Priority::RealTime)
                    .express(true)
                    .wait()
                    .map_err(zerr)?;
                Some(Arc::new(crate::teleop::Teleop::new(*tc, p)))
            }
            None => None,
        };
        let shared = Arc::new(Shared {
            name: o.name.clone(),
            live: live.clone(),
            stats: Mutex::new(Stats::default()),
            lease: Mutex::new(Lease::new(o.lease_timeout)),
            order: Mutex::new(Order::default()),
            pending: Mutex::new(VecDeque::new()),
            status,
            offset: publish::realtime_offset(),
            publish_hz: o.publish_hz,
            telemetry: o.telemetry,
            lease_timeout: o.lease_timeout,
            measured_stiffness: o.measured_stiffness,
            scenes: Mutex::new(None),
            teleop,
            senders: o.senders,
            commanding: Mutex::new(()),
        });
        let (tx, rx) = std::sync::mpsc::sync_channel::<(String, String)>(1);
        *lock(&shared.scenes) = Some(tx);
        {
            let sh = shared.clone();
            std::thread::Builder::new()
                .name("rcube-scenes".into())
                .spawn(move || {
                    while let Ok((sender, text)) = rx.recv() {
                        // A scene that panics the loader is refused like any bad scene, and the
                        // thread goes on to the next (the loop's table is untouched: a scene goes
                        // in only once it is built).
                        let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                            sh.live.set_scene(&text, FieldParams::default(), PassivityPolicy::Refuse)
                        }));
                        match loaded {
                            Ok(Ok(_)) => *lock(&sh.stats).applied.entry(keys::SCENE).or_insert(0) += 1,
                            Ok(Err(e)) => drop_cmd(&sh, keys::SCENE, &sender, session_drop(&e), &e.message),
                            Err(p) => {
                                let why = p
                                    .downcast_ref::<&str>()
                                    .map(|s| s.to_string())
                                    .or_else(|| p.downcast_ref::<String>().cloned())
                                    .unwrap_or_else(|| "no message".into());
                                let cause = DropCause::Session(rcube_runtime::live::Cause::BadScene);
                                drop_cmd(
                                    &sh,
                                    keys::SCENE,
                                    &sender,
                                    cause,
                                    &format!("the scene failed to load (an internal error: {why})"),
                                );
                            }
                        }
                    }
                })
                .map_err(|e| ServiceError::Options(format!("the scene thread: {e}")))?;
        }
        // Authenticated senders command under `from/<principal>/`; the plain keys are still
        // listened to, to tell a client there why its commands are refused.
        let keys_of = |suffix: &str| {
            let mut v = vec![k(suffix)];
            if o.senders == Senders::Authenticated {
                v.push(identity::key_from(&o.name, "*", suffix));
            }
            v
        };
        let mut subscribers = Vec::new();
        for suffix in [keys::SERVO_CF, keys::SERVO_CP, keys::SCENE, keys::STATE_COMMAND, keys::PRESS] {
            for ke in keys_of(suffix) {
                let sh = shared.clone();
                let sub =
                    session.declare_subscriber(ke).callback(move |s: Sample| command(&sh, suffix, &s)).wait().map_err(zerr)?;
                subscribers.push(sub);
            }
        }
        if shared.teleop.is_some() {
            for ke in keys_of(keys::TELEOP_SLAVE) {
                let sh = shared.clone();
                let sub =
                    session.declare_subscriber(ke).callback(move |s: Sample| teleop_sample(&sh, &s)).wait().map_err(zerr)?;
                subscribers.push(sub);
            }
        }
        let mut queryables = Vec::new();
        for suffix in [keys::INFO, keys::MODEL, keys::SCENE_INFO, keys::LEASE, keys::STATS] {
            let ke = if suffix == keys::LEASE { keys_of(suffix) } else { vec![k(suffix)] };
            for ke in ke {
                let sh = shared.clone();
                let q = session.declare_queryable(ke).callback(move |q: Query| answer(&sh, suffix, &q)).wait().map_err(zerr)?;
                queryables.push(q);
            }
        }
        let token = session.liveliness().declare_token(k(keys::ALIVE)).wait().map_err(zerr)?;
        let halt = Arc::new(AtomicBool::new(false));
        let publisher = {
            let (sh, halt, session) = (shared.clone(), halt.clone(), session.clone());
            let telemetry = if o.telemetry { live.take_telemetry() } else { None };
            std::thread::Builder::new()
                .name("rcube-publish".into())
                .spawn(move || publish_loop(&sh, &session, &halt, telemetry))
                .map_err(|e| ServiceError::Options(format!("the publishing thread: {e}")))?
        };
        let teleop_thread = match &shared.teleop {
            Some(t) => {
                let (t, live, halt) = (t.clone(), live.clone(), halt.clone());
                Some(
                    std::thread::Builder::new()
                        .name("rcube-teleop".into())
                        .spawn(move || t.run(&live, &halt))
                        .map_err(|e| ServiceError::Options(format!("the teleoperation thread: {e}")))?,
                )
            }
            None => None,
        };
        Ok(Service {
            shared,
            session,
            publisher: Some(publisher),
            teleop_thread,
            halt,
            _subscribers: subscribers,
            _queryables: queryables,
            _token: token,
            warnings,
            zid,
        })
    }

    /// The service's counts now (what `stats` answers).
    pub fn stats(&self) -> Value {
        stats_json(&self.shared)
    }

    /// Whether the live session has ended (its duration, or a stop).
    pub fn finished(&self) -> bool {
        self.shared.live.finished()
    }

    pub fn live(&self) -> &Arc<LiveSession> {
        &self.shared.live
    }

    /// Stop: the live session stops as `rcube run` does (the force ramps out, the compensation
    /// is held, the device disabled); the service leaves the network; the summary.
    pub fn stop(mut self) -> Result<Stopped, rcube_runtime::RuntimeError> {
        // The device first: the stop's ramps run whatever a client's command is doing (the
        // shutdown takes no command lock).
        let output = self.shared.live.shutdown();
        self.halt.store(true, Ordering::Release);
        if let Some(p) = self.publisher.take() {
            let _ = p.join();
        }
        if let Some(p) = self.teleop_thread.take() {
            let _ = p.join();
        }
        lock(&self.shared.scenes).take();
        let stats = stats_json(&self.shared);
        let Service { session, _subscribers, _queryables, _token, .. } = self;
        drop((_subscribers, _queryables, _token));
        let _ = session.close().wait();
        let output = output?;
        let watchdog_trips = output.faults.iter().filter(|f| f.kind == FaultKind::Watchdog).count();
        let mut summary = stats;
        summary["watchdog_trips"] = json!(watchdog_trips);
        Ok(Stopped { output, summary })
    }
}

fn stats_json(sh: &Shared) -> Value {
    let lease = lock(&sh.lease);
    let holder = lease.holder(Instant::now()).map(str::to_string);
    let mut v = lock(&sh.stats).to_json(lease.changes, holder.as_deref());
    drop(lease);
    if let Some(t) = &sh.teleop {
        v["teleop"] = t.to_json();
    }
    v
}

/// A teleoperation slave's sample: within the size of a command, from the lease's holder (the
/// slave takes the lease like any commander), then the link's own checks.
fn teleop_sample(sh: &Shared, s: &Sample) {
    let key = keys::TELEOP_SLAVE;
    let Some(t) = &sh.teleop else { return };
    *lock(&sh.stats).received.entry(key).or_insert(0) += 1;
    let sender = match sender_of(sh, key, s) {
        Ok(sender) => sender,
        Err((why, m)) => return drop_cmd(sh, key, checks::ANONYMOUS, why, &m),
    };
    let bytes = s.payload().to_bytes();
    if bytes.len() > MAX_COMMAND_BYTES {
        t.state.lock().unwrap_or_else(|e| e.into_inner()).port.malformed();
        let m = format!("a payload of {} bytes: {key} takes at most {MAX_COMMAND_BYTES}", bytes.len());
        return drop_cmd(sh, key, &sender, DropCause::Malformed, &m);
    }
    // (The lease's lock is let go before the refusal, which takes it again to name the holder.)
    let _one = lock(&sh.commanding);
    let now = Instant::now();
    let permitted = lock(&sh.lease).permits(&sender, now);
    if let Err(holder) = permitted {
        let m = format!("the lease is held by {holder}: wait for it to lapse, or take it over");
        return drop_cmd(sh, key, &sender, DropCause::NotOwner, &m);
    }
    match t.receive(&bytes) {
        // Applied: only then does the sample take (or renew) the lease; one that does not decode
        // or is refused is no bid for it.
        Ok(()) => {
            let _ = lock(&sh.lease).command(&sender, now);
            *lock(&sh.stats).applied.entry(key).or_insert(0) += 1
        }
        // (Counted by the link by cause; the status says why, at most once per cause a second.)
        Err(e) => {
            let why = match e {
                SampleDrop::Refused(Refused::OutOfOrder) => DropCause::OutOfOrder,
                SampleDrop::Refused(Refused::Malformed | Refused::Stale) | SampleDrop::Undecodable => DropCause::Malformed,
            };
            *lock(&sh.stats).dropped.entry(why).or_insert(0) += 1;
        }
    }
}

/// The sender of a sample on the command `suffix`. Named senders: its attachment's
/// `sender=ID`, else the Zenoh session that stamped it, else anonymous. Authenticated ones: the
/// principal of its key (`from/<principal>/`); on a plain key, refused.
fn sender_of(sh: &Shared, suffix: &str, s: &Sample) -> Result<String, Refusal> {
    if sh.senders == Senders::Authenticated {
        return authenticated(sh, suffix, s.key_expr().as_str());
    }
    let att = s.attachment().map(|a| a.to_bytes().into_owned());
    let named = checks::sender(att.as_deref());
    if named != checks::ANONYMOUS {
        return Ok(named);
    }
    Ok(s.timestamp()
        .and_then(|ts| {
            let id = ts.get_id();
            ZenohId::try_from(&id.to_le_bytes()[..id.size()]).ok()
        })
        .map_or(named, |z| z.to_string()))
}

/// The principal of a key under `from/<principal>/`, or the refusal of a plain key.
fn authenticated(sh: &Shared, suffix: &str, key: &str) -> Result<String, Refusal> {
    identity::principal(key, &sh.name, suffix).map(str::to_string).ok_or_else(|| {
        let m = format!(
            "this service takes commands only from authenticated senders, on {}",
            identity::key_from(&sh.name, "<principal>", suffix)
        );
        (DropCause::Unauthenticated, m)
    })
}

fn drop_cmd(sh: &Shared, key: &'static str, sender: &str, why: DropCause, message: &str) {
    *lock(&sh.stats).dropped.entry(why).or_insert(0) += 1;
    let holder = lock(&sh.lease).holder(Instant::now()).map(str::to_string);
    let status = json!({
        "key": key, "sender": sender, "accepted": false, "cause": why.name(), "message": message, "lease_holder": holder,
    });
    let _ = sh.status.put(status.to_string()).wait();
}

fn session_drop(e: &CommandError) -> DropCause {
    DropCause::Session(e.cause)
}

/// One command: decoded, its frame and order checked, the lease, then the live session.
fn command(sh: &Shared, key: &'static str, s: &Sample) {
    *lock(&sh.stats).received.entry(key).or_insert(0) += 1;
    let sender = match sender_of(sh, key, s) {
        Ok(sender) => sender,
        Err((why, m)) => return drop_cmd(sh, key, checks::ANONYMOUS, why, &m),
    };
    let bytes = s.payload().to_bytes();
    let result = decode(key, &bytes).and_then(|(frame, cmd)| {
        // Decoded and checked without the lease first, and applied before it is taken: a
        // malformed or refused message (a NaN force, a scene that does not load) is no bid for
        // it and does not keep it.
        let stamp = cmd.stamp();
        let _one = lock(&sh.commanding);
        let now = Instant::now();
        admit(sh, key, &sender, stamp, now)?;
        let acted = apply(sh, &sender, frame, cmd)?;
        lock(&sh.lease).command(&sender, now).map_err(not_owner)?;
        Ok(acted.then_some(stamp))
    });
    match result {
        Ok(Some(stamp)) => {
            if let Some(t) = stamp {
                lock(&sh.order).applied(&sender, key, t);
            }
            *lock(&sh.stats).applied.entry(key).or_insert(0) += 1;
        }
        Ok(None) => {}
        Err((why, message)) => drop_cmd(sh, key, &sender, why, &message),
    }
}

/// A command, decoded.
enum Cmd {
    Force([f64; 3], Time),
    Hold([f64; 3], Time),
    Scene(String),
    Move(crate::moves::Move),
    State(String),
    Press(Vec<bool>),
}

impl Cmd {
    /// The stamp of a stamped command (a force, a hold): they are kept in order per sender.
    fn stamp(&self) -> Option<Time> {
        match self {
            Cmd::Force(_, t) | Cmd::Hold(_, t) => Some(*t),
            _ => None,
        }
    }
}

/// Why a command was dropped, and the message its sender is told.
type Refusal = (DropCause, String);

/// The command `bytes` on `key`, decoded and checked for what needs no lease: the size, the
/// type, the frame, a state command's name, a scene's text, a stamp's nanoseconds.
fn decode(key: &'static str, bytes: &[u8]) -> Result<(Frame, Cmd), Refusal> {
    let most = if key == keys::SCENE { MAX_SCENE_BYTES } else { MAX_COMMAND_BYTES };
    if bytes.len() > most {
        return Err((DropCause::Malformed, format!("a payload of {} bytes: {key} takes at most {most}", bytes.len())));
    }
    let (frame, frame_id, cmd) = parse(key, bytes).map_err(|e| (DropCause::Malformed, e.to_string()))?;
    let Some(frame) = frame else {
        if key == keys::PRESS {
            return Err((DropCause::WrongType, "press: buttons are 0 or 1, and no axes".into()));
        }
        return Err((DropCause::WrongType, format!("frame_id {:?}: commands are in \"world\" or \"device\"", shown(&frame_id))));
    };
    match &cmd {
        Cmd::State(c) if !info::STATE_COMMANDS.contains(&c.as_str()) => {
            return Err((
                DropCause::WrongType,
                format!("state_command {:?}: one of {}", shown(c), info::STATE_COMMANDS.join(", ")),
            ));
        }
        // The host's files are not the network's to read: scenes come as their text.
        Cmd::Scene(text) if !text.contains('\n') && text.trim_end().ends_with(".toml") => {
            let m = format!(
                "scene {:?}: a scene file is sent as its text, not its path (the service reads no file for a client)",
                shown(text)
            );
            return Err((DropCause::Session(rcube_runtime::live::Cause::BadScene), m));
        }
        _ => {}
    }
    if cmd.stamp().is_some_and(|t| t.nanosec >= 1_000_000_000) {
        return Err((DropCause::Malformed, "a stamp whose nanosec is not below 1e9".into()));
    }
    Ok((frame, cmd))
}

/// The message on `key` as its type (the key table's), with its frame (None: not one a
/// command may be in) and frame id.
fn parse(key: &'static str, bytes: &[u8]) -> Result<(Option<Frame>, String, Cmd), msgs::DecodeError> {
    match key {
        keys::SERVO_CF => msgs::decode::<WrenchStamped>(bytes, "geometry_msgs/msg/WrenchStamped")
            .map(|m| (checks::frame(&m.header.frame_id), m.header.frame_id, Cmd::Force(m.wrench.force.into(), m.header.stamp))),
        keys::SERVO_CP => msgs::decode::<PoseStamped>(bytes, "geometry_msgs/msg/PoseStamped")
            .map(|m| (checks::frame(&m.header.frame_id), m.header.frame_id, Cmd::Hold(m.pose.position.into(), m.header.stamp))),
        keys::SCENE => msgs::decode::<StringMsg>(bytes, "std_msgs/msg/String").and_then(|m| {
            // A JSON object is a driven object's pose update (`moves`), anything else a scene.
            let cmd = if crate::moves::is_move(&m.data) { Cmd::Move(crate::moves::parse(&m.data)?) } else { Cmd::Scene(m.data) };
            Ok((Some(Frame::World), String::new(), cmd))
        }),
        keys::PRESS => msgs::decode::<Joy>(bytes, "sensor_msgs/msg/Joy").map(|m| {
            // Each entry 0 or 1: anything else is no button state (the frame's None).
            let ok = m.buttons.iter().all(|&b| b == 0 || b == 1) && m.axes.is_empty();
            (ok.then_some(Frame::World), String::new(), Cmd::Press(m.buttons.iter().map(|&b| b == 1).collect()))
        }),
        _ => msgs::decode::<StringMsg>(bytes, "std_msgs/msg/String")
            .map(|m| (Some(Frame::World), String::new(), Cmd::State(m.data))),
    }
}

/// A command from `sender` may act: a stamped one is newer than the last applied from the
/// same sender on the same key (while it holds the lease), and the sender holds the lease or
/// takes it.
fn admit(sh: &Shared, key: &'static str, sender: &str, stamp: Option<Time>, now: Instant) -> Result<(), Refusal> {
    if let Some(t) = stamp {
        let holds = lock(&sh.lease).holder(now) == Some(sender);
        let mut order = lock(&sh.order);
        if !holds {
            order.forget(sender);
        }
        let in_order = order.in_order(sender, key, t);
        drop(order);
        if !in_order {
            return Err((DropCause::OutOfOrder, "stamped before the newest command already applied from this sender".into()));
        }
    }
    let permitted = lock(&sh.lease).permits(sender, now);
    permitted.map_err(not_owner)
}

fn not_owner(holder: String) -> Refusal {
    (DropCause::NotOwner, format!("the lease is held by {holder}: wait for it to lapse, or take it over"))
}

/// The command on the live session: true where it acted, false where it was queued (a scene,
/// loaded and counted by the scene thread).
fn apply(sh: &Shared, sender: &str, frame: Frame, cmd: Cmd) -> Result<bool, Refusal> {
    let dev = sh.live.device().clone();
    let to_world = |v: [f64; 3]| -> [f64; 3] {
        match frame {
            Frame::World => v,
            Frame::Device => (dev.c_wr * Vector3::from(v)).into(),
        }
    };
    let result: Result<(), CommandError> = match cmd {
        Cmd::Force(f, t) => sh.live.set_force(to_world(f)).map(|seq| {
            let mut p = lock(&sh.pending);
            if p.len() > 1024 {
                p.pop_front();
            }
            p.push_back((seq, t.secs()));
        }),
        Cmd::Hold(p, _) => sh.live.hold(to_world(p), None, None),
        Cmd::Press(b) => sh.live.press(&b),
        Cmd::Move(m) => {
            let orientation = m.orientation.map(|[w, x, y, z]| Quaternion::new(w, x, y, z));
            sh.live.move_object(&m.object, Vector3::from(m.position), orientation, m.velocity.map(Vector3::from))
        }
        Cmd::Scene(text) => {
            // Counted when it is loaded (or refused) by the scene thread, not here.
            let queued = lock(&sh.scenes).as_ref().map(|tx| tx.try_send((sender.to_string(), text)));
            return match queued {
                Some(Ok(())) => Ok(false),
                _ => Err((
                    DropCause::Session(rcube_runtime::live::Cause::Refused),
                    "a scene is still loading: send it again".into(),
                )),
            };
        }
        Cmd::State(c) => match c.as_str() {
            "enable" | "resume" => sh.live.set_mode(Mode::Enabled),
            "disable" => sh.live.set_mode(Mode::Disabled),
            "pause" => sh.live.set_mode(Mode::Paused),
            "clear" => sh.live.clear(),
            "gravity_compensation_on" => sh.live.set_gravity_compensation(true),
            "gravity_compensation_off" => sh.live.set_gravity_compensation(false),
            _ => sh.live.release(),
        },
    };
    result.map(|()| true).map_err(|e| (session_drop(&e), e.message))
}

fn answer(sh: &Shared, suffix: &'static str, q: &Query) {
    let value = match suffix {
        keys::INFO => info::info(
            &sh.live,
            &InfoArgs {
                name: &sh.name,
                publish_hz: sh.publish_hz,
                lease_timeout: sh.lease_timeout,
                telemetry: sh.telemetry,
                backend: sh.live.backend(),
                measured_stiffness: sh.measured_stiffness,
            },
        ),
        keys::MODEL => info::model(sh.live.device(), &sh.live.state()),
        keys::SCENE_INFO => sh.live.scene().map_or(Value::Null, |s| rcube_runtime::render::drawing(&s)),
        keys::LEASE => {
            let take = q.payload().map(|p| p.to_bytes().into_owned()).is_some_and(|b| b == b"take");
            let sender = match sh.senders {
                Senders::Named => Ok(checks::sender(q.attachment().map(|a| a.to_bytes().into_owned()).as_deref())),
                Senders::Authenticated => authenticated(sh, keys::LEASE, q.key_expr().as_str()),
            };
            let sender = match sender {
                Ok(s) => s,
                // Anyone may ask who holds it; only an authenticated sender may take it.
                Err((_, m)) if take => {
                    let _ = q.reply_err(json!({"taken": false, "message": m}).to_string()).wait();
                    return;
                }
                Err(_) => checks::ANONYMOUS.to_string(),
            };
            let _one = take.then(|| lock(&sh.commanding));
            let now = Instant::now();
            let mut lease = lock(&sh.lease);
            if take && lease.holder(now).is_some_and(|h| h != sender) {
                // Taken from another holder: the loop blends from its force to the taker's, so
                // that the hand never feels the jump between the two (`TAKEOVER_RAMP`).
                let _ = sh.live.hand_over();
            }
            if take {
                lease.take(&sender, now);
            }
            json!({"holder": lease.holder(now), "remaining_s": lease.remaining(now), "changes": lease.changes, "taken": take})
        }
        _ => stats_json(sh),
    };
    let _ = q.reply(q.key_expr().clone(), value.to_string()).encoding(Encoding::APPLICATION_JSON).wait();
}

fn declare<'a>(session: &'a Session, name: &str, suffix: &str, enc: Encoding) -> Option<Publisher<'a>> {
    session
        .declare_publisher(key(name, suffix))
        .encoding(enc)
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .ok()
}

/// The publishing thread: the latest state at the publish rate, on an absolute schedule; the
/// servo_cf latencies as their ticks appear; the telemetry in batches.
fn publish_loop(sh: &Shared, session: &Session, halt: &AtomicBool, mut telemetry: Option<rtrb::Consumer<TickRecord>>) {
    let cdr = Encoding::APPLICATION_CDR;
    let names = [
        keys::MEASURED_CP,
        keys::MEASURED_CV,
        keys::MEASURED_CF,
        keys::MEASURED_JS,
        keys::OPERATING_STATE,
        keys::MOTOR_THERMAL,
        keys::BUTTONS,
    ];
    let pubs: Vec<Option<Publisher>> = names.iter().map(|n| declare(session, &sh.name, n, cdr.clone())).collect();
    let tele = telemetry.as_ref().and(declare(session, &sh.name, keys::TELEMETRY, Encoding::APPLICATION_JSON));
    let view = declare(session, &sh.name, keys::VIEW, Encoding::APPLICATION_JSON);
    let view_every = view_every(sh.publish_hz);
    let mut published = 0u64;
    let mut batch: Vec<TickRecord> = Vec::with_capacity(rcube_runtime::record::BATCH);
    let period = Duration::from_secs_f64(1.0 / sh.publish_hz);
    let dev = sh.live.device().clone();
    let mut next = Instant::now();
    let mut last_tick = None;
    while !halt.load(Ordering::Acquire) {
        // One state published; a panic in it (a bug, never the device's state) is counted and
        // the next period goes on: the clients' view of the device must not end with it.
        let step = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> bool {
            next += period;
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            } else if now - next > 10 * period {
                next = now; // after a stall, do not burst to catch up
            }
            let st = sh.live.state();
            if st.written_ns == 0 {
                return true;
            }
            settle_latencies(sh, &st);
            if let (Some(ring), Some(p)) = (telemetry.as_mut(), tele.as_ref()) {
                while let Ok(r) = ring.pop() {
                    batch.push(r);
                    if batch.len() == rcube_runtime::record::BATCH {
                        let _ = p.put(TickRecord::batch_json(&batch).to_string()).wait();
                        batch.clear();
                    }
                }
            }
            if last_tick == Some(st.rec.tick) {
                if sh.live.finished() {
                    return false;
                }
                return true;
            }
            last_tick = Some(st.rec.tick);
            let t = publish::stamp(&st, sh.offset);
            let payloads = [
                msgs::encode(&publish::measured_cp(&st, t)),
                msgs::encode(&publish::measured_cv(&st, t)),
                msgs::encode(&publish::measured_cf(&st, t)),
                msgs::encode(&publish::measured_js(&st, t)),
                msgs::encode(&publish::operating_state(&st, t)),
                msgs::encode(&publish::motor_thermal(&dev, &st, t)),
                msgs::encode(&publish::buttons(&dev, &st, t)),
            ];
            let view_msg = published.is_multiple_of(view_every).then(|| view_json(sh, &st, t));
            published += 1;
            let mut stats = lock(&sh.stats);
            for ((name, p), payload) in names.iter().zip(&pubs).zip(payloads) {
                match p.as_ref().map(|p| p.put(payload).wait()) {
                    Some(Ok(())) => *stats.sent.entry(name).or_insert(0) += 1,
                    _ => stats.publish_errors += 1,
                }
            }
            if let Some(msg) = view_msg {
                match view.as_ref().map(|p| p.put(msg.to_string()).wait()) {
                    Some(Ok(())) => *stats.sent.entry(keys::VIEW).or_insert(0) += 1,
                    _ => stats.publish_errors += 1,
                }
            }
            true
        }));
        match step {
            Ok(true) => {}
            Ok(false) => break,
            Err(_) => lock(&sh.stats).publish_panics += 1,
        }
    }
}

/// What a view draws from beyond the state keys: the whole tick record, the scene's identity
/// (a new id: query `scene_info`), the hold, the loop's recent lateness.
fn view_json(sh: &Shared, st: &rcube_runtime::live::LiveState, t: msgs::Time) -> Value {
    let scene = sh.live.scene();
    json!({
        "format_version": 1,
        "stamp_s": t.secs(),
        "record": st.rec.row_json(),
        "operating_state": st.operating_state().name(),
        "faults": FaultKind::from_bits(st.rec.latched_faults).map(|k| k.name()).collect::<Vec<_>>(),
        "scene_id": scene.as_ref().map(|s| s.id()),
        "scene_name": scene.as_ref().map(|s| s.name().to_string()),
        "gravity_compensation": st.gravity_compensation,
        "hold_anchor_w": st.hold_anchor,
        "hold_target_w": sh.live.hold_target(),
        "late_peak_s": st.late_peak,
        "late_window_ticks": rcube_runtime::live::LATE_WINDOW,
    })
}

/// The servo_cf updates the loop has applied: their latency from the put's stamp to the first
/// torque written with them (same host clocks; others are not counted).
fn settle_latencies(sh: &Shared, st: &rcube_runtime::live::LiveState) {
    let mut pending = lock(&sh.pending);
    while let Some(&(seq, stamp)) = pending.front() {
        if seq > st.external_seq || st.external_seq == u64::MAX {
            break;
        }
        pending.pop_front();
        if seq == st.external_seq {
            let latency = st.external_applied_ns as f64 * 1e-9 + sh.offset - stamp;
            if (0.0..1.0).contains(&latency) {
                lock(&sh.stats).command_latency.add(latency);
            }
        }
    }
}
