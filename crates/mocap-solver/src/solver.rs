//! The per-avatar solver: module samples in, the 59 body-part states out.

use glam::{Quat, Vec3};
use mocap_core::{
    BodyDimensions, BodyPartState, BoneId, DEPTH_FIRST, ModuleSample, STANDARD_GRAVITY_M_S2,
};

use crate::calibration::{Stillness, compute, motion, motion_of};
use crate::{
    Calibration, CalibrationPose, CalibrationState, FootGeometry, Result, SolverConfig,
    SolverError, TrunkConfig,
};

const NO_SLOT: u8 = u8::MAX;
const FEET: [BoneId; 2] = [BoneId::RIGHT_FOOT, BoneId::LEFT_FOOT];
/// How far (as a fraction of the pivot choice's speed scale) the proposals of two supporting
/// feet may part before only one of them is taken as planted.
const PLANTED_AGREEMENT: f32 = 0.25;

/// How a part's world orientation is found.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    /// From its own module.
    Module(u8),
    /// A slerp from the parent's orientation toward a sensored part further down the chain,
    /// by the fraction that spaces the parts in between evenly.
    Toward { target: BoneId, t: f32 },
    /// From the sensored part `base` below it in the chain toward the sensored part `target`
    /// above, by the trunk model's per-axis shares of the rotation vector between them.
    Shared {
        base: BoneId,
        target: BoneId,
        share: Vec3,
    },
    /// The parent's orientation (rest-pose relation kept).
    Parent,
    /// That of a sensored part (the root, when Hips has no module).
    Copy(BoneId),
    /// No module anywhere to follow.
    Identity,
}

// The chain a part continues through when it has no module: the spine and neck, and each limb;
// a clavicle follows the chest and the fingers follow the hand.
fn chain_child(bone: BoneId) -> Option<BoneId> {
    match bone {
        BoneId::HIPS => Some(BoneId::SPINE),
        BoneId::SPINE1 => Some(BoneId::SPINE2),
        BoneId::RIGHT_SHOULDER | BoneId::LEFT_SHOULDER | BoneId::RIGHT_HAND | BoneId::LEFT_HAND => {
            None
        }
        b => match b.children() {
            [only] => Some(*only),
            _ => None,
        },
    }
}

/// Of two feet taken for supports (two stationary-reading ones, or a stationary-reading one and
/// the lowest foot, which supported the body alone), the one not planted (0 right, 1 left), if
/// any. Two planted feet move the root alike, so when their proposals part by more than
/// [`PLANTED_AGREEMENT`] of the speed scale one of them is not planted: the one whose proposal
/// departs further from the prediction (`departure_m`, in units of `speed_scale_m`) and whose
/// module turns faster (`turn_rad_s`, in units of `turn_scale_rad_s`; 0: the turn rate takes no
/// part), squares summed. A foot that drags or rises on its toes while turning under the
/// stationary rate still turns faster than a foot flat on the floor, and the prediction alone
/// may have followed it for a few frames.
fn less_planted(
    departure_m: [glam::Vec2; 2],
    turn_rad_s: [f32; 2],
    speed_scale_m: f32,
    turn_scale_rad_s: f32,
) -> Option<usize> {
    if (departure_m[0] - departure_m[1]).length() <= PLANTED_AGREEMENT * speed_scale_m {
        return None;
    }
    let cost = |f: usize| {
        let d = departure_m[f].length() / speed_scale_m.max(1e-9);
        let w = if turn_scale_rad_s > 0.0 {
            turn_rad_s[f] / turn_scale_rad_s
        } else {
            0.0
        };
        d * d + w * w
    };
    Some(usize::from(cost(1) > cost(0)))
}

/// The contacts of foot `f` (0 right, 1 left) alone.
fn contact_of(f: usize) -> [bool; 2] {
    [f == 0, f == 1]
}

/// Per-frame state of the root translation.
#[derive(Debug, Clone, Copy, Default)]
struct Root {
    position_m: Vec3,
    /// Each foot's points relative to the hips, last frame.
    feet: [FootPoints; 2],
    /// Each foot module's angular velocity in the world, last frame (if its sample was valid).
    foot_omega_rad_s: [Option<Vec3>; 2],
    /// The root's horizontal velocity over the last frame, m/s.
    velocity_m_s: glam::Vec2,
    /// Its vertical velocity over the last frame, m/s.
    vertical_m_s: f32,
    /// Its vertical velocity from the hips module's acceleration, drawn toward `vertical_m_s`
    /// with [`VERTICAL_BLEND_S`] while no fall goes on, m/s: the speed a jump leaves the floor
    /// with, which the height of the lowest foot point stops showing as the feet leave it.
    inertial_vertical_m_s: f32,
    /// Over a run of frames in which the floor rule's height has not followed the hips module (see
    /// [`FLOOR_DISAGREEMENT_M_S2`]): the height `inertial_vertical_m_s` has carried the root to
    /// from its height before the run, m.
    inertial_height_m: Option<f32>,
    /// While the hips module reads free fall: the root's height and vertical velocity
    /// integrated from its specific force since the fall began, and how long it has lasted.
    fall: Option<Fall>,
    /// Whether the root took a fall's height last frame (see [`Solver::place_vertically`]).
    lifted: bool,
    started: bool,
}

/// The root's vertical motion in free fall (see [`Root::fall`]).
#[derive(Debug, Clone, Copy)]
struct Fall {
    height_m: f32,
    vertical_m_s: f32,
    duration_s: f32,
    /// The hips module's vertical specific force integrated over the fall, m/s.
    upward_m_s: f32,
}

