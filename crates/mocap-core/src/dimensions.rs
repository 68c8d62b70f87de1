//! Body dimensions (rest offsets of the 59 parts) and forward kinematics over Table 1.
//!
//! Rest pose: standing upright facing +X (Y to the left, Z up), arms hanging at the sides with
//! the palms facing the thighs (N-pose). In the rest pose every part's orientation is the identity,
//! so a part's frame is the avatar's frame: x forward, y left, z up.

use glam::{Quat, Vec3};

use crate::{BoneId, DEPTH_FIRST};

/// The dimensions of one avatar: each part's key point relative to its parent's key point, in the
/// parent's frame, in the rest pose, m. The Hips entry is the hip centre above the floor.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyDimensions {
    /// Standing height, m.
    pub height_m: f32,
    /// Rest offsets indexed by [`BoneId::index`].
    pub offsets: [Vec3; BoneId::COUNT],
    /// Where a foot meets the floor; the same for both feet (the points lie in the foot's
    /// sagittal plane).
    pub foot_sole: FootSole,
}

/// The sole of a foot in the foot's frame relative to the ankle (its key point), rest pose, m:
/// the points a planted foot can pivot about.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootSole {
    /// The heel's sole point.
    pub heel_m: Vec3,
    /// The sole under the toe joints (ball of the foot).
    pub ball_m: Vec3,
}

impl FootSole {
    /// From proportions of standing height H (Drillis & Contini via Winter): ankle 0.039 H above
    /// the sole, foot length 0.152 H of which about a quarter lies behind the ankle; the ball of
    /// the foot 0.55 of the length ahead of the ankle.
    #[must_use]
    pub fn from_height(height_m: f32) -> Self {
        let length = FOOT_LENGTH * height_m;
        Self::new(ANKLE_HEIGHT * height_m, 0.25 * length, 0.55 * length)
    }

    /// From the sole's depth below the ankle and the heel's and the ball's distances behind and
    /// ahead of it, m.
    #[must_use]
    pub fn new(below_ankle_m: f32, heel_behind_m: f32, ball_ahead_m: f32) -> Self {
        Self {
            heel_m: Vec3::new(-heel_behind_m, 0.0, -below_ankle_m),
            ball_m: Vec3::new(ball_ahead_m, 0.0, -below_ankle_m),
        }
    }
}

// Segment proportions of standing height after Drillis & Contini (1966), as tabulated in
// D. A. Winter, "Biomechanics and Motor Control of Human Movement", 4th ed., Fig. 4.1:
// hip joint 0.530 H, knee 0.285 H, ankle 0.039 H, shoulder 0.818 H, chin 0.870 H, upper arm
// 0.186 H, forearm 0.146 H, hand 0.108 H, shoulder width 0.259 H, hip width 0.191 H.
const HIP_HEIGHT: f32 = 0.530;
const ANKLE_HEIGHT: f32 = 0.039;
const FOOT_LENGTH: f32 = 0.152;
const THIGH: f32 = 0.245;
const SHANK: f32 = 0.246;
const HIP_HALF_SPACING: f32 = 0.052;
const SPINE_STEPS: [f32; 3] = [0.030, 0.075, 0.075]; // Spine, Spine1, Spine2 above the previous
const NECK_BASE_ABOVE_SPINE2: f32 = 0.108;
const NECK1_ABOVE_NECK: f32 = 0.026;
const HEAD_ABOVE_NECK1: f32 = 0.026;
const CLAVICLE_ABOVE_SPINE1: f32 = 0.165;
const CLAVICLE_LATERAL: f32 = 0.020;
const SHOULDER_JOINT_LATERAL: f32 = 0.085; // from the sternoclavicular joint; ≈ 0.21 H apart
const SHOULDER_JOINT_UP: f32 = 0.018;
const UPPER_ARM: f32 = 0.186;
const FOREARM: f32 = 0.146;
const HAND: f32 = 0.108;

