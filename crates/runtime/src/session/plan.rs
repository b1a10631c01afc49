//! From a session's configuration to what the loop runs on: every setting checked (an error
//! names it), the scene table the loop indexes (scenes loaded once, before the loop), and the
//! loop's parameters at the start and at each schedule entry.

use std::collections::HashMap;
use std::sync::Arc;

use rcube_model::{shown, Device, SettingError};

use crate::config::{SessionConfig, EXTERNAL};
use crate::control::{ControlParams, External};
use crate::error::RuntimeError;
use crate::safety::SafetyConfig;
use rcube_render::{shipped, FieldParams, Scene};

/// The scenes of a session and the loop's parameters over time.
pub struct Plan {
    pub scenes: Vec<Arc<Scene>>,
    /// Whether each scene is checked for passivity (all are: the built-in force fields' springs
    /// and dampers too, with the velocity estimator's factor on their damping).
    pub checked: Vec<bool>,
    pub initial: ControlParams,
    /// (session time, parameters from then on), in time order.
    pub schedule: Vec<(f64, ControlParams)>,
    /// The table's keys (scene name, parameters' bits) and their indices.
    pub(crate) keys: Vec<((String, [u64; 6]), u16)>,
}

/// The scene names a session takes, for messages: built-in, shipped, `external`.
pub fn scene_names() -> String {
    let mut names = shipped::scene_names();
    names.push(EXTERNAL);
    names.join(", ")
}

/// A shipped scene by name, or a scene file (a path ending `.toml`); errors name the file,
/// the object or field and the key, or list the names.
pub fn load_scene(spec: &str) -> Result<Scene, RuntimeError> {
    if spec.ends_with(".toml") {
        return Ok(Scene::from_toml_file(std::path::Path::new(spec))?);
    }
    Scene::shipped(spec).ok_or_else(|| {
        SettingError::new(
            "scene",
            format!("{spec:?}"),
            format!("unknown scene: use one of {}, or a scene file (FILE.toml)", scene_names()),
        )
        .into()
    })
}

/// A scene as a session names it: a built-in one with its parameters, `external`, a shipped
/// one or a scene file.
pub fn scene_of(spec: &str, params: &FieldParams) -> Result<Scene, RuntimeError> {
    let base = if spec == EXTERNAL { "free" } else { spec };
    match Scene::builtin(base, params) {
        Some(s) => Ok(s?),
        None => load_scene(base),
    }
}

/// The scene table: one entry per scene name and (for a built-in scene) parameter set, found
/// by the parameters' bits (a schedule may set thousands).
#[derive(Default)]
pub(crate) struct Table {
    index: HashMap<(String, [u64; 6]), u16>,
    pub(crate) plan_scenes: Vec<Arc<Scene>>,
    pub(crate) checked: Vec<bool>,
    /// A live session's bookkeeping: slots given up (to be reused), and when each was last
    /// asked for (to give up the least recently used when the table is full).
    free: Vec<u16>,
    used: Vec<u64>,
    clock: u64,
}

/// The parameters' bits, exactly: each value's bits, and which are set.
fn bits(p: &FieldParams) -> [u64; 6] {
    let a = p.anchor.unwrap_or([0.0; 3]).map(f64::to_bits);
    let set = u64::from(p.anchor.is_some()) | u64::from(p.stiffness.is_some()) << 1 | u64::from(p.damping.is_some()) << 2;
    [a[0], a[1], a[2], p.stiffness.map_or(0, f64::to_bits), p.damping.map_or(0, f64::to_bits), set]
}

impl Table {
    /// The table a plan starts with, for a live session to go on from.
    pub(crate) fn of(plan: &Plan) -> Table {
        let n = plan.scenes.len();
        let mut t =
            Table { plan_scenes: plan.scenes.clone(), checked: plan.checked.clone(), used: vec![0; n], ..Table::default() };
        for (key, i) in &plan.keys {
            t.index.insert(key.clone(), *i);
        }
        t
    }

    /// A scene text's key: its hash and length, not the text (a table of large texts would
    /// hold them all).
    fn text_key(text: &str) -> (String, [u64; 6]) {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        text.hash(&mut h);
        ("text:".to_string(), [h.finish(), text.len() as u64, 0, 0, 0, 0])
    }

