//! A jump forward: while both feet are off the floor the hips module is in free fall, the feet
//! can say nothing of the root, and the root flies on what the hips module measures, up with
//! the jump and on at its take-off speed; once a foot is down again the floor rule holds.

mod common;

use common::{RATE_HZ, empty_parts, frame, frames_in, suit_and_solver};
use glam::{DQuat, DVec3, Quat, Vec3};
use mocap_core::{BodyDimensions, BoneId, STANDARD_GRAVITY_M_S2};
use mocap_sim::{Motion, Pose, leg_ik};
use mocap_solver::ContactConfig;

const HOLD_S: f64 = 2.0;
/// The hips sink this far on bent knees before the jump and after the landing.
const CROUCH_M: f64 = 0.12;
const CROUCH_S: f64 = 0.6;
/// From the crouch to take-off at `TAKE_OFF_M_S`, legs straight.
const PUSH_S: f64 = 0.25;
const TAKE_OFF_M_S: f64 = 1.4;
/// From touch-down to the crouch, and then standing up.
const LAND_S: f64 = 0.3;
const RISE_S: f64 = 0.6;
/// Standing after the jump.
const AFTER_S: f64 = 1.0;

fn g_m_s2() -> f64 {
    f64::from(STANDARD_GRAVITY_M_S2)
}

fn flight_s() -> f64 {
    2.0 * TAKE_OFF_M_S / g_m_s2()
}

/// The quintic with position, velocity and acceleration `a` at 0 and `b` at `d_s`, at `t_s`.
fn quintic(a: [f64; 3], b: [f64; 3], d_s: f64, t_s: f64) -> f64 {
    let [p0, v0, a0] = a;
    let [p1, v1, a1] = b;
    let s = (t_s / d_s).clamp(0.0, 1.0);
    let (v0, v1, a0, a1) = (v0 * d_s, v1 * d_s, a0 * d_s * d_s, a1 * d_s * d_s);
    let (s2, s3) = (s * s, s * s * s);
    let (s4, s5) = (s3 * s, s3 * s2);
    p0 * (1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5)
        + v0 * (s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5)
        + a0 * 0.5 * (s2 - 3.0 * s3 + 3.0 * s4 - s5)
        + p1 * (10.0 * s3 - 15.0 * s4 + 6.0 * s5)
        + v1 * (-4.0 * s3 + 7.0 * s4 - 3.0 * s5)
        + a1 * 0.5 * (s3 - 2.0 * s4 + s5)
}

/// Stands, crouches, jumps forward (hips at `FORWARD_M_S` in the air, the straight legs swinging
/// from behind the hips to ahead of them), lands into a crouch and stands up over the feet. The
/// hips' path is C² throughout, so the hips module's specific force is continuous: 1 g standing,
/// 0 in the air. Planted feet stay where they are.
#[allow(
    clippy::struct_field_names,
    reason = "lengths in metres, units in the names"
)]
struct Jump {
    hips_z_m: f64,
    thigh_m: f64,
    shank_m: f64,
    /// How far the body turns about the vertical in the air, rad (a half turn: π).
    turn_rad: f64,
    /// How far the feet are off the floor at take-off, m: they leave it [`EARLY_S`] before, while
    /// the hips still push up (as in the CMU jump `13_42`), and come back to straight legs in the
    /// first half of the flight.
    early_lift_m: f64,
}

/// How long before take-off the feet leave the floor when they leave it early (three frames).
const EARLY_S: f64 = 0.025;
/// The feet's upward speed relative to the straight legs at take-off when they leave early, m/s.
const EARLY_LIFT_M_S: f64 = 1.0;

/// The hips' forward speed in the air, m/s; they gain it over the push and lose it over the
/// landing, so the feet are `forward_m_s · PUSH_S / 2` behind at take-off and as far ahead at
/// touch-down.
const FORWARD_M_S: f64 = 0.8;

