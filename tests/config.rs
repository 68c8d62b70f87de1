//! Config validation: every error names its key, the value and what is allowed.

use mocapd::{Config, ConfigError};

fn error_of(text: &str) -> String {
    match Config::from_toml(text, "test.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

const AVATAR: &str = "[[avatar]]\nid = 0\n";

#[test]
fn a_minimal_config_is_valid_with_defaults() {
    let c = Config::from_toml(
        &format!("{AVATAR}[[source]]\nkind = \"simulated\"\navatar = 0\n"),
        "t",
    )
    .unwrap();
    assert_eq!(c.listen.to_string(), "127.0.0.1:50051");
    let specs = c.avatar_specs().unwrap();
    assert_eq!(specs[0].capacity_frames, 7200);
    assert_eq!(specs[0].layout.len(), 17);
}

#[test]
fn simulated_config_is_valid() {
    assert!(Config::simulated(120.0).is_ok());
    assert!(matches!(
        Config::simulated(0.0),
        Err(ConfigError::Invalid { .. })
    ));
}

fn assert_errors_name_keys(cases: &[(String, &str)]) {
    for (text, key) in cases {
        let message = error_of(text);
        assert!(
            message.contains(key),
            "error for {key} does not name it: {message}"
        );
    }
}

/// The root translation's settings, each out of its range.
#[test]
fn every_root_translation_error_names_its_key() {
    let cases = [
        (
            format!("{AVATAR}root_inertial_tolerance_m_s2 = -1.0\n"),
            "avatar[0].root_inertial_tolerance_m_s2",
        ),
        (
            format!("{AVATAR}root_inertial_tolerance_m_s2 = 101.0\n"),
            "avatar[0].root_inertial_tolerance_m_s2",
        ),
        (
            format!("{AVATAR}root_inertial_tolerance_m_s2 = nan\n"),
            "avatar[0].root_inertial_tolerance_m_s2",
        ),
        (
            format!("{AVATAR}root_planted_tolerance_m_s2 = -1.0\n"),
            "avatar[0].root_planted_tolerance_m_s2",
        ),
        (
            format!("{AVATAR}root_planted_tolerance_m_s2 = 1001.0\n"),
            "avatar[0].root_planted_tolerance_m_s2",
        ),
        (
            format!("{AVATAR}root_planted_tolerance_m_s2 = nan\n"),
            "avatar[0].root_planted_tolerance_m_s2",
        ),
        (
            format!("{AVATAR}foot_pivot_turn_rad_s = -1.0\n"),
            "avatar[0].foot_pivot_turn_rad_s",
        ),
        (
            format!("{AVATAR}foot_pivot_turn_rad_s = 51.0\n"),
            "avatar[0].foot_pivot_turn_rad_s",
        ),
        (
            format!("{AVATAR}root_airborne_below_g = 1.5\n"),
            "avatar[0].root_airborne_below_g",
        ),
        (
            format!("{AVATAR}root_airborne_below_g = nan\n"),
            "avatar[0].root_airborne_below_g",
        ),
        (
            format!("{AVATAR}foot_pivot_accel_tolerance_m_s2 = -0.5\n"),
            "avatar[0].foot_pivot_accel_tolerance_m_s2",
        ),
        (
            format!("{AVATAR}foot_pivot_accel_tolerance_m_s2 = inf\n"),
            "avatar[0].foot_pivot_accel_tolerance_m_s2",
        ),
    ];
    assert_errors_name_keys(&cases);
}

/// The trunk model's shares: read per avatar, each bounded, unknown keys refused.
#[test]
fn trunk_shares_are_read_and_every_error_names_its_key() {
    let c = Config::from_toml(
        &format!(
            "{AVATAR}[avatar.trunk]\nspine = [[0.3, 0.3, 0.3], [0.7, 0.7, 0.7]]\n\
             [[source]]\nkind = \"simulated\"\navatar = 0\n"
        ),
        "t",
    )
    .unwrap();
    assert_eq!(c.avatars[0].trunk.spine, [[0.3; 3], [0.7; 3]]);
    assert_eq!(
        c.avatars[0].trunk.neck,
        mocap_solver::TrunkConfig::default().neck
    );
    let cases = [
        (
            format!("{AVATAR}[avatar.trunk]\nspine = [[0.3, 2.5, 0.3], [0.7, 0.7, 0.7]]\n"),
            "avatar[0].trunk.spine[0][1]",
        ),
        (
            format!("{AVATAR}[avatar.trunk]\nneck = [[0.3, 0.3, 0.3], [0.7, 0.7, nan]]\n"),
            "avatar[0].trunk.neck[1][2]",
        ),
        (format!("{AVATAR}[avatar.trunk]\nspin = 1\n"), "spin"),
    ];
    assert_errors_name_keys(&cases);
}

#[test]
fn every_error_names_its_key() {
    let cases = [
        ("listen = \"nowhere\"\n".to_owned(), "listen"),
        ("bogus = 1\n".to_owned(), "bogus"),
        ("[store]\nseconds = 0\n".to_owned(), "store.seconds"),
        ("[store]\nseconds = 7200\n".to_owned(), "store.seconds"),
        (
            "[store]\nlive_backlog_frames = 0\n".to_owned(),
            "store.live_backlog_frames",
        ),
        (format!("{AVATAR}rate_hz = 0\n"), "avatar[0].rate_hz"),
        (format!("{AVATAR}rate_hz = 5000\n"), "avatar[0].rate_hz"),
        (format!("{AVATAR}height_m = 3.0\n"), "avatar[0].height_m"),
        (
            format!("{AVATAR}layout = [\"Hips\", \"Tail\"]\n"),
            "avatar[0].layout[1]",
        ),
        (
            format!("{AVATAR}layout = [\"Hips\", \"Hips\"]\n"),
            "avatar[0].layout[1]",
        ),
        (format!("{AVATAR}layout = []\n"), "avatar[0].layout"),
        (format!("{AVATAR}{AVATAR}"), "avatar[1].id"),
        (format!("{AVATAR}colour = \"red\"\n"), "colour"),
        (
            format!("{AVATAR}[[source]]\nkind = \"simulated\"\navatar = 3\n"),
            "source[0].avatar",
        ),
        (
            format!(
                "{AVATAR}[[source]]\nkind = \"simulated\"\navatar = 0\n[[source]]\nkind = \"simulated\"\navatar = 0\n"
            ),
            "source[1].avatar",
        ),
        (
            format!("{AVATAR}[[source]]\nkind = \"carrier-pigeon\"\navatar = 0\n"),
            "carrier-pigeon",
        ),
        ("[log]\nformat = \"xml\"\n".to_owned(), "xml"),
        (
            "[metrics]\nlisten = \"127.0.0.1:50051\"\n".to_owned(),
            "metrics.listen",
        ),
        ("[metrics]\nport = 9\n".to_owned(), "port"),
        ("[tls]\nkey = \"k.pem\"\n".to_owned(), "cert"),
        ("[auth]\ntokens = \"abc\"\n".to_owned(), "tokens"),
        ("[limits]\nburst = -1\n".to_owned(), "burst"),
    ];
    assert_errors_name_keys(&cases);
    let message = error_of(&format!("{AVATAR}rate_hz = 0\n"));
    assert!(
        message.contains("= 0") && message.contains("allowed"),
        "{message}"
    );
}

#[test]
fn security_settings_are_checked_with_the_files_they_name() {
    let security_error = |text: &str| {
        Config::from_toml(text, "test.toml")
            .unwrap()
            .security()
            .unwrap_err()
            .to_string()
    };
    let cases = [
        (
            "[limits]\nrequests_per_second = 0\n",
            "limits.requests_per_second",
        ),
        ("[limits]\nburst = 5\n", "limits.burst"),
        ("[limits]\nmax_message_bytes = 10\n", "max_message_bytes"),
        (
            "[limits]\nmax_concurrent_streams = 0\n",
            "max_concurrent_streams",
        ),
        (
            "[limits]\nhttp2_keepalive_timeout_seconds = 0\n",
            "limits.http2_keepalive_timeout_seconds",
        ),
        (
            "[tls]\ncert = \"/nonexistent/c.pem\"\nkey = \"/nonexistent/k.pem\"\n",
            "tls.cert",
        ),
        (
            "[auth]\ntokens_file = \"/nonexistent/tokens\"\n",
            "auth.tokens_file",
        ),
    ];
    for (text, key) in cases {
        let message = security_error(text);
        assert!(
            message.contains(key),
            "error for {key} does not name it: {message}"
        );
    }
    let ok = Config::from_toml("[limits]\nrequests_per_second = 20\n", "t").unwrap();
    let rate = ok.security().unwrap().serve.rate_limit.unwrap();
    assert_eq!(rate.burst, 20, "the default burst is one second's worth");
}

#[test]
fn a_missing_file_names_the_path() {
    let e = Config::from_file(std::path::Path::new("/nonexistent/mocapd.toml")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/mocapd.toml"));
}

#[test]
fn serial_sources_streams_and_fusion_are_configured_and_checked() {
    let text = format!(
        "{AVATAR}[avatar.fusion]\nfilter = \"madgwick\"\n\n[[source]]\nkind = \"serial\"\npath = \"/dev/ttyUSB0\"\navatar = 0\n\n\
         [udp]\n[[udp.destination]]\naddress = \"127.0.0.1:39600\"\navatar = 0\n\n[[vmc]]\naddress = \"127.0.0.1:39539\"\navatar = 0\n"
    );
    let c = Config::from_toml(&text, "t").unwrap();
    assert_eq!(
        c.avatars[0].fusion.filter,
        mocap_fusion::FilterKind::Madgwick
    );
    assert!(c.udp.is_some());
    assert_eq!(c.vmc.len(), 1);
    for (text, key) in [
        (
            format!(
                "{AVATAR}[[source]]\nkind = \"serial\"\npath = \"/dev/x\"\nbaud = 7\navatar = 0\n"
            ),
            "source[0].baud",
        ),
        (
            format!("{AVATAR}[[vmc]]\naddress = \"127.0.0.1:39539\"\navatar = 4\n"),
            "vmc[0].avatar",
        ),
        (
            format!(
                "{AVATAR}[udp]\n[[udp.destination]]\naddress = \"127.0.0.1:39600\"\navatar = 9\n"
            ),
            "udp.destination[0].avatar",
        ),
        (
            format!("{AVATAR}[avatar.fusion]\nfilter = \"kalman\"\n"),
            "kalman",
        ),
    ] {
        let message = error_of(&text);
        assert!(
            message.contains(key),
            "error for {key} does not name it: {message}"
        );
    }
}

#[test]
fn body_dimensions_from_segments_and_from_a_bvh_skeleton() {
    let text =
        format!("{AVATAR}height_m = 1.8\n[avatar.segments]\nRightUpLeg = 0.11\nRightLeg = 0.47\n");
    let specs = Config::from_toml(&text, "t")
        .unwrap()
        .avatar_specs()
        .unwrap();
    let dims = &specs[0].dimensions;
    assert!((dims.segment_length(mocap_core::BoneId::RIGHT_LEG) - 0.47).abs() < 1e-6);
    assert!((dims.segment_length(mocap_core::BoneId::RIGHT_UP_LEG) - 0.11).abs() < 1e-6);
    assert!((dims.height_m - 1.8).abs() < 1e-6);
    for (text, key) in [
        (
            format!("{AVATAR}[avatar.segments]\nTail = 0.3\n"),
            "avatar[0].segments.Tail",
        ),
        (
            format!("{AVATAR}[avatar.segments]\nRightLeg = -0.3\n"),
            "avatar[0].segments.RightLeg",
        ),
        (
            format!("{AVATAR}skeleton_bvh = \"/nonexistent/clip.bvh\"\n"),
            "avatar[0].skeleton_bvh",
        ),
        (
            format!("{AVATAR}skeleton_units = \"furlong\"\n"),
            "avatar[0].skeleton_units",
        ),
    ] {
        let message = error_of(&text);
        assert!(
            message.contains(key),
            "error for {key} does not name it: {message}"
        );
    }

    let dir = tempfile::tempdir().unwrap();
    let clip = dir.path().join("legs.bvh");
    std::fs::write(
        &clip,
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  \
         JOINT LeftUpLeg\n  {\n    OFFSET 0.1 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    \
         JOINT LeftLeg\n    {\n      OFFSET 0 -0.5 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n      \
         JOINT LeftFoot\n      {\n        OFFSET 0 -0.45 0\n        CHANNELS 3 Zrotation Xrotation Yrotation\n        \
         End Site\n        {\n          OFFSET 0 -0.05 0.1\n        }\n      }\n    }\n  }\n}\n\
         MOTION\nFrames: 2\nFrame Time: 0.008333\n0 1.0 0 0 0 0 0 0 0 0 0 0 0 0 0\n0 1.0 0 0 0 0 0 0 0 0 0 0 0 0 0\n",
    )
    .unwrap();
    let text = format!("{AVATAR}skeleton_bvh = \"{}\"\n", clip.display());
    let specs = Config::from_toml(&text, "t")
        .unwrap()
        .avatar_specs()
        .unwrap();
    let dims = &specs[0].dimensions;
    assert!(
        (dims.segment_length(mocap_core::BoneId::LEFT_LEG) - 0.5).abs() < 1e-3,
        "{dims:?}"
    );
    assert!((dims.segment_length(mocap_core::BoneId::LEFT_FOOT) - 0.45).abs() < 1e-3);
    // The feet's sole points come from the skeleton too (ankle 0.05 m over the floor, the toe
    // chain 0.1 m ahead), and with them the solver's pivots.
    let sole = dims.foot_sole;
    assert!((sole.heel_m.z + 0.05).abs() < 1e-4, "{sole:?}");
    assert!((sole.ball_m.x - 0.085).abs() < 1e-4, "{sole:?}");
    // The same skeleton read as centimetres is a hundred times smaller.
    let text = format!(
        "{AVATAR}skeleton_bvh = \"{}\"\nskeleton_units = \"cm\"\n",
        clip.display()
    );
    let specs = Config::from_toml(&text, "t")
        .unwrap()
        .avatar_specs()
        .unwrap();
    let leg = specs[0]
        .dimensions
        .segment_length(mocap_core::BoneId::LEFT_LEG);
    assert!((leg - 0.005).abs() < 1e-5, "{leg}");
}