    /// The table's index of the scene with these parameters, or of this scene text, if it has it.
    pub(crate) fn find(&mut self, name: &str, params: &FieldParams) -> Option<u16> {
        let base = if name == EXTERNAL { "free" } else { name };
        let found = self.index.get(&(base.to_string(), bits(params))).or_else(|| self.index.get(&Table::text_key(name))).copied();
        if let Some(i) = found {
            self.touch(i);
        }
        found
    }

    fn touch(&mut self, i: u16) {
        self.clock += 1;
        if let Some(u) = self.used.get_mut(i as usize) {
            *u = self.clock;
        }
    }

    /// The slots in use.
    pub(crate) fn len(&self) -> usize {
        self.plan_scenes.len() - self.free.len()
    }

    /// Put a scene in a free slot, or after the last.
    fn store(&mut self, key: (String, [u64; 6]), scene: Scene, checked: bool) -> Result<u16, RuntimeError> {
        let i = match self.free.pop() {
            Some(i) => {
                self.plan_scenes[i as usize] = Arc::new(scene);
                self.checked[i as usize] = checked;
                i
            }
            None => {
                let i = u16::try_from(self.plan_scenes.len()).map_err(|_| {
                    SettingError::new("schedule", "(65537 scenes)", "at most 65536 distinct scenes in one session")
                })?;
                self.plan_scenes.push(Arc::new(scene));
                self.checked.push(checked);
                self.used.push(0);
                i
            }
        };
        self.index.insert(key, i);
        self.touch(i);
        Ok(i)
    }

    /// A scene given as a scene file's text: its index (the same text, the same index).
    pub(crate) fn insert_text(&mut self, text: &str, scene: Scene) -> u16 {
        if let Some(i) = self.find(text, &FieldParams::default()) {
            return i;
        }
        self.store(Table::text_key(text), scene, true).expect("a live table stays far below 65536 slots")
    }

    /// Give up slot `i` (refused before the loop got it, or the least recently used of a full
    /// table): its keys are forgotten and the slot is reused by the next new scene.
    pub(crate) fn forget(&mut self, i: u16) {
        self.index.retain(|_, v| *v != i);
        if !self.free.contains(&i) {
            self.free.push(i);
        }
    }

    /// The least recently used slot other than `keep` (the one rendered now).
    pub(crate) fn least_used(&self, keep: u16) -> Option<u16> {
        (0..self.plan_scenes.len() as u16)
            .filter(|i| *i != keep && !self.free.contains(i))
            .min_by_key(|i| self.used.get(*i as usize).copied().unwrap_or(0))
    }

    /// The table's index of a scene with its parameters, loading it if new.
    pub(crate) fn index(&mut self, name: &str, params: FieldParams) -> Result<u16, RuntimeError> {
        let base = if name == EXTERNAL { "free" } else { name };
        let key = (base.to_string(), bits(&params));
        if let Some(&i) = self.index.get(&key) {
            self.touch(i);
            return Ok(i);
        }
        let allowed = shipped::params_of(base);
        if let Some(p) = params.names().find(|p| !allowed.contains(p)) {
            let value = match p {
                "anchor" => params.anchor.map(|a| format!("{a:?}")),
                "stiffness" => params.stiffness.map(shown),
                _ => params.damping.map(shown),
            };
            return Err(SettingError::new(p, value.unwrap_or_default(), format!("does not apply to the {name:?} scene")).into());
        }
        let scene = match Scene::builtin(base, &params) {
            Some(s) => s?,
            None => load_scene(base)?,
        };
        self.store(key, scene, true)
    }
}

/// The external force a scene starts with: zero for `external` (the watchdog then watches
/// it), none otherwise.
fn default_force(scene: &str) -> Option<[f64; 3]> {
    (scene == EXTERNAL).then_some([0.0; 3])
}