impl Jump {
    /// The hips' turn about the vertical at `t_s`: none before take-off, all of `turn_rad` from
    /// touch-down on, at rest at both ends.
    fn yaw_rad(&self, t_s: f64) -> f64 {
        quintic(
            [0.0; 3],
            [self.turn_rad, 0.0, 0.0],
            flight_s(),
            t_s - Self::take_off_s(),
        )
    }

    /// How far the feet are lifted from where the legs would put them at `t_s`, m (see
    /// `early_lift_m`).
    fn early_lift_m(&self, t_s: f64) -> f64 {
        let (up, r) = (Self::take_off_s(), self.early_lift_m);
        if r == 0.0 || t_s < up - EARLY_S {
            0.0
        } else if t_s < up {
            quintic(
                [0.0; 3],
                [r, EARLY_LIFT_M_S, 0.0],
                EARLY_S,
                t_s - (up - EARLY_S),
            )
        } else {
            quintic(
                [r, EARLY_LIFT_M_S, 0.0],
                [0.0; 3],
                flight_s() / 2.0,
                t_s - up,
            )
        }
    }

    fn take_off_s() -> f64 {
        HOLD_S + CROUCH_S + PUSH_S
    }

    fn touch_down_s() -> f64 {
        Self::take_off_s() + flight_s()
    }

    fn end_s() -> f64 {
        Self::touch_down_s() + LAND_S + RISE_S + AFTER_S
    }

    fn leg_m(&self) -> f64 {
        self.thigh_m + self.shank_m
    }

    /// How far the feet are behind the hips at take-off (ahead at touch-down), m.
    fn reach_m() -> f64 {
        FORWARD_M_S * PUSH_S / 2.0
    }

    /// How much lower than standing the hips are with straight legs reaching that far, m.
    fn dip_m(&self) -> f64 {
        self.leg_m() - (self.leg_m().powi(2) - Self::reach_m().powi(2)).sqrt()
    }

    /// The hips' height above standing and their forward position, m; and the ankles' forward
    /// offset from the hip joints and their drop below them, m.
    fn at(&self, t_s: f64) -> (f64, f64, f64, f64) {
        let (up, down) = (Self::take_off_s(), Self::touch_down_s());
        let (reach, dip) = (Self::reach_m(), self.dip_m());
        let rest = [0.0; 3];
        let crouched = [-CROUCH_M, 0.0, 0.0];
        let air_x = 2.0 * reach + FORWARD_M_S * flight_s();
        let (lift, x, feet_x) = if t_s < HOLD_S {
            (0.0, 0.0, 0.0)
        } else if t_s < up - PUSH_S {
            (quintic(rest, crouched, CROUCH_S, t_s - HOLD_S), 0.0, 0.0)
        } else if t_s < up {
            let t = t_s - (up - PUSH_S);
            let lift = quintic(crouched, [-dip, TAKE_OFF_M_S, -g_m_s2()], PUSH_S, t);
            let x = quintic([0.0; 3], [reach, FORWARD_M_S, 0.0], PUSH_S, t);
            (lift, x, 0.0)
        } else if t_s < down {
            let tau = t_s - up;
            let lift = -dip + TAKE_OFF_M_S * tau - 0.5 * g_m_s2() * tau * tau;
            let x = reach + FORWARD_M_S * tau;
            // The feet leave and land at rest in the world: relative to the hips they move back
            // at the hips' speed at both ends, swinging forward in between.
            let relative = quintic(
                [-reach, -FORWARD_M_S, 0.0],
                [reach, -FORWARD_M_S, 0.0],
                flight_s(),
                tau,
            );
            (lift, x, x + relative)
        } else if t_s < down + LAND_S {
            let t = t_s - down;
            let lift = quintic([-dip, -TAKE_OFF_M_S, -g_m_s2()], crouched, LAND_S, t);
            let x = quintic(
                [air_x - reach, FORWARD_M_S, 0.0],
                [air_x, 0.0, 0.0],
                LAND_S,
                t,
            );
            (lift, x, air_x)
        } else {
            let lift = quintic(crouched, rest, RISE_S, t_s - down - LAND_S);
            (lift, air_x, air_x)
        };
        let forward = feet_x - x;
        let below = if (up..down).contains(&t_s) {
            // Straight legs in the air.
            (self.leg_m().powi(2) - forward * forward).sqrt()
        } else {
            self.leg_m() + lift
        } - self.early_lift_m(t_s);
        (lift, x, forward, below)
    }
}