/// How long the hips module must read free fall before the body may be taken to be in the air:
/// a landing's or a stumble's single low sample is not a flight.
const AIRBORNE_AFTER_S: f32 = 0.015;
/// How far above the floor the fall must have lifted the lowest foot point for the root to take
/// the fall's height, m: a body that drops onto planted feet falls as fast as its feet let it, and
/// stays down.
const AIRBORNE_CLEARANCE_M: f32 = 0.01;
/// How far above the floor rule a fall must have lifted the lowest foot point for the body to be
/// in flight, no foot supporting it, m: a fall begun on a fast-turning pelvis module's own
/// vertical reading (its lever arm) rises a centimetre or two, not more.
const FLIGHT_CLEARANCE_M: f32 = 0.03;
/// The time constant with which the hips module's vertical velocity is drawn toward the one the
/// lowest foot on the floor gives, s: short, so that the accelerometer's drift stays small, and
/// long enough to carry a push-off's speed past the frames in which the feet leave the floor.
const VERTICAL_BLEND_S: f32 = 0.1;
/// By how much the floor rule's vertical acceleration may part from the hips module's before the
/// floor rule's height is taken not to follow the hips this frame, m/s² (3 g): a foot leaving the
/// floor while the hips module still reads a push stops the floor rule's rise at once, and a
/// landing or a change of supporting foot steps it. Chosen on the CMU clips of accuracy.md.
const FLOOR_DISAGREEMENT_M_S2: f32 = 3.0 * STANDARD_GRAVITY_M_S2;

/// A foot's points relative to the hips, world axes.
#[derive(Debug, Clone, Copy, Default)]
struct FootPoints {
    ankle: Vec3,
    heel: Vec3,
    /// The ball of the foot.
    toe: Vec3,
}

impl FootPoints {
    fn lowest_z(&self) -> f32 {
        self.heel.z.min(self.toe.z)
    }

    fn turned(&self, turn: Quat) -> Self {
        Self {
            ankle: turn * self.ankle,
            heel: turn * self.heel,
            toe: turn * self.toe,
        }
    }
}

/// The weights of the pivot choice's cost (inverse squared scales), the root's expected shift,
/// and the vertical turn rate above which a foot's accelerometer weighs in even when its module
/// is not stationary (`f32::INFINITY`: never).
#[derive(Debug, Clone, Copy)]
struct PivotCost {
    predicted: glam::Vec2,
    speed: f32,
    height: f32,
    accel: f32,
    turn_rad_s: f32,
}

/// A foot module's motion in the world (see [`Solver::foot_motion`]).
#[derive(Debug, Clone, Copy)]
struct FootMotion {
    omega: Vec3,
    alpha: Vec3,
    accel: Vec3,
}

impl FootMotion {
    /// The acceleration of a point `r` away from the pivot of a foot turning rigidly about a
    /// fixed point: α × r + ω × (ω × r).
    fn about_pivot(&self, r: Vec3) -> Vec3 {
        self.alpha.cross(r) + self.omega.cross(self.omega.cross(r))
    }
}

/// The skeleton solver of one avatar.
///
/// Feed it one frame of module samples at a time with [`Solver::solve`]; it calibrates (on
/// request, or automatically once the avatar stands still), then solves every frame into the 59
/// body-part states. No allocation per frame.
#[derive(Debug, Clone)]
pub struct Solver {
    dimensions: BodyDimensions,
    layout: Vec<BoneId>,
    rate_hz: f32,
    config: SolverConfig,
    foot: FootGeometry,
    slot_of: [u8; BoneId::COUNT],
    sources: [Source; BoneId::COUNT],
    // Per module slot: latest orientation, whether the latest frame had a valid sample.
    latest: Vec<Quat>,
    fresh: Vec<bool>,
    // Whether each foot module read stationary on this sample and the last (the support rule),
    // and on this sample alone (the fall's start, the pivot's accelerometer term). The last is
    // the last sample received: frames lost on the wire do not break the pair, an invalid or
    // missing sample does.
    foot_still: [bool; 2],
    foot_still_now: [bool; 2],
    // Each foot module's angular rate (rad/s) and specific force (g), module frame, in the
    // latest frame, if valid.
    foot_imu: [Option<(Vec3, Vec3)>; 2],
    // The hips module's specific force (module frame, g) in the latest frame, if valid.
    hips_accel_g: Option<Vec3>,
    stillness: Stillness,
    calibration: Option<Calibration>,
    // Per module slot, from the calibration: world_from_earth and mounting⁻¹.
    align: Vec<(Quat, Quat)>,
    root: Root,
    orientations: [Quat; BoneId::COUNT],
    positions: [Vec3; BoneId::COUNT],
    previous: Option<[Vec3; BoneId::COUNT]>,
    contacts: [bool; 2],
}

