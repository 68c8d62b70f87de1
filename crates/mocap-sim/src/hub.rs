//! A virtual IMU hub: the suit's module signals as wire-protocol frames, and the hub's side of
//! the host commands. No I/O: the caller moves the bytes.

use glam::{Quat, Vec3};
use mocap_core::ModuleSample;
use mocap_wire::{
    Ack, AckResult, BodyPartMap, Content, Decoder, FirmwareVersion, Frame as WireFrame, Heartbeat,
    Hello, HubState, Message, ModuleSample as WireModule, ModuleStatus, RawImu, Sample,
};

use crate::{Motion, NoiseLevel, SensorNoise, VirtualSuit};

/// How the virtual hub behaves.
#[derive(Debug, Clone, PartialEq)]
pub struct HubOptions {
    /// Serial number in HELLO.
    pub hub_id: u32,
    /// Sample rate, Hz.
    pub rate_hz: f32,
    /// Noise added to the raw signals.
    pub noise: NoiseLevel,
    /// Seed of the noise.
    pub seed: u64,
    /// Offer on-board orientation (QUAT) too, as a hub that fuses on chip.
    pub onboard_fusion: bool,
    /// The earth's field in the world frame, µT. The default points north along +Y with a
    /// downward dip, so the world frame is east-north-up.
    pub earth_field_ut: Vec3,
}

impl Default for HubOptions {
    fn default() -> Self {
        Self {
            hub_id: 0x4D43_0001,
            rate_hz: 120.0,
            noise: NoiseLevel::Default,
            seed: 1,
            onboard_fusion: false,
            earth_field_ut: Vec3::new(0.0, 20.0, -44.0),
        }
    }
}

/// A hub over a [`VirtualSuit`]: it reads host commands and writes HELLO, SAMPLE, HEARTBEAT and
/// ACK frames.
#[derive(Debug)]
pub struct VirtualHub<M> {
    suit: VirtualSuit<M>,
    options: HubOptions,
    noise: SensorNoise,
    decoder: Decoder,
    streaming: Option<Content>,
    // Per-tick buffers, kept to spare an allocation per sample.
    truth: Vec<ModuleSample>,
    records: Vec<WireModule>,
}

impl<M: Motion> VirtualHub<M> {
    /// A hub for `suit`, idle until a host sends START. Its modules read means over the hub's
    /// sample period ([`VirtualSuit::with_reading_period`], replacing any period `suit` had).
    #[must_use]
    pub fn new(suit: VirtualSuit<M>, options: HubOptions) -> Self {
        // Each reading is the mean over the hub's sample period, as a MEMS sensor's output is.
        let suit = suit.with_reading_period(1.0 / f64::from(options.rate_hz));
        let modules = suit.layout().len();
        let noise = SensorNoise::new(options.noise, modules, options.rate_hz, options.seed);
        Self {
            suit,
            options,
            noise,
            decoder: Decoder::new(),
            streaming: None,
            truth: Vec::with_capacity(modules),
            records: Vec::with_capacity(modules),
        }
    }

    /// The suit it measures.
    #[must_use]
    pub fn suit(&self) -> &VirtualSuit<M> {
        &self.suit
    }

    /// The content it is streaming, `None` while idle.
    #[must_use]
    pub fn streaming(&self) -> Option<Content> {
        self.streaming
    }

    /// Starts streaming without a host command (for a hub that streams from power-up).
    pub fn start(&mut self, content: Content) {
        self.streaming = Some(content);
    }

    fn capabilities(&self) -> Content {
        if self.options.onboard_fusion {
            Content::from_bits(Content::IMU_MAG.bits() | Content::QUAT.bits())
                .unwrap_or(Content::IMU_MAG)
        } else {
            Content::IMU_MAG
        }
    }

    fn tick_counter(tick: u64) -> u32 {
        // The wire counter is the tick modulo 2^32: it wraps.
        #[allow(clippy::cast_possible_truncation, reason = "wraps by design")]
        let counter = tick as u32;
        counter
    }

