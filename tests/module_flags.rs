//! A hub's status flags in the pipeline: a saturated accelerometer or a stale reading is left out
//! of the fusion's inclination correction, a saturated magnetometer out of its heading correction
//! (the module keeps turning on its gyroscope), and the daemon counts the flagged readings per
//! avatar.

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

/// A pipeline for avatar 0 (the default layout, no automatic calibration) fusing with `kind`,
/// and the store it writes.
fn pipeline(kind: FilterKind, use_mag: bool) -> (Store, AvatarPipeline) {
    let store = Store::new();
    let writer = store
        .add_avatar(AvatarSpec::new(AvatarId(0), RATE_HZ, 10.0))
        .unwrap();
    let solver = SolverConfig {
        auto_calibrate: None,
        ..SolverConfig::default()
    };
    let (pipeline, _handle) = AvatarPipeline::new(
        writer,
        &FusionConfig::with_kind(kind),
        use_mag,
        solver,
        None,
    )
    .unwrap();
    (store, pipeline)
}

/// One tick of the hub: `records` carrying `content`.
fn feed(pipeline: &mut AvatarPipeline, tick: u64, content: Content, records: &[ModuleSample]) {
    pipeline.on_sample(&HubSample {
        frame_id: FrameId(tick),
        capture_time: CaptureTime(tick * 10_000),
        body_parts: None,
        sample: Sample::from_modules(content, records).unwrap(),
    });
}

/// How far each module's fused orientation tilts from level after the hub sends, for the last
/// two seconds or less, a specific force 45° off the vertical on three modules (`CLIPPED`,
/// `STALE`, `UNFLAGGED`), and the flag counts. Every module reads no rotation throughout.
fn tilt_deg(kind: FilterKind) -> ([f32; 3], [u64; 4]) {
    let metrics = DaemonMetrics::new().unwrap().pipeline(0).unwrap();
    let (store, pipeline) = pipeline(kind, false);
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
        feed(&mut pipeline, tick, Content::IMU, &records);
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

/// How far about the vertical two modules' fused orientations turn, in degrees, when after one
/// second their magnetometers read the field turned 90°: the first module's readings flagged
/// `MAG_SATURATED`, the second's not. Level and still throughout.
fn heading_turn_deg(kind: FilterKind, ticks: u64) -> [f32; 2] {
    let (store, mut pipeline) = pipeline(kind, true);
    let frames = store.avatar(AvatarId(0)).unwrap();
    let mut first = None;
    for tick in 0..ticks {
        let records: Vec<ModuleSample> = (0..DEFAULT_MODULE_LAYOUT.len())
            .map(|i| {
                let turned = tick >= 100 && i < 2;
                ModuleSample {
                    status: if turned && i == 0 {
                        ModuleStatus::VALID | ModuleStatus::MAG_SATURATED
                    } else {
                        ModuleStatus::VALID
                    },
                    imu: Some(RawImu {
                        gyro_rad_s: [0.0; 3],
                        accel_g: [0.0, 0.0, 1.0],
                    }),
                    mag_ut: Some(if turned {
                        [0.0, 20.0, -40.0]
                    } else {
                        [20.0, 0.0, -40.0]
                    }),
                    ..ModuleSample::default()
                }
            })
            .collect();
        feed(&mut pipeline, tick, Content::IMU_MAG, &records);
        if tick == 99 {
            first = Some(frames.latest().unwrap());
        }
    }
    let (before, after) = (first.unwrap(), frames.latest().unwrap());
    [0, 1].map(|i| {
        let q = |f: &mocap_core::Frame| Quat::from(f.modules[i].orientation).normalize();
        (q(&after) * q(&before).inverse())
            .angle_between(Quat::IDENTITY)
            .to_degrees()
    })
}

#[test]
fn a_saturated_magnetometer_does_not_turn_the_heading() {
    for kind in [FilterKind::Vqf, FilterKind::Madgwick, FilterKind::Mahony] {
        let [flagged, unflagged] = heading_turn_deg(kind, 600);
        assert!(flagged < 0.01, "{kind:?}: flagged module turned {flagged}°");
        // The same readings unflagged do turn it: the flag is what kept them out.
        assert!(
            unflagged > 5.0,
            "{kind:?}: unflagged module turned only {unflagged}°"
        );
    }
}