pub fn plan(dev: &Arc<Device>, cfg: &SessionConfig) -> Result<Plan, RuntimeError> {
    check(dev, cfg)?;
    let mut table = Table::default();
    let force = cfg.force.or(default_force(&cfg.scene));
    let initial = ControlParams {
        scene: table.index(&cfg.scene, cfg.params())?,
        external: force.map(|force| External { force, seq: 0, watchdog: None }),
        gravity_compensation: cfg.gravity_compensation,
        feedforward: cfg.feedforward,
        ..ControlParams::default()
    };
    // Entries in time order (the order given among equal times).
    let mut order: Vec<usize> = (0..cfg.schedule.len()).collect();
    order.sort_by(|&a, &b| cfg.schedule[a].t.total_cmp(&cfg.schedule[b].t).then(a.cmp(&b)));
    let (mut current, mut scene, mut params, mut force) = (initial, cfg.scene.clone(), cfg.params(), force);
    let mut seq = 0;
    let mut schedule = Vec::with_capacity(order.len());
    for i in order {
        let e = &cfg.schedule[i];
        let at = |err: RuntimeError| match err {
            RuntimeError::Setting(e) => RuntimeError::Setting(e.at(&format!("schedule[{i}]"))),
            other => other,
        };
        if !e.t.is_finite() || e.t < 0.0 {
            return Err(SettingError::new(format!("schedule[{i}].t"), shown(e.t), "finite and at least 0 s").into());
        }
        if e.t >= cfg.duration {
            return Err(SettingError::new(
                format!("schedule[{i}].t"),
                shown(e.t),
                format!("before the session's end ({} s)", shown(cfg.duration)),
            )
            .into());
        }
        if let Some(s) = &e.scene {
            if *s != scene {
                // A scene change starts from the new scene's defaults.
                params = FieldParams::default();
                force = default_force(s);
                scene = s.clone();
            }
        }
        params = e.params().over(params);
        if e.force.is_some() {
            force = e.force;
        }
        if e.force.is_some() || e.scene.is_some() {
            seq += 1;
        }
        current.scene = table.index(&scene, params).map_err(at)?;
        current.external = force.map(|force| External { force, seq, watchdog: None });
        current.gravity_compensation = e.gravity_compensation.unwrap_or(current.gravity_compensation);
        current.feedforward = e.feedforward.unwrap_or(current.feedforward);
        schedule.push((e.t, current));
    }
    // Every scene the session may render within the tick's budget at the rate.
    for s in &table.plan_scenes {
        rcube_render::cost::check_budget(s, cfg.servo.rate_hz)
            .map_err(|e| SettingError::new("scene", format!("{:?}", cfg.scene), e))?;
    }
    let keys = table.index.iter().map(|(k, i)| (k.clone(), *i)).collect();
    Ok(Plan { scenes: table.plan_scenes, checked: table.checked, initial, schedule, keys })
}

pub use crate::servo::RATE_RANGE;

/// Safety limits within what the device is rated for: a limit above the motors' rating, or an
/// infinite one, would switch the check off. The force ceiling is what the peak torque gives
/// at the handle through one leg at θ = 0 (peak / l_i1), the speed ceiling the motors' top
/// speed there (ω_max l_i1). Without a `[motors]` section, the torque limit itself rates them.
fn check_ratings(dev: &Device, s: &SafetyConfig) -> Result<(), SettingError> {
    let l1 = (0..3).map(|i| dev.params.legs[i].l1).fold(f64::INFINITY, f64::min);
    let (peak, speed, rated) = match &dev.params.motors {
        Some(m) => (m.peak_torque, m.max_speed, "the motors' peak torque"),
        None => (s.max_torque.iter().copied().fold(0.0, f64::max), f64::INFINITY, "the torque limit"),
    };
    for (i, t) in s.max_torque.iter().enumerate() {
        if *t > peak {
            return Err(SettingError::new(
                "safety.max_torque",
                format!("[{}]", s.max_torque.map(shown).join(", ")),
                format!("at most {rated}, {peak} N·m, for each motor: motor {}'s {t} N·m is over", i + 1),
            ));
        }
    }
    let ceiling = peak / l1;
    if s.max_force.is_nan() || s.max_force > ceiling {
        return Err(SettingError::new(
            "safety.max_force",
            shown(s.max_force),
            format!("at most what {rated} gives at the handle, {ceiling:.1} N"),
        ));
    }
    let top = speed * l1;
    if !s.max_velocity.is_finite() || s.max_velocity > top {
        return Err(SettingError::new(
            "safety.max_velocity",
            shown(s.max_velocity),
            format!("finite and at most the motors' top speed at the handle, {top:.2} m/s"),
        ));
    }
    // The acceleration bound may be raised for a stronger hand than the model allows for, but
    // not so far that a glitch of many counts passes as motion.
    let bound = crate::safety::acceleration_bound(dev);
    if s.max_joint_acceleration > 10.0 * bound {
        return Err(SettingError::new(
            "safety.max_joint_acceleration",
            shown(s.max_joint_acceleration),
            format!("at most ten times what the motors and a hand can give, {:.3e} rad/s²", 10.0 * bound),
        ));
    }
    Ok(())
}

