//! `[algorithm]`: the law and its parameters, and what the chosen law does not use.

use super::messages::{names, or_list};
use super::robots::Robot;
use super::units::{Dim, Rule};
use super::Checker;
use crate::topology::model::*;
use crate::topology::raw::*;
use nalgebra::Vector2;

impl Checker<'_> {
    pub(super) fn algorithm(
        &mut self,
        a: &S<RawAlgorithm>,
        base: &RobotParams,
    ) -> Option<Algorithm> {
        let r = a.get_ref();
        let law = match &r.law {
            Some(l) => self.keyword(l, "law", Law::NAMES),
            None => {
                let choices = or_list(&names(Law::NAMES), "\"");
                self.err(&a.span(), format!("algorithm: missing `law` ({choices})"));
                None
            }
        };
        if let Some(l) = law.filter(|l| l.is_formation()) {
            return self.formation_algorithm(a, l, base);
        }
        if let Some(l) = law {
            self.formation_keys_unused(r, l);
        }
        let alpha = match &r.alpha {
            Some(v) => self.num(v, "algorithm.alpha", Dim::Speed, Rule::Positive),
            None => {
                self.err(
                    &a.span(),
                    "algorithm: missing `alpha`, the weight of the signum term (a speed)",
                );
                None
            }
        };
        let lookahead = self.opt_num(
            &r.lookahead,
            "algorithm.lookahead",
            Dim::Length,
            Rule::Positive,
        );
        let boundary = self.opt_num(
            &r.boundary_layer,
            "algorithm.boundary_layer",
            Dim::Length,
            Rule::Positive,
        );
        let vision = self.opt_num(
            &r.vision_radius,
            "algorithm.vision_radius",
            Dim::Length,
            Rule::Positive,
        );
        let safe = self.opt_num(
            &r.safe_distance,
            "algorithm.safe_distance",
            Dim::Length,
            Rule::Positive,
        );
        let zone_offset = match &r.zone_offset {
            Some(z) => self.keyword(z, "zone offset reading", ZoneOffset::NAMES),
            None => Some(ZoneOffset::AsPrinted),
        };
        let law = law?;
        if let (Some(z), false) = (&r.zone_offset, law == Law::ZoneOffset) {
            self.warn(
                &z.span(),
                format!(
                    "algorithm.zone_offset is used only by the zone-offset law, not the {} law",
                    law.name()
                ),
            );
        }
        let beta = match (law, &r.beta) {
            (Law::Principal, None) => Some(1.0),
            (Law::Principal, Some(b)) => {
                if *b.get_ref() == 1.0 {
                    Some(1.0)
                } else {
                    self.err(
                        &b.span(),
                        format!(
                            "algorithm.beta must be 1 for the principal law (2.1), got {}; use law = \"scaled\" (2.11) for another beta",
                            self.got(&b.span(), "1/s")
                        ),
                    );
                    None
                }
            }
            (_, None) => {
                self.err(&a.span(), format!("algorithm: missing `beta`, the weight of the projection term (1/s), 0 < beta <= 1, required by the {} law", law.name()));
                None
            }
            (_, Some(b)) => {
                let x = self.num(b, "algorithm.beta", Dim::Plain("1/s"), Rule::Positive)?;
                if x > 1.0 {
                    self.err(
                        &b.span(),
                        format!(
                            "algorithm.beta must be in (0, 1] (thesis 2.11), got {}",
                            self.got(&b.span(), "1/s")
                        ),
                    );
                    None
                } else {
                    Some(x)
                }
            }
        };
        let (vision, safe) = (vision?, safe?);
        let (vision_radius_m, safe_distance_m) = if law == Law::Avoidance {
            match (vision, safe) {
                (Some(v), Some(s)) if s < v => (v, s),
                (Some(_), Some(_)) => {
                    let span = r.safe_distance.as_ref().map_or(a.span(), |v| v.span());
                    self.err(&span, "algorithm.safe_distance (d_ij) must be less than vision_radius (R): the potential acts in the band between them");
                    return None;
                }
                _ => {
                    self.err(&a.span(), "algorithm: the avoidance law (3.2) needs `vision_radius` (R) and `safe_distance` (d_ij)");
                    return None;
                }
            }
        } else {
            for (key, v) in [
                ("vision_radius", &r.vision_radius),
                ("safe_distance", &r.safe_distance),
            ] {
                if let Some(v) = v {
                    self.warn(
                        &v.span(),
                        format!(
                            "algorithm.{key} is used only by the avoidance law, not the {} law",
                            law.name()
                        ),
                    );
                }
            }
            (vision.unwrap_or(0.0), safe.unwrap_or(0.0))
        };
        if law == Law::Avoidance && safe_distance_m < 2.0 * base.body_radius_m {
            if let Some(v) = &r.safe_distance {
                self.warn(
                    &v.span(),
                    format!(
                        "algorithm.safe_distance {} is less than two body radii ({}): robots touch before the potential keeps them apart",
                        self.show_len(safe_distance_m),
                        self.show_len(2.0 * base.body_radius_m)
                    ),
                );
            }
        }
        // The look-ahead defaults to the body radius ("L is the radius of the robot",
        // thesis 2.2); a point robot needs no
        // unicycle conversion, so any positive value serves.
        let default_lookahead = if base.body_radius_m > 0.0 {
            base.body_radius_m
        } else {
            0.1
        };
        Some(Algorithm {
            law,
            alpha_m_s: alpha?,
            beta_per_s: beta?,
            lookahead_m: lookahead?.unwrap_or(default_lookahead),
            vision_radius_m,
            safe_distance_m,
            boundary_layer_m: boundary?,
            zone_offset: zone_offset?,
            formation: None,
        })
    }

    pub(super) fn unused_per_robot(&mut self, robots: &[Robot], a: &Algorithm) {
        if a.law == Law::ZoneOffset {
            return;
        }
        for r in robots {
            if let Some(span) = &r.offset_span {
                if r.spec.offset != Vector2::zeros() {
                    self.warn(
                        span,
                        format!(
                            "robot {}: offset is used only by the zone-offset law, not the {} law",
                            r.spec.id,
                            a.law.name()
                        ),
                    );
                }
            }
        }
    }
}
