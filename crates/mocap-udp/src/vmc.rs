//! VMC protocol output: the 59 parts as Unity `HumanBodyBones` local transforms in OSC bundles
//! (docs/vmc.md), and the sender tasks.

use std::f32::consts::FRAC_PI_2;
use std::fmt::Write as _;
use std::net::{SocketAddr, UdpSocket as StdUdpSocket};
use std::sync::{Arc, Mutex, PoisonError};

use glam::{Quat, Vec3};
use mocap_core::{AvatarId, BoneId, Frame};
use mocap_store::{LiveFeed, Store};
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};
use tokio::sync::watch;
use tokio::task::JoinHandle;

use crate::config::interface;
use crate::rate::RateLimiter;
use crate::socket;
use crate::stats::{SendCounters, destination_stats};
use crate::stream::next_frame;
use crate::{Result, VmcConfig, VmcStats};

/// VMC address: the sender's model is loaded and calibrated.
pub const VMC_OK: &str = "/VMC/Ext/OK";
/// VMC address: the sender's time, s.
pub const VMC_TIME: &str = "/VMC/Ext/T";
/// VMC address: the model's root transform.
pub const VMC_ROOT: &str = "/VMC/Ext/Root/Pos";
/// VMC address: one humanoid bone's local transform.
pub const VMC_BONE: &str = "/VMC/Ext/Bone/Pos";
/// The frame id and capture time of the bundle's frame (mocapd's own address; VMC receivers
/// ignore addresses they do not know).
pub const MOCAPD_FRAME: &str = "/mocapd/Frame";

/// One Unity `HumanBodyBones` bone sent, the Table 1 part it comes from, and the part of its
/// Unity parent bone (`None` for Hips, whose parent is the root).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VmcBone {
    /// The `HumanBodyBones` name.
    pub name: &'static str,
    /// The part whose state it carries.
    pub part: BoneId,
    /// The part of the Unity parent bone.
    pub parent: Option<BoneId>,
}

const fn bone(name: &'static str, part: BoneId, parent: BoneId) -> VmcBone {
    VmcBone {
        name,
        part,
        parent: Some(parent),
    }
}

