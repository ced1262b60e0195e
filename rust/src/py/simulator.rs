//! `Simulator`: the stepping simulator a Python controller drives, one call per step or n.

use super::arrays::{array, fixed, fixed_or_zero, integer, scalar};
use super::errors::{IntoPyResult, SimulationError, to_py};
use super::params::PyParams;
use super::push::pushes_from;
use super::terrain::PyTerrain;
use crate::error::{HarpyError, catch_panic};
use crate::model::dynamics::{Inputs, Model};
use crate::model::state::{NX, State};
use crate::numerics::integrate::Method;
use crate::sim::runners::SimulatorCore;
use crate::sim::status::Status;
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use std::sync::{Mutex, MutexGuard, TryLockError};

/// A stepping simulator for a controller written in Python: `sim.step(u_joint, u_thrust)`.
/// It belongs to one thread at a time: a call while another thread's call runs raises (make one
/// per thread, or `copy()` it).
#[pyclass(name = "Simulator", module = "harpy_rs", frozen)]
pub struct PySimulator {
    core: Mutex<SimulatorCore>,
}

impl PySimulator {
    fn of(core: SimulatorCore) -> Self {
        PySimulator { core: Mutex::new(core) }
    }

    /// The simulator's state, or an error when another thread is using it.
    fn lock(&self) -> PyResult<MutexGuard<'_, SimulatorCore>> {
        match self.core.try_lock() {
            Ok(g) => Ok(g),
            // A panic in an earlier call cannot have left a half-made state behind that we would
            // read: the core writes its state only after a finished step.
            Err(TryLockError::Poisoned(e)) => Ok(e.into_inner()),
            Err(TryLockError::WouldBlock) => Err(super::errors::in_use_err(
                "Simulator: in use by another thread (a Simulator belongs to one thread at a time: make one per thread, or copy() it)",
            )),
        }
    }
}

#[pymethods]
impl PySimulator {
    /// Default method "verlet" (second order, stable on the stiff friction at 1 ms steps, as
    /// `simulate_walk` steps).
    #[new]
    #[pyo3(signature = (params, x0, dt, method = None, terrain = None))]
    fn new(
        params: PyRef<'_, PyParams>,
        x0: &Bound<'_, PyAny>,
        dt: &Bound<'_, PyAny>,
        method: Option<&str>,
        terrain: Option<PyRef<'_, PyTerrain>>,
    ) -> PyResult<Self> {
        let model = Model::new(params.inner, terrain.map(|t| t.inner).unwrap_or_default()).py()?;
        let x = State::from_slice("x0", &fixed::<NX>(x0, "x0", &[NX])?).py()?;
        let dt = scalar(dt, "dt")?;
        let method = method.map(Method::parse).transpose().py()?.unwrap_or_default();
        Ok(PySimulator::of(SimulatorCore::new(model, x, dt, method).py()?))
    }

    /// Advances n steps with the inputs held and returns the new state (30,). On a blow-up
    /// the state stays at the last good one and SimulationError is raised (with .status, .t,
    /// .state).
    #[pyo3(signature = (u_joint = None, u_thrust = None, n = None, pushes = None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        u_joint: Option<&Bound<'py, PyAny>>,
        u_thrust: Option<&Bound<'py, PyAny>>,
        n: Option<&Bound<'py, PyAny>>,
        pushes: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = match n {
            Some(k) if !k.is_none() => integer(k, "n", 0, u64::MAX)? as usize,
            _ => 1,
        };
        let mut core = self.lock()?;
        if core.status != Status::Ok {
            return Err(failure(py, &core));
        }
        let uj = fixed_or_zero::<6>(u_joint, "u_joint")?;
        let ut = fixed_or_zero::<6>(u_thrust, "u_thrust")?;
        let u = Inputs::from_rows(&uj, &ut);
        let pushes = pushes_from(pushes)?;
        core.check_pushes(&pushes).py()?;
        let c: &mut SimulatorCore = &mut core;
        let stepped = if n > 64 {
            py.detach(|| {
                let mut interrupt = || Python::attach(|py| py.check_signals().is_err());
                catch_panic(|| Ok(c.step(&u, n, &pushes, &mut interrupt)))
            })
        } else {
            catch_panic(|| Ok(c.step(&u, n, &pushes, &mut || false)))
        };
        if let Err(e) = stepped {
            // A bug stopped the step midway: the state is not to be trusted (reset() starts over).
            core.status = Status::Error;
            return Err(to_py(e));
        }
        match core.status {
            Status::Ok => array(py, core.x.to_array().to_vec(), &[NX]),
            Status::Interrupted => {
                core.status = Status::Ok;
                Err(to_py(HarpyError::Interrupted))
            }
            _ => Err(failure(py, &core)),
        }
    }

    /// Current state (30,), a copy.
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        array(py, self.lock()?.x.to_array().to_vec(), &[NX])
    }

    /// Current time, s.
    #[getter]
    fn t(&self) -> PyResult<f64> {
        Ok(self.lock()?.time())
    }

    #[getter]
    fn dt(&self) -> PyResult<f64> {
        Ok(self.lock()?.stepper.dt)
    }

    #[getter]
    fn method(&self) -> PyResult<&'static str> {
        Ok(self.lock()?.stepper.method.name())
    }

    /// Ground forces [f_FL, f_FR] (6,) applied over the last step.
    #[getter]
    fn ground_forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let g = self.lock()?.last.ground;
        array(py, vec![g[0].x, g[0].y, g[0].z, g[1].x, g[1].y, g[1].z], &[6])
    }

    /// "ok", or why the simulator stopped.
    #[getter]
    fn status(&self) -> PyResult<&'static str> {
        Ok(self.lock()?.status.name())
    }

    #[getter]
    fn message(&self) -> PyResult<String> {
        Ok(self.lock()?.message.clone())
    }

    /// Restarts from x0 at t = 0 (keeps params, dt and method).
    fn reset(&self, x0: &Bound<'_, PyAny>) -> PyResult<()> {
        let x = State::from_slice("x0", &fixed::<NX>(x0, "x0", &[NX])?).py()?;
        self.lock()?.reset(x);
        Ok(())
    }

    /// An independent copy (for branching rollouts).
    fn copy(&self) -> PyResult<Self> {
        Ok(PySimulator::of(self.lock()?.clone()))
    }

    fn __copy__(&self) -> PyResult<Self> {
        self.copy()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> PyResult<Self> {
        self.copy()
    }

    fn __repr__(&self) -> String {
        match self.core.try_lock() {
            Ok(c) => format!(
                "Simulator(t={:.4}, dt={}, method={:?}, status={:?})",
                c.time(),
                c.stepper.dt,
                c.stepper.method.name(),
                c.status.name()
            ),
            Err(_) => "Simulator(in use by another thread)".into(),
        }
    }
}

/// The SimulationError of a stopped simulator, carrying its status, time and last good state.
fn failure(py: Python<'_>, core: &SimulatorCore) -> PyErr {
    let err = SimulationError::new_err(core.message.clone());
    let v = err.value(py);
    let _ = v.setattr("status", core.status.name());
    let _ = v.setattr("t", core.time());
    if let Ok(x) = array(py, core.x.to_array().to_vec(), &[NX]) {
        let _ = v.setattr("state", x);
    }
    err
}
