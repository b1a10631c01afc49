//! Moving a driven object of the scene being rendered: the application's pose updates,
//! checked here (outside the loop) and handed to the loop through a ring of fixed-size
//! updates, which it takes every tick and interpolates between (`render::motion`).

use std::time::{Duration, Instant};

use super::{refuse, Cause, CommandError, LiveSession};
use crate::servo::ports::PoseCommand;
use nalgebra::{Quaternion, Vector3};
use rcube_render::motion::Path;
use rcube_render::PoseUpdate;

/// The most updates a second one object takes: faster is a flood, not an application's rate.
pub const MAX_UPDATE_HZ: f64 = 1000.0;

impl LiveSession {
    /// Move driven object `object` (its name, or its index) of the scene being rendered: its
    /// pivot (the plane's point, the centre of a box or sphere) to `position` (m, W relative to
    /// the workspace centre, as the scene file's), turned by `orientation` (a quaternion
    /// [w, x, y, z] from the pose the scene defines it in; none: not turned), moving at
    /// `velocity` (m/s; none: the servo arrives one update interval later, given: it
    /// extrapolates with it and follows without delay). Refused: an unknown object, one the
    /// scene does not let move, a value not finite, too far or too fast, updates more often than
    /// `MAX_UPDATE_HZ`.
    pub fn move_object(
        &self,
        object: &str,
        position: Vector3<f64>,
        orientation: Option<Quaternion<f64>>,
        velocity: Option<Vector3<f64>>,
    ) -> Result<(), CommandError> {
        let values = position.iter().chain(velocity.iter().flatten()).chain(orientation.iter().flat_map(|q| q.coords.iter()));
        if !values.into_iter().all(|c| c.is_finite()) {
            // As the application gave them: [x, y, z], [w, x, y, z].
            let (position, velocity) = (position.as_slice(), velocity.as_ref().map(|v| v.as_slice()));
            let orientation = orientation.map(|q| [q.w, q.i, q.j, q.k]);
            return Err(refuse(
                Cause::NonFinite,
                format!("move {object:?}: position {position:?}, orientation {orientation:?}, velocity {velocity:?}: every value must be a finite number"),
            ));
        }
        let mut c = self.commander()?;
        let scene = c.table.plan_scenes[c.params.scene as usize].clone();
        let Some(i) = scene.object_index(object) else {
            let names: Vec<String> =
                scene.objects().iter().enumerate().map(|(i, o)| o.name.clone().unwrap_or_else(|| i.to_string())).collect();
            return Err(refuse(
                Cause::BadScene,
                format!("move {object:?}: scene {:?} has no such object (its objects: {})", scene.name(), names.join(", ")),
            ));
        };
        let o = &scene.objects()[i];
        let Some(m) = o.motion.as_ref().filter(|_| o.is_driven()) else {
            return Err(refuse(
                Cause::BadScene,
                format!("move {object:?}: object {i} ({}) of scene {:?} has no motion = {{ type = \"driven\" }}: the scene does not let it move", o.kind(), scene.name()),
            ));
        };
        let Path::Driven { max_speed, .. } = m.path else { unreachable!("a driven object's path") };
        let update = PoseUpdate::checked(position - m.pivot, orientation, velocity, max_speed)
            .map_err(|e| refuse(Cause::Absurd, format!("move {object:?}: {e}")))?;
        let now = Instant::now();
        let (id, index) = (scene.id(), i as u16);
        c.moved.retain(|&(s, _, _)| s == id);
        let min_gap = Duration::from_secs_f64(1.0 / MAX_UPDATE_HZ);
        if let Some(&(_, _, last)) = c.moved.iter().find(|&&(_, k, _)| k == index) {
            let gap = now.duration_since(last);
            if gap < min_gap {
                return Err(refuse(
                    Cause::Refused,
                    format!(
                        "move {object:?}: {:.2} ms after its last update: at most {MAX_UPDATE_HZ:.0} updates a second per object",
                        gap.as_secs_f64() * 1e3
                    ),
                ));
            }
        }
        if c.poses.push(PoseCommand { scene: id, object: index, update }).is_err() {
            return Err(refuse(
                Cause::Refused,
                format!("move {object:?}: the loop has not taken the updates sent before: try again"),
            ));
        }
        match c.moved.iter_mut().find(|(_, k, _)| *k == index) {
            Some(e) => e.2 = now,
            None => c.moved.push((id, index, now)),
        }
        Ok(())
    }
}
