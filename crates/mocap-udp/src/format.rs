//! The datagram format of docs/udp-stream.md: frame chunks (kind 0) and the handshake messages
//! (kinds 1..=5). Little-endian throughout; no I/O here.

use std::fmt;

use mocap_core::{AvatarId, BoneId, CaptureTime, Frame, FrameId, Quaternion, Vector3};
use serde::Deserialize;

use crate::{Result, UdpError};

/// The four bytes every datagram starts with.
pub const MAGIC: [u8; 4] = *b"MCUD";
/// The protocol version this build speaks.
pub const VERSION: u8 = 1;
/// Bytes of a frame chunk's header.
pub const FRAME_HEADER_LEN: usize = 36;
/// The default and recommended largest datagram: fits a 1500-byte Ethernet MTU with room for IP,
/// UDP and a tunnel header.
pub const DEFAULT_MAX_DATAGRAM: usize = 1400;
/// The smallest `max_datagram_bytes` allowed: one part of every field must fit.
pub const MIN_MAX_DATAGRAM: usize = 128;
/// The largest UDP payload over IPv4.
pub const MAX_MAX_DATAGRAM: usize = 65_507;

/// Length of a client's request and subscribe messages. Every reply is shorter, so the daemon
/// never sends more bytes than it received from an unproven address.
pub const CLIENT_MESSAGE_LEN: usize = 64;
/// Length of the daemon's cookie reply.
pub const COOKIE_REPLY_LEN: usize = 48;
/// Length of the daemon's acknowledgement.
pub const ACK_LEN: usize = 32;
/// Length of the opaque cookie a client echoes.
pub const COOKIE_LEN: usize = 24;
/// Most bytes of the bearer token a subscribe may carry after its 64 bytes (a `u16` length,
/// then the token).
pub const MAX_SUBSCRIBE_TOKEN_LEN: usize = 256;

/// Which per-part fields a frame datagram carries. In a part record they follow in bit order:
/// position (3 × f32), orientation (4 × f32, x y z w), velocity (3 × f32).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct FieldMask(u8);

impl FieldMask {
    /// `body_position` (4.8), m, world frame.
    pub const POSITION: Self = Self(0x01);
    /// `body_posture` (4.9), unit quaternion part → world.
    pub const ORIENTATION: Self = Self(0x02);
    /// `body_velocity` (4.10), m/s, world frame.
    pub const VELOCITY: Self = Self(0x04);
    /// All three fields.
    pub const ALL: Self = Self(0x07);

    /// A mask from its wire byte: at least one defined bit, no undefined bit.
    pub fn from_bits(bits: u8) -> Result<Self> {
        if bits == 0 || bits & !Self::ALL.0 != 0 {
            return Err(UdpError::BadFieldMask(bits));
        }
        Ok(Self(bits))
    }

    /// The wire byte.
    #[must_use]
    pub const fn bits(self) -> u8 {
        self.0
    }

    /// Whether every field of `other` is in this mask.
    #[must_use]
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// The union of two masks.
    #[must_use]
    pub const fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }

    /// Bytes of one part record.
    #[must_use]
    pub const fn stride(self) -> usize {
        let mut n = 0;
        if self.0 & 0x01 != 0 {
            n += 12;
        }
        if self.0 & 0x02 != 0 {
            n += 16;
        }
        if self.0 & 0x04 != 0 {
            n += 12;
        }
        n
    }
}

impl Default for FieldMask {
    fn default() -> Self {
        Self::ALL
    }
}

impl fmt::Debug for FieldMask {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut names = Vec::new();
        for (bit, name) in [
            (Self::POSITION, "position"),
            (Self::ORIENTATION, "orientation"),
            (Self::VELOCITY, "velocity"),
        ] {
            if self.contains(bit) {
                names.push(name);
            }
        }
        write!(f, "FieldMask({})", names.join("|"))
    }
}

/// A field's name in the config.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Field {
    /// `body_position`.
    Position,
    /// `body_posture`.
    Orientation,
    /// `body_velocity`.
    Velocity,
}

impl Field {
    /// The mask of this one field.
    #[must_use]
    pub const fn mask(self) -> FieldMask {
        match self {
            Self::Position => FieldMask::POSITION,
            Self::Orientation => FieldMask::ORIENTATION,
            Self::Velocity => FieldMask::VELOCITY,
        }
    }
}