impl Motion for Jump {
    fn pose(&self, t_s: f64) -> Pose {
        let (lift, x, forward, below) = self.at(t_s);
        let yaw = DQuat::from_rotation_z(self.yaw_rad(t_s));
        // The ankle's place in the turned hips' frame.
        let (thigh, shank) = leg_ik(
            DVec3::ZERO,
            yaw.inverse() * DVec3::new(forward, 0.0, -below),
            DVec3::X,
            self.thigh_m,
            self.shank_m,
        );
        let mut r = [DQuat::IDENTITY; BoneId::COUNT];
        r[0] = yaw;
        for legs in [
            [BoneId::RIGHT_UP_LEG, BoneId::RIGHT_LEG, BoneId::RIGHT_FOOT],
            [BoneId::LEFT_UP_LEG, BoneId::LEFT_LEG, BoneId::LEFT_FOOT],
        ] {
            for (bone, q) in legs
                .into_iter()
                .zip([thigh, thigh.inverse() * shank, shank.inverse()])
            {
                r[bone.index()] = q;
            }
        }
        Pose {
            root_position_m: DVec3::new(x, 0.0, self.hips_z_m + lift),
            local_rotations: r,
        }
    }
}

/// Foot contact with flight switched off: the lowest foot always on the floor.
fn without_flight() -> ContactConfig {
    ContactConfig {
        airborne_below_g: 0.0,
        ..ContactConfig::default()
    }
}

/// The worst height and horizontal error of the solved hips over a jump turning `turn_rad` in
/// the air, and the error at the end, m; and the largest horizontal specific force the hips
/// module reads in the air, g.
fn jump_errors(contact: ContactConfig, turn_rad: f64, early_lift_m: f64) -> (f32, f32, f32, f32) {
    let dims = BodyDimensions::default();
    let motion = Jump {
        hips_z_m: f64::from(dims.offset(BoneId::HIPS).z),
        thigh_m: f64::from(dims.segment_length(BoneId::LEFT_LEG)),
        shank_m: f64::from(dims.segment_length(BoneId::LEFT_FOOT)),
        turn_rad,
        early_lift_m,
    };
    let (suit, mut solver) = suit_and_solver(motion, contact, 5);
    let mut out = empty_parts();
    let (mut offset, mut worst_z_m, mut worst_xy_m) = (None::<Vec3>, 0.0f32, 0.0f32);
    let (mut end_error_m, mut sideways_g) = (0.0, 0.0f32);
    let air = frames_in(Jump::take_off_s())..frames_in(Jump::touch_down_s());
    for k in 0..frames_in(Jump::end_s()) {
        let f = frame(&suit, k);
        assert!(solver.solve(&f.modules, &mut out).is_ok());
        if air.contains(&k) {
            let hips = f.modules.iter().find(|m| m.bone == BoneId::HIPS).unwrap();
            let force = Quat::from(hips.orientation) * Vec3::from(hips.accel_g);
            sideways_g = sideways_g.max(force.truncate().length());
        }
        if (k as f64) < (HOLD_S - 0.5) * RATE_HZ {
            continue;
        }
        let (hips, truth) = (
            Vec3::from(out[0].position_m),
            Vec3::from(f.parts[0].position_m),
        );
        let e = hips - truth - *offset.get_or_insert(hips - truth);
        worst_z_m = worst_z_m.max(e.z.abs());
        worst_xy_m = worst_xy_m.max(e.truncate().length());
        end_error_m = e.length();
    }
    (worst_z_m, worst_xy_m, end_error_m, sideways_g)
}

