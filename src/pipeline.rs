//! One avatar's pipeline, run on its source's thread for every sample: module records → fusion
//! (for raw modules) → skeleton solver → store. One direction; the only way back in is the
//! command queue (calibration, heading reset), drained between samples.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError, mpsc};
// The pipeline runs on its source's thread, not in async code.
use std::time::Instant;

use tokio::sync::oneshot;

use glam::{Quat, Vec3};
use mocap_core::{
    AvatarId, BodyDimensions, BodyPartState, BoneId, Frame, FrameId, ModuleSample, Quaternion,
    Vector3, forward_kinematics,
};
use mocap_fusion::{Filter, FusionConfig, OrientationFilter as _};
use mocap_ingest::HubSample;
use mocap_solver::{
    Calibration, CalibrationPose, CalibrationState, Solver, SolverConfig, SolverError,
};
use mocap_store::FrameWriter;
use mocap_wire::{ModuleSample as WireRecord, ModuleStatus};

use crate::PipelineMetrics;
use crate::metrics::FLAGGED_READINGS;

/// A request to the pipeline from outside (an RPC), answered on `reply`.
#[derive(Debug)]
pub enum PipelineCommand {
    /// Calibrate from the next sample in this pose.
    Calibrate {
        /// The pose held.
        pose: CalibrationPose,
        /// The outcome.
        reply: oneshot::Sender<Result<CalibrationState, SolverError>>,
    },
    /// Turn the avatar to face +X again.
    ResetHeading {
        /// The outcome.
        reply: oneshot::Sender<Result<CalibrationState, SolverError>>,
    },
}

/// Everything between a hub's records and the store, for one avatar.
#[derive(Debug)]
pub struct AvatarPipeline {
    avatar: AvatarId,
    rate_hz: f32,
    layout: Vec<BoneId>,
    // Each part's position in `layout` (and in `filters`), looked up for every record.
    slot_of: [Option<u8>; BoneId::COUNT],
    filters: Vec<Filter>,
    use_mag: bool,
    solver: Solver,
    writer: FrameWriter,
    parts: [BodyPartState; BoneId::COUNT],
    last_frame_id: Option<u64>,
    // Added to the source's frame ids so that a pipeline restarted on a reload continues the
    // avatar's ids where the store left them.
    frame_id_offset: u64,
    commands: mpsc::Receiver<PipelineCommand>,
    calibration_file: Option<PathBuf>,
    state: Arc<Mutex<CalibrationState>>,
    unmapped_warned: bool,
    metrics: Option<PipelineMetrics>,
}

/// The outside's handle on a pipeline: its command queue and its calibration state.
#[derive(Debug, Clone)]
pub struct PipelineHandle {
    /// Where commands go; they run between samples.
    pub commands: mpsc::Sender<PipelineCommand>,
    /// The calibration state after the latest sample.
    pub state: Arc<Mutex<CalibrationState>>,
}

