//! Markers, and the legend every picture carries.

use super::canvas::{fail, robot_colour, text, Area, FONT};
use super::PlotError;
use plotters::coord::CoordTranslate;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// Past this many robots the legend names them in one line: a list of hundreds
/// would leave no room for the chart.
pub(super) const MAX_LISTED: usize = 40;

/// Legend entries for the robots `(index, id)` of a team of `n`, in their colours.
pub(super) fn robot_entries(robots: &[(usize, u32)], n: usize) -> Vec<(Swatch, String)> {
    let line = |index| Swatch::Line(robot_colour(index, n), 3);
    match (robots.first(), robots.last()) {
        (Some(&(index, first)), Some(&(_, last))) if robots.len() > MAX_LISTED => {
            vec![(
                line(index),
                format!("robots {first} to {last}, a colour each"),
            )]
        }
        _ => robots
            .iter()
            .map(|&(index, id)| (line(index), format!("robot {id}")))
            .collect(),
    }
}

/// How a point is marked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Mark {
    /// The team optimum.
    Cross,
    /// The weighted optimum.
    Plus,
    /// A start.
    Ring,
    /// An end.
    Square,
}

/// Draws `mark` of about `size` pixels at `at` on any area (a chart in metres, the
/// legend in pixels).
pub(super) fn mark<DB, CT>(
    area: &DrawingArea<DB, CT>,
    name: &'static str,
    at: CT::From,
    mark: Mark,
    colour: RGBColor,
    size: i32,
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    CT: CoordTranslate,
    CT::From: Clone,
{
    let s = size;
    let bold = colour.stroke_width(3);
    let at = EmptyElement::at(at);
    let drawn = match mark {
        Mark::Cross => area.draw(
            &(at + PathElement::new(vec![(-s, -s), (s, s)], bold)
                + PathElement::new(vec![(-s, s), (s, -s)], bold)),
        ),
        Mark::Plus => area.draw(
            &(at + PathElement::new(vec![(-s, 0), (s, 0)], bold)
                + PathElement::new(vec![(0, -s), (0, s)], bold)),
        ),
        Mark::Ring => area.draw(&(at + Circle::new((0, 0), s, colour.stroke_width(2)))),
        Mark::Square => {
            area.draw(&(at + Rectangle::new([(-s + 1, -s + 1), (s - 1, s - 1)], colour.filled())))
        }
    };
    drawn.map_err(fail(name))
}

/// What a legend entry shows beside its words.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Swatch {
    Line(RGBColor, u32),
    Dashed(RGBColor),
    /// A lightly filled outline (a region).
    Region(RGBColor),
    Mark(Mark, RGBColor),
    /// A robot's body with its heading.
    Body(RGBColor),
}

/// A legend laid out in a grid: down the columns (a legend beside a chart) or
/// across the rows (a legend under panels).
pub(super) struct Legend {
    entries: Vec<(Swatch, String)>,
    cols: usize,
    rows: usize,
    col_w: u32,
    down: bool,
}

const ROW_H: u32 = 21;
const SWATCH_W: u32 = 30;
const PAD: u32 = 8;
const LEGEND_TEXT: f64 = 14.0;

impl Legend {
    /// Columns of at most `max_h` pixels, as many as the entries need.
    pub fn down(entries: Vec<(Swatch, String)>, max_h: u32) -> Legend {
        let col_w = Self::column_width(&entries);
        let per_col = (max_h.saturating_sub(2 * PAD) / ROW_H).max(1) as usize;
        let cols = entries.len().div_ceil(per_col).max(1);
        let rows = entries.len().div_ceil(cols);
        Legend {
            entries,
            cols,
            rows,
            col_w,
            down: true,
        }
    }

    /// Rows of at most `max_w` pixels, as many as the entries need.
    pub fn across(entries: Vec<(Swatch, String)>, max_w: u32) -> Legend {
        let col_w = Self::column_width(&entries);
        let cols = (max_w.saturating_sub(2 * PAD) / col_w).max(1) as usize;
        let cols = cols.min(entries.len().max(1));
        let rows = entries.len().div_ceil(cols);
        Legend {
            entries,
            cols,
            rows,
            col_w,
            down: false,
        }
    }

    fn column_width(entries: &[(Swatch, String)]) -> u32 {
        let font = (FONT, LEGEND_TEXT).into_font();
        let widest = entries
            .iter()
            .map(|(_, label)| font.box_size(label).map_or(0, |s| s.0))
            .max()
            .unwrap_or(0);
        SWATCH_W + 8 + widest + 18
    }

    /// Its size in pixels.
    pub fn size(&self) -> (u32, u32) {
        (
            self.cols as u32 * self.col_w + 2 * PAD,
            self.rows as u32 * ROW_H + 2 * PAD,
        )
    }

    pub fn draw(&self, area: &Area, name: &'static str) -> Result<(), PlotError> {
        for (k, (swatch, label)) in self.entries.iter().enumerate() {
            let (col, row) = if self.down {
                (k / self.rows, k % self.rows)
            } else {
                (k % self.cols, k / self.cols)
            };
            let x = (PAD + col as u32 * self.col_w) as i32;
            let y = (PAD + row as u32 * ROW_H + ROW_H / 2) as i32;
            let (x1, mid) = (x + SWATCH_W as i32, x + SWATCH_W as i32 / 2);
            let drawn = match *swatch {
                Swatch::Line(c, width) => area.draw(&PathElement::new(
                    vec![(x, y), (x1, y)],
                    c.stroke_width(width),
                )),
                Swatch::Dashed(c) => area.draw(&DashedPathElement::new(
                    vec![(x, y), (x1, y)],
                    6,
                    4,
                    c.stroke_width(2),
                )),
                Swatch::Region(c) => area
                    .draw(&Rectangle::new(
                        [(x + 2, y - 6), (x1 - 2, y + 6)],
                        c.mix(0.15).filled(),
                    ))
                    .and_then(|_| {
                        area.draw(&Rectangle::new(
                            [(x + 2, y - 6), (x1 - 2, y + 6)],
                            c.stroke_width(2),
                        ))
                    }),
                Swatch::Mark(m, c) => {
                    mark(area, name, (mid, y), m, c, 5)?;
                    Ok(())
                }
                Swatch::Body(c) => area
                    .draw(&Circle::new((mid, y), 7, c.mix(0.35).filled()))
                    .and_then(|_| area.draw(&Circle::new((mid, y), 7, c.stroke_width(2))))
                    .and_then(|_| {
                        area.draw(&PathElement::new(
                            vec![(mid, y), (mid + 7, y)],
                            c.stroke_width(2),
                        ))
                    }),
            };
            drawn.map_err(fail(name))?;
            let style = text(LEGEND_TEXT).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Center,
            ));
            area.draw_text(label, &style, (x1 + 8, y))
                .map_err(fail(name))?;
        }
        Ok(())
    }
}
