//! BVH motion files: the parser, joint-name maps onto Table 1, and [`BvhMotion`], a clip retargeted
//! onto the 59-part model and played as a [`Motion`].
//!
//! Conventions: a BVH file is Y-up with the performer facing +Z in its rest pose (all channels
//! zero); each joint's rotation channels compose in the order listed (`Zrotation Yrotation
//! Xrotation` is Rz · Ry · Rx), and position channels add to the joint's offset.

use std::collections::HashMap;
use std::fmt;
use std::path::Path;

use glam::{DMat3, DQuat, DVec3};
use mocap_core::{BodyDimensions, BoneId, DEPTH_FIRST, FootSole};
use serde::Deserialize;
use thiserror::Error;

use crate::{Motion, Pose};

/// Errors reading a BVH file or a joint-name map.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum BvhError {
    /// The file does not follow the BVH grammar.
    #[error("BVH line {line}: {message}")]
    Syntax {
        /// 1-based line of the offending token (the last line for an early end of file).
        line: usize,
        /// What was expected and what was found.
        message: String,
    },
    /// A file could not be read.
    #[error("reading {path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// The operating system's reason.
        message: String,
    },
    /// A joint-name map file is not valid.
    #[error("joint map: {0}")]
    Map(String),
    /// The map does not fit the file's hierarchy.
    #[error("retargeting: {0}")]
    Retarget(String),
    /// The file's length unit is not known, or not a valid one.
    #[error("length unit: {0}")]
    Units(String),
}

/// Result of BVH parsing and retargeting.
pub type BvhResult<T> = std::result::Result<T, BvhError>;

/// One channel of a BVH joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BvhChannel {
    /// Translation along X.
    Xposition,
    /// Translation along Y.
    Yposition,
    /// Translation along Z.
    Zposition,
    /// Rotation about X, degrees.
    Xrotation,
    /// Rotation about Y, degrees.
    Yrotation,
    /// Rotation about Z, degrees.
    Zrotation,
}

impl BvhChannel {
    fn parse(name: &str) -> Option<Self> {
        Some(match name.to_ascii_lowercase().as_str() {
            "xposition" => Self::Xposition,
            "yposition" => Self::Yposition,
            "zposition" => Self::Zposition,
            "xrotation" => Self::Xrotation,
            "yrotation" => Self::Yrotation,
            "zrotation" => Self::Zrotation,
            _ => return None,
        })
    }
}

/// One joint of a BVH hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhJoint {
    /// The joint's name.
    pub name: String,
    /// Index of the parent joint; `None` for the root.
    pub parent: Option<usize>,
    /// Offset from the parent joint in the parent's frame, file units.
    pub offset: DVec3,
    /// The joint's channels in file order.
    pub channels: Vec<BvhChannel>,
    /// Index of the joint's first channel within a frame's values.
    pub first_channel: usize,
    /// The `End Site` offset, if the joint has one.
    pub end_site: Option<DVec3>,
}

impl BvhJoint {
    /// The joint's rotation relative to its parent and its translation from it (offset plus
    /// position channels, file units) for one frame's values, or for the rest pose (all
    /// channels zero) when `values` is `None`.
    #[must_use]
    pub fn local_transform(&self, values: Option<&[f64]>) -> (DQuat, DVec3) {
        let mut local = DQuat::IDENTITY;
        let mut translation = self.offset;
        for (k, &channel) in self.channels.iter().enumerate() {
            let v = values
                .and_then(|v| v.get(self.first_channel + k))
                .copied()
                .unwrap_or(0.0);
            match channel {
                BvhChannel::Xposition => translation.x += v,
                BvhChannel::Yposition => translation.y += v,
                BvhChannel::Zposition => translation.z += v,
                BvhChannel::Xrotation => local *= DQuat::from_rotation_x(v.to_radians()),
                BvhChannel::Yrotation => local *= DQuat::from_rotation_y(v.to_radians()),
                BvhChannel::Zrotation => local *= DQuat::from_rotation_z(v.to_radians()),
            }
        }
        (local, translation)
    }
}

/// A parsed BVH file: the hierarchy (joints in file order, every parent before its children)
/// and the motion (one row of channel values per frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    joints: Vec<BvhJoint>,
    frame_time_s: f64,
    channel_count: usize,
    values: Vec<f64>,
}

// Deeper nesting than any skeleton has; bounds the parser's recursion on hostile input.
const MAX_DEPTH: usize = 128;

#[derive(Debug, Clone, Copy)]
struct Token<'a> {
    text: &'a str,
    line: usize,
}

struct Tokens<'a> {
    list: Vec<Token<'a>>,
    next: usize,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        let mut tokens = Vec::new();
        let mut last_line = 1;
        for (i, line) in text.lines().enumerate() {
            last_line = i + 1;
            tokens.extend(
                line.split_whitespace()
                    .map(|text| Token { text, line: i + 1 }),
            );
        }
        Self {
            list: tokens,
            next: 0,
            last_line,
        }
    }

    fn peek(&self) -> Option<Token<'a>> {
        self.list.get(self.next).copied()
    }

    fn next(&mut self, what: &str) -> BvhResult<Token<'a>> {
        let token = self.peek().ok_or_else(|| BvhError::Syntax {
            line: self.last_line,
            message: format!("file ends where {what} was expected"),
        })?;
        self.next += 1;
        Ok(token)
    }

    fn expect(&mut self, keyword: &str) -> BvhResult<Token<'a>> {
        let token = self.next(&format!("`{keyword}`"))?;
        if token.text.eq_ignore_ascii_case(keyword) {
            Ok(token)
        } else {
            Err(syntax(
                token,
                &format!("expected `{keyword}`, found `{}`", token.text),
            ))
        }
    }

    fn number(&mut self, what: &str) -> BvhResult<f64> {
        let token = self.next(what)?;
        parse_number(token, what)
    }
}

fn syntax(token: Token<'_>, message: &str) -> BvhError {
    BvhError::Syntax {
        line: token.line,
        message: message.to_owned(),
    }
}

fn parse_number(token: Token<'_>, what: &str) -> BvhResult<f64> {
    token
        .text
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| syntax(token, &format!("expected {what}, found `{}`", token.text)))
}

impl Bvh {
    /// Parses a BVH file's text.
    pub fn parse(text: &str) -> BvhResult<Self> {
        let mut tokens = Tokens::new(text);
        tokens.expect("HIERARCHY")?;
        let root = tokens.expect("ROOT")?;
        let mut joints = Vec::new();
        let mut channel_count = 0;
        parse_joint(&mut tokens, root, None, 0, &mut joints, &mut channel_count)?;
        if let Some(extra) = tokens
            .peek()
            .filter(|t| !t.text.eq_ignore_ascii_case("MOTION"))
        {
            return Err(syntax(
                extra,
                &format!(
                    "expected `MOTION` after the hierarchy, found `{}` (one ROOT per file)",
                    extra.text
                ),
            ));
        }
        tokens.expect("MOTION")?;
        let frames_token = tokens.next("`Frames:`")?;
        let frame_count = match frames_token.text {
            t if t.eq_ignore_ascii_case("Frames:") => tokens.next("the frame count")?,
            t if t.len() > 7 && t[..7].eq_ignore_ascii_case("Frames:") => Token {
                text: &t[7..],
                line: frames_token.line,
            },
            _ => {
                return Err(syntax(
                    frames_token,
                    &format!("expected `Frames:`, found `{}`", frames_token.text),
                ));
            }
        };
        let frames: usize = frame_count.text.parse().map_err(|_| {
            syntax(
                frame_count,
                &format!(
                    "expected a whole number of frames, found `{}`",
                    frame_count.text
                ),
            )
        })?;
        tokens.expect("Frame")?;
        tokens.expect("Time:")?;
        let time_token = tokens.next("the frame time")?;
        let frame_time_s = parse_number(time_token, "the frame time in seconds")?;
        if frame_time_s <= 0.0 {
            return Err(syntax(
                time_token,
                &format!("the frame time must be positive, found {frame_time_s}"),
            ));
        }
        let expected = frames.checked_mul(channel_count).ok_or_else(|| {
            syntax(
                frame_count,
                &format!("{frames} frames of {channel_count} channels is too many"),
            )
        })?;
        let available = tokens.list.len() - tokens.next;
        if available != expected {
            let line = tokens.peek().map_or(tokens.last_line, |t| t.line);
            return Err(BvhError::Syntax {
                line,
                message: format!(
                    "the motion should hold {frames} frames × {channel_count} channels = \
                     {expected} values, found {available}"
                ),
            });
        }
        let mut values = Vec::with_capacity(expected);
        for _ in 0..expected {
            values.push(tokens.number("a channel value")?);
        }
        Ok(Self {
            joints,
            frame_time_s,
            channel_count,
            values,
        })
    }

