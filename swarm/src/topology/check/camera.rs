//! `[camera]`: the starting camera (perfect or the C600), its overrides, and the
//! default height that sees the whole field.

use super::units::{show, Dim, Rule};
use super::{Checker, Span};
use crate::topology::limits::*;
use crate::topology::model::*;
use crate::topology::raw::*;

impl Checker<'_> {
    /// The camera, with its default height in range. `field_span` is the `[field]` table,
    /// when `field` is the file's (not a stand-in).
    pub(super) fn camera(
        &mut self,
        raw: Option<&S<RawCamera>>,
        kind: RobotKind,
        field: &Field,
        timing: &Timing,
        physics_hz: Option<f64>,
        field_span: Option<Span>,
    ) -> Option<CameraParams> {
        let mut c = self.camera_params(raw, kind, field, timing, physics_hz)?;
        let written = raw.is_some_and(|r| r.get_ref().height.is_some());
        let h = c.height_m;
        if written || (h.is_finite() && (MIN_LENGTH_M..=MAX_LENGTH_M).contains(&h)) {
            return Some(c);
        }
        if !c.enabled {
            // A disabled camera images nothing: its height only has to be a number.
            c.height_m = MAX_LENGTH_M;
            return Some(c);
        }
        // The height that sees the whole field is out of range: a principal point at the
        // image's very edge, or a field too big for the lens.
        let r = raw.map(|r| r.get_ref());
        let principal = r.and_then(|r| r.principal_px.as_ref()).map(|p| p.span());
        let span = principal
            .clone()
            .or_else(|| r.and_then(|r| r.focal_px.as_ref()).map(|f| f.span()))
            .or_else(|| r.and_then(|r| r.resolution.as_ref()).map(|f| f.span()))
            .or_else(|| raw.map(|r| r.span()))
            .or(field_span)?;
        let hint = if principal.is_some() {
            ", or move principal_px away from the image's edge"
        } else {
            ""
        };
        let bound = if h < MIN_LENGTH_M {
            format!(
                "less than the {} a length must be",
                self.show_len(MIN_LENGTH_M)
            )
        } else {
            format!(
                "more than the {} a length may be",
                self.show_len(MAX_LENGTH_M)
            )
        };
        self.err(
            &span,
            format!(
                "camera: the default height, which sees the whole field, would be {}, {bound}; give camera.height (a lower camera sees part of the field){hint}",
                self.show_len(h)
            ),
        );
        None
    }

    fn camera_params(
        &mut self,
        raw: Option<&S<RawCamera>>,
        kind: RobotKind,
        field: &Field,
        timing: &Timing,
        physics_hz: Option<f64>,
    ) -> Option<CameraParams> {
        let Some(raw) = raw else {
            return Some(match kind {
                RobotKind::Ideal => CameraParams::perfect(field, timing.control_period_s),
                RobotKind::Create | RobotKind::Nomad200 => CameraParams::logitech_c600(field),
            });
        };
        let r = raw.get_ref();
        // An empty [camera] is the same as none: ideal robots get a perfect camera.
        let perfect = r
            .perfect
            .as_ref()
            .map_or(kind == RobotKind::Ideal, |p| *p.get_ref());
        let mut c = if perfect {
            CameraParams::perfect(field, timing.control_period_s)
        } else {
            CameraParams::logitech_c600(field)
        };
        c.enabled = r.enabled.as_ref().is_none_or(|e| *e.get_ref());
        let mut ok = true;
        let mut set =
            |me: &mut Self, v: &Option<S<f64>>, key: &str, dim: Dim, rule: Rule, out: &mut f64| {
                if let Some(v) = v {
                    match me.num(v, &format!("camera.{key}"), dim, rule) {
                        Some(x) => *out = x,
                        None => ok = false,
                    }
                }
            };
        set(
            self,
            &r.height,
            "height",
            Dim::Length,
            Rule::Positive,
            &mut c.height_m,
        );
        set(
            self,
            &r.pixel_noise_px,
            "pixel_noise_px",
            Dim::Px,
            Rule::NonNegative,
            &mut c.pixel_noise_px,
        );
        set(
            self,
            &r.marker_size,
            "marker_size",
            Dim::Length,
            Rule::Positive,
            &mut c.marker_size_m,
        );
        set(
            self,
            &r.frame_rate_hz,
            "frame_rate_hz",
            Dim::Hz,
            Rule::Positive,
            &mut c.frame_rate_hz,
        );
        set(
            self,
            &r.latency,
            "latency",
            Dim::Time,
            Rule::NonNegative,
            &mut c.latency_s,
        );
        set(
            self,
            &r.exposure,
            "exposure",
            Dim::Time,
            Rule::NonNegative,
            &mut c.exposure_s,
        );
        set(
            self,
            &r.dropout_base,
            "dropout_base",
            Dim::Plain(""),
            Rule::Fraction,
            &mut c.dropout_base,
        );
        set(
            self,
            &r.blur_limit_px,
            "blur_limit_px",
            Dim::Px,
            Rule::Positive,
            &mut c.blur_limit_px,
        );
        if let Some(p) = &r.position {
            match self.point(p, "camera.position") {
                Some(p) => c.position = p,
                None => ok = false,
            }
        }
        if let Some(res) = &r.resolution {
            let px = |me: &mut Self, v: &S<i64>, what: &str| -> Option<u32> {
                match u32::try_from(*v.get_ref()) {
                    Ok(n) if (1..=100_000).contains(&n) => Some(n),
                    _ => {
                        me.err(
                            &v.span(),
                            format!(
                                "camera.resolution {what} must be 1 to 100000 pixels, got {}",
                                v.get_ref()
                            ),
                        );
                        None
                    }
                }
            };
            let w = px(self, &res.get_ref().0, "width");
            let h = px(self, &res.get_ref().1, "height");
            match (w, h) {
                (Some(w), Some(h)) => {
                    c.width_px = w;
                    c.height_px = h;
                    // The principal point follows the image's centre unless given.
                    c.cx_px = f64::from(w) / 2.0;
                    c.cy_px = f64::from(h) / 2.0;
                }
                _ => ok = false,
            }
        }
        if let Some(f) = &r.focal_px {
            let (fx, fy) = match f.get_ref() {
                Focal::Both(x) => {
                    let s = S::new(f.span(), *x);
                    let v = self.num(&s, "camera.focal_px", Dim::Px, Rule::Positive);
                    (v, v)
                }
                Focal::Each(x, y) => (
                    self.num(x, "camera.focal_px fx", Dim::Px, Rule::Positive),
                    self.num(y, "camera.focal_px fy", Dim::Px, Rule::Positive),
                ),
            };
            // At least a pixel: a pinhole with a shorter focal length sees nearly 180
            // degrees even through a one-pixel image.
            let at_least_a_pixel = |me: &mut Self, f: Option<f64>, v: &S<f64>, what: &str| {
                let f = f?;
                if f >= 1.0 {
                    return Some(f);
                }
                let got = me.got(&v.span(), "px");
                me.err(
                    &v.span(),
                    format!("{what} must be at least 1 px (a shorter focal length sees nearly 180 degrees), got {got}"),
                );
                None
            };
            let (fx, fy) = match f.get_ref() {
                Focal::Both(x) => {
                    let s = S::new(f.span(), *x);
                    let v = at_least_a_pixel(self, fx, &s, "camera.focal_px");
                    (v, v)
                }
                Focal::Each(x, y) => (
                    at_least_a_pixel(self, fx, x, "camera.focal_px fx"),
                    at_least_a_pixel(self, fy, y, "camera.focal_px fy"),
                ),
            };
            match (fx, fy) {
                (Some(fx), Some(fy)) => {
                    c.fx_px = fx;
                    c.fy_px = fy;
                }
                _ => ok = false,
            }
        }
        if let Some(p) = &r.principal_px {
            let (cx, cy) = self.pair(
                p.get_ref(),
                ["camera.principal_px cx", "camera.principal_px cy"],
                Dim::Px,
                Rule::Finite,
            );
            match (cx, cy) {
                (Some(cx), Some(cy))
                    if cx > 0.0
                        && cx < f64::from(c.width_px)
                        && cy > 0.0
                        && cy < f64::from(c.height_px) =>
                {
                    c.cx_px = cx;
                    c.cy_px = cy;
                }
                (Some(_), Some(_)) => {
                    self.err(
                        &p.span(),
                        format!(
                            "camera.principal_px must lie inside the {}x{} image",
                            c.width_px, c.height_px
                        ),
                    );
                    ok = false;
                }
                _ => ok = false,
            }
        }
        if let Some(d) = &r.distortion {
            let ks = d.get_ref();
            if ks.len() != 5 {
                self.err(
                    &d.span(),
                    format!(
                        "camera.distortion must be [k1, k2, p1, p2, k3], got {} values",
                        ks.len()
                    ),
                );
                ok = false;
            } else {
                let v: Vec<Option<f64>> = ks
                    .iter()
                    .map(|k| {
                        let x = self.num(
                            k,
                            "camera.distortion coefficient",
                            Dim::Plain(""),
                            Rule::Finite,
                        )?;
                        if x.abs() > MAX_DISTORTION {
                            self.err(
                                &k.span(),
                                format!(
                                    "camera.distortion coefficient must be between -{0} and {0} (a real lens's are well under 1), got {1}",
                                    show_number(MAX_DISTORTION),
                                    self.got(&k.span(), "")
                                ),
                            );
                            return None;
                        }
                        Some(x)
                    })
                    .collect();
                if let [Some(k1), Some(k2), Some(p1), Some(p2), Some(k3)] = v[..] {
                    (c.k1, c.k2, c.p1, c.p2, c.k3) = (k1, k2, p1, p2, k3);
                } else {
                    ok = false;
                }
            }
        }
        if let Some(t) = &r.tilt_deg {
            let angle = |me: &mut Self, v: &S<f64>, what: &str| -> Option<f64> {
                let x = me.num(
                    v,
                    &format!("camera.tilt_deg {what}"),
                    Dim::Deg,
                    Rule::Finite,
                )?;
                if x.abs() >= 45.0 {
                    me.err(&v.span(), format!("camera.tilt_deg {what} must be less than 45 degrees either way, got {}", me.got(&v.span(), "deg")));
                    return None;
                }
                Some(x.to_radians())
            };
            let roll = angle(self, &t.get_ref().0, "roll");
            let pitch = angle(self, &t.get_ref().1, "pitch");
            match (roll, pitch) {
                (Some(a), Some(b)) => (c.tilt_roll_rad, c.tilt_pitch_rad) = (a, b),
                _ => ok = false,
            }
        }
        if let Some(l) = &r.lights_off {
            c.lights_off.clear();
            for iv in l.get_ref() {
                let (t0, t1) = self.pair(
                    iv.get_ref(),
                    ["camera.lights_off start", "camera.lights_off end"],
                    Dim::Time,
                    Rule::NonNegative,
                );
                match (t0, t1) {
                    (Some(a), Some(b)) if b > a => c.lights_off.push((a, b)),
                    (Some(_), Some(_)) => {
                        self.err(&iv.span(), "camera.lights_off interval must end after it starts: [t0, t1] with t1 > t0");
                        ok = false;
                    }
                    _ => ok = false,
                }
            }
        }
        if let (Some(v), Some(hz)) = (&r.frame_rate_hz, physics_hz) {
            if c.frame_rate_hz > hz {
                self.err(
                    &v.span(),
                    format!(
                        "camera.frame_rate_hz must be at most time.physics_hz ({} Hz): a frame period shorter than a physics step sees nothing new, got {}",
                        show_number(hz),
                        self.got(&v.span(), "Hz")
                    ),
                );
                ok = false;
            }
        }
        if !ok {
            return None;
        }
        if c.exposure_s > 0.0 && c.exposure_s >= 1.0 / c.frame_rate_hz {
            let span = r
                .exposure
                .as_ref()
                .or(r.frame_rate_hz.as_ref())
                .map_or(raw.span(), |v| v.span());
            self.err(
                &span,
                format!(
                    "camera.exposure ({} s) must be shorter than a frame (1/frame_rate_hz = {} s)",
                    show(c.exposure_s),
                    show(1.0 / c.frame_rate_hz)
                ),
            );
            return None;
        }
        if r.height.is_none() {
            c.height_m = c.height_to_see(field);
        }
        Some(c)
    }
}
