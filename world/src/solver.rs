//! Solver: position projection that keeps bodies apart and inside the walls.
//!
//! Projected Gauss-Seidel over the narrow phase's contact list, on the
//! robots' positions. Each contact keeps an accumulated *push* `lambda >= 0`,
//! the separation the solver has put between the pair along its normal (each
//! body taking half: the Creates have equal masses; a body pushed into a wall
//! is clamped back at once). A visit to a contact changes its push by
//! `max(overlap, -lambda)`: an overlapping pair is pushed until it just
//! touches, a pair pushed further than needed is let back, but never pulled
//! together.
//!
//! Why accumulate: a crowd driving into itself is jammed, and every substep
//! the wheels drive each body about a millimetre into its neighbours. Plain
//! Gauss-Seidel moves a correction one contact per pass, so a jam `k` robots
//! deep needs on the order of `k` passes every substep (800 for a crowd of
//! 10 000, measured). Starting each contact from last substep's push (warm
//! starting, as rigid-body engines do with impulses) puts the crowd back
//! almost where the solution is, and a few passes finish it.
//!
//! The warm start pushes each contact along the normal it had when it was
//! last pushed. Every body keeps the sum of those pushes' halves, updated at
//! each visit, so that the warm start is one addition per body rather than a
//! pass over the contacts. (This is not the body's whole last correction,
//! which would be cheaper still but wrong: what a wall clamped is owned by no
//! push, would never be taken back, and would become a phantom velocity. The
//! sum holds only what the pushes own, and a push let back to 0 takes its
//! share out of it.)
//!
//! Which contacts to visit: only those a visit would change by more than the
//! tolerance, which a *check* tells from the squared distance, without the
//! visit's square root and division: overlapping by more than the
//! tolerance, or pushed and apart by more than it. The first pass checks
//! every contact (the wheels moved every body), each later one the contacts
//! of the bodies the one before moved, and the passes stop when one visits
//! nothing. Then no contact overlaps by more than the tolerance, and none
//! would change by more if visited again. (In the bench's jam of 10 000
//! robots: 7 000 visits and 70 000 checks a substep, in 10 passes, where the
//! former scheme, whole passes until no push changed by more than the
//! tolerance in one, made 75 000 visits, and the warm start's pass 26 000
//! more square roots.)
//!
//! The robots are kinematic, their wheels keep pushing: so the solver
//! corrects positions only, and the velocity a body is seen to have is its
//! displacement over the substep, which has lost its approaching normal
//! component.

use crate::narrow_phase::Walls;

/// When the passes stop, no contact overlaps by more than this, nor would
/// change its push by more: 0.2 mm, a fifth of the 1 mm overlap allowed.
pub(crate) const TOLERANCE_M: f64 = 2e-4;
/// Passes before giving up (then the overlap is reported as it is).
const MAX_PASSES: u32 = 500;

/// What a check of a contact reads: its bodies, and the squared distances
/// between which a visit would change it by no more than the tolerance.
/// Single precision, rounded outward: a check may send a contact to be
/// visited for nothing, never skip one that needs it.
#[derive(Debug, Clone, Copy)]
struct Check {
    pair: [u32; 2],
    /// `(reach - tolerance)^2`, rounded up.
    near2: f32,
    /// `(reach + tolerance)^2` rounded down if pushed by more than the
    /// tolerance (a visit would let it back), else infinite.
    far2: f32,
}

/// What a visit also needs.
#[derive(Debug, Clone, Copy)]
struct Contact {
    reach: f64,
    /// The push, the list's as well.
    push: f64,
    /// The unit normal of its last push: the warm start's direction, which
    /// needs no more precision than this.
    normal: [f32; 2],
    /// Whether either body may reach a wall.
    walled: bool,
}

/// Contacts of a body kept with it (more go to [`Solver::adjacent`]).
const INLINE: usize = 7;

/// What the solver keeps of a body: its position while solving, the sum
/// of its half of its contacts' pushes (the warm start), and its contacts,
/// together in one cache line: a visit reads and writes the first two, and
/// the body's contacts are then looked up to be checked again, with no
/// further miss.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
struct Body {
    pos: [f64; 2],
    warm: [f64; 2],
    /// How many contacts; the first [`INLINE`] are here.
    degree: u32,
    contacts: [u32; INLINE],
}