// Finger geometry in units of hand length (wrist to middle fingertip). For the right hand, in the
// rest pose: fingers point down (-z), the palm faces the thigh (+y), the thumb is forward (+x).
// (metacarpal base x, metacarpal length, proximal, middle phalanx) per finger.
const FINGERS: [(f32, f32, f32, f32); 4] = [
    (0.09, 0.40, 0.22, 0.13),  // index
    (0.03, 0.42, 0.24, 0.14),  // middle
    (-0.03, 0.40, 0.22, 0.13), // ring
    (-0.09, 0.36, 0.18, 0.10), // pinky
];
const THUMB_BASE: Vec3 = Vec3::new(0.12, 0.05, -0.10);
const THUMB_PROXIMAL: Vec3 = Vec3::new(0.14, 0.06, -0.20);
const THUMB_DISTAL: Vec3 = Vec3::new(0.08, 0.02, -0.15);

impl BodyDimensions {
    /// Dimensions of an adult of the given standing height from anthropometric proportions.
    #[must_use]
    pub fn from_height(height_m: f32) -> Self {
        let h = height_m;
        let mut o = [Vec3::ZERO; BoneId::COUNT];
        let set = |o: &mut [Vec3; BoneId::COUNT], bone: BoneId, v: Vec3| o[bone.index()] = v;

        set(&mut o, BoneId::HIPS, Vec3::new(0.0, 0.0, HIP_HEIGHT * h));
        for (side, up_leg, leg, foot) in [
            (
                -1.0,
                BoneId::RIGHT_UP_LEG,
                BoneId::RIGHT_LEG,
                BoneId::RIGHT_FOOT,
            ),
            (
                1.0,
                BoneId::LEFT_UP_LEG,
                BoneId::LEFT_LEG,
                BoneId::LEFT_FOOT,
            ),
        ] {
            set(
                &mut o,
                up_leg,
                Vec3::new(0.0, side * HIP_HALF_SPACING * h, 0.0),
            );
            set(&mut o, leg, Vec3::new(0.0, 0.0, -THIGH * h));
            set(&mut o, foot, Vec3::new(0.0, 0.0, -SHANK * h));
        }
        set(
            &mut o,
            BoneId::SPINE,
            Vec3::new(0.0, 0.0, SPINE_STEPS[0] * h),
        );
        set(
            &mut o,
            BoneId::SPINE1,
            Vec3::new(0.0, 0.0, SPINE_STEPS[1] * h),
        );
        set(
            &mut o,
            BoneId::SPINE2,
            Vec3::new(0.0, 0.0, SPINE_STEPS[2] * h),
        );
        set(
            &mut o,
            BoneId::NECK,
            Vec3::new(0.0, 0.0, NECK_BASE_ABOVE_SPINE2 * h),
        );
        set(
            &mut o,
            BoneId::NECK1,
            Vec3::new(0.0, 0.0, NECK1_ABOVE_NECK * h),
        );
        set(
            &mut o,
            BoneId::HEAD,
            Vec3::new(0.0, 0.0, HEAD_ABOVE_NECK1 * h),
        );

        let hand = HAND * h;
        for (side, first) in [
            (-1.0f32, BoneId::RIGHT_SHOULDER),
            (1.0, BoneId::LEFT_SHOULDER),
        ] {
            let id = |k: u8| BoneId(first.get() + k);
            set(
                &mut o,
                id(0),
                Vec3::new(0.0, side * CLAVICLE_LATERAL * h, CLAVICLE_ABOVE_SPINE1 * h),
            );
            set(
                &mut o,
                id(1),
                Vec3::new(
                    0.0,
                    side * SHOULDER_JOINT_LATERAL * h,
                    SHOULDER_JOINT_UP * h,
                ),
            );
            set(&mut o, id(2), Vec3::new(0.0, 0.0, -UPPER_ARM * h));
            set(&mut o, id(3), Vec3::new(0.0, 0.0, -FOREARM * h));
            // Medial is +y on the right hand and -y on the left: mirror y.
            let mirror = |v: Vec3| Vec3::new(v.x, -side * v.y, v.z) * hand;
            set(&mut o, id(4), mirror(THUMB_BASE));
            set(&mut o, id(5), mirror(THUMB_PROXIMAL));
            set(&mut o, id(6), mirror(THUMB_DISTAL));
            for (k, (base_x, metacarpal, proximal, middle)) in (0u8..).zip(FINGERS) {
                let root = 7 + 4 * k;
                set(&mut o, id(root), Vec3::new(base_x, 0.0, -0.05) * hand);
                set(
                    &mut o,
                    id(root + 1),
                    Vec3::new(0.0, 0.0, -metacarpal) * hand,
                );
                set(&mut o, id(root + 2), Vec3::new(0.0, 0.0, -proximal) * hand);
                set(&mut o, id(root + 3), Vec3::new(0.0, 0.0, -middle) * hand);
            }
        }
        Self {
            height_m,
            offsets: o,
            foot_sole: FootSole::from_height(height_m),
        }
    }

