//! The defaults a topology file starts from, and where each number comes from.
//!
//! "Thesis" is the UC Riverside rendezvous thesis (seed 001); "assumption" marks a number
//! the thesis does not give, chosen to be plausible for the hardware and to be tuned.

use super::model::{
    Backoff, CameraParams, Field, GiveUp, Intensity, Policy, RadioParams, Restart, RobotKind,
    RobotParams, SteerParams, Supervision,
};
use nalgebra::Point2;

/// Control period of ideal robots when the file gives none (they have no command period
/// of their own). An assumption: fast enough that a point's steps are small.
pub const IDEAL_CONTROL_PERIOD_S: f64 = 0.01;

/// The camera's default height keeps the field's farthest edge at most this fraction
/// short of the image's edge: it reaches 90% of the way from the principal point to the
/// nearer image border, in x and in y.
pub const CAMERA_MARGIN: f64 = 0.1;

impl RobotParams {
    /// An iRobot Create.
    pub fn create() -> Self {
        RobotParams {
            kind: RobotKind::Create,
            // The body is about 34 cm across. Body, wheel base, counts and wheel diameter
            // are the iRobot Create 2 Open Interface specification's figures: the thesis
            // gives none for its (original) Create.
            body_radius_m: 0.17,
            wheel_base_m: 0.235,
            // Thesis 4.1.2: velocity range -500 to 500 mm/s.
            max_wheel_speed_m_s: 0.5,
            // Assumption: the thesis gives no acceleration limit.
            max_wheel_accel_m_s2: 1.0,
            // Thesis 4.1.2: commands refresh rate 15 ms.
            command_period_s: 0.015,
            counts_per_rev: 508.8,
            wheel_diameter_m: 0.072,
            // Assumptions: thesis 4.1.4 says only that the encoders are "inefficient".
            encoder_noise: 0.01,
            wheel_slip: 0.01,
            // Assumption: thesis 4.1.4 says a bumped robot takes no new commands, not for how
            // long; 0 keeps that fault off unless a file asks for it.
            bump_ignore_s: 0.0,
            // Thesis 4.2.2 names the Bluetooth delay; the numbers are assumptions.
            radio: RadioParams {
                delay_s: 0.02,
                jitter_s: 0.005,
                loss: 0.01,
            },
            steer: SteerParams::default(),
        }
    }

    /// A Nomad 200 (seed 000's robot).
    pub fn nomad200() -> Self {
        let inch = 0.0254;
        RobotParams {
            kind: RobotKind::Nomad200,
            // Seed 000: "a Nomad 200 robot is cylindric in shape", radius 9.0 in.
            body_radius_m: 9.0 * inch,
            // Nomadic Technologies' published figures: translation up to about 20 in/s
            // (some list 24), the wheels steering at about 60 deg/s. The accelerations
            // are assumptions for a 60 kg base.
            max_wheel_speed_m_s: 20.0 * inch,
            max_wheel_accel_m_s2: 30.0 * inch,
            steer: SteerParams {
                max_rate_rad_s: 60f64.to_radians(),
                max_accel_rad_s2: 120f64.to_radians(),
            },
            // An assumption: its onboard loop takes a command every 50 ms.
            command_period_s: 0.05,
            // An assumption: 1% of the distance (the Nomad integrates its own
            // translation and steering encoders into its pose).
            encoder_noise: 0.01,
            wheel_slip: 0.0,
            bump_ignore_s: 0.0,
            // The program runs on the robot: no link between it and its wheels.
            radio: RadioParams {
                delay_s: 0.0,
                jitter_s: 0.0,
                loss: 0.0,
            },
            // Unused by a synchronous drive.
            ..RobotParams::create()
        }
    }

    /// An ideal point robot (`x' = u`): no body, no limits, no noise. It takes a command
    /// every `command_period_s` (the run's control period).
    pub fn ideal(command_period_s: f64) -> Self {
        let create = RobotParams::create();
        RobotParams {
            kind: RobotKind::Ideal,
            body_radius_m: 0.0,
            max_wheel_speed_m_s: f64::INFINITY,
            max_wheel_accel_m_s2: f64::INFINITY,
            command_period_s,
            encoder_noise: 0.0,
            wheel_slip: 0.0,
            bump_ignore_s: 0.0,
            radio: RadioParams {
                delay_s: 0.0,
                jitter_s: 0.0,
                loss: 0.0,
            },
            // Irrelevant to a point, but finite so that odometry arithmetic stays finite.
            ..create
        }
    }

    /// The defaults of a robot kind (`command_period_s` is used by ideal robots only).
    pub fn defaults(kind: RobotKind, command_period_s: f64) -> Self {
        match kind {
            RobotKind::Create => RobotParams::create(),
            RobotKind::Nomad200 => RobotParams::nomad200(),
            RobotKind::Ideal => RobotParams::ideal(command_period_s),
        }
    }
}

impl CameraParams {
    /// The lab's Logitech C600 webcam (thesis 4.3), over the centre of `field` and high
    /// enough to see all of it with a margin.
    ///
    /// Thesis 4.3.2 gives the 1600x1200 resolution; 4.3.3 lists the error sources (lighting,
    /// skew from a badly fixed mount, limited view, frame lag, blur) without numbers, so
    /// every other value is an assumption for a webcam of that class.
    pub fn logitech_c600(field: &Field) -> Self {
        let mut c = Self::c600_at(field_centre(field), 1.0);
        c.height_m = c.height_to_see(field);
        c
    }

