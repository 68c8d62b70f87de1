use glam::{DQuat, DVec3, Quat};
use mocap_core::{
    AvatarId, BodyDimensions, BodyPartState, BoneId, CaptureTime, DEPTH_FIRST, Frame, FrameId,
    ModuleSample, STANDARD_GRAVITY_M_S2, Vector3,
};

use crate::{Motion, Pose};

// Half-width of the central differences of an instant's signals and velocities: small enough for
// the motion's curvature, large enough for f64 round-off in the second difference (~1e-10 m/s²).
const H_S: f64 = 1e-3;

// Shortest reading period averaged over; below it a reading is the instant's (the half-steps of
// its differences would near f64 round-off). 0.1 ms is a 10 kHz output rate.
const MIN_READING_PERIOD_S: f64 = 1e-4;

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
    /// A period of 0 (the default), or one under 0.1 ms, reads the signals at the instant.
    #[must_use]
    pub fn with_reading_period(mut self, period_s: f64) -> Self {
        self.reading_period_s = if period_s.is_finite() && period_s >= MIN_READING_PERIOD_S {
            period_s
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

    /// The modules' signals `t_s` seconds into the motion (at the instant, or averaged over the
    /// reading period before it: [`VirtualSuit::with_reading_period`]), in layout order, appended to
    /// `out`: the `modules` of [`VirtualSuit::sample`], without the body parts (only the
    /// modules' parts and their ancestors are posed).
    pub fn module_samples(&self, t_s: f64, out: &mut Vec<ModuleSample>) {
        let chain = &self.module_chain;
        // Reading j is taken h/2 either side of `latest - (j + 1/2)·h`: with a period the
        // readings tile it back from the instant; without, one reading ±H_S about the instant.
        #[allow(clippy::cast_precision_loss, reason = "a handful of readings")]
        let (readings, h_s, latest_s) = if self.reading_period_s > 0.0 {
            let h_s = self.reading_period_s / READING_SUBSAMPLES as f64;
            (READING_SUBSAMPLES, h_s, t_s)
        } else {
            (1, 2.0 * H_S, t_s + H_S)
        };
        let half_s = 0.5 * h_s;
        let mut gyro_sum = [DVec3::ZERO; BoneId::COUNT];
        let mut force_sum = [DVec3::ZERO; BoneId::COUNT];
        // Three kinematics at a time, back in time: the one behind a reading is ahead of the next.
        let mut ahead = self.kinematics(latest_s, chain, true);
        // The orientation is the instant's: the first reading's leading edge with a period, the
        // reading itself without.
        let mut instant = ahead.orientations;
        for j in 0..readings {
            #[allow(clippy::cast_precision_loss, reason = "a handful of readings")]
            let mid_s = latest_s - (j as f64 + 0.5) * h_s;
            let mid = self.kinematics(mid_s, chain, true);
            let behind = self.kinematics(mid_s - half_s, chain, true);
            for (&bone, &mounting) in self.layout.iter().zip(&self.mountings) {
                let (gyro, force) =
                    self.module_signals(bone, mounting, [&behind, &mid, &ahead], half_s);
                gyro_sum[bone.index()] += gyro;
                force_sum[bone.index()] += force;
            }
            if readings == 1 {
                instant = mid.orientations;
            }
            ahead = behind;
        }
        #[allow(clippy::cast_precision_loss, reason = "a handful of readings")]
        let n = readings as f64;
        out.extend(
            self.layout
                .iter()
                .zip(&self.mountings)
                .map(|(&bone, &mounting)| {
                    let i = bone.index();
                    ModuleSample {
                        orientation: (instant[i] * mounting).as_quat().normalize().into(),
                        accel_g: Vector3::from(
                            (force_sum[i] / n / f64::from(STANDARD_GRAVITY_M_S2)).as_vec3(),
                        ),
                        gyro_rad_s: Vector3::from((gyro_sum[i] / n).as_vec3()),
                        bone,
                        valid: true,
                    }
                }),
        );
    }

    /// The body-frame angular rate (rad/s) and specific force (m/s²) of the module on `bone` at
    /// the middle of three kinematics `half_s` apart (earliest first).
    fn module_signals(
        &self,
        bone: BoneId,
        mounting: DQuat,
        [behind, mid, ahead]: [&Kinematics; 3],
        half_s: f64,
    ) -> (DVec3, DVec3) {
        let i = bone.index();
        let lever = self.module_lever_m(bone);
        let at = |k: &Kinematics| {
            (
                k.orientations[i] * mounting,
                k.positions[i] + k.orientations[i] * lever,
            )
        };
        let ((q0, p0), (q1, p1), (q2, p2)) = (at(behind), at(mid), at(ahead));
        // Body-frame angular velocity: q(t+h) = q(t-h) · exp(ω·2h).
        let delta = (q0.conjugate() * q2).normalize();
        let delta = if delta.w < 0.0 { -delta } else { delta };
        let gyro = delta.xyz()
            * (2.0 * delta.w.clamp(-1.0, 1.0).acos() / delta.xyz().length().max(1e-300))
            / (2.0 * half_s);
        let accel_world = (p2 - 2.0 * p1 + p0) / (half_s * half_s);
        let gravity_m_s2 = DVec3::new(0.0, 0.0, -f64::from(STANDARD_GRAVITY_M_S2));
        (gyro, q1.conjugate() * (accel_world - gravity_m_s2))
    }
}
