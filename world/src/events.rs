//! Events: which bodies touch, when a touch begins, and the bumpers.
//!
//! A pair (or a body and a wall) *begins* touching when its gap after the solve
//! closes to [`TOUCH_M`], and stops only once the gap opens past [`RELEASE_M`].
//! The hysteresis is what makes a touch one event: a robot pushing another
//! rests at a gap of about zero, which rounding would otherwise flip in and out
//! of contact every substep.
//!
//! The touching pairs of the last substep are kept by lower robot index
//! (compressed rows), so that looking one up costs a scan of the few partners
//! a disc can touch, and the pair list can come in any order.

use crate::narrow_phase::Walls;

/// A gap at or below this (after the solve) begins a touch.
pub(crate) const TOUCH_M: f64 = 1e-6;
/// A touch ends when its gap exceeds this.
pub(crate) const RELEASE_M: f64 = 2e-3;

/// Touch state carried from substep to substep.
#[derive(Debug, Clone)]
pub(crate) struct Touches {
    /// Last substep's touching pairs: partners of robot `i` (all `> i`) are
    /// `partner[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    partner: Vec<u32>,
    new_lo: Vec<u32>,
    new_hi: Vec<u32>,
    cursor: Vec<u32>,
    /// Per robot: bit `w` set while it touches wall `w` (-x, +x, -y, +y).
    walls: Vec<u8>,
    /// Pairs touching after the last substep.
    pub(crate) pairs: usize,
    /// Robot-wall touches after the last substep.
    pub(crate) wall_touches: usize,
}

/// What [`Touches::update`] reads: the solve's contacts in sorted slots and the
/// robots' final state by robot index.
pub(crate) struct Scene<'a> {
    pub(crate) contacts: &'a [[u32; 2]],
    pub(crate) gaps: &'a [f64],
    pub(crate) order: &'a [u32],
    /// Per robot, by robot index: position, radius, whether it has a body.
    pub(crate) x: &'a [f64],
    pub(crate) y: &'a [f64],
    pub(crate) radius: &'a [f64],
    pub(crate) body: &'a [bool],
    pub(crate) walls: &'a Walls,
}

impl Touches {
    /// For `n` robots, nothing touching.
    pub(crate) fn new(n: usize) -> Touches {
        Touches {
            start: vec![0; n + 1],
            partner: Vec::new(),
            new_lo: Vec::new(),
            new_hi: Vec::new(),
            cursor: vec![0; n],
            walls: vec![0; n],
            pairs: 0,
            wall_touches: 0,
        }
    }

    fn was_touching(&self, lo: usize, hi: u32) -> bool {
        self.partner[self.start[lo] as usize..self.start[lo + 1] as usize].contains(&hi)
    }

    /// Updates the touch state from this substep's scene, sets `bumper[i]` for
    /// every robot touching anything, and returns the number of touches that
    /// began.
    pub(crate) fn update(&mut self, scene: &Scene<'_>, bumper: &mut [bool]) -> u64 {
        bumper.fill(false);
        let mut began = 0;
        self.new_lo.clear();
        self.new_hi.clear();
        for (p, &[a, b]) in scene.contacts.iter().enumerate() {
            let gap = scene.gaps[p];
            if gap > RELEASE_M {
                continue;
            }
            let (i, j) = (scene.order[a as usize], scene.order[b as usize]);
            let (lo, hi) = (i.min(j), i.max(j));
            let was = self.was_touching(lo as usize, hi);
            if gap <= TOUCH_M || was {
                began += u64::from(!was);
                self.new_lo.push(lo);
                self.new_hi.push(hi);
                bumper[lo as usize] = true;
                bumper[hi as usize] = true;
            }
        }
        self.pairs = self.new_lo.len();
        // Rebuild the rows by counting sort on the lower index.
        self.start.fill(0);
        for &lo in &self.new_lo {
            self.start[lo as usize + 1] += 1;
        }
        for i in 1..self.start.len() {
            self.start[i] += self.start[i - 1];
        }
        self.cursor
            .copy_from_slice(&self.start[..self.start.len() - 1]);
        self.partner.resize(self.new_lo.len(), 0);
        for (&lo, &hi) in self.new_lo.iter().zip(&self.new_hi) {
            let k = &mut self.cursor[lo as usize];
            self.partner[*k as usize] = hi;
            *k += 1;
        }

        self.wall_touches = 0;
        for (i, state) in self.walls.iter_mut().enumerate() {
            if !scene.body[i] {
                continue;
            }
            let gaps = scene.walls.gaps(scene.x[i], scene.y[i], scene.radius[i]);
            let mut now = 0u8;
            for (w, &g) in gaps.iter().enumerate() {
                let was = *state & (1 << w) != 0;
                if g <= TOUCH_M || (was && g <= RELEASE_M) {
                    now |= 1 << w;
                    began += u64::from(!was);
                }
            }
            *state = now;
            if now != 0 {
                bumper[i] = true;
                self.wall_touches += now.count_ones() as usize;
            }
        }
        began
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;
    use swarm::topology::Field;

    /// Robots 0 and 1 with the gap between them given (the solver's say) and
    /// robot 0 `wall0` from the -x wall.
    fn step(t: &mut Touches, gap01: f64, wall0: f64, bumper: &mut [bool]) -> u64 {
        let walls = Walls::new(&Field {
            min: Point2::new(0.0, 0.0),
            max: Point2::new(10.0, 10.0),
        });
        // slots are reversed relative to robots, to check the mapping
        let scene = Scene {
            contacts: &[[0, 1]],
            gaps: &[gap01],
            order: &[1, 0],
            x: &[0.125 + wall0, 5.0],
            y: &[5.0, 5.0],
            radius: &[0.125, 0.125],
            body: &[true, true],
            walls: &walls,
        };
        t.update(&scene, bumper)
    }

    #[test]
    fn a_touch_counts_once_and_hysteresis_holds_it() {
        let mut t = Touches::new(2);
        let mut bumper = [false; 2];
        assert_eq!(step(&mut t, 0.01, 1.0, &mut bumper), 0);
        assert_eq!(bumper, [false, false]);
        assert_eq!(step(&mut t, 0.0, 1.0, &mut bumper), 1);
        assert_eq!(bumper, [true, true]);
        // resting, flickering just above zero: still the same touch
        for g in [1e-5, -1e-4, 1e-3, 0.0] {
            assert_eq!(step(&mut t, g, 1.0, &mut bumper), 0);
            assert_eq!(t.pairs, 1);
        }
        assert_eq!(step(&mut t, 0.003, 1.0, &mut bumper), 0);
        assert_eq!(t.pairs, 0);
        assert_eq!(bumper, [false, false]);
        // gap back in the hysteresis band without touching: no new touch
        assert_eq!(step(&mut t, 0.001, 1.0, &mut bumper), 0);
        assert_eq!(step(&mut t, 0.0, 1.0, &mut bumper), 1);
    }

    #[test]
    fn walls_count_per_wall_and_set_bumper() {
        let mut t = Touches::new(2);
        let mut bumper = [false; 2];
        assert_eq!(step(&mut t, 1.0, 0.0, &mut bumper), 1);
        assert_eq!(bumper, [true, false]);
        assert_eq!(step(&mut t, 1.0, 0.001, &mut bumper), 0);
        assert_eq!(t.wall_touches, 1);
        assert_eq!(step(&mut t, 1.0, 0.01, &mut bumper), 0);
        assert_eq!(bumper, [false, false]);
        assert_eq!(step(&mut t, 1.0, 0.0, &mut bumper), 1);
    }
}
