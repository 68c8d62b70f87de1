use glam::{DQuat, DVec3, Quat};
use mocap_core::{
    AvatarId, BodyDimensions, BodyPartState, BoneId, CaptureTime, DEPTH_FIRST, Frame, FrameId,
    ModuleSample, STANDARD_GRAVITY_M_S2, Vector3,
};

use crate::{Motion, Pose};

// Half-width of the central differences: small enough for the motion's curvature, large enough
// for f64 round-off in the second difference (~1e-10 m/s² here).
const H_S: f64 = 1e-3;

// Instants a reading averages over its sample period: enough that a limb's fastest turns (tens of
// rad/s at 120 Hz) average as the sensor's own fast sampling would.
const READING_SUBSAMPLES: usize = 8;

/// A virtual suit: a motion on an avatar of given dimensions, with modules on `layout` mounted
/// at fixed rotations.
#[derive(Debug, Clone)]
pub struct VirtualSuit<M> {
    motion: M,
    dimensions: BodyDimensions,
    layout: Vec<BoneId>,
    mountings: Vec<DQuat>,
    // The modules' parts and their ancestors, parents first: all the kinematics the module
    // signals need (for the 17-module layout about a third of the 59 parts; no finger).
    module_chain: Vec<BoneId>,
    // The period each reading averages over, s (0: the signals at the instant).
    reading_period_s: f64,
}

/// Fixed mounting rotations for a layout (module frame relative to its part's frame): each module
/// sits turned by a different, repeatable rotation, as straps put them on a real suit.
#[must_use]
pub fn default_mountings(layout: &[BoneId]) -> Vec<Quat> {
    layout
        .iter()
        .map(|&bone| {
            // A deterministic spread of axes and angles from the bone id (golden-angle spiral).
            let k = f32::from(bone.get());
            let (azimuth, elevation) = (k * 2.399_963, (k * 0.37).sin() * 1.2);
            let axis = glam::Vec3::new(
                elevation.cos() * azimuth.cos(),
                elevation.cos() * azimuth.sin(),
                elevation.sin(),
            );
            Quat::from_axis_angle(axis.normalize(), 0.3 + 0.5 * (k * 0.73).sin().abs())
        })
        .collect()
}

/// Uniformly random mounting rotations for `modules` modules, repeatable from `seed`: modules
/// strapped on any which way, for calibration to find.
#[must_use]
pub fn random_mountings(modules: usize, seed: u64) -> Vec<Quat> {
    let mut rng = crate::noise::Rng::new(seed.wrapping_add(0x6D6F_756E_7473));
    (0..modules)
        .map(|_| {
            // A normalised 4-D Gaussian is uniform on the rotation group.
            let q = glam::Vec4::new(rng.gauss(), rng.gauss(), rng.gauss(), rng.gauss())
                .normalize_or(glam::Vec4::W);
            Quat::from_vec4(q).normalize()
        })
        .collect()
}

struct Kinematics {
    orientations: [DQuat; BoneId::COUNT],
    positions: [DVec3; BoneId::COUNT],
}

impl<M: Motion> VirtualSuit<M> {
    /// A suit playing `motion` on `dimensions`, modules on `layout` (sorted bone ids) with the
    /// given mounting rotations (one per module).
    #[must_use]
    pub fn new(
        motion: M,
        dimensions: BodyDimensions,
        layout: Vec<BoneId>,
        mountings: &[Quat],
    ) -> Self {
        let mountings = mountings.iter().map(|q| q.as_dquat()).collect();
        let mut needed = [false; BoneId::COUNT];
        for &bone in &layout {
            let mut at = Some(bone);
            while let Some(b) = at {
                needed[b.index()] = true;
                at = b.parent();
            }
        }
        let module_chain = DEPTH_FIRST
            .iter()
            .copied()
            .filter(|b| needed[b.index()])
            .collect();
        Self {
            motion,
            dimensions,
            layout,
            mountings,
            module_chain,
            reading_period_s: 0.0,
        }
    }

    /// The suit with each module's angular rate and specific force read as their means over the
    /// `period_s` before the sample instant (its orientation stays the instant's), as a MEMS
    /// sensor's decimation filter averages its fast internal sampling down to the output rate.
    /// A period of 0 (the default) reads the signals at the instant.
    #[must_use]
    pub fn with_reading_period(mut self, period_s: f64) -> Self {
        self.reading_period_s = if period_s.is_finite() {
            period_s.max(0.0)
        } else {
            0.0
        };
        self
    }

    /// The modules' body parts.
    #[must_use]
    pub fn layout(&self) -> &[BoneId] {
        &self.layout
    }

    /// The avatar's dimensions.
    #[must_use]
    pub fn dimensions(&self) -> &BodyDimensions {
        &self.dimensions
    }

    /// Mounting rotation of each module (module frame → part frame).
    #[must_use]
    pub fn mountings(&self) -> Vec<Quat> {
        self.mountings.iter().map(|q| q.as_quat()).collect()
    }