impl PipelineHandle {
    /// The calibration state after the latest sample.
    #[must_use]
    pub fn calibration_state(&self) -> CalibrationState {
        *self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl AvatarPipeline {
    /// A pipeline writing `writer`'s avatar. Every new calibration is saved to
    /// `calibration_file` (JSON) when one is given.
    pub fn new(
        writer: FrameWriter,
        fusion: &FusionConfig,
        use_mag: bool,
        solver_config: SolverConfig,
        calibration_file: Option<PathBuf>,
    ) -> anyhow::Result<(Self, PipelineHandle)> {
        let spec = writer.frames().spec();
        let filters = spec
            .layout
            .iter()
            .map(|_| fusion.build())
            .collect::<Result<Vec<_>, _>>()?;
        let mut solver = Solver::new(
            spec.dimensions.clone(),
            &spec.layout,
            spec.rate_hz,
            solver_config,
        )?;
        if let Some(saved) = calibration_file.as_deref().and_then(load_calibration) {
            match solver.set_calibration(saved) {
                Ok(()) => tracing::info!(avatar = %spec.id, "calibration restored"),
                Err(e) => {
                    tracing::warn!(avatar = %spec.id, error = %e, "saved calibration not used");
                }
            }
        }
        let (commands_tx, commands) = mpsc::channel();
        let state = Arc::new(Mutex::new(solver.state()));
        let handle = PipelineHandle {
            commands: commands_tx,
            state: Arc::clone(&state),
        };
        let pipeline = Self {
            avatar: spec.id,
            rate_hz: spec.rate_hz,
            layout: spec.layout.clone(),
            slot_of: slots(&spec.layout),
            filters,
            use_mag,
            solver,
            writer,
            parts: rest_pose(&spec.dimensions),
            last_frame_id: None,
            frame_id_offset: 0,
            commands,
            calibration_file,
            state,
            unmapped_warned: false,
            metrics: None,
        };
        Ok((pipeline, handle))
    }

    /// Counts frames and times fusion and solving into `metrics`.
    #[must_use]
    pub fn with_metrics(mut self, metrics: PipelineMetrics) -> Self {
        self.metrics = Some(metrics);
        self
    }

    /// The store writer back, once the pipeline's source has stopped (a reload reuses it).
    #[must_use]
    pub fn into_writer(self) -> FrameWriter {
        self.writer
    }

    /// Takes one numbered sample of the hub through fusion and the solver into the store.
    pub fn on_sample(&mut self, hub: &HubSample<'_>) {
        let elapsed = if let Some(last) = self.last_frame_id {
            hub.frame_id.0.saturating_sub(last)
        } else {
            if let Ok(newest) = self.writer.frames().latest() {
                if hub.frame_id.0 <= newest.frame_id.0 {
                    self.frame_id_offset = newest.frame_id.0 + 1 - hub.frame_id.0;
                }
            }
            0
        };
        self.last_frame_id = Some(hub.frame_id.0);
        #[allow(clippy::cast_precision_loss, reason = "frame gaps are small")]
        let dt_s = elapsed as f32 / self.rate_hz;
        let fusion_start = self.metrics.as_ref().map(|_| Instant::now());
        let mut modules = Vec::with_capacity(self.layout.len());
        for (index, record) in hub.sample.modules().enumerate() {
            // The hub's HELLO says where module i sits; before it, modules follow the layout.
            let bone = match hub.body_parts {
                Some(parts) => parts
                    .get(index)
                    .and_then(|&b| BoneId::new(u32::from(b)).ok()),
                None => self.layout.get(index).copied(),
            };
            let Some(slot) = bone.and_then(|b| self.slot_of[b.index()]).map(usize::from) else {
                if !self.unmapped_warned {
                    tracing::warn!(avatar = %self.avatar, index, "hub module not in the avatar's layout; ignored");
                    self.unmapped_warned = true;
                }
                continue;
            };
            let bone = self.layout[slot];
            let (gyro, accel) = record.imu.map_or((Vec3::NAN, Vec3::NAN), |imu| {
                (Vec3::from(imu.gyro_rad_s), Vec3::from(imu.accel_g))
            });
            if let Some(m) = self.metrics.as_ref().filter(|_| record.status.is_valid()) {
                for ((flag, _), counter) in FLAGGED_READINGS.iter().zip(&m.flagged) {
                    if record.status.contains(*flag) {
                        counter.inc();
                    }
                }
            }
            let orientation = match record.quat_xyzw {
                // The hub fused on chip: its orientation bypasses ours.
                Some(q) => Quat::from_array(q),
                None => self.fuse(slot, &record, gyro, accel, dt_s),
            };
            let valid = record.status.is_valid()
                && orientation.is_finite()
                && gyro.is_finite()
                && accel.is_finite();
            modules.push(ModuleSample {
                orientation: Quaternion::from(orientation),
                accel_g: Vector3::from(accel),
                gyro_rad_s: Vector3::from(gyro),
                bone,
                valid,
            });
        }
        modules.sort_unstable_by_key(|m| m.bone);
        let fused_at = fusion_start.map(|_| Instant::now());
        self.run_commands(&modules);
        let was_calibrated = self.solver.calibration().is_some();
        let frames = u32::try_from(elapsed.max(1)).unwrap_or(u32::MAX);
        let solve_start = self.metrics.as_ref().map(|_| Instant::now());
        let solved = self.solver.solve_frames(&modules, frames, &mut self.parts);
        if let (Some(m), Some(start), Some(fused), Some(solving)) =
            (&self.metrics, fusion_start, fused_at, solve_start)
        {
            m.fusion.observe_duration(fused - start);
            m.solve.observe_duration(solving.elapsed());
        }
        match solved {
            Ok(_) => {
                if !was_calibrated {
                    if let Some(c) = self.solver.calibration() {
                        tracing::info!(avatar = %self.avatar, "calibrated automatically");
                        save_calibration(self.calibration_file.as_deref(), c);
                    }
                }
            }
            Err(e) => tracing::debug!(avatar = %self.avatar, error = %e, "solver"),
        }
        *self.state.lock().unwrap_or_else(PoisonError::into_inner) = self.solver.state();
        let frame = Frame {
            avatar: self.avatar,
            frame_id: FrameId(hub.frame_id.0 + self.frame_id_offset),
            capture_time: hub.capture_time,
            parts: self.parts,
            modules,
        };
        match self.writer.push(frame) {
            Ok(_) => {
                if let Some(m) = &self.metrics {
                    m.frames_in.inc();
                }
            }
            Err(e) => tracing::warn!(avatar = %self.avatar, error = %e, "frame not stored"),
        }
    }

    /// One raw record through its module's filter: the orientation after it.
    fn fuse(
        &mut self,
        slot: usize,
        record: &WireRecord,
        gyro: Vec3,
        accel: Vec3,
        dt_s: f32,
    ) -> Quat {
        // A clipped axis points the reading away from gravity (or the field), and a stale one
        // says nothing new: the filter leaves that sensor out of this sample's corrections. The
        // solver still sees the reading; a clipped one is at least that large.
        let stale = record.status.contains(ModuleStatus::STALE);
        let fused_accel = if stale || record.status.contains(ModuleStatus::ACCEL_SATURATED) {
            Vec3::NAN
        } else {
            accel
        };
        let mag = record.mag_ut.map(Vec3::from).filter(|_| self.use_mag);
        let fused_mag =
            mag.filter(|_| !stale && !record.status.contains(ModuleStatus::MAG_SATURATED));
        let filter = &mut self.filters[slot];
        filter.update(gyro, fused_accel, fused_mag, dt_s);
        if mag.is_some() {
            filter.quat_9d()
        } else {
            filter.quat_6d()
        }
    }

    fn run_commands(&mut self, modules: &[ModuleSample]) {
        while let Ok(command) = self.commands.try_recv() {
            match command {
                PipelineCommand::Calibrate { pose, reply } => {
                    let result = self.solver.calibrate(modules, pose).map(|c| {
                        tracing::info!(avatar = %self.avatar, ?pose, "calibrated on request");
                        save_calibration(self.calibration_file.as_deref(), c);
                    });
                    let _ = reply.send(result.map(|()| self.solver.state()));
                }
                PipelineCommand::ResetHeading { reply } => {
                    let result = self.solver.reset_heading();
                    if result.is_ok() {
                        if let Some(c) = self.solver.calibration() {
                            save_calibration(self.calibration_file.as_deref(), c);
                        }
                    }
                    let _ = reply.send(result.map(|()| self.solver.state()));
                }
            }
        }
    }
}

/// Each part's position in the layout (at most 59 modules, so a slot fits a byte).
fn slots(layout: &[BoneId]) -> [Option<u8>; BoneId::COUNT] {
    let mut slot_of = [None; BoneId::COUNT];
    for (slot, bone) in layout.iter().enumerate() {
        slot_of[bone.index()] = u8::try_from(slot).ok();
    }
    slot_of
}

/// Writes a calibration where the daemon keeps it, atomically (a temporary file renamed).
fn save_calibration(path: Option<&Path>, calibration: &Calibration) {
    let Some(path) = path else { return };
    let write = || -> anyhow::Result<()> {
        let json = serde_json::to_vec_pretty(calibration)?;
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, json)?;
        std::fs::rename(&tmp, path)?;
        Ok(())
    };
    match write() {
        Ok(()) => tracing::info!(path = %path.display(), "calibration saved"),
        Err(e) => tracing::warn!(path = %path.display(), error = %e, "calibration not saved"),
    }
}

/// Reads a saved calibration, if there is one.
pub fn load_calibration(path: &Path) -> Option<Calibration> {
    let bytes = std::fs::read(path).ok()?;
    match serde_json::from_slice(&bytes) {
        Ok(c) => Some(c),
        Err(e) => {
            tracing::warn!(path = %path.display(), error = %e, "saved calibration unreadable; ignored");
            None
        }
    }
}

/// The rest pose standing at the origin: what an avatar shows until it is calibrated.
fn rest_pose(dimensions: &BodyDimensions) -> [BodyPartState; BoneId::COUNT] {
    let positions = forward_kinematics(
        dimensions,
        dimensions.offset(BoneId::HIPS),
        &[Quat::IDENTITY; BoneId::COUNT],
    );
    let mut parts = [BodyPartState::default(); BoneId::COUNT];
    for (part, p) in parts.iter_mut().zip(positions) {
        part.position_m = p.into();
    }
    parts
}
