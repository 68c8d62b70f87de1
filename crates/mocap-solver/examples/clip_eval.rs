//! Accuracy of the skeleton solver on BVH clips: each clip drives the virtual suit (seeded
//! random module mountings, the default 17-module layout, perfect fusion: the suit's own module
//! orientations), the solver calibrates itself during the hold, and its output is scored against
//! the clip's forward kinematics from the clip's first frame on.
//!
//! ```text
//! cargo run --release -p mocap-solver --example clip_eval -- --clips ../shared/data/motion/*.bvh
//!     [--seed N] [--noise none|low|default|high] [--units auto|m|cm|mm|in|cmu|M_PER_UNIT]
//!     [--inertial-tolerance M_S2] [--planted-tolerance M_S2] [--pivot-accel-tolerance M_S2]
//!     [--pivot-turn RAD_S] [--smoothing HZ] [--trunk even|SHARES]
//! ```
//! `--units` is the clips' length unit (default: told from each skeleton's size).
//! `--inertial-tolerance` sets `ContactConfig::inertial_tolerance_m_s2` (default 4),
//! `--planted-tolerance` `ContactConfig::planted_tolerance_m_s2` (default 48),
//! `--pivot-accel-tolerance` `ContactConfig::pivot_accel_tolerance_m_s2` (default 2) and
//! `--pivot-turn` `ContactConfig::pivot_turn_rad_s` (default 1); 0 turns any of them off.
//! `--smoothing` is the cutoff of the low-pass filter on the motion the suit's modules sense
//! (`BvhOptions::smoothing_hz`, default 20 Hz; 0: none); with it the modules' orientations,
//! and so the solved ones, differ from the clip's by the jitter it leaves out.
//! Exits 2 when a clip is missing or unreadable.

use std::path::PathBuf;
use std::process::ExitCode;

use glam::{Quat, Vec3};
use mocap_core::{
    AvatarId, BodyPartState, BoneId, CaptureTime, DEFAULT_MODULE_LAYOUT, FrameId, Vector3,
};
use mocap_sim::{
    BvhMotion, BvhOptions, BvhUnits, ContactCriteria, MotionScore, NoiseLevel, Scorer, SensorNoise,
    VirtualSuit,
};
use mocap_solver::{ContactConfig, Solver, SolverConfig, TrunkConfig};

struct Args {
    clips: Vec<PathBuf>,
    seed: u64,
    noise: NoiseLevel,
    units: BvhUnits,
    inertial_tolerance_m_s2: f32,
    planted_tolerance_m_s2: f32,
    pivot_accel_tolerance_m_s2: f32,
    pivot_turn_rad_s: f32,
    smoothing_hz: f64,
    trunk: TrunkConfig,
}

/// `even`, or twelve shares: Spine, Spine1, Neck, Neck1, each x, y, z.
fn trunk(value: Option<String>) -> Result<TrunkConfig, String> {
    const USAGE: &str = "--trunk needs `even` or twelve comma-separated shares in -2..=2 \
                         (TrunkConfig::MAX_SHARE)";
    let value = value.ok_or(USAGE)?;
    if value == "even" {
        return Ok(TrunkConfig::even());
    }
    let shares: Vec<f32> = value
        .split(',')
        .map(|t| t.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| USAGE)?;
    let v = <[f32; 12]>::try_from(shares).map_err(|_| USAGE)?;
    let trunk = TrunkConfig {
        spine: [[v[0], v[1], v[2]], [v[3], v[4], v[5]]],
        neck: [[v[6], v[7], v[8]], [v[9], v[10], v[11]]],
    };
    match trunk.out_of_range() {
        Some(_) => Err(USAGE.into()),
        None => Ok(trunk),
    }
}

/// The value after a setting's flag: `unit` in 0..=`max` (0 turns the setting off).
fn setting(flag: &str, value: Option<String>, max: f32, unit: &str) -> Result<f32, String> {
    value
        .and_then(|s| s.parse().ok())
        .filter(|t: &f32| (0.0..=max).contains(t))
        .ok_or_else(|| format!("{flag} needs {unit} in 0..={max} (0: off)"))
}