/// `x` in single precision, rounded up (`up`) or down.
fn to_f32(x: f64, up: bool) -> f32 {
    let t = x as f32;
    match (up, f64::from(t).partial_cmp(&x)) {
        (true, Some(std::cmp::Ordering::Less)) => t.next_up(),
        (false, Some(std::cmp::Ordering::Greater)) => t.next_down(),
        _ => t,
    }
}

/// The far bound of a contact of touching distance `reach` and push `push`.
fn far2(reach: f64, push: f64) -> f32 {
    if push > TOLERANCE_M {
        let far = reach + TOLERANCE_M;
        to_f32(far * far, false)
    } else {
        f32::INFINITY
    }
}

/// The solver's reusable buffers, what it remembers of the contact list
/// between solves, and the outcome of its last solve.
#[derive(Debug, Clone, Default)]
pub(crate) struct Solver {
    /// Passes the last solve took (each checks, and most also visit).
    pub(crate) passes: u32,
    /// Contact visits the last solve made, and checks.
    pub(crate) visits: usize,
    pub(crate) checks: usize,
    /// The largest squared distance the last solve moved a body (warm start
    /// included).
    pub(crate) max_move2: f64,
    /// Whether the fields below describe the contact list in hand; see
    /// [`Self::forget`].
    learnt: bool,
    /// The contacts, in the solver's order.
    check: Vec<Check>,
    contact: Vec<Contact>,
    /// Per body: see [`Body`].
    body: Vec<Body>,
    /// Per body: all its contacts, `adjacent[adjacent_start[i]..adjacent_start[i + 1]]`,
    /// read only for those with more than [`INLINE`].
    adjacent_start: Vec<u32>,
    adjacent: Vec<u32>,
    /// Bodies the current pass moved, `moved_list[..moved_count]` (room for
    /// every body and one more), and a flag per body.
    moved_list: Vec<u32>,
    moved: Vec<bool>,
    /// The next pass's candidates, a bit per contact, and the contacts the
    /// current pass visits, in the solver's order.
    work: Vec<u64>,
    to_visit: Vec<u32>,
    /// For [`Self::learn`]'s counting sorts, kept so as not to allocate.
    scratch: Vec<u32>,
}

/// The state the solver moves, by robot index.
pub(crate) struct Bodies<'a> {
    pub(crate) x: &'a mut [f64],
    pub(crate) y: &'a mut [f64],
    pub(crate) radius: &'a [f64],
    /// Which bodies may reach a wall (the others are not clamped).
    pub(crate) walled: &'a [bool],
}

/// The contact list the solver works through: robot pairs, their touching
/// distance, and their accumulated pushes (read as the warm start when the
/// solver learns the list, written at every visit).
pub(crate) struct Constraints<'a> {
    pub(crate) pairs: &'a [[u32; 2]],
    pub(crate) reach: &'a [f64],
    pub(crate) push: &'a mut [f64],
    /// The most contacts any one body has.
    pub(crate) max_degree: u32,
}

/// What a pass works on.
struct Pass<'a> {
    check: &'a mut [Check],
    contact: &'a mut [Contact],
    push: &'a mut [f64],
    body: &'a mut [Body],
    radius: &'a [f64],
    body_walled: &'a [bool],
    moved_list: &'a mut [u32],
    moved_count: usize,
    moved: &'a mut [bool],
}

