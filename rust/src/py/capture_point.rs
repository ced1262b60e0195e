//! Bindings of the thrust-aware capture point (`rom/capture_point.rs`): the planar functions
//! are numpy-style (every argument a scalar or an array, broadcast by numpy's rules through
//! ndarray views: `broadcast.rs`), all-scalar calls return floats; bad values are refused with
//! the argument and its index, g' <= 0 raises NotCapturableError. And the N-step capture regions.

use super::arrays::{array, scalar};
use super::broadcast::{Arg, MODERATE, Mapped, Rule, map, map_checked_in, out_bool, out_f64, out_f64_checked, out_i64};
use super::errors::{IntoPyResult, input_err};
use crate::rom::capture_point::{self as cp, CaptureRegion, PlanarLip, StepLimits};
use numpy::PyArrayDyn;
use numpy::ndarray::{ArrayD, Axis, stack};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyTuple};

const X: Rule = Rule::Finite;
const Z0: Rule = Rule::Positive("a CoM height in m");
const G_EFF: Rule = Rule::GEff;
const A_T: Rule = Rule::Finite;

/// One output of a single-output map.
fn one(mut r: Mapped<f64>) -> (ArrayD<f64>, bool) {
    (r.out.remove(0), r.scalar)
}

/// A bounded kernel's one output (x − x* + ẋ/ω', the orbital energy): its results need no
/// check when the inputs and the pendulum's scales were moderate.
fn bounded(py: Python<'_>, what: &str, mut r: Mapped<f64>, lip: Option<&PlanarLip>) -> PyResult<Py<PyAny>> {
    let scales_moderate = lip.is_some_and(|l| {
        let tau = l.time_constant();
        tau > 1.0 / MODERATE && tau < MODERATE && l.x_star().abs() < MODERATE
    });
    let check = !(r.moderate && scales_moderate);
    out_f64_checked(py, what, r.out.remove(0), r.scalar, false, check)
}