    /// Reads and parses a BVH file.
    pub fn from_file(path: impl AsRef<Path>) -> BvhResult<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| BvhError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse(&text)
    }

    /// The joints in file order (parents before children; the root first).
    #[must_use]
    pub fn joints(&self) -> &[BvhJoint] {
        &self.joints
    }

    /// A joint's index by name.
    #[must_use]
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Number of frames.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.values
            .len()
            .checked_div(self.channel_count)
            .unwrap_or(0)
    }

    /// Seconds between frames.
    #[must_use]
    pub fn frame_time_s(&self) -> f64 {
        self.frame_time_s
    }

    /// Number of channels in one frame.
    #[must_use]
    pub fn channel_count(&self) -> usize {
        self.channel_count
    }

    /// The channel values of one frame; `None` past the end.
    #[must_use]
    pub fn frame(&self, k: usize) -> Option<&[f64]> {
        let start = k.checked_mul(self.channel_count)?;
        self.values.get(start..start + self.channel_count)
    }

    /// How many leading frames hold a reference pose, in whole or in part, rather than motion.
    /// Files made for retargeting open with one (the CMU database's MotionBuilder-friendly
    /// conversions start with a T-pose), and in some of them a few joints stay at their
    /// reference values for a few frames more, or the whole body stays frozen for a few frames
    /// before the motion starts at speed. Played as motion, each such stretch ends in a jump no
    /// body makes: from one frame to the next some joint turns more than 20°, or the root moves
    /// more than 1.2 % of the skeleton's size (2 cm on a person of 1.7 m), and more than 5 times
    /// as far as in any of the 10 steps that follow. The count is one past the last such jump
    /// among the first 12 frames (0.1 s at 120 Hz); 0 when there is none.
    #[must_use]
    pub fn leading_reference_frames(&self) -> usize {
        // From frame k to frame k + 1: the largest turn of any joint (degrees) and the root's
        // move (file units).
        let step = |k: usize| -> Option<(f64, f64)> {
            let (a, b) = (self.frame(k)?, self.frame(k + 1)?);
            let turn = self.joints.iter().fold(0.0, |m: f64, j| {
                let turn = j
                    .local_transform(Some(a))
                    .0
                    .angle_between(j.local_transform(Some(b)).0);
                m.max(turn.to_degrees())
            });
            let root = self.joints.first().map_or(0.0, |j| {
                (j.local_transform(Some(b)).1 - j.local_transform(Some(a)).1).length()
            });
            Some((turn, root))
        };
        let steps: Vec<(f64, f64)> = (0..REFERENCE_SCAN_FRAMES + REFERENCE_CHECK_FRAMES)
            .map_while(step)
            .collect();
        let root_jump = REFERENCE_ROOT_JUMP_OF_SIZE * self.rest_extent();
        let jump = |k: usize, of: fn(&(f64, f64)) -> f64, least: f64| {
            let next = steps[k + 1..]
                .iter()
                .take(REFERENCE_CHECK_FRAMES)
                .map(of)
                .reduce(f64::max);
            let here = of(&steps[k]);
            next.is_some_and(|next| here > least && here > REFERENCE_JUMP_RATIO * next)
        };
        (0..REFERENCE_SCAN_FRAMES.min(steps.len()))
            .rev()
            .find(|&k| jump(k, |s| s.0, REFERENCE_JUMP_DEG) || jump(k, |s| s.1, root_jump))
            .map_or(0, |k| k + 1)
    }

    /// The same clip without its first `n` frames.
    #[must_use]
    pub fn without_leading_frames(&self, n: usize) -> Self {
        let mut out = self.clone();
        let start = n.saturating_mul(self.channel_count).min(self.values.len());
        out.values.drain(..start);
        out
    }

    /// The largest side of the rest skeleton's bounding box (every joint and end site), file
    /// units.
    #[must_use]
    pub fn rest_extent(&self) -> f64 {
        let (_, joints) = self.global_pose(None);
        // In the rest pose every joint frame is the file frame, so an end site is its offset away.
        let ends = self
            .joints
            .iter()
            .zip(&joints)
            .filter_map(|(j, p)| j.end_site.map(|e| *p + e));
        let (lo, hi) = joints.iter().copied().chain(ends).fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        );
        (hi - lo).max_element().max(0.0)
    }

    /// The file's length unit, told from the size of its rest skeleton (BVH does not record
    /// one): of metres, centimetres, millimetres, inches and the CMU unit, the one that makes
    /// the skeleton's largest extent ([`Bvh::rest_extent`]) nearest a person's 1.6 m (nearest by
    /// ratio). That is right for any skeleton from 1.1 to 2.3 m across; an error when even the
    /// nearest unit leaves it outside 0.8..=3.2 m.
    pub fn detect_units(&self) -> BvhResult<BvhUnits> {
        const TYPICAL_M: f64 = 1.6;
        let extent = self.rest_extent();
        let size_of = |u: BvhUnits| extent * u.metres_per_unit().unwrap_or(1.0);
        let best = BvhUnits::NAMED
            .into_iter()
            .min_by(|&a, &b| {
                (size_of(a) / TYPICAL_M)
                    .ln()
                    .abs()
                    .total_cmp(&(size_of(b) / TYPICAL_M).ln().abs())
            })
            .unwrap_or(BvhUnits::Metres);
        if (0.8..=3.2).contains(&size_of(best)) {
            Ok(best)
        } else {
            Err(BvhError::Units(format!(
                "the rest skeleton spans {extent:.4} file units, which no unit (m, cm, mm, in, \
                 cmu) makes a person's size (0.8 to 3.2 m); give the file's unit"
            )))
        }
    }

    /// The same clip with its lengths (offsets, end sites, position channels) multiplied by
    /// `metres_per_unit`.
    #[must_use]
    pub fn scaled(&self, metres_per_unit: f64) -> Self {
        let mut out = self.clone();
        for joint in &mut out.joints {
            joint.offset *= metres_per_unit;
            joint.end_site = joint.end_site.map(|e| e * metres_per_unit);
        }
        let positions: Vec<usize> = self
            .joints
            .iter()
            .flat_map(|j| {
                j.channels.iter().enumerate().filter_map(move |(k, c)| {
                    matches!(
                        c,
                        BvhChannel::Xposition | BvhChannel::Yposition | BvhChannel::Zposition
                    )
                    .then_some(j.first_channel + k)
                })
            })
            .collect();
        if self.channel_count > 0 {
            for frame in out.values.chunks_exact_mut(self.channel_count) {
                for &c in &positions {
                    frame[c] *= metres_per_unit;
                }
            }
        }
        out
    }

    /// Global rotations (joint frame → file frame) and positions of every joint, file units, for
    /// one frame's values, or for the rest pose (all channels zero) when `values` is `None`.
    #[must_use]
    pub fn global_pose(&self, values: Option<&[f64]>) -> (Vec<DQuat>, Vec<DVec3>) {
        let mut rotations: Vec<DQuat> = Vec::with_capacity(self.joints.len());
        let mut positions: Vec<DVec3> = Vec::with_capacity(self.joints.len());
        for joint in &self.joints {
            let (local, translation) = joint.local_transform(values);
            let (rotation, position) = match joint.parent {
                Some(p) if p < rotations.len() => (
                    (rotations[p] * local).normalize(),
                    positions[p] + rotations[p] * translation,
                ),
                _ => (local.normalize(), translation),
            };
            rotations.push(rotation);
            positions.push(position);
        }
        (rotations, positions)
    }
}

