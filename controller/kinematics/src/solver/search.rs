//! The solve of `dls` and `lm` as a resumable search: attempts of
//! trust-controlled steps, each ended by convergence, a stall or its
//! iteration share, then a seeded restart; the best posture over all
//! attempts is the answer. [`Search::run`] spends a bounded number of
//! iterations and can be called again, so a real-time loop can spread a
//! search over many ticks; [`solve`](super::solve) runs one to the end.

use nalgebra::{Matrix3, Vector3};

use super::evaluation::evaluate_with;
use super::restart::{restart_posture, restart_rng};
use super::validation::validate;
use super::{
    distance_lower_bound, step_with_caution, Evaluation, Goal, Solution, SolveOptions, SolveStatus,
};
use crate::frame::Frame;
use crate::model::{JointVector, Model};
use crate::rng::SplitMix64;

/// Iterations without relative progress before an attempt counts as stalled.
const STALL_WINDOW: usize = 12;
/// An attempt must cut its error by [`PROGRESS_FRACTION`] every this many
/// iterations, or it has stalled: a local minimum (often at a joint limit)
/// is left for a fresh start at once instead of crawled into.
const PROGRESS_WINDOW: usize = 4;
const PROGRESS_FRACTION: f64 = 0.05;
/// Range of the trust factor (see [`step_with_caution`]).
const MIN_CAUTION: f64 = 1e-4;
const MAX_CAUTION: f64 = 1e12;

/// A resumable `dls` or `lm` solve. Holds no reference: every call of
/// [`Search::run`] takes the model the search was made with.
#[derive(Clone, Copy, Debug)]
pub struct Search {
    goal: Goal,
    /// The goal position, or its projection on the reach sphere when the
    /// goal lies beyond it.
    aim: Vector3<f64>,
    rotation: Option<Matrix3<f64>>,
    /// A lower bound on the position error any posture has.
    bound: f64,
    opts: SolveOptions,
    start: JointVector,
    rng: SplitMix64,
    /// The current evaluation and the trial's, swapped by index.
    evs: [Evaluation; 2],
    cur: usize,
    q: JointVector,
    iterations: usize,
    restarts: usize,
    attempt: usize,
    best: Best,
    every_attempt_stalled: bool,
    /// Per attempt.
    stall: usize,
    caution: f64,
    attempt_begin: usize,
    window_error: f64,
    state: State,
    solution: Option<Solution>,
}

#[derive(Clone, Copy, Debug)]
struct Best {
    /// The search's error measure (see [`Search::measure`]) against the aim.
    measure: f64,
    met: bool,
    q: JointVector,
    tip: Frame,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// The next call evaluates `q` and begins an attempt from it.
    BeginAttempt,
    Iterating,
    /// `solution` holds the result.
    Done,
}

/// How an attempt ended.
enum AttemptEnd {
    Converged,
    Stalled,
    /// Its share or the whole budget ran out.
    OutOfIterations,
    Budget,
}

impl Search {
    /// A search from `start` (one value per joint); invalid input gives a
    /// search that is done at once with [`SolveStatus::Invalid`].
    pub fn new(model: &Model, goal: &Goal, start: &[f64], opts: &SolveOptions) -> Search {
        let validated = validate(model, goal, start, opts);
        let q = validated.unwrap_or_else(|_| JointVector::zeros());
        let (aim, _) = model.reach_projection(&goal.position());
        let mut search = Search {
            goal: *goal,
            aim,
            rotation: goal.rotation(),
            bound: distance_lower_bound(model, goal),
            opts: *opts,
            start: q,
            rng: restart_rng(opts.rng_seed, &aim, &q),
            evs: [Evaluation::default(), Evaluation::default()],
            cur: 0,
            q,
            iterations: 0,
            restarts: 0,
            attempt: 0,
            best: Best {
                measure: f64::INFINITY,
                met: false,
                q,
                tip: Frame::IDENTITY,
            },
            every_attempt_stalled: true,
            stall: 0,
            caution: 1.0,
            attempt_begin: 0,
            window_error: f64::INFINITY,
            state: State::BeginAttempt,
            solution: None,
        };
        if let Err(reason) = validated {
            search.state = State::Done;
            search.solution = Some(Solution::invalid(reason));
        }
        search
    }

    /// Iterations spent so far.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// The result, once the search is done.
    pub fn solution(&self) -> Option<&Solution> {
        self.solution.as_ref()
    }

    /// Spends at most `budget` iterations; the solution once done (then
    /// further calls return it again and do nothing).
    pub fn run(&mut self, model: &Model, budget: usize) -> Option<&Solution> {
        let stop_at = self.iterations.saturating_add(budget);
        loop {
            match self.state {
                State::Done => break,
                State::BeginAttempt => self.begin_attempt(model),
                State::Iterating => match self.iterate(model, stop_at) {
                    None => {}
                    Some(AttemptEnd::Budget) => return None,
                    Some(AttemptEnd::Converged) => self.finish(model),
                    Some(end) => {
                        if matches!(end, AttemptEnd::OutOfIterations) {
                            self.every_attempt_stalled = false;
                        }
                        if self.attempt >= self.opts.max_restarts
                            || self.iterations >= self.opts.max_iterations
                        {
                            self.finish(model);
                        } else {
                            self.q =
                                restart_posture(model, &self.start, self.attempt, &mut self.rng);
                            self.attempt += 1;
                            self.restarts += 1;
                            self.state = State::BeginAttempt;
                        }
                    }
                },
            }
        }
        self.solution()
    }