    /// The C600 of [`Self::logitech_c600`] at `position`, `height_m` up.
    fn c600_at(position: Point2<f64>, height_m: f64) -> Self {
        CameraParams {
            enabled: true,
            position,
            height_m,
            width_px: 1600,
            height_px: 1200,
            // About 60 degrees horizontal field of view.
            fx_px: 1400.0,
            fy_px: 1400.0,
            cx_px: 800.0,
            cy_px: 600.0,
            // Mild barrel distortion.
            k1: -0.05,
            k2: 0.01,
            k3: 0.0,
            p1: 0.0,
            p2: 0.0,
            // "Skewed due to improper fixture" (4.3.3): a degree or so.
            tilt_roll_rad: 1f64.to_radians(),
            tilt_pitch_rad: 0.5f64.to_radians(),
            pixel_noise_px: 0.5,
            // A printed ArToolkit pattern (figure 4.1) that fits on a Create's lid.
            marker_size_m: 0.15,
            frame_rate_hz: 15.0,
            latency_s: 0.1,
            exposure_s: 0.02,
            dropout_base: 0.02,
            blur_limit_px: 12.0,
            lights_off: Vec::new(),
        }
    }

    /// The same camera with no errors: no noise, latency, distortion, tilt, blur or
    /// dropouts.
    fn without_errors(self) -> Self {
        CameraParams {
            k1: 0.0,
            k2: 0.0,
            k3: 0.0,
            p1: 0.0,
            p2: 0.0,
            tilt_roll_rad: 0.0,
            tilt_pitch_rad: 0.0,
            pixel_noise_px: 0.0,
            latency_s: 0.0,
            dropout_base: 0.0,
            blur_limit_px: f64::INFINITY,
            ..self
        }
    }

    /// A camera with no errors: no noise, latency, distortion, tilt, blur or dropouts, a
    /// frame every control period, and the whole field in view (C600 intrinsics).
    pub fn perfect(field: &Field, control_period_s: f64) -> Self {
        CameraParams {
            frame_rate_hz: 1.0 / control_period_s,
            exposure_s: 0.0,
            ..CameraParams::logitech_c600(field).without_errors()
        }
    }

    /// The lab's Logitech C600 with an ideal lens and mount, `height_m` above
    /// `position`: no noise, latency, distortion, tilt, blur or dropouts; 30 frames a
    /// second of 1/60 s, 10 cm markers. What a test of the camera's geometry starts
    /// from (the camera's and the recorder's).
    pub fn ideal_c600(position: Point2<f64>, height_m: f64) -> Self {
        CameraParams {
            marker_size_m: 0.1,
            frame_rate_hz: 30.0,
            exposure_s: 1.0 / 60.0,
            ..Self::c600_at(position, height_m).without_errors()
        }
    }

    /// The height at which this camera, at its `position` and with its intrinsics, sees
    /// all of `field` with [`CAMERA_MARGIN`] to spare (pinhole model, no tilt).
    /// Infinite if the principal point is on or outside the image's edge.
    pub fn height_to_see(&self, field: &Field) -> f64 {
        let dx = (field.max.x - self.position.x)
            .abs()
            .max((self.position.x - field.min.x).abs());
        let dy = (field.max.y - self.position.y)
            .abs()
            .max((self.position.y - field.min.y).abs());
        let room_x = self.cx_px.min(f64::from(self.width_px) - self.cx_px) * (1.0 - CAMERA_MARGIN);
        let room_y = self.cy_px.min(f64::from(self.height_px) - self.cy_px) * (1.0 - CAMERA_MARGIN);
        if room_x <= 0.0 || room_y <= 0.0 {
            return f64::INFINITY;
        }
        (dx * self.fx_px / room_x).max(dy * self.fy_px / room_y)
    }
}

/// The centre of a field.
pub fn field_centre(field: &Field) -> Point2<f64> {
    nalgebra::center(&field.min, &field.max)
}

/// The built-in restart policy of an agent or the camera: restart after a failure at
/// once (a rejoining robot should lose as little as possible), then back off.
pub const DEFAULT_POLICY: Policy = Policy {
    restart: Restart::OnFailure,
    backoff: Backoff {
        first_s: 0.0,
        next_s: 0.1,
        factor: 2.0,
        max_s: 5.0,
        reset_after_s: 10.0,
    },
    intensity: Intensity {
        max_restarts: 10,
        window_s: 60.0,
    },
    on_give_up: GiveUp::Continue,
};

/// The built-in policy of the world: as the others, but without a world there is no
/// run, so giving it up ends the run.
pub const DEFAULT_WORLD_POLICY: Policy = Policy {
    on_give_up: GiveUp::EndRun,
    ..DEFAULT_POLICY
};

/// A replay's policy: never restarted by itself.
pub const REPLAY_POLICY: Policy = Policy {
    restart: Restart::Never,
    ..DEFAULT_POLICY
};

/// Every process with its built-in policy.
pub fn default_supervision(robot_ids: impl IntoIterator<Item = u32>) -> Supervision {
    Supervision {
        world: DEFAULT_WORLD_POLICY,
        camera: DEFAULT_POLICY,
        recorder: DEFAULT_POLICY,
        agents: robot_ids
            .into_iter()
            .map(|id| (id, DEFAULT_POLICY))
            .collect(),
    }
}