#[allow(
    clippy::too_many_lines,
    reason = "one joint block of the grammar, read in order"
)]
fn parse_joint<'a>(
    tokens: &mut Tokens<'a>,
    keyword: Token<'a>,
    parent: Option<usize>,
    depth: usize,
    joints: &mut Vec<BvhJoint>,
    channel_count: &mut usize,
) -> BvhResult<()> {
    if depth > MAX_DEPTH {
        return Err(syntax(
            keyword,
            &format!("joints nest deeper than {MAX_DEPTH} levels"),
        ));
    }
    let name = tokens.next("a joint name")?;
    if name.text == "{" {
        return Err(syntax(name, "a joint needs a name before `{`"));
    }
    if joints.iter().any(|j| j.name == name.text) {
        return Err(syntax(
            name,
            &format!("joint `{}` is defined twice", name.text),
        ));
    }
    tokens.expect("{")?;
    tokens.expect("OFFSET")?;
    let offset = DVec3::new(
        tokens.number("an offset x")?,
        tokens.number("an offset y")?,
        tokens.number("an offset z")?,
    );
    let index = joints.len();
    joints.push(BvhJoint {
        name: name.text.to_owned(),
        parent,
        offset,
        channels: Vec::new(),
        first_channel: *channel_count,
        end_site: None,
    });
    if tokens
        .peek()
        .is_some_and(|t| t.text.eq_ignore_ascii_case("CHANNELS"))
    {
        tokens.next("`CHANNELS`")?;
        let count_token = tokens.next("a channel count")?;
        let count: usize = count_token
            .text
            .parse()
            .ok()
            .filter(|&n| n <= 6)
            .ok_or_else(|| {
                syntax(
                    count_token,
                    &format!(
                        "expected a channel count 0..=6, found `{}`",
                        count_token.text
                    ),
                )
            })?;
        let mut channels = Vec::with_capacity(count);
        for _ in 0..count {
            let t = tokens.next("a channel name")?;
            let channel = BvhChannel::parse(t.text).ok_or_else(|| {
                syntax(
                    t,
                    &format!(
                        "unknown channel `{}` (Xposition, Yposition, Zposition, Xrotation, \
                         Yrotation, Zrotation)",
                        t.text
                    ),
                )
            })?;
            channels.push(channel);
        }
        *channel_count += count;
        joints[index].channels = channels;
    } else if parent.is_none() {
        let t = tokens.next("`CHANNELS`")?;
        return Err(syntax(
            t,
            &format!("expected `CHANNELS` for the root, found `{}`", t.text),
        ));
    }
    loop {
        let t = tokens.next("`JOINT`, `End Site` or `}`")?;
        match t.text {
            "}" => return Ok(()),
            s if s.eq_ignore_ascii_case("JOINT") => {
                parse_joint(tokens, t, Some(index), depth + 1, joints, channel_count)?;
            }
            s if s.eq_ignore_ascii_case("End") => {
                tokens.expect("Site")?;
                tokens.expect("{")?;
                tokens.expect("OFFSET")?;
                let end = DVec3::new(
                    tokens.number("an End Site offset x")?,
                    tokens.number("an End Site offset y")?,
                    tokens.number("an End Site offset z")?,
                );
                tokens.expect("}")?;
                joints[index].end_site = Some(end);
            }
            other => {
                return Err(syntax(
                    t,
                    &format!("expected `JOINT`, `End Site` or `}}`, found `{other}`"),
                ));
            }
        }
    }
}

/// A map from BVH joint names to the parts of Table 1.
///
/// Explicit entries are looked up first; a map built on the Table 1 names then also matches
/// joints named as the parts are (`LeftUpLeg`, `RightHandIndex1`, …), after dropping any
/// namespace prefix such as Mixamo's `mixamorig:`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct JointMap {
    explicit: HashMap<String, BoneId>,
    table1_names: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    map: HashMap<String, String>,
}

// The CMU database in its 3ds Max-friendly BVH conversion (the shared clips' names).
const CMU: [(&str, &str); 21] = [
    ("Hips", "Hips"),
    ("LeftHip", "LeftUpLeg"),
    ("LeftKnee", "LeftLeg"),
    ("LeftAnkle", "LeftFoot"),
    ("RightHip", "RightUpLeg"),
    ("RightKnee", "RightLeg"),
    ("RightAnkle", "RightFoot"),
    ("lowerback", "Spine"),
    ("Chest", "Spine1"),
    ("Chest2", "Spine2"),
    ("lowerneck", "Neck"),
    ("Neck", "Neck1"),
    ("Head", "Head"),
    ("LeftCollar", "LeftShoulder"),
    ("LeftShoulder", "LeftArm"),
    ("LeftElbow", "LeftForeArm"),
    // `lhand` sits at the wrist and its rotation includes the wrist's: it orients the hand.
    ("lhand", "LeftHand"),
    ("RightCollar", "RightShoulder"),
    ("RightShoulder", "RightArm"),
    ("RightElbow", "RightForeArm"),
    ("rhand", "RightHand"),
];

// The CMU database in its MotionBuilder-friendly conversion: Table 1 names except the spine.
const CMU_MOTIONBUILDER: [(&str, &str); 3] = [
    ("LowerBack", "Spine"),
    ("Spine", "Spine1"),
    ("Spine1", "Spine2"),
];

impl JointMap {
    /// An empty map.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Joints named as the parts of Table 1, with or without a namespace prefix: the
    /// convention of Mixamo (`mixamorig:LeftUpLeg`), of many mocap exporters, and of mocapd.
    #[must_use]
    pub fn table1() -> Self {
        Self {
            explicit: HashMap::new(),
            table1_names: true,
        }
    }

    /// Mixamo's rig (`mixamorig:` prefix, Table 1 names): the same as [`JointMap::table1`].
    #[must_use]
    pub fn mixamo() -> Self {
        Self::table1()
    }

    /// The CMU database's 3ds Max-friendly BVH names (`LeftHip` drives the thigh, `LeftCollar`
    /// is the clavicle, `LeftShoulder` the upper arm).
    #[must_use]
    pub fn cmu() -> Self {
        Self::from_pairs(&CMU, false)
    }

    /// The CMU database's MotionBuilder-friendly BVH names (`LowerBack`, `Spine`, `Spine1` for
    /// the three spine parts; otherwise the Table 1 names).
    #[must_use]
    pub fn cmu_motionbuilder() -> Self {
        Self::from_pairs(&CMU_MOTIONBUILDER, true)
    }

    fn from_pairs(pairs: &[(&str, &str)], table1_names: bool) -> Self {
        let explicit = pairs
            .iter()
            .filter_map(|&(joint, part)| Some((joint.to_owned(), BoneId::from_name(part).ok()?)))
            .collect();
        Self {
            explicit,
            table1_names,
        }
    }

    /// Parses a TOML map: a `[map]` table of BVH joint name → Table 1 part name, e.g.
    /// `"LeftHip" = "LeftUpLeg"`.
    pub fn from_toml(text: &str) -> BvhResult<Self> {
        let file: MapFile = toml::from_str(text).map_err(|e| BvhError::Map(e.to_string()))?;
        let mut explicit = HashMap::new();
        let mut seen: HashMap<BoneId, String> = HashMap::new();
        for (joint, part) in file.map {
            let bone = BoneId::from_name(&part).map_err(|_| {
                BvhError::Map(format!(
                    "[map] \"{joint}\" = \"{part}\": \"{part}\" is not a Table 1 part name"
                ))
            })?;
            if let Some(other) = seen.insert(bone, joint.clone()) {
                return Err(BvhError::Map(format!(
                    "[map]: part \"{part}\" is mapped from both \"{other}\" and \"{joint}\""
                )));
            }
            explicit.insert(joint, bone);
        }
        Ok(Self {
            explicit,
            table1_names: false,
        })
    }

