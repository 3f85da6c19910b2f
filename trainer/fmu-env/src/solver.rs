//! The ODE solvers of Model Exchange: methods of the `differential-equations` crate behind one
//! object-safe [`Stepper`] (one accepted step at a time, dense output inside the last step), and
//! their settings from the binding's `[solver]` table.
//!
//! Radau5 is not offered: in `differential-equations` 0.7 it panics on states whose size is
//! known only at run time (`Vec<f64>`, an FMU's states), found by a probe on the Robertson problem.

use std::panic::{catch_unwind, AssertUnwindSafe};

use differential_equations::error::Error as SolverError;
use differential_equations::interpolate::Interpolation;
use differential_equations::ode::{OrdinaryNumericalMethod, ODE};
use differential_equations::prelude::{
    BackwardDifferentiationFormula, DiagonallyImplicitRungeKutta, ExplicitRungeKutta,
};
use serde::Deserialize;

use crate::binding::SolverBinding;
use crate::EnvError;

/// An integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Variable-order BDF (orders 1-5, Newton on a finite-difference Jacobian): stiff models.
    Bdf,
    /// ESDIRK3(2) of Kennedy and Carpenter (L-stable, 4 stages): stiff models, cheap restarts.
    Esdirk34,
    /// Dormand-Prince 5(4): non-stiff models.
    Dopri5,
    /// Dormand-Prince 8(5,3): non-stiff models at tight tolerances.
    Dop853,
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Method::Bdf => "bdf",
            Method::Esdirk34 => "esdirk34",
            Method::Dopri5 => "dopri5",
            Method::Dop853 => "dop853",
        })
    }
}

/// How a Model Exchange FMU is integrated: the binding's `[solver]`, defaults filled in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// The method.
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance (times each state's nominal value).
    pub atol: f64,
    /// Most solver steps and events within one RL step.
    pub max_steps: usize,
    /// Width, relative to max(1, |t|), to which a state event's time is located.
    pub event_tolerance: f64,
    /// Most event iterations at one time instant.
    pub max_event_iterations: usize,
}

impl Default for SolverSettings {
    fn default() -> SolverSettings {
        SolverSettings {
            method: Method::Esdirk34,
            rtol: 1e-6,
            atol: 1e-8,
            max_steps: 100_000,
            event_tolerance: 1e-10,
            max_event_iterations: 100,
        }
    }
}

impl SolverSettings {
    /// The binding's `[solver]` over the defaults, each value checked.
    pub fn resolve(binding: Option<&SolverBinding>) -> Result<SolverSettings, EnvError> {
        let d = SolverSettings::default();
        let Some(b) = binding else { return Ok(d) };
        let positive = |name: &str, value: Option<f64>, default: f64| match value {
            Some(v) if !(v.is_finite() && v > 0.0) => Err(EnvError::Binding(format!(
                "[solver] {name} = {v}: must be a finite number > 0"
            ))),
            Some(v) => Ok(v),
            None => Ok(default),
        };
        let count = |name: &str, value: Option<usize>, default: usize| match value {
            Some(0) => Err(EnvError::Binding(format!("[solver] {name} must be >= 1"))),
            Some(v) => Ok(v),
            None => Ok(default),
        };
        Ok(SolverSettings {
            method: b.method.unwrap_or(d.method),
            rtol: positive("rtol", b.rtol, d.rtol)?,
            atol: positive("atol", b.atol, d.atol)?,
            max_steps: count("max_steps", b.max_steps, d.max_steps)?,
            event_tolerance: positive("event_tolerance", b.event_tolerance, d.event_tolerance)?,
            max_event_iterations: count(
                "max_event_iterations",
                b.max_event_iterations,
                d.max_event_iterations,
            )?,
        })
    }
}

/// f(t, x, dx): writes dx/dt at (t, x) into dx (of x's length).
pub(crate) type Derivatives<'a> = &'a dyn Fn(f64, &[f64], &mut [f64]);

/// The right-hand side dx/dt = f(t, x) the solver integrates.
pub(crate) struct Rhs<'a> {
    /// f.
    pub f: Derivatives<'a>,
}

impl ODE<f64, Vec<f64>> for Rhs<'_> {
    fn diff(&self, t: f64, y: &Vec<f64>, dydt: &mut Vec<f64>) {
        // some methods hand over a derivative buffer still empty before their first call
        dydt.resize(y.len(), 0.0);
        (self.f)(t, y, dydt);
    }
}

/// One solver over an interval: initialised at (t0, x0), stepped to the interval's end.
pub(crate) trait Stepper {
    /// Starts at (t0, x0), heading for tf.
    fn start(&mut self, rhs: &Rhs, t0: f64, tf: f64, x0: &[f64]) -> Result<(), String>;
    /// One accepted step (its size set before by [`Stepper::limit_step`] where needed).
    fn advance(&mut self, rhs: &Rhs) -> Result<(), String>;
    /// Time of the last accepted step.
    fn t(&self) -> f64;
    /// Time before the last accepted step.
    fn t_prev(&self) -> f64;
    /// State at [`Stepper::t`].
    fn x(&self) -> &[f64];
    /// The size of the next step.
    fn h(&self) -> f64;
    /// Makes the next step at most `h` long.
    fn limit_step(&mut self, h: f64);
    /// The dense output at `t` within the last step.
    fn x_at(&mut self, t: f64) -> Result<Vec<f64>, String>;
}