/// How a frame of 59 parts is split into datagrams of at most `max_datagram` bytes: as few chunks
/// as fit, of near-equal part counts, in part id order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SplitRule {
    fields: FieldMask,
    parts_per_chunk: usize,
    chunks: usize,
}

impl SplitRule {
    /// The split of a frame with `fields` into datagrams of at most `max_datagram` bytes.
    pub fn new(fields: FieldMask, max_datagram: usize) -> Result<Self> {
        if !(MIN_MAX_DATAGRAM..=MAX_MAX_DATAGRAM).contains(&max_datagram) {
            return Err(UdpError::config(
                "max_datagram_bytes",
                max_datagram,
                format!("allowed: {MIN_MAX_DATAGRAM}..={MAX_MAX_DATAGRAM}"),
            ));
        }
        let fit = (max_datagram - FRAME_HEADER_LEN) / fields.stride();
        let chunks = BoneId::COUNT.div_ceil(fit);
        Ok(Self {
            fields,
            parts_per_chunk: BoneId::COUNT.div_ceil(chunks),
            chunks,
        })
    }

    /// The fields carried.
    #[must_use]
    pub fn fields(&self) -> FieldMask {
        self.fields
    }

    /// Datagrams per frame.
    #[must_use]
    pub fn chunks(&self) -> usize {
        self.chunks
    }

    /// The parts of chunk `index`: `first..end`.
    #[must_use]
    pub fn parts(&self, index: usize) -> std::ops::Range<usize> {
        let first = (index * self.parts_per_chunk).min(BoneId::COUNT);
        first..(first + self.parts_per_chunk).min(BoneId::COUNT)
    }

    /// Bytes of chunk `index`.
    #[must_use]
    pub fn chunk_len(&self, index: usize) -> usize {
        FRAME_HEADER_LEN + self.parts(index).len() * self.fields.stride()
    }

    /// Writes chunk `index` of `frame` into `out` (cleared first), with datagram `sequence`.
    pub fn encode_chunk(&self, frame: &Frame, index: usize, sequence: u32, out: &mut Vec<u8>) {
        let parts = self.parts(index);
        out.clear();
        out.reserve(self.chunk_len(index));
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&[VERSION, Kind::Frame as u8, self.fields.bits(), 0]);
        out.extend_from_slice(&frame.avatar.0.to_le_bytes());
        out.extend_from_slice(&sequence.to_le_bytes());
        out.extend_from_slice(&frame.frame_id.0.to_le_bytes());
        out.extend_from_slice(&frame.capture_time.0.to_le_bytes());
        // Chunk numbers are below 59 and parts_per_chunk ≤ 59 by construction.
        #[allow(clippy::cast_possible_truncation, reason = "all below 59")]
        out.extend_from_slice(&[
            parts.start as u8,
            parts.len() as u8,
            index as u8,
            self.chunks as u8,
        ]);
        let put = |out: &mut Vec<u8>, values: &[f32]| {
            for v in values {
                out.extend_from_slice(&v.to_le_bytes());
            }
        };
        for part in &frame.parts[parts] {
            if self.fields.contains(FieldMask::POSITION) {
                let p = part.position_m;
                put(out, &[p.x, p.y, p.z]);
            }
            if self.fields.contains(FieldMask::ORIENTATION) {
                let q = part.orientation;
                put(out, &[q.x, q.y, q.z, q.w]);
            }
            if self.fields.contains(FieldMask::VELOCITY) {
                let v = part.velocity_m_s;
                put(out, &[v.x, v.y, v.z]);
            }
        }
    }

    /// Every chunk of `frame`, sequence numbers from `first_sequence` on.
    #[must_use]
    pub fn encode(&self, frame: &Frame, first_sequence: u32) -> Vec<Vec<u8>> {
        (0..self.chunks)
            .map(|i| {
                let mut out = Vec::new();
                #[allow(clippy::cast_possible_truncation, reason = "chunks < 59")]
                self.encode_chunk(frame, i, first_sequence.wrapping_add(i as u32), &mut out);
                out
            })
            .collect()
    }
}

