//! The solver's settings.

use glam::{Quat, Vec3};
use mocap_core::{BodyDimensions, BoneId, FootSole};
use serde::{Deserialize, Serialize};

/// The pose an avatar holds still while it is calibrated. Either way the avatar stands upright,
/// facing forward, feet parallel under the hips.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationPose {
    /// Arms hanging at the sides, palms toward the thighs: the rest pose, every part at identity.
    #[default]
    NPose,
    /// Arms stretched out horizontally to the sides, palms down.
    TPose,
}

impl CalibrationPose {
    /// A part's world orientation in this pose with the avatar facing +X.
    #[must_use]
    pub fn part_orientation(self, bone: BoneId) -> Quat {
        match self {
            Self::NPose => Quat::IDENTITY,
            Self::TPose => {
                let right = |b: BoneId| (14..=35).contains(&b.get());
                let left = |b: BoneId| (37..=58).contains(&b.get());
                // About the forward axis: a hanging right arm turns out to -Y, a left one to +Y.
                if right(bone) {
                    Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2)
                } else if left(bone) {
                    Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)
                } else {
                    Quat::IDENTITY
                }
            }
        }
    }
}

/// Where the avatar's heading during the calibration pose comes from, for module earth frames
/// that share one heading ([`EarthAlignment::Shared`]). The heading cannot be observed from a
/// still pose alone: a module's unknown mounting hides it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeadingReference {
    /// The avatar faces the earth frame's +X (East for an ENU frame; the simulator's +X).
    EarthX,
    /// The avatar faces this many radians counter-clockwise from the earth frame's +X.
    Radians(f32),
    /// One module's axis (in its own frame) points forward, e.g. the hip module's strap holds
    /// its x axis along the avatar's forward direction; its horizontal part gives the heading.
    ModuleAxis {
        /// The part the reference module sits on.
        bone: BoneId,
        /// The module-frame axis that points forward.
        axis: [f32; 3],
    },
}

/// How the modules' earth frames relate to each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EarthAlignment {
    /// All modules report in one earth frame, up to gravity alignment: 9D filters (ENU), or 6D
    /// filters whose headings were aligned at start. The avatar's heading comes from
    /// [`SolverConfig::heading`]; mountings are recovered in full.
    #[default]
    Shared,
    /// Each module's 6D filter has its own heading. Each module's heading offset is chosen so
    /// that its mounting is the smallest rotation that explains the pose (the module sits
    /// roughly aligned with its segment); a mounting's turn about the vertical is then not
    /// recovered, and is absorbed into that module's heading.
    PerModule,
}

/// Thresholds of the stillness detector (all modules at once).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StillnessConfig {
    /// Largest angular rate of any module, rad/s.
    pub gyro_threshold_rad_s: f32,
    /// Largest departure of any module's specific force from 1 g, g.
    pub accel_tolerance_g: f32,
    /// How long the avatar must stay still before an automatic calibration, s.
    pub duration_s: f32,
}

impl Default for StillnessConfig {
    fn default() -> Self {
        Self {
            gyro_threshold_rad_s: 0.2,
            accel_tolerance_g: 0.05,
            duration_s: 1.0,
        }
    }
}

/// The foot's contact points in the foot's frame, relative to the ankle (its key point).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FootGeometry {
    /// The heel's sole point, m.
    pub heel_m: [f32; 3],
    /// The sole under the toe joints (ball of the foot), m.
    pub toe_m: [f32; 3],
}

impl FootGeometry {
    /// The foot points of the avatar's dimensions ([`BodyDimensions::foot_sole`]: from height
    /// proportions, or from a BVH skeleton's feet).
    #[must_use]
    pub fn from_dimensions(dimensions: &BodyDimensions) -> Self {
        Self::from_sole(dimensions.foot_sole)
    }

    fn from_sole(sole: FootSole) -> Self {
        Self {
            heel_m: sole.heel_m.to_array(),
            toe_m: sole.ball_m.to_array(),
        }
    }