/// Bones sent: the first [`VMC_BODY_BONE_COUNT`] are the body, then 15 finger bones per hand.
/// Neck1 folds into Head and the in-hand metacarpals into the proximal phalanges: those Unity
/// bones' local transforms are taken relative to Neck and to the hand.
pub static VMC_BONES: [VmcBone; 50] = {
    use BoneId as B;
    [
        VmcBone {
            name: "Hips",
            part: B::HIPS,
            parent: None,
        },
        bone("LeftUpperLeg", B::LEFT_UP_LEG, B::HIPS),
        bone("LeftLowerLeg", B::LEFT_LEG, B::LEFT_UP_LEG),
        bone("LeftFoot", B::LEFT_FOOT, B::LEFT_LEG),
        bone("RightUpperLeg", B::RIGHT_UP_LEG, B::HIPS),
        bone("RightLowerLeg", B::RIGHT_LEG, B::RIGHT_UP_LEG),
        bone("RightFoot", B::RIGHT_FOOT, B::RIGHT_LEG),
        bone("Spine", B::SPINE, B::HIPS),
        bone("Chest", B::SPINE1, B::SPINE),
        bone("UpperChest", B::SPINE2, B::SPINE1),
        bone("Neck", B::NECK, B::SPINE2),
        bone("Head", B::HEAD, B::NECK),
        bone("LeftShoulder", B::LEFT_SHOULDER, B::SPINE2),
        bone("LeftUpperArm", B::LEFT_ARM, B::LEFT_SHOULDER),
        bone("LeftLowerArm", B::LEFT_FORE_ARM, B::LEFT_ARM),
        bone("LeftHand", B::LEFT_HAND, B::LEFT_FORE_ARM),
        bone("RightShoulder", B::RIGHT_SHOULDER, B::SPINE2),
        bone("RightUpperArm", B::RIGHT_ARM, B::RIGHT_SHOULDER),
        bone("RightLowerArm", B::RIGHT_FORE_ARM, B::RIGHT_ARM),
        bone("RightHand", B::RIGHT_HAND, B::RIGHT_FORE_ARM),
        bone("LeftThumbProximal", B::LEFT_HAND_THUMB1, B::LEFT_HAND),
        bone(
            "LeftThumbIntermediate",
            B::LEFT_HAND_THUMB2,
            B::LEFT_HAND_THUMB1,
        ),
        bone("LeftThumbDistal", B::LEFT_HAND_THUMB3, B::LEFT_HAND_THUMB2),
        bone("LeftIndexProximal", B::LEFT_HAND_INDEX1, B::LEFT_HAND),
        bone(
            "LeftIndexIntermediate",
            B::LEFT_HAND_INDEX2,
            B::LEFT_HAND_INDEX1,
        ),
        bone("LeftIndexDistal", B::LEFT_HAND_INDEX3, B::LEFT_HAND_INDEX2),
        bone("LeftMiddleProximal", B::LEFT_HAND_MIDDLE1, B::LEFT_HAND),
        bone(
            "LeftMiddleIntermediate",
            B::LEFT_HAND_MIDDLE2,
            B::LEFT_HAND_MIDDLE1,
        ),
        bone(
            "LeftMiddleDistal",
            B::LEFT_HAND_MIDDLE3,
            B::LEFT_HAND_MIDDLE2,
        ),
        bone("LeftRingProximal", B::LEFT_HAND_RING1, B::LEFT_HAND),
        bone(
            "LeftRingIntermediate",
            B::LEFT_HAND_RING2,
            B::LEFT_HAND_RING1,
        ),
        bone("LeftRingDistal", B::LEFT_HAND_RING3, B::LEFT_HAND_RING2),
        bone("LeftLittleProximal", B::LEFT_HAND_PINKY1, B::LEFT_HAND),
        bone(
            "LeftLittleIntermediate",
            B::LEFT_HAND_PINKY2,
            B::LEFT_HAND_PINKY1,
        ),
        bone("LeftLittleDistal", B::LEFT_HAND_PINKY3, B::LEFT_HAND_PINKY2),
        bone("RightThumbProximal", B::RIGHT_HAND_THUMB1, B::RIGHT_HAND),
        bone(
            "RightThumbIntermediate",
            B::RIGHT_HAND_THUMB2,
            B::RIGHT_HAND_THUMB1,
        ),
        bone(
            "RightThumbDistal",
            B::RIGHT_HAND_THUMB3,
            B::RIGHT_HAND_THUMB2,
        ),
        bone("RightIndexProximal", B::RIGHT_HAND_INDEX1, B::RIGHT_HAND),
        bone(
            "RightIndexIntermediate",
            B::RIGHT_HAND_INDEX2,
            B::RIGHT_HAND_INDEX1,
        ),
        bone(
            "RightIndexDistal",
            B::RIGHT_HAND_INDEX3,
            B::RIGHT_HAND_INDEX2,
        ),
        bone("RightMiddleProximal", B::RIGHT_HAND_MIDDLE1, B::RIGHT_HAND),
        bone(
            "RightMiddleIntermediate",
            B::RIGHT_HAND_MIDDLE2,
            B::RIGHT_HAND_MIDDLE1,
        ),
        bone(
            "RightMiddleDistal",
            B::RIGHT_HAND_MIDDLE3,
            B::RIGHT_HAND_MIDDLE2,
        ),
        bone("RightRingProximal", B::RIGHT_HAND_RING1, B::RIGHT_HAND),
        bone(
            "RightRingIntermediate",
            B::RIGHT_HAND_RING2,
            B::RIGHT_HAND_RING1,
        ),
        bone("RightRingDistal", B::RIGHT_HAND_RING3, B::RIGHT_HAND_RING2),
        bone("RightLittleProximal", B::RIGHT_HAND_PINKY1, B::RIGHT_HAND),
        bone(
            "RightLittleIntermediate",
            B::RIGHT_HAND_PINKY2,
            B::RIGHT_HAND_PINKY1,
        ),
        bone(
            "RightLittleDistal",
            B::RIGHT_HAND_PINKY3,
            B::RIGHT_HAND_PINKY2,
        ),
    ]
};

