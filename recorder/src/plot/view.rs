//! The floor's rectangle in view, and what is cut to it before plotters sees it.

use super::data::sane_m;
use nalgebra::Point2;

/// A rectangle of the floor, in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct View {
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl View {
    /// The box of the sane `points` (within `data::MAX_COORD_M`), grown by `pad` of
    /// its size on every side (at least half a metre wide and high); the unit square
    /// if none is sane.
    pub fn around(points: impl IntoIterator<Item = Point2<f64>>, pad: f64) -> View {
        let mut lo = Point2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for p in points.into_iter().filter(|p| p.iter().all(|c| sane_m(*c))) {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        if lo.x > hi.x {
            return View {
                x: (0.0, 1.0),
                y: (0.0, 1.0),
            };
        }
        let grow = |lo: f64, hi: f64| {
            let half = ((hi - lo) * (0.5 + pad)).max(0.25);
            let mid = lo / 2.0 + hi / 2.0;
            (mid - half, mid + half)
        };
        View {
            x: grow(lo.x, hi.x),
            y: grow(lo.y, hi.y),
        }
    }

    /// The view widened along one axis so that a metre is as many pixels across as
    /// up in a plotting area of `w` x `h` pixels (the floor undistorted).
    pub fn fit(self, w: u32, h: u32) -> View {
        let (dx, dy) = (self.x.1 - self.x.0, self.y.1 - self.y.0);
        let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
        let widen = |(lo, hi): (f64, f64), by: f64| {
            let mid = lo / 2.0 + hi / 2.0;
            let half = (hi - lo) / 2.0 * by;
            (mid - half, mid + half)
        };
        if dx / dy < w / h {
            View {
                x: widen(self.x, (w / h) / (dx / dy)),
                y: self.y,
            }
        } else {
            View {
                x: self.x,
                y: widen(self.y, (dx / dy) / (w / h)),
            }
        }
    }

    /// Whether `p` is in the view (a mark or a dot is drawn only then).
    pub fn contains(&self, p: (f64, f64)) -> bool {
        (self.x.0..=self.x.1).contains(&p.0) && (self.y.0..=self.y.1).contains(&p.1)
    }
}

/// The pieces of `path` inside `view` (a segment that leaves it is cut at its edge).
/// Everything handed to plotters is cut to its chart first: plotters steps a line
/// across every pixel between its ends, inside the picture or not (a wild estimate
/// would cost millions of invisible steps), and its polygon filler overflows `i32`
/// on pixel coordinates far outside.
pub(super) fn clip(path: &[Point2<f64>], view: &View) -> Vec<Vec<(f64, f64)>> {
    let mut pieces = Vec::new();
    let mut piece: Vec<(f64, f64)> = Vec::new();
    if let [only] = path {
        if view.contains((only.x, only.y)) {
            pieces.push(vec![(only.x, only.y)]);
        }
    }
    for w in path.windows(2) {
        let (a, b) = ((w[0].x, w[0].y), (w[1].x, w[1].y));
        match clip_segment(a, b, view) {
            Some(c) => {
                if c.entered || piece.is_empty() {
                    if piece.len() > 1 {
                        pieces.push(std::mem::take(&mut piece));
                    }
                    piece = vec![c.from];
                }
                piece.push(c.to);
                if c.left {
                    pieces.push(std::mem::take(&mut piece));
                }
            }
            None => {
                if piece.len() > 1 {
                    pieces.push(std::mem::take(&mut piece));
                }
                piece.clear();
            }
        }
    }
    if piece.len() > 1 {
        pieces.push(piece);
    }
    pieces
}

/// `polygon` (closed or not) cut to `view` (Sutherland-Hodgman); empty if nothing
/// of it is inside.
pub(super) fn clip_polygon(polygon: &[Point2<f64>], view: &View) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = polygon
        .iter()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .map(|p| (p.x, p.y))
        .collect();
    // Each edge of the view: is a point inside it, and where a segment crosses it.
    let edges: [(usize, f64, bool); 4] = [
        (0, view.x.0, true),
        (0, view.x.1, false),
        (1, view.y.0, true),
        (1, view.y.1, false),
    ];
    for (axis, at, above) in edges {
        let coord = |p: (f64, f64)| if axis == 0 { p.0 } else { p.1 };
        let inside = |p: (f64, f64)| (coord(p) >= at) == above || coord(p) == at;
        let input = std::mem::take(&mut out);
        for (i, &p) in input.iter().enumerate() {
            let q = input[(i + 1) % input.len()];
            match (inside(p), inside(q)) {
                (true, true) => out.push(q),
                (true, false) | (false, true) => {
                    let t = (at - coord(p)) / (coord(q) - coord(p));
                    let x = (p.0 + (q.0 - p.0) * t, p.1 + (q.1 - p.1) * t);
                    out.push(x);
                    if inside(q) {
                        out.push(q);
                    }
                }
                (false, false) => {}
            }
        }
    }
    out
}

/// The part of a segment inside the view.
struct Clipped {
    from: (f64, f64),
    to: (f64, f64),
    /// It starts after the segment's start (which is outside).
    entered: bool,
    /// It ends before the segment's end.
    left: bool,
}