    /// Foot points from the sole's depth below the ankle and the heel's and the ball's
    /// distances behind and ahead of it, m.
    #[must_use]
    pub fn new(sole_below_ankle_m: f32, heel_behind_m: f32, ball_ahead_m: f32) -> Self {
        Self::from_sole(FootSole::new(
            sole_below_ankle_m,
            heel_behind_m,
            ball_ahead_m,
        ))
    }

    pub(crate) fn heel(&self) -> Vec3 {
        Vec3::from_array(self.heel_m)
    }

    pub(crate) fn toe(&self) -> Vec3 {
        Vec3::from_array(self.toe_m)
    }
}

/// Foot-contact detection: a foot supports the body when its module is stationary (specific
/// force ≈ 1 g and a low angular rate, on two samples in a row) and its lowest point is near the
/// lowest foot point; when no foot qualifies, the lowest foot does, and a qualifying foot above
/// the lowest one takes over from it (when it alone supported the body) only if no less planted.
/// Fields missing when deserialising take their defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ContactConfig {
    /// Largest angular rate of a supporting foot's module, rad/s.
    pub gyro_threshold_rad_s: f32,
    /// Largest departure of its specific force from 1 g, g.
    pub accel_tolerance_g: f32,
    /// How far above the lowest foot point a supporting foot's lowest point may be, m.
    pub height_tolerance_m: f32,
    /// How far a supporting foot's pivot may make the root's velocity depart from its
    /// prediction (last velocity plus the hips module's acceleration) before a point higher
    /// on the sole is preferred, m/s: the speed scale of the pivot choice.
    pub pivot_speed_tolerance_m_s: f32,
    /// The height scale of the pivot choice: a sole point this far above the foot's lowest
    /// point costs as much as a departure of `pivot_speed_tolerance_m_s`, m.
    pub pivot_height_tolerance_m: f32,
    /// The acceleration scale of the pivot choice while the foot's module is stationary (or the
    /// foot turns about the vertical faster than `pivot_turn_rad_s`): a
    /// rigid turn about a sole point (or about the ankle) that misses the module's measured
    /// acceleration by this much costs as much as a departure of `pivot_speed_tolerance_m_s`,
    /// m/s². Default 2; 0 = the accelerometer takes no part.
    pub pivot_accel_tolerance_m_s2: f32,
    /// A supporting foot's accelerometer also takes part in the pivot choice (and its ankle is
    /// a candidate) while the foot turns about the vertical faster than this, its module not
    /// stationary: a foot spinning on the floor turns about a point of its own, which the
    /// module's centripetal and tangential acceleration locate. rad/s; default 1; 0 = only
    /// while the module is stationary.
    pub pivot_turn_rad_s: f32,
    /// While no supporting foot's module is stationary, how fast the feet may change the
    /// root's velocity beyond what the hips module's acceleration says, m/s²: a larger departure
    /// of the feet's proposed shift from the inertial prediction is taken only up to this bound.
    /// A stationary supporting foot is bounded by `planted_tolerance_m_s2` instead. Default 4;
    /// 0 = no bound.
    pub inertial_tolerance_m_s2: f32,
    /// While a supporting foot's module is stationary, how fast it may change the root's
    /// velocity beyond what the hips module's acceleration says, m/s²: far above what a planted
    /// foot asks of a body (the hips reach a few g on landing), but it keeps a foot that swings
    /// flat at a steady speed, and so reads stationary for some frames, from jolting the root.
    /// Default 48; 0 = no bound.
    pub planted_tolerance_m_s2: f32,
    /// A fall begins when the vertical part of the hips module's specific force drops under this
    /// (free fall reads 0) while no foot module is stationary, and lasts while that force,
    /// averaged since the fall began, stays under this and the force itself under 1 g. The
    /// root's height is then integrated from the hips module; once the fall has lifted the
    /// lowest foot point 3 cm off the floor the body is in the air: no foot supports it and the
    /// root flies on the hips module's acceleration (docs/solver.md, *Flight*). g; default 0.3;
    /// 0 = never (the lowest foot is always on the floor).
    pub airborne_below_g: f32,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            gyro_threshold_rad_s: 2.0,
            accel_tolerance_g: 0.25,
            height_tolerance_m: 0.03,
            pivot_speed_tolerance_m_s: 0.24,
            pivot_height_tolerance_m: 0.01,
            pivot_accel_tolerance_m_s2: 2.0,
            pivot_turn_rad_s: 1.0,
            inertial_tolerance_m_s2: 4.0,
            planted_tolerance_m_s2: 48.0,
            airborne_below_g: 0.3,
        }
    }
}

