//! Model Exchange: the host side of an ME FMU. One RL step integrates the continuous states x
//! over [t, t + h] with the binding's ODE solver (dx/dt from `fmi2GetDerivatives` /
//! `fmi3GetContinuousStateDerivatives`, inputs held), handling events by the FMI rules:
//!
//! - time events: the solver stops at `nextEventTime`;
//! - state events: an event indicator z_i changes domain (z > 0 to z <= 0 or back) within an
//!   accepted step; the time is located by bisection on the solver's dense output to
//!   `event_tolerance` · max(1, |t|), and the event happens at the bracket's right end;
//! - step events: `completedIntegratorStep` asks for event mode;
//!
//! each followed by the event iteration (`newDiscreteStates` / `updateDiscreteStates` until
//! no new discrete states are needed, at most `max_event_iterations` times), then continuous-time
//! mode again with the states and nominals re-read where the FMU says they changed.
//! `terminateSimulation` ends the episode.

use std::cell::{Cell, RefCell};

use fmi::traits::FmiModelExchange;
use fmi::EventFlags;

use crate::instance::{check, CallError, Status};
use crate::model::ModelInfo;
use crate::solver::{stepper, Rhs, SolverSettings, Stepper};
use crate::EnvError;

/// Counters of the integration, for `inspect` and the benchmark.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolverStats {
    /// Accepted solver steps.
    pub steps: u64,
    /// Evaluations of dx/dt.
    pub derivative_calls: u64,
    /// State events (an event indicator changed domain).
    pub state_events: u64,
    /// Time events (`nextEventTime` reached).
    pub time_events: u64,
    /// Step events (`completedIntegratorStep` asked for event mode).
    pub step_events: u64,
    /// Time of the last event of any kind.
    pub last_event_time: Option<f64>,
}

/// An ME instance and what the host integrates of it.
pub(crate) struct Simulated<I> {
    /// The FMU instance.
    pub fmu: I,
    /// Its `modelName`, for errors.
    model: String,
    settings: SolverSettings,
    /// Function names of this FMI version, for errors.
    names: &'static Names,
    /// Continuous states at the current time.
    x: Vec<f64>,
    nominals: Vec<f64>,
    /// Event indicators at the current time.
    z: Vec<f64>,
    next_time_event: Option<f64>,
    /// The last accepted step size, the next interval's first guess.
    last_h: f64,
    /// Solver steps and events left in this RL step (`max_steps` at its start): a bound that
    /// chattering events or an FMU repeating a time event cannot loop past.
    budget: usize,
    stats: SolverStats,
}

/// The ME functions' names in one FMI version.
pub(crate) struct Names {
    pub derivatives: &'static str,
    pub event_indicators: &'static str,
    pub states: &'static str,
    pub set_states: &'static str,
    pub nominals: &'static str,
    pub set_time: &'static str,
    pub enter_event_mode: &'static str,
    pub update_discrete_states: &'static str,
    pub enter_continuous_time_mode: &'static str,
    pub completed_integrator_step: &'static str,
}

/// FMI 2.0's names.
pub(crate) const NAMES2: Names = Names {
    derivatives: "fmi2GetDerivatives",
    event_indicators: "fmi2GetEventIndicators",
    states: "fmi2GetContinuousStates",
    set_states: "fmi2SetContinuousStates",
    nominals: "fmi2GetNominalsOfContinuousStates",
    set_time: "fmi2SetTime",
    enter_event_mode: "fmi2EnterEventMode",
    update_discrete_states: "fmi2NewDiscreteStates",
    enter_continuous_time_mode: "fmi2EnterContinuousTimeMode",
    completed_integrator_step: "fmi2CompletedIntegratorStep",
};