/// Message kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    /// A frame chunk, daemon → client.
    Frame = 0,
    /// A stream request, client → daemon.
    Request = 1,
    /// The cookie reply, daemon → client.
    Cookie = 2,
    /// Subscribe (or renew) with the cookie, client → daemon.
    Subscribe = 3,
    /// Acknowledgement of subscribe or unsubscribe, daemon → client.
    Ack = 4,
    /// End the lease, with a cookie, client → daemon.
    Unsubscribe = 5,
}

/// One part of a decoded frame chunk; a field is `None` when the chunk does not carry it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecodedPart {
    /// The part.
    pub bone: BoneId,
    /// Position, m.
    pub position_m: Option<Vector3>,
    /// Orientation.
    pub orientation: Option<Quaternion>,
    /// Velocity, m/s.
    pub velocity_m_s: Option<Vector3>,
}

/// A decoded frame chunk.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameChunk {
    /// The avatar.
    pub avatar: AvatarId,
    /// Datagram sequence number of this destination (wraps).
    pub sequence: u32,
    /// The frame.
    pub frame_id: FrameId,
    /// Capture time, µs since the Unix epoch.
    pub capture_time: CaptureTime,
    /// Fields carried.
    pub fields: FieldMask,
    /// This chunk's index.
    pub chunk_index: u8,
    /// Chunks of this frame.
    pub chunk_count: u8,
    /// The parts, in id order.
    pub parts: Vec<DecodedPart>,
}

/// What a client asks for: the avatar, its fields, a decimation and a lease length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamParams {
    /// The avatar.
    pub avatar: AvatarId,
    /// Fields per part.
    pub fields: FieldMask,
    /// Every n-th frame by frame id (0 and 1: every frame).
    pub decimation: u16,
    /// Lease seconds asked for (0: the daemon's default); in an ack, the seconds granted.
    pub lease_s: u16,
    /// A client-chosen value echoed in every reply, to match replies with requests.
    pub nonce: u64,
}

/// Status of an acknowledgement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum AckStatus {
    /// The stream runs (or ended, for an unsubscribe) as the ack says.
    Granted = 0,
    /// The store has no such avatar.
    UnknownAvatar = 1,
    /// The lease table is full.
    Full = 2,
}

