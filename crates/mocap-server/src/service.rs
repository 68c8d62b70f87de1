use std::pin::Pin;
use std::sync::Arc;

use futures_util::{Stream, StreamExt as _};
use mocap_core::{AvatarId, BODY_PARTS, BoneId, Frame, ModuleSample};
use mocap_proto::v1::{self as pb, inertial_mocap_server::InertialMocap};
use mocap_store::{AvatarFrames, AvatarSpec, Store};
use tokio::sync::watch;
use tonic::{Request, Response, Status};

use crate::convert::{self, FrameSelector};
use crate::fanout::Encodings;
use crate::subscribe::{self, Subscription, UpdateStream};
use crate::{Control, StreamStats};

/// The `mocap.v1.InertialMocap` service over a store.
#[derive(Debug, Clone)]
pub struct MocapService {
    store: Arc<Store>,
    control: Option<Arc<dyn Control>>,
    shutdown: watch::Receiver<bool>,
    stream_stats: Arc<StreamStats>,
    encodings: Arc<Encodings>,
}

impl MocapService {
    /// A service reading `store`. Live subscriptions end when `shutdown` turns `true`.
    #[must_use]
    pub fn new(
        store: Arc<Store>,
        control: Option<Arc<dyn Control>>,
        shutdown: watch::Receiver<bool>,
    ) -> Self {
        Self {
            store,
            control,
            shutdown,
            stream_stats: Arc::default(),
            encodings: Arc::default(),
        }
    }

    /// A live subscription as `request` asks, its frames encoded once for every subscriber
    /// with the same filters.
    pub(crate) fn open_subscription(
        &self,
        request: &pb::SubscribeFramesRequest,
    ) -> Result<UpdateStream, Status> {
        let avatars = if request.avatar_ids.is_empty() {
            self.store.avatars()
        } else {
            request
                .avatar_ids
                .iter()
                .map(|&id| self.avatar(id))
                .collect::<Result<_, _>>()?
        };
        let subscription = Subscription::from_request(request)?;
        Ok(subscribe::stream(
            &avatars,
            subscription,
            &self.stream_stats,
            &self.encodings,
            self.shutdown.clone(),
        ))
    }

    /// Counts the live subscriptions' frames into `stats`.
    #[must_use]
    pub fn with_stream_stats(mut self, stats: Arc<StreamStats>) -> Self {
        self.stream_stats = stats;
        self
    }

    fn control(&self) -> Result<&Arc<dyn Control>, Status> {
        self.control
            .as_ref()
            .ok_or_else(|| Status::unimplemented("this server runs no capture pipeline (calibration, sources and reloads need the daemon)"))
    }

    fn avatar(&self, avatar_id: u32) -> Result<Arc<AvatarFrames>, Status> {
        let id = AvatarId(avatar_id);
        self.store.avatar(id).map_err(|_| {
            let known: Vec<AvatarId> = self.store.avatars().iter().map(|a| a.id()).collect();
            convert::unknown_avatar(id, &known)
        })
    }

    /// Validates a 10-x request in the order bone, avatar, frame, and selects the frame.
    fn bone_frame(&self, request: &pb::BoneRequest) -> Result<(Arc<Frame>, BoneId), Status> {
        let bone = convert::bone_id("bone_id", request.bone_id)?;
        let frames = self.avatar(request.avatar_id)?;
        let (frame_id, time) = match &request.frame {
            Some(pb::bone_request::Frame::FrameId(id)) => (Some(*id), None),
            Some(pb::bone_request::Frame::Time(t)) => (None, Some(t)),
            None => (None, None),
        };
        let frame = FrameSelector::from_request(frame_id, time)?.select(&frames)?;
        Ok((frame, bone))
    }
}

/// The module on a part, `NOT_FOUND` naming the parts that carry one.
fn module_of(frame: &Frame, bone: BoneId) -> Result<&ModuleSample, Status> {
    frame.module(bone).ok_or_else(|| {
        let carried: Vec<String> = frame
            .modules
            .iter()
            .map(|m| m.bone.get().to_string())
            .collect();
        Status::not_found(format!(
            "bone_id {} ({}) carries no inertial module on avatar {}; modules are on bone ids [{}]",
            bone.get(),
            bone.name(),
            frame.avatar,
            carried.join(", ")
        ))
    })
}