/// FMI 3.0's names.
pub(crate) const NAMES3: Names = Names {
    derivatives: "fmi3GetContinuousStateDerivatives",
    event_indicators: "fmi3GetEventIndicators",
    states: "fmi3GetContinuousStates",
    set_states: "fmi3SetContinuousStates",
    nominals: "fmi3GetNominalsOfContinuousStates",
    set_time: "fmi3SetTime",
    enter_event_mode: "fmi3EnterEventMode",
    update_discrete_states: "fmi3UpdateDiscreteStates",
    enter_continuous_time_mode: "fmi3EnterContinuousTimeMode",
    completed_integrator_step: "fmi3CompletedIntegratorStep",
};

/// How an integration over an interval ended.
enum Stop {
    /// At the interval's end.
    End,
    /// At an event (state or step) at this time; the FMU waits for event mode there.
    Event(f64),
    /// The FMU asked to end the simulation.
    Terminate,
}

/// Which states and nominals the event iteration reads back from the FMU.
#[derive(Debug, Clone, Copy)]
enum Reread {
    /// Those the FMU says changed (after an event).
    WhatChanged,
    /// All (after initialisation, where the host has none yet).
    All,
}

/// What a derivative call inside the solver ran into.
#[derive(Debug, Clone)]
enum Failure {
    /// An FMI call failed.
    Call(CallError),
    /// dx_i/dt was not finite at the states `x` (a diverging explicit method feeds huge ones).
    NonFinite {
        state: usize,
        value: f64,
        x: Vec<f64>,
    },
}

impl Failure {
    fn at(self, time: f64, model: &str) -> EnvError {
        match self {
            Failure::Call(e) => e.at(time),
            Failure::NonFinite { state, value, x } => EnvError::solver(
                model,
                format!("the derivative of continuous state {state} is {value}, at states {x:?}"),
                time,
            ),
        }
    }
}

/// Whether an event indicator is in its positive domain (FMI: z > 0 against z <= 0).
fn positive(z: f64) -> bool {
    z > 0.0
}