/// A decoded datagram.
#[derive(Debug, Clone, PartialEq)]
pub enum Packet {
    /// A frame chunk.
    Frame(FrameChunk),
    /// A stream request.
    Request(StreamParams),
    /// The cookie reply to a request.
    Cookie(StreamParams, [u8; COOKIE_LEN]),
    /// Subscribe or renew.
    Subscribe(StreamParams, [u8; COOKIE_LEN]),
    /// Acknowledgement.
    Ack(StreamParams, AckStatus),
    /// End a lease.
    Unsubscribe(StreamParams, [u8; COOKIE_LEN]),
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    let mut a = [0; 2];
    a.copy_from_slice(&b[at..at + 2]);
    u16::from_le_bytes(a)
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut a = [0; 4];
    a.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(a)
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut a = [0; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_bits(u32_at(b, at))
}

/// Decodes one datagram. Never panics: every length is checked before it is read.
pub fn decode(datagram: &[u8]) -> Result<Packet> {
    if datagram.len() < 8 {
        return Err(UdpError::Truncated {
            len: datagram.len(),
            needed: 8,
        });
    }
    if datagram[..4] != MAGIC {
        return Err(UdpError::BadMagic);
    }
    if datagram[4] != VERSION {
        return Err(UdpError::UnsupportedVersion(datagram[4]));
    }
    let kind = datagram[5];
    let expect = |expected: usize| {
        if datagram.len() == expected {
            Ok(())
        } else {
            Err(UdpError::BadLength {
                kind,
                len: datagram.len(),
                expected,
            })
        }
    };
    let params = |b: &[u8]| -> Result<StreamParams> {
        Ok(StreamParams {
            fields: FieldMask::from_bits(b[6])?,
            avatar: AvatarId(u32_at(b, 8)),
            decimation: u16_at(b, 12),
            lease_s: u16_at(b, 14),
            nonce: u64_at(b, 16),
        })
    };
    let cookie = |b: &[u8]| {
        let mut c = [0; COOKIE_LEN];
        c.copy_from_slice(&b[24..24 + COOKIE_LEN]);
        c
    };
    match kind {
        0 => decode_frame(datagram).map(Packet::Frame),
        1 => {
            expect(CLIENT_MESSAGE_LEN)?;
            Ok(Packet::Request(params(datagram)?))
        }
        2 => {
            expect(COOKIE_REPLY_LEN)?;
            Ok(Packet::Cookie(params(datagram)?, cookie(datagram)))
        }
        3 => {
            // 64 bytes, or 64 followed by a length-prefixed token.
            if datagram.len() != CLIENT_MESSAGE_LEN {
                expect(subscribe_len(datagram))?;
            }
            Ok(Packet::Subscribe(params(datagram)?, cookie(datagram)))
        }
        4 => {
            expect(ACK_LEN)?;
            let status = match datagram[7] {
                0 => AckStatus::Granted,
                1 => AckStatus::UnknownAvatar,
                _ => AckStatus::Full,
            };
            Ok(Packet::Ack(params(datagram)?, status))
        }
        5 => {
            expect(CLIENT_MESSAGE_LEN)?;
            Ok(Packet::Unsubscribe(params(datagram)?, cookie(datagram)))
        }
        other => Err(UdpError::UnknownKind(other)),
    }
}

fn decode_frame(b: &[u8]) -> Result<FrameChunk> {
    if b.len() < FRAME_HEADER_LEN {
        return Err(UdpError::Truncated {
            len: b.len(),
            needed: FRAME_HEADER_LEN,
        });
    }
    let fields = FieldMask::from_bits(b[6])?;
    let (first, count, index, chunks) = (b[32], b[33], b[34], b[35]);
    let end = u16::from(first) + u16::from(count);
    if end as usize > BoneId::COUNT || count == 0 || index >= chunks {
        return Err(UdpError::BadPartRange {
            first,
            end,
            index,
            count: chunks,
        });
    }
    let stride = fields.stride();
    let needed = FRAME_HEADER_LEN + usize::from(count) * stride;
    if b.len() < needed {
        return Err(UdpError::Truncated {
            len: b.len(),
            needed,
        });
    }
    let mut parts = Vec::with_capacity(usize::from(count));
    let mut at = FRAME_HEADER_LEN;
    for bone in BoneId::all()
        .skip(usize::from(first))
        .take(usize::from(count))
    {
        let mut take = |n: usize| {
            let start = at;
            at += n * 4;
            start
        };
        let position_m = fields.contains(FieldMask::POSITION).then(|| {
            let o = take(3);
            Vector3::new(f32_at(b, o), f32_at(b, o + 4), f32_at(b, o + 8))
        });
        let orientation = fields.contains(FieldMask::ORIENTATION).then(|| {
            let o = take(4);
            Quaternion::new(
                f32_at(b, o),
                f32_at(b, o + 4),
                f32_at(b, o + 8),
                f32_at(b, o + 12),
            )
        });
        let velocity_m_s = fields.contains(FieldMask::VELOCITY).then(|| {
            let o = take(3);
            Vector3::new(f32_at(b, o), f32_at(b, o + 4), f32_at(b, o + 8))
        });
        parts.push(DecodedPart {
            bone,
            position_m,
            orientation,
            velocity_m_s,
        });
    }
    Ok(FrameChunk {
        avatar: AvatarId(u32_at(b, 8)),
        sequence: u32_at(b, 12),
        frame_id: FrameId(u64_at(b, 16)),
        capture_time: CaptureTime(u64_at(b, 24)),
        fields,
        chunk_index: index,
        chunk_count: chunks,
        parts,
    })
}

fn put_params(out: &mut Vec<u8>, kind: Kind, status: u8, p: &StreamParams) {
    out.clear();
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&[VERSION, kind as u8, p.fields.bits(), status]);
    out.extend_from_slice(&p.avatar.0.to_le_bytes());
    out.extend_from_slice(&p.decimation.to_le_bytes());
    out.extend_from_slice(&p.lease_s.to_le_bytes());
    out.extend_from_slice(&p.nonce.to_le_bytes());
}

