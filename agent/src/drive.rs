//! From the single-integrator command `u` to the Create's wheel speeds.
//!
//! The laws treat a robot as a point that moves as commanded (`x' = u`). A
//! differential-drive robot cannot move sideways, but a point `L` ahead of its
//! axle can: with `p = x + L (cos theta, sin theta)`,
//! `p' = (v cos theta - L omega sin theta, v sin theta + L omega cos theta)`,
//! and solving `p' = u` gives the thesis' conversion (section 2.2)
//!
//! ```text
//! v     =  u_x cos theta + u_y sin theta
//! omega = (-u_x sin theta + u_y cos theta) / L
//! ```
//!
//! So the conversion is exact for the look-ahead point ([`lookahead_point`]).
//! The agent still feeds the law the robot's centre, as the thesis does: the
//! regions and the distance to the optimum are about where the robot is, and fed
//! the point ahead, the law would bring that point, not the robot, to the optimum.
//! The centre moves with the forward part `v` of the command and turns towards it;
//! it settles where the law wants it, with the point `L` ahead wherever it faced.
//!
//! [`wheel_speeds`] then splits `(v, omega)` between the wheels and saturates
//! them without changing the turn.

use nalgebra::{Isometry2, Point2, Vector2};

/// Smallest look-ahead used (m): `L <= 0` would make `omega` infinite.
pub const MIN_LOOKAHEAD_M: f64 = 1e-3;

/// A unicycle command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Unicycle {
    /// Forward speed (m/s).
    pub v_m_s: f64,
    /// Turn rate, counter-clockwise (rad/s).
    pub omega_rad_s: f64,
}

/// A differential-drive command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelSpeeds {
    /// Left wheel speed (m/s, forward positive).
    pub left_m_s: f64,
    /// Right wheel speed (m/s, forward positive).
    pub right_m_s: f64,
}

/// The point `L` ahead of the pose along its heading (`L` clamped as in
/// [`unicycle`]).
pub fn lookahead_point(pose: &Isometry2<f64>, lookahead_m: f64) -> Point2<f64> {
    pose * Point2::new(clamp_lookahead(lookahead_m), 0.0)
}

/// `u` (m/s, floor frame) to `(v, omega)` for a robot heading `heading_rad`,
/// with look-ahead `L = lookahead_m`. `L` below [`MIN_LOOKAHEAD_M`] (or not
/// finite) is clamped to it; a non-finite `u` or heading gives a stop.
pub fn unicycle(u: &Vector2<f64>, heading_rad: f64, lookahead_m: f64) -> Unicycle {
    if !(u.x.is_finite() && u.y.is_finite() && heading_rad.is_finite()) {
        return Unicycle::default();
    }
    let (sin, cos) = heading_rad.sin_cos();
    Unicycle {
        v_m_s: u.x * cos + u.y * sin,
        omega_rad_s: (-u.x * sin + u.y * cos) / clamp_lookahead(lookahead_m),
    }
}

fn clamp_lookahead(lookahead_m: f64) -> f64 {
    if lookahead_m.is_finite() {
        lookahead_m.max(MIN_LOOKAHEAD_M)
    } else {
        MIN_LOOKAHEAD_M
    }
}