fn parse_args() -> Result<Args, String> {
    let mut clips = Vec::new();
    let mut seed = 1;
    let mut noise = NoiseLevel::None;
    let mut units = BvhUnits::Auto;
    let mut inertial_tolerance_m_s2 = ContactConfig::default().inertial_tolerance_m_s2;
    let mut planted_tolerance_m_s2 = ContactConfig::default().planted_tolerance_m_s2;
    let mut pivot_accel_tolerance_m_s2 = ContactConfig::default().pivot_accel_tolerance_m_s2;
    let mut pivot_turn_rad_s = ContactConfig::default().pivot_turn_rad_s;
    let mut smoothing_hz = mocap_sim::DEFAULT_SMOOTHING_HZ;
    let mut trunk_config = TrunkConfig::default();
    let mut args = std::env::args().skip(1);
    let mut in_clips = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--clips" => in_clips = true,
            "--seed" => {
                in_clips = false;
                seed = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or("--seed needs a whole number")?;
            }
            "--noise" => {
                in_clips = false;
                noise = match args.next().as_deref() {
                    Some("none") => NoiseLevel::None,
                    Some("low") => NoiseLevel::Low,
                    Some("default") => NoiseLevel::Default,
                    Some("high") => NoiseLevel::High,
                    other => return Err(format!("--noise {other:?}: none, low, default or high")),
                };
            }
            "--units" => {
                in_clips = false;
                let v = args.next().unwrap_or_default();
                units = v.parse().map_err(|e| format!("--units: {e}"))?;
            }
            "--inertial-tolerance" => {
                in_clips = false;
                inertial_tolerance_m_s2 = setting(&a, args.next(), 100.0, "m/s²")?;
            }
            "--planted-tolerance" => {
                in_clips = false;
                planted_tolerance_m_s2 = setting(&a, args.next(), 1000.0, "m/s²")?;
            }
            "--pivot-accel-tolerance" => {
                in_clips = false;
                pivot_accel_tolerance_m_s2 = setting(&a, args.next(), 100.0, "m/s²")?;
            }
            "--pivot-turn" => {
                in_clips = false;
                pivot_turn_rad_s = setting(&a, args.next(), 50.0, "rad/s")?;
            }
            "--smoothing" => {
                in_clips = false;
                smoothing_hz = f64::from(setting(&a, args.next(), 1000.0, "Hz")?);
            }
            "--trunk" => {
                in_clips = false;
                trunk_config = trunk(args.next())?;
            }
            _ if in_clips => clips.push(PathBuf::from(a)),
            other => return Err(format!("unexpected argument {other:?}")),
        }
    }
    if clips.is_empty() {
        return Err(
            "usage: clip_eval --clips CLIP.bvh... [--seed N] [--noise LEVEL] \
             [--inertial-tolerance M_S2] [--planted-tolerance M_S2] \
             [--pivot-accel-tolerance M_S2] [--pivot-turn RAD_S] [--smoothing HZ] \
             [--trunk even|SHARES]"
                .into(),
        );
    }
    Ok(Args {
        clips,
        seed,
        noise,
        units,
        inertial_tolerance_m_s2,
        planted_tolerance_m_s2,
        pivot_accel_tolerance_m_s2,
        pivot_turn_rad_s,
        smoothing_hz,
        trunk: trunk_config,
    })
}

/// splitmix64: a small seeded generator for repeatable mountings.
struct Rng(u64);

impl Rng {
    fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }

    /// A rotation uniformly distributed over SO(3) (Shoemake's subgroup algorithm).
    fn rotation(&mut self) -> Quat {
        let (u1, u2, u3) = (self.next_f32(), self.next_f32(), self.next_f32());
        let tau = std::f32::consts::TAU;
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        Quat::from_xyzw(
            a * (tau * u2).sin(),
            a * (tau * u2).cos(),
            b * (tau * u3).sin(),
            b * (tau * u3).cos(),
        )
        .normalize()
    }
}

fn v(x: Vector3) -> Vec3 {
    Vec3::from(x)
}