/// A client's stream request (64 bytes, zero padded).
#[must_use]
pub fn encode_request(params: &StreamParams) -> Vec<u8> {
    let mut out = Vec::with_capacity(CLIENT_MESSAGE_LEN);
    put_params(&mut out, Kind::Request, 0, params);
    out.resize(CLIENT_MESSAGE_LEN, 0);
    out
}

/// The daemon's cookie reply (48 bytes).
#[must_use]
pub fn encode_cookie(params: &StreamParams, cookie: &[u8; COOKIE_LEN]) -> Vec<u8> {
    let mut out = Vec::with_capacity(COOKIE_REPLY_LEN);
    put_params(&mut out, Kind::Cookie, 0, params);
    out.extend_from_slice(cookie);
    out
}

/// A client's subscribe (or renewal) echoing the cookie (64 bytes, zero padded).
#[must_use]
pub fn encode_subscribe(params: &StreamParams, cookie: &[u8; COOKIE_LEN]) -> Vec<u8> {
    let mut out = Vec::with_capacity(CLIENT_MESSAGE_LEN);
    put_params(&mut out, Kind::Subscribe, 0, params);
    out.extend_from_slice(cookie);
    out.resize(CLIENT_MESSAGE_LEN, 0);
    out
}

/// A subscribe like [`encode_subscribe`] followed by a bearer token: `u16` length (LE), then
/// the token's bytes. The daemon needs a control token when it is configured with tokens.
/// Tokens longer than [`MAX_SUBSCRIBE_TOKEN_LEN`] are refused.
pub fn encode_subscribe_with_token(
    params: &StreamParams,
    cookie: &[u8; COOKIE_LEN],
    token: &[u8],
) -> Result<Vec<u8>> {
    if token.is_empty() || token.len() > MAX_SUBSCRIBE_TOKEN_LEN {
        return Err(UdpError::Config {
            key: "subscribe token".to_owned(),
            value: format!("{} bytes", token.len()),
            allowed: format!("1..={MAX_SUBSCRIBE_TOKEN_LEN} bytes"),
        });
    }
    let mut out = encode_subscribe(params, cookie);
    #[allow(
        clippy::cast_possible_truncation,
        reason = "at most MAX_SUBSCRIBE_TOKEN_LEN"
    )]
    out.extend_from_slice(&(token.len() as u16).to_le_bytes());
    out.extend_from_slice(token);
    Ok(out)
}

/// The length a subscribe with a token trailer must have, from its length field; 0 when the
/// field is missing or out of range (so it never matches).
fn subscribe_len(datagram: &[u8]) -> usize {
    if datagram.len() < CLIENT_MESSAGE_LEN + 2 {
        return CLIENT_MESSAGE_LEN;
    }
    let token_len = usize::from(u16_at(datagram, CLIENT_MESSAGE_LEN));
    if token_len == 0 || token_len > MAX_SUBSCRIBE_TOKEN_LEN {
        return CLIENT_MESSAGE_LEN;
    }
    CLIENT_MESSAGE_LEN + 2 + token_len
}

/// The token a subscribe datagram carries after its 64 bytes, if any. Only meaningful for a
/// datagram that [`decode`]s to [`Packet::Subscribe`].
#[must_use]
pub fn subscribe_token(datagram: &[u8]) -> Option<&[u8]> {
    let len = subscribe_len(datagram);
    (len > CLIENT_MESSAGE_LEN && datagram.len() == len).then(|| &datagram[CLIENT_MESSAGE_LEN + 2..])
}

/// A client's unsubscribe with a valid cookie (64 bytes, zero padded).
#[must_use]
pub fn encode_unsubscribe(params: &StreamParams, cookie: &[u8; COOKIE_LEN]) -> Vec<u8> {
    let mut out = encode_subscribe(params, cookie);
    out[5] = Kind::Unsubscribe as u8;
    out
}

/// The daemon's acknowledgement (32 bytes); `params.lease_s` is the lease granted.
#[must_use]
pub fn encode_ack(params: &StreamParams, status: AckStatus) -> Vec<u8> {
    let mut out = Vec::with_capacity(ACK_LEN);
    put_params(&mut out, Kind::Ack, status as u8, params);
    out.resize(ACK_LEN, 0);
    out
}