    /// Reads a TOML map file (see [`JointMap::from_toml`]).
    pub fn from_file(path: impl AsRef<Path>) -> BvhResult<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| BvhError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml(&text)
    }

    /// Adds or replaces one entry.
    pub fn insert(&mut self, joint: impl Into<String>, part: BoneId) {
        self.explicit.insert(joint.into(), part);
    }

    /// The part a joint drives, if any.
    #[must_use]
    pub fn part_for(&self, joint: &str) -> Option<BoneId> {
        if let Some(&bone) = self.explicit.get(joint) {
            return Some(bone);
        }
        if self.table1_names {
            let bare = joint.rsplit(':').next().unwrap_or(joint);
            return BoneId::from_name(bare).ok();
        }
        None
    }

    /// The built-in map that matches most of a file's joints (CMU, CMU MotionBuilder-friendly,
    /// or Table 1 / Mixamo names).
    #[must_use]
    pub fn detect(bvh: &Bvh) -> Self {
        let count = |map: &Self| {
            bvh.joints
                .iter()
                .filter(|j| map.part_for(&j.name).is_some())
                .count()
        };
        let cmu = Self::cmu();
        let table1 = Self::table1();
        let mut best = if count(&cmu) > count(&table1) {
            cmu
        } else {
            table1
        };
        if bvh.joint_index("LowerBack").is_some() {
            let mb = Self::cmu_motionbuilder();
            if count(&mb) >= count(&best) {
                best = mb;
            }
        }
        best
    }
}

impl fmt::Display for JointMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} explicit entries{}",
            self.explicit.len(),
            if self.table1_names {
                " + Table 1 names"
            } else {
                ""
            }
        )
    }
}

/// The pose held before a clip starts, for calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HoldPose {
    /// Standing, arms hanging at the sides, palms toward the thighs: every part at identity.
    #[default]
    NPose,
    /// Standing, arms stretched out to the sides, palms down.
    TPose,
}

impl HoldPose {
    /// The pose's local rotations (each part relative to its parent; Hips facing +X).
    #[must_use]
    pub fn local_rotations(self) -> [DQuat; BoneId::COUNT] {
        let mut q = [DQuat::IDENTITY; BoneId::COUNT];
        if self == Self::TPose {
            // Turning about the forward axis lifts a hanging arm to the side.
            q[BoneId::RIGHT_ARM.index()] = DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2);
            q[BoneId::LEFT_ARM.index()] = DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2);
        }
        q
    }
}

/// The default cutoff of the smoothing of the frames the modules sense, Hz: the top of the
/// 4–20 Hz that studies of human movement low-pass their marker data at (6 Hz the most
/// common), since clips of turns and hops move faster than walking.
pub const DEFAULT_SMOOTHING_HZ: f64 = 20.0;

/// How a clip is placed and held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhOptions {
    /// Seconds of calibration hold before the clip's first frame.
    pub hold_s: f64,
    /// Seconds over which the hold blends into the first frame (the end of the hold).
    pub blend_s: f64,
    /// The pose held.
    pub hold_pose: HoldPose,
    /// The file's length unit.
    pub units: BvhUnits,
    /// Whether the file's first frame is motion or a reference pose to leave out.
    pub first_frame: BvhFirstFrame,
    /// The cutoff of the zero-lag low-pass filter the frames that the modules sense pass
    /// through, Hz (0: none; default [`DEFAULT_SMOOTHING_HZ`]). Optical recordings carry marker
    /// and fitting noise that no body moves with, and the virtual suit's accelerometers,
    /// differentiating the motion twice, would read it as tens of g. The clip's own pose (the
    /// truth a solver is scored against) is not smoothed.
    pub smoothing_hz: f64,
}

impl Default for BvhOptions {
    fn default() -> Self {
        Self {
            hold_s: 3.0,
            blend_s: 0.5,
            hold_pose: HoldPose::NPose,
            units: BvhUnits::Auto,
            first_frame: BvhFirstFrame::Auto,
            smoothing_hz: DEFAULT_SMOOTHING_HZ,
        }
    }
}

/// What a BVH file's first frame is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BvhFirstFrame {
    /// Told from the motion: the leading frames that hold a reference pose are left out
    /// ([`Bvh::leading_reference_frames`]).
    #[default]
    Auto,
    /// Motion: every frame plays.
    Motion,
    /// A reference pose (a T-pose for retargeting): the clip starts at frame 1.
    Reference,
}

impl std::str::FromStr for BvhFirstFrame {
    type Err = BvhError;

    fn from_str(s: &str) -> BvhResult<Self> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "motion" => Ok(Self::Motion),
            "reference" => Ok(Self::Reference),
            other => Err(BvhError::Retarget(format!(
                "first frame `{other}`: auto, motion or reference"
            ))),
        }
    }
}

/// A turn of some joint from one frame to the next above this, degrees, far beyond the turns
/// that follow ([`REFERENCE_JUMP_RATIO`]), ends a reference pose.
const REFERENCE_JUMP_DEG: f64 = 20.0;
/// How many times the largest turn (or root move) over the following steps a jump must be.
const REFERENCE_JUMP_RATIO: f64 = 5.0;
/// How many following steps between frames a jump is compared with.
const REFERENCE_CHECK_FRAMES: usize = 10;
/// How many leading frames may hold a reference pose: 0.1 s at 120 Hz.
const REFERENCE_SCAN_FRAMES: usize = 12;
/// A move of the root from one frame to the next above this share of the rest skeleton's size,
/// far beyond the moves that follow, ends a reference pose or a frozen start.
const REFERENCE_ROOT_JUMP_OF_SIZE: f64 = 0.012;

/// The length unit of a BVH file's offsets and root positions (the format does not say).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum BvhUnits {
    /// Told from the size of the rest skeleton ([`Bvh::detect_units`]).
    #[default]
    Auto,
    /// Metres (`m`).
    Metres,
    /// Centimetres (`cm`): Mixamo, most animation packages.
    Centimetres,
    /// Millimetres (`mm`).
    Millimetres,
    /// Inches (`in`).
    Inches,
    /// The CMU database's unit (`cmu`): its ASF length unit, 1/0.45 inch = 0.05644 m, which its
    /// BVH conversions keep (CMU motion capture FAQ).
    Cmu,
    /// Any other unit: metres per file unit (a positive number).
    MetresPerUnit(f64),
}

impl BvhUnits {
    /// The units with a name, in the order [`Bvh::detect_units`] considers them.
    pub const NAMED: [Self; 5] = [
        Self::Metres,
        Self::Centimetres,
        Self::Millimetres,
        Self::Inches,
        Self::Cmu,
    ];

    /// Metres per file unit; `None` for [`BvhUnits::Auto`].
    #[must_use]
    pub fn metres_per_unit(self) -> Option<f64> {
        match self {
            Self::Auto => None,
            Self::Metres => Some(1.0),
            Self::Centimetres => Some(0.01),
            Self::Millimetres => Some(0.001),
            Self::Inches => Some(0.0254),
            Self::Cmu => Some(0.0254 / 0.45),
            Self::MetresPerUnit(m) => Some(m),
        }
    }
}

impl fmt::Display for BvhUnits {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Auto => f.write_str("auto"),
            Self::Metres => f.write_str("m"),
            Self::Centimetres => f.write_str("cm"),
            Self::Millimetres => f.write_str("mm"),
            Self::Inches => f.write_str("in"),
            Self::Cmu => f.write_str("cmu"),
            Self::MetresPerUnit(m) => write!(f, "{m}"),
        }
    }
}

impl std::str::FromStr for BvhUnits {
    type Err = BvhError;

    /// `auto`, `m`, `cm`, `mm`, `in`, `cmu`, or metres per file unit (a number in 1e-6..=1e3).
    fn from_str(s: &str) -> BvhResult<Self> {
        Ok(match s.trim() {
            "auto" => Self::Auto,
            "m" => Self::Metres,
            "cm" => Self::Centimetres,
            "mm" => Self::Millimetres,
            "in" => Self::Inches,
            "cmu" => Self::Cmu,
            other => other
                .parse::<f64>()
                .ok()
                .filter(|m| (1e-6..=1e3).contains(m))
                .map(Self::MetresPerUnit)
                .ok_or_else(|| {
                    BvhError::Units(format!(
                        "`{other}`: allowed: auto, m, cm, mm, in, cmu, or metres per file unit \
                         (1e-6 to 1000)"
                    ))
                })?,
        })
    }
}

