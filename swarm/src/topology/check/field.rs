//! `[field]`: the rectangle, from its size, its corners or both.

use super::units::{Dim, Rule};
use super::Checker;
use crate::topology::model::*;
use crate::topology::raw::*;
use nalgebra::{Point2, Vector2};

impl Checker<'_> {
    pub(super) fn field(&mut self, f: &S<RawField>) -> Option<Field> {
        let r = f.get_ref();
        let size = match &r.size {
            Some(s) => {
                let (w, h) = self.pair(
                    s.get_ref(),
                    ["field width", "field height"],
                    Dim::Length,
                    Rule::Positive,
                );
                Some(Vector2::new(w?, h?))
            }
            None => None,
        };
        let min = match &r.min {
            Some(p) => Some(self.point(p, "field.min")?),
            None => None,
        };
        let max = match &r.max {
            Some(p) => Some(self.point(p, "field.max")?),
            None => None,
        };
        let (min, max) = match (min, max, size) {
            (None, None, Some(s)) => (Point2::origin(), Point2::origin() + s),
            (Some(lo), None, Some(s)) => (lo, lo + s),
            (Some(lo), Some(hi), None) => (lo, hi),
            _ => {
                self.err(
                    &f.span(),
                    "field: give `size = [width, height]` (from the origin), `min` and `size`, or `min` and `max`",
                );
                return None;
            }
        };
        if !(max.x > min.x && max.y > min.y) {
            let span = r.max.as_ref().map_or(f.span(), |m| m.span());
            self.err(
                &span,
                "field.max must be greater than field.min in both x and y",
            );
            return None;
        }
        Some(Field { min, max })
    }
}
