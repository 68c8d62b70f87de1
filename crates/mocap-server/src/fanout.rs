//! `SubscribeFrames` with each frame converted and encoded once per distinct subscription, not
//! once per subscriber: many VR clients asking for the same avatar and fields share the bytes.
//!
//! The generated server encodes every `FrameUpdate` itself, so the method is routed here first
//! ([`MocapRouter`]) and answered through a codec that writes a pre-encoded `Frame` (field 1 of
//! `FrameUpdate`, length-delimited) followed by the subscriber's own `skipped` (field 2). The
//! bytes on the wire are those of an ordinary `FrameUpdate`.

use std::convert::Infallible;
use std::sync::{Mutex, PoisonError};
use std::task::{Context, Poll};

use bytes::{BufMut as _, Bytes};
use futures_util::future::BoxFuture;
use mocap_core::Frame;
use mocap_proto::v1::{self as pb, inertial_mocap_server::InertialMocapServer};
use prost::Message as _;
use prost::encoding::{WireType, encode_key, encode_varint};
use tonic::codec::{Codec, DecodeBuf, Decoder, EncodeBuf, Encoder};
use tonic::server::NamedService;
use tonic::{Request, Status};

use crate::MocapService;
use crate::stream_stats::PerAvatar;
use crate::subscribe::Subscription;

/// The full path of the routed method.
const SUBSCRIBE_FRAMES: &str = "/mocap.v1.InertialMocap/SubscribeFrames";
/// Encodings kept per avatar: a few recent frames times the distinct subscriptions on them.
const CACHED_ENCODINGS: usize = 32;

/// One message of a live stream: a frame's encoding, shared, and this subscriber's skip count.
#[derive(Debug, Clone)]
pub(crate) struct EncodedUpdate {
    pub(crate) frame: Bytes,
    pub(crate) skipped: u64,
}

impl EncodedUpdate {
    /// The same message as a `pb::FrameUpdate` (for callers of the service trait itself).
    pub(crate) fn decode(&self) -> Result<pb::FrameUpdate, Status> {
        let frame = pb::Frame::decode(self.frame.clone())
            .map_err(|e| Status::internal(format!("re-reading an encoded frame: {e}")))?;
        Ok(pb::FrameUpdate {
            frame: Some(frame),
            skipped: self.skipped,
        })
    }
}

/// The recent encodings of one avatar's frames, by frame id and subscription.
#[derive(Debug, Default)]
pub(crate) struct AvatarEncodings {
    entries: Mutex<Vec<(u64, Subscription, Bytes)>>,
}

impl AvatarEncodings {
    /// The frame as `subscription` wants it, encoded by the first subscriber that needed it.
    pub(crate) fn get(&self, frame: &Frame, subscription: &Subscription) -> Bytes {
        let id = frame.frame_id.0;
        let mut entries = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((_, _, bytes)) = entries
            .iter()
            .find(|(f, s, _)| *f == id && s == subscription)
        {
            return bytes.clone();
        }
        let bytes = Bytes::from(subscription.message(frame).encode_to_vec());
        if entries.len() == CACHED_ENCODINGS {
            entries.remove(0);
        }
        entries.push((id, *subscription, bytes.clone()));
        bytes
    }
}

/// Every avatar's [`AvatarEncodings`].
pub(crate) type Encodings = PerAvatar<AvatarEncodings>;

/// Writes an [`EncodedUpdate`] as a `FrameUpdate`; reads the request with prost.
#[derive(Debug, Clone, Copy, Default)]
struct UpdateCodec;

impl Codec for UpdateCodec {
    type Encode = EncodedUpdate;
    type Decode = pb::SubscribeFramesRequest;
    type Encoder = Self;
    type Decoder = Self;

    fn encoder(&mut self) -> Self::Encoder {
        *self
    }

    fn decoder(&mut self) -> Self::Decoder {
        *self
    }
}

impl Encoder for UpdateCodec {
    type Item = EncodedUpdate;
    type Error = Status;

    fn encode(&mut self, item: EncodedUpdate, dst: &mut EncodeBuf<'_>) -> Result<(), Status> {
        encode_key(1, WireType::LengthDelimited, dst);
        encode_varint(item.frame.len() as u64, dst);
        dst.put_slice(&item.frame);
        if item.skipped != 0 {
            encode_key(2, WireType::Varint, dst);
            encode_varint(item.skipped, dst);
        }
        Ok(())
    }
}

impl Decoder for UpdateCodec {
    type Item = pb::SubscribeFramesRequest;
    type Error = Status;

    fn decode(&mut self, src: &mut DecodeBuf<'_>) -> Result<Option<Self::Item>, Status> {
        pb::SubscribeFramesRequest::decode(src)
            .map(Some)
            .map_err(|e| Status::invalid_argument(format!("SubscribeFramesRequest: {e}")))
    }
}

/// `SubscribeFrames` as a tonic server-streaming service over [`MocapService`].
#[derive(Debug, Clone)]
struct SubscribeFrames(MocapService);

impl tonic::server::ServerStreamingService<pb::SubscribeFramesRequest> for SubscribeFrames {
    type Response = EncodedUpdate;
    type ResponseStream = crate::subscribe::UpdateStream;
    type Future = BoxFuture<'static, Result<tonic::Response<Self::ResponseStream>, Status>>;

    fn call(&mut self, request: Request<pb::SubscribeFramesRequest>) -> Self::Future {
        let service = self.0.clone();
        Box::pin(async move {
            service
                .open_subscription(request.get_ref())
                .map(tonic::Response::new)
        })
    }
}

/// `mocap.v1.InertialMocap` with `SubscribeFrames` answered from shared encodings and every
/// other method by the generated server.
#[derive(Debug, Clone)]
pub(crate) struct MocapRouter {
    generated: InertialMocapServer<MocapService>,
    service: MocapService,
    max_decoding_bytes: usize,
    max_encoding_bytes: usize,
}

impl MocapRouter {
    pub(crate) fn new(
        service: MocapService,
        max_decoding_bytes: usize,
        max_encoding_bytes: usize,
    ) -> Self {
        Self {
            generated: InertialMocapServer::new(service.clone())
                .max_decoding_message_size(max_decoding_bytes)
                .max_encoding_message_size(max_encoding_bytes),
            service,
            max_decoding_bytes,
            max_encoding_bytes,
        }
    }
}

impl NamedService for MocapRouter {
    const NAME: &'static str = "mocap.v1.InertialMocap";
}

impl<B> tower::Service<http::Request<B>> for MocapRouter
where
    B: http_body::Body<Data = Bytes> + Send + 'static,
    B::Error: Into<Box<dyn std::error::Error + Send + Sync>> + Send + 'static,
{
    type Response = http::Response<tonic::body::Body>;
    type Error = Infallible;
    type Future = BoxFuture<'static, Result<Self::Response, Infallible>>;

    fn poll_ready(&mut self, _cx: &mut Context<'_>) -> Poll<Result<(), Infallible>> {
        Poll::Ready(Ok(()))
    }

    fn call(&mut self, request: http::Request<B>) -> Self::Future {
        if request.uri().path() != SUBSCRIBE_FRAMES {
            return self.generated.call(request);
        }
        let service = SubscribeFrames(self.service.clone());
        let (decode, encode) = (self.max_decoding_bytes, self.max_encoding_bytes);
        Box::pin(async move {
            let mut grpc = tonic::server::Grpc::new(UpdateCodec)
                .apply_max_message_size_config(Some(decode), Some(encode));
            Ok(grpc.server_streaming(service, request).await)
        })
    }
}