/// A BVH clip retargeted onto the 59 parts, played as a [`Motion`].
///
/// Every mapped part's world orientation is the mapped joint's global orientation, turned from
/// the file's Y-up frame into the world's Z-up frame and made relative to the clip's rest pose,
/// so that identity is mocapd's rest pose (N-pose facing +X). The rest-pose correction of each
/// part is the shortest rotation from the model's segment direction to the file's (the file's
/// rest pose may have splayed legs, an A- or T-pose). Unmapped parts follow their parent. The
/// clip is turned about the vertical and moved so that its first frame faces +X with the hips
/// above the origin; the file's floor (y = 0) is the world's floor.
///
/// Between frames the motion is a cubic Hermite curve, C¹ in the rotations (cumulative form on
/// the unit quaternions, Catmull-Rom tangents) and in the root position, so the virtual suit's
/// angular rates and accelerations are meaningful. Before the clip: `hold_s` seconds in the
/// hold pose, blending over the last `blend_s` of them into the first frame, where the parts
/// turn at the clip's own pace (one-sided tangents) and the root is at rest; clip frame `k` is
/// at `clip_start_s() + k · frame_time_s`, where `clip_start_s` is the hold rounded to a whole
/// number of frames. After the last frame the clip holds it. The modules sense the same curve
/// through frames low-passed at [`BvhOptions::smoothing_hz`] ([`Motion::sensed_pose`]).
#[derive(Debug, Clone)]
pub struct BvhMotion {
    frame_time_s: f64,
    clip_start_s: f64,
    blend_s: f64,
    hold: [DQuat; BoneId::COUNT],
    hold_root_m: DVec3,
    frames: ClipFrames,
    /// The frames the modules sense, when smoothed ([`BvhOptions::smoothing_hz`]).
    sensed: Option<ClipFrames>,
    dimensions: BodyDimensions,
    mapped: [bool; BoneId::COUNT],
    toes_m: [Option<DVec3>; 2],
    ankle_height_m: f64,
    units: BvhUnits,
    reference_frames: usize,
}

// File frame (Y up, facing +Z, left +X) → world frame (Z up, facing +X, left +Y).
fn file_to_world() -> DQuat {
    DQuat::from_mat3(&DMat3::from_cols(DVec3::Y, DVec3::Z, DVec3::X))
}

// The continuation of a part's chain (the child a spine or limb goes on through).
fn chain_child(bone: BoneId) -> Option<BoneId> {
    match bone {
        BoneId::HIPS => Some(BoneId::SPINE),
        BoneId::SPINE1 => Some(BoneId::SPINE2),
        BoneId::RIGHT_HAND => Some(BoneId::RIGHT_IN_HAND_MIDDLE),
        BoneId::LEFT_HAND => Some(BoneId::LEFT_IN_HAND_MIDDLE),
        b => match b.children() {
            [only] => Some(*only),
            _ => None,
        },
    }
}

fn is_ancestor(bvh: &Bvh, ancestor: usize, mut joint: usize) -> bool {
    while let Some(p) = bvh.joints.get(joint).and_then(|j| j.parent) {
        if p == ancestor {
            return true;
        }
        joint = p;
    }
    false
}

// The far end of a joint's first-child chain (end site included), in rest positions.
fn chain_end(bvh: &Bvh, joint: usize, rest: &[DVec3]) -> Option<DVec3> {
    let mut j = joint;
    loop {
        if let Some(child) = bvh.joints.iter().position(|c| c.parent == Some(j)) {
            j = child;
        } else {
            let end = bvh.joints.get(j)?.end_site.unwrap_or(DVec3::ZERO);
            let p = *rest.get(j)? + end;
            return (p.distance(rest[joint]) > 1e-9).then_some(p);
        }
    }
}

fn shortest(q: DQuat) -> DQuat {
    if q.w < 0.0 { -q } else { q }
}

