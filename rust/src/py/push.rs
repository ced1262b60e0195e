//! `Push`: a force over a time window on the body; and the pushes of a run from Python (`Push`
//! objects or the dicts result files keep).

use super::arrays::{array, fixed, scalar};
use super::errors::{IntoPyResult, input_err};
use crate::sim::push::Push;
use nalgebra::Vector3;
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A force over a time window at a point of the body (inertial force, N).
#[pyclass(name = "Push", module = "harpy_rs", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyPush {
    pub inner: Push,
}

#[pymethods]
impl PyPush {
    /// `point` is "body" (the body CoM p_B) or a (3,) offset from p_B in the body frame, m.
    #[new]
    #[pyo3(signature = (force, point = None, *, t0, duration))]
    fn new(force: &Bound<'_, PyAny>, point: Option<&Bound<'_, PyAny>>, t0: f64, duration: f64) -> PyResult<Self> {
        let f = fixed::<3>(force, "force", &[3])?;
        let pt = match point {
            None => [0.0; 3],
            Some(p) if p.is_none() => [0.0; 3],
            Some(p) => match p.extract::<String>() {
                Ok(s) if s == "body" => [0.0; 3],
                Ok(s) => return Err(input_err("point", "\"body\" or a (3,) body-frame offset", format!("{s:?}"))),
                Err(_) => fixed::<3>(p, "point", &[3])?,
            },
        };
        let push = Push { force: Vector3::from(f), point: Vector3::from(pt), t0, duration };
        push.validate("Push").py()?;
        Ok(PyPush { inner: push })
    }

    #[getter]
    fn force<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        array(py, self.inner.force.as_slice().to_vec(), &[3])
    }
    #[getter]
    fn point<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        array(py, self.inner.point.as_slice().to_vec(), &[3])
    }
    #[getter]
    fn t0(&self) -> f64 {
        self.inner.t0
    }
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }
    /// Impulse force × duration, N·s.
    #[getter]
    fn impulse<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        array(py, (self.inner.force * self.inner.duration).as_slice().to_vec(), &[3])
    }

    /// Pickled as `functools.partial(Push, t0=..., duration=...)` applied to (force, point): the
    /// constructor's own call (t0 and duration are keyword-only).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, pyo3::types::PyTuple>)> {
        let py = slf.py();
        let p = slf.get().inner;
        let kwargs = PyDict::new(py);
        kwargs.set_item("t0", p.t0)?;
        kwargs.set_item("duration", p.duration)?;
        let make = py.import("functools")?.getattr("partial")?.call((slf.get_type(),), Some(&kwargs))?;
        let (force, point) = (p.force.as_slice().to_vec(), p.point.as_slice().to_vec());
        Ok((make, (force, point).into_pyobject(py)?))
    }

    fn __repr__(&self) -> String {
        let (f, p) = (self.inner.force, self.inner.point);
        let point = if p == Vector3::zeros() { String::new() } else { format!(", point=[{}, {}, {}]", p.x, p.y, p.z) };
        format!(
            "Push(force=[{}, {}, {}]{point}, t0={}, duration={})",
            f.x, f.y, f.z, self.inner.t0, self.inner.duration
        )
    }
}

/// One push: a `Push`, or a dict {"force": (3,), "point": "body" | (3,), "t0": s, "duration": s}
/// (the form result files keep).
fn push_from(item: &Bound<'_, PyAny>, field: &str) -> PyResult<Push> {
    if let Ok(p) = item.cast::<PyPush>() {
        return Ok(p.get().inner);
    }
    let Ok(d) = item.cast::<PyDict>() else {
        return Err(input_err(field, "a harpy_rs.Push or a push dict", super::errors::type_name(item)));
    };
    for (k, _) in d.iter() {
        let k: String = k.extract().unwrap_or_default();
        if !["force", "point", "t0", "duration"].contains(&k.as_str()) {
            return Err(input_err(field, "a push dict with keys force, point, t0, duration", format!("key {k:?}")));
        }
    }
    let need = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(k)?.ok_or_else(|| input_err(format!("{field}.{k}"), "a value", "nothing (missing)"))
    };
    let force = fixed::<3>(&need("force")?, &format!("{field}.force"), &[3])?;
    let point = match d.get_item("point")? {
        None => [0.0; 3],
        Some(p) if p.is_none() => [0.0; 3],
        Some(p) if p.extract::<String>().is_ok_and(|s| s == "body") => [0.0; 3],
        Some(p) => fixed::<3>(&p, &format!("{field}.point"), &[3])?,
    };
    let t0 = scalar(&need("t0")?, &format!("{field}.t0"))?;
    let duration = scalar(&need("duration")?, &format!("{field}.duration"))?;
    let push = Push { force: Vector3::from(force), point: Vector3::from(point), t0, duration };
    push.validate(field).py()?;
    Ok(push)
}

/// A sequence of pushes (`Push` objects or push dicts; None: no pushes).
pub fn pushes_from(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Push>> {
    let mut out = Vec::new();
    if let Some(seq) = obj {
        if seq.is_none() {
            return Ok(out);
        }
        if seq.cast::<PyPush>().is_ok() || seq.cast::<PyDict>().is_ok() {
            out.push(push_from(seq, "pushes")?);
        } else {
            let items = seq
                .try_iter()
                .map_err(|_| input_err("pushes", "a sequence of harpy_rs.Push", super::errors::type_name(seq)))?;
            for (i, item) in items.enumerate() {
                out.push(push_from(&item?, &format!("pushes[{i}]"))?);
            }
        }
    }
    // Each push was checked; their timing against the step (and their overlap) is checked by
    // the runner that knows the step.
    Ok(out)
}

/// A push as the dict `push_from` reads.
pub fn push_dict<'py>(py: Python<'py>, p: &Push) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("force", p.force.as_slice().to_vec())?;
    d.set_item("point", p.point.as_slice().to_vec())?;
    d.set_item("t0", p.t0)?;
    d.set_item("duration", p.duration)?;
    Ok(d)
}

/// The comparisons that checking `pushes` against the step `dt` makes (raises what the check
/// raises): how the tests show that no list of pushes makes validation super-linear.
#[pyfunction]
pub fn _push_check_comparisons(pushes: &Bound<'_, PyAny>, dt: f64) -> PyResult<u64> {
    let pushes = pushes_from(Some(pushes))?;
    let (outcome, comparisons) = crate::sim::push::validate_pushes_counted(&pushes, dt);
    outcome.py()?;
    Ok(comparisons)
}