/// How many of [`VMC_BONES`] are body bones (the rest are fingers).
pub const VMC_BODY_BONE_COUNT: usize = 20;

/// A vector of the world frame (right-handed; x forward, y left, z up) in Unity's frame
/// (left-handed; x right, y up, z forward): (x, y, z) → (−y, z, x).
#[must_use]
pub fn to_unity_position(v: Vec3) -> Vec3 {
    Vec3::new(-v.y, v.z, v.x)
}

/// A rotation of the world frame in Unity's frame. The change of basis above is a reflection
/// (determinant −1), so the axis of a rotation, a pseudovector, maps with the opposite sign:
/// (x, y, z, w) → (y, −z, −x, w).
#[must_use]
pub fn to_unity_rotation(q: Quat) -> Quat {
    Quat::from_xyzw(q.y, -q.z, -q.x, q.w)
}

/// The rotation from a Unity humanoid's T-pose to this project's rest pose (N-pose) of a part's
/// frame: the arm from the shoulder joint down hangs 90° below the horizontal (a roll about the
/// forward axis), every other part is as in the T-pose. VMC receivers (VRM-normalised models)
/// take every local rotation identity as the T-pose.
#[must_use]
pub fn t_pose_to_rest(part: BoneId) -> Quat {
    match part.get() {
        // RightArm (14) ..= RightHandPinky3 (35): the T-pose arm points along −y; +90° about x
        // turns it down (−z).
        14..=35 => Quat::from_rotation_x(FRAC_PI_2),
        // LeftArm (37) ..= LeftHandPinky3 (58): along +y; −90° about x turns it down.
        37..=58 => Quat::from_rotation_x(-FRAC_PI_2),
        _ => Quat::IDENTITY,
    }
}

/// The local transform of every sent bone in Unity's frame: (position, rotation) relative to
/// its Unity parent, and the root's. Positions in m.
#[derive(Debug, Clone, PartialEq)]
pub struct UnityPose {
    /// The root: the floor point below the hip centre, rotation identity.
    pub root: (Vec3, Quat),
    /// Each of [`VMC_BONES`], in order.
    pub bones: Vec<(Vec3, Quat)>,
}

/// The Unity pose of a frame: world orientations re-expressed against the T-pose, local to each
/// Unity parent, converted to Unity's frame.
#[must_use]
pub fn unity_pose(frame: &Frame) -> UnityPose {
    let mut pose = UnityPose {
        root: (Vec3::ZERO, Quat::IDENTITY),
        bones: Vec::with_capacity(VMC_BONES.len()),
    };
    unity_pose_into(frame, &mut pose);
    pose
}

fn unity_pose_into(frame: &Frame, pose: &mut UnityPose) {
    let world = |b: BoneId| {
        let s = frame.part(b);
        let q = Quat::from(s.orientation);
        // A zero quaternion from a broken source must not turn into NaN everywhere.
        let q = if q.length_squared() > 0.0 {
            q.normalize()
        } else {
            Quat::IDENTITY
        };
        (Vec3::from(s.position_m), q * t_pose_to_rest(b))
    };
    let (hips_p, _) = world(BoneId::HIPS);
    let root_p = Vec3::new(hips_p.x, hips_p.y, 0.0);
    pose.root = (to_unity_position(root_p), Quat::IDENTITY);
    pose.bones.clear();
    for b in &VMC_BONES {
        let (p, q) = world(b.part);
        let (parent_p, parent_q) = match b.parent {
            Some(parent) => world(parent),
            None => (root_p, Quat::IDENTITY),
        };
        let inv = parent_q.inverse();
        let local_p = inv * (p - parent_p);
        let local_q = (inv * q).normalize();
        pose.bones
            .push((to_unity_position(local_p), to_unity_rotation(local_q)));
    }
}