impl BvhMotion {
    /// Retargets a parsed clip through a joint map.
    #[allow(
        clippy::too_many_lines,
        reason = "one retargeting pass over per-part arrays; its steps are commented in order"
    )]
    pub fn new(bvh: &Bvh, map: &JointMap, options: BvhOptions) -> BvhResult<Self> {
        let units = match options.units {
            BvhUnits::Auto => bvh.detect_units()?,
            given => given,
        };
        let metres_per_unit = units.metres_per_unit().unwrap_or(1.0);
        let reference_frames = match options.first_frame {
            BvhFirstFrame::Auto => bvh.leading_reference_frames(),
            BvhFirstFrame::Motion => 0,
            BvhFirstFrame::Reference => 1,
        };
        let bvh = &bvh
            .without_leading_frames(reference_frames)
            .scaled(metres_per_unit);
        let n_frames = bvh.frame_count();
        if n_frames == 0 {
            return Err(BvhError::Retarget("the clip has no frames".into()));
        }
        let mut joint_of: [Option<usize>; BoneId::COUNT] = [None; BoneId::COUNT];
        for (j, joint) in bvh.joints.iter().enumerate() {
            if let Some(bone) = map.part_for(&joint.name) {
                if let Some(other) = joint_of[bone.index()] {
                    return Err(BvhError::Retarget(format!(
                        "part {} is mapped from both `{}` and `{}`",
                        bone.name(),
                        bvh.joints[other].name,
                        joint.name
                    )));
                }
                joint_of[bone.index()] = Some(j);
            }
        }
        let Some(hips_joint) = joint_of[BoneId::HIPS.index()] else {
            return Err(BvhError::Retarget(
                "no joint maps to Hips; give a map with an entry for the root".into(),
            ));
        };
        // Nearest mapped ancestor part of each part, and hierarchy consistency.
        let mut mapped_ancestor: [Option<BoneId>; BoneId::COUNT] = [None; BoneId::COUNT];
        for &bone in &DEPTH_FIRST[1..] {
            let mut a = bone.parent();
            while let Some(p) = a {
                if joint_of[p.index()].is_some() {
                    break;
                }
                a = p.parent();
            }
            mapped_ancestor[bone.index()] = a;
            if let (Some(j), Some(a)) = (joint_of[bone.index()], a) {
                let ja = joint_of[a.index()].unwrap_or(hips_joint);
                if !is_ancestor(bvh, ja, j) {
                    return Err(BvhError::Retarget(format!(
                        "part {} (joint `{}`) is not below part {} (joint `{}`) in the file's \
                         hierarchy",
                        bone.name(),
                        bvh.joints[j].name,
                        a.name(),
                        bvh.joints[ja].name
                    )));
                }
            }
        }
        let c0 = file_to_world();
        let (_, rest) = bvh.global_pose(None);
        let rest_world = |j: usize| c0 * rest[j];

        // Height from the file's rest skeleton: head key point (plus the head's end, or the
        // model's head proportion) above the lowest foot, plus the model's ankle height.
        let z_of = |bone: BoneId| joint_of[bone.index()].map(|j| rest_world(j).z);
        let foot_z = [BoneId::RIGHT_FOOT, BoneId::LEFT_FOOT]
            .into_iter()
            .filter_map(z_of)
            .fold(f64::INFINITY, f64::min);
        let head_z = z_of(BoneId::HEAD)
            .or_else(|| z_of(BoneId::NECK1))
            .or_else(|| z_of(BoneId::NECK));
        let head_end = joint_of[BoneId::HEAD.index()]
            .and_then(|j| chain_end(bvh, j, &rest))
            .map(|p| (c0 * p).z);
        let ankle_ratio = f64::from(BodyDimensions::from_height(1.0).ankle_height_m());
        let height_m = match (head_z, foot_z.is_finite()) {
            (Some(h), true) => match head_end {
                Some(top) => (top - foot_z) / (1.0 - ankle_ratio),
                None => (h - foot_z) / (1.0 - ankle_ratio - 0.13),
            },
            _ => 1.75,
        };
        let height_m = if height_m.is_finite() && height_m > 0.3 && height_m < 3.0 {
            height_m
        } else {
            1.75
        };
        #[allow(
            clippy::cast_possible_truncation,
            reason = "heights are metres, far inside f32"
        )]
        let defaults = BodyDimensions::from_height(height_m as f32);
        let default_offset = |bone: BoneId| defaults.offset(bone).as_dvec3();

        // Rest-pose correction: the file's segment direction against the model's.
        let mut rest_fix = [DQuat::IDENTITY; BoneId::COUNT];
        for bone in BoneId::all() {
            let Some(j) = joint_of[bone.index()] else {
                continue;
            };
            if matches!(bone, BoneId::HIPS | BoneId::RIGHT_FOOT | BoneId::LEFT_FOOT) {
                continue; // the file's rest pose is taken as upright with the feet flat
            }
            let mut model = DVec3::ZERO;
            let mut file = None;
            let mut c = chain_child(bone);
            while let Some(child) = c {
                model += default_offset(child);
                if let Some(jc) = joint_of[child.index()] {
                    file = Some(rest_world(jc) - rest_world(j));
                    break;
                }
                c = chain_child(child);
            }
            let file = file.or_else(|| chain_end(bvh, j, &rest).map(|p| c0 * p - rest_world(j)));
            if model.length() < 1e-9 {
                model = DVec3::Z; // an end part (the head) points up
            }
            if let Some(file) = file.filter(|f| f.length() > 1e-9) {
                let fix = DQuat::from_rotation_arc(model.normalize(), file.normalize());
                if fix.angle_between(DQuat::IDENTITY) > 0.5f64.to_radians() {
                    rest_fix[bone.index()] = fix;
                }
            }
        }

        // Offsets: mapped parts exactly as the file places them; unmapped parts between mapped
        // ones share the span by the model's proportions; others keep the model's.
        let mut offsets = [DVec3::ZERO; BoneId::COUNT];
        let mut assigned = [false; BoneId::COUNT];
        let has_mapped_below = |bone: BoneId| {
            BoneId::all().any(|b| {
                joint_of[b.index()].is_some() && {
                    let mut p = b.parent();
                    loop {
                        match p {
                            Some(x) if x == bone => break true,
                            Some(x) => p = x.parent(),
                            None => break false,
                        }
                    }
                }
            })
        };
        for &bone in &DEPTH_FIRST[1..] {
            let i = bone.index();
            match (joint_of[i], mapped_ancestor[i]) {
                (Some(j), Some(a)) => {
                    let ja = joint_of[a.index()].unwrap_or(hips_joint);
                    let span = rest_fix[a.index()].inverse() * (rest_world(j) - rest_world(ja));
                    let mut between = Vec::new();
                    let mut p = bone.parent();
                    while let Some(m) = p {
                        if m == a {
                            break;
                        }
                        between.push(m);
                        p = m.parent();
                    }
                    let done: DVec3 = between
                        .iter()
                        .filter(|m| assigned[m.index()])
                        .map(|m| offsets[m.index()])
                        .sum();
                    let remaining = span - done;
                    let open: Vec<BoneId> = between
                        .iter()
                        .copied()
                        .filter(|m| !assigned[m.index()])
                        .collect();
                    let total: f64 = open
                        .iter()
                        .map(|&m| default_offset(m).length())
                        .sum::<f64>()
                        + default_offset(bone).length();
                    let mut used = DVec3::ZERO;
                    for m in open {
                        let share = if total > 0.0 {
                            default_offset(m).length() / total
                        } else {
                            0.0
                        };
                        offsets[m.index()] = remaining * share;
                        used += remaining * share;
                        assigned[m.index()] = true;
                    }
                    offsets[i] = remaining - used;
                    assigned[i] = true;
                }
                _ => {
                    if !has_mapped_below(bone) {
                        offsets[i] = default_offset(bone);
                        assigned[i] = true;
                    }
                }
            }
        }
        for bone in BoneId::all() {
            if !assigned[bone.index()] {
                offsets[bone.index()] = default_offset(bone);
            }
        }
        // Hip height: the lowest rest foot key point at the model's ankle height.
        let mut rest_z = [0.0f64; BoneId::COUNT];
        for &bone in &DEPTH_FIRST[1..] {
            let p = bone.parent().unwrap_or(BoneId::HIPS);
            rest_z[bone.index()] = rest_z[p.index()] + offsets[bone.index()].z;
        }
        let lowest = rest_z[BoneId::RIGHT_FOOT.index()].min(rest_z[BoneId::LEFT_FOOT.index()]);
        offsets[BoneId::HIPS.index()] =
            DVec3::new(0.0, 0.0, -lowest + f64::from(defaults.ankle_height_m()));
        #[allow(
            clippy::cast_possible_truncation,
            reason = "skeleton sizes are metres, far inside f32"
        )]
        let mut dimensions = BodyDimensions {
            height_m: height_m as f32,
            offsets: offsets.map(|o| o.as_vec3()),
            foot_sole: FootSole::from_height(height_m as f32),
        };

        // Orientation of each mapped part per frame, world frame before the heading turn.
        let part_orientations = |values: &[f64]| {
            let (rotations, positions) = bvh.global_pose(Some(values));
            let mut parts = [DQuat::IDENTITY; BoneId::COUNT];
            for &bone in &DEPTH_FIRST {
                let i = bone.index();
                parts[i] = match (joint_of[i], bone.parent()) {
                    (Some(j), _) => (c0 * rotations[j] * c0.inverse() * rest_fix[i]).normalize(),
                    (None, Some(parent)) => parts[parent.index()],
                    (None, None) => DQuat::IDENTITY,
                };
            }
            (parts, c0 * positions[hips_joint])
        };
        let first = bvh
            .frame(0)
            .ok_or_else(|| BvhError::Retarget("the clip has no frames".into()))?;
        let (o0, root0) = part_orientations(first);
        let forward = o0[BoneId::HIPS.index()] * DVec3::X;
        let heading = forward.y.atan2(forward.x);
        let turn = DQuat::from_rotation_z(-heading);
        let shift = {
            let r = turn * root0;
            DVec3::new(-r.x, -r.y, 0.0)
        };
        let mut local: Vec<[DQuat; BoneId::COUNT]> = Vec::with_capacity(n_frames);
        let mut roots_m: Vec<DVec3> = Vec::with_capacity(n_frames);
        for k in 0..n_frames {
            let values = bvh.frame(k).unwrap_or(first);
            let (o, root) = part_orientations(values);
            let mut l = [DQuat::IDENTITY; BoneId::COUNT];
            for &bone in &DEPTH_FIRST {
                let i = bone.index();
                l[i] = match bone.parent() {
                    None => (turn * o[i]).normalize(),
                    Some(p) => (o[p.index()].inverse() * o[i]).normalize(),
                };
            }
            // Keep consecutive frames in one hemisphere so the curve takes the short way.
            if let Some(prev) = local.last() {
                for (q, p) in l.iter_mut().zip(prev.iter()) {
                    if q.dot(*p) < 0.0 {
                        *q = -*q;
                    }
                }
            }
            local.push(l);
            roots_m.push(turn * root + shift);
        }
        // The ankles' height above the file's floor when the foot is down: a low percentile of
        // the lower ankle over the clip (the model's proportion if the feet are not mapped).
        let ankle_height_m = {
            let mut lows: Vec<f64> = Vec::with_capacity(n_frames);
            let feet: Vec<usize> = [BoneId::RIGHT_FOOT, BoneId::LEFT_FOOT]
                .iter()
                .filter_map(|f| joint_of[f.index()])
                .collect();
            for k in 0..n_frames {
                let (_, p) = bvh.global_pose(bvh.frame(k));
                let low = feet
                    .iter()
                    .map(|&j| (c0 * p[j]).z)
                    .fold(f64::INFINITY, f64::min);
                if low.is_finite() {
                    lows.push(low);
                }
            }
            lows.sort_by(f64::total_cmp);
            let model = f64::from(defaults.ankle_height_m());
            lows.get(lows.len() / 20)
                .copied()
                .filter(|&h| h > 0.2 * model && h < 3.0 * model)
                .unwrap_or(model)
        };
        // A cutoff at or above half the frame rate leaves the frames as they are.
        let smoothing = options.smoothing_hz > 0.0 && options.smoothing_hz < 0.5 / bvh.frame_time_s;
        let sensed = smoothing.then(|| {
            let (mut local, mut roots_m) = (local.clone(), roots_m.clone());
            smooth_frames(
                &mut local,
                &mut roots_m,
                options.smoothing_hz,
                1.0 / bvh.frame_time_s,
            );
            ClipFrames::new(local, roots_m)
        });
        let frames = ClipFrames::new(local, roots_m);
        let frames_held = (options.hold_s.max(0.0) / bvh.frame_time_s).round();
        let clip_start_s = frames_held * bvh.frame_time_s;
        let mut mapped = [false; BoneId::COUNT];
        for (m, j) in mapped.iter_mut().zip(joint_of.iter()) {
            *m = j.is_some();
        }
        let toes_m = [BoneId::RIGHT_FOOT, BoneId::LEFT_FOOT].map(|foot| {
            let j = joint_of[foot.index()]?;
            let end = chain_end(bvh, j, &rest)?;
            Some(rest_fix[foot.index()].inverse() * (c0 * end - rest_world(j)))
        });
        // The sole from the clip: the ankles' height over its floor, and the ball of the foot
        // short of the toe chain's tip (0.85 of its reach ahead of the ankle); the heel from the
        // proportions.
        let reach: Vec<f64> = toes_m.iter().flatten().map(|t| t.x).collect();
        let model = dimensions.foot_sole;
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_precision_loss,
            reason = "foot sizes in metres; at most two feet"
        )]
        {
            // A toe chain that ends behind the ankle or beyond three times the model's reach is
            // not a foot: the model's ball then.
            let ball_ahead_m = Some(reach.iter().sum::<f64>() / reach.len().max(1) as f64)
                .map(|r| (0.85 * r) as f32)
                .filter(|&b| b > 0.2 * model.ball_m.x && b < 3.0 * model.ball_m.x)
                .unwrap_or(model.ball_m.x);
            dimensions.foot_sole =
                FootSole::new(ankle_height_m as f32, -model.heel_m.x, ball_ahead_m);
        }
        let blend_s = options.blend_s.clamp(0.0, clip_start_s);
        let hold_root_m = DVec3::new(
            0.0,
            0.0,
            offsets[BoneId::HIPS.index()].z - f64::from(defaults.ankle_height_m()) + ankle_height_m,
        );
        Ok(Self {
            frame_time_s: bvh.frame_time_s,
            clip_start_s,
            blend_s,
            hold: options.hold_pose.local_rotations(),
            hold_root_m,
            frames,
            sensed,
            dimensions,
            mapped,
            toes_m,
            ankle_height_m,
            units,
            reference_frames,
        })
    }

    /// The ankles' height above the floor when a foot is down, m, estimated from the clip (a
    /// low percentile of the lower ankle's height; the file's floor is y = 0).
    #[must_use]
    pub fn ankle_height_m(&self) -> f64 {
        self.ankle_height_m
    }

    /// The file's length unit: as given in [`BvhOptions::units`], or the one detected.
    #[must_use]
    pub fn units(&self) -> BvhUnits {
        self.units
    }

    /// How many of the file's leading frames held a reference pose and were left out of the
    /// clip ([`BvhOptions::first_frame`]).
    #[must_use]
    pub fn skipped_reference_frames(&self) -> usize {
        self.reference_frames
    }

    /// Reads a clip and retargets it, with a TOML map file or else the built-in map that fits.
    pub fn from_file(
        path: impl AsRef<Path>,
        map_file: Option<&Path>,
        options: BvhOptions,
    ) -> BvhResult<Self> {
        let bvh = Bvh::from_file(path)?;
        let map = match map_file {
            Some(p) => JointMap::from_file(p)?,
            None => JointMap::detect(&bvh),
        };
        Self::new(&bvh, &map, options)
    }

    /// The avatar's dimensions from the clip's skeleton (mapped parts exactly as in the file,
    /// the rest, fingers included, from the anthropometric proportions of its height).
    #[must_use]
    pub fn dimensions(&self) -> &BodyDimensions {
        &self.dimensions
    }

    /// Whether a part is driven by a joint of the file (others follow their parent).
    #[must_use]
    pub fn is_mapped(&self, bone: BoneId) -> bool {
        self.mapped[bone.index()]
    }

    /// The toe tip relative to the ankle in the foot's frame, m, when the file has a toe chain
    /// below the mapped foot joint; `foot` is [`BoneId::RIGHT_FOOT`] or [`BoneId::LEFT_FOOT`].
    #[must_use]
    pub fn toe_offset_m(&self, foot: BoneId) -> Option<DVec3> {
        match foot {
            BoneId::RIGHT_FOOT => self.toes_m[0],
            BoneId::LEFT_FOOT => self.toes_m[1],
            _ => None,
        }
    }

    /// Number of clip frames.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.frames.local.len()
    }

    /// Seconds between clip frames.
    #[must_use]
    pub fn frame_time_s(&self) -> f64 {
        self.frame_time_s
    }

    /// When clip frame 0 plays: the hold rounded to whole frames, s.
    #[must_use]
    pub fn clip_start_s(&self) -> f64 {
        self.clip_start_s
    }

    /// When the last clip frame plays, s.
    #[must_use]
    pub fn end_s(&self) -> f64 {
        self.clip_start_s + (self.frame_count().saturating_sub(1)) as f64 * self.frame_time_s
    }

    /// The pose at `t_s` played from `frames`: the hold, the blend into frame 0, the clip.
    fn pose_from(&self, frames: &ClipFrames, t_s: f64) -> Pose {
        let blend_start = self.clip_start_s - self.blend_s;
        if t_s >= self.clip_start_s {
            return frames.pose(t_s - self.clip_start_s, self.frame_time_s);
        }
        if t_s < blend_start || self.blend_s <= 0.0 {
            return Pose {
                root_position_m: self.hold_root_m,
                local_rotations: self.hold,
            };
        }
        // From rest in the hold into frame 0, the parts turning at the clip's own pace there
        // (the same Hermite curve, its end tangents scaled from per frame to per blend).
        let s = ((t_s - blend_start) / self.blend_s).clamp(0.0, 1.0);
        let per_blend = self.blend_s / self.frame_time_s;
        let mut q = self.hold;
        for (i, h) in q.iter_mut().enumerate() {
            *h = hermite_rotation(
                *h,
                DVec3::ZERO,
                frames.local[0][i],
                frames.tangents[0][i] * per_blend,
                s,
            );
        }
        Pose {
            root_position_m: hermite(
                self.hold_root_m,
                DVec3::ZERO,
                frames.roots_m[0],
                frames.root_tangent_m(0) * per_blend,
                s,
            ),
            local_rotations: q,
        }
    }
}

