//! Bindings of the variable-length inverted pendulum (`rom/vlip.rs`, eqs. model_vlip and
//! model_vlip_constraint): stacks of states in, stacks of results out.

use super::arrays::{array, common_len, item_or_stack, out_shape, scalar, shape_str};
use super::broadcast::{Arg, Rule};
use super::errors::{IntoPyResult, input_err, to_py};
use super::params::PyParams;
use crate::error::{HarpyError, catch_panic};
use crate::rom::vlip::{LegInput, Vlip};
use nalgebra::Vector3;
use numpy::{PyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyString, PyTuple};

/// The variable-length inverted pendulum with thrust (eqs. model_vlip, model_vlip_constraint):
/// m p̈ = m g + u_tc + J_sᵀλ, J_s p̈ = u_r, J_s = (p − c)ᵀ, the foot c fixed (no slip).
///
/// p is the CoM (m), u_tc the thrust at the CoM (N, inertial, 3-vector), u_r (m²/s²) sets
/// r·r̈ with r = p − c — i.e. d²(|r|²/2)/dt² = u_r + |ṙ|², not r̈ and not the leg length's
/// acceleration (use `u_r_for_leg_accel` for that). u_r = "hold_height" applies the u_r that
/// keeps p_z constant: the linear inverted pendulum.
#[pyclass(name = "VLIP", module = "harpy_rs", frozen)]
pub struct PyVlip {
    inner: Vlip,
}

/// VLIP run: t (n,), p, v, a, force (n, 3), multiplier and u_r (n,); status "ok" or "stopped".
#[pyclass(name = "VLIPTrajectory", module = "harpy_rs", frozen)]
pub struct PyVlipTrajectory {
    #[pyo3(get)]
    t: Py<PyArrayDyn<f64>>,
    /// CoM positions (n, 3), m.
    #[pyo3(get)]
    p: Py<PyArrayDyn<f64>>,
    /// CoM velocities (n, 3), m/s.
    #[pyo3(get)]
    v: Py<PyArrayDyn<f64>>,
    /// CoM accelerations (n, 3), m/s².
    #[pyo3(get)]
    a: Py<PyArrayDyn<f64>>,
    /// Leg force J_sᵀλ = λ (p − c) (n, 3), N: the ground reaction force while in the friction cone.
    #[pyo3(get)]
    force: Py<PyArrayDyn<f64>>,
    /// λ (n,), N/m.
    #[pyo3(get)]
    multiplier: Py<PyArrayDyn<f64>>,
    /// u_r applied (n,), m²/s².
    #[pyo3(get)]
    u_r: Py<PyArrayDyn<f64>>,
    /// The foot point c (3,), m.
    #[pyo3(get)]
    foot: Py<PyArrayDyn<f64>>,
    /// "ok", or "stopped" (singular leg or blow-up; see message).
    #[pyo3(get)]
    status: String,
    #[pyo3(get)]
    message: String,
    #[pyo3(get)]
    dt: f64,
}

#[pymethods]
impl PyVlipTrajectory {
    fn __len__(&self, py: Python<'_>) -> usize {
        self.t.bind(py).len()
    }
    fn __repr__(&self, py: Python<'_>) -> String {
        format!("VLIPTrajectory(n={}, dt={}, status={:?})", self.__len__(py), self.dt, self.status)
    }
}

/// A leg input for stacks: "hold_height", or u_r as a scalar or (N,).
enum LegArg {
    Hold,
    Values(Vec<f64>, Option<usize>),
}

fn leg_arg(obj: &Bound<'_, PyAny>) -> PyResult<LegArg> {
    if let Ok(s) = obj.cast::<PyString>() {
        let s = s.to_str()?;
        return if s == "hold_height" {
            Ok(LegArg::Hold)
        } else {
            Err(input_err("u_r", "a number, an array (N,) or \"hold_height\"", format!("{s:?}")))
        };
    }
    let (v, n) = scalar_or_stack(obj, "u_r")?;
    Ok(LegArg::Values(v, n))
}