#[test]
fn a_jump_leaves_the_floor_and_flies_on_the_hips_module() {
    let apex_m = TAKE_OFF_M_S * TAKE_OFF_M_S / (2.0 * g_m_s2());
    let (z_m, xy_m, end_m, _) = jump_errors(ContactConfig::default(), 0.0, 0.0);
    eprintln!(
        "apex {apex_m:.3} m: worst height error {z_m:.4} m, horizontal {xy_m:.4} m, at the end \
         {end_m:.4} m"
    );
    assert!(z_m < 0.02, "the solved hips' height is off by {z_m} m");
    // The body flies only once it is 3 cm above what the floor rule gives (a pelvis module's
    // lever arm in fast turns can lift a fall from the floor a centimetre or two): over the
    // take-off's first frames the lifting feet still carry the hips, within the inertial bound.
    assert!(xy_m < 0.02, "the hips drifted {xy_m} m sideways");
    assert!(end_m < 0.02, "the hips end {end_m} m off");
    // Without flight the lowest foot stays on the floor: the hips miss the whole jump, and the
    // swinging feet hold them back.
    let (z_m, xy_m, _, _) = jump_errors(without_flight(), 0.0, 0.0);
    eprintln!("without flight: worst height error {z_m:.4} m, horizontal {xy_m:.4} m");
    #[allow(clippy::cast_possible_truncation, reason = "an apex in metres")]
    let apex = apex_m as f32;
    assert!(z_m > 0.9 * apex, "{z_m} m");
    assert!(xy_m > 0.1, "{xy_m} m");
}

#[test]
fn a_jump_with_a_half_turn_flies_on_the_vertical_force_alone() {
    // Turning in the air swings the hips module about the hips: it reads far more than the free
    // fall threshold sideways, and only the vertical part says the body is falling.
    let (z_m, xy_m, end_m, sideways_g) =
        jump_errors(ContactConfig::default(), std::f64::consts::PI, 0.0);
    eprintln!(
        "half turn: sideways reading up to {sideways_g:.2} g; worst height error {z_m:.4} m, \
         horizontal {xy_m:.4} m, at the end {end_m:.4} m"
    );
    assert!(sideways_g > 1.0, "{sideways_g} g");
    assert!(z_m < 0.02, "the solved hips' height is off by {z_m} m");
    // The root flies on the hips module's horizontal reading, which here is mostly the module's
    // own swing about the hips (solver.md, *Flight*): it carries the root some 9 cm sideways.
    assert!(xy_m < 0.15, "the hips drifted {xy_m} m sideways");
    assert!(end_m < 0.15, "the hips end {end_m} m off");
    // Without flight the hips miss the jump.
    let (grounded_z_m, _, _, _) = jump_errors(without_flight(), std::f64::consts::PI, 0.0);
    assert!(grounded_z_m > 0.09, "{grounded_z_m} m");
}

#[test]
fn feet_that_leave_the_floor_before_the_push_ends_do_not_hold_the_take_off_back() {
    // The feet leave the floor three frames before the hips stop pushing, and are 3 cm up at
    // take-off. Over those frames the floor rule, which keeps the lowest foot on the floor, stops
    // rising while the hips module still reads the push. The fall should start from the height
    // and at the speed the hips module has carried the root to since the floor rule stopped
    // following it; with the floor rule's height and speed, the hips were 80 mm off in height and
    // 36 mm horizontally. Most of the 30 mm left is the fall's starting speed, short of the hips'
    // by the module's readings lagging the push's sharp end.
    let (z_m, xy_m, end_m, _) = jump_errors(ContactConfig::default(), 0.0, 0.03);
    eprintln!(
        "feet off early: worst height error {z_m:.4} m, horizontal {xy_m:.4} m, at the end \
         {end_m:.4} m"
    );
    assert!(z_m < 0.04, "the solved hips' height is off by {z_m} m");
    assert!(xy_m < 0.01, "the hips drifted {xy_m} m sideways");
    assert!(end_m < 0.01, "the hips end {end_m} m off");
}