    fn timestamp_us(&self, tick: u64) -> u64 {
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "non-negative µs"
        )]
        let us = (tick as f64 * 1e6 / f64::from(self.options.rate_hz)).round() as u64;
        us
    }

    /// Appends the HELLO frame for `tick` to `out`.
    pub fn hello(&self, tick: u64, out: &mut Vec<u8>) -> Result<(), mocap_wire::Error> {
        let parts: Vec<u8> = self.suit.layout().iter().map(|b| b.get()).collect();
        let hello = Hello {
            hub_id: self.options.hub_id,
            firmware: FirmwareVersion {
                major: 1,
                minor: 0,
                patch: 0,
            },
            #[allow(
                clippy::cast_possible_truncation,
                clippy::cast_sign_loss,
                reason = "rates are 1..=2000 Hz"
            )]
            sample_rate_hz: self.options.rate_hz.round() as u16,
            content_caps: self.capabilities(),
            gyro_range_rad_s: 34.9,
            accel_range_g: 16.0,
            mag_range_ut: 4900.0,
            body_parts: BodyPartMap::new(&parts)?,
        };
        let frame = WireFrame {
            counter: Self::tick_counter(tick),
            timestamp_us: self.timestamp_us(tick),
            message: Message::Hello(hello),
        };
        mocap_wire::encode_to_vec(&frame, out).map(drop)
    }

    /// Appends a HEARTBEAT frame for `tick` to `out`.
    pub fn heartbeat(&self, tick: u64, out: &mut Vec<u8>) -> Result<(), mocap_wire::Error> {
        let heartbeat = Heartbeat {
            state: if self.streaming.is_some() {
                HubState::Streaming
            } else {
                HubState::Idle
            },
            modules_online: u8::try_from(self.suit.layout().len()).unwrap_or(u8::MAX),
            rx_errors: 0,
            tx_dropped: 0,
        };
        let frame = WireFrame {
            counter: Self::tick_counter(tick),
            timestamp_us: self.timestamp_us(tick),
            message: Message::Heartbeat(heartbeat),
        };
        mocap_wire::encode_to_vec(&frame, out).map(drop)
    }

    /// Takes bytes from the host; appends the replies (ACK, HELLO) to `out`.
    pub fn on_host_bytes(
        &mut self,
        tick: u64,
        bytes: &[u8],
        out: &mut Vec<u8>,
    ) -> Result<(), mocap_wire::Error> {
        let mut replies: Vec<(u32, u8, AckResult, bool)> = Vec::new();
        let caps = self.capabilities();
        let rate = self.options.rate_hz;
        let mut streaming = self.streaming;
        self.decoder.feed(bytes, |frame| {
            let kind = frame.message.message_type().to_u8();
            let (result, hello) = match frame.message {
                Message::Start { content } if caps.contains(content) => {
                    streaming = Some(content);
                    (AckResult::Ok, false)
                }
                Message::Start { .. } => (AckResult::InvalidArgument, false),
                Message::Stop => {
                    streaming = None;
                    (AckResult::Ok, false)
                }
                Message::SetRate { rate_hz } if (f32::from(rate_hz) - rate).abs() < 0.5 => {
                    (AckResult::Ok, false)
                }
                Message::SetRate { .. } => (AckResult::Unsupported, false),
                Message::RequestHello => (AckResult::Ok, true),
                // Hub → host messages echoed at a hub are not commands.
                _ => return,
            };
            replies.push((frame.counter, kind, result, hello));
        });
        self.streaming = streaming;
        for (command_seq, command, result, hello) in replies {
            let ack = Ack {
                command_seq,
                command,
                result,
            };
            let frame = WireFrame {
                counter: Self::tick_counter(tick),
                timestamp_us: self.timestamp_us(tick),
                message: Message::Ack(ack),
            };
            mocap_wire::encode_to_vec(&frame, out)?;
            if hello {
                self.hello(tick, out)?;
            }
        }
        Ok(())
    }

    /// Appends the SAMPLE frame of `tick` (captured `tick / rate` seconds into the motion) to
    /// `out`, with the content being streamed (IMU + MAG when idle).
    pub fn sample(&mut self, tick: u64, out: &mut Vec<u8>) -> Result<(), mocap_wire::Error> {
        let content = self.streaming.unwrap_or(Content::IMU_MAG);
        let t_s = tick as f64 / f64::from(self.options.rate_hz);
        self.truth.clear();
        self.suit.module_samples(t_s, &mut self.truth);
        self.records.clear();
        for (i, m) in self.truth.iter().enumerate() {
            let q = Quat::from(m.orientation);
            let mut gyro = Vec3::from(m.gyro_rad_s);
            let mut accel = Vec3::from(m.accel_g);
            let mut mag = q.conjugate() * self.options.earth_field_ut;
            self.noise.apply(i, t_s, &mut gyro, &mut accel, &mut mag);
            self.records.push(WireModule {
                status: ModuleStatus::VALID,
                imu: content.contains(Content::IMU).then_some(RawImu {
                    gyro_rad_s: gyro.to_array(),
                    accel_g: accel.to_array(),
                }),
                mag_ut: content.contains(Content::MAG).then_some(mag.to_array()),
                quat_xyzw: content.contains(Content::QUAT).then_some(q.to_array()),
            });
        }
        let sample = Sample::from_modules(content, &self.records)?;
        let frame = WireFrame {
            counter: Self::tick_counter(tick),
            timestamp_us: self.timestamp_us(tick),
            message: Message::Sample(sample),
        };
        mocap_wire::encode_to_vec(&frame, out).map(drop)
    }
}
