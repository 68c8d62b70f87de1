//! Fits the trunk model ([`TrunkConfig`]) to BVH clips: for every frame of every clip, the turn
//! from the hips to the chest (Spine2) and from the chest to the head, as rotation vectors in the
//! lower part's frame, against Spine's and Spine1's (Neck's and Neck1's) own turn from the same
//! part. Each axis's share is the least-squares slope through the origin over all frames pooled.
//! Prints the shares in the daemon's TOML form, and the residual (RMS, °) of the fit, of the
//! shares in use and of even shares.
//!
//! ```text
//! cargo run --release -p mocap-solver --example trunk_fit -- --clips ../shared/data/motion/*.bvh
//!     [--units auto|m|cm|mm|in|cmu|M_PER_UNIT]
//! ```
//! Exits 2 when a clip is missing or unreadable, or the clips hold no turn to fit.

use std::path::PathBuf;
use std::process::ExitCode;

use glam::{DQuat, DVec3};
use mocap_core::BoneId;
use mocap_sim::{BvhMotion, BvhOptions, BvhUnits, Motion as _};
use mocap_solver::TrunkConfig;

/// A chain's lower sensored part, the two parts in between, and the upper sensored part.
const CHAINS: [(&str, [BoneId; 3]); 2] = [
    ("spine", [BoneId::SPINE, BoneId::SPINE1, BoneId::SPINE2]),
    ("neck", [BoneId::NECK, BoneId::NECK1, BoneId::HEAD]),
];

/// One frame of one chain: the upper end's turn and the two parts' turns from the lower end.
type Sample = [DVec3; 3];

/// The rotation vector of `q`, the short way round.
fn rotation_vector(q: DQuat) -> DVec3 {
    if q.w < 0.0 { -q } else { q }.to_scaled_axis()
}

fn parse_args() -> Result<(Vec<PathBuf>, BvhUnits), String> {
    let mut clips = Vec::new();
    let mut units = BvhUnits::Auto;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--clips" => {}
            "--units" => {
                units = args
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or("--units needs auto, m, cm, mm, in, cmu or metres per unit")?;
            }
            "-h" | "--help" => {
                return Err(
                    "usage: trunk_fit --clips CLIP.bvh... [--units auto|m|cm|mm|in|cmu|M_PER_UNIT]"
                        .into(),
                );
            }
            _ if a.starts_with("--") => return Err(format!("unknown option {a}")),
            _ => clips.push(PathBuf::from(a)),
        }
    }
    if clips.is_empty() {
        return Err("no clips given (--clips CLIP.bvh...)".into());
    }
    Ok((clips, units))
}

/// Every frame's samples of both chains, from the clip's first frame on.
fn samples(motion: &BvhMotion) -> [Vec<Sample>; 2] {
    let mut out = [Vec::new(), Vec::new()];
    for k in 0..motion.frame_count() {
        #[allow(clippy::cast_precision_loss, reason = "a frame index")]
        let t_s = motion.clip_start_s() + k as f64 * motion.frame_time_s();
        let local = motion.pose(t_s).local_rotations;
        for (chain, (_, parts)) in out.iter_mut().zip(CHAINS) {
            let mut from_base = DQuat::IDENTITY;
            let turns = parts.map(|b| {
                from_base *= local[b.index()];
                rotation_vector(from_base)
            });
            chain.push([turns[2], turns[0], turns[1]]);
        }
    }
    out
}

/// Per axis, the slope through the origin of each part's turn against the upper end's.
fn fit(samples: &[Sample]) -> Option<[[f64; 3]; 2]> {
    let mut shares = [[0.0; 3]; 2];
    for axis in 0..3 {
        let xx: f64 = samples.iter().map(|s| s[0][axis] * s[0][axis]).sum();
        if xx <= 0.0 {
            return None;
        }
        for (part, share) in shares.iter_mut().enumerate() {
            let xy: f64 = samples.iter().map(|s| s[0][axis] * s[1 + part][axis]).sum();
            share[axis] = xy / xx;
        }
    }
    Some(shares)
}

/// RMS over frames of each part's rotation-vector residual under `shares`, °.
#[allow(clippy::cast_precision_loss, reason = "a frame count")]
fn residual_deg(samples: &[Sample], shares: [[f64; 3]; 2]) -> [f64; 2] {
    [0, 1].map(|part| {
        let share = DVec3::from(shares[part]);
        let sum: f64 = samples
            .iter()
            .map(|s| (s[1 + part] - share * s[0]).length_squared())
            .sum();
        (sum / samples.len().max(1) as f64).sqrt().to_degrees()
    })
}

fn widen(shares: [[f32; 3]; 2]) -> [[f64; 3]; 2] {
    shares.map(|s| s.map(f64::from))
}

fn main() -> ExitCode {
    let (clips, units) = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let mut pooled = [Vec::new(), Vec::new()];
    for path in &clips {
        let options = BvhOptions {
            units,
            ..BvhOptions::default()
        };
        let motion = match BvhMotion::from_file(path, None, options) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("{}: {e}", path.display());
                return ExitCode::from(2);
            }
        };
        for (all, clip) in pooled.iter_mut().zip(samples(&motion)) {
            all.extend(clip);
        }
    }
    let in_use = TrunkConfig::default();
    println!(
        "{} frames of {} clips. Shares per axis (x forward, y left, z up):",
        pooled[0].len(),
        clips.len()
    );
    println!("[avatar.trunk]");
    let even = TrunkConfig::even();
    for ((name, parts), (samples, (current, even))) in CHAINS.iter().zip(
        pooled
            .iter()
            .zip([(in_use.spine, even.spine), (in_use.neck, even.neck)]),
    ) {
        let Some(shares) = fit(samples) else {
            eprintln!("the clips hold no {name} turn on some axis to fit");
            return ExitCode::from(2);
        };
        println!(
            "{name} = [[{:.2}, {:.2}, {:.2}], [{:.2}, {:.2}, {:.2}]]",
            shares[0][0], shares[0][1], shares[0][2], shares[1][0], shares[1][1], shares[1][2]
        );
        for (label, s) in [
            ("fit", shares),
            ("in use", widen(current)),
            ("even", widen(even)),
        ] {
            let r = residual_deg(samples, s);
            println!(
                "#   {label:6} residual RMS: {} {:.2}°, {} {:.2}°",
                parts[0].name(),
                r[0],
                parts[1].name(),
                r[1]
            );
        }
    }
    ExitCode::SUCCESS
}
