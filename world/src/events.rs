//! Events: which bodies touch, when a touch begins, and the bumpers.
//!
//! A pair (or a body and a wall) *begins* touching when its gap after the solve
//! closes to `TOUCH_M` (0.5 mm), and stops only once the gap opens past
//! `RELEASE_M` (2 mm).
//! The hysteresis is what makes a touch one event: a robot pushing another
//! rests at a gap of about zero, which rounding would otherwise flip in and out
//! of contact every substep. A pair's touch state lives on its entry in the
//! narrow phase's contact list; a robot's wall touch state here.
//!
//! The same pass measures the overlap the solver left (exactly, from the final
//! positions) and the closest approach among the contacts.

use crate::narrow_phase::Walls;

/// A gap at or below this (after the solve) begins a touch: half a
/// millimetre, a bumper's travel, and above the solver's tolerance, so that a
/// body resting against another or a wall (its gap known to that tolerance)
/// is seen to touch.
pub(crate) const TOUCH_M: f64 = 5e-4;
/// A touch ends when its gap exceeds this.
pub(crate) const RELEASE_M: f64 = 2e-3;

/// What [`Touches::update`] reads: the solve's contacts and the robots' final
/// state by robot index.
pub(crate) struct Scene<'a> {
    /// Per contact: its robots and touching distance.
    pub(crate) pairs: &'a [[u32; 2]],
    pub(crate) reach: &'a [f64],
    /// Per robot, by robot index: position, radius.
    pub(crate) x: &'a [f64],
    pub(crate) y: &'a [f64],
    pub(crate) radius: &'a [f64],
    /// The bodies that were within the skin of a wall at the last rebuild:
    /// no other can touch one. `walled` flags them by robot index.
    pub(crate) walled_list: &'a [u32],
    pub(crate) walled: &'a [bool],
    /// Whether the lists were rebuilt this substep.
    pub(crate) rebuilt: bool,
    pub(crate) walls: &'a Walls,
}

/// What one substep's events came to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Outcome {
    /// Touches that began.
    pub(crate) began: u64,
    /// Largest overlap of two bodies or a body and a wall (0 if none).
    pub(crate) overlap_m: f64,
    /// Smallest squared centre distance among the contacts (infinite if none).
    pub(crate) closest2: f64,
}

/// Robot-wall touch state carried from substep to substep, and counts.
#[derive(Debug, Clone)]
pub(crate) struct Touches {
    /// Per robot: bit `w` set while it touches wall `w` (-x, +x, -y, +y).
    walls: Vec<u8>,
    /// Pairs touching after the last substep.
    pub(crate) pairs: usize,
    /// Robot-wall touches after the last substep.
    pub(crate) wall_touches: usize,
}

impl Touches {
    /// For `n` robots, nothing touching.
    pub(crate) fn new(n: usize) -> Touches {
        Touches {
            walls: vec![0; n],
            pairs: 0,
            wall_touches: 0,
        }
    }

