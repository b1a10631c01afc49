//! Foxglove's view of a recording: channels in Foxglove's own schemas and protobuf encoding
//! (the `foxglove` crate's types), beside the columnar tick batches, so that Foxglove's 3D
//! panel shows the device as it moved. At about 200 Hz (every `every`-th tick):
//! - `/tf` (`foxglove.FrameTransforms`): every body's frame in `world` (W), from the model's
//!   body poses at the recorded θ, and the handle's frame;
//! - `/scene` (`foxglove.SceneUpdate`): entity `device` (the links as lines, the joints, the
//!   handle, the force on the hand as an arrow to scale, the proxy in contact) and entity
//!   `scene` (the workspace cube and the scene's objects, from `render::drawing`'s shapes),
//!   sent again each second so that a seek finds it;
//! - `/handle_pose` (`foxglove.PoseInFrame`): the handle's pose in `world`.

use std::sync::Arc;

use foxglove::messages::{
    line_primitive, ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive,
    Point3, Pose, PoseInFrame, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, TriangleListPrimitive,
    Vector3 as FVec,
};
use foxglove::Encode;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rcube_model::poses;
use rcube_model::Device;

use crate::telemetry::TickRecord;
use rcube_render::{Scene, Shape};

pub const TF_TOPIC: &str = "/tf";
pub const SCENE_TOPIC: &str = "/scene";
pub const HANDLE_TOPIC: &str = "/handle_pose";
/// About this many updates a second of each channel.
pub const FOXGLOVE_HZ: f64 = 200.0;
/// The handle drawn when the device file has no `[handle]` section (m): the prototype's.
const HANDLE: (f64, f64, f64) = (0.025, 0.09, 0.009);
const LEG_COLOURS: [(f64, f64, f64); 3] = [(0.84, 0.27, 0.25), (0.24, 0.55, 0.31), (0.2, 0.39, 0.78)];

/// What the channels draw from: the device, its workspace centre, the scenes by start time.
pub struct FoxgloveSource {
    pub dev: Arc<Device>,
    /// (session s from which it is rendered, the scene), in time order.
    pub scenes: Vec<(f64, Arc<Scene>)>,
    pub rate_hz: f64,
    /// The force drawn as long as the workspace's half side (N).
    pub max_force: f64,
}

pub(crate) struct Channels {
    src: FoxgloveSource,
    pub(crate) tf: u16,
    pub(crate) scene: u16,
    pub(crate) handle: u16,
    every: u64,
    centre: Vector3<f64>,
    /// The workspace's half sides along R's axes (m), and the least of them.
    halves: Vector3<f64>,
    half: f64,
    /// The scene last drawn (its index in `scenes`) and when.
    drawn: Option<(usize, f64)>,
}

/// A Foxglove type's schema, as `mcap::Writer::add_schema` takes it.
pub(crate) fn schema<T: Encode>() -> (String, String, Vec<u8>) {
    let s = T::get_schema().expect("Foxglove's message types have their schema");
    (s.name, s.encoding, s.data.into_owned())
}

pub(crate) fn encode<T: Encode>(msg: &T) -> Vec<u8> {
    let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(512));
    msg.encode(&mut buf).expect("a Vec grows to hold the message");
    buf
}

fn v(x: Vector3<f64>) -> FVec {
    FVec { x: x[0], y: x[1], z: x[2] }
}

fn p(x: Vector3<f64>) -> Point3 {
    Point3 { x: x[0], y: x[1], z: x[2] }
}

fn quat(r: &Matrix3<f64>) -> Quaternion {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }
}

fn pose(at: Vector3<f64>, r: &Matrix3<f64>) -> Option<Pose> {
    Some(Pose { position: Some(v(at)), orientation: Some(quat(r)) })
}

fn colour((r, g, b): (f64, f64, f64), a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// A rotation taking `from` (unit) onto `to`'s direction (for arrows along +x, cylinders along +z).
fn turn(from: Vector3<f64>, to: Vector3<f64>) -> Matrix3<f64> {
    Rotation3::rotation_between(&from, &to).map_or_else(
        || {
            if from.dot(&to) >= 0.0 {
                Matrix3::identity()
            } else {
                Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI).into_inner()
            }
        },
        |r| r.into_inner(),
    )
}

fn stamp(t: f64) -> Option<Timestamp> {
    Some(Timestamp::saturating_from_epoch_secs_f64(t.max(0.0)))
}