impl Pass<'_> {
    /// Whether a visit might change contact `k`'s push by more than the
    /// tolerance: `max(reach - d, -push)` outside `[-tol, tol]`, told from
    /// `d^2`.
    #[inline(always)]
    fn needs_visit(&self, k: usize) -> bool {
        let Check { pair, near2, far2 } = self.check[k];
        let (pa, pb) = (
            self.body[pair[0] as usize].pos,
            self.body[pair[1] as usize].pos,
        );
        let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
        let d2 = dx * dx + dy * dy;
        (d2 < f64::from(near2)) | (d2 > f64::from(far2))
    }

    /// Notes that body `i` moved. Without a branch: the body is always
    /// written to the list, which grows only if it was not in it yet.
    #[inline(always)]
    fn note_moved(&mut self, i: usize) {
        self.moved_list[self.moved_count] = i as u32;
        self.moved_count += usize::from(!self.moved[i]);
        self.moved[i] = true;
    }

    /// `p` back inside the walls if body `i` may reach one. Out of line: few
    /// contacts need it.
    #[inline(never)]
    fn clamp(&self, i: usize, p: [f64; 2], walls: &Walls) -> [f64; 2] {
        if self.body_walled[i] {
            let (x, y) = walls.clamp(p[0], p[1], self.radius[i]);
            [x, y]
        } else {
            p
        }
    }

    /// One Gauss-Seidel step on contact `k`.
    #[inline(always)]
    fn visit(&mut self, k: usize, walls: &Walls) {
        let [a, b] = self.check[k].pair;
        let (a, b) = (a as usize, b as usize);
        let (pa, pb) = (self.body[a].pos, self.body[b].pos);
        let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
        let d = (dx * dx + dy * dy).sqrt();
        let Contact {
            reach,
            push,
            normal,
            walled,
        } = self.contact[k];
        // max(overlap, -push), by comparison: `f64::max`'s NaN handling
        // costs in this, the hottest loop, and positions are never NaN.
        let overlap = reach - d;
        let delta = if overlap > -push { overlap } else { -push };
        let (nx, ny) = if d > 1e-12 {
            let inv = 1.0 / d;
            (dx * inv, dy * inv)
        } else {
            (1.0, 0.0)
        };
        let (kx, ky) = (0.5 * delta * nx, 0.5 * delta * ny);
        let (mut na, mut nb) = ([pa[0] - kx, pa[1] - ky], [pb[0] + kx, pb[1] + ky]);
        if walled {
            na = self.clamp(a, na, walls);
            nb = self.clamp(b, nb, walls);
        }
        self.body[a].pos = na;
        self.body[b].pos = nb;
        // The warm start trades this contact's old half push for its new one,
        // both along the normal as stored, so that they cancel exactly.
        let total = push + delta;
        let new = [nx as f32, ny as f32];
        let gx = 0.5 * (total * f64::from(new[0]) - push * f64::from(normal[0]));
        let gy = 0.5 * (total * f64::from(new[1]) - push * f64::from(normal[1]));
        let (wa, wb) = (self.body[a].warm, self.body[b].warm);
        self.body[a].warm = [wa[0] - gx, wa[1] - gy];
        self.body[b].warm = [wb[0] + gx, wb[1] + gy];
        self.contact[k].push = total;
        self.contact[k].normal = new;
        self.check[k].far2 = far2(reach, total);
        self.push[k] = total;
        self.note_moved(a);
        self.note_moved(b);
    }
}

impl Solver {
    /// Marks what the solver remembers of the contact list as stale: to be
    /// called whenever the list, or which bodies may reach a wall, changes.
    pub(crate) fn forget(&mut self) {
        self.learnt = false;
    }

