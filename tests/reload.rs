//! Reloading the config file (SIGHUP and the Reload RPC) while clients stay connected.

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::Daemon;
use mocap_proto::v1 as pb;
use tokio_stream::StreamExt as _;

fn avatar(id: u32, height_m: f32) -> String {
    format!(
        "[[avatar]]\nid = {id}\nrate_hz = 60\nheight_m = {height_m}\n\n\
         [[source]]\nkind = \"simulated\"\navatar = {id}\n\n"
    )
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

async fn avatar_ids(client: &mut common::Client) -> Vec<u32> {
    let listed = client
        .list_avatars(pb::ListAvatarsRequest::default())
        .await
        .unwrap()
        .into_inner();
    listed.avatars.iter().map(|a| a.avatar_id).collect()
}

#[tokio::test]
async fn sighup_adds_and_removes_avatars_while_a_stream_keeps_flowing() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("mocapd.toml");
    write(&config, &(avatar(0, 1.75) + &avatar(2, 1.6)));
    let daemon = Daemon::spawn([Path::new("--config"), &config]);
    let mut client = daemon.client().await;
    let mut stream = client
        .subscribe_frames(pb::SubscribeFramesRequest {
            avatar_ids: vec![0],
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    let first = stream.next().await.unwrap().unwrap();
    let mut last_id = first.frame.unwrap().stamp.unwrap().frame_id;

    write(&config, &(avatar(0, 1.75) + &avatar(1, 1.8)));
    daemon.signal("HUP");
    let deadline = Instant::now() + Duration::from_secs(10);
    while avatar_ids(&mut client).await != [0, 1] {
        assert!(
            Instant::now() < deadline,
            "{:?}",
            avatar_ids(&mut client).await
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    // The new avatar captures; the old stream never stopped.
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let a = client
            .get_avatar(pb::GetAvatarRequest { avatar_id: 1 })
            .await
            .unwrap()
            .into_inner();
        if a.has_frames {
            break;
        }
        assert!(Instant::now() < deadline, "avatar 1 has no frames");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    for _ in 0..30 {
        let update = tokio::time::timeout(Duration::from_secs(1), stream.next())
            .await
            .expect("the stream stalled across the reload")
            .unwrap()
            .unwrap();
        let id = update.frame.unwrap().stamp.unwrap().frame_id;
        assert!(id > last_id);
        last_id = id;
    }
}

#[tokio::test]
async fn reload_rpc_restarts_a_changed_avatar_and_reports_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("mocapd.toml");
    write(&config, &(avatar(0, 1.75) + &avatar(1, 1.75)));
    let daemon = Daemon::spawn([Path::new("--config"), &config]);
    let mut client = daemon.client().await;
    let mut stream = client
        .subscribe_frames(pb::SubscribeFramesRequest {
            avatar_ids: vec![1],
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    let mut last_id = stream
        .next()
        .await
        .unwrap()
        .unwrap()
        .frame
        .unwrap()
        .stamp
        .unwrap()
        .frame_id;

    // Avatar 1 grows; the listen address would need a restart.
    write(
        &config,
        &format!(
            "listen = \"127.0.0.1:1\"\n{}{}",
            avatar(0, 1.75),
            avatar(1, 1.9)
        ),
    );
    let changes = client
        .reload(pb::ReloadRequest {})
        .await
        .unwrap()
        .into_inner();
    assert_eq!(changes.unchanged, [0]);
    assert_eq!(changes.restarted, [1]);
    assert!(changes.added.is_empty() && changes.removed.is_empty());
    assert_eq!(changes.needs_restart, ["listen"]);

    let info = client
        .get_avatar(pb::GetAvatarRequest { avatar_id: 1 })
        .await
        .unwrap()
        .into_inner();
    let height = info.dimensions.unwrap().height_m;
    assert!((height - 1.9).abs() < 1e-3, "height {height}");
    // The restarted avatar's frames continue on the same stream, ids still increasing.
    for _ in 0..30 {
        let update = tokio::time::timeout(Duration::from_secs(2), stream.next())
            .await
            .expect("the restarted avatar's stream stalled")
            .unwrap()
            .unwrap();
        let id = update.frame.unwrap().stamp.unwrap().frame_id;
        assert!(id > last_id, "{id} after {last_id}");
        last_id = id;
    }
}

#[tokio::test]
async fn an_invalid_file_is_refused_and_the_running_config_kept() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("mocapd.toml");
    write(&config, &avatar(0, 1.75));
    let daemon = Daemon::spawn([Path::new("--config"), &config]);
    let mut client = daemon.client().await;
    write(&config, &avatar(0, 7.0));
    let status = client.reload(pb::ReloadRequest {}).await.unwrap_err();
    assert_eq!(status.code(), tonic::Code::FailedPrecondition);
    assert!(
        status.message().contains("avatar[0].height_m") && status.message().contains("kept"),
        "{}",
        status.message()
    );
    assert_eq!(avatar_ids(&mut client).await, [0]);
}

#[tokio::test]
async fn without_a_file_reload_is_a_failed_precondition() {
    let daemon = Daemon::spawn(["--simulate"]);
    let mut client = daemon.client().await;
    let status = client.reload(pb::ReloadRequest {}).await.unwrap_err();
    assert_eq!(status.code(), tonic::Code::FailedPrecondition);
    assert!(
        status.message().contains("without a config file"),
        "{}",
        status.message()
    );
}