#[derive(Debug, Clone, Copy)]
enum Slot {
    Frame,
    Ok,
    Time,
    Root,
    Bone(usize),
}

fn padded(len: usize) -> usize {
    (len + 4) & !3
}

fn message_len(msg: &OscMessage) -> usize {
    let args: usize = msg
        .args
        .iter()
        .map(|a| match a {
            OscType::String(s) => padded(s.len()),
            _ => 4,
        })
        .sum();
    padded(msg.addr.len()) + padded(msg.args.len() + 1) + args
}

fn transform_args(name: &str) -> Vec<OscType> {
    let mut args = vec![OscType::String(name.to_owned())];
    args.extend(std::iter::repeat_n(OscType::Float(0.0), 7));
    args
}

/// Every message of a frame but the frame message, in sending order.
fn messages(bones: usize) -> Vec<(OscMessage, Slot)> {
    let mut items: Vec<(OscMessage, Slot)> = vec![
        (
            OscMessage {
                addr: VMC_OK.to_owned(),
                // loaded, calibration state 3 (calibrated), mode 0 (normal), tracking 1 (good).
                args: vec![
                    OscType::Int(1),
                    OscType::Int(3),
                    OscType::Int(0),
                    OscType::Int(1),
                ],
            },
            Slot::Ok,
        ),
        (
            OscMessage {
                addr: VMC_TIME.to_owned(),
                args: vec![OscType::Float(0.0)],
            },
            Slot::Time,
        ),
        (
            OscMessage {
                addr: VMC_ROOT.to_owned(),
                args: transform_args("root"),
            },
            Slot::Root,
        ),
    ];
    for (i, b) in VMC_BONES.iter().take(bones).enumerate() {
        items.push((
            OscMessage {
                addr: VMC_BONE.to_owned(),
                args: transform_args(b.name),
            },
            Slot::Bone(i),
        ));
    }
    items
}

/// Encodes frames as VMC bundles of at most `max_bundle_bytes` each. The bundles' layout is
/// fixed at construction; each frame only rewrites the values.
#[derive(Debug)]
pub struct VmcEncoder {
    avatar: AvatarId,
    packets: Vec<(OscPacket, Vec<Slot>)>,
    out: Vec<Vec<u8>>,
    pose: UnityPose,
    first_capture_us: Option<u64>,
}

// Bundle header ("#bundle", time tag) and each element's length prefix, OSC 1.0.
const BUNDLE_HEADER: usize = 16;
const ELEMENT_PREFIX: usize = 4;

