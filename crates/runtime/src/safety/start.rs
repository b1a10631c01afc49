//! How force starts, at the session's start and whenever it is rearmed (after a pause, a
//! disable, an open presence switch or a clear). A scene with objects and no spring-like field
//! waits for a small force, as CHAI3D's tools do: its force is off until the first tick it
//! asks for at most `start_force`, and on in full from then. A proxy starts where the handle
//! is, so that is usually the first tick: what matters is that the objects are not ramped. A
//! scene with a field that has a stiffness (a spring to an anchor, a magnet), whose force may
//! never be small, and the fields alone, ramp in over `ramp_in` instead: they pull a displaced
//! handle back, gently. A ramp would not do for a wall: one growing under a hand already in it
//! stores energy the hand never put in, and gives it back. Engaged at a small force, the step
//! is at most `start_force` and the energy it stores at most start_force² / 2k. The external
//! force ramps in over `ramp_in` in time.

use super::config::SafetyConfig;
use super::limits::over_limit;

/// How the scene's force starts.
#[derive(Clone, Copy, Debug, PartialEq)]
enum SceneStart {
    /// Ramped in over `ramp_in` from this time (s).
    Ramp(f64),
    /// On in full: its force was small when it engaged.
    Engaged,
}

#[derive(Clone, Debug, Default)]
pub struct Start {
    /// When force started (session s).
    pub at: Option<f64>,
    /// How the scene's force started: None while it waits for a small force.
    scene: Option<SceneStart>,
}

impl Start {
    /// Start afresh at `time`.
    pub fn rearm(&mut self, time: f64) {
        self.at = Some(time);
        self.scene = None;
    }

    /// The scales at `time` of the scene's force `scene` (`contact`: a scene that waits for a
    /// small force) and of the external force.
    pub fn scales(&mut self, cfg: &SafetyConfig, time: f64, scene: &[f64; 3], contact: bool) -> (f64, f64) {
        let t0 = *self.at.get_or_insert(time);
        // How the scene's force starts, decided once: a ramp from now (a force field, or an
        // infinite start_force), or on in full at its first small force (overflow-safe).
        if self.scene.is_none() {
            if !contact || cfg.start_force.is_infinite() {
                self.scene = Some(SceneStart::Ramp(time));
            } else if over_limit(scene, cfg.start_force).is_none() {
                self.scene = Some(SceneStart::Engaged);
            }
        }
        let external = if cfg.ramp_in > 0.0 { ((time - t0) / cfg.ramp_in).clamp(0.0, 1.0) } else { 1.0 };
        // (An infinite `start_force` ramps every scene in, as recordings of format 1 and before
        // did: a wall under the hand then gains energy.)
        let scene = match self.scene {
            Some(SceneStart::Ramp(from)) if cfg.ramp_in > 0.0 => ((time - from) / cfg.ramp_in).clamp(0.0, 1.0),
            Some(_) => 1.0,
            None => 0.0,
        };
        (scene, external)
    }
}