/// A 10-x response: the served frame's id and time plus one field.
macro_rules! respond {
    ($response:ident, $frame:expr, $field:ident: $value:expr) => {
        Ok(Response::new(pb::$response {
            frame_id: $frame.frame_id.0,
            time: Some(convert::timecode($frame.capture_time.timecode())),
            $field: $value,
        }))
    };
}

fn avatar_info(frames: &AvatarFrames, control: Option<&Arc<dyn Control>>) -> pb::AvatarInfo {
    let spec: Arc<AvatarSpec> = frames.spec();
    let range = frames.held_range();
    pb::AvatarInfo {
        avatar_id: frames.id().0,
        name: spec.name.clone(),
        rate_hz: spec.rate_hz,
        layout: Some(pb::ModuleLayout {
            bone_ids: spec.layout.iter().map(|&b| b.into()).collect(),
        }),
        dimensions: Some(pb::BodyDimensions {
            height_m: spec.dimensions.height_m,
            segments: BoneId::all()
                .map(|b| pb::SegmentOffset {
                    bone_id: b.into(),
                    offset: Some(convert::vec3(spec.dimensions.offset(b).into())),
                })
                .collect(),
        }),
        has_frames: range.is_some(),
        oldest_frame_id: range.map_or(0, |r| r.oldest.0),
        newest_frame_id: range.map_or(0, |r| r.newest.0),
        calibration: control.and_then(|c| c.calibration(frames.id().0)),
    }
}

type FrameUpdates = Pin<Box<dyn Stream<Item = Result<pb::FrameUpdate, Status>> + Send>>;

#[tonic::async_trait]
impl InertialMocap for MocapService {
    async fn get_sensor_posture(
        &self,
        request: Request<pb::BoneRequest>,
    ) -> Result<Response<pb::GetSensorPostureResponse>, Status> {
        let (frame, bone) = self.bone_frame(request.get_ref())?;
        let module = module_of(&frame, bone)?;
        respond!(GetSensorPostureResponse, frame, sensor_posture: Some(convert::quaternion(module.orientation)))
    }

    async fn get_sensor_acceleration(
        &self,
        request: Request<pb::BoneRequest>,
    ) -> Result<Response<pb::GetSensorAccelerationResponse>, Status> {
        let (frame, bone) = self.bone_frame(request.get_ref())?;
        let module = module_of(&frame, bone)?;
        respond!(GetSensorAccelerationResponse, frame, sensor_acceleration: Some(convert::vec3(module.accel_g)))
    }

    async fn get_sensor_angular_velocity(
        &self,
        request: Request<pb::BoneRequest>,
    ) -> Result<Response<pb::GetSensorAngularVelocityResponse>, Status> {
        let (frame, bone) = self.bone_frame(request.get_ref())?;
        let module = module_of(&frame, bone)?;
        respond!(GetSensorAngularVelocityResponse, frame, sensor_angular_velocity: Some(convert::vec3(module.gyro_rad_s)))
    }

    async fn get_sensor_valid(
        &self,
        request: Request<pb::BoneRequest>,
    ) -> Result<Response<pb::GetSensorValidResponse>, Status> {
        let (frame, bone) = self.bone_frame(request.get_ref())?;
        // A part without a module has no valid datum: false, not an error (contract).
        let valid = frame.module(bone).is_some_and(|m| m.valid);
        respond!(GetSensorValidResponse, frame, sensor_valid: valid)
    }

    async fn get_body_position(
        &self,
        request: Request<pb::BoneRequest>,
    ) -> Result<Response<pb::GetBodyPositionResponse>, Status> {
        let (frame, bone) = self.bone_frame(request.get_ref())?;
        respond!(GetBodyPositionResponse, frame, body_position: Some(convert::vec3(frame.part(bone).position_m)))
    }

    async fn get_body_posture(
        &self,
        request: Request<pb::BoneRequest>,
    ) -> Result<Response<pb::GetBodyPostureResponse>, Status> {
        let (frame, bone) = self.bone_frame(request.get_ref())?;
        respond!(GetBodyPostureResponse, frame, body_posture: Some(convert::quaternion(frame.part(bone).orientation)))
    }