impl Solver {
    /// A solver for an avatar of these dimensions with modules on `layout`, sampled at
    /// `rate_hz`.
    pub fn new(
        dimensions: BodyDimensions,
        layout: &[BoneId],
        rate_hz: f32,
        config: SolverConfig,
    ) -> Result<Self> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(SolverError::Config(format!(
                "rate_hz = {rate_hz}: must be a positive number of frames per second"
            )));
        }
        if layout.is_empty() {
            return Err(SolverError::Config("the module layout is empty".into()));
        }
        if let Some((key, v)) = config.trunk.out_of_range() {
            let max = TrunkConfig::MAX_SHARE;
            return Err(SolverError::Config(format!(
                "trunk.{key} = {v}: must be within -{max}..={max}"
            )));
        }
        let mut slot_of = [NO_SLOT; BoneId::COUNT];
        for (slot, &bone) in layout.iter().enumerate() {
            if slot_of[bone.index()] != NO_SLOT {
                return Err(SolverError::Config(format!(
                    "the layout names {bone} twice"
                )));
            }
            slot_of[bone.index()] = u8::try_from(slot)
                .map_err(|_| SolverError::Config("more modules than body parts".into()))?;
        }
        let mut sources = [Source::Identity; BoneId::COUNT];
        for &bone in &DEPTH_FIRST {
            let i = bone.index();
            if slot_of[i] != NO_SLOT {
                sources[i] = Source::Module(slot_of[i]);
                continue;
            }
            let mut steps = 0u8;
            let mut target = None;
            let mut c = chain_child(bone);
            while let Some(child) = c {
                steps += 1;
                if slot_of[child.index()] != NO_SLOT {
                    target = Some(child);
                    break;
                }
                c = chain_child(child);
            }
            sources[i] = match (bone.parent(), target) {
                (Some(_), Some(target)) => Source::Toward {
                    target,
                    t: 1.0 / f32::from(steps + 1),
                },
                (Some(_), None) => Source::Parent,
                (None, Some(target)) => Source::Copy(target),
                (None, None) => Source::Identity,
            };
        }
        // The spine and the neck between a module at each end follow the trunk model.
        let sensored = |b: BoneId| slot_of[b.index()] != NO_SLOT;
        for ([base, lower, upper, target], shares) in [
            (
                [BoneId::HIPS, BoneId::SPINE, BoneId::SPINE1, BoneId::SPINE2],
                config.trunk.spine,
            ),
            (
                [BoneId::SPINE2, BoneId::NECK, BoneId::NECK1, BoneId::HEAD],
                config.trunk.neck,
            ),
        ] {
            if sensored(base) && sensored(target) && !sensored(lower) && !sensored(upper) {
                for (part, share) in [lower, upper].into_iter().zip(shares) {
                    sources[part.index()] = Source::Shared {
                        base,
                        target,
                        share: Vec3::from(share),
                    };
                }
            }
        }
        let n = layout.len();
        let foot = config
            .foot
            .unwrap_or_else(|| FootGeometry::from_dimensions(&dimensions));
        Ok(Self {
            dimensions,
            layout: layout.to_vec(),
            rate_hz,
            config,
            foot,
            slot_of,
            sources,
            latest: vec![Quat::IDENTITY; n],
            fresh: vec![false; n],
            foot_still: [false; 2],
            foot_still_now: [false; 2],
            foot_imu: [None; 2],
            hips_accel_g: None,
            stillness: Stillness::new(config.stillness, n),
            calibration: None,
            align: vec![(Quat::IDENTITY, Quat::IDENTITY); n],
            root: Root::default(),
            orientations: [Quat::IDENTITY; BoneId::COUNT],
            positions: [Vec3::ZERO; BoneId::COUNT],
            previous: None,
            contacts: [false; 2],
        })
    }

    /// The avatar's dimensions.
    #[must_use]
    pub fn dimensions(&self) -> &BodyDimensions {
        &self.dimensions
    }

    /// The module layout.
    #[must_use]
    pub fn layout(&self) -> &[BoneId] {
        &self.layout
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &SolverConfig {
        &self.config
    }

    /// The current calibration, if any.
    #[must_use]
    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    /// Which feet supported the body in the last solved frame (right, left); neither in flight.
    #[must_use]
    pub fn foot_contacts(&self) -> [bool; 2] {
        self.contacts
    }

    /// Where calibration stands.
    #[must_use]
    pub fn state(&self) -> CalibrationState {
        match (&self.calibration, self.config.auto_calibrate) {
            (Some(c), _) => CalibrationState::Calibrated { pose: c.pose },
            (None, Some(_)) => CalibrationState::WaitingForStillness {
                still_s: self.stillness.still_s(self.rate_hz),
                required_s: self.config.stillness.duration_s,
            },
            (None, None) => CalibrationState::Uncalibrated,
        }
    }

    /// Takes in one frame's samples: latest orientations, freshness, and the stillness window.
    fn ingest(&mut self, samples: &[ModuleSample]) {
        self.fresh.iter_mut().for_each(|f| *f = false);
        let mut still = true;
        let was_still = self.foot_still_now;
        self.foot_still = [false; 2];
        self.foot_still_now = [false; 2];
        self.foot_imu = [None; 2];
        self.hips_accel_g = None;
        for s in samples {
            let slot = self.slot_of[s.bone.index()];
            if slot == NO_SLOT || !s.valid {
                continue;
            }
            let q = Quat::from(s.orientation);
            if !q.is_finite() || q.length_squared() < 1e-6 {
                continue;
            }
            let slot = usize::from(slot);
            self.latest[slot] = q.normalize();
            self.fresh[slot] = true;
            if motion(s, self.stillness.limits()).is_some() {
                still = false;
            }
            if s.bone == BoneId::HIPS {
                self.hips_accel_g = Some(Vec3::from(s.accel_g)).filter(|a| a.is_finite());
            }
            if let Some(f) = FEET.iter().position(|&b| b == s.bone) {
                let c = &self.config.contact;
                let (gyro, accel) = (Vec3::from(s.gyro_rad_s), Vec3::from(s.accel_g));
                self.foot_still_now[f] = gyro.length() < c.gyro_threshold_rad_s
                    && (accel.length() - 1.0).abs() < c.accel_tolerance_g;
                // A foot that lifts or swings slowly passes through a sample that reads
                // stationary (its specific force crossing 1 g): one such sample does not make it
                // a stationary support.
                self.foot_still[f] = self.foot_still_now[f] && was_still[f];
                self.foot_imu[f] =
                    Some((gyro, accel)).filter(|_| gyro.is_finite() && accel.is_finite());
            }
        }
        let complete = self.fresh.iter().all(|&f| f);
        self.stillness.update(still && complete, &self.latest);
    }

    /// Calibrates from one frame of samples taken in `pose`: every module of the layout must be
    /// present, valid and still. Replaces any previous calibration and restarts the root at the
    /// hips' position above the origin.
    pub fn calibrate(
        &mut self,
        samples: &[ModuleSample],
        pose: CalibrationPose,
    ) -> Result<&Calibration> {
        for &bone in &self.layout {
            let sample = samples
                .iter()
                .find(|s| s.bone == bone && s.valid)
                .ok_or(SolverError::MissingModule(bone))?;
            if let Some(detail) = motion_of(sample, &self.config.stillness) {
                return Err(SolverError::NotStill { bone, detail });
            }
        }
        self.ingest(samples);
        let orientations = self.latest.clone();
        self.apply(compute(
            &self.layout,
            &orientations,
            pose,
            self.config.earth,
            self.config.heading,
        )?);
        self.calibration.as_ref().ok_or(SolverError::NotCalibrated)
    }

    /// Installs a stored calibration (e.g. restored from the daemon's state directory).
    pub fn set_calibration(&mut self, calibration: Calibration) -> Result<()> {
        let bones: Vec<BoneId> = calibration.modules.iter().map(|m| m.bone).collect();
        if bones != self.layout {
            return Err(SolverError::CalibrationMismatch(format!(
                "calibrated modules {:?}, layout {:?}",
                bones.iter().map(|b| b.name()).collect::<Vec<_>>(),
                self.layout.iter().map(|b| b.name()).collect::<Vec<_>>()
            )));
        }
        self.apply(calibration);
        Ok(())
    }

    /// Forgets the calibration (an automatic one starts over when configured).
    pub fn clear_calibration(&mut self) {
        self.calibration = None;
        self.stillness.reset();
        self.previous = None;
    }

    fn apply(&mut self, calibration: Calibration) {
        for (a, m) in self.align.iter_mut().zip(&calibration.modules) {
            *a = (
                Quat::from(m.world_from_earth).normalize(),
                Quat::from(m.mounting).normalize().inverse(),
            );
        }
        self.calibration = Some(calibration);
        self.root = Root::default();
        self.previous = None;
    }

    /// Turns the avatar about the vertical through its hips so that it faces +X now (a heading
    /// reset: mountings are kept, every module's earth alignment turns by the same angle).
    pub fn reset_heading(&mut self) -> Result<()> {
        let Some(calibration) = self.calibration.as_mut() else {
            return Err(SolverError::NotCalibrated);
        };
        let forward = self.orientations[BoneId::HIPS.index()] * Vec3::X;
        let heading = forward.y.atan2(forward.x);
        let turn = Quat::from_rotation_z(-heading);
        for (a, m) in self.align.iter_mut().zip(calibration.modules.iter_mut()) {
            a.0 = (turn * a.0).normalize();
            m.world_from_earth = a.0.into();
        }
        calibration.heading_rad += heading;
        // Keep the frame-to-frame state consistent with the turned world.
        for f in 0..2 {
            self.root.feet[f] = self.root.feet[f].turned(turn);
            self.root.foot_omega_rad_s[f] = self.root.foot_omega_rad_s[f].map(|w| turn * w);
        }
        self.root.velocity_m_s = (turn * self.root.velocity_m_s.extend(0.0)).truncate();
        if let Some(previous) = self.previous.as_mut() {
            let pivot = self.root.position_m;
            for p in previous.iter_mut() {
                *p = pivot + turn * (*p - pivot);
            }
        }
        Ok(())
    }

    /// Moves the root so the hips are above `xy_m` (world x, y), keeping the height.
    pub fn set_root_xy(&mut self, xy_m: [f32; 2]) {
        let delta = Vec3::new(
            xy_m[0] - self.root.position_m.x,
            xy_m[1] - self.root.position_m.y,
            0.0,
        );
        self.root.position_m += delta;
        if let Some(previous) = self.previous.as_mut() {
            for p in previous.iter_mut() {
                *p += delta;
            }
        }
    }

    /// Solves one frame (the next at the avatar's rate). See [`Solver::solve_frames`].
    pub fn solve(
        &mut self,
        samples: &[ModuleSample],
        out: &mut [BodyPartState; BoneId::COUNT],
    ) -> Result<CalibrationState> {
        self.solve_frames(samples, 1, out)
    }

    /// Solves one frame that comes `elapsed_frames` frames after the previous one (more than 1
    /// after frames lost on the wire). Samples may come in any order; invalid or missing
    /// modules keep their last orientation. While not calibrated, the samples feed the
    /// stillness detector (and an automatic calibration when configured) and `out` is left
    /// untouched; the returned state says whether `out` was written.
    pub fn solve_frames(
        &mut self,
        samples: &[ModuleSample],
        elapsed_frames: u32,
        out: &mut [BodyPartState; BoneId::COUNT],
    ) -> Result<CalibrationState> {
        self.ingest(samples);
        if self.calibration.is_none() {
            match self.config.auto_calibrate {
                Some(pose)
                    if self.stillness.still_s(self.rate_hz) >= self.config.stillness.duration_s =>
                {
                    let mut mean = self.latest.clone();
                    self.stillness.mean(&mut mean);
                    let calibration = compute(
                        &self.layout,
                        &mean,
                        pose,
                        self.config.earth,
                        self.config.heading,
                    )?;
                    self.apply(calibration);
                }
                _ => return Ok(self.state()),
            }
        }
        self.solve_orientations();
        let dt_s = elapsed_frames.max(1) as f32 / self.rate_hz;
        self.solve_positions(dt_s);
        for (i, part) in out.iter_mut().enumerate() {
            let velocity = match &self.previous {
                Some(prev) => (self.positions[i] - prev[i]) / dt_s,
                None => Vec3::ZERO,
            };
            *part = BodyPartState {
                position_m: self.positions[i].into(),
                orientation: self.orientations[i].into(),
                velocity_m_s: velocity.into(),
            };
        }
        self.previous = Some(self.positions);
        Ok(self.state())
    }

    fn solve_orientations(&mut self) {
        for (slot, &bone) in self.layout.iter().enumerate() {
            let (world_from_earth, mounting_inv) = self.align[slot];
            self.orientations[bone.index()] =
                (world_from_earth * self.latest[slot] * mounting_inv).normalize();
        }
        for &bone in &DEPTH_FIRST {
            let i = bone.index();
            let parent = bone
                .parent()
                .map_or(Quat::IDENTITY, |p| self.orientations[p.index()]);
            self.orientations[i] = match self.sources[i] {
                Source::Module(_) => continue,
                Source::Toward { target, t } => parent
                    .slerp(self.orientations[target.index()], t)
                    .normalize(),
                Source::Shared {
                    base,
                    target,
                    share,
                } => {
                    let base = self.orientations[base.index()];
                    let mut turn = base.inverse() * self.orientations[target.index()];
                    // The short way round, so that the shares scale the turn itself.
                    if turn.w < 0.0 {
                        turn = -turn;
                    }
                    (base * Quat::from_scaled_axis(share * turn.to_scaled_axis())).normalize()
                }
                Source::Parent => parent,
                Source::Copy(target) => self.orientations[target.index()],
                Source::Identity => Quat::IDENTITY,
            };
        }
    }

    /// The orientation in the world of the module on `bone`, if the layout has one.
    fn world_from_module(&self, bone: BoneId) -> Option<Quat> {
        let slot = self.slot_of[bone.index()];
        (slot != NO_SLOT).then(|| {
            let slot = usize::from(slot);
            self.align[slot].0 * self.latest[slot]
        })
    }

    /// The hips module's specific force in the world, m/s² (1 g up when at rest).
    fn hips_specific_force(&self) -> Option<Vec3> {
        Some(self.world_from_module(BoneId::HIPS)? * self.hips_accel_g? * STANDARD_GRAVITY_M_S2)
    }

    /// The hips' horizontal acceleration in the world from the hips module, m/s² (zero without
    /// one).
    fn hips_acceleration(&self) -> glam::Vec2 {
        self.hips_specific_force()
            .map_or(glam::Vec2::ZERO, Vec3::truncate)
    }

    /// Advances the root's free fall by `dt_s` while the hips module reads one. A fall begins when
    /// the module's vertical specific force drops under [`ContactConfig::airborne_below_g`]
    /// (the vertical part alone: a trunk turning in the air swings the hips sideways by several
    /// g), from the root's last height at the vertical speed of the hips module
    /// ([`Root::inertial_vertical_m_s`], which carries a push-off's speed past the feet leaving
    /// the floor); from higher, [`Root::inertial_height_m`], when the floor rule's height stopped
    /// following the hips module in the frames before (feet that left the floor before the push
    /// ended). It goes on while the vertical force, averaged since it began, stays under
    /// that limit and the force under 1 g (a floor pushing back). A fall does not begin while a
    /// foot module is stationary (a drop on planted feet), but once begun it goes on whatever
    /// the feet read: a swinging foot passes through 1 g and no rotation. A fall that would
    /// take the root under `floor_m` (the height that puts the lowest foot point on the floor)
    /// ends if the body was in flight (a landing) and otherwise goes on from there: the feet
    /// hold the body up. Returns how far the fall has lifted the lowest foot point off the floor,
    /// once it has lasted [`AIRBORNE_AFTER_S`].
    fn advance_fall(&mut self, dt_s: f32, floor_m: f32) -> Option<f32> {
        let limit_m_s2 = self.config.contact.airborne_below_g * STANDARD_GRAVITY_M_S2;
        let planted = self.foot_still_now[0] || self.foot_still_now[1];
        let Some(force) = self.hips_specific_force().filter(|_| limit_m_s2 > 0.0) else {
            self.root.fall = None;
            return None;
        };
        let (height_m, start_m_s, duration_s, upward_m_s) = match self.root.fall {
            Some(f) => (f.height_m, f.vertical_m_s, f.duration_s, f.upward_m_s),
            None if force.z < limit_m_s2 && !planted => (
                self.root
                    .inertial_height_m
                    .map_or(self.root.position_m.z, |h| h.max(self.root.position_m.z)),
                self.root.inertial_vertical_m_s,
                0.0,
                0.0,
            ),
            None => return None,
        };
        // Over a flight the hips read free fall on average, whatever the limbs do to them from
        // one sample to the next; a floor pushing them up by more than their weight ends it.
        let upward_m_s = upward_m_s + force.z * dt_s;
        let duration_s = duration_s + dt_s;
        if upward_m_s >= limit_m_s2 * duration_s || force.z >= STANDARD_GRAVITY_M_S2 {
            self.root.fall = None;
            return None;
        }
        let vertical_m_s2 = force.z - STANDARD_GRAVITY_M_S2;
        let vertical_m_s = start_m_s + vertical_m_s2 * dt_s;
        let height_m = height_m + 0.5 * (start_m_s + vertical_m_s) * dt_s;
        let in_flight = self
            .root
            .fall
            .is_some_and(|f| f.height_m - floor_m > FLIGHT_CLEARANCE_M);
        let fall = if height_m < floor_m {
            if in_flight {
                // Landed.
                self.root.fall = None;
                return None;
            }
            // A drop onto the feet: they hold the body up, and it falls on from there.
            Fall {
                height_m: floor_m,
                vertical_m_s: (floor_m - self.root.position_m.z) / dt_s
                    + 0.5 * vertical_m_s2 * dt_s,
                duration_s,
                upward_m_s,
            }
        } else {
            Fall {
                height_m,
                vertical_m_s,
                duration_s,
                upward_m_s,
            }
        };
        self.root.fall = Some(fall);
        (fall.duration_s >= AIRBORNE_AFTER_S).then_some(fall.height_m - floor_m)
    }

    /// Sets the root's height: the lowest foot point on the floor (`floor_m`), or above it while a
    /// fall has lifted it (`lift_m`, from [`Solver::advance_fall`]) far enough; and the root's
    /// vertical velocities, but on the first frame (`was_started` false), which only places it.
    fn place_vertically(
        &mut self,
        dt_s: f32,
        floor_m: f32,
        lift_m: Option<f32>,
        was_started: bool,
    ) {
        let lifted = lift_m.is_some_and(|h| h > AIRBORNE_CLEARANCE_M);
        let height_m = match self.root.fall {
            Some(fall) if lifted => fall.height_m,
            _ => floor_m,
        };
        if was_started {
            // A fall that ended above the floor rule's height: the root's step back down to it is
            // no velocity, so the hips module's carries on alone for this frame.
            let dropped = self.root.lifted && !lifted;
            let floor_m_s2 = if dropped {
                None
            } else {
                let previous_m_s = self.root.vertical_m_s;
                self.root.vertical_m_s = (height_m - self.root.position_m.z) / dt_s;
                Some((self.root.vertical_m_s - previous_m_s) / dt_s)
            };
            self.advance_inertial_vertical(dt_s, floor_m_s2);
            if dropped {
                self.root.vertical_m_s = self.root.inertial_vertical_m_s;
            }
        }
        self.root.lifted = lifted;
        self.root.position_m.z = height_m;
    }

    /// Advances [`Root::inertial_vertical_m_s`] by one frame: the fall's speed while one goes on;
    /// otherwise the hips module's vertical acceleration integrated and drawn toward the speed
    /// the root's heights give, but not when the heights' own acceleration (`floor_m_s2`, the
    /// change of that speed over the frame; `None`: no speed from the heights this frame) parts
    /// from the module's by more than [`FLOOR_DISAGREEMENT_M_S2`]. Keeps
    /// [`Root::inertial_height_m`] over a run of such frames, and clears it otherwise.
    fn advance_inertial_vertical(&mut self, dt_s: f32, floor_m_s2: Option<f32>) {
        if let Some(fall) = self.root.fall {
            self.root.inertial_vertical_m_s = fall.vertical_m_s;
            self.root.inertial_height_m = None;
            return;
        }
        let up_m_s2 = self
            .hips_specific_force()
            .map_or(0.0, |f| f.z - STANDARD_GRAVITY_M_S2);
        let predicted = self.root.inertial_vertical_m_s + up_m_s2 * dt_s;
        // The floor rule's height does not measure the hips' motion this frame when its
        // acceleration and the hips module's part by more than the limit: a foot that leaves
        // the floor while the hips still read a push, a landing's impact. Its speed is then no
        // correction, and the height the module's speed carries the root to is kept (from last
        // frame's height, which `position_m` still holds) for a fall that begins from it.
        let floor_astray =
            floor_m_s2.is_some_and(|a| (a - up_m_s2).abs() > FLOOR_DISAGREEMENT_M_S2);
        self.root.inertial_height_m = floor_astray.then(|| {
            self.root
                .inertial_height_m
                .unwrap_or(self.root.position_m.z)
                + 0.5 * (self.root.inertial_vertical_m_s + predicted) * dt_s
        });
        if floor_m_s2.is_none() || floor_astray {
            self.root.inertial_vertical_m_s = predicted;
            return;
        }
        // The frame's velocity from positions is its mean, half a frame back.
        let from_positions = self.root.vertical_m_s + 0.5 * up_m_s2 * dt_s;
        self.root.inertial_vertical_m_s =
            predicted + (from_positions - predicted) * (dt_s / VERTICAL_BLEND_S).min(1.0);
    }

    /// Foot `f`'s module's angular velocity in the world this frame, rad/s.
    fn foot_omega(&self, f: usize) -> Option<Vec3> {
        let (gyro, _) = self.foot_imu[f]?;
        Some(self.world_from_module(FEET[f])? * gyro)
    }

    /// Foot `f`'s module in the world this frame, its angular velocity being `omega`: angular
    /// acceleration since the last frame (rad/s²) and acceleration with gravity removed (m/s²).
    fn foot_motion(&self, f: usize, omega: Option<Vec3>, dt_s: f32) -> Option<FootMotion> {
        let (_, accel) = self.foot_imu[f]?;
        let q = self.world_from_module(FEET[f])?;
        let omega = omega?;
        let alpha = (omega - self.root.foot_omega_rad_s[f]?) / dt_s;
        let accel = (q * accel - Vec3::Z) * STANDARD_GRAVITY_M_S2;
        Some(FootMotion {
            omega,
            alpha,
            accel,
        })
    }

    /// The root shift foot `f` proposes, the foot's points now being `now` (see the comment in
    /// [`Solver::solve_positions`]).
    fn pivot_proposal(
        &self,
        f: usize,
        now: &FootPoints,
        cost: &PivotCost,
        motion: Option<FootMotion>,
    ) -> glam::Vec2 {
        let last = &self.root.feet[f];
        let at_heel = -(now.heel - last.heel).truncate();
        let along = -(now.toe - last.toe).truncate() - at_heel;
        let heel_height = now.heel.z - now.lowest_z();
        let rise = now.toe.z - now.heel.z;
        // The module is taken at the ankle: its horizontal acceleration under a rigid turn about
        // the sole point s is e0 + s·e1 short of the measured one (the floor sets the height, so
        // only the horizontal part counts). It weighs in while the module is stationary, or while
        // the foot turns about the vertical, as on the floor it can only do about a point of its
        // own.
        let turning = motion
            .filter(|m| {
                cost.accel > 0.0 && (self.foot_still_now[f] || m.omega.z.abs() > cost.turn_rad_s)
            })
            .map(|m| {
                let e0 = (m.accel - m.about_pivot(now.ankle - now.heel)).truncate();
                let e1 = m.about_pivot(now.toe - now.heel).truncate();
                (m, e0, e1)
            });
        // The cost is quadratic in the sole point s (0 heel, 1 ball): closed form.
        let mut num =
            cost.speed * along.dot(at_heel - cost.predicted) + cost.height * heel_height * rise;
        let mut den = cost.speed * along.length_squared() + cost.height * rise * rise;
        if let Some((_, e0, e1)) = turning {
            num += cost.accel * e1.dot(e0);
            den += cost.accel * e1.length_squared();
        }
        let s = if den > 1e-12 {
            (-num / den).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let on_sole = at_heel + s * along;
        let Some((m, e0, e1)) = turning else {
            return on_sole;
        };
        let at_ankle = -(now.ankle - last.ankle).truncate();
        let sole_cost = cost.speed * (on_sole - cost.predicted).length_squared()
            + cost.height * (heel_height + s * rise).powi(2)
            + cost.accel * (e0 + s * e1).length_squared();
        let ankle_cost = cost.speed * (at_ankle - cost.predicted).length_squared()
            + cost.accel * m.accel.truncate().length_squared();
        if ankle_cost < sole_cost {
            at_ankle
        } else {
            on_sole
        }
    }

    /// Which feet support the body this frame (see the comment in [`Solver::solve_positions`]),
    /// from the feet's lowest points relative to the hips and the lowest of them (m), how far
    /// each foot's proposal departs from the prediction (m), the feet's angular velocities
    /// (rad/s, `None` without a valid sample) and the pivot's speed scale, `σ_v·Δt` (m).
    fn support(
        &self,
        lowest_m: [f32; 2],
        floor_rel_m: f32,
        departure_m: [glam::Vec2; 2],
        omega_rad_s: [Option<Vec3>; 2],
        speed_scale_m: f32,
    ) -> [bool; 2] {
        let c = &self.config.contact;
        let mut support =
            [0, 1].map(|f| self.foot_still[f] && lowest_m[f] <= floor_rel_m + c.height_tolerance_m);
        let lowest_foot = usize::from(lowest_m[1] < lowest_m[0]);
        let turn_rad_s = omega_rad_s.map(|w| w.map_or(0.0, Vec3::length));
        let less_planted = || {
            less_planted(
                departure_m,
                turn_rad_s,
                speed_scale_m,
                c.gyro_threshold_rad_s,
            )
        };
        if !support[0] && !support[1] {
            support[lowest_foot] = true;
        } else if !support[lowest_foot]
            && self.contacts == contact_of(lowest_foot)
            && omega_rad_s[lowest_foot].is_some()
        {
            // The lowest foot alone supported the body last frame (stationary, or as the lowest
            // with none stationary), and now only the other foot, above it, reads stationary on
            // two samples: a foot swinging flat at a steady speed does. It takes over only if
            // no less planted; without a sample of the lowest foot it does.
            if less_planted() == Some(1 - lowest_foot) {
                support = contact_of(lowest_foot);
            }
        }
        // Two planted feet move the root alike (see `less_planted`).
        if support[0] && support[1] {
            if let Some(off) = less_planted() {
                support[off] = false;
            }
        }
        support
    }

    /// Root translation from foot contact, then every key point by forward kinematics.
    fn solve_positions(&mut self, dt_s: f32) {
        let relative =
            mocap_core::forward_kinematics(&self.dimensions, Vec3::ZERO, &self.orientations);
        let feet = [0, 1].map(|f| {
            let (q, ankle) = (
                self.orientations[FEET[f].index()],
                relative[FEET[f].index()],
            );
            FootPoints {
                ankle,
                heel: ankle + q * self.foot.heel(),
                toe: ankle + q * self.foot.toe(),
            }
        });
        let lowest = feet.map(|p| p.lowest_z());
        let floor_rel = lowest[0].min(lowest[1]);
        let omega = [0, 1].map(|f| self.foot_omega(f));
        let motion = [0, 1].map(|f| self.foot_motion(f, omega[f], dt_s));
        let was_started = self.root.started;
        let lift_m = was_started
            .then(|| self.advance_fall(dt_s, -floor_rel))
            .flatten();
        let airborne = lift_m.is_some_and(|h| h > FLIGHT_CLEARANCE_M);
        if airborne {
            // In the air no foot says anything of the root: it flies on the hips module.
            let shift = (self.root.velocity_m_s + self.hips_acceleration() * dt_s) * dt_s;
            self.root.velocity_m_s = shift / dt_s;
            self.contacts = [false; 2];
            self.root.position_m.x += shift.x;
            self.root.position_m.y += shift.y;
        } else if self.root.started {
            let c = &self.config.contact;
            // A foot supports the body when its module is stationary (specific force ≈ 1 g, low
            // angular rate, on two samples in a row) and its lowest point is near the lowest foot
            // point; with no such foot, the lowest foot does. A foot that qualifies above the
            // lowest one, which alone supported the body, takes over only if no less planted.
            //
            // Each supporting foot proposes the root shift that keeps one point of its sole
            // (heel to ball) fixed. Which point: the one whose proposal best continues the
            // root's motion (its last velocity plus the hips module's acceleration), traded
            // against how far that point is above the foot's lowest point and, while the foot's
            // module is stationary or the foot turns about the vertical, against how well a
            // rigid turn about that point explains the module's accelerometer. A foot rolling
            // over heel or ball pivots about its lowest point; a foot turning flat on the floor
            // pivots about whichever point keeps the hips moving smoothly and fits its
            // accelerometer. A foot whose accelerometer says it turns about the ankle (the leg
            // holding the ankle while the foot rocks or spins under it) keeps the ankle fixed
            // instead, when that explains the motion better.
            let speed_scale = (c.pivot_speed_tolerance_m_s * dt_s).max(1e-6);
            let height_scale = c.pivot_height_tolerance_m.max(1e-4);
            let cost = PivotCost {
                predicted: (self.root.velocity_m_s + self.hips_acceleration() * dt_s) * dt_s,
                speed: 1.0 / (speed_scale * speed_scale),
                height: 1.0 / (height_scale * height_scale),
                accel: if c.pivot_accel_tolerance_m_s2 > 0.0 {
                    1.0 / (c.pivot_accel_tolerance_m_s2 * c.pivot_accel_tolerance_m_s2)
                } else {
                    0.0
                },
                turn_rad_s: if c.pivot_turn_rad_s > 0.0 {
                    c.pivot_turn_rad_s
                } else {
                    f32::INFINITY
                },
            };
            let predicted = cost.predicted;
            let proposal = [0, 1].map(|f| self.pivot_proposal(f, &feet[f], &cost, motion[f]));
            let support = self.support(
                lowest,
                floor_rel,
                proposal.map(|p| p - predicted),
                omega,
                speed_scale,
            );
            let count = support.iter().filter(|&&s| s).count().max(1) as f32;
            let mut shift = (0..2)
                .filter(|&f| support[f])
                .map(|f| proposal[f])
                .sum::<glam::Vec2>()
                / count;
            // The inertial bounds (0 switches one off): with no stationary foot under the body
            // (a push-off, a turn on the toes) the proposal may come from a foot that slides or
            // pivots about a point off its sole, so it may change the root's velocity only as
            // fast as the inertial tolerance allows beyond the hips module's own acceleration.
            // A stationary foot is followed up to the far larger planted tolerance, so the
            // shifts still telescope whenever one is down, but a foot that swings flat at a
            // steady speed (it reads stationary too) cannot jolt the root in the frame it
            // becomes the lowest.
            let anchored = (0..2).any(|f| support[f] && self.foot_still[f]);
            let tolerance_m_s2 = if anchored {
                c.planted_tolerance_m_s2
            } else {
                c.inertial_tolerance_m_s2
            };
            let bound = tolerance_m_s2 * dt_s * dt_s;
            let departure = shift - predicted;
            if bound > 0.0 && departure.length() > bound {
                shift = predicted + departure * (bound / departure.length());
            }
            self.root.velocity_m_s = shift / dt_s;
            self.contacts = support;
            self.root.position_m.x += shift.x;
            self.root.position_m.y += shift.y;
        } else {
            self.root.started = true;
            self.contacts = [true; 2];
        }
        self.place_vertically(dt_s, -floor_rel, lift_m, was_started);
        self.root.feet = feet;
        self.root.foot_omega_rad_s = omega;
        let root = self.root.position_m;
        for (p, r) in self.positions.iter_mut().zip(relative.iter()) {
            *p = root + *r;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::less_planted;
    use glam::Vec2;

    const SPEED_SCALE_M: f32 = 0.002;
    const TURN_SCALE_RAD_S: f32 = 2.0;

    /// Each case: the two feet's departures from the prediction (m), their turn rates (rad/s),
    /// the turn-rate scale, and the foot not planted.
    #[allow(clippy::type_complexity, reason = "a table of test cases")]
    const CASES: [(&str, [[f32; 2]; 2], [f32; 2], f32, Option<usize>); 5] = [
        (
            "the left foot departs further",
            [[0.001, 0.0], [0.0, 0.003]],
            [0.5, 0.5],
            TURN_SCALE_RAD_S,
            Some(1),
        ),
        (
            "the right foot departs further",
            [[0.0, 0.003], [0.001, 0.0]],
            [0.5, 0.5],
            TURN_SCALE_RAD_S,
            Some(0),
        ),
        // The right foot rises on its toes and swivels at 1.5 rad/s; the prediction has
        // followed it, so it departs less than the left foot, which is flat and still.
        (
            "a foot turning near the stationary rate gives way to one flat on the floor",
            [[0.0005, 0.0], [0.0, 0.0015]],
            [1.5, 0.3],
            TURN_SCALE_RAD_S,
            Some(0),
        ),
        (
            "with the turn rate out of the choice the prediction alone decides",
            [[0.0005, 0.0], [0.0, 0.0015]],
            [1.5, 0.3],
            0.0,
            Some(1),
        ),
        (
            "two feet whose proposals agree are both planted",
            [[0.0010, 0.0], [0.0012, 0.0]],
            [0.2, 1.9],
            TURN_SCALE_RAD_S,
            None,
        ),
    ];

    #[test]
    fn of_two_disagreeing_stationary_feet_the_less_planted_one_is_dropped() {
        for (name, departure, turn_rad_s, turn_scale, expected) in CASES {
            let departure = departure.map(Vec2::from_array);
            assert_eq!(
                less_planted(departure, turn_rad_s, SPEED_SCALE_M, turn_scale),
                expected,
                "{name}"
            );
        }
    }
}