    /// Decides this substep's touches (updating `touching`, one flag per
    /// contact), sets `bumper[i]` for every robot touching anything.
    pub(crate) fn update(
        &mut self,
        scene: &Scene<'_>,
        touching: &mut [bool],
        bumper: &mut [bool],
    ) -> Outcome {
        bumper.fill(false);
        let mut began = 0;
        let mut overlap = 0.0f64;
        let mut closest2 = f64::INFINITY;
        let mut touching_pairs = 0;
        // The largest overlap without a square root per pair: a pair can
        // raise it only if `reach - d > overlap`, that is if `d` is below
        // `reach - overlap` (widened by a nanometre, far more than the
        // rounding of lengths this size, so that every pair that could is
        // taken); only those take the square root, and the overlap is then
        // exactly what it would be otherwise.
        let contacts = scene.pairs.iter().zip(scene.reach).zip(touching.iter_mut());
        for ((&[i, j], &reach), touching) in contacts {
            let (i, j) = (i as usize, j as usize);
            let (dx, dy) = (scene.x[j] - scene.x[i], scene.y[j] - scene.y[i]);
            let d2 = dx * dx + dy * dy;
            // By comparison, not `f64::min`/`max`, whose NaN handling costs in
            // this loop.
            if d2 < closest2 {
                closest2 = d2;
            }
            let room = reach - overlap + 1e-9 * (1.0 + reach);
            if d2 < room * room {
                let o = reach - d2.sqrt();
                overlap = if o > overlap { o } else { overlap };
            }
            let was = *touching;
            let limit = reach + if was { RELEASE_M } else { TOUCH_M };
            let now = d2 <= limit * limit;
            *touching = now;
            // Without a branch on touching, which in a jam goes either way.
            began += u64::from(now & !was);
            touching_pairs += usize::from(now);
            bumper[i] |= now;
            bumper[j] |= now;
        }
        self.pairs = touching_pairs;

        if scene.rebuilt {
            // A body that left the walled set is far from every wall.
            for (state, &walled) in self.walls.iter_mut().zip(scene.walled) {
                if !walled {
                    *state = 0;
                }
            }
        }
        self.wall_touches = 0;
        for &i in scene.walled_list {
            let i = i as usize;
            let state = &mut self.walls[i];
            let gaps = scene.walls.gaps(scene.x[i], scene.y[i], scene.radius[i]);
            let mut now = 0u8;
            for (w, &g) in gaps.iter().enumerate() {
                if -g > overlap {
                    overlap = -g;
                }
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
        Outcome {
            began,
            overlap_m: overlap,
            closest2,
        }
    }

    /// Re-derives the touch state from positions alone (a resumed world),
    /// counting nothing. `pressed[i]` is robot `i`'s bumper as last published:
    /// the hysteresis band (a gap between [`TOUCH_M`] and [`RELEASE_M`]) is
    /// taken as a touch going on only where the bumpers of both sides were
    /// pressed, so a pair resting in contact is not counted again when the
    /// resumed world next sees it close, and a pair merely approaching is.
    /// Sets `touching` (one flag per contact) and `bumper`.
    pub(crate) fn resume(
        &mut self,
        scene: &Scene<'_>,
        pressed: &[bool],
        touching: &mut [bool],
        bumper: &mut [bool],
    ) {
        bumper.fill(false);
        self.walls.fill(0);
        let mut touching_pairs = 0;
        let contacts = scene.pairs.iter().zip(scene.reach).zip(touching.iter_mut());
        for ((&[i, j], &reach), touching) in contacts {
            let (i, j) = (i as usize, j as usize);
            let (dx, dy) = (scene.x[j] - scene.x[i], scene.y[j] - scene.y[i]);
            let band = if pressed[i] && pressed[j] {
                RELEASE_M
            } else {
                TOUCH_M
            };
            let limit = reach + band;
            *touching = dx * dx + dy * dy <= limit * limit;
            touching_pairs += usize::from(*touching);
            bumper[i] |= *touching;
            bumper[j] |= *touching;
        }
        self.pairs = touching_pairs;
        self.wall_touches = 0;
        for &i in scene.walled_list {
            let i = i as usize;
            let band = if pressed[i] { RELEASE_M } else { TOUCH_M };
            let gaps = scene.walls.gaps(scene.x[i], scene.y[i], scene.radius[i]);
            let mut now = 0u8;
            for (w, &g) in gaps.iter().enumerate() {
                if g <= band {
                    now |= 1 << w;
                }
            }
            self.walls[i] = now;
            if now != 0 {
                bumper[i] = true;
                self.wall_touches += now.count_ones() as usize;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;
    use swarm::topology::Field;

    /// Two robots' touch state, substep after substep.
    struct Rig {
        touches: Touches,
        touching: [bool; 1],
        bumper: [bool; 2],
    }

    impl Rig {
        fn new() -> Rig {
            Rig {
                touches: Touches::new(2),
                touching: [false],
                bumper: [false; 2],
            }
        }

        /// A substep in which the solver left robot 0 `wall0` from the -x wall
        /// and robot 1 `gap01` beyond it.
        fn step(&mut self, gap01: f64, wall0: f64) -> u64 {
            let walls = Walls::new(&Field {
                min: Point2::new(0.0, 0.0),
                max: Point2::new(10.0, 10.0),
            });
            let scene = Scene {
                pairs: &[[0, 1]],
                reach: &[0.25],
                x: &[0.125 + wall0, 0.125 + wall0 + 0.25 + gap01],
                y: &[5.0, 5.0],
                radius: &[0.125, 0.125],
                walled_list: &[0, 1],
                walled: &[true, true],
                rebuilt: false,
                walls: &walls,
            };
            let out = self
                .touches
                .update(&scene, &mut self.touching, &mut self.bumper);
            assert!((out.overlap_m - 0.0f64.max(-gap01).max(-wall0)).abs() < 1e-12);
            assert!((out.closest2 - (gap01 + 0.25).powi(2)).abs() < 1e-12);
            out.began
        }
    }

    #[test]
    fn a_touch_counts_once_and_hysteresis_holds_it() {
        let mut r = Rig::new();
        assert_eq!(r.step(0.01, 1.0), 0);
        assert_eq!(r.bumper, [false, false]);
        assert_eq!(r.step(0.0, 1.0), 1);
        assert_eq!(r.bumper, [true, true]);
        // resting, flickering just above zero: still the same touch
        for g in [1e-5, -1e-4, 1e-3, 0.0] {
            assert_eq!(r.step(g, 1.0), 0);
            assert_eq!(r.touches.pairs, 1);
        }
        assert_eq!(r.step(0.003, 1.0), 0);
        assert_eq!(r.touches.pairs, 0);
        assert_eq!(r.bumper, [false, false]);
        // gap back in the hysteresis band without touching: no new touch
        assert_eq!(r.step(0.001, 1.0), 0);
        assert_eq!(r.step(0.0, 1.0), 1);
    }

    #[test]
    fn the_overlap_and_closest_approach_are_exact() {
        // Random scenes, some pairs overlapping: the square-root-free scan
        // must find exactly the overlap a square root per pair finds.
        let mut rng = swarm::rng::Stream::new(2, "test", "scenes");
        let walls = Walls::new(&Field {
            min: Point2::new(-100.0, -100.0),
            max: Point2::new(100.0, 100.0),
        });
        for _ in 0..200 {
            let n = 40;
            let x: Vec<f64> = (0..n).map(|_| 3.0 * rng.uniform()).collect();
            let y: Vec<f64> = (0..n).map(|_| 3.0 * rng.uniform()).collect();
            let radius: Vec<f64> = (0..n).map(|_| 0.1 + 0.1 * rng.uniform()).collect();
            let pairs: Vec<[u32; 2]> = (0..n as u32)
                .flat_map(|i| (i + 1..n as u32).map(move |j| [i, j]))
                .collect();
            let reach: Vec<f64> = pairs
                .iter()
                .map(|&[i, j]| radius[i as usize] + radius[j as usize])
                .collect();
            let (mut overlap, mut closest2) = (0.0f64, f64::INFINITY);
            for (p, &[i, j]) in pairs.iter().enumerate() {
                let (i, j) = (i as usize, j as usize);
                let d2 = (x[j] - x[i]).powi(2) + (y[j] - y[i]).powi(2);
                overlap = overlap.max(reach[p] - d2.sqrt());
                closest2 = closest2.min(d2);
            }
            let scene = Scene {
                pairs: &pairs,
                reach: &reach,
                x: &x,
                y: &y,
                radius: &radius,
                walled_list: &[],
                walled: &vec![false; n],
                rebuilt: false,
                walls: &walls,
            };
            let mut touching = vec![false; pairs.len()];
            let mut bumper = vec![false; n];
            let out = Touches::new(n).update(&scene, &mut touching, &mut bumper);
            assert_eq!(out.overlap_m, overlap);
            assert_eq!(out.closest2, closest2);
        }
    }

    #[test]
    fn a_resumed_touch_in_the_hysteresis_band_goes_on_only_if_pressed() {
        let walls = Walls::new(&Field {
            min: Point2::new(0.0, 0.0),
            max: Point2::new(10.0, 10.0),
        });
        // Robot 0 1 mm off the -x wall, robot 1 1 mm beyond robot 0: both in
        // the band, where only the last bumpers tell a touch from an approach.
        let (gap01, wall0) = (1e-3, 1e-3);
        let x = [0.125 + wall0, 0.125 + wall0 + 0.25 + gap01];
        let scene = Scene {
            pairs: &[[0, 1]],
            reach: &[0.25],
            x: &x,
            y: &[5.0, 5.0],
            radius: &[0.125, 0.125],
            walled_list: &[0, 1],
            walled: &[true, true],
            rebuilt: true,
            walls: &walls,
        };
        for (pressed, touching) in [([true, true], true), ([false, false], false)] {
            let mut r = Rig::new();
            r.touches
                .resume(&scene, &pressed, &mut r.touching, &mut r.bumper);
            assert_eq!(r.touching, [touching]);
            assert_eq!(r.bumper, [touching, touching]);
            assert_eq!(r.touches.wall_touches, usize::from(touching));
            // Closing to contact: a new touch (two: pair and wall) only where
            // none was going on.
            let began = r.step(0.0, 0.0);
            assert_eq!(began, if touching { 0 } else { 2 });
        }
        // Closer than the touch distance: touching whatever the bumpers said.
        let mut r = Rig::new();
        let x = [0.125 + 1e-4, 0.125 + 1e-4 + 0.25 + 1e-4];
        let near = Scene { x: &x, ..scene };
        r.touches
            .resume(&near, &[false, false], &mut r.touching, &mut r.bumper);
        assert_eq!(r.touching, [true]);
        assert_eq!(r.touches.wall_touches, 1);
        assert_eq!(r.step(0.0, 0.0), 0);
    }

    #[test]
    fn walls_count_per_wall_and_set_bumper() {
        let mut r = Rig::new();
        assert_eq!(r.step(1.0, 0.0), 1);
        assert_eq!(r.bumper, [true, false]);
        assert_eq!(r.step(1.0, 0.001), 0);
        assert_eq!(r.touches.wall_touches, 1);
        assert_eq!(r.step(1.0, 0.01), 0);
        assert_eq!(r.bumper, [false, false]);
        assert_eq!(r.step(1.0, 0.0), 1);
    }
}
