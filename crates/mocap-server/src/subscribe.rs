//! Live subscriptions: each subscriber reads the avatars' live feeds at its own pace; one that
//! falls behind skips to newer frames and is told how many it missed.

use std::collections::HashMap;
use std::pin::Pin;
use std::sync::Arc;

use futures_util::{Stream, StreamExt as _};
use mocap_core::{BoneId, Frame};
use mocap_proto::v1 as pb;
use mocap_store::AvatarFrames;
use tokio::sync::watch;
use tokio_stream::StreamMap;
use tokio_stream::wrappers::BroadcastStream;
use tokio_stream::wrappers::errors::BroadcastStreamRecvError;
use tonic::Status;

use crate::StreamStats;
use crate::convert;
use crate::fanout::{EncodedUpdate, Encodings};

/// What one subscriber asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Subscription {
    parts: u64,
    body: [bool; 3],
    sensor: [bool; 4],
    decimation: u64,
}

impl Subscription {
    pub(crate) fn from_request(request: &pb::SubscribeFramesRequest) -> Result<Self, Status> {
        let mut parts = 0u64;
        for (i, &id) in request.bone_ids.iter().enumerate() {
            parts |= 1 << convert::bone_id(&format!("bone_ids[{i}]"), id)?.get();
        }
        if request.bone_ids.is_empty() {
            parts = (1 << BoneId::COUNT) - 1;
        }
        let all = request.fields.is_empty();
        let (mut body, mut sensor) = ([all; 3], [all; 4]);
        for (i, &field) in request.fields.iter().enumerate() {
            match pb::Field::try_from(field) {
                Ok(pb::Field::BodyPosition) => body[0] = true,
                Ok(pb::Field::BodyPosture) => body[1] = true,
                Ok(pb::Field::BodyVelocity) => body[2] = true,
                Ok(pb::Field::SensorPosture) => sensor[0] = true,
                Ok(pb::Field::SensorAcceleration) => sensor[1] = true,
                Ok(pb::Field::SensorAngularVelocity) => sensor[2] = true,
                Ok(pb::Field::SensorValid) => sensor[3] = true,
                Ok(pb::Field::Unspecified) | Err(_) => {
                    return Err(Status::invalid_argument(format!(
                        "fields[{i}] = {field} is not a field; allowed: 1..=7 (FIELD_BODY_POSITION..FIELD_SENSOR_VALID)"
                    )));
                }
            }
        }
        Ok(Self {
            parts,
            body,
            sensor,
            decimation: u64::from(request.decimation.max(1)),
        })
    }

    fn wants(&self, bone: BoneId) -> bool {
        self.parts & (1 << bone.get()) != 0
    }

    /// The frame as this subscriber asked for it.
    pub(crate) fn message(&self, frame: &Frame) -> pb::Frame {
        let parts = if self.body.iter().any(|&b| b) {
            // Sized up front: a filtered iterator would grow the vector by doubling, five
            // reallocations for every message of every subscriber.
            let mut parts = Vec::with_capacity(self.parts.count_ones() as usize);
            parts.extend(BoneId::all().filter(|&b| self.wants(b)).map(|b| {
                let mut part = convert::body_part(b, frame.part(b));
                let [position, posture, velocity] = self.body;
                if !position {
                    part.body_position = None;
                }
                if !posture {
                    part.body_posture = None;
                }
                if !velocity {
                    part.body_velocity = None;
                }
                part
            }));
            parts
        } else {
            Vec::new()
        };
        let modules = if self.sensor.iter().any(|&s| s) {
            let mut modules = Vec::with_capacity(frame.modules.len());
            modules.extend(
                frame
                    .modules
                    .iter()
                    .filter(|m| self.wants(m.bone))
                    .map(|m| {
                        let mut module = convert::module(m);
                        let [posture, acceleration, angular_velocity, valid] = self.sensor;
                        if !posture {
                            module.sensor_posture = None;
                        }
                        if !acceleration {
                            module.sensor_acceleration = None;
                        }
                        if !angular_velocity {
                            module.sensor_angular_velocity = None;
                        }
                        module.sensor_valid &= valid;
                        module
                    }),
            );
            modules
        } else {
            Vec::new()
        };
        pb::Frame {
            avatar_id: frame.avatar.0,
            stamp: Some(convert::stamp(frame)),
            parts,
            modules,
        }
    }
}

/// A subscriber's messages.
pub(crate) type UpdateStream = Pin<Box<dyn Stream<Item = Result<EncodedUpdate, Status>> + Send>>;

/// The stream of one subscriber over `avatars`, ending when `shutdown` turns `true`. Frames are
/// encoded once per subscription for all subscribers alike (`encodings`).
pub(crate) fn stream(
    avatars: &[Arc<AvatarFrames>],
    subscription: Subscription,
    stats: &Arc<StreamStats>,
    encodings: &Encodings,
    mut shutdown: watch::Receiver<bool>,
) -> UpdateStream {
    let mut feeds = StreamMap::new();
    let mut counters = HashMap::new();
    for avatar in avatars {
        let id = avatar.id().0;
        feeds.insert(id, BroadcastStream::new(avatar.subscribe()));
        counters.insert(id, (stats.avatar(id), encodings.get(id)));
    }
    let open = stats.open();
    let mut skipped: HashMap<u32, u64> = HashMap::new();
    let updates = tokio_stream::StreamExt::filter_map(feeds, move |(avatar, item)| {
        // Lives as long as the stream: the subscription counts as open until then.
        let _open = &open;
        let (counters, encoded) = counters.get(&avatar)?;
        match item {
            Ok(frame) if frame.frame_id.0 % subscription.decimation == 0 => {
                counters.sent();
                Some(Ok(EncodedUpdate {
                    frame: encoded.get(&frame, &subscription),
                    skipped: skipped.remove(&avatar).unwrap_or(0),
                }))
            }
            Ok(_) => None,
            Err(BroadcastStreamRecvError::Lagged(n)) => {
                counters.skipped(n);
                *skipped.entry(avatar).or_default() += n;
                None
            }
        }
    });
    let stop = async move {
        // A dropped sender also means the server is going away.
        let _ = shutdown.wait_for(|&stop| stop).await;
    };
    Box::pin(updates.take_until(stop))
}