/// The most ticks one session runs (a day at 2 kHz, 5.5 hours at 10 kHz).
pub const MAX_TICKS: f64 = 2e8;

/// Every setting of a session in range, or the refusal naming it: nothing runs otherwise.
/// The schema's own rules first (types and ranges, `schema::validate`: a configuration built
/// in code is held to them too), then those that depend on the device or on several settings.
pub fn check(dev: &Arc<Device>, cfg: &SessionConfig) -> Result<(), SettingError> {
    crate::schema::validate(&SessionConfig::type_schema(), &cfg.to_json())?;
    cfg.servo.estimator().check(cfg.servo.rate_hz).map_err(|e| e.at("servo.velocity"))?;
    if let Some(c) = cfg.servo.acceleration_cutoff_hz {
        if c >= cfg.servo.rate_hz / 2.0 {
            return Err(SettingError::new(
                "servo.acceleration_cutoff_hz",
                shown(c),
                format!("below half the rate, {} Hz (the feed-forward's acceleration low-pass)", shown(cfg.servo.rate_hz / 2.0)),
            ));
        }
    }
    let ticks = cfg.duration * cfg.servo.rate_hz;
    if ticks > MAX_TICKS {
        return Err(SettingError::new(
            "duration",
            shown(cfg.duration),
            format!(
                "duration × rate at most {MAX_TICKS:.0e} ticks: {ticks:.3e} ticks at {} Hz are too many",
                shown(cfg.servo.rate_hz)
            ),
        ));
    }
    if let Some(z) = &cfg.zwidth {
        z.check().map_err(|e| e.at("zwidth"))?;
        if z.rate_hz != cfg.servo.rate_hz {
            return Err(SettingError::new(
                "zwidth.rate_hz",
                shown(z.rate_hz),
                format!("the servo rate, {} Hz: a Z-width holds at the rate it was measured at", shown(cfg.servo.rate_hz)),
            ));
        }
    }
    cfg.backend.check(&rcube_hal::Context { dev, rate_hz: cfg.servo.rate_hz, duration: cfg.duration })?;
    cfg.safety.check().map_err(|e| e.at("safety"))?;
    check_ratings(dev, &cfg.safety)?;
    // Soft walls as deep as half the workspace would push everywhere.
    let half = dev.min_half_side();
    if cfg.safety.wall_margin >= half {
        return Err(SettingError::new(
            "safety.wall_margin",
            shown(cfg.safety.wall_margin),
            format!("less than half the workspace's side, {half:.4} m (the soft walls would cover it all)"),
        ));
    }
    // A start force above the limit would start every scene in full: the start's check off.
    let s = &cfg.safety;
    if s.start_force.is_finite() && s.start_force > s.max_force {
        return Err(SettingError::new(
            "safety.start_force",
            shown(s.start_force),
            format!("at most max_force, {} N, or inf (ramp the scene in)", shown(s.max_force)),
        ));
    }
    // An anchor outside the workspace pulls the handle into its soft walls.
    let reach = half * 3f64.sqrt();
    let anchors = std::iter::once(("anchor".to_string(), cfg.anchor))
        .chain(cfg.schedule.iter().enumerate().map(|(i, e)| (format!("schedule[{i}].anchor"), e.anchor)));
    for (key, a) in anchors {
        if let Some(a) = a.filter(|a| a.iter().map(|x| x * x).sum::<f64>().sqrt() > reach) {
            return Err(SettingError::new(
                key,
                format!("[{}]", a.map(shown).join(", ")),
                format!("within the workspace, at most {reach:.4} m from its centre"),
            ));
        }
    }
    Ok(())
}
