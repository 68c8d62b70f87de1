use std::fmt;
use std::future::Future;
use std::pin::Pin;

use mocap_proto::v1 as pb;
use tonic::Status;

/// A pending answer of the daemon's pipeline.
pub type ControlFuture<T> = Pin<Box<dyn Future<Output = Result<T, Status>> + Send>>;

/// What the service asks of the running daemon beyond the store: calibration, source
/// statistics and configuration reloads. The daemon implements it over its pipelines; without one, those RPCs answer
/// `UNIMPLEMENTED` and avatars report no calibration.
pub trait Control: Send + Sync + fmt::Debug {
    /// Calibrates an avatar from its next sample in `pose`.
    fn calibrate(
        &self,
        avatar_id: u32,
        pose: pb::CalibrationPose,
    ) -> ControlFuture<pb::CalibrationStatus>;
    /// Turns a calibrated avatar to face +X again.
    fn reset_heading(&self, avatar_id: u32) -> ControlFuture<pb::CalibrationStatus>;
    /// Where an avatar's calibration stands, if it has a solver.
    fn calibration(&self, avatar_id: u32) -> Option<pb::CalibrationStatus>;
    /// Every source with its statistics.
    fn sources(&self) -> Vec<pb::SourceStats>;
    /// Re-reads the configuration and applies what changed to avatars and sources.
    fn reload(&self) -> ControlFuture<pb::ReloadResponse>;
}
