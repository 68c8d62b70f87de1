//! BVH parsing, joint maps, length units, and a small clip written here round-tripping through
//! `BvhMotion`.

use glam::{DQuat, DVec3};
use mocap_core::{BoneId, DEPTH_FIRST};
use mocap_sim::{
    Bvh, BvhError, BvhFirstFrame, BvhMotion, BvhOptions, BvhUnits, HoldPose, JointMap, Motion,
};

// A tiny Y-up skeleton facing +Z with CMU-style names; arms hang down in the rest pose.
const CLIP: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT LeftHip
  {
    OFFSET 0.1 -0.05 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftKnee
    {
      OFFSET 0 -0.42 0
      CHANNELS 3 Xrotation Yrotation Zrotation
      JOINT LeftAnkle
      {
        OFFSET 0 -0.40 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        End Site
        {
          OFFSET 0 -0.05 0.15
        }
      }
    }
  }
  JOINT RightHip
  {
    OFFSET -0.1 -0.05 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT RightKnee
    {
      OFFSET 0 -0.42 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT RightAnkle
      {
        OFFSET 0 -0.40 0
        CHANNELS 3 Zrotation Yrotation Xrotation
      }
    }
  }
  JOINT lowerback
  {
    OFFSET 0 0.05 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT Chest
    {
      OFFSET 0 0.12 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT Head
      {
        OFFSET 0 0.35 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        End Site
        {
          OFFSET 0 0.2 0
        }
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.01
0.0 0.95 0.0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0
0.0 0.95 0.1  0 0 0  0 -30 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 20
0.0 0.95 0.2  0 0 0  0 -40 0  20 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 25
";

fn syntax_line(err: BvhError) -> usize {
    match err {
        BvhError::Syntax { line, .. } => line,
        other => panic!("expected a syntax error, got {other}"),
    }
}

#[test]
fn parses_the_hierarchy_and_motion() {
    let bvh = Bvh::parse(CLIP).unwrap();
    assert_eq!(bvh.joints().len(), 10);
    assert_eq!(bvh.channel_count(), 6 + 9 * 3);
    assert_eq!(bvh.frame_count(), 3);
    assert!((bvh.frame_time_s() - 0.01).abs() < 1e-12);
    let knee = bvh.joint_index("LeftKnee").unwrap();
    assert_eq!(bvh.joints()[knee].parent, bvh.joint_index("LeftHip"));
    assert_eq!(bvh.joints()[knee].first_channel, 9);
    assert!(bvh.frame(3).is_none());
}

#[test]
fn bad_files_give_line_numbered_errors_and_never_panic() {
    assert_eq!(
        syntax_line(Bvh::parse("HIERARCHY\nJOINT x").unwrap_err()),
        2
    );
    let bad_channel = CLIP.replace(
        "CHANNELS 3 Xrotation Yrotation Zrotation",
        "CHANNELS 3 Xrotation Qrotation Zrotation",
    );
    let err = Bvh::parse(&bad_channel).unwrap_err();
    assert!(err.to_string().contains("Qrotation"), "{err}");
    assert_eq!(syntax_line(err), 13);
    let short = CLIP.replace("0.0 0.95 0.2", "0.95 0.2");
    let err = Bvh::parse(&short).unwrap_err();
    assert!(err.to_string().contains("values"), "{err}");
    let bad_number = CLIP.replace("0.0 0.95 0.1", "0.0 zero 0.1");
    assert_eq!(syntax_line(Bvh::parse(&bad_number).unwrap_err()), 64);
    let bad_time = CLIP.replace("Frame Time: 0.01", "Frame Time: -1");
    assert_eq!(syntax_line(Bvh::parse(&bad_time).unwrap_err()), 62);
    // Every truncation of a valid file is an error, not a panic.
    for cut in (0..CLIP.len()).step_by(7) {
        if let Some(prefix) = CLIP.get(..cut) {
            assert!(Bvh::parse(prefix).is_err() || cut > CLIP.len() - 2);
        }
    }
    let deep = format!(
        "HIERARCHY\nROOT a\n{{\nOFFSET 0 0 0\nCHANNELS 0\n{}",
        "JOINT j { OFFSET 0 0 0\n".repeat(500)
    );
    assert!(Bvh::parse(&deep).is_err());
    assert!(matches!(
        Bvh::from_file("/nonexistent/clip.bvh"),
        Err(BvhError::Io { .. })
    ));
}

#[test]
fn joint_maps_from_toml_and_built_in() {
    let map =
        JointMap::from_toml("[map]\n\"LeftHip\" = \"LeftUpLeg\"\n\"Hips\" = \"Hips\"\n").unwrap();
    assert_eq!(map.part_for("LeftHip"), Some(BoneId::LEFT_UP_LEG));
    assert_eq!(map.part_for("LeftKnee"), None);
    assert!(JointMap::from_toml("[map]\n\"LeftHip\" = \"Thigh\"\n").is_err());
    assert!(JointMap::from_toml("[map]\n\"a\" = \"Hips\"\n\"b\" = \"Hips\"\n").is_err());
    assert!(JointMap::from_toml("map = 3").is_err());
    assert_eq!(
        JointMap::mixamo().part_for("mixamorig:LeftForeArm"),
        Some(BoneId::LEFT_FORE_ARM)
    );
    assert_eq!(
        JointMap::cmu().part_for("LeftShoulder"),
        Some(BoneId::LEFT_ARM)
    );
    assert_eq!(
        JointMap::cmu().part_for("LeftCollar"),
        Some(BoneId::LEFT_SHOULDER)
    );
    let bvh = Bvh::parse(CLIP).unwrap();
    assert_eq!(JointMap::detect(&bvh), JointMap::cmu());
}

fn world_orientations(local: &[DQuat; BoneId::COUNT]) -> [DQuat; BoneId::COUNT] {
    let mut world = [DQuat::IDENTITY; BoneId::COUNT];
    for &b in &DEPTH_FIRST {
        world[b.index()] = match b.parent() {
            Some(p) => world[p.index()] * local[b.index()],
            None => local[b.index()],
        };
    }
    world
}

#[test]
fn a_small_clip_round_trips_through_bvh_motion() {
    let bvh = Bvh::parse(CLIP).unwrap();
    let options = BvhOptions {
        hold_s: 1.0,
        blend_s: 0.5,
        hold_pose: HoldPose::NPose,
        ..BvhOptions::default()
    };
    let motion = BvhMotion::new(&bvh, &JointMap::cmu(), options).unwrap();
    assert_eq!(motion.frame_count(), 3);
    assert!((motion.clip_start_s() - 1.0).abs() < 1e-9);
    // Dimensions from the skeleton: thigh and shank as in the file.
    let dims = motion.dimensions();
    assert!((dims.segment_length(BoneId::LEFT_LEG) - 0.42).abs() < 1e-6);
    assert!((dims.segment_length(BoneId::RIGHT_FOOT) - 0.40).abs() < 1e-6);
    assert!(motion.is_mapped(BoneId::SPINE1) && !motion.is_mapped(BoneId::SPINE2));
    // The hold is the rest pose.
    let hold = motion.pose(0.2);
    assert!(
        hold.local_rotations
            .iter()
            .all(|q| q.angle_between(DQuat::IDENTITY) < 1e-9)
    );
    // Frame 0 faces +X, rest-pose legs straight: identity everywhere.
    let first = motion.pose(motion.clip_start_s());
    assert!(
        first
            .local_rotations
            .iter()
            .all(|q| q.angle_between(DQuat::IDENTITY) < 1e-6)
    );
    assert!(first.root_position_m.truncate().length() < 1e-9);
    // Frame 2: the file's Xrotation -40° of LeftHip (about its +X, the avatar's left) turns
    // the thigh forward: in the world it is a turn about +Y (left) by -40°.
    let t2 = motion.clip_start_s() + 2.0 * motion.frame_time_s();
    let pose = motion.pose(t2);
    let world = world_orientations(&pose.local_rotations);
    let thigh = world[BoneId::LEFT_UP_LEG.index()];
    let expected = DQuat::from_rotation_y((-40f64).to_radians());
    assert!(thigh.angle_between(expected) < 1e-6, "{thigh}");
    let knee_world = world[BoneId::LEFT_LEG.index()];
    let expected_knee = expected * DQuat::from_rotation_y(20f64.to_radians());
    assert!(knee_world.angle_between(expected_knee) < 1e-6);
    // The file's forward (+Z) motion of the root is the world's +X.
    assert!((pose.root_position_m - DVec3::new(0.2, 0.0, pose.root_position_m.z)).length() < 1e-9);
    // Between frames the curve is smooth and stays between its neighbours.
    let mid = motion.pose(t2 - 0.5 * motion.frame_time_s());
    let a = world_orientations(&mid.local_rotations)[BoneId::LEFT_UP_LEG.index()];
    let angle = a.angle_between(DQuat::IDENTITY).to_degrees();
    assert!(angle > 30.0 && angle < 40.0, "{angle}");
    // After the last frame it holds.
    assert_eq!(motion.pose(100.0), motion.pose(motion.end_s()));
}

#[test]
fn a_map_without_the_root_is_refused() {
    let bvh = Bvh::parse(CLIP).unwrap();
    let map = JointMap::from_toml("[map]\n\"LeftHip\" = \"LeftUpLeg\"\n").unwrap();
    let err = BvhMotion::new(&bvh, &map, BvhOptions::default()).unwrap_err();
    assert!(err.to_string().contains("Hips"), "{err}");
}

#[test]
fn the_skeletons_feet_give_the_sole_points() {
    let bvh = Bvh::parse(CLIP).unwrap();
    let motion = BvhMotion::new(&bvh, &JointMap::cmu(), BvhOptions::default()).unwrap();
    let sole = motion.dimensions().foot_sole;
    // The sole at the ankles' height over the clip's floor (0.95 - 0.05 - 0.42 - 0.40 m).
    assert!((motion.ankle_height_m() - 0.08).abs() < 1e-6);
    assert!((sole.heel_m.z + 0.08).abs() < 1e-6, "{sole:?}");
    assert!((sole.ball_m.z + 0.08).abs() < 1e-6, "{sole:?}");
    // The ball short of the only toe chain's tip (the left ankle's end site, 0.15 m ahead);
    // the heel behind the ankle.
    assert!((sole.ball_m.x - 0.85 * 0.15).abs() < 1e-4, "{sole:?}");
    assert!(sole.heel_m.x < 0.0 && sole.heel_m.y == 0.0 && sole.ball_m.y == 0.0);
}

/// `CLIP` with every length (offsets and the root's position channels) times `factor`.
fn clip_scaled(factor: f64) -> String {
    let mut in_motion = false;
    let mut out = String::new();
    for line in CLIP.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        let scaled = |values: &[&str]| -> Vec<String> {
            values
                .iter()
                .map(|v| (v.parse::<f64>().unwrap() * factor).to_string())
                .collect()
        };
        let line = match words.first() {
            Some(&"OFFSET") => format!("OFFSET {}", scaled(&words[1..4]).join(" ")),
            Some(w) if in_motion && w.parse::<f64>().is_ok() => {
                let mut v = scaled(&words[..3]);
                v.extend(words[3..].iter().map(|w| (*w).to_owned()));
                v.join(" ")
            }
            _ => line.to_owned(),
        };
        in_motion |= line.starts_with("Frame Time");
        out.push_str(&line);
        out.push('\n');
    }
    out
}

#[test]
fn a_clip_in_any_length_unit_plays_the_same_in_metres() {
    let metres = BvhMotion::new(
        &Bvh::parse(CLIP).unwrap(),
        &JointMap::cmu(),
        BvhOptions::default(),
    )
    .unwrap();
    assert_eq!(metres.units(), BvhUnits::Metres);
    for (units, file_units_per_metre) in [
        (BvhUnits::Centimetres, 100.0),
        (BvhUnits::Millimetres, 1000.0),
        (BvhUnits::Inches, 1.0 / 0.0254),
        (BvhUnits::Cmu, 0.45 / 0.0254),
    ] {
        let bvh = Bvh::parse(&clip_scaled(file_units_per_metre)).unwrap();
        assert_eq!(bvh.detect_units().unwrap(), units);
        let motion = BvhMotion::new(&bvh, &JointMap::cmu(), BvhOptions::default()).unwrap();
        assert_eq!(motion.units(), units);
        for bone in BoneId::all() {
            let (a, b) = (
                motion.dimensions().segment_length(bone),
                metres.dimensions().segment_length(bone),
            );
            assert!(
                (a - b).abs() < 1e-5,
                "{units}: {} {a} against {b}",
                bone.name()
            );
        }
        for k in 0..=30 {
            let t = f64::from(k) * 0.05;
            let (p, q) = (motion.pose(t), metres.pose(t));
            assert!(
                (p.root_position_m - q.root_position_m).length() < 1e-9,
                "{units} at {t} s"
            );
            for (a, b) in p.local_rotations.iter().zip(&q.local_rotations) {
                assert!(a.angle_between(*b) < 1e-9, "{units} at {t} s");
            }
        }
    }
}

#[test]
fn a_given_unit_overrides_detection() {
    let bvh = Bvh::parse(CLIP).unwrap();
    for (units, shank_m) in [
        (BvhUnits::Centimetres, 0.0042),
        (BvhUnits::MetresPerUnit(0.5), 0.21),
    ] {
        let options = BvhOptions {
            units,
            ..BvhOptions::default()
        };
        let motion = BvhMotion::new(&bvh, &JointMap::cmu(), options).unwrap();
        let shank = motion.dimensions().segment_length(BoneId::LEFT_LEG);
        assert!(
            (f64::from(shank) - shank_m).abs() < 1e-6,
            "{units}: {shank}"
        );
    }
}

#[test]
fn a_skeleton_of_no_persons_size_needs_its_unit_given() {
    // 4 × 1.64 m: 6.6 m as metres, 0.37 m as CMU units; no unit makes it 0.8 to 3.2 m.
    let bvh = Bvh::parse(&clip_scaled(4.0)).unwrap();
    assert!((bvh.rest_extent() - 4.0 * 1.64).abs() < 1e-9);
    let err = BvhMotion::new(&bvh, &JointMap::cmu(), BvhOptions::default()).unwrap_err();
    assert!(matches!(err, BvhError::Units(_)), "{err}");
    let message = err.to_string();
    assert!(
        message.contains("6.56") && message.contains("cmu"),
        "{message}"
    );
    let options = BvhOptions {
        units: BvhUnits::MetresPerUnit(0.25),
        ..BvhOptions::default()
    };
    assert!(BvhMotion::new(&bvh, &JointMap::cmu(), options).is_ok());
}

#[test]
fn units_parse_from_their_names_or_a_scale() {
    for units in BvhUnits::NAMED.into_iter().chain([BvhUnits::Auto]) {
        assert_eq!(units.to_string().parse::<BvhUnits>().unwrap(), units);
    }
    assert_eq!(
        "0.01".parse::<BvhUnits>().unwrap(),
        BvhUnits::MetresPerUnit(0.01)
    );
    assert!((BvhUnits::Cmu.metres_per_unit().unwrap() - 0.056_444).abs() < 1e-6);
    for bad in ["furlong", "0", "-1", "nan", "inf", "1e9", ""] {
        let err = bad.parse::<BvhUnits>().unwrap_err().to_string();
        assert!(err.contains("auto, m, cm, mm, in, cmu"), "{bad}: {err}");
    }
}

/// The hierarchy of `CLIP` with `frames` of motion rows.
fn clip_with_frames(frames: &[String]) -> String {
    let hierarchy = &CLIP[..CLIP.find("MOTION").unwrap()];
    format!(
        "{hierarchy}MOTION\nFrames: {}\nFrame Time: 0.01\n{}\n",
        frames.len(),
        frames.join("\n")
    )
}

/// A frame of `CLIP`'s skeleton: the root `root_z` forward, the left hip (its first channel) and
/// the lower back (its second) turned by the given angles, the rest at rest.
fn row(root_z: f64, hip_deg: f64, back_deg: f64) -> String {
    let mut values = vec![0.0, 0.95, root_z, 0.0, 0.0, 0.0];
    values.extend(std::iter::repeat_n(0.0, 27));
    values[7] = hip_deg;
    values[25] = back_deg;
    values
        .iter()
        .map(f64::to_string)
        .collect::<Vec<_>>()
        .join(" ")
}

/// 30 frames of slow motion (the hips move 1 cm and the first hip joint turns under 1° a frame),
/// after `reference` frames of a reference pose: the first turns two joints by 90°, the others
/// only the lower back (a joint left at its reference values a few frames longer).
fn smooth_clip(reference: usize) -> String {
    let mut frames = Vec::new();
    for k in 0..reference {
        frames.push(row(0.0, if k == 0 { 90.0 } else { 0.0 }, -90.0));
    }
    frames.extend((0..30).map(|k| {
        let k = f64::from(k);
        row(0.01 * k, 10.0 * (0.1 * k).sin(), 0.0)
    }));
    clip_with_frames(&frames)
}

#[test]
fn a_leading_reference_pose_is_told_and_left_out() {
    let with = Bvh::parse(&smooth_clip(1)).unwrap();
    let longer = Bvh::parse(&smooth_clip(4)).unwrap();
    let without = Bvh::parse(&smooth_clip(0)).unwrap();
    assert_eq!(with.leading_reference_frames(), 1);
    assert_eq!(longer.leading_reference_frames(), 4);
    assert_eq!(without.leading_reference_frames(), 0);
    // The shared test clip turns a joint 30° and then 20° a frame: fast motion, no reference.
    assert_eq!(Bvh::parse(CLIP).unwrap().leading_reference_frames(), 0);
    let map = JointMap::detect(&with);
    let play = |bvh: &Bvh, first_frame| {
        let options = BvhOptions {
            first_frame,
            ..BvhOptions::default()
        };
        BvhMotion::new(bvh, &map, options).unwrap()
    };
    let plain = play(&without, BvhFirstFrame::Auto);
    assert_eq!(plain.skipped_reference_frames(), 0);
    assert_eq!(plain.frame_count(), 30);
    for (bvh, reference) in [(&with, 1), (&longer, 4)] {
        let auto = play(bvh, BvhFirstFrame::Auto);
        assert_eq!(auto.skipped_reference_frames(), reference);
        assert_eq!(auto.frame_count(), 30);
        // The clip plays as if the reference frames had never been there.
        for k in 0..30 {
            let t_s = auto.clip_start_s() + f64::from(k) * 0.01;
            let (a, b) = (auto.pose(t_s), plain.pose(t_s));
            assert!((a.root_position_m - b.root_position_m).length() < 1e-12);
            for (qa, qb) in a.local_rotations.iter().zip(&b.local_rotations) {
                assert!(qa.angle_between(*qb) < 1e-6, "frame {k}");
            }
        }
    }
    // Overrides: keep every frame, or leave out frame 0 whatever it is.
    assert_eq!(play(&with, BvhFirstFrame::Motion).frame_count(), 31);
    assert_eq!(play(&longer, BvhFirstFrame::Reference).frame_count(), 33);
    assert_eq!(play(&without, BvhFirstFrame::Reference).frame_count(), 29);
    assert_eq!(
        "reference".parse::<BvhFirstFrame>().unwrap(),
        BvhFirstFrame::Reference
    );
    assert!("first".parse::<BvhFirstFrame>().is_err());
}

/// 60 frames at 100 Hz of a walk forward at 1 m/s (the root 1 cm further each frame) with a hip
/// swinging slowly, and `jitter_m` of marker noise on the root, alternating in sign from frame
/// to frame.
fn jittery_clip(jitter_m: f64) -> String {
    let frames: Vec<String> = (0..60)
        .map(|k| {
            let k = f64::from(k);
            let sign = if k % 2.0 == 0.0 { 1.0 } else { -1.0 };
            row(0.01 * k + sign * jitter_m, 10.0 * (0.1 * k).sin(), 0.0)
        })
        .collect();
    clip_with_frames(&frames)
}

/// The clip played with the modules' smoothing at `smoothing_hz`.
fn smoothed(bvh: &Bvh, smoothing_hz: f64) -> BvhMotion {
    let options = BvhOptions {
        smoothing_hz,
        ..BvhOptions::default()
    };
    BvhMotion::new(bvh, &JointMap::detect(bvh), options).unwrap()
}

/// The largest horizontal specific force of a hips module over clip frames 10 to 50, g.
fn hips_horizontal_g(motion: &BvhMotion) -> f32 {
    let suit = mocap_sim::VirtualSuit::new(
        motion.clone(),
        motion.dimensions().clone(),
        vec![BoneId::HIPS],
        &[glam::Quat::IDENTITY],
    );
    let mut out = Vec::new();
    (40..200)
        .map(|k| {
            out.clear();
            suit.module_samples(motion.clip_start_s() + f64::from(k) * 0.0025, &mut out);
            // Mounted unturned on level hips: the module's x and y are horizontal.
            let a = out[0].accel_g;
            a.x.hypot(a.y)
        })
        .fold(0.0, f32::max)
}

#[test]
fn the_modules_sense_a_recordings_jitter_smoothed_and_the_truth_keeps_it() {
    let bvh = Bvh::parse(&jittery_clip(0.003)).unwrap();
    let (raw, smooth) = (smoothed(&bvh, 0.0), smoothed(&bvh, 20.0));
    // Unsmoothed, 3 mm of jitter at 100 Hz reads as several g; smoothed, the steady walk reads
    // as none.
    let (raw_g, smooth_g) = (hips_horizontal_g(&raw), hips_horizontal_g(&smooth));
    assert!(raw_g > 5.0, "unsmoothed: {raw_g} g");
    assert!(smooth_g < 0.05, "smoothed: {smooth_g} g");
    for k in 0..60 {
        let t_s = smooth.clip_start_s() + f64::from(k) * 0.01;
        // The truth is the clip as recorded, jitter and all.
        let (a, b) = (raw.pose(t_s), smooth.pose(t_s));
        assert!((a.root_position_m - b.root_position_m).length() < 1e-12);
        // What the modules sense departs from it by the jitter at most, once the filter has
        // settled from the clip's ends.
        let sensed = smooth.sensed_pose(t_s);
        let off_m = (sensed.root_position_m - b.root_position_m).length();
        if (5..55).contains(&k) {
            assert!(off_m < 0.0031, "frame {k}: {off_m} m");
        }
    }
}

#[test]
fn smoothing_leaves_a_smooth_clip_and_one_too_coarse_for_its_cutoff_as_they_are() {
    let bvh = Bvh::parse(&smooth_clip(0)).unwrap();
    let motion = smoothed(&bvh, 20.0);
    // The clip's rows are 10 ms apart: a 50 Hz cutoff is at half the frame rate.
    let untouched = smoothed(&bvh, 50.0);
    for k in 0..30 {
        let t_s = motion.clip_start_s() + f64::from(k) * 0.01;
        let (truth, sensed) = (motion.pose(t_s), motion.sensed_pose(t_s));
        let off_m = (sensed.root_position_m - truth.root_position_m).length();
        assert!(off_m < 5e-4, "frame {k}: {off_m} m");
        for (q, s) in truth.local_rotations.iter().zip(&sensed.local_rotations) {
            assert!(q.angle_between(*s).to_degrees() < 0.2, "frame {k}");
        }
        let (truth, sensed) = (untouched.pose(t_s), untouched.sensed_pose(t_s));
        assert_eq!(sensed.root_position_m, truth.root_position_m, "frame {k}");
        assert_eq!(sensed.local_rotations, truth.local_rotations, "frame {k}");
    }
}

#[test]
fn the_blend_meets_a_clip_that_starts_moving_at_its_own_pace() {
    // The first hip joint turns 0.6° a frame at 100 Hz (1.05 rad/s) from frame 0; the root walks
    // 1 cm a frame.
    let frames: Vec<String> = (0..20)
        .map(|k| row(0.01 * f64::from(k), 0.6 * f64::from(k), 0.0))
        .collect();
    let bvh = Bvh::parse(&clip_with_frames(&frames)).unwrap();
    let motion = BvhMotion::new(&bvh, &JointMap::cmu(), BvhOptions::default()).unwrap();
    let thigh = BoneId::LEFT_UP_LEG.index();
    let rate_rad_s = |t_s: f64| {
        let h = 1e-4;
        let (a, b) = (motion.pose(t_s), motion.pose(t_s + h));
        a.local_rotations[thigh].angle_between(b.local_rotations[thigh]) / h
    };
    let clip_rate = 0.6f64.to_radians() / 0.01;
    let start = motion.clip_start_s();
    // The thigh arrives at frame 0 turning at the clip's rate and goes on at it, no jolt.
    for t_s in [start - 0.002, start + 0.001, start + 0.005, start + 0.015] {
        let rate = rate_rad_s(t_s);
        assert!((rate - clip_rate).abs() < 0.05 * clip_rate, "{t_s}: {rate}");
    }
    // The blend starts from rest, and the root starts the clip at rest.
    assert!(rate_rad_s(start - BvhOptions::default().blend_s + 1e-3) < 0.02 * clip_rate);
    let root = |t_s: f64| motion.pose(t_s).root_position_m;
    assert!((root(start + 1e-4) - root(start)).length() / 1e-4 < 0.05);
}