/// Liang-Barsky: the part of `a`-`b` inside `view`.
fn clip_segment(a: (f64, f64), b: (f64, f64), view: &View) -> Option<Clipped> {
    if ![a.0, a.1, b.0, b.1].iter().all(|c| c.is_finite()) {
        return None;
    }
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - view.x.0),
        (dx, view.x.1 - a.0),
        (-dy, a.1 - view.y.0),
        (dy, view.y.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| (a.0 + dx * t, a.1 + dy * t);
    Some(Clipped {
        from: at(t0),
        to: at(t1),
        entered: t0 > 0.0,
        left: t1 < 1.0,
    })
}

/// `path` without the points less than `step` from the last one kept (the last
/// point always kept): a pixel's worth of motion is drawn once, not a hundred times.
pub(super) fn thin(path: &[Point2<f64>], step: f64) -> Vec<Point2<f64>> {
    let mut kept: Vec<Point2<f64>> = Vec::new();
    for (i, p) in path.iter().enumerate() {
        let far = kept.last().is_none_or(|k| (p - k).norm() >= step);
        if far || i + 1 == path.len() {
            kept.push(*p);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::canvas::outline;
    use swarm::geometry::Region;

    #[test]
    fn a_path_is_cut_at_the_edges_of_the_view_into_the_pieces_inside() {
        let view = View {
            x: (0.0, 10.0),
            y: (0.0, 10.0),
        };
        let p = |x, y| Point2::new(x, y);
        // In, out past the right edge, back in, and a wild point far away.
        let path = [
            p(1.0, 1.0),
            p(5.0, 1.0),
            p(15.0, 1.0),
            p(5.0, 5.0),
            p(1e12, 5.0),
        ];
        let pieces = clip(&path, &view);
        let want = [
            vec![(1.0, 1.0), (5.0, 1.0), (10.0, 1.0)],
            vec![(10.0, 3.0), (5.0, 5.0), (10.0, 5.0)],
        ];
        assert_eq!(pieces.len(), want.len(), "{pieces:?}");
        for (got, want) in pieces.iter().zip(&want) {
            assert_eq!(got.len(), want.len(), "{pieces:?}");
            for (g, w) in got.iter().zip(want) {
                assert!(
                    (g.0 - w.0).abs() < 1e-9 && (g.1 - w.1).abs() < 1e-9,
                    "{pieces:?}"
                );
            }
        }
        assert!(clip(&[p(20.0, 20.0), p(30.0, 30.0)], &view).is_empty());
        assert!(clip(&[p(f64::NAN, 1.0), p(2.0, 2.0)], &view).is_empty());
        assert_eq!(clip(&[p(2.0, 2.0)], &view), [vec![(2.0, 2.0)]]);
    }

    #[test]
    fn a_polygon_is_cut_to_the_part_inside_the_view() {
        let view = View {
            x: (0.0, 2.0),
            y: (0.0, 2.0),
        };
        let area = |p: &[(f64, f64)]| {
            let n = p.len();
            (0..n)
                .map(|i| p[i].0 * p[(i + 1) % n].1 - p[(i + 1) % n].0 * p[i].1)
                .sum::<f64>()
                / 2.0
        };
        let p = Point2::new;
        // A square over the view's top-right corner: a quarter of it is inside.
        let square = [
            p(1.0, 1.0),
            p(3.0, 1.0),
            p(3.0, 3.0),
            p(1.0, 3.0),
            p(1.0, 1.0),
        ];
        let cut = clip_polygon(&square, &view);
        assert!((area(&cut) - 1.0).abs() < 1e-12, "{cut:?}");
        assert!(cut.iter().all(|q| view.contains(*q)));
        // A disc far larger than the view covers all of it.
        let huge = outline(&Region::Circle {
            center: p(1.0, 1.0),
            radius: 1e9,
        });
        assert!((area(&clip_polygon(&huge, &view)) - 4.0).abs() < 1e-6);
        let away = [p(5.0, 5.0), p(6.0, 5.0), p(6.0, 6.0)];
        assert!(clip_polygon(&away, &view).is_empty());
    }

    #[test]
    fn a_fitted_view_holds_the_asked_one_at_one_scale_across_and_up() {
        let v = View::around([Point2::new(0.0, 0.0), Point2::new(4.0, 3.0)], 0.0);
        assert_eq!((v.x, v.y), ((0.0, 4.0), (0.0, 3.0)));
        for (w, h) in [(800, 300), (300, 800), (400, 300)] {
            let f = v.fit(w, h);
            let per_px = (
                (f.x.1 - f.x.0) / f64::from(w),
                (f.y.1 - f.y.0) / f64::from(h),
            );
            assert!((per_px.0 - per_px.1).abs() < 1e-12, "{w}x{h}: {per_px:?}");
            assert!(f.x.0 <= 0.0 && f.x.1 >= 4.0 && f.y.0 <= 0.0 && f.y.1 >= 3.0);
        }
        let none = View::around([Point2::new(f64::NAN, 0.0)], 0.1);
        assert_eq!((none.x, none.y), ((0.0, 1.0), (0.0, 1.0)));
        let point = View::around([Point2::new(2.0, 2.0)], 0.1);
        assert_eq!((point.x, point.y), ((1.75, 2.25), (1.75, 2.25)));
    }

    #[test]
    fn thinning_keeps_the_ends_and_a_point_per_step() {
        let path: Vec<_> = (0..=100)
            .map(|i| Point2::new(i as f64 * 0.01, 0.0))
            .collect();
        let kept = thin(&path, 0.1);
        assert_eq!(kept.first(), path.first());
        assert_eq!(kept.last(), path.last());
        assert!((11..=13).contains(&kept.len()), "{}", kept.len());
    }
}
