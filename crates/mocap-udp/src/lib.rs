//! The UDP outputs of mocapd: a compact binary datagram stream of body-part states, and VMC
//! protocol output (OSC over UDP) for off-the-shelf VR and avatar applications. Both read an
//! avatar's live feed from the store and never hold the pipeline up: a send is tried once and a
//! full socket drops the datagram.
//!
//! - Datagram format (docs/udp-stream.md): [`SplitRule`] encodes a frame into chunks of at most
//!   `max_datagram_bytes`; [`decode`] reads any datagram of the protocol into a [`Packet`]; the
//!   handshake messages are built with [`encode_request`], [`encode_subscribe`],
//!   [`encode_subscribe_with_token`], [`encode_unsubscribe`] (clients) and [`encode_cookie`],
//!   [`encode_ack`] (daemon); [`subscribe_token`] reads a subscribe's token.
//! - The stream: [`UdpStream::start`] with a [`UdpConfig`] (destinations: [`DestinationConfig`];
//!   allow list: [`Cidr`]); [`UdpStream::start_with_tokens`] also requires a control token in
//!   every run-time subscribe; counters in [`UdpStats`].
//! - VMC (docs/vmc.md): [`VmcSender::start`] with [`VmcConfig`]s; [`VmcEncoder`] builds the
//!   bundles; [`VMC_BONES`] maps the 59 parts to Unity `HumanBodyBones`; [`to_unity_position`],
//!   [`to_unity_rotation`] and [`t_pose_to_rest`] are the frame conversions; counters in
//!   [`VmcStats`].
//!
//! Every datagram carries the frame id and capture time of its frame (docs/streaming.md).

mod cidr;
mod config;
mod cookie;
mod error;
mod format;
mod rate;
mod socket;
mod stats;
mod stream;
mod vmc;

pub use cidr::Cidr;
pub use config::{DestinationConfig, UdpConfig, VMC_DEFAULT_PORT, VmcConfig};
pub use error::{Result, UdpError};
pub use format::{
    ACK_LEN, AckStatus, CLIENT_MESSAGE_LEN, COOKIE_LEN, COOKIE_REPLY_LEN, DEFAULT_MAX_DATAGRAM,
    DecodedPart, FRAME_HEADER_LEN, Field, FieldMask, FrameChunk, Kind, MAGIC, MAX_MAX_DATAGRAM,
    MAX_SUBSCRIBE_TOKEN_LEN, MIN_MAX_DATAGRAM, Packet, SplitRule, StreamParams, VERSION, decode,
    encode_ack, encode_cookie, encode_request, encode_subscribe, encode_subscribe_with_token,
    encode_unsubscribe, subscribe_token,
};
pub use stats::{DestinationStats, HandshakeStats, SendStats, UdpStats, VmcStats};
pub use stream::UdpStream;
pub use vmc::{
    MOCAPD_FRAME, UnityPose, VMC_BODY_BONE_COUNT, VMC_BONE, VMC_BONES, VMC_OK, VMC_ROOT, VMC_TIME,
    VmcBone, VmcEncoder, VmcSender, t_pose_to_rest, to_unity_position, to_unity_rotation,
    unity_pose,
};