impl VmcEncoder {
    /// An encoder of `avatar`'s frames, with or without finger bones.
    pub fn new(avatar: AvatarId, fingers: bool, max_bundle_bytes: usize) -> Result<Self> {
        let bones = if fingers {
            VMC_BONES.len()
        } else {
            VMC_BODY_BONE_COUNT
        };
        // The frame message at its longest: 20-digit ids, so a layout fits every frame.
        let frame_msg = OscMessage {
            addr: MOCAPD_FRAME.to_owned(),
            args: vec![
                OscType::Int(0),
                OscType::String("0".repeat(20)),
                OscType::String("0".repeat(20)),
            ],
        };
        let items = messages(bones);
        let frame_len = ELEMENT_PREFIX + message_len(&frame_msg);
        if BUNDLE_HEADER + frame_len + ELEMENT_PREFIX + 120 > max_bundle_bytes {
            return Err(crate::UdpError::config(
                "vmc.max_bundle_bytes",
                max_bundle_bytes,
                "allowed: 256..=65507",
            ));
        }
        let mut packets: Vec<(Vec<OscPacket>, Vec<Slot>, usize)> = Vec::new();
        for (msg, slot) in items {
            let len = ELEMENT_PREFIX + message_len(&msg);
            let fits = packets
                .last()
                .is_some_and(|(_, _, used)| used + len <= max_bundle_bytes);
            if !fits {
                packets.push((
                    vec![OscPacket::Message(frame_msg.clone())],
                    vec![Slot::Frame],
                    BUNDLE_HEADER + frame_len,
                ));
            }
            if let Some((content, slots, used)) = packets.last_mut() {
                content.push(OscPacket::Message(msg));
                slots.push(slot);
                *used += len;
            }
        }
        let packets: Vec<(OscPacket, Vec<Slot>)> = packets
            .into_iter()
            .map(|(content, slots, _)| {
                (
                    OscPacket::Bundle(OscBundle {
                        // "Immediately" (OSC 1.0): capture times travel in /mocapd/Frame, so a
                        // receiver with a skewed clock never holds a bundle back.
                        timetag: OscTime {
                            seconds: 0,
                            fractional: 1,
                        },
                        content,
                    }),
                    slots,
                )
            })
            .collect();
        let out = vec![Vec::with_capacity(max_bundle_bytes); packets.len()];
        Ok(Self {
            avatar,
            packets,
            out,
            pose: UnityPose {
                root: (Vec3::ZERO, Quat::IDENTITY),
                bones: Vec::with_capacity(VMC_BONES.len()),
            },
            first_capture_us: None,
        })
    }

    /// Bundles per frame.
    #[must_use]
    pub fn bundle_count(&self) -> usize {
        self.packets.len()
    }

    /// The bundles of `frame`, each an encoded OSC bundle of at most `max_bundle_bytes`.
    pub fn encode(&mut self, frame: &Frame) -> &[Vec<u8>] {
        unity_pose_into(frame, &mut self.pose);
        let first = *self.first_capture_us.get_or_insert(frame.capture_time.0);
        // Seconds since the first frame sent: f32 keeps ms resolution for about 4.6 hours.
        #[allow(clippy::cast_possible_truncation, reason = "f32 is VMC's type")]
        let t_s = (frame.capture_time.0.saturating_sub(first) as f64 / 1e6) as f32;
        for ((packet, slots), out) in self.packets.iter_mut().zip(&mut self.out) {
            if let OscPacket::Bundle(bundle) = packet {
                for (item, slot) in bundle.content.iter_mut().zip(slots.iter()) {
                    if let OscPacket::Message(msg) = item {
                        fill(msg, *slot, frame, self.avatar, t_s, &self.pose);
                    }
                }
            }
            out.clear();
            // Encoding into a Vec cannot fail.
            let _ = rosc::encoder::encode_into(packet, out);
        }
        &self.out
    }
}

fn set_transform(args: &mut [OscType], (p, q): (Vec3, Quat)) {
    let values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w];
    for (arg, v) in args.iter_mut().skip(1).zip(values) {
        *arg = OscType::Float(v);
    }
}

fn fill(
    msg: &mut OscMessage,
    slot: Slot,
    frame: &Frame,
    avatar: AvatarId,
    t_s: f32,
    pose: &UnityPose,
) {
    match slot {
        Slot::Frame => {
            // The avatar id as OSC int32 (bit pattern kept).
            msg.args[0] = OscType::Int(i32::from_ne_bytes(avatar.0.to_ne_bytes()));
            for (arg, value) in msg.args[1..]
                .iter_mut()
                .zip([frame.frame_id.0, frame.capture_time.0])
            {
                if let OscType::String(s) = arg {
                    s.clear();
                    let _ = write!(s, "{value}");
                }
            }
        }
        Slot::Ok => {}
        Slot::Time => msg.args[0] = OscType::Float(t_s),
        Slot::Root => set_transform(&mut msg.args, pose.root),
        Slot::Bone(i) => set_transform(&mut msg.args, pose.bones[i]),
    }
}