impl<M> Stepper for M
where
    M: OrdinaryNumericalMethod<f64, Vec<f64>> + Interpolation<f64, Vec<f64>>,
{
    fn start(&mut self, rhs: &Rhs, t0: f64, tf: f64, x0: &[f64]) -> Result<(), String> {
        let x0 = x0.to_vec();
        caught(|| self.init(rhs, t0, tf, &x0).map(|_| ()))
    }

    fn advance(&mut self, rhs: &Rhs) -> Result<(), String> {
        caught(|| self.step(rhs).map(|_| ()))
    }

    fn t(&self) -> f64 {
        OrdinaryNumericalMethod::t(self)
    }

    fn t_prev(&self) -> f64 {
        OrdinaryNumericalMethod::t_prev(self)
    }

    fn x(&self) -> &[f64] {
        self.y()
    }

    fn h(&self) -> f64 {
        OrdinaryNumericalMethod::h(self)
    }

    fn limit_step(&mut self, h: f64) {
        if OrdinaryNumericalMethod::h(self) > h {
            self.set_h(h);
        }
    }

    fn x_at(&mut self, t: f64) -> Result<Vec<f64>, String> {
        caught(|| self.interpolate(t))
    }
}

/// What a solver error means, and what to change.
fn describe(error: SolverError<f64, Vec<f64>>) -> String {
    match error {
        SolverError::MaxSteps { t, .. } => format!(
            "the solver took [solver] max_steps steps and stopped at t = {t} (a stiff model under an explicit method, or a blow-up)"
        ),
        SolverError::StepSize { t, .. } => format!(
            "the step size collapsed at t = {t} (a singularity, or a stiff model: try method = \"bdf\")"
        ),
        SolverError::Stiffness { t, .. } => format!(
            "the solver gave up at t = {t} on a stiffness test (a singularity, or a stiff model under an explicit method: esdirk34 and bdf are implicit)"
        ),
        SolverError::LinearAlgebra { t, msg, .. } => {
            format!("the Newton iteration failed at t = {t}: {msg}")
        }
        other => format!("{other:?}"),
    }
}

/// A solver call's result, with its error and any panic inside the crate as text.
fn caught<R>(call: impl FnOnce() -> Result<R, SolverError<f64, Vec<f64>>>) -> Result<R, String> {
    match catch_unwind(AssertUnwindSafe(call)) {
        Ok(result) => result.map_err(describe),
        Err(panic) => Err(format!(
            "the ODE solver panicked: {}",
            panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("(no message)")
        )),
    }
}

/// A model without continuous states: time advances to the interval's end in one step.
#[derive(Default)]
struct Timeline {
    t: f64,
    t_prev: f64,
    tf: f64,
}

impl Stepper for Timeline {
    fn start(&mut self, _rhs: &Rhs, t0: f64, tf: f64, _x0: &[f64]) -> Result<(), String> {
        (self.t, self.t_prev, self.tf) = (t0, t0, tf);
        Ok(())
    }

    fn advance(&mut self, _rhs: &Rhs) -> Result<(), String> {
        (self.t_prev, self.t) = (self.t, self.tf);
        Ok(())
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn t_prev(&self) -> f64 {
        self.t_prev
    }

    fn x(&self) -> &[f64] {
        &[]
    }

    fn h(&self) -> f64 {
        self.tf - self.t
    }

    fn limit_step(&mut self, h: f64) {
        self.tf = self.tf.min(self.t + h);
    }

    fn x_at(&mut self, _t: f64) -> Result<Vec<f64>, String> {
        Ok(Vec::new())
    }
}

/// A fresh solver of `settings`' method for `states` states, first step `h0` (0: its own
/// estimate), absolute tolerance `atol` per state.
pub(crate) fn stepper(
    settings: &SolverSettings,
    states: usize,
    h0: f64,
    atol: Vec<f64>,
) -> Box<dyn Stepper> {
    if states == 0 {
        return Box::new(Timeline::default());
    }
    // Every method takes the same tolerances, first step and step budget.
    macro_rules! configured {
        ($solver:expr) => {
            Box::new(
                $solver
                    .rtol(settings.rtol)
                    .atol(atol)
                    .h0(h0)
                    .max_steps(settings.max_steps),
            )
        };
    }
    match settings.method {
        Method::Bdf => configured!(BackwardDifferentiationFormula::adaptive()),
        Method::Esdirk34 => configured!(DiagonallyImplicitRungeKutta::esdirk324l2sa()),
        Method::Dopri5 => configured!(ExplicitRungeKutta::dopri5()),
        Method::Dop853 => configured!(ExplicitRungeKutta::dop853()),
    }
}