/// A number or an (N,) array of finite numbers (item_or_stack's scalar case goes through
/// np.ascontiguousarray, which turns Python scalars into (1,) arrays).
fn scalar_or_stack(obj: &Bound<'_, PyAny>, field: &'static str) -> PyResult<(Vec<f64>, Option<usize>)> {
    let a = Arg::new(obj, field, Rule::Finite)?;
    let n = match a.shape() {
        [] => None,
        [n] => Some(*n),
        s => return Err(input_err(field, "a number or shape (N,)", format!("shape {}", shape_str(s)))),
    };
    // Logical (row-major) order whatever the layout.
    let v: Vec<f64> = a.view().iter().copied().collect();
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        let f = if n.is_some() { format!("{field}[{i}]") } else { field.to_string() };
        return Err(input_err(f, "a finite number", v[i]));
    }
    Ok((v, n))
}

fn vec3_or_stack(obj: Option<&Bound<'_, PyAny>>, field: &str) -> PyResult<(Vec<f64>, Option<usize>)> {
    match obj {
        Some(o) if !o.is_none() => item_or_stack(o, field, &[3]),
        _ => Ok((vec![0.0; 3], None)),
    }
}

fn v3(data: &[f64], n: Option<usize>, i: usize) -> Vector3<f64> {
    let k = if n.is_some() { 3 * i } else { 0 };
    Vector3::new(data[k], data[k + 1], data[k + 2])
}

impl PyVlip {
    /// Evaluates `f(p, c, leg, u_tc)` per row of the (broadcast) stacks.
    fn per_state<const K: usize>(
        &self,
        py: Python<'_>,
        p: &Bound<'_, PyAny>,
        leg: Option<LegArg>,
        u_tc: Option<&Bound<'_, PyAny>>,
        foot: Option<&Bound<'_, PyAny>>,
        f: impl Fn(&Vlip, &Vector3<f64>, &Vector3<f64>, LegInput, &Vector3<f64>) -> crate::error::Result<[f64; K]>,
    ) -> PyResult<Py<PyAny>> {
        let (pd, np_) = item_or_stack(p, "p", &[3])?;
        let (ud, nu) = vec3_or_stack(u_tc, "u_tc")?;
        let (cd, nc) = vec3_or_stack(foot, "foot")?;
        let (ld, nl, hold) = match leg {
            None | Some(LegArg::Hold) => (vec![0.0], None, true),
            Some(LegArg::Values(v, n)) => (v, n, false),
        };
        let n = common_len(&[("p", np_), ("u_r", nl), ("u_tc", nu), ("foot", nc)])?;
        let mut out = Vec::with_capacity(K * n.unwrap_or(1));
        for i in 0..n.unwrap_or(1) {
            let legi = if hold { LegInput::HoldHeight } else { LegInput::Ur(ld[if nl.is_some() { i } else { 0 }]) };
            let r = f(&self.inner, &v3(&pd, np_, i), &v3(&cd, nc, i), legi, &v3(&ud, nu, i)).map_err(|e| {
                // Name the row of a stack in the message.
                if n.is_some() { to_py(reindex(e, i)) } else { to_py(e) }
            })?;
            out.extend_from_slice(&r);
        }
        let inner: &[usize] = if K == 1 { &[] } else { &[K] };
        if K == 1 && n.is_none() {
            return Ok(out[0].into_pyobject(py)?.into_any().unbind());
        }
        Ok(array(py, out, &out_shape(n, inner))?.into_any().unbind())
    }
}

/// Appends a stack row to an InvalidInput's field ("p" → "p[3]").
fn reindex(e: HarpyError, i: usize) -> HarpyError {
    match e {
        HarpyError::InvalidInput { field, expected, got } => {
            HarpyError::InvalidInput { field: format!("{field}[{i}]"), expected, got }
        }
        other => other,
    }
}

#[pymethods]
impl PyVlip {
    /// mass: the total mass m (kg, > 0); g (m/s², > 0) acts along −z.
    #[new]
    #[pyo3(signature = (mass, g = 9.81))]
    fn new(mass: f64, g: f64) -> PyResult<Self> {
        Ok(PyVlip { inner: Vlip::new(mass, g).py()? })
    }