impl Channels {
    pub(crate) fn new(src: FoxgloveSource, tf: u16, scene: u16, handle: u16) -> Channels {
        let dev = &src.dev;
        let centre = dev.c_wr * dev.workspace_center();
        let halves = Vector3::from_fn(|i, _| dev.legs[i].half_side);
        let half = halves.min();
        let every = (src.rate_hz / FOXGLOVE_HZ).round().max(1.0) as u64;
        Channels { src, tf, scene, handle, every, centre, halves, half, drawn: None }
    }

    /// The messages for one tick: none between the ~200 Hz ticks or for a non-finite θ.
    pub(crate) fn messages(&mut self, r: &TickRecord) -> Vec<(u16, Vec<u8>)> {
        if !r.tick.is_multiple_of(self.every) || !r.theta.iter().all(|x| x.is_finite()) {
            return Vec::new();
        }
        let dev = self.src.dev.clone();
        let t = r.time;
        let ts = stamp(t);
        let bp = poses::body_poses(&dev, &Vector3::from(r.theta));
        let c = dev.c_wr;
        let names = ["crank", "coupler", "crank3_", "link4_", "link5_"];
        let mut transforms = Vec::with_capacity(17);
        let frame = |name: String, pose: &poses::Pose| FrameTransform {
            timestamp: ts,
            parent_frame_id: "world".into(),
            child_frame_id: name,
            translation: Some(v(c * pose.position)),
            rotation: Some(quat(&(c * pose.rotation))),
        };
        for (i, leg) in bp.legs.iter().enumerate() {
            for (name, body) in names.iter().zip([&leg.crank, &leg.coupler, &leg.crank3, &leg.link4, &leg.link5]) {
                transforms.push(frame(format!("{name}{}", i + 1), body));
            }
        }
        transforms.push(frame("platform".into(), &bp.platform));
        let qh = r.quat; // (w, x, y, z)
        let handle_q = Quaternion { x: qh[1], y: qh[2], z: qh[3], w: qh[0] };
        let hand = Vector3::from(r.pos_w);
        transforms.push(FrameTransform {
            timestamp: ts,
            parent_frame_id: "world".into(),
            child_frame_id: "handle".into(),
            translation: Some(v(hand)),
            rotation: Some(handle_q),
        });
        let mut out = vec![(self.tf, encode(&FrameTransforms { transforms }))];
        let handle_pose = Some(Pose { position: Some(v(hand)), orientation: Some(handle_q) });
        out.push((self.handle, encode(&PoseInFrame { timestamp: ts, frame_id: "world".into(), pose: handle_pose })));
        let mut entities = vec![self.device_entity(r, &bp, ts)];
        let k = self.src.scenes.iter().rposition(|(from, _)| *from <= t).unwrap_or(0);
        if self.drawn.is_none_or(|(d, at)| d != k || t - at >= 1.0) {
            if let Some((_, scene)) = self.src.scenes.get(k) {
                entities.push(self.scene_entity(scene, ts));
            }
            self.drawn = Some((k, t));
        }
        out.push((self.scene, encode(&SceneUpdate { deletions: Vec::new(), entities })));
        out
    }