    /// Dimensions from explicit segment lengths: starts from [`BodyDimensions::from_height`] and
    /// sets, for each `(part, length)`, the distance from the part's key point to its parent's
    /// key point (the same quantity as [`BodyDimensions::segment_length`]; for Hips, the hip
    /// centre's height above the floor). Directions stay those of the anthropometric model.
    /// Parts not listed keep their proportional length. Non-finite or non-positive lengths are
    /// ignored.
    #[must_use]
    pub fn from_segment_lengths(height_m: f32, lengths: &[(BoneId, f32)]) -> Self {
        lengths
            .iter()
            .fold(Self::from_height(height_m), |dims, &(bone, length_m)| {
                dims.with_segment_length(bone, length_m)
            })
    }

    /// These dimensions with one part's distance to its parent's key point set to `length_m`
    /// (for Hips: the hip height), keeping its direction. Non-finite or non-positive lengths
    /// leave the dimensions unchanged.
    #[must_use]
    pub fn with_segment_length(mut self, bone: BoneId, length_m: f32) -> Self {
        let offset = self.offsets[bone.index()];
        if length_m.is_finite() && length_m > 0.0 && offset.length() > 0.0 {
            self.offsets[bone.index()] = offset.normalize() * length_m;
        }
        self
    }

    /// These dimensions with both hands' fingers set to the model's hand proportions for a hand
    /// of `length_m` from the wrist to the middle fingertip. Non-finite or non-positive lengths
    /// leave the dimensions unchanged.
    #[must_use]
    pub fn with_hand_length(mut self, length_m: f32) -> Self {
        if length_m.is_finite() && length_m > 0.0 {
            // from_height(1) has a hand of HAND m: scale its finger offsets.
            let unit = Self::from_height(1.0);
            for bone in BoneId::all().filter(|b| b.is_finger()) {
                self.offsets[bone.index()] = unit.offsets[bone.index()] * (length_m / HAND);
            }
        }
        self
    }

    /// The hand length (wrist to middle fingertip) of the anthropometric model for this height, m.
    #[must_use]
    pub fn proportional_hand_length_m(&self) -> f32 {
        HAND * self.height_m
    }

    /// The rest offset of a part from its parent's key point (for Hips: above the floor), m.
    #[must_use]
    pub fn offset(&self, bone: BoneId) -> Vec3 {
        self.offsets[bone.index()]
    }

    /// Distance from a part's key point to its parent's key point, m (0 for Hips).
    #[must_use]
    pub fn segment_length(&self, bone: BoneId) -> f32 {
        if bone.parent().is_some() {
            self.offset(bone).length()
        } else {
            0.0
        }
    }

    /// Distance from the ankle (the foot's key point) down to the sole, m.
    #[must_use]
    pub fn ankle_height_m(&self) -> f32 {
        ANKLE_HEIGHT * self.height_m
    }
}

impl Default for BodyDimensions {
    /// A 1.75 m adult.
    fn default() -> Self {
        Self::from_height(1.75)
    }
}

/// Positions of every part's key point from the world orientations of all parts and the root's
/// position: each child's key point is its parent's key point plus the parent's orientation applied
/// to the child's rest offset.
#[must_use]
pub fn forward_kinematics(
    dimensions: &BodyDimensions,
    root_position_m: Vec3,
    orientations: &[Quat; BoneId::COUNT],
) -> [Vec3; BoneId::COUNT] {
    let mut positions = [Vec3::ZERO; BoneId::COUNT];
    positions[BoneId::HIPS.index()] = root_position_m;
    for &bone in &DEPTH_FIRST[1..] {
        // DEPTH_FIRST puts every parent before its children; only Hips has no parent.
        let parent = bone.parent().unwrap_or(BoneId::HIPS);
        positions[bone.index()] =
            positions[parent.index()] + orientations[parent.index()] * dimensions.offset(bone);
    }
    positions
}