    /// Learns the contact list (in its order: by block of robots, colour and
    /// pair, see `narrow_phase::Contacts::colour_pairs`): finds each body's
    /// contacts, and each pushed contact's normal (from the bodies as they
    /// are) for the warm start's sums.
    fn learn(&mut self, bodies: &Bodies<'_>, c: &Constraints<'_>) {
        let n = bodies.x.len();
        let blank = Check {
            pair: [0, 0],
            near2: 0.0,
            far2: 0.0,
        };
        self.check.clear();
        self.check.resize(c.pairs.len(), blank);
        let blank = Contact {
            reach: 0.0,
            push: 0.0,
            normal: [0.0; 2],
            walled: false,
        };
        self.contact.clear();
        self.contact.resize(c.pairs.len(), blank);
        self.body.clear();
        self.body.resize(n, Body::default());
        self.adjacent_start.clear();
        self.adjacent_start.resize(n + 1, 0);
        for (k, &[a, b]) in c.pairs.iter().enumerate() {
            let (a, b) = (a as usize, b as usize);
            let (reach, push) = (c.reach[k], c.push[k]);
            let normal = if push > 0.0 {
                let (dx, dy) = (bodies.x[b] - bodies.x[a], bodies.y[b] - bodies.y[a]);
                let d = (dx * dx + dy * dy).sqrt();
                if d > 1e-12 {
                    [(dx / d) as f32, (dy / d) as f32]
                } else {
                    [1.0, 0.0]
                }
            } else {
                [0.0; 2]
            };
            let half = [
                0.5 * push * f64::from(normal[0]),
                0.5 * push * f64::from(normal[1]),
            ];
            let (wa, wb) = (self.body[a].warm, self.body[b].warm);
            self.body[a].warm = [wa[0] - half[0], wa[1] - half[1]];
            self.body[b].warm = [wb[0] + half[0], wb[1] + half[1]];
            let near = (reach - TOLERANCE_M).max(0.0);
            self.check[k] = Check {
                pair: [a as u32, b as u32],
                near2: to_f32(near * near, true),
                far2: far2(reach, push),
            };
            self.contact[k] = Contact {
                reach,
                push,
                normal,
                walled: bodies.walled[a] || bodies.walled[b],
            };
            self.adjacent_start[a + 1] += 1;
            self.adjacent_start[b + 1] += 1;
        }
        debug_assert!(
            self.adjacent_start.iter().all(|&k| k <= c.max_degree),
            "the narrow phase miscounted"
        );
        for i in 1..self.adjacent_start.len() {
            self.adjacent_start[i] += self.adjacent_start[i - 1];
        }
        // Filled in order, so that each body's contacts are ascending.
        let mut cursor = std::mem::take(&mut self.scratch);
        cursor.clear();
        cursor.extend_from_slice(&self.adjacent_start[..n]);
        self.adjacent.clear();
        self.adjacent.resize(2 * c.pairs.len(), 0);
        for (k, check) in self.check.iter().enumerate() {
            for i in check.pair {
                let body = &mut self.body[i as usize];
                if (body.degree as usize) < INLINE {
                    body.contacts[body.degree as usize] = k as u32;
                }
                body.degree += 1;
                self.adjacent[cursor[i as usize] as usize] = k as u32;
                cursor[i as usize] += 1;
            }
        }
        self.moved_list.clear();
        self.moved_list.resize(n + 1, 0);
        self.moved.clear();
        self.moved.resize(n, false);
        self.work.clear();
        self.work.resize(c.pairs.len().div_ceil(64), 0);
        self.scratch = cursor;
        self.learnt = true;
    }