    fn device_entity(&self, r: &TickRecord, bp: &poses::BodyPoses, ts: Option<Timestamp>) -> SceneEntity {
        let c = self.src.dev.c_wr;
        let mut lines = Vec::new();
        let mut spheres = Vec::new();
        for (i, g) in bp.points.iter().enumerate() {
            let pts = [(g.pivot, g.tip), (g.crank3_pivot, g.crank3_tip), (g.crank3_tip, g.tip), (g.p3, g.p4), (g.p4, g.p5)];
            lines.push(LinePrimitive {
                r#type: line_primitive::Type::LineList as i32,
                pose: pose(Vector3::zeros(), &Matrix3::identity()),
                thickness: 5.0,
                scale_invariant: true,
                points: pts.iter().flat_map(|(a, b)| [p(c * a), p(c * b)]).collect(),
                color: colour(LEG_COLOURS[i], 1.0),
                ..Default::default()
            });
            for x in [g.pivot, g.tip, g.crank3_pivot, g.crank3_tip, g.p3, g.p4, g.p5] {
                spheres.push(SpherePrimitive {
                    pose: pose(c * x, &Matrix3::identity()),
                    size: Some(FVec { x: 0.007, y: 0.007, z: 0.007 }),
                    color: colour((0.15, 0.15, 0.15), 1.0),
                });
            }
        }
        let hand = Vector3::from(r.pos_w);
        let (_, length, radius) = self.src.dev.params.handle.as_ref().map_or(HANDLE, |h| (h.gimbal_radius, h.length, h.radius));
        let q = r.quat;
        let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])).to_rotation_matrix();
        let cylinders = vec![CylinderPrimitive {
            pose: pose(hand + rot * Vector3::new(0.0, 0.0, length / 2.0), rot.matrix()),
            size: Some(FVec { x: 2.0 * radius, y: 2.0 * radius, z: length }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: colour((0.16, 0.16, 0.19), 1.0),
        }];
        let f = Vector3::from(r.force_w);
        let n = f.norm();
        let mut arrows = Vec::new();
        if n.is_finite() && n > 1e-3 {
            let len = self.half * n / self.src.max_force.max(1e-9);
            arrows.push(ArrowPrimitive {
                pose: pose(hand, &turn(Vector3::x(), f)),
                shaft_length: 0.8 * len,
                shaft_diameter: 0.004,
                head_length: 0.2 * len,
                head_diameter: 0.01,
                color: colour((0.86, 0.12, 0.47), 1.0),
            });
        }
        if r.contacts > 0 && r.proxy_w.iter().all(|x| x.is_finite()) {
            spheres.push(SpherePrimitive {
                pose: pose(Vector3::from(r.proxy_w), &Matrix3::identity()),
                size: Some(FVec { x: 0.008, y: 0.008, z: 0.008 }),
                color: colour((0.98, 0.78, 0.0), 1.0),
            });
        }
        SceneEntity {
            timestamp: ts,
            frame_id: "world".into(),
            id: "device".into(),
            lines,
            spheres,
            cylinders,
            arrows,
            ..Default::default()
        }
    }

    fn scene_entity(&self, scene: &Scene, ts: Option<Timestamp>) -> SceneEntity {
        let o = self.centre;
        let half = self.half;
        let solid = colour((0.43, 0.63, 0.86), 0.55);
        let (mut cubes, mut spheres, mut triangles) = (Vec::new(), Vec::new(), Vec::new());
        for obj in scene.objects() {
            match &obj.shape {
                Shape::Sphere(s) => spheres.push(SpherePrimitive {
                    pose: pose(o + s.center, &Matrix3::identity()),
                    size: Some(FVec { x: 2.0 * s.radius, y: 2.0 * s.radius, z: 2.0 * s.radius }),
                    color: solid,
                }),
                Shape::Box(b) => cubes.push(CubePrimitive {
                    pose: pose(o + b.center, Rotation3::from_axis_angle(&Vector3::z_axis(), b.angle).matrix()),
                    size: Some(FVec { x: 2.0 * b.half[0], y: 2.0 * b.half[1], z: 2.0 * b.half[2] }),
                    color: solid,
                }),
                // A plane as a thin slab the workspace's size just behind its surface.
                Shape::Plane(pl) => {
                    let n = pl.normal;
                    cubes.push(CubePrimitive {
                        pose: pose(o + pl.point - 0.001 * n, &turn(Vector3::z(), n)),
                        size: Some(FVec { x: 2.4 * half, y: 2.4 * half, z: 0.002 }),
                        color: solid,
                    });
                }
                Shape::Mesh(m) => triangles.push(TriangleListPrimitive {
                    pose: pose(Vector3::zeros(), &Matrix3::identity()),
                    points: m.triangles.iter().flat_map(|t| t.v.map(|k| p(o + m.vertices[k as usize]))).collect(),
                    color: solid,
                    ..Default::default()
                }),
            }
        }
        // The workspace cube's 12 edges (R's axes, turned into W).
        let c = self.src.dev.c_wr;
        let wc = self.src.dev.workspace_center();
        let mut edges = Vec::new();
        for a in 0..3 {
            let (b, d) = ((a + 1) % 3, (a + 2) % 3);
            for (sb, sd) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                let mut lo = wc;
                lo[b] += sb * self.halves[b];
                lo[d] += sd * self.halves[d];
                let mut hi = lo;
                lo[a] -= self.halves[a];
                hi[a] += self.halves[a];
                edges.push(p(c * lo));
                edges.push(p(c * hi));
            }
        }
        let lines = vec![LinePrimitive {
            r#type: line_primitive::Type::LineList as i32,
            pose: pose(Vector3::zeros(), &Matrix3::identity()),
            thickness: 1.5,
            scale_invariant: true,
            points: edges,
            color: colour((0.47, 0.47, 0.47), 1.0),
            ..Default::default()
        }];
        SceneEntity {
            timestamp: ts,
            frame_id: "world".into(),
            id: "scene".into(),
            cubes,
            spheres,
            triangles,
            lines,
            ..Default::default()
        }
    }
}