impl Motion for BvhMotion {
    fn pose(&self, t_s: f64) -> Pose {
        self.pose_from(&self.frames, t_s)
    }

    fn sensed_pose(&self, t_s: f64) -> Pose {
        self.pose_from(self.sensed.as_ref().unwrap_or(&self.frames), t_s)
    }
}

/// A clip's frames as the curve between them is drawn: local rotations (consecutive frames in
/// one hemisphere), their Catmull-Rom tangents, and the root positions.
#[derive(Debug, Clone)]
struct ClipFrames {
    local: Vec<[DQuat; BoneId::COUNT]>,
    tangents: Vec<[DVec3; BoneId::COUNT]>,
    roots_m: Vec<DVec3>,
}

impl ClipFrames {
    fn new(local: Vec<[DQuat; BoneId::COUNT]>, roots_m: Vec<DVec3>) -> Self {
        let n_frames = local.len();
        let mut tangents = vec![[DVec3::ZERO; BoneId::COUNT]; n_frames];
        for k in 0..n_frames.saturating_sub(1) {
            for i in 0..BoneId::COUNT {
                let q = local[k][i];
                let ahead = shortest(q.inverse() * local[k + 1][i]).to_scaled_axis();
                // One-sided at frame 0: the parts start the clip at its own pace.
                tangents[k][i] = if k == 0 {
                    ahead
                } else {
                    let behind = shortest(q.inverse() * local[k - 1][i]).to_scaled_axis();
                    0.5 * (ahead - behind)
                };
            }
        }
        Self {
            local,
            tangents,
            roots_m,
        }
    }