    /// World orientations and positions at `t_s` of `bones`, which list every part's parent
    /// before the part, in the motion's pose or (`sensed`) in the pose its modules sense; the
    /// other parts are left at identity and the origin.
    fn kinematics(&self, t_s: f64, bones: &[BoneId], sensed: bool) -> Kinematics {
        let Pose {
            root_position_m,
            local_rotations,
        } = if sensed {
            self.motion.sensed_pose(t_s)
        } else {
            self.motion.pose(t_s)
        };
        let mut orientations = [DQuat::IDENTITY; BoneId::COUNT];
        let mut positions = [DVec3::ZERO; BoneId::COUNT];
        for &bone in bones {
            let i = bone.index();
            match bone.parent() {
                None => {
                    orientations[i] = local_rotations[i].normalize();
                    positions[i] = root_position_m;
                }
                Some(parent) => {
                    let p = parent.index();
                    orientations[i] = (orientations[p] * local_rotations[i]).normalize();
                    positions[i] =
                        positions[p] + orientations[p] * self.dimensions.offset(bone).as_dvec3();
                }
            }
        }
        Kinematics {
            orientations,
            positions,
        }
    }

    /// Where the module on `bone` sits in its part's frame, from the part's key point, m:
    /// halfway along the segment to its first child, or 3 cm below the key point of an end part
    /// (a foot, a hand, the head).
    #[must_use]
    pub fn module_lever_m(&self, bone: BoneId) -> DVec3 {
        match bone.children().first() {
            Some(&child) => 0.5 * self.dimensions.offset(child).as_dvec3(),
            None => DVec3::new(0.0, 0.0, -0.03),
        }
    }

    /// The frame captured `t_s` seconds into the motion: exact part states (of
    /// [`Motion::pose`]) and module samples (of [`Motion::sensed_pose`]).
    #[must_use]
    pub fn sample(
        &self,
        avatar: AvatarId,
        frame_id: FrameId,
        capture_time: CaptureTime,
        t_s: f64,
    ) -> Frame {
        let before = self.kinematics(t_s - H_S, &DEPTH_FIRST, false);
        let now = self.kinematics(t_s, &DEPTH_FIRST, false);
        let after = self.kinematics(t_s + H_S, &DEPTH_FIRST, false);

        let mut parts = [BodyPartState::default(); BoneId::COUNT];
        for (i, part) in parts.iter_mut().enumerate() {
            let velocity = (after.positions[i] - before.positions[i]) / (2.0 * H_S);
            *part = BodyPartState {
                position_m: Vector3::from(now.positions[i].as_vec3()),
                orientation: now.orientations[i].as_quat().normalize().into(),
                velocity_m_s: Vector3::from(velocity.as_vec3()),
            };
        }

        let mut modules = Vec::with_capacity(self.layout.len());
        self.module_samples(t_s, &mut modules);

        Frame {
            avatar,
            frame_id,
            capture_time,
            parts,
            modules,
        }
    }

    /// The modules' exact signals `t_s` seconds into the motion, in layout order, appended to
    /// `out`: the `modules` of [`VirtualSuit::sample`], without the body parts (only the
    /// modules' parts and their ancestors are posed).
    pub fn module_samples(&self, t_s: f64, out: &mut Vec<ModuleSample>) {
        let chain = &self.module_chain;
        let now = self.kinematics(t_s, chain, true);
        // Kinematics on a grid h/2 apart back from the instant: reading j is taken at grid point
        // 2j + 1 from its neighbours (one reading at the instant when there is no period).
        let (readings, h) = if self.reading_period_s > 0.0 {
            (
                READING_SUBSAMPLES,
                self.reading_period_s / READING_SUBSAMPLES as f64,
            )
        } else {
            (1, 2.0 * H_S)
        };
        let grid: Vec<Kinematics> = (0..=2 * readings)
            .map(|g| {
                let offset_s = if readings == 1 {
                    (1.0 - g as f64) * H_S
                } else {
                    -(g as f64) * 0.5 * h
                };
                self.kinematics(t_s + offset_s, chain, true)
            })
            .collect();
        let gravity_m_s2 = DVec3::new(0.0, 0.0, -f64::from(STANDARD_GRAVITY_M_S2));
        out.extend(
            self.layout
                .iter()
                .zip(&self.mountings)
                .map(|(&bone, &mounting)| {
                    let i = bone.index();
                    let lever = self.module_lever_m(bone);
                    let at = |k: &Kinematics| {
                        (
                            k.orientations[i] * mounting,
                            k.positions[i] + k.orientations[i] * lever,
                        )
                    };
                    let (mut gyro, mut force) = (DVec3::ZERO, DVec3::ZERO);
                    for j in 0..readings {
                        // Grid points run back in time: `ahead` is the later one.
                        let (ahead, mid, behind) =
                            (at(&grid[2 * j]), at(&grid[2 * j + 1]), at(&grid[2 * j + 2]));
                        let half_s = 0.5 * h;
                        // Body-frame angular velocity: q(t+h/2) = q(t-h/2) · exp(ω·h).
                        let delta = (behind.0.conjugate() * ahead.0).normalize();
                        let delta = if delta.w < 0.0 { -delta } else { delta };
                        gyro += delta.xyz()
                            * (2.0 * delta.w.clamp(-1.0, 1.0).acos()
                                / delta.xyz().length().max(1e-300))
                            / (2.0 * half_s);
                        let accel_world = (ahead.1 - 2.0 * mid.1 + behind.1) / (half_s * half_s);
                        force += mid.0.conjugate() * (accel_world - gravity_m_s2);
                    }
                    let n = readings as f64;
                    let (q, _) = at(&now);
                    ModuleSample {
                        orientation: q.as_quat().normalize().into(),
                        accel_g: Vector3::from(
                            (force / n / f64::from(STANDARD_GRAVITY_M_S2)).as_vec3(),
                        ),
                        gyro_rad_s: Vector3::from((gyro / n).as_vec3()),
                        bone,
                        valid: true,
                    }
                }),
        );
    }
}
