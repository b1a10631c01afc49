//! The servo's ports, which a live session drives: the triple buffer it writes its latest state into, and
//! the rings that bring it scenes loaded outside the loop and take the ones it no longer
//! renders back out, so that a tick neither allocates nor frees; and the ring of fixed-size
//! pose updates for the scene's driven objects.

use std::sync::Arc;

use super::latest::LiveState;
use crate::telemetry::TickRecord;
use rcube_render::{PoseUpdate, Scene, SceneState};

/// The most scenes one live session's table holds (the loop reserves room for them at start).
pub const MAX_SCENES: usize = 256;
/// Scenes and working states in flight each way.
pub const RING: usize = 16;

/// A scene for slot `slot` of the loop's table (replacing what is there, or appended right
/// after the last), and, when it has more objects than the loop's working state holds, a
/// working state large enough.
pub struct Install {
    pub slot: u16,
    pub scene: Arc<Scene>,
    pub state: Option<SceneState>,
}

/// Pose updates in flight: a hundred objects' worth at 100 Hz is taken every tick long
/// before this fills.
pub const POSE_RING: usize = 256;

/// A pose update for object `object` of the scene `scene` (its `Scene::id`): an update for a
/// scene the loop no longer renders is dropped there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseCommand {
    pub scene: u64,
    pub object: u16,
    pub update: PoseUpdate,
}

/// What the loop let go of, to be dropped outside it.
pub enum Retired {
    Scene(Arc<Scene>),
    State(SceneState),
}

/// The loop's end.
pub struct LiveLink {
    pub latest: triple_buffer::Input<LiveState>,
    pub installs: rtrb::Consumer<Install>,
    pub retired: rtrb::Producer<Retired>,
    pub poses: rtrb::Consumer<PoseCommand>,
    /// Every tick's record, for a full-rate telemetry stream (when asked for); a record the
    /// ring has no room for is counted and dropped.
    pub telemetry: Option<rtrb::Producer<TickRecord>>,
    pub telemetry_dropped: u64,
}

/// The other end, held by the session's handle.
pub struct LiveEnds {
    pub latest: triple_buffer::Output<LiveState>,
    pub installs: rtrb::Producer<Install>,
    pub retired: rtrb::Consumer<Retired>,
    pub poses: rtrb::Producer<PoseCommand>,
    pub telemetry: Option<rtrb::Consumer<TickRecord>>,
}

/// Room for a second of ticks at 10 kHz in the telemetry ring.
pub const TELEMETRY_RING: usize = 1 << 14;

pub fn link(telemetry: bool) -> (LiveLink, LiveEnds) {
    let (tap, drain) = if telemetry {
        let (p, c) = rtrb::RingBuffer::new(TELEMETRY_RING);
        (Some(p), Some(c))
    } else {
        (None, None)
    };
    let (latest_in, latest_out) = triple_buffer::triple_buffer(&LiveState::default());
    let (install_tx, install_rx) = rtrb::RingBuffer::new(RING);
    let (retired_tx, retired_rx) = rtrb::RingBuffer::new(2 * RING);
    let (poses_tx, poses_rx) = rtrb::RingBuffer::new(POSE_RING);
    (
        LiveLink {
            latest: latest_in,
            installs: install_rx,
            retired: retired_tx,
            poses: poses_rx,
            telemetry: tap,
            telemetry_dropped: 0,
        },
        LiveEnds { latest: latest_out, installs: install_tx, retired: retired_rx, poses: poses_tx, telemetry: drain },
    )
}