    /// The root's tangent at frame `j`, m per frame: Catmull-Rom inside, zero at the clip's ends.
    /// The root starts at rest: a body already moving at frame 0 would have to skate its feet
    /// through the blend, and a solver rightly holds a foot that bears weight.
    fn root_tangent_m(&self, j: usize) -> DVec3 {
        let last = self.roots_m.len().saturating_sub(1);
        if j == 0 || j >= last {
            DVec3::ZERO
        } else {
            0.5 * (self.roots_m[j + 1] - self.roots_m[j - 1])
        }
    }

    /// The pose `clip_t_s` seconds after frame 0, frames `frame_time_s` apart (held at the ends).
    fn pose(&self, clip_t_s: f64, frame_time_s: f64) -> Pose {
        let last = self.local.len().saturating_sub(1);
        let f = (clip_t_s / frame_time_s).clamp(0.0, last as f64);
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "f is clamped to 0..=last"
        )]
        let k = (f.floor() as usize).min(last.saturating_sub(1));
        let s = (f - k as f64).clamp(0.0, 1.0);
        let k1 = (k + 1).min(last);
        let mut q = [DQuat::IDENTITY; BoneId::COUNT];
        for (i, out) in q.iter_mut().enumerate() {
            *out = hermite_rotation(
                self.local[k][i],
                self.tangents[k][i],
                self.local[k1][i],
                self.tangents[k1][i],
                s,
            );
        }
        Pose {
            root_position_m: hermite(
                self.roots_m[k],
                self.root_tangent_m(k),
                self.roots_m[k1],
                self.root_tangent_m(k1),
                s,
            ),
            local_rotations: q,
        }
    }
}

/// The cubic Hermite curve from `p0` (tangent `m0`) to `p1` (tangent `m1`) at `s` in 0..=1,
/// tangents per unit of `s`.
fn hermite(p0: DVec3, m0: DVec3, p1: DVec3, m1: DVec3, s: f64) -> DVec3 {
    let (s2, s3) = (s * s, s * s * s);
    p0 * (2.0 * s3 - 3.0 * s2 + 1.0)
        + m0 * (s3 - 2.0 * s2 + s)
        + p1 * (3.0 * s2 - 2.0 * s3)
        + m1 * (s3 - s2)
}

/// The same curve on the unit quaternions, in cumulative form (Kim, Kim and Shin, 1995): from
/// `q0` to `q1` with angular tangents `w0` and `w1` (rotation vectors in each end's own frame,
/// per unit of `s`).
fn hermite_rotation(q0: DQuat, w0: DVec3, q1: DQuat, w1: DVec3, s: f64) -> DQuat {
    let (b1, b2, b3) = (1.0 - (1.0 - s).powi(3), s * s * (3.0 - 2.0 * s), s * s * s);
    // The Bézier control rotations a third of each tangent in from its end.
    let (leave, arrive) = (w0 / 3.0, w1 / 3.0);
    let c1 = q0 * DQuat::from_scaled_axis(leave);
    let c2 = q1 * DQuat::from_scaled_axis(-arrive);
    let between = shortest(c1.inverse() * c2).to_scaled_axis();
    (q0 * DQuat::from_scaled_axis(leave * b1)
        * DQuat::from_scaled_axis(between * b2)
        * DQuat::from_scaled_axis(arrive * b3))
    .normalize()
}

/// Passes a clip's frames (local rotations, kept in one hemisphere from frame to frame, and
/// root positions) through a zero-lag low-pass filter with its cutoff at `cutoff_hz`: a
/// second-order Butterworth filter run forward and then backward (fourth order, no phase lag,
/// −6 dB at the cutoff), as biomechanics smooths marker trajectories (see docs/solver.md,
/// *BVH motion*). Rotations are filtered by component
/// and normalised, which is close to filtering on the sphere while frames are a few degrees
/// apart. The cutoff must lie below half the frame rate.
fn smooth_frames(
    local: &mut [[DQuat; BoneId::COUNT]],
    roots_m: &mut [DVec3],
    cutoff_hz: f64,
    rate_hz: f64,
) {
    let n = local.len().min(roots_m.len());
    if n < 3 {
        return;
    }
    let filter = Butterworth2::low_pass(cutoff_hz, rate_hz);
    let mut channel = vec![0.0; n];
    for i in 0..BoneId::COUNT {
        for c in 0..4 {
            filter.smooth_component(
                local,
                &mut channel,
                |frame| frame[i].to_array()[c],
                |frame, v| {
                    let mut q = frame[i].to_array();
                    q[c] = v;
                    frame[i] = DQuat::from_array(q);
                },
            );
        }
        for frame in local.iter_mut() {
            frame[i] = frame[i].normalize();
        }
    }
    for c in 0..3 {
        filter.smooth_component(roots_m, &mut channel, |r| r[c], |r, v| r[c] = v);
    }
}

/// A second-order Butterworth low-pass filter (bilinear transform, cutoff prewarped).
#[derive(Debug, Clone, Copy)]
struct Butterworth2 {
    b: [f64; 3],
    a: [f64; 2],
}

impl Butterworth2 {
    fn low_pass(cutoff_hz: f64, rate_hz: f64) -> Self {
        let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
        let norm = 1.0 / (1.0 + std::f64::consts::SQRT_2 * k + k * k);
        let b0 = k * k * norm;
        Self {
            b: [b0, 2.0 * b0, b0],
            a: [
                2.0 * (k * k - 1.0) * norm,
                (1.0 - std::f64::consts::SQRT_2 * k + k * k) * norm,
            ],
        }
    }

    /// Filters `x` in place forward, starting at rest on its first value.
    fn forward(&self, x: &mut [f64]) {
        let Some(&first) = x.first() else {
            return;
        };
        let (mut x1, mut x2, mut y1, mut y2) = (first, first, first, first);
        for v in x.iter_mut() {
            let x0 = *v;
            let y0 =
                self.b[0] * x0 + self.b[1] * x1 + self.b[2] * x2 - self.a[0] * y1 - self.a[1] * y2;
            (x2, x1, y2, y1) = (x1, x0, y1, y0);
            *v = y0;
        }
    }

    /// Filters one component of `items` (read by `get`, written by `set`) with [`Self::zero_lag`],
    /// `channel` (as long as `items`) holding it meanwhile.
    fn smooth_component<T>(
        &self,
        items: &mut [T],
        channel: &mut [f64],
        get: impl Fn(&T) -> f64,
        set: impl Fn(&mut T, f64),
    ) {
        for (v, item) in channel.iter_mut().zip(items.iter()) {
            *v = get(item);
        }
        self.zero_lag(channel);
        for (&v, item) in channel.iter().zip(items.iter_mut()) {
            set(item, v);
        }
    }

    /// Filters `x` in place forward and backward, with the ends extended by point reflection
    /// (so that a trend runs on through them) for as long as the filter takes to settle.
    fn zero_lag(&self, x: &mut [f64]) {
        let n = x.len();
        if n < 2 {
            return;
        }
        let pad = (n - 1).min(SMOOTHING_PAD_FRAMES);
        let (first, last) = (x[0], x[n - 1]);
        let mut ext: Vec<f64> = (1..=pad).rev().map(|k| 2.0 * first - x[k]).collect();
        ext.extend_from_slice(x);
        ext.extend((1..=pad).map(|k| 2.0 * last - x[n - 1 - k]));
        self.forward(&mut ext);
        ext.reverse();
        self.forward(&mut ext);
        ext.reverse();
        x.copy_from_slice(&ext[pad..pad + n]);
    }
}

/// How many frames each end of a clip is extended by before smoothing.
const SMOOTHING_PAD_FRAMES: usize = 60;