impl<I> Simulated<I>
where
    I: FmiModelExchange,
    <I::Status as fmi::traits::FmiStatus>::Err: Status,
{
    /// An ME instance of `model` (its numbers of continuous states and event indicators).
    pub fn new(
        fmu: I,
        model: &ModelInfo,
        settings: SolverSettings,
        names: &'static Names,
    ) -> Simulated<I> {
        let (states, indicators) = (model.continuous_states, model.event_indicators);
        Simulated {
            fmu,
            model: model.model_name.clone(),
            settings,
            names,
            x: vec![0.0; states],
            nominals: vec![1.0; states],
            z: vec![0.0; indicators],
            next_time_event: None,
            last_h: 0.0,
            budget: settings.max_steps,
            stats: SolverStats::default(),
        }
    }

    /// The solver's settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }

    /// The counters so far.
    pub fn stats(&self) -> SolverStats {
        self.stats
    }

    /// After `exitInitializationMode` (the FMU is in event mode at `t`): the event iteration,
    /// continuous-time mode, states, nominals and indicators read. Ok(true): it asks to terminate.
    pub fn begin(&mut self, t: f64) -> Result<bool, EnvError> {
        self.next_time_event = None;
        self.last_h = 0.0;
        self.iterate_events(t, Reread::All)
    }

    /// Integrates from `t0` to `t1` with the inputs as set; Ok(true): the FMU asks to terminate.
    /// Leaves the FMU at t1 with its states set (after the events due at t1), its outputs ready.
    pub fn advance(&mut self, t0: f64, t1: f64) -> Result<bool, EnvError> {
        let mut t = t0;
        self.budget = self.settings.max_steps;
        // inputs just set can move an indicator into its other domain: an event at t0
        let z_before = self.z.clone();
        self.read_indicators(t)?;
        if crossed(&z_before, &self.z) {
            self.stats.state_events += 1;
            if self.event_at(t)? {
                return Ok(true);
            }
        }
        loop {
            let time_event = self.next_time_event.filter(|&te| reached(t1, te));
            if time_event.is_some_and(|te| reached(t, te)) {
                self.stats.time_events += 1;
                if self.event_at(t)? {
                    return Ok(true);
                }
                continue;
            }
            if reached(t, t1) {
                return Ok(false);
            }
            let t_stop = time_event.unwrap_or(t1);
            match self.integrate(t, t_stop)? {
                Stop::Terminate => return Ok(true),
                Stop::Event(te) => {
                    t = te;
                    if self.event_at(te)? {
                        return Ok(true);
                    }
                }
                Stop::End => t = t_stop,
            }
        }
    }

    /// Event mode at `t`, the event iteration, back to continuous time. Ok(true): terminate.
    fn event_at(&mut self, t: f64) -> Result<bool, EnvError> {
        spend(&mut self.budget, &self.settings, &self.model, t)?;
        let names = self.names;
        let fail = |e: CallError| e.at(t);
        check(self.fmu.set_time(t), names.set_time).map_err(fail)?;
        check(self.fmu.enter_event_mode(), names.enter_event_mode).map_err(fail)?;
        self.next_time_event = None;
        self.stats.last_event_time = Some(t);
        self.iterate_events(t, Reread::WhatChanged)
    }

    /// The event iteration, then continuous-time mode, states and nominals read back as `reread`
    /// says, indicators read. Ok(true): the FMU asks to terminate.
    fn iterate_events(&mut self, t: f64, reread: Reread) -> Result<bool, EnvError> {
        let names = self.names;
        let fail = |e: CallError| e.at(t);
        let mut flags = EventFlags::default();
        let (mut states_changed, mut nominals_changed) = (false, false);
        let mut converged = false;
        for _ in 0..self.settings.max_event_iterations {
            flags.reset();
            check(
                self.fmu.update_discrete_states(&mut flags),
                names.update_discrete_states,
            )
            .map_err(fail)?;
            if flags.terminate_simulation {
                return Ok(true);
            }
            states_changed |= flags.values_of_continuous_states_changed;
            nominals_changed |= flags.nominals_of_continuous_states_changed;
            if !flags.discrete_states_need_update {
                converged = true;
                break;
            }
        }
        if !converged {
            return Err(EnvError::solver(
                &self.model,
                format!(
                    "the event iteration did not converge: {} still asked for new discrete states after {} iterations ([solver] max_event_iterations)",
                    names.update_discrete_states, self.settings.max_event_iterations
                ),
                t,
            ));
        }
        self.next_time_event = flags.next_event_time;
        check(
            self.fmu.enter_continuous_time_mode(),
            names.enter_continuous_time_mode,
        )
        .map_err(fail)?;
        let all = matches!(reread, Reread::All);
        if all || states_changed {
            check(self.fmu.get_continuous_states(&mut self.x), names.states).map_err(fail)?;
        }
        if all || nominals_changed {
            check(
                self.fmu
                    .get_nominals_of_continuous_states(&mut self.nominals),
                names.nominals,
            )
            .map_err(fail)?;
        }
        self.read_indicators(t)?;
        Ok(false)
    }

    /// Reads the event indicators into `self.z` (the FMU at its current time and states).
    fn read_indicators(&mut self, t: f64) -> Result<(), EnvError> {
        read_indicators(&mut self.fmu, self.names, &mut self.z, t)
    }

    /// Integrates from `t0` towards `t_stop` until the end, a state or step event, or
    /// termination; `self.x` follows.
    fn integrate(&mut self, t0: f64, t_stop: f64) -> Result<Stop, EnvError> {
        let names = self.names;
        let atol: Vec<f64> = self
            .nominals
            .iter()
            .map(|n| self.settings.atol * n.abs().max(f64::MIN_POSITIVE))
            .collect();
        let h0 = self.last_h.min(t_stop - t0);
        let mut solver = stepper(&self.settings, self.x.len(), h0, atol);
        let fmu = RefCell::new(&mut self.fmu);
        let failure: RefCell<Option<(Failure, f64)>> = RefCell::new(None);
        let calls = Cell::new(0u64);
        let f = |t: f64, x: &[f64], dx: &mut [f64]| {
            calls.set(calls.get() + 1);
            if failure.borrow().is_some() {
                dx.fill(0.0);
                return;
            }
            let mut fmu = fmu.borrow_mut();
            let result = check(fmu.set_time(t), names.set_time)
                .and_then(|_| check(fmu.set_continuous_states(x), names.set_states))
                .and_then(|_| check(fmu.get_continuous_state_derivatives(dx), names.derivatives));
            let bad = dx.iter().position(|d| !d.is_finite());
            let failed = match (result, bad) {
                (Err(e), _) => Some(Failure::Call(e)),
                (Ok(()), Some(state)) => Some(Failure::NonFinite {
                    state,
                    value: dx[state],
                    x: x.to_vec(),
                }),
                (Ok(()), None) => None,
            };
            if let Some(failed) = failed {
                *failure.borrow_mut() = Some((failed, t));
                dx.fill(0.0);
            }
        };
        let rhs = Rhs { f: &f };
        let mut interval = Interval {
            rhs: &rhs,
            fmu: &fmu,
            names,
            failure: &failure,
            z: &mut self.z,
            stats: &mut self.stats,
            settings: &self.settings,
            model: &self.model,
            budget: &mut self.budget,
        };
        let stop = interval.run(solver.as_mut(), t0, t_stop, &self.x);
        self.stats.derivative_calls += calls.get();
        let (stop, x) = stop?;
        self.x = x;
        self.last_h = solver.h();
        Ok(stop)
    }
}