struct Target {
    to: SocketAddr,
    socket: StdUdpSocket,
    encoder: VmcEncoder,
    limiter: RateLimiter,
}

/// The running VMC sender: one task per configured destination.
pub struct VmcSender {
    counters: Arc<Vec<(SocketAddr, AvatarId, SendCounters)>>,
    // Behind a lock so that `join` can take `&self`: the daemon shares the sender with its
    // metrics while it runs.
    tasks: Mutex<Vec<JoinHandle<()>>>,
}

impl std::fmt::Debug for VmcSender {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VmcSender")
            .field("destinations", &self.counters.len())
            .finish_non_exhaustive()
    }
}

impl VmcSender {
    /// Validates `configs`, opens a socket per destination and starts its task on the current
    /// tokio runtime. Every destination's avatar must be in `store`.
    pub fn start(
        store: &Store,
        configs: &[VmcConfig],
        shutdown: &watch::Receiver<bool>,
    ) -> Result<Self> {
        let mut targets = Vec::new();
        for (i, c) in configs.iter().enumerate() {
            c.validate(i)?;
            let key = format!("vmc[{i}]");
            let frames = store.avatar(c.avatar)?;
            let iface = interface(&key, c.address.ip(), c.interface.as_deref())?;
            let socket = socket::sender(c.address, c.ttl, iface, None, &key)?;
            let target = Target {
                to: c.address,
                socket,
                encoder: VmcEncoder::new(c.avatar, c.fingers, c.max_bundle_bytes)?,
                limiter: RateLimiter::new(1, Some(c.max_rate_hz)),
            };
            targets.push((target, frames.subscribe()));
        }
        let counters: Arc<Vec<_>> = Arc::new(
            configs
                .iter()
                .map(|c| (c.address, c.avatar, SendCounters::default()))
                .collect(),
        );
        let tasks = targets
            .into_iter()
            .enumerate()
            .map(|(i, (target, feed))| {
                tokio::spawn(target.run(i, feed, Arc::clone(&counters), shutdown.clone()))
            })
            .collect();
        tracing::info!(destinations = configs.len(), "vmc sender started");
        Ok(Self {
            counters,
            tasks: Mutex::new(tasks),
        })
    }

    /// A snapshot of the counters.
    #[must_use]
    pub fn stats(&self) -> VmcStats {
        VmcStats {
            destinations: destination_stats(&self.counters),
        }
    }

    /// Waits until every task has ended (after the shutdown signal).
    pub async fn join(&self) {
        let tasks = std::mem::take(&mut *self.tasks.lock().unwrap_or_else(PoisonError::into_inner));
        for task in tasks {
            let _ = task.await;
        }
    }
}

impl Target {
    async fn run(
        mut self,
        index: usize,
        mut feed: LiveFeed,
        counters: Arc<Vec<(SocketAddr, AvatarId, SendCounters)>>,
        mut shutdown: watch::Receiver<bool>,
    ) {
        let counters = &counters[index].2;
        let mut warned = false;
        while let Some(frame) = next_frame(&mut feed, &mut shutdown, counters).await {
            if !self.limiter.admit(&frame) {
                continue;
            }
            counters.frame();
            let bundles = self.encoder.encode(&frame);
            for (i, bundle) in bundles.iter().enumerate() {
                match self.socket.send_to(bundle, self.to) {
                    Ok(n) => counters.sent(n),
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        counters.dropped((bundles.len() - i) as u64);
                        break;
                    }
                    Err(e) => {
                        counters.error();
                        if !warned {
                            warned = true;
                            tracing::warn!(to = %self.to, error = %e, "vmc send failed; further errors are only counted");
                        }
                    }
                }
            }
        }
    }
}