    /// The VLIP of a robot: its total mass and g.
    #[staticmethod]
    fn from_params(params: PyRef<'_, PyParams>) -> PyResult<Self> {
        let p = params.inner;
        Ok(PyVlip { inner: Vlip::new(p.total_mass(), p.g).py()? })
    }

    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass
    }

    #[getter]
    fn g(&self) -> f64 {
        self.inner.g
    }

    /// p̈ (3,) or (N, 3), m/s², of eq. model_vlip with λ from the constraint:
    /// λ = m (u_r − r·(g + u_tc/m))/|r|². p (3,)/(N, 3); u_r scalar, (N,) or "hold_height";
    /// u_tc (3,)/(N, 3) (default zero); foot c (3,)/(N, 3) (default origin).
    #[pyo3(signature = (p, u_r, u_tc = None, foot = None))]
    fn acceleration(
        &self,
        py: Python<'_>,
        p: &Bound<'_, PyAny>,
        u_r: &Bound<'_, PyAny>,
        u_tc: Option<&Bound<'_, PyAny>>,
        foot: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let leg = leg_arg(u_r)?;
        self.per_state::<3>(py, p, Some(leg), u_tc, foot, |m, p, c, leg, u| {
            let a = m.respond(p, c, leg, u)?.accel;
            Ok([a.x, a.y, a.z])
        })
    }

    /// The leg force J_sᵀλ = λ (p − c) (3,) or (N, 3), N — the ground reaction force as long as
    /// it lies in the friction cone (λ < 0 would need a pulling foot).
    #[pyo3(signature = (p, u_r, u_tc = None, foot = None))]
    fn leg_force(
        &self,
        py: Python<'_>,
        p: &Bound<'_, PyAny>,
        u_r: &Bound<'_, PyAny>,
        u_tc: Option<&Bound<'_, PyAny>>,
        foot: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let leg = leg_arg(u_r)?;
        self.per_state::<3>(py, p, Some(leg), u_tc, foot, |m, p, c, leg, u| {
            let f = m.respond(p, c, leg, u)?.leg_force(&(p - c));
            Ok([f.x, f.y, f.z])
        })
    }

    /// The u_r (m²/s²) that holds the CoM height (p̈_z = 0): float or (N,). Needs p_z > c_z.
    #[pyo3(signature = (p, u_tc = None, foot = None))]
    fn u_r_hold_height(
        &self,
        py: Python<'_>,
        p: &Bound<'_, PyAny>,
        u_tc: Option<&Bound<'_, PyAny>>,
        foot: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        self.per_state::<1>(py, p, None, u_tc, foot, |m, p, c, _, u| Ok([m.u_r_hold_height(p, c, u)?]))
    }

    /// u_r (m²/s²) for a desired leg-length acceleration l̈ (m/s², l = |p − c|):
    /// u_r = l l̈ + l̇² − |ṗ|². p, v (3,)/(N, 3); l_ddot scalar or (N,).
    #[pyo3(signature = (p, v, l_ddot, foot = None))]
    fn u_r_for_leg_accel(
        &self,
        py: Python<'_>,
        p: &Bound<'_, PyAny>,
        v: &Bound<'_, PyAny>,
        l_ddot: &Bound<'_, PyAny>,
        foot: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let (pd, np_) = item_or_stack(p, "p", &[3])?;
        let (vd, nv) = item_or_stack(v, "v", &[3])?;
        let (ld, nl) = scalar_or_stack(l_ddot, "l_ddot")?;
        let (cd, nc) = vec3_or_stack(foot, "foot")?;
        let n = common_len(&[("p", np_), ("v", nv), ("l_ddot", nl), ("foot", nc)])?;
        let mut out = Vec::with_capacity(n.unwrap_or(1));
        for i in 0..n.unwrap_or(1) {
            let l = ld[if nl.is_some() { i } else { 0 }];
            let u = Vlip::u_r_for_leg_accel(&v3(&pd, np_, i), &v3(&vd, nv, i), &v3(&cd, nc, i), l)
                .map_err(|e| if n.is_some() { to_py(reindex(e, i)) } else { to_py(e) })?;
            out.push(u);
        }
        if n.is_none() {
            return Ok(out[0].into_pyobject(py)?.into_any().unbind());
        }
        Ok(array(py, out, &out_shape(n, &[]))?.into_any().unbind())
    }

    /// Fixed-step RK4 run from CoM position p0 and velocity v0 (3,) for `duration` s with step
    /// dt about the fixed foot. u_r: a number, one per step (n_steps,), or "hold_height";
    /// u_tc: None, (3,) held, or (n_steps, 3); n_steps = round(duration/dt). A singular leg
    /// (CoM on the foot, or below it with "hold_height") ends the run with status "stopped".
    #[pyo3(signature = (p0, v0, duration, dt, u_r, u_tc = None, foot = None))]
    #[allow(clippy::too_many_arguments)]
    fn simulate(
        &self,
        py: Python<'_>,
        p0: &Bound<'_, PyAny>,
        v0: &Bound<'_, PyAny>,
        duration: &Bound<'_, PyAny>,
        dt: &Bound<'_, PyAny>,
        u_r: &Bound<'_, PyAny>,
        u_tc: Option<&Bound<'_, PyAny>>,
        foot: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyVlipTrajectory> {
        let p0 = super::arrays::fixed::<3>(p0, "p0", &[3])?;
        let v0 = super::arrays::fixed::<3>(v0, "v0", &[3])?;
        let c = match foot {
            Some(f) if !f.is_none() => super::arrays::fixed::<3>(f, "foot", &[3])?,
            _ => [0.0; 3],
        };
        let duration = scalar(duration, "duration")?;
        let dt = scalar(dt, "dt")?;
        let n_steps = crate::sim::runners::steps_in(duration, dt).py()?;
        let leg = leg_arg(u_r)?;
        let legs: (Vec<f64>, bool, bool) = match leg {
            LegArg::Hold => (vec![], true, false),
            LegArg::Values(v, None) => (v, false, false),
            LegArg::Values(v, Some(k)) if k == n_steps => (v, false, true),
            LegArg::Values(_, Some(k)) => {
                return Err(input_err(
                    "u_r",
                    format!("a number, \"hold_height\" or shape ({n_steps},) (one per step)"),
                    format!("shape ({k},)"),
                ));
            }
        };
        let (mut ud, nu) = vec3_or_stack(u_tc, "u_tc")?;
        let mut u_seq = match nu {
            None => false,
            Some(k) if k == n_steps => true,
            Some(k) => {
                return Err(input_err(
                    "u_tc",
                    format!("shape (3,) or ({n_steps}, 3) (one row per step)"),
                    format!("shape ({k}, 3)"),
                ));
            }
        };
        let mut legs = legs;
        if n_steps == 0 {
            // No step: an empty schedule has nothing to hold; the single sample sees zeros.
            if u_seq {
                (ud, u_seq) = (vec![0.0; 3], false);
            }
            if legs.2 {
                legs = (vec![0.0], false, false);
            }
        }
        let model = self.inner;
        let (p0v, v0v, cv) = (Vector3::from(p0), Vector3::from(v0), Vector3::from(c));
        let run = || {
            let inputs = |k: usize| {
                let leg = if legs.1 { LegInput::HoldHeight } else { LegInput::Ur(legs.0[if legs.2 { k } else { 0 }]) };
                (leg, v3(&ud, if u_seq { Some(0) } else { None }, if u_seq { k } else { 0 }))
            };
            model.simulate(&p0v, &v0v, &cv, dt, n_steps, &inputs)
        };
        let tr = if n_steps > 4096 { py.detach(|| catch_panic(run)) } else { catch_panic(run) }.py()?;
        let n = tr.len();
        Ok(PyVlipTrajectory {
            t: array(py, tr.t, &[n])?.unbind(),
            p: array(py, tr.p, &[n, 3])?.unbind(),
            v: array(py, tr.v, &[n, 3])?.unbind(),
            a: array(py, tr.a, &[n, 3])?.unbind(),
            force: array(py, tr.force, &[n, 3])?.unbind(),
            multiplier: array(py, tr.lambda, &[n])?.unbind(),
            u_r: array(py, tr.u_r, &[n])?.unbind(),
            foot: array(py, c.to_vec(), &[3])?.unbind(),
            status: if tr.status_ok { "ok".into() } else { "stopped".into() },
            message: tr.message,
            dt,
        })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let v = slf.get().inner;
        PyTuple::new(slf.py(), [slf.get_type().into_any(), (v.mass, v.g).into_pyobject(slf.py())?.into_any()])
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyVlip>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!("VLIP(mass={}, g={})", self.inner.mass, self.inner.g)
    }
}

/// Registers the VLIP classes on the extension module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyVlip>()?;
    m.add_class::<PyVlipTrajectory>()?;
    Ok(())
}
