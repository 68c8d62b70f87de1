//! The virtual suit as a hub on a real pseudo-terminal (`mocap sim --pty`), read by `mocapd`
//! through its serial source: frames compared one by one over gRPC; unplug (the hub process
//! exits, the pty closes) and replug (a new hub on a new pty behind the same path).

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{Daemon, Proc};
use mocap_core::{BodyDimensions, DEFAULT_MODULE_LAYOUT};
use mocap_proto::v1::{self as pb, inertial_mocap_client::InertialMocapClient};
use mocap_sim::{ProceduralMotion, VirtualSuit, random_mountings};
use tonic::transport::Channel;

fn sim(link: &std::path::Path, seed: u64) -> Proc {
    let child = Command::new(env!("CARGO_BIN_EXE_mocap"))
        .args(["sim", "--pty"])
        .arg(link)
        .args([
            "--noise",
            "none",
            "--rate",
            "100",
            "--hold",
            "0",
            "--seed",
            &seed.to_string(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    while std::fs::symlink_metadata(link).is_err() {
        assert!(Instant::now() < deadline, "mocap sim made no pty");
        std::thread::sleep(Duration::from_millis(10));
    }
    Proc(child)
}

fn daemon(dir: &std::path::Path, link: &std::path::Path) -> Daemon {
    let config = dir.join("mocapd.toml");
    std::fs::write(
        &config,
        format!(
            "[[avatar]]\nid = 0\nrate_hz = 100\n\n[[source]]\nkind = \"serial\"\npath = \"{}\"\navatar = 0\n",
            link.display()
        ),
    )
    .unwrap();
    Daemon::spawn([std::ffi::OsStr::new("--config"), config.as_os_str()])
}

async fn newest(c: &mut InertialMocapClient<Channel>) -> Option<u64> {
    let a = c
        .get_avatar(pb::GetAvatarRequest { avatar_id: 0 })
        .await
        .ok()?
        .into_inner();
    a.has_frames.then_some(a.newest_frame_id)
}

async fn wait_for_frame(c: &mut InertialMocapClient<Channel>, id: u64) {
    let deadline = Instant::now() + Duration::from_secs(20);
    while newest(c).await.is_none_or(|n| n < id) {
        assert!(Instant::now() < deadline, "frame {id} never arrived");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

async fn source(c: &mut InertialMocapClient<Channel>) -> pb::SourceStats {
    c.list_sources(pb::ListSourcesRequest {})
        .await
        .unwrap()
        .into_inner()
        .sources
        .remove(0)
}

/// The gyroscope readings the suit produces at `tick` (noise off), per module.
fn expected_gyro(suit: &VirtualSuit<ProceduralMotion>, tick: u64) -> Vec<[f32; 3]> {
    let frame = suit.sample(
        mocap_core::AvatarId(0),
        mocap_core::FrameId(tick),
        mocap_core::CaptureTime(0),
        tick as f64 / 100.0,
    );
    frame
        .modules
        .iter()
        .map(|m| [m.gyro_rad_s.x, m.gyro_rad_s.y, m.gyro_rad_s.z])
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_arrive_one_by_one_and_survive_unplug_and_replug() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("hub0");
    let hub = sim(&link, 7);
    let daemon = daemon(dir.path(), &link);
    let mut c = daemon.client().await;
    wait_for_frame(&mut c, 300).await;

    // The same suit in this process: each frame's module data must be exactly what the hub sent.
    let dims = BodyDimensions::default();
    let layout = DEFAULT_MODULE_LAYOUT.to_vec();
    let suit = VirtualSuit::new(
        ProceduralMotion::new(&dims),
        dims,
        layout.clone(),
        &random_mountings(layout.len(), 7),
    )
    .with_reading_period(1.0 / 100.0);
    let gyro_of = |f: &pb::Frame| -> Vec<[f32; 3]> {
        f.modules
            .iter()
            .map(|m| {
                m.sensor_angular_velocity
                    .map(|v| [v.x, v.y, v.z])
                    .unwrap_or_default()
            })
            .collect()
    };
    let first = c
        .get_frame(pb::GetFrameRequest {
            avatar_id: 0,
            frame: Some(pb::get_frame_request::Frame::FrameId(0)),
        })
        .await
        .unwrap()
        .into_inner();
    // Frame 0 is the first sample after START: find the hub tick it is.
    let start_tick = (0..2_000)
        .find(|&t| expected_gyro(&suit, t) == gyro_of(&first))
        .expect("frame 0 matches no tick of the suit");
    for id in 0..300u64 {
        let f = c
            .get_frame(pb::GetFrameRequest {
                avatar_id: 0,
                frame: Some(pb::get_frame_request::Frame::FrameId(id)),
            })
            .await
            .unwrap()
            .into_inner();
        assert_eq!(f.stamp.unwrap().frame_id, id);
        assert_eq!(
            gyro_of(&f),
            expected_gyro(&suit, start_tick + id),
            "frame {id}"
        );
        assert_eq!(f.modules.len(), 17);
        assert!(f.modules.iter().all(|m| m.sensor_valid));
    }
    let stats = source(&mut c).await;
    assert!(stats.connected);
    assert_eq!(
        (stats.crc_failures, stats.resyncs, stats.gaps),
        (0, 0, 0),
        "{stats:?}"
    );

    // Unplug: the hub goes away with its pty.
    drop(hub);
    let deadline = Instant::now() + Duration::from_secs(10);
    while source(&mut c).await.connected {
        assert!(Instant::now() < deadline, "still connected after unplug");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let before = newest(&mut c).await.unwrap();
    // Replug: a new hub (it restarts counting) on a new pty behind the same path.
    let _hub = sim(&link, 7);
    wait_for_frame(&mut c, before + 100).await;
    let stats = source(&mut c).await;
    assert!(stats.connected);
    assert_eq!(stats.reconnects, 1, "{stats:?}");
    assert_eq!(stats.hub_restarts, 1, "{stats:?}");
    assert!(!stats.last_error.is_empty());
    // Frame ids went on increasing; the time away is a gap (lost frames answer NOT_FOUND).
    let after = c
        .get_frame(pb::GetFrameRequest {
            avatar_id: 0,
            frame: None,
        })
        .await
        .unwrap()
        .into_inner();
    assert!(after.stamp.unwrap().frame_id >= before + 100);
    if stats.frames_lost > 0 {
        let lost = c
            .get_body_position(pb::BoneRequest {
                avatar_id: 0,
                bone_id: 0,
                frame: Some(pb::bone_request::Frame::FrameId(before + 1)),
            })
            .await
            .unwrap_err();
        assert_eq!(lost.code(), tonic::Code::NotFound, "{}", lost.message());
    }
}