    async fn get_body_velocity(
        &self,
        request: Request<pb::BoneRequest>,
    ) -> Result<Response<pb::GetBodyVelocityResponse>, Status> {
        let (frame, bone) = self.bone_frame(request.get_ref())?;
        respond!(GetBodyVelocityResponse, frame, body_velocity: Some(convert::vec3(frame.part(bone).velocity_m_s)))
    }

    async fn get_frame(
        &self,
        request: Request<pb::GetFrameRequest>,
    ) -> Result<Response<pb::Frame>, Status> {
        let request = request.get_ref();
        let frames = self.avatar(request.avatar_id)?;
        let (frame_id, time) = match &request.frame {
            Some(pb::get_frame_request::Frame::FrameId(id)) => (Some(*id), None),
            Some(pb::get_frame_request::Frame::Time(t)) => (None, Some(t)),
            None => (None, None),
        };
        let frame = FrameSelector::from_request(frame_id, time)?.select(&frames)?;
        Ok(Response::new(convert::frame(&frame)))
    }

    type SubscribeFramesStream = FrameUpdates;

    // Served through `fanout::MocapRouter`, which sends the shared encodings as they are; this
    // is the same stream for callers of the trait itself.
    async fn subscribe_frames(
        &self,
        request: Request<pb::SubscribeFramesRequest>,
    ) -> Result<Response<Self::SubscribeFramesStream>, Status> {
        let updates = self.open_subscription(request.get_ref())?;
        Ok(Response::new(Box::pin(updates.map(|u| u?.decode()))))
    }

    async fn list_avatars(
        &self,
        _request: Request<pb::ListAvatarsRequest>,
    ) -> Result<Response<pb::ListAvatarsResponse>, Status> {
        let avatars = self
            .store
            .avatars()
            .iter()
            .map(|a| avatar_info(a, self.control.as_ref()))
            .collect();
        Ok(Response::new(pb::ListAvatarsResponse { avatars }))
    }

    async fn get_avatar(
        &self,
        request: Request<pb::GetAvatarRequest>,
    ) -> Result<Response<pb::AvatarInfo>, Status> {
        let frames = self.avatar(request.get_ref().avatar_id)?;
        Ok(Response::new(avatar_info(&frames, self.control.as_ref())))
    }

    async fn get_body_model(
        &self,
        _request: Request<pb::GetBodyModelRequest>,
    ) -> Result<Response<pb::GetBodyModelResponse>, Status> {
        let parts = BODY_PARTS
            .iter()
            .map(|p| pb::BodyPart {
                bone_id: p.id.into(),
                name: p.name.to_owned(),
                name_zh: p.name_zh.to_owned(),
                parent_id: p.parent.map(Into::into),
            })
            .collect();
        Ok(Response::new(pb::GetBodyModelResponse { parts }))
    }

    async fn calibrate(
        &self,
        request: Request<pb::CalibrateRequest>,
    ) -> Result<Response<pb::CalibrationStatus>, Status> {
        let request = request.into_inner();
        self.avatar(request.avatar_id)?;
        let pose = pb::CalibrationPose::try_from(request.pose).map_err(|_| {
            Status::invalid_argument(format!(
                "pose = {} is not a calibration pose; allowed: 0..=2 (CALIBRATION_POSE_UNSPECIFIED, _N, _T)",
                request.pose
            ))
        })?;
        let status = self.control()?.calibrate(request.avatar_id, pose).await?;
        Ok(Response::new(status))
    }

    async fn reset_heading(
        &self,
        request: Request<pb::ResetHeadingRequest>,
    ) -> Result<Response<pb::CalibrationStatus>, Status> {
        let avatar_id = request.get_ref().avatar_id;
        self.avatar(avatar_id)?;
        let status = self.control()?.reset_heading(avatar_id).await?;
        Ok(Response::new(status))
    }

    async fn list_sources(
        &self,
        _request: Request<pb::ListSourcesRequest>,
    ) -> Result<Response<pb::ListSourcesResponse>, Status> {
        let sources = self
            .control
            .as_ref()
            .map(|c| c.sources())
            .unwrap_or_default();
        Ok(Response::new(pb::ListSourcesResponse { sources }))
    }

    async fn reload(
        &self,
        _request: Request<pb::ReloadRequest>,
    ) -> Result<Response<pb::ReloadResponse>, Status> {
        let changes = self.control()?.reload().await?;
        Ok(Response::new(changes))
    }
}