    fn evaluate(&mut self, model: &Model, slot: usize, q: &JointVector) {
        evaluate_with(
            model,
            &self.aim,
            self.rotation.as_ref(),
            q,
            &mut self.evs[slot],
        );
    }

    /// The error the search minimises: for a pose, the position error in
    /// units of the model's length scale combined with the orientation
    /// error, as the step weighs them.
    fn measure(&self, model: &Model, ev: &Evaluation) -> f64 {
        match self.rotation {
            Some(_) => ev.scaled_error(model.length_scale()),
            None => ev.position_error.norm(),
        }
    }

    fn begin_attempt(&mut self, model: &Model) {
        let q = self.q;
        self.evaluate(model, self.cur, &q);
        self.stall = 0;
        self.caution = 1.0;
        self.attempt_begin = self.iterations;
        self.window_error = self.measure(model, &self.evs[self.cur]);
        self.state = State::Iterating;
    }

    /// Steps until the attempt ends or `stop_at` iterations are reached.
    fn iterate(&mut self, model: &Model, stop_at: usize) -> Option<AttemptEnd> {
        loop {
            let ev = &self.evs[self.cur];
            let error = self.measure(model, ev);
            let met = self.opts.tolerance.met(ev);
            if met || error < self.best.measure && !self.best.met {
                self.best = Best {
                    measure: error,
                    met,
                    q: self.q,
                    tip: ev.chain.tip,
                };
            }
            if met {
                // Reached the aim: the goal itself, or its projection.
                return Some(AttemptEnd::Converged);
            }
            let done = self.iterations - self.attempt_begin;
            if self.iterations >= self.opts.max_iterations || done >= self.opts.attempt_iterations {
                // Crawling (a joint-limit wall, a near-singular valley): a
                // fresh start does better than the rest of the budget here.
                return Some(AttemptEnd::OutOfIterations);
            }
            if done > 0 && done.is_multiple_of(PROGRESS_WINDOW) {
                if error > (1.0 - PROGRESS_FRACTION) * self.window_error {
                    return Some(AttemptEnd::Stalled);
                }
                self.window_error = error;
            }
            if self.iterations >= stop_at {
                return Some(AttemptEnd::Budget);
            }
            self.iterations += 1;
            let mut trial = self.q;
            let report = step_with_caution(
                model,
                &self.goal,
                ev,
                &mut trial,
                &self.opts.step,
                self.caution,
            );
            if report.dq.amax() <= 1e-15 {
                return Some(AttemptEnd::Stalled); // stationary: nothing moves
            }
            let next = 1 - self.cur;
            self.evaluate(model, next, &trial);
            let trial_error = self.measure(model, &self.evs[next]);
            let gain = error - trial_error;
            if gain > 0.0 {
                self.q = trial;
                self.cur = next;
                self.caution = (self.caution * 0.5).max(MIN_CAUTION);
                // Progress is judged on the arm's scale: far from a distant
                // goal the error is huge, but a sideways miss of d at the
                // tip changes it by only ~d^2 / reach.
                let cap = match self.rotation {
                    Some(_) => 2.0,
                    None => model.reach(),
                };
                let scale = trial_error.min(cap).max(1.0);
                self.stall = if gain <= 1e-12 * scale {
                    self.stall + 1
                } else {
                    0
                };
            } else {
                self.caution *= 8.0;
                self.stall += 1;
            }
            if self.stall >= STALL_WINDOW || self.caution > MAX_CAUTION {
                return Some(AttemptEnd::Stalled);
            }
        }
    }

    fn finish(&mut self, model: &Model) {
        let best = self.best;
        // Report the errors against the goal the caller gave.
        let mut ev = Evaluation::default();
        evaluate_with(
            model,
            &self.goal.position(),
            self.rotation.as_ref(),
            &best.q,
            &mut ev,
        );
        let status = if self.bound > self.opts.tolerance.position {
            // Beyond the reach bound no posture converges: unreachable for
            // certain, with the best point found.
            SolveStatus::Unreachable
        } else if best.met {
            SolveStatus::Converged
        } else if self.every_attempt_stalled {
            SolveStatus::Unreachable
        } else {
            SolveStatus::NotConverged
        };
        self.state = State::Done;
        self.solution = Some(Solution {
            q: best.q,
            tip: best.tip,
            position_error: ev.position_error.norm(),
            orientation_error: ev.orientation_error.norm(),
            iterations: self.iterations,
            restarts: self.restarts,
            status,
        });
    }
}