fn evaluate(path: &PathBuf, args: &Args) -> Result<MotionScore, String> {
    let (seed, noise_level) = (args.seed, args.noise);
    let motion = BvhMotion::from_file(
        path,
        None,
        BvhOptions {
            units: args.units,
            smoothing_hz: args.smoothing_hz,
            ..BvhOptions::default()
        },
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    let dims = motion.dimensions().clone();
    let layout = DEFAULT_MODULE_LAYOUT.to_vec();
    let mut rng = Rng(seed);
    let mountings: Vec<Quat> = layout.iter().map(|_| rng.rotation()).collect();
    let rate_hz = 1.0 / motion.frame_time_s();
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "the hold is a few seconds of frames"
    )]
    let first_clip_frame = (motion.clip_start_s() * rate_hz).round() as u64;
    let total = first_clip_frame + motion.frame_count() as u64;
    let suit = VirtualSuit::new(motion, dims.clone(), layout.clone(), &mountings)
        .with_reading_period(1.0 / rate_hz);
    #[allow(
        clippy::cast_possible_truncation,
        reason = "clip rates are tens to hundreds of hertz"
    )]
    let rate_f32 = rate_hz as f32;
    let mut solver = Solver::new(
        dims,
        &layout,
        rate_f32,
        // The foot's sole points come with the clip's dimensions.
        SolverConfig {
            contact: ContactConfig {
                inertial_tolerance_m_s2: args.inertial_tolerance_m_s2,
                planted_tolerance_m_s2: args.planted_tolerance_m_s2,
                pivot_accel_tolerance_m_s2: args.pivot_accel_tolerance_m_s2,
                pivot_turn_rad_s: args.pivot_turn_rad_s,
                ..ContactConfig::default()
            },
            trunk: args.trunk,
            ..SolverConfig::default()
        },
    )
    .map_err(|e| e.to_string())?;
    let mut noise = SensorNoise::new(noise_level, layout.len(), rate_f32, seed);
    let mut out = [BodyPartState::default(); BoneId::COUNT];
    let mut scorer = Scorer::new(&layout, rate_f32, ContactCriteria::default());
    for k in 0..total {
        let t_s = k as f64 / rate_hz;
        let mut frame = suit.sample(AvatarId(0), FrameId(k), CaptureTime(0), t_s);
        for (i, m) in frame.modules.iter_mut().enumerate() {
            let (mut g, mut a, mut mag) = (v(m.gyro_rad_s), v(m.accel_g), Vec3::ZERO);
            noise.apply(i, t_s, &mut g, &mut a, &mut mag);
            m.gyro_rad_s = g.into();
            m.accel_g = a.into();
        }
        let state = solver
            .solve(&frame.modules, &mut out)
            .map_err(|e| e.to_string())?;
        if k < first_clip_frame {
            continue;
        }
        if !state.is_calibrated() {
            return Err(format!(
                "{}: not calibrated by the end of the hold ({state:?})",
                path.display()
            ));
        }
        scorer.add(&frame.parts, Some(&out));
    }
    Ok(scorer.finish())
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("clip_eval: {e}");
            return ExitCode::from(2);
        }
    };
    for clip in &args.clips {
        if !clip.is_file() {
            eprintln!(
                "clip_eval: clip {} does not exist: pass BVH clips by path (the CMU clips live in \
                 ../shared/data/motion/ where that data is present)",
                clip.display()
            );
            return ExitCode::from(2);
        }
    }
    println!("{}", MotionScore::TABLE_HEADER);
    for clip in &args.clips {
        match evaluate(clip, &args) {
            Ok(s) => {
                let name = clip.file_name().map_or_else(
                    || clip.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                );
                println!("{}", s.table_row(&name));
                eprintln!(
                    "{name}: the clip's own ankle moves {:.1} mm (mean) during the same contacts; \
                     largest slide (foot, first clip frame, frames): {:?}",
                    s.truth_slide_mean_mm, s.slide_max_at
                );
                let target = MotionScore::SLIDE_TARGET_MM;
                for line in s.contacts_over(target) {
                    eprintln!("{name}: over {target} mm: {line}");
                }
            }
            Err(e) => {
                eprintln!("clip_eval: {e}");
                return ExitCode::from(2);
            }
        }
    }
    ExitCode::SUCCESS
}