/// `f(lip, values)` over the broadcast, with the pendulum of arguments `lip` = (z0, g', a_t): one
/// pendulum built once when the three are scalars (the common case: no square root per
/// element), else one per element.
fn lip_map<const K: usize, const M: usize>(
    py: Python<'_>,
    args: [&Arg<'_>; K],
    lip: [usize; 3],
    f: impl Fn(&PlanarLip, &[f64; K]) -> [f64; M] + Sync + Copy,
) -> PyResult<(Mapped<f64>, Option<PlanarLip>)> {
    let [i, j, k] = lip;
    let uniform = match (args[i].value(), args[j].value(), args[k].value()) {
        // Invalid values are left to `map`'s checks, which name them.
        (Some(z0), Some(g), Some(a)) => PlanarLip::new(z0, g, a).ok(),
        _ => None,
    };
    Ok(match uniform {
        Some(l) => (map(py, args, move |v| f(&l, v))?, Some(l)),
        None => (map(py, args, move |v| f(&PlanarLip::new_unchecked(v[i], v[j], v[k]), v))?, None),
    })
}

/// A pendulum kernel `f(lip, x, xdot)` over the broadcast of (x, xdot, z0, g_eff, a_t), the
/// pendulum's arguments zipped only when they are arrays: one pendulum built once when all three
/// are scalars, one per element from the arrays and the scalars otherwise. Returns the map and
/// the pendulum when it was uniform.
fn pendulum_map(
    py: Python<'_>,
    [x, xd, z0, g, a]: [&Arg<'_>; 5],
    f: impl Fn(&PlanarLip, f64, f64) -> f64 + Sync + Copy,
) -> PyResult<(Mapped<f64>, Option<PlanarLip>)> {
    let uniform = match (z0.value(), g.value(), a.value()) {
        // Invalid values are left to `map`'s checks, which name them.
        (Some(z), Some(ge), Some(at)) => PlanarLip::new(z, ge, at).ok(),
        _ => None,
    };
    if let Some(l) = uniform {
        return Ok((map(py, [x, xd, z0, g, a], move |v| [f(&l, v[0], v[1])])?, Some(l)));
    }
    let r = match z0.value() {
        // z0 given once, g' (and a_t) per state: z0 last, so the arrays lead.
        Some(z) => map_checked_in(py, [x, xd, g, a, z0], [0, 1, 4, 2, 3], move |v| {
            [f(&PlanarLip::new_unchecked(z, v[2], v[3]), v[0], v[1])]
        })?,
        None => map(py, [x, xd, z0, g, a], move |v| [f(&PlanarLip::new_unchecked(v[2], v[3], v[4]), v[0], v[1])])?,
    };
    Ok((r, None))
}

// ---------------------------------------------------------------------------------------------
// Planar functions
// ---------------------------------------------------------------------------------------------

/// Virtual buoyancy g' = g − |u| cos θ_T / m (m/s²), seed eq. after (sagittal-vlip).
///
/// thrust: CoM thrust magnitude |u| >= 0 (N); mass: total mass > 0 (kg); theta_t: angle of the
/// thrust from the vertical (rad, positive tilts it forward, +x); g > 0 (m/s²). Scalars or
/// arrays (broadcast). The result may be <= 0 (thrust carrying the weight): the pendulum
/// functions then raise NotCapturableError.
#[pyfunction]
#[pyo3(signature = (thrust, mass, theta_t = None, g = None), text_signature = "(thrust, mass, theta_t=0.0, g=9.81)")]
pub fn effective_gravity(
    py: Python<'_>,
    thrust: &Bound<'_, PyAny>,
    mass: &Bound<'_, PyAny>,
    theta_t: Option<&Bound<'_, PyAny>>,
    g: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let u = Arg::new(thrust, "thrust", Rule::NonNegative("a thrust magnitude |u| in N"))?;
    let m = Arg::new(mass, "mass", Rule::Positive("a mass in kg"))?;
    let th = Arg::optional(theta_t, "theta_t", Rule::Finite, 0.0)?;
    let g = Arg::optional(g, "g", Rule::Positive("a gravitational acceleration in m/s²"), cp::G_STANDARD)?;
    let (o, s) =
        one(map(py, [&u, &m, &th, &g], |v| [cp::effective_gravity(v[0], v[1], v[2], v[3]).unwrap_or(f64::NAN)])?);
    out_f64(py, "effective_gravity", o, s, false)
}

/// Horizontal thrust acceleration a_t = |u| sin θ_T / m (m/s²), eq. (sagittal-vlip) first row.
/// Negative for a thrust component pointing backwards (−x).
#[pyfunction]
#[pyo3(signature = (thrust, mass, theta_t = None), text_signature = "(thrust, mass, theta_t=0.0)")]
pub fn thrust_acceleration(
    py: Python<'_>,
    thrust: &Bound<'_, PyAny>,
    mass: &Bound<'_, PyAny>,
    theta_t: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let u = Arg::new(thrust, "thrust", Rule::NonNegative("a thrust magnitude |u| in N"))?;
    let m = Arg::new(mass, "mass", Rule::Positive("a mass in kg"))?;
    let th = Arg::optional(theta_t, "theta_t", Rule::Finite, 0.0)?;
    let (o, s) = one(map(py, [&u, &m, &th], |v| [cp::thrust_acceleration(v[0], v[1], v[2]).unwrap_or(f64::NAN)])?);
    out_f64(py, "thrust_acceleration", o, s, false)
}

/// The five pendulum arguments (x, xdot, z0, g_eff, a_t).
fn pendulum_args<'py>(
    x: &Bound<'py, PyAny>,
    xdot: &Bound<'py, PyAny>,
    z0: &Bound<'py, PyAny>,
    g_eff: &Bound<'py, PyAny>,
    a_t: Option<&Bound<'py, PyAny>>,
) -> PyResult<[Arg<'py>; 5]> {
    Ok([
        Arg::new(x, "x", X)?,
        Arg::new(xdot, "xdot", X)?,
        Arg::new(z0, "z0", Z0)?,
        Arg::new(g_eff, "g_eff", G_EFF)?,
        Arg::optional(a_t, "a_t", A_T, 0.0)?,
    ])
}

/// Orbital energy E = ½ẋ² − ½(g'/z0)(x − x*)² (J/kg = m²/s²), x* = −a_t z0/g'.
///
/// x: CoM offset from the stance foot (m), xdot (m/s), z0 > 0 (m), g_eff = g' > 0 (m/s²), a_t
/// (m/s²). Conserved by the planar pendulum. Moving toward the equilibrium, E > 0 means the CoM
/// passes over it, E < 0 that it stops and falls back, E = 0 that it comes to rest on it.
#[pyfunction]
#[pyo3(signature = (x, xdot, z0, g_eff, a_t = None), text_signature = "(x, xdot, z0, g_eff, a_t=0.0)")]
pub fn orbital_energy(
    py: Python<'_>,
    x: &Bound<'_, PyAny>,
    xdot: &Bound<'_, PyAny>,
    z0: &Bound<'_, PyAny>,
    g_eff: &Bound<'_, PyAny>,
    a_t: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let [a, b, c, d, e] = pendulum_args(x, xdot, z0, g_eff, a_t)?;
    let (r, lip) = pendulum_map(py, [&a, &b, &c, &d, &e], |l, x, xd| l.orbital_energy(x, xd))?;
    bounded(py, "orbital_energy", r, lip.as_ref())
}

/// Capture point x_cp = x − x* + ẋ/ω' (m): where to put the foot (same frame as x) so the CoM
/// comes to rest, at the new foot plus x*. ω' = √(g'/z0), x* = −a_t z0/g'.
///
/// With a_t = 0 (θ_T = 0) it is the seed's virtual-buoyancy capture point x + ẋ √(z0/g'). A
/// thrust component opposing the motion (a_t < 0 for ẋ > 0) moves x* ahead of the foot and
/// shortens the step by |x*|. Broadcasts over all arguments.
#[pyfunction]
#[pyo3(signature = (x, xdot, z0, g_eff, a_t = None), text_signature = "(x, xdot, z0, g_eff, a_t=0.0)")]
pub fn capture_point(
    py: Python<'_>,
    x: &Bound<'_, PyAny>,
    xdot: &Bound<'_, PyAny>,
    z0: &Bound<'_, PyAny>,
    g_eff: &Bound<'_, PyAny>,
    a_t: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let [a, b, c, d, e] = pendulum_args(x, xdot, z0, g_eff, a_t)?;
    let (r, lip) = pendulum_map(py, [&a, &b, &c, &d, &e], |l, x, xd| l.capture_point(x, xd))?;
    bounded(py, "capture_point", r, lip.as_ref())
}

/// ω' = √(g'/z0) (1/s): the rate of the pendulum's divergence (eigenvalues ±ω').
#[pyfunction]
pub fn natural_frequency(py: Python<'_>, z0: &Bound<'_, PyAny>, g_eff: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
    let (z, g) = (Arg::new(z0, "z0", Z0)?, Arg::new(g_eff, "g_eff", G_EFF)?);
    let (o, s) = one(map(py, [&z, &g], |v| [cp::natural_frequency(v[0], v[1])])?);
    out_f64(py, "natural_frequency", o, s, false)
}

/// Divergence time constant 1/ω' = √(z0/g') (s): the time in which a deviation from the
/// capture point grows by e.
#[pyfunction]
pub fn time_constant(py: Python<'_>, z0: &Bound<'_, PyAny>, g_eff: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
    let (z, g) = (Arg::new(z0, "z0", Z0)?, Arg::new(g_eff, "g_eff", G_EFF)?);
    let (o, s) = one(map(py, [&z, &g], |v| [cp::time_constant(v[0], v[1])])?);
    out_f64(py, "time_constant", o, s, false)
}

/// The saddle's eigen-directions in the (x, ẋ) plane: (x_star, stable, unstable).
///
/// x_star = −a_t z0/g' (m) is the equilibrium; `stable` and `unstable` are unit vectors (…, 2)
/// along ẋ = −ω'(x − x*) and ẋ = +ω'(x − x*); both lines pass through (x_star, 0).
#[pyfunction]
#[pyo3(signature = (z0, g_eff, a_t = None), text_signature = "(z0, g_eff, a_t=0.0)")]
pub fn eigen_directions(
    py: Python<'_>,
    z0: &Bound<'_, PyAny>,
    g_eff: &Bound<'_, PyAny>,
    a_t: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let (z, g, a) = (Arg::new(z0, "z0", Z0)?, Arg::new(g_eff, "g_eff", G_EFF)?, Arg::optional(a_t, "a_t", A_T, 0.0)?);
    let r = map(py, [&z, &g, &a], |v| {
        let lip = PlanarLip::new_unchecked(v[0], v[1], v[2]);
        let (s, u) = lip.eigen_directions();
        [lip.x_star(), s[0], s[1], u[0], u[1]]
    })?;
    let [xs, s0, s1, u0, u1]: [ArrayD<f64>; 5] = r.out.try_into().expect("five outputs");
    let pair = |a: &ArrayD<f64>, b: &ArrayD<f64>| -> PyResult<Py<PyAny>> {
        let v = stack(Axis(a.ndim()), &[a.view(), b.view()]).expect("two arrays of one shape");
        out_f64(py, "eigen_directions", v, false, false)
    };
    let out = [out_f64(py, "eigen_directions", xs, r.scalar, false)?, pair(&s0, &s1)?, pair(&u0, &u1)?];
    Ok(PyTuple::new(py, out)?.into_any().unbind())
}

/// Time (s) until the CoM is `max_excursion` (> 0, m) from the stance foot, |x(t)| = d, if no
/// step is taken: 0 if it is there already, inf if it never gets there (only a state exactly on
/// the stable direction, converging to an x* inside the bound). Closed form of the saddle.
#[pyfunction]
#[pyo3(signature = (x, xdot, z0, g_eff, max_excursion, a_t = None), text_signature = "(x, xdot, z0, g_eff, max_excursion, a_t=0.0)")]
#[allow(clippy::too_many_arguments)]
pub fn time_to_fall(
    py: Python<'_>,
    x: &Bound<'_, PyAny>,
    xdot: &Bound<'_, PyAny>,
    z0: &Bound<'_, PyAny>,
    g_eff: &Bound<'_, PyAny>,
    max_excursion: &Bound<'_, PyAny>,
    a_t: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let [a, b, c, d, e] = pendulum_args(x, xdot, z0, g_eff, a_t)?;
    let m = Arg::new(max_excursion, "max_excursion", Rule::Positive("an allowed CoM excursion in m"))?;
    let (r, _) = lip_map(py, [&a, &b, &c, &d, &m, &e], [2, 3, 5], |l, v| [l.time_to_fall(v[0], v[1], v[4])])?;
    let (o, s) = one(r);
    out_f64(py, "time_to_fall", o, s, true)
}

/// The planar pendulum's state after time t (s), closed form: (x(t), ẋ(t)).
/// ξ = x − x* evolves as ξ₀ cosh ω't + (ẋ₀/ω') sinh ω't. Broadcasts over all arguments.
#[pyfunction]
#[pyo3(signature = (x, xdot, t, z0, g_eff, a_t = None), text_signature = "(x, xdot, t, z0, g_eff, a_t=0.0)")]
#[allow(clippy::too_many_arguments)]
pub fn lip_state(
    py: Python<'_>,
    x: &Bound<'_, PyAny>,
    xdot: &Bound<'_, PyAny>,
    t: &Bound<'_, PyAny>,
    z0: &Bound<'_, PyAny>,
    g_eff: &Bound<'_, PyAny>,
    a_t: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let [a, b, c, d, e] = pendulum_args(x, xdot, z0, g_eff, a_t)?;
    let t = Arg::new(t, "t", X)?;
    let (r, _) = lip_map(py, [&a, &b, &t, &c, &d, &e], [3, 4, 5], |l, v| {
        let (p, q) = l.state_at(v[0], v[1], v[2]);
        [p, q]
    })?;
    let [xo, vo]: [ArrayD<f64>; 2] = r.out.try_into().expect("two outputs");
    let out = [out_f64(py, "lip_state", xo, r.scalar, false)?, out_f64(py, "lip_state", vo, r.scalar, false)?];
    Ok(PyTuple::new(py, out)?.into_any().unbind())
}

// ---------------------------------------------------------------------------------------------
// N-step capture regions
// ---------------------------------------------------------------------------------------------

/// N-step capture regions of the planar pendulum with thrust (Koolen et al. 2012, with the
/// thrust's ω' and x*). Made by `capture_region(...)`.
///
/// "The capture region after n steps" is the set of planar states (x, ẋ) — CoM relative to the
/// stance foot — from which the CoM can be brought to rest (at the last foot's CoP plus x*)
/// using at most n steps, each lasting `step_time` and at most `max_step` long, with the CoP
/// within ±cop_range of the foot point. It is the strip |x − x* + ẋ/ω'| <= d_n (the capture
/// point within d_n of the foot), exact for the linear model.
#[pyclass(name = "CaptureRegion", module = "harpy_rs", frozen)]
pub struct PyCaptureRegion {
    inner: CaptureRegion,
}

impl PyCaptureRegion {
    fn level(&self, n: Option<&Bound<'_, PyAny>>) -> PyResult<usize> {
        let nmax = self.inner.n_steps();
        let Some(n) = n.filter(|n| !n.is_none()) else { return Ok(nmax) };
        let expected = format!("a step count in 0..={nmax} (the region's n_steps)");
        match n.extract::<i64>() {
            Ok(k) if !n.is_instance_of::<PyBool>() && (0..=nmax as i64).contains(&k) => Ok(k as usize),
            _ => Err(input_err("n", expected, n.repr().map(|r| r.to_string()).unwrap_or_default())),
        }
    }
}

#[pymethods]
impl PyCaptureRegion {
    /// Largest step count N computed.
    #[getter]
    fn n_steps(&self) -> usize {
        self.inner.n_steps()
    }
    #[getter]
    fn z0(&self) -> f64 {
        self.inner.lip.z0
    }
    #[getter]
    fn g_eff(&self) -> f64 {
        self.inner.lip.g_eff
    }
    #[getter]
    fn a_t(&self) -> f64 {
        self.inner.lip.a_t
    }
    /// ω' = √(g'/z0), 1/s.
    #[getter]
    fn omega(&self) -> f64 {
        self.inner.lip.omega()
    }
    /// x* = −a_t z0/g', m.
    #[getter]
    fn x_star(&self) -> f64 {
        self.inner.lip.x_star()
    }
    #[getter]
    fn step_time(&self) -> f64 {
        self.inner.limits.step_time
    }
    #[getter]
    fn max_step(&self) -> f64 {
        self.inner.limits.max_step
    }
    #[getter]
    fn cop_range(&self) -> f64 {
        self.inner.limits.cop_range
    }
    #[getter]
    fn first_step_time(&self) -> f64 {
        self.inner.limits.first_step_time
    }

    /// d_n for n = 0..N (N+1,), m: the n-step region is |x − x* + ẋ/ω'| <= d_n.
    #[getter]
    fn margins<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        array(py, self.inner.margins.clone(), &[self.inner.margins.len()])
    }

    /// (N+1, 2) intervals [−d_n, d_n] of the capture point relative to the stance foot, m.
    #[getter]
    fn intervals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v: Vec<f64> = self.inner.margins.iter().flat_map(|d| [-d, *d]).collect();
        array(py, v, &[self.inner.margins.len(), 2])
    }

    /// d_∞ = lim d_n (m): states with a larger capture-point offset cannot be captured however
    /// many steps are taken.
    #[getter]
    fn limit(&self) -> f64 {
        self.inner.limit()
    }

    /// Capture point relative to the stance foot, q = x − x* + ẋ/ω' (m).
    fn offset(&self, py: Python<'_>, x: &Bound<'_, PyAny>, xdot: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let (a, b) = (Arg::new(x, "x", X)?, Arg::new(xdot, "xdot", X)?);
        let mut r = map(py, [&a, &b], |v| [self.inner.offset(v[0], v[1])])?;
        out_f64(py, "offset", r.out.remove(0), r.scalar, false)
    }

    /// True where (x, ẋ) is in the n-step region (n defaults to n_steps).
    #[pyo3(signature = (x, xdot, n = None))]
    fn contains(
        &self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        xdot: &Bound<'_, PyAny>,
        n: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let n = self.level(n)?;
        let (a, b) = (Arg::new(x, "x", X)?, Arg::new(xdot, "xdot", X)?);
        let mut r = map(py, [&a, &b], |v| [self.inner.contains(v[0], v[1], n)])?;
        out_bool(py, r.out.remove(0), r.scalar)
    }

    /// d_n − |q| (m): >= 0 inside the n-step region (n defaults to n_steps).
    #[pyo3(signature = (x, xdot, n = None))]
    fn margin(
        &self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        xdot: &Bound<'_, PyAny>,
        n: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let n = self.level(n)?;
        let (a, b) = (Arg::new(x, "x", X)?, Arg::new(xdot, "xdot", X)?);
        let mut r = map(py, [&a, &b], |v| [self.inner.margin(v[0], v[1], n)])?;
        out_f64(py, "margin", r.out.remove(0), r.scalar, false)
    }

    /// Fewest steps (0..N) that capture each state; −1 where more than N are needed.
    fn steps_needed(&self, py: Python<'_>, x: &Bound<'_, PyAny>, xdot: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let (a, b) = (Arg::new(x, "x", X)?, Arg::new(xdot, "xdot", X)?);
        let mut r = map(py, [&a, &b], |v| [self.inner.steps_needed(v[0], v[1]).map_or(-1, |k| k as i64)])?;
        out_i64(py, r.out.remove(0), r.scalar)
    }

    /// (lo, hi) velocity bounds (m/s) of the n-step region at CoM offsets x, for plotting
    /// (e.g. fill_between(x, lo, hi)).
    #[pyo3(signature = (x, n = None))]
    fn xdot_bounds(&self, py: Python<'_>, x: &Bound<'_, PyAny>, n: Option<&Bound<'_, PyAny>>) -> PyResult<Py<PyAny>> {
        let n = self.level(n)?;
        let a = Arg::new(x, "x", X)?;
        let r = map(py, [&a], |v| {
            let (lo, hi) = self.inner.xdot_bounds(v[0], n);
            [lo, hi]
        })?;
        let [lo, hi]: [ArrayD<f64>; 2] = r.out.try_into().expect("two outputs");
        let out = [out_f64(py, "xdot_bounds", lo, r.scalar, false)?, out_f64(py, "xdot_bounds", hi, r.scalar, false)?];
        Ok(PyTuple::new(py, out)?.into_any().unbind())
    }

    /// Step displacements (k,) of the greedy capturing strategy from one state (x, ẋ), each
    /// relative to the foot before it, |s| <= max_step, k = steps_needed(x, ẋ). The first step
    /// lands after first_step_time, the others after step_time; in between the CoP sits at the
    /// edge of its range toward the capture point. Raises NotCapturableError outside the
    /// N-step region.
    fn plan<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        xdot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let x = scalar(x, "x")?;
        let xdot = scalar(xdot, "xdot")?;
        let s = self.inner.plan(x, xdot).py()?;
        let n = s.len();
        array(py, s, &[n])
    }

    /// Pickles as the `capture_region(...)` call that rebuilds it.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py.import("harpy_rs._core")?.getattr("capture_region")?;
        let r = &self.inner;
        let args = (
            r.n_steps(),
            r.lip.z0,
            r.lip.g_eff,
            r.limits.step_time,
            r.limits.max_step,
            r.lip.a_t,
            r.limits.cop_range,
            r.limits.first_step_time,
        );
        PyTuple::new(py, [f, args.into_pyobject(py)?.into_any()])
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyCaptureRegion>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "CaptureRegion(n_steps={}, z0={}, g_eff={}, a_t={}, step_time={}, max_step={}, cop_range={}, first_step_time={}; omega={:.4}, x_star={:.4}, margins={:?})",
            r.n_steps(),
            r.lip.z0,
            r.lip.g_eff,
            r.lip.a_t,
            r.limits.step_time,
            r.limits.max_step,
            r.limits.cop_range,
            r.limits.first_step_time,
            r.lip.omega(),
            r.lip.x_star(),
            r.margins.iter().map(|d| (d * 1e6).round() / 1e6).collect::<Vec<_>>()
        )
    }
}

