//! A hub's status flags in the pipeline: a saturated accelerometer or a stale reading is left out
//! of the fusion's inclination correction (the module keeps turning on its gyroscope), and the
//! daemon counts the flagged readings per avatar.

use glam::Quat;
use mocap_core::{AvatarId, CaptureTime, DEFAULT_MODULE_LAYOUT, FrameId};
use mocap_fusion::{FilterKind, FusionConfig};
use mocap_ingest::HubSample;
use mocap_solver::SolverConfig;
use mocap_store::{AvatarSpec, Store};
use mocap_wire::{Content, ModuleSample, ModuleStatus, RawImu, Sample};
use mocapd::{AvatarPipeline, DaemonMetrics};

const RATE_HZ: f32 = 100.0;

/// Module indices of the layout that read a sideways specific force from these ticks on (of
/// 300): one flagged as saturated, one as stale, one unflagged.
const CLIPPED: (usize, u64) = (0, 100);
const STALE: (usize, u64) = (1, 120);
const UNFLAGGED: (usize, u64) = (2, 100);
/// Modules flagged `GYRO_SATURATED` and `MAG_SATURATED` from these ticks on, reading level: counted,
/// each a different number of times.
const GYRO_CLIPPED: (usize, u64) = (3, 150);
const MAG_CLIPPED: (usize, u64) = (4, 250);

/// How far each module's fused orientation tilts from level after the hub sends, for the last
/// two seconds or less, a specific force 45° off the vertical on three modules (`CLIPPED`,
/// `STALE`, `UNFLAGGED`), and the flag counts. Every module reads no rotation throughout.
fn tilt_deg(kind: FilterKind) -> ([f32; 3], [u64; 4]) {
    let store = Store::new();
    let spec = AvatarSpec::new(AvatarId(0), RATE_HZ, 10.0);
    let writer = store.add_avatar(spec).unwrap();
    let metrics = DaemonMetrics::new().unwrap().pipeline(0).unwrap();
    let solver = SolverConfig {
        auto_calibrate: None,
        ..SolverConfig::default()
    };
    let (pipeline, _handle) =
        AvatarPipeline::new(writer, &FusionConfig::with_kind(kind), false, solver, None).unwrap();
    let mut pipeline = pipeline.with_metrics(metrics.clone());
    let frames = store.avatar(AvatarId(0)).unwrap();
    let level = [0.0, 0.0, 1.0];
    let off = [
        std::f32::consts::FRAC_1_SQRT_2,
        0.0,
        std::f32::consts::FRAC_1_SQRT_2,
    ];
    for tick in 0..300_u64 {
        let records: Vec<ModuleSample> = (0..DEFAULT_MODULE_LAYOUT.len())
            .map(|i| {
                let from = |(module, tick_0): (usize, u64)| i == module && tick >= tick_0;
                let late = from(CLIPPED) || from(STALE) || from(UNFLAGGED);
                let status = [
                    (CLIPPED, ModuleStatus::ACCEL_SATURATED),
                    (STALE, ModuleStatus::STALE),
                    (GYRO_CLIPPED, ModuleStatus::GYRO_SATURATED),
                    (MAG_CLIPPED, ModuleStatus::MAG_SATURATED),
                ]
                .into_iter()
                .find(|&(m, _)| from(m))
                .map_or(ModuleStatus::VALID, |(_, f)| ModuleStatus::VALID | f);
                ModuleSample {
                    status,
                    imu: Some(RawImu {
                        gyro_rad_s: [0.0; 3],
                        accel_g: if late { off } else { level },
                    }),
                    ..ModuleSample::default()
                }
            })
            .collect();
        pipeline.on_sample(&HubSample {
            frame_id: FrameId(tick),
            capture_time: CaptureTime(tick * 10_000),
            body_parts: None,
            sample: Sample::from_modules(Content::IMU, &records).unwrap(),
        });
    }
    let last = frames.latest().unwrap();
    let tilt = [CLIPPED, STALE, UNFLAGGED].map(|(i, _)| {
        let q = Quat::from(last.modules[i].orientation).normalize();
        (q * glam::Vec3::Z)
            .angle_between(glam::Vec3::Z)
            .to_degrees()
    });
    (tilt, metrics.flagged.each_ref().map(|c| c.get()))
}

#[test]
fn a_saturated_or_stale_accelerometer_does_not_tilt_the_module() {
    for kind in [FilterKind::Vqf, FilterKind::Madgwick, FilterKind::Mahony] {
        let ([clipped, stale, unflagged], _) = tilt_deg(kind);
        assert!(
            clipped < 0.01,
            "{kind:?}: saturated module tilted {clipped}°"
        );
        assert!(stale < 0.01, "{kind:?}: stale module tilted {stale}°");
        // The same reading unflagged does pull the estimate: the flags are what kept it out.
        assert!(
            unflagged > 5.0,
            "{kind:?}: unflagged module tilted only {unflagged}°"
        );
    }
}

#[test]
fn flagged_readings_are_counted_per_flag() {
    let (_, [gyro, accel, mag, stale]) = tilt_deg(FilterKind::Vqf);
    assert_eq!((gyro, accel, mag, stale), (150, 200, 50, 180));
}
