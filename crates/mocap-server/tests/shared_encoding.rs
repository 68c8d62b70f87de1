//! Subscribers with the same filters share one encoding of each frame; subscribers with other
//! filters still get exactly what they asked for, and a full frame equals `GetFrame`'s.

mod common;

use std::time::Duration;

use common::{Harness, frame, store};
use mocap_proto::v1::{self as pb};
use tokio_stream::StreamExt as _;

#[tokio::test]
async fn each_subscription_gets_its_own_filters_and_full_frames_match_get_frame() {
    let (store, mut writer) = store(1000);
    let mut h = Harness::start(store).await;
    let full = pb::SubscribeFramesRequest {
        avatar_ids: vec![0],
        ..Default::default()
    };
    let hands = pb::SubscribeFramesRequest {
        avatar_ids: vec![0],
        bone_ids: vec![16],
        fields: vec![pb::Field::BodyPosture as i32],
        decimation: 1,
    };
    let mut streams = Vec::new();
    for request in [&full, &hands, &full, &hands] {
        let s = h.client.subscribe_frames(request.clone()).await.unwrap();
        streams.push(s.into_inner());
    }
    for id in 0..10 {
        writer.push(frame(0, id)).unwrap();
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
    for id in 0..10 {
        let mut got = Vec::new();
        for s in &mut streams {
            let update = s.next().await.unwrap().unwrap();
            assert_eq!(update.skipped, 0);
            got.push(update.frame.unwrap());
        }
        assert_eq!(got[0], got[2], "same filters, same message");
        assert_eq!(got[1], got[3]);
        assert_eq!(got[0].parts.len(), 59);
        assert_eq!(got[1].parts.len(), 1);
        assert!(got[1].parts[0].body_posture.is_some() && got[1].parts[0].body_position.is_none());
        let direct = h
            .client
            .get_frame(pb::GetFrameRequest {
                avatar_id: 0,
                frame: Some(pb::get_frame_request::Frame::FrameId(id)),
            })
            .await
            .unwrap()
            .into_inner();
        assert_eq!(got[0], direct, "a full streamed frame is GetFrame's frame");
    }
    h.shutdown().await;
}