/// The capture regions after 0, 1, …, n_steps steps (Koolen et al. 2012 style) of the planar
/// pendulum with thrust: ω' = √(g_eff/z0), x* = −a_t z0/g_eff.
///
/// step_time T > 0 (s) is the duration of every step; max_step ℓ >= 0 (m) bounds each step's
/// length (forward or back); cop_range r >= 0 (m) is how far the CoP may move from the foot point
/// (0: point feet, Harpy); first_step_time (s, default T) is the time until the first touchdown
/// (a swing under way). The region after n steps is the set of states (x, ẋ), CoM relative to
/// the stance foot, from which the CoM can be brought to rest within n such steps: the strip
/// |x − x* + ẋ/ω'| <= d_n with d_0 = r, d_n = e^{−ω'T}(d_{n−1} + ℓ) + r(1 − e^{−ω'T}) (first
/// step with first_step_time). Raises NotCapturableError for g_eff <= 0.
#[pyfunction]
#[pyo3(signature = (n_steps, z0, g_eff, step_time, max_step, a_t = 0.0, cop_range = 0.0, first_step_time = None))]
#[allow(clippy::too_many_arguments)]
pub fn capture_region(
    n_steps: &Bound<'_, PyAny>,
    z0: f64,
    g_eff: f64,
    step_time: f64,
    max_step: f64,
    a_t: f64,
    cop_range: f64,
    first_step_time: Option<f64>,
) -> PyResult<PyCaptureRegion> {
    let n = match n_steps.extract::<i64>() {
        Ok(k) if !n_steps.is_instance_of::<PyBool>() && (0..=10_000).contains(&k) => k as usize,
        Ok(k) if !n_steps.is_instance_of::<PyBool>() => return Err(input_err("n_steps", "an integer in 0..=10000", k)),
        _ => {
            return Err(input_err(
                "n_steps",
                "an integer >= 0",
                n_steps.repr().map(|r| r.to_string()).unwrap_or_default(),
            ));
        }
    };
    // The core validates every number and names it (g_eff <= 0: NotCapturableError).
    let lip = PlanarLip::new(z0, g_eff, a_t).py()?;
    let limits = StepLimits { step_time, max_step, cop_range, first_step_time: first_step_time.unwrap_or(step_time) };
    Ok(PyCaptureRegion { inner: CaptureRegion::new(n, lip, limits).py()? })
}

/// Registers the capture-point API on the extension module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(effective_gravity, m)?)?;
    m.add_function(wrap_pyfunction!(thrust_acceleration, m)?)?;
    m.add_function(wrap_pyfunction!(orbital_energy, m)?)?;
    m.add_function(wrap_pyfunction!(capture_point, m)?)?;
    m.add_function(wrap_pyfunction!(natural_frequency, m)?)?;
    m.add_function(wrap_pyfunction!(time_constant, m)?)?;
    m.add_function(wrap_pyfunction!(eigen_directions, m)?)?;
    m.add_function(wrap_pyfunction!(time_to_fall, m)?)?;
    m.add_function(wrap_pyfunction!(lip_state, m)?)?;
    m.add_function(wrap_pyfunction!(capture_region, m)?)?;
    m.add_class::<PyCaptureRegion>()?;
    Ok(())
}
