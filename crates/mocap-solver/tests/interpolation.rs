//! Parts without a module are solved from their neighbours.

mod common;

use common::{Still, angle_deg, empty_parts, frame, random_mountings, standing};
use glam::{DQuat, DVec3, Quat};
use mocap_core::{BodyDimensions, BodyPartState, BoneId, DEFAULT_MODULE_LAYOUT, Frame};
use mocap_sim::{Pose, VirtualSuit};
use mocap_solver::{CalibrationPose, Solver, SolverConfig, TrunkConfig};

/// Calibrates a solver with `config` in the N-pose (module mountings of `seed`), then solves one
/// frame of the suit held still in `local` (hips 0.9 m up), and checks that the spine's and the
/// neck's parts without a module are where the truth has them: the solved parts and the truth.
fn solve_trunk(
    local: &[DQuat; BoneId::COUNT],
    seed: u64,
    config: SolverConfig,
) -> ([BodyPartState; BoneId::COUNT], Frame) {
    let dims = BodyDimensions::default();
    let layout = DEFAULT_MODULE_LAYOUT.to_vec();
    let mountings = random_mountings(layout.len(), seed);
    let pose = Pose {
        root_position_m: DVec3::new(0.0, 0.0, 0.9),
        local_rotations: *local,
    };
    let still = VirtualSuit::new(
        standing(&dims, 0.0),
        dims.clone(),
        layout.clone(),
        &mountings,
    );
    let posed = VirtualSuit::new(Still(pose), dims.clone(), layout.clone(), &mountings);
    let mut solver = Solver::new(dims, &layout, 120.0, config).unwrap();
    solver
        .calibrate(&frame(&still, 0).modules, CalibrationPose::NPose)
        .unwrap();
    let mut out = empty_parts();
    let truth = frame(&posed, 1);
    solver.solve(&truth.modules, &mut out).unwrap();
    for bone in [BoneId::SPINE, BoneId::SPINE1, BoneId::NECK, BoneId::NECK1] {
        let e = angle_deg(
            out[bone.index()].orientation.into(),
            truth.part(bone).orientation.into(),
        );
        assert!(e < 0.05, "{bone}: {e}°");
    }
    (out, truth)
}

#[test]
fn an_even_trunk_slerps_spine_and_neck_between_sensored_parts_and_fingers_follow_the_hand() {
    // Every spine and neck joint bends alike, so the truth lies on the slerp.
    let bend = DQuat::from_axis_angle(DVec3::new(0.3, 1.0, 0.2).normalize(), 0.25);
    let nod = DQuat::from_axis_angle(DVec3::new(0.1, 1.0, -0.4).normalize(), -0.2);
    let mut local = [DQuat::IDENTITY; BoneId::COUNT];
    local[0] = DQuat::from_rotation_z(0.4);
    for b in [BoneId::SPINE, BoneId::SPINE1, BoneId::SPINE2] {
        local[b.index()] = bend;
    }
    for b in [BoneId::NECK, BoneId::NECK1, BoneId::HEAD] {
        local[b.index()] = nod;
    }
    local[BoneId::RIGHT_HAND.index()] = DQuat::from_rotation_x(0.5);
    let config = SolverConfig {
        trunk: TrunkConfig::even(),
        ..SolverConfig::default()
    };
    let (out, truth) = solve_trunk(&local, 21, config);
    let hand = Quat::from(out[BoneId::RIGHT_HAND.index()].orientation);
    for bone in BoneId::all().filter(|b| b.is_finger()) {
        let parent_side = if bone.get() < 36 {
            BoneId::RIGHT_HAND
        } else {
            BoneId::LEFT_HAND
        };
        let h = Quat::from(out[parent_side.index()].orientation);
        assert!(
            angle_deg(out[bone.index()].orientation.into(), h) < 1e-3,
            "{bone}"
        );
    }
    assert!(angle_deg(hand, truth.part(BoneId::RIGHT_HAND).orientation.into()) < 0.05);
}

/// The turn `shares` of the rotation vector `r`, per axis.
fn share_of(shares: [f32; 3], r: DVec3) -> DQuat {
    DQuat::from_scaled_axis(DVec3::from(shares.map(f64::from)) * r)
}

#[test]
fn the_default_trunk_shares_the_turn_between_its_modules_per_axis() {
    let trunk = TrunkConfig::default();
    // The chest bent forward, leaning right and twisted from the hips; the head nodding and
    // turned from the chest. Every part in between is posed where the model puts it.
    let bend = DVec3::new(0.15, 0.35, 0.3);
    let nod = DVec3::new(-0.1, -0.25, 0.5);
    let mut local = [DQuat::IDENTITY; BoneId::COUNT];
    local[0] = DQuat::from_rotation_z(-0.7);
    for (chain, shares, r) in [
        (
            [BoneId::SPINE, BoneId::SPINE1, BoneId::SPINE2],
            trunk.spine,
            bend,
        ),
        ([BoneId::NECK, BoneId::NECK1, BoneId::HEAD], trunk.neck, nod),
    ] {
        let from_base = [
            share_of(shares[0], r),
            share_of(shares[1], r),
            DQuat::from_scaled_axis(r),
        ];
        let mut previous = DQuat::IDENTITY;
        for (bone, q) in chain.into_iter().zip(from_base) {
            local[bone.index()] = previous.inverse() * q;
            previous = q;
        }
    }
    let (out, _) = solve_trunk(&local, 23, SolverConfig::default());
    // A bend forward: Spine1 goes beyond the chest, whose own joint turns back.
    let pitch = |b: BoneId| {
        let hips = Quat::from(out[BoneId::HIPS.index()].orientation);
        let q = hips.inverse() * Quat::from(out[b.index()].orientation);
        q.to_scaled_axis().y
    };
    assert!(pitch(BoneId::SPINE1) > pitch(BoneId::SPINE2));
    assert!(pitch(BoneId::SPINE2) > pitch(BoneId::SPINE));
}

#[test]
fn a_missing_hips_module_follows_the_chest() {
    let dims = BodyDimensions::default();
    let layout: Vec<BoneId> = DEFAULT_MODULE_LAYOUT[1..].to_vec();
    let mountings = random_mountings(layout.len(), 22);
    let suit = VirtualSuit::new(
        standing(&dims, 0.0),
        dims.clone(),
        layout.clone(),
        &mountings,
    );
    let mut solver = Solver::new(dims, &layout, 120.0, SolverConfig::default()).unwrap();
    solver
        .calibrate(&frame(&suit, 0).modules, CalibrationPose::NPose)
        .unwrap();
    let mut out = empty_parts();
    solver.solve(&frame(&suit, 1).modules, &mut out).unwrap();
    let chest = Quat::from(out[BoneId::SPINE2.index()].orientation);
    for b in [BoneId::HIPS, BoneId::SPINE, BoneId::SPINE1] {
        assert!(angle_deg(out[b.index()].orientation.into(), chest) < 1e-3);
    }
}

#[test]
fn a_trunk_share_out_of_range_is_refused() {
    let mut trunk = TrunkConfig::default();
    trunk.neck[1][2] = f32::NAN;
    let config = SolverConfig {
        trunk,
        ..SolverConfig::default()
    };
    let layout = DEFAULT_MODULE_LAYOUT.to_vec();
    let e = Solver::new(BodyDimensions::default(), &layout, 120.0, config).unwrap_err();
    assert!(e.to_string().contains("trunk.neck[1][2]"), "{e}");
}