/// How the spine's and the neck's parts without a module turn, when the layout senses both ends
/// of the chain and nothing in between: Spine and Spine1 between the hips and the chest
/// (Spine2), Neck and Neck1 between the chest and the head (the default layout). Each part's
/// orientation is the lower end's turned by a share of the rotation vector from the lower end
/// to the upper one, per axis of the lower end's frame (x forward, y left, z up). Other layouts
/// space the parts in between evenly. Fields missing when deserialising take their defaults.
///
/// The defaults are a least-squares fit to the spine and neck of 17 clips of the CMU motion
/// capture database (docs/solver.md, *The trunk*): the lower back carries most of a bend forward
/// or back (Spine1 turns 1.21 times as far as the chest, the chest's own joint turning back),
/// while twist is shared much as evenly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrunkConfig {
    /// Spine's and Spine1's shares of the turn from the hips to the chest, per axis.
    pub spine: [[f32; 3]; 2],
    /// Neck's and Neck1's shares of the turn from the chest to the head, per axis.
    pub neck: [[f32; 3]; 2],
}

impl TrunkConfig {
    /// The largest share of a turn one part may carry, either way.
    pub const MAX_SHARE: f32 = 2.0;

    /// The first share outside ±[`TrunkConfig::MAX_SHARE`] (or not a number), as its key
    /// (`spine[part][axis]` or `neck[part][axis]`) and value.
    #[must_use]
    pub fn out_of_range(&self) -> Option<(String, f32)> {
        [("spine", &self.spine), ("neck", &self.neck)]
            .into_iter()
            .flat_map(|(chain, shares)| {
                shares.iter().enumerate().flat_map(move |(part, share)| {
                    share
                        .iter()
                        .enumerate()
                        .map(move |(axis, &v)| (format!("{chain}[{part}][{axis}]"), v))
                })
            })
            .find(|(_, v)| !(-Self::MAX_SHARE..=Self::MAX_SHARE).contains(v))
    }

    /// Every part in between spaced evenly: shares 1/3 and 2/3 on every axis.
    #[must_use]
    pub const fn even() -> Self {
        const EVEN: [[f32; 3]; 2] = [[1.0 / 3.0; 3], [2.0 / 3.0; 3]];
        Self {
            spine: EVEN,
            neck: EVEN,
        }
    }
}

impl Default for TrunkConfig {
    fn default() -> Self {
        Self {
            spine: [[0.28, 0.72, 0.33], [0.67, 1.21, 0.78]],
            neck: [[-0.12, -0.21, 0.34], [0.69, 0.45, 0.79]],
        }
    }
}

/// The solver's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverConfig {
    /// Calibrate automatically in this pose once the avatar has stood still for
    /// [`StillnessConfig::duration_s`]; `None` waits for an explicit calibration.
    pub auto_calibrate: Option<CalibrationPose>,
    /// The stillness detector.
    pub stillness: StillnessConfig,
    /// How the modules' earth frames relate.
    pub earth: EarthAlignment,
    /// The avatar's heading during calibration, for shared earth frames.
    pub heading: HeadingReference,
    /// Foot contact.
    pub contact: ContactConfig,
    /// The feet's contact points; `None`: from the avatar's dimensions.
    pub foot: Option<FootGeometry>,
    /// How the spine and the neck turn between their modules.
    #[serde(default)]
    pub trunk: TrunkConfig,
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            auto_calibrate: Some(CalibrationPose::NPose),
            stillness: StillnessConfig::default(),
            earth: EarthAlignment::Shared,
            heading: HeadingReference::EarthX,
            contact: ContactConfig::default(),
            foot: None,
            trunk: TrunkConfig::default(),
        }
    }
}