    /// Resolves the contacts `c` between `bodies` (which must already be inside
    /// the walls), warm-started from and leaving their accumulated pushes.
    pub(crate) fn solve(
        &mut self,
        bodies: &mut Bodies<'_>,
        c: &mut Constraints<'_>,
        walls: &Walls,
    ) {
        let n = bodies.x.len();
        if !self.learnt || self.check.len() != c.pairs.len() || self.moved.len() != n {
            self.learn(bodies, c);
        }
        self.passes = 0;
        self.visits = 0;
        self.checks = 0;
        // The warm start, which moves every body (as the wheels did).
        for (i, body) in self.body.iter_mut().enumerate() {
            let mut p = [bodies.x[i] + body.warm[0], bodies.y[i] + body.warm[1]];
            if bodies.walled[i] {
                let (x, y) = walls.clamp(p[0], p[1], bodies.radius[i]);
                p = [x, y];
            }
            body.pos = p;
        }
        let mut pass = Pass {
            check: &mut self.check,
            contact: &mut self.contact,
            push: c.push,
            body: &mut self.body,
            radius: bodies.radius,
            body_walled: bodies.walled,
            moved_list: &mut self.moved_list,
            moved_count: 0,
            moved: &mut self.moved,
        };
        let len = pass.check.len();
        // Checked first, then visited: a branch on each check between the
        // visits would stall on their square roots. The same branchless
        // append as `note_moved`.
        self.to_visit.resize(len + 1, 0);
        let mut kept = 0;
        for k in 0..len {
            self.to_visit[kept] = k as u32;
            kept += usize::from(pass.needs_visit(k));
        }
        self.checks += len;
        while self.passes < MAX_PASSES {
            self.passes += 1;
            if kept == 0 {
                // Nothing to visit, so nothing moves: done.
                break;
            }
            for &k in &self.to_visit[..kept] {
                pass.visit(k as usize, walls);
            }
            self.visits += kept;
            // The next candidates: every contact of a body moved this pass.
            // A body's contacts are close in the order, often in one word:
            // their bits are gathered in a register, not read back from
            // memory for each.
            for &i in &pass.moved_list[..pass.moved_count] {
                let i = i as usize;
                pass.moved[i] = false;
                let body = &pass.body[i];
                let contacts = if body.degree as usize <= INLINE {
                    &body.contacts[..body.degree as usize]
                } else {
                    let (s, e) = (self.adjacent_start[i], self.adjacent_start[i + 1]);
                    &self.adjacent[s as usize..e as usize]
                };
                let mut word = usize::MAX;
                let mut bits = 0u64;
                for &k in contacts {
                    let w = k as usize / 64;
                    if w != word {
                        if bits != 0 {
                            self.work[word] |= bits;
                        }
                        (word, bits) = (w, 0);
                    }
                    bits |= 1 << (k % 64);
                }
                if bits != 0 {
                    self.work[word] |= bits;
                }
            }
            pass.moved_count = 0;
            kept = 0;
            let mut checked = 0;
            for (w, word) in self.work.iter_mut().enumerate() {
                let mut bits = std::mem::take(word);
                checked += bits.count_ones() as usize;
                while bits != 0 {
                    let k = (w * 64) as u32 + bits.trailing_zeros();
                    bits &= bits - 1;
                    self.to_visit[kept] = k;
                    kept += usize::from(pass.needs_visit(k as usize));
                }
            }
            self.checks += checked;
        }
        // Given up (MAX_PASSES): every contact is checked again next time.
        for &i in &pass.moved_list[..pass.moved_count] {
            pass.moved[i as usize] = false;
        }
        let mut max_move2 = 0.0f64;
        for (i, body) in self.body.iter().enumerate() {
            let p = body.pos;
            let (dx, dy) = (p[0] - bodies.x[i], p[1] - bodies.y[i]);
            max_move2 = max_move2.max(dx * dx + dy * dy);
            bodies.x[i] = p[0];
            bodies.y[i] = p[1];
        }
        self.max_move2 = max_move2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;
    use swarm::topology::Field;

    /// Solves one pair of Creates at `x` (y = 5) in a 10 m field, starting
    /// from `push`: returns the new positions, push and passes.
    fn solve_pair(x: [f64; 2], push: f64) -> ([f64; 2], f64, u32) {
        let walls = Walls::new(&Field {
            min: Point2::new(0.0, 0.0),
            max: Point2::new(10.0, 10.0),
        });
        let (mut x, mut y) = (x, [5.0, 5.0]);
        let walled = [x[0] < 0.5, x[1] < 0.5];
        let mut bodies = Bodies {
            x: &mut x,
            y: &mut y,
            radius: &[0.17, 0.17],
            walled: &walled,
        };
        let mut push = [push];
        let mut c = Constraints {
            pairs: &[[0, 1]],
            reach: &[0.34],
            push: &mut push,
            max_degree: 1,
        };
        let mut s = Solver::default();
        s.solve(&mut bodies, &mut c, &walls);
        (x, push[0], s.passes)
    }

    #[test]
    fn overlapping_pair_is_split_evenly() {
        let (x, push, _) = solve_pair([5.0, 5.3], 0.0);
        assert!((x[0] - (5.0 - 0.02)).abs() < 1e-12);
        assert!((x[1] - (5.3 + 0.02)).abs() < 1e-12);
        assert!((push - 0.04).abs() < 1e-12);
        assert!((x[1] - x[0] - 0.34).abs() < 1e-12);
    }

    #[test]
    fn pair_against_wall_ends_apart_and_inside() {
        // Robot 0 pressed against the -x wall, robot 1 overlapping it.
        let (x, _, _) = solve_pair([0.17, 0.4], 0.0);
        assert_eq!(x[0], 0.17);
        let overlap = 0.34 - (x[1] - x[0]);
        assert!(overlap <= TOLERANCE_M, "overlap {overlap}");
    }

    #[test]
    fn warm_start_finishes_a_steady_contact_in_one_pass() {
        // Robot 1 drove 1 mm into robot 0, which rests on the -x wall; last
        // substep the same took a push of 2 mm (1 mm of it lost to the wall).
        let (x, push, passes) = solve_pair([0.17, 0.509], 0.002);
        assert_eq!(passes, 1);
        assert!((x[1] - 0.51).abs() < 1e-12);
        assert!((push - 0.002).abs() < 1e-12);
        // The same without the warm start: the push has to be found again.
        let (x, _, passes) = solve_pair([0.17, 0.509], 0.0);
        assert!(passes > 3, "{passes}");
        assert!(0.34 - (x[1] - x[0]) <= TOLERANCE_M);
    }

    #[test]
    fn a_stale_push_is_taken_back_but_never_pulls() {
        // Last substep's push would now over-separate a pair that is already
        // 1 cm apart: the solver takes it all back and leaves them as they were.
        let (x, push, _) = solve_pair([5.0, 5.35], 0.004);
        assert_eq!(push, 0.0);
        assert!((x[1] - x[0] - 0.35).abs() < 1e-12);
    }

    #[test]
    fn coincident_centres_separate() {
        let (x, _, _) = solve_pair([5.0, 5.0], 0.0);
        assert!((x[1] - x[0] - 0.34).abs() < 1e-12);
    }

    /// A jittered hexagonal patch of `n` Creates a few millimetres apart,
    /// every pair within 5 cm of touching listed, in a field whose -x wall
    /// touches the patch.
    fn patch(n: usize) -> (Vec<f64>, Vec<f64>, Vec<[u32; 2]>, Walls) {
        let mut rng = swarm::rng::Stream::new(4, "test", "jam");
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for k in 0..n {
            let (c, r) = ((k % 15) as f64, (k / 15) as f64);
            x.push(0.17 + 0.346 * (c + 0.5 * (r % 2.0)) + 0.004 * rng.uniform());
            y.push(1.0 + 0.346 * 0.866 * r + 0.004 * rng.uniform());
        }
        let mut pairs = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if (x[i] - x[j]).hypot(y[i] - y[j]) < 0.39 {
                    pairs.push([i as u32, j as u32]);
                }
            }
        }
        let walls = Walls::new(&Field {
            min: Point2::new(0.0, 0.0),
            max: Point2::new(20.0, 20.0),
        });
        (x, y, pairs, walls)
    }

    #[test]
    fn a_driven_jam_is_left_within_the_tolerance_everywhere() {
        // Every substep the patch drives 1 mm towards the -x wall; the solver,
        // warm-started from the substep before, must leave no contact that a
        // visit would change by more than the tolerance (so none overlapping
        // by more), and the warm start's sums equal to what the pushes own.
        let n = 150;
        let (mut x, mut y, pairs, walls) = patch(n);
        let reach = vec![0.34; pairs.len()];
        let mut push = vec![0.0; pairs.len()];
        let (radius, walled) = (vec![0.17; n], vec![true; n]);
        let mut s = Solver::default();
        let mut pushed_deep = false;
        for step in 0..200 {
            for xi in x.iter_mut() {
                *xi = (*xi - 0.001).max(0.17);
            }
            let mut bodies = Bodies {
                x: &mut x,
                y: &mut y,
                radius: &radius,
                walled: &walled,
            };
            let mut c = Constraints {
                pairs: &pairs,
                reach: &reach,
                push: &mut push,
                max_degree: 6,
            };
            s.solve(&mut bodies, &mut c, &walls);
            for (p, &[a, b]) in pairs.iter().enumerate() {
                let (a, b) = (a as usize, b as usize);
                let d = (x[b] - x[a]).hypot(y[b] - y[a]);
                let change = (reach[p] - d).max(-push[p]);
                assert!(change.abs() <= TOLERANCE_M + 1e-12, "step {step}: {change}");
            }
            assert!(x.iter().all(|&xi| xi >= 0.17));
            pushed_deep |= push.iter().any(|&p| p > 0.01);
            // The warm start's sums hold each push along its stored normal.
            let mut warm = vec![[0.0f64; 2]; n];
            for ((check, cn), &push) in s.check.iter().zip(&s.contact).zip(&push) {
                let [a, b] = check.pair;
                assert_eq!(cn.push, push);
                let h = [
                    0.5 * cn.push * f64::from(cn.normal[0]),
                    0.5 * cn.push * f64::from(cn.normal[1]),
                ];
                warm[a as usize] = [warm[a as usize][0] - h[0], warm[a as usize][1] - h[1]];
                warm[b as usize] = [warm[b as usize][0] + h[0], warm[b as usize][1] + h[1]];
            }
            for (i, w) in warm.iter().enumerate() {
                let kept = s.body[i].warm;
                assert!((kept[0] - w[0]).abs() < 1e-12 && (kept[1] - w[1]).abs() < 1e-12);
            }
        }
        assert!(pushed_deep, "the jam built up pushes along its depth");
        assert!(
            s.visits < pairs.len(),
            "a steady jam needs few visits: {}",
            s.visits
        );
    }
}
