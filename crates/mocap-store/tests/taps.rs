//! Frame taps: called on the writer's thread with every frame, in order, until removed.

mod common;

use std::sync::{Arc, Mutex};

use common::{frame, store};
use mocap_core::{AvatarId, Frame};
use mocap_store::FrameTap;

#[derive(Default)]
struct Seen {
    ids: Mutex<Vec<u64>>,
    thread: Mutex<Option<std::thread::ThreadId>>,
}

impl FrameTap for Seen {
    fn on_frame(&self, frame: &Arc<Frame>) {
        self.ids.lock().unwrap().push(frame.frame_id.0);
        *self.thread.lock().unwrap() = Some(std::thread::current().id());
    }
}

#[test]
fn a_tap_sees_every_frame_in_order_on_the_writers_thread() {
    let (store, mut writer) = store(8);
    let frames = store.avatar(AvatarId(0)).unwrap();
    let seen = Arc::new(Seen::default());
    frames.add_tap(Arc::clone(&seen) as Arc<dyn FrameTap>);
    let writer_thread = std::thread::spawn(move || {
        for id in 0..20 {
            writer.push(frame(0, id, 10_000)).unwrap();
        }
        std::thread::current().id()
    })
    .join()
    .unwrap();
    assert_eq!(*seen.ids.lock().unwrap(), (0..20).collect::<Vec<_>>());
    assert_eq!(*seen.thread.lock().unwrap(), Some(writer_thread));
}

#[test]
fn a_tap_sees_the_frame_already_stored() {
    struct Reads(Arc<mocap_store::AvatarFrames>, Mutex<Vec<bool>>);
    impl FrameTap for Reads {
        fn on_frame(&self, frame: &Arc<Frame>) {
            let stored = self
                .0
                .get(frame.frame_id)
                .is_ok_and(|f| Arc::ptr_eq(&f, frame));
            self.1.lock().unwrap().push(stored);
        }
    }
    let (store, mut writer) = store(8);
    let frames = store.avatar(AvatarId(0)).unwrap();
    let reads = Arc::new(Reads(Arc::clone(&frames), Mutex::new(Vec::new())));
    frames.add_tap(Arc::clone(&reads) as Arc<dyn FrameTap>);
    for id in 0..3 {
        writer.push(frame(0, id, 10_000)).unwrap();
    }
    assert_eq!(*reads.1.lock().unwrap(), [true; 3]);
}

#[test]
fn a_removed_tap_is_not_called_again_and_others_go_on() {
    let (store, mut writer) = store(8);
    let frames = store.avatar(AvatarId(0)).unwrap();
    let (first, second) = (Arc::new(Seen::default()), Arc::new(Seen::default()));
    let first_id = frames.add_tap(Arc::clone(&first) as Arc<dyn FrameTap>);
    frames.add_tap(Arc::clone(&second) as Arc<dyn FrameTap>);
    assert_eq!(frames.tap_count(), 2);
    writer.push(frame(0, 0, 10_000)).unwrap();
    assert!(frames.remove_tap(first_id));
    assert!(!frames.remove_tap(first_id), "removing twice finds nothing");
    writer.push(frame(0, 1, 10_000)).unwrap();
    assert_eq!(*first.ids.lock().unwrap(), [0]);
    assert_eq!(*second.ids.lock().unwrap(), [0, 1]);
    assert_eq!(frames.tap_count(), 1);
}

#[test]
fn a_refused_frame_reaches_no_tap() {
    let (store, mut writer) = store(8);
    let frames = store.avatar(AvatarId(0)).unwrap();
    let seen = Arc::new(Seen::default());
    frames.add_tap(Arc::clone(&seen) as Arc<dyn FrameTap>);
    writer.push(frame(0, 5, 10_000)).unwrap();
    assert!(writer.push(frame(0, 5, 10_000)).is_err());
    assert!(writer.push(frame(1, 6, 10_000)).is_err());
    assert_eq!(*seen.ids.lock().unwrap(), [5]);
}