/// `left = v - omega b/2`, `right = v + omega b/2` for wheel base
/// `b = wheel_base_m`, then both scaled by the same factor so that neither
/// exceeds `max_wheel_speed_m_s`: the ratio of the wheels, hence the turn
/// radius, is kept and only the speed along the path drops.
///
/// A non-finite command, or a limit that is not positive and finite, gives a
/// stop; a negative or non-finite wheel base is taken as 0 (turning in place is
/// then impossible and `omega` is dropped).
pub fn wheel_speeds(
    command: &Unicycle,
    wheel_base_m: f64,
    max_wheel_speed_m_s: f64,
) -> WheelSpeeds {
    let (v, omega) = (command.v_m_s, command.omega_rad_s);
    let limit_ok = max_wheel_speed_m_s.is_finite() && max_wheel_speed_m_s > 0.0;
    if !(v.is_finite() && omega.is_finite() && limit_ok) {
        return WheelSpeeds::default();
    }
    let half_base = if wheel_base_m.is_finite() {
        wheel_base_m.max(0.0) / 2.0
    } else {
        0.0
    };
    let (left, right) = (v - omega * half_base, v + omega * half_base);
    let largest = left.abs().max(right.abs());
    let scale = if largest > max_wheel_speed_m_s {
        max_wheel_speed_m_s / largest
    } else {
        1.0
    };
    WheelSpeeds {
        left_m_s: left * scale,
        right_m_s: right * scale,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn unicycle_hand_values() {
        // Heading along +x: u_x is speed, u_y turns.
        let c = unicycle(&Vector2::new(0.3, 0.1), 0.0, 0.2);
        assert!(close(c.v_m_s, 0.3) && close(c.omega_rad_s, 0.5), "{c:?}");
        // Heading +y: u_x becomes a clockwise turn.
        let c = unicycle(&Vector2::new(0.3, 0.1), FRAC_PI_2, 0.2);
        assert!(close(c.v_m_s, 0.1) && close(c.omega_rad_s, -1.5), "{c:?}");
        // 30 degrees.
        let t = 30f64.to_radians();
        let c = unicycle(&Vector2::new(1.0, 2.0), t, 0.5);
        assert!(close(c.v_m_s, t.cos() + 2.0 * t.sin()));
        assert!(close(c.omega_rad_s, (-t.sin() + 2.0 * t.cos()) / 0.5));
    }

    #[test]
    fn lookahead_point_moves_as_commanded() {
        // Integrate the unicycle with small steps: the look-ahead point's
        // velocity is u, to first order in the step.
        let u = Vector2::new(-0.2, 0.15);
        let l = 0.17;
        let dt = 1e-6;
        for heading in [0.0, 1.0, 2.5, -2.0] {
            let pose = Isometry2::new(Vector2::new(0.4, -0.3), heading);
            let c = unicycle(&u, heading, l);
            let next = Isometry2::new(
                pose.translation.vector + Vector2::new(heading.cos(), heading.sin()) * c.v_m_s * dt,
                heading + c.omega_rad_s * dt,
            );
            let p_dot = (lookahead_point(&next, l) - lookahead_point(&pose, l)) / dt;
            assert!((p_dot - u).norm() < 1e-5, "{p_dot:?} at {heading}");
        }
    }

    #[test]
    fn non_positive_lookahead_is_clamped() {
        let c = unicycle(&Vector2::new(0.0, 0.01), 0.0, 0.0);
        assert!(close(c.omega_rad_s, 0.01 / MIN_LOOKAHEAD_M));
        let c = unicycle(&Vector2::new(0.0, 0.01), 0.0, f64::NAN);
        assert!(c.omega_rad_s.is_finite());
        assert_eq!(
            unicycle(&Vector2::new(f64::NAN, 0.0), 0.0, 0.1),
            Unicycle::default()
        );
    }

    #[test]
    fn wheel_speeds_unsaturated() {
        let w = wheel_speeds(
            &Unicycle {
                v_m_s: 0.2,
                omega_rad_s: 1.0,
            },
            0.26,
            0.5,
        );
        assert!(
            close(w.left_m_s, 0.2 - 0.13) && close(w.right_m_s, 0.2 + 0.13),
            "{w:?}"
        );
    }

    #[test]
    fn saturation_keeps_the_turn_ratio() {
        let cmd = Unicycle {
            v_m_s: 0.8,
            omega_rad_s: 2.0,
        };
        let w = wheel_speeds(&cmd, 0.26, 0.5);
        // Unsaturated: 0.54 and 1.06; the right wheel hits the limit.
        assert!(close(w.right_m_s, 0.5), "{w:?}");
        assert!(close(w.left_m_s / w.right_m_s, 0.54 / 1.06), "{w:?}");
        // Reverse and turning in place saturate symmetrically.
        let w = wheel_speeds(
            &Unicycle {
                v_m_s: -2.0,
                omega_rad_s: 0.0,
            },
            0.26,
            0.5,
        );
        assert!(close(w.left_m_s, -0.5) && close(w.right_m_s, -0.5));
        let w = wheel_speeds(
            &Unicycle {
                v_m_s: 0.0,
                omega_rad_s: -10.0,
            },
            0.26,
            0.5,
        );
        assert!(close(w.left_m_s, 0.5) && close(w.right_m_s, -0.5));
    }

    #[test]
    fn bad_commands_stop() {
        let stop = WheelSpeeds::default();
        let cmd = Unicycle {
            v_m_s: 0.1,
            omega_rad_s: 0.0,
        };
        assert_eq!(wheel_speeds(&cmd, 0.26, 0.0), stop);
        assert_eq!(wheel_speeds(&cmd, 0.26, f64::NAN), stop);
        let nan = Unicycle {
            v_m_s: f64::NAN,
            omega_rad_s: 0.0,
        };
        assert_eq!(wheel_speeds(&nan, 0.26, 0.5), stop);
        // No wheel base: no turn, but the forward speed is kept.
        let w = wheel_speeds(
            &Unicycle {
                v_m_s: 0.1,
                omega_rad_s: 3.0,
            },
            -1.0,
            0.5,
        );
        assert!(close(w.left_m_s, 0.1) && close(w.right_m_s, 0.1));
    }
}