/// Reads the event indicators of `fmu` into `z`.
fn read_indicators<I>(fmu: &mut I, names: &Names, z: &mut [f64], t: f64) -> Result<(), EnvError>
where
    I: FmiModelExchange,
    <I::Status as fmi::traits::FmiStatus>::Err: Status,
{
    if z.is_empty() {
        return Ok(());
    }
    match fmu.get_event_indicators(z) {
        Ok(true) => Ok(()),
        Ok(false) => Err(CallError {
            function: names.event_indicators,
            status: crate::FmiStatus::Discard,
        }
        .at(t)),
        Err(e) => Err(CallError {
            function: names.event_indicators,
            status: e.status(),
        }
        .at(t)),
    }
}

/// One integration interval: the solver's steps, each followed by the event checks.
struct Interval<'a, 'f, I> {
    rhs: &'a Rhs<'a>,
    fmu: &'a RefCell<&'f mut I>,
    names: &'static Names,
    failure: &'a RefCell<Option<(Failure, f64)>>,
    z: &'a mut Vec<f64>,
    stats: &'a mut SolverStats,
    settings: &'a SolverSettings,
    model: &'a str,
    budget: &'a mut usize,
}

impl<I> Interval<'_, '_, I>
where
    I: FmiModelExchange,
    <I::Status as fmi::traits::FmiStatus>::Err: Status,
{
    /// Steps from (t0, x0) towards t_stop; the stop and the state there, the FMU set to both.
    fn run(
        &mut self,
        solver: &mut dyn Stepper,
        t0: f64,
        t_stop: f64,
        x0: &[f64],
    ) -> Result<(Stop, Vec<f64>), EnvError> {
        let model = self.model;
        let solver_error = |reason: String, time: f64| EnvError::solver(model, reason, time);
        solver
            .start(self.rhs, t0, t_stop, x0)
            .map_err(|r| solver_error(r, t0))?;
        self.check_failure()?;
        loop {
            let t = solver.t();
            solver.limit_step(t_stop - t);
            solver.advance(self.rhs).map_err(|r| solver_error(r, t))?;
            self.check_failure()?;
            self.stats.steps += 1;
            spend(self.budget, self.settings, self.model, solver.t())?;
            if let Some(stop) = self.after_step(solver, t_stop)? {
                return Ok(stop);
            }
        }
    }

    /// The checks after an accepted step: a state event inside it (located), a step event,
    /// termination, or the interval's end; None: step on.
    fn after_step(
        &mut self,
        solver: &mut dyn Stepper,
        t_stop: f64,
    ) -> Result<Option<(Stop, Vec<f64>)>, EnvError> {
        let t_new = match reached(solver.t(), t_stop) {
            true => t_stop,
            false => solver.t(),
        };
        let x_new = solver.x().to_vec();
        let z_old = self.z.clone();
        self.set_point(t_new, &x_new)?;
        if crossed(&z_old, self.z) {
            self.stats.state_events += 1;
            return self.locate(solver, &z_old, t_new, x_new).map(Some);
        }
        let (mut enter_event_mode, mut terminate) = (false, false);
        check(
            self.fmu.borrow_mut().completed_integrator_step(
                true,
                &mut enter_event_mode,
                &mut terminate,
            ),
            self.names.completed_integrator_step,
        )
        .map_err(|e| e.at(t_new))?;
        Ok(if terminate {
            Some((Stop::Terminate, x_new))
        } else if enter_event_mode {
            self.stats.step_events += 1;
            Some((Stop::Event(t_new), x_new))
        } else if t_new == t_stop {
            Some((Stop::End, x_new))
        } else {
            None
        })
    }

    /// Sets the FMU to (t, x) and reads its indicators into `self.z`.
    fn set_point(&mut self, t: f64, x: &[f64]) -> Result<(), EnvError> {
        let mut fmu = self.fmu.borrow_mut();
        let fail = |e: CallError| e.at(t);
        check(fmu.set_time(t), self.names.set_time).map_err(fail)?;
        if !x.is_empty() {
            check(fmu.set_continuous_states(x), self.names.set_states).map_err(fail)?;
        }
        read_indicators(&mut **fmu, self.names, self.z, t)
    }

    /// Bisects the last step for the first time an indicator left its domain of `z_old`; the FMU
    /// set to the bracket's right end, where the event happens.
    fn locate(
        &mut self,
        solver: &mut dyn Stepper,
        z_old: &[f64],
        t_right: f64,
        x_right: Vec<f64>,
    ) -> Result<(Stop, Vec<f64>), EnvError> {
        let (mut a, mut b, mut x_b) = (solver.t_prev(), t_right, x_right);
        let tolerance = self.settings.event_tolerance * b.abs().max(1.0);
        while b - a > tolerance {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            let x_m = solver
                .x_at(m)
                .map_err(|reason| EnvError::solver(self.model, reason, m))?;
            self.set_point(m, &x_m)?;
            if crossed(z_old, self.z) {
                (b, x_b) = (m, x_m);
            } else {
                a = m;
            }
        }
        self.set_point(b, &x_b)?;
        Ok((Stop::Event(b), x_b))
    }

    /// The error a derivative call recorded, if any.
    fn check_failure(&self) -> Result<(), EnvError> {
        match self.failure.borrow_mut().take() {
            Some((failed, t)) => Err(failed.at(t, self.model)),
            None => Ok(()),
        }
    }
}

/// Takes one solver step or event from the RL step's `budget`; an error once it is spent.
fn spend(
    budget: &mut usize,
    settings: &SolverSettings,
    model: &str,
    t: f64,
) -> Result<(), EnvError> {
    match budget.checked_sub(1) {
        Some(left) => {
            *budget = left;
            Ok(())
        }
        None => Err(EnvError::solver(
            model,
            format!(
                "more than [solver] max_steps = {} solver steps and events in one RL step (a blow-up, chattering events, or a stiff model under an explicit method)",
                settings.max_steps
            ),
            t,
        )),
    }
}

/// Whether some indicator changed domain from `before` to `after`.
fn crossed(before: &[f64], after: &[f64]) -> bool {
    before
        .iter()
        .zip(after)
        .any(|(&b, &a)| positive(b) != positive(a))
}

/// Whether `t` is at or past `end`, to within rounding (1e-12 relative).
fn reached(t: f64, end: f64) -> bool {
    t >= end || end - t <= 1e-12 * end.abs().max(1.0)
}
