//! numpy-style arguments of the elementwise functions: each a scalar or an array of any layout,
//! read through an ndarray view (strides respected), checked against its rule, broadcast by
//! numpy's rule and mapped with ndarray's `Zip`. The kernels are the core's (`rom/`).

use super::arrays::as_f64;
use super::errors::{input_err, to_py};
use crate::error::HarpyError;
use crate::rom::capture_point as cp;
use numpy::ndarray::{ArrayD, ArrayViewD, Axis, Dimension, IxDyn, Slice, Zip, concatenate};
use numpy::{PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods, ToPyArray};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt};

/// Loops over more elements than this release the GIL.
const DETACH_ABOVE: usize = 1 << 14;

/// Longer loops run in blocks of about this many elements, checking for Ctrl-C between two: the
/// slowest kernel (time_to_fall on broadcast views, ≈ 70 ns an element) takes ≈ 40 ms a block.
const CHUNK_ELEMENTS: usize = 1 << 19;

/// What a value must satisfy.
#[derive(Clone, Copy)]
pub enum Rule {
    Finite,
    Positive(&'static str),
    NonNegative(&'static str),
    GEff,
}

impl Rule {
    #[inline(always)]
    fn ok(self, v: f64) -> bool {
        match self {
            Rule::Finite => v.is_finite(),
            Rule::Positive(_) | Rule::GEff => v.is_finite() && v > 0.0,
            Rule::NonNegative(_) => v.is_finite() && v >= 0.0,
        }
    }

    fn error(self, field: &str, v: f64) -> HarpyError {
        let r = match self {
            Rule::Finite => cp::check_finite_scalar(field, v),
            Rule::Positive(what) => cp::check_positive(field, what, v),
            Rule::NonNegative(what) => cp::check_non_negative(field, what, v),
            Rule::GEff => cp::check_g_eff(field, v),
        };
        r.err().unwrap_or_else(|| HarpyError::input(field, "a valid value", v))
    }
}

enum Data<'py> {
    Scalar([f64; 1]),
    Array(PyReadonlyArrayDyn<'py, f64>),
}

/// One argument: its name, its values and the rule they obey.
pub struct Arg<'py> {
    pub name: &'static str,
    data: Data<'py>,
    rule: Rule,
}

impl<'py> Arg<'py> {
    /// A Python number, or anything numpy reads as real numbers (any dtype that casts safely to
    /// float64, any layout); 0-d arrays and numpy scalars are scalars.
    pub fn new(obj: &Bound<'py, PyAny>, name: &'static str, rule: Rule) -> PyResult<Self> {
        if obj.is_instance_of::<PyFloat>() || (obj.is_instance_of::<PyInt>() && !obj.is_instance_of::<PyBool>()) {
            let v: f64 =
                obj.extract().map_err(|_| input_err(name, "a real number", "an integer too large for float64"))?;
            return Ok(Arg { name, data: Data::Scalar([v]), rule });
        }
        let a = match obj.extract::<PyReadonlyArrayDyn<'py, f64>>() {
            Ok(a) if super::arrays::plain_ndarray(obj) => a,
            _ => as_f64(obj, name)?,
        };
        if a.ndim() == 0 {
            let v = a.as_array().iter().next().copied().unwrap_or(f64::NAN);
            return Ok(Arg { name, data: Data::Scalar([v]), rule });
        }
        Ok(Arg { name, data: Data::Array(a), rule })
    }

    /// An argument that was not given: its default.
    pub fn scalar(v: f64, name: &'static str, rule: Rule) -> Self {
        Arg { name, data: Data::Scalar([v]), rule }
    }

    /// The argument or its default.
    pub fn optional(obj: Option<&Bound<'py, PyAny>>, name: &'static str, rule: Rule, default: f64) -> PyResult<Self> {
        match obj {
            Some(o) if !o.is_none() => Arg::new(o, name, rule),
            _ => Ok(Arg::scalar(default, name, rule)),
        }
    }

    pub fn shape(&self) -> &[usize] {
        match &self.data {
            Data::Scalar(_) => &[],
            Data::Array(a) => a.shape(),
        }
    }

    /// The value of a scalar argument.
    pub fn value(&self) -> Option<f64> {
        match &self.data {
            Data::Scalar([v]) => Some(*v),
            Data::Array(_) => None,
        }
    }

    pub fn view(&self) -> ArrayViewD<'_, f64> {
        match &self.data {
            Data::Scalar(v) => ArrayViewD::from_shape(IxDyn(&[]), v).expect("a 0-d view of one number"),
            Data::Array(a) => a.as_array(),
        }
    }

    /// (every value obeys the rule, every value is moderate), in one branch-free pass of
    /// integer tests on the IEEE-754 bits (so the compiler vectorises it).
    fn scan(&self) -> (bool, bool) {
        const ABS: u64 = 0x7fff_ffff_ffff_ffff;
        const INF: u64 = 0x7ff0_0000_0000_0000;
        const NEG_ZERO: u64 = 0x8000_0000_0000_0000;
        let big = MODERATE.to_bits();
        let view = self.view();
        // Bit 0: breaks the rule; bit 1: not moderate.
        fn fold(view: &ArrayViewD<'_, f64>, big: u64, bad: impl Fn(u64) -> bool) -> u8 {
            // Two accumulators as wide as the data: the loop vectorises.
            let flag = |(acc_bad, acc_big): (u64, u64), v: &f64| {
                let b = v.to_bits();
                (acc_bad | u64::from(bad(b)), acc_big | u64::from(b & ABS >= big))
            };
            let (b, g) = match view.as_slice_memory_order() {
                Some(s) => s.iter().fold((0, 0), flag),
                None => view.iter().fold((0, 0), flag),
            };
            u8::from(b != 0) | (u8::from(g != 0) << 1)
        }
        let flags = match self.rule {
            // finite: the exponent not all ones
            Rule::Finite => fold(&view, big, |b| b & ABS >= INF),
            // finite and > 0: the sign clear, not ±0, below the infinities
            Rule::Positive(_) | Rule::GEff => fold(&view, big, |b| b.wrapping_sub(1) >= INF - 1),
            // finite and >= 0 (−0.0 included, as `v >= 0.0` does)
            Rule::NonNegative(_) => fold(&view, big, |b| b >= INF && b != NEG_ZERO),
        };
        (flags & 1 == 0, flags & 2 == 0)
    }

    /// Every value obeys the rule; else the error names the argument and the element's index
    /// in the argument's own shape.
    pub fn validate(&self) -> PyResult<()> {
        let rule = self.rule;
        let view = self.view();
        let all_ok = match view.as_slice_memory_order() {
            // One branch-free pass over contiguous memory, whatever its order.
            Some(s) => s.iter().fold(true, |acc, &v| acc & rule.ok(v)),
            None => view.iter().all(|&v| rule.ok(v)),
        };
        if all_ok {
            return Ok(());
        }
        let (at, v) = view.indexed_iter().find(|(_, v)| !rule.ok(**v)).map(|(i, v)| (i, *v)).expect("a bad value");
        let field = if self.shape().is_empty() {
            self.name.to_string()
        } else {
            format!("{}[{}]", self.name, at.slice().iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", "))
        };
        Err(to_py(rule.error(&field, v)))
    }
}

fn shape_str(s: &[usize]) -> String {
    match s.len() {
        0 => "()".into(),
        1 => format!("({},)", s[0]),
        _ => format!("({})", s.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// numpy's broadcasting rule: shapes aligned on the right, each dimension equal or 1.
pub fn broadcast_shape(args: &[&Arg<'_>]) -> PyResult<Vec<usize>> {
    let nd = args.iter().map(|a| a.shape().len()).max().unwrap_or(0);
    let mut out = vec![1usize; nd];
    let mut owner: Vec<Option<&Arg<'_>>> = vec![None; nd];
    for a in args {
        let off = nd - a.shape().len();
        for (j, &d) in a.shape().iter().enumerate() {
            let o = &mut out[off + j];
            if *o == d || d == 1 {
                continue;
            }
            if *o == 1 {
                *o = d;
                owner[off + j] = Some(a);
            } else {
                let first = owner[off + j].expect("set with the dimension");
                return Err(input_err(
                    a.name,
                    format!("a shape that broadcasts with {} {}", first.name, shape_str(first.shape())),
                    format!("shape {}", shape_str(a.shape())),
                ));
            }
        }
    }
    Ok(out)
}

/// The result of a map: one array per output, whether every argument was a scalar, and whether
/// every input was moderate (|v| < `MODERATE`), which for a bounded kernel means its results are
/// finite without checking them.
pub struct Mapped<T> {
    pub out: Vec<ArrayD<T>>,
    pub scalar: bool,
    pub moderate: bool,
}

/// Inputs below this magnitude keep the bounded kernels (x − x* + ẋ/ω', ½ẋ² − ½ω'²(x − x*)²,
/// with pendulum scales also below it) far from overflow: |result| < 1e301.
pub const MODERATE: f64 = 1e75;

/// The broadcast `views` mapped by `$body` (with `$v` the K values, zipped ones set at constant
/// indices `0..views.len()`, the others from `$base`) into one array.
macro_rules! zip_collect {
    ($views:expr, $base:expr, $shape:expr, |$v:ident| $body:expr) => {{
        let views = $views;
        match views.len() {
            0 => {
                let $v = $base;
                ArrayD::from_elem(IxDyn($shape), $body)
            }
            1 => Zip::from(&views[0]).map_collect(|&a| {
                let mut $v = $base;
                $v[0] = a;
                $body
            }),
            2 => Zip::from(&views[0]).and(&views[1]).map_collect(|&a, &b| {
                let mut $v = $base;
                $v[0] = a;
                $v[1] = b;
                $body
            }),
            3 => Zip::from(&views[0]).and(&views[1]).and(&views[2]).map_collect(|&a, &b, &c| {
                let mut $v = $base;
                $v[0] = a;
                $v[1] = b;
                $v[2] = c;
                $body
            }),
            4 => Zip::from(&views[0]).and(&views[1]).and(&views[2]).and(&views[3]).map_collect(|&a, &b, &c, &d| {
                let mut $v = $base;
                $v[0] = a;
                $v[1] = b;
                $v[2] = c;
                $v[3] = d;
                $body
            }),
            5 => Zip::from(&views[0]).and(&views[1]).and(&views[2]).and(&views[3]).and(&views[4]).map_collect(
                |&a, &b, &c, &d, &e| {
                    let mut $v = $base;
                    $v[0] = a;
                    $v[1] = b;
                    $v[2] = c;
                    $v[3] = d;
                    $v[4] = e;
                    $body
                },
            ),
            _ => {
                // Six arrays: the first pair zipped into one array of pairs first (Zip takes at
                // most five producers besides its output).
                let pairs: ArrayD<(f64, f64)> = Zip::from(&views[0]).and(&views[1]).map_collect(|&a, &b| (a, b));
                let rest = &views[2..];
                let last = rest.get(3).cloned().unwrap_or_else(|| rest[0].clone());
                let count = views.len();
                Zip::from(&pairs).and(&rest[0]).and(&rest[1]).and(&rest[2]).and(&last).map_collect(
                    |&(a, b), &c, &d, &e, &g| {
                        let mut $v = $base;
                        for (i, x) in [a, b, c, d, e, g].into_iter().enumerate().take(count) {
                            $v[i] = x;
                        }
                        $body
                    },
                )
            }
        }
    }};
}

/// `f` over the broadcast of `args`: every value checked against its argument's rule (in the
/// same pass; an invalid one raises, naming the argument and the index), the result sized
/// against the memory the process can get (RequestTooLargeError), the GIL released for large
/// results. `f` receives the K values in argument order and returns M results.
pub fn map<T, const K: usize, const M: usize>(
    py: Python<'_>,
    args: [&Arg<'_>; K],
    f: impl Fn(&[f64; K]) -> [T; M] + Sync + Copy,
) -> PyResult<Mapped<T>>
where
    T: Copy + Send + Sync,
{
    map_checked_in(py, args, std::array::from_fn(|k| k), f)
}

/// `map`, with the arguments checked in the order `check_order` (the user's order, when `args`
/// is a reordering of it): the first invalid argument of that order is the one named.
pub fn map_checked_in<T, const K: usize, const M: usize>(
    py: Python<'_>,
    args: [&Arg<'_>; K],
    check_order: [usize; K],
    f: impl Fn(&[f64; K]) -> [T; M] + Sync + Copy,
) -> PyResult<Mapped<T>>
where
    T: Copy + Send + Sync,
{
    let shape = broadcast_shape(&args)?;
    let n: u128 = shape.iter().map(|&d| d as u128).product();
    let elem = (size_of::<T>() * M) as u128;
    crate::memory::check_elements("the arguments' broadcast shape", n, elem).map_err(to_py)?;
    let scalar = args.iter().all(|a| a.shape().is_empty());
    if let Some(out) = map_contiguous(py, &args, &shape, f)? {
        return Ok(Mapped { out, scalar, moderate: true });
    }
    // Every argument checked (one branch-free pass over each array), scalars captured as values.
    let mut base = [0.0f64; K];
    let mut moderate = true;
    for &k in &check_order {
        let (ok, small) = args[k].scan();
        if !ok {
            args[k].validate()?;
        }
        moderate &= small;
    }
    let mut arrays: Vec<usize> = Vec::with_capacity(K);
    for (k, a) in args.iter().enumerate() {
        match a.value() {
            Some(v) => base[k] = v,
            None => arrays.push(k),
        }
    }
    // Each zipped value lands at a constant index, so the loop keeps the values in registers:
    // the zipped arguments must be the first ones. They are when the arrays come first (x, xdot,
    // …: the common case); a scalar before an array is filled into an array of the broadcast
    // shape (z0 among per-state g' and a_t).
    let last_array = arrays.last().map_or(0, |&k| k + 1);
    let filled: Vec<ArrayD<f64>> =
        (0..last_array).filter(|k| !arrays.contains(k)).map(|k| ArrayD::from_elem(IxDyn(&shape), base[k])).collect();
    let mut fills = filled.iter();
    let own: Vec<ArrayViewD<'_, f64>> = (0..last_array)
        .map(|k| if arrays.contains(&k) { args[k].view() } else { fills.next().expect("filled").view() })
        .collect();
    let views: Vec<ArrayViewD<'_, f64>> =
        own.iter().map(|v| v.broadcast(IxDyn(&shape)).expect("the shapes broadcast (checked)")).collect();
    let run_on = |views: &[ArrayViewD<'_, f64>], shape: &[usize]| -> Vec<ArrayD<T>> {
        if M == 1 {
            // One output: collected directly, no array of one-element results in between.
            return vec![zip_collect!(views, base, shape, |v| f(&v)[0])];
        }
        let res: ArrayD<[T; M]> = zip_collect!(views, base, shape, |v| f(&v));
        (0..M).map(|m| res.mapv(|r| r[m])).collect()
    };
    let out = if n <= CHUNK_ELEMENTS as u128 {
        if n > DETACH_ABOVE as u128 { py.detach(|| run_on(&views, &shape)) } else { run_on(&views, &shape) }
    } else {
        // A long call answers Ctrl-C: blocks along the longest axis, a check between two.
        crate::memory::check_elements("the arguments' broadcast shape", n, 2 * elem).map_err(to_py)?;
        let axis = (0..shape.len()).max_by_key(|&d| shape[d]).expect("a non-empty shape");
        let per_index = (n / shape[axis] as u128).max(1) as usize;
        let step = (CHUNK_ELEMENTS / per_index).max(1);
        let mut parts: Vec<Vec<ArrayD<T>>> = Vec::new();
        let mut start = 0;
        while start < shape[axis] {
            let end = (start + step).min(shape[axis]);
            let sub: Vec<ArrayViewD<'_, f64>> =
                views.iter().map(|v| v.slice_axis(Axis(axis), Slice::from(start..end))).collect();
            let mut sub_shape = shape.clone();
            sub_shape[axis] = end - start;
            parts.push(py.detach(|| run_on(&sub, &sub_shape)));
            py.check_signals()?;
            start = end;
        }
        (0..M)
            .map(|m| {
                let pieces: Vec<_> = parts.iter().map(|p| p[m].view()).collect();
                concatenate(Axis(axis), &pieces).expect("blocks of one broadcast")
            })
            .collect()
    };
    Ok(Mapped { out, scalar, moderate })
}

/// The common case of `map_checked_in` in one pass over memory: the arrays are the leading
/// arguments (at most four), each of the broadcast shape and C-contiguous, the rest scalars, and
/// every value valid and moderate. Each element is checked as it is mapped (its rule's lower
/// bound and |v| < MODERATE, which also refuses NaN and ±inf), into one flag. None when the case
/// does not apply or a value is invalid or extreme: the general path then runs (and names it).
/// A Ctrl-C is the error.
fn map_contiguous<T, const K: usize, const M: usize>(
    py: Python<'_>,
    args: &[&Arg<'_>; K],
    shape: &[usize],
    f: impl Fn(&[f64; K]) -> [T; M] + Sync + Copy,
) -> PyResult<Option<Vec<ArrayD<T>>>>
where
    T: Copy + Send + Sync,
{
    let zipped = args.iter().take_while(|a| a.value().is_none()).count();
    if zipped == 0 || zipped > 4 || args[zipped..].iter().any(|a| a.value().is_none()) {
        return Ok(None);
    }
    let mut base = [0.0f64; K];
    for k in zipped..K {
        match args[k].value() {
            Some(v) if args[k].rule.ok(v) && v.abs() < MODERATE => base[k] = v,
            _ => return Ok(None),
        }
    }
    let views: Vec<ArrayViewD<'_, f64>> = args[..zipped].iter().map(|a| a.view()).collect();
    let Some(slices) =
        views.iter().map(|v| if v.shape() == shape { v.as_slice() } else { None }).collect::<Option<Vec<_>>>()
    else {
        return Ok(None);
    };
    let rules: [Rule; K] = std::array::from_fn(|k| args[k].rule);
    if M == 1 {
        // One output collected straight into its array.
        let values = contiguous_pass(py, &slices, base, rules, move |v| f(v)[0])?;
        return Ok(values.map(|v| vec![ArrayD::from_shape_vec(IxDyn(shape), v).expect("n elements")]));
    }
    let Some(results) = contiguous_pass(py, &slices, base, rules, f)? else { return Ok(None) };
    let output = |m: usize| {
        let values: Vec<T> = results.iter().map(|r| r[m]).collect();
        ArrayD::from_shape_vec(IxDyn(shape), values).expect("n elements")
    };
    Ok(Some((0..M).map(output).collect()))
}

/// The test of one argument's values in the contiguous pass, on their IEEE-754 bits: a value is
/// refused when `(bits & mask) - low` (wrapping) is at least `span`. One form for every rule, so
/// the fused loop has no branch: |v| < MODERATE (which also refuses NaN and ±inf) for `Finite`,
/// and the sign clear, not +0, below the bound for `Positive` and `GEff`. `NonNegative` takes +0
/// up to the bound; −0.0 (which `v >= 0.0` admits) is refused here and admitted by the general
/// path, so the answer is the same.
#[derive(Clone, Copy)]
struct BitTest {
    mask: u64,
    low: u64,
    span: u64,
}

impl BitTest {
    fn of(rule: Rule) -> BitTest {
        let big = MODERATE.to_bits();
        match rule {
            Rule::Finite => BitTest { mask: 0x7fff_ffff_ffff_ffff, low: 0, span: big },
            Rule::Positive(_) | Rule::GEff => BitTest { mask: u64::MAX, low: 1, span: big - 1 },
            Rule::NonNegative(_) => BitTest { mask: u64::MAX, low: 0, span: big },
        }
    }

    #[inline(always)]
    fn bad(self, v: f64) -> u64 {
        u64::from((v.to_bits() & self.mask).wrapping_sub(self.low) >= self.span)
    }
}

/// `g` over the zipped `slices` (the leading values, `base` the rest), every value tested in the
/// same loop that maps it (one pass over memory, the flags OR-ed into one word): None if one
/// fails (or the output cannot be reserved), the KeyboardInterrupt if Ctrl-C was pressed. Runs
/// of CHUNK_ELEMENTS without the GIL, a Ctrl-C check between two.
fn contiguous_pass<U: Copy + Send, const K: usize>(
    py: Python<'_>,
    slices: &[&[f64]],
    base: [f64; K],
    rules: [Rule; K],
    g: impl Fn(&[f64; K]) -> U + Sync + Copy,
) -> PyResult<Option<Vec<U>>> {
    let tests: [BitTest; K] = std::array::from_fn(|k| BitTest::of(rules[k]));
    let run = |r: std::ops::Range<usize>, out: &mut Vec<U>| -> bool {
        // The kernel and the tests copied into this frame: no store in the loop can alias them,
        // so their loads leave the loop and it vectorises.
        let (g, t) = (g, tests);
        let s = |k: usize| &slices[k][r.clone()];
        let mut bad = 0u64;
        match slices.len() {
            1 => out.extend(s(0).iter().map(|&a| {
                bad |= t[0].bad(a);
                let mut v = base;
                v[0] = a;
                g(&v)
            })),
            2 => out.extend(s(0).iter().zip(s(1)).map(|(&a, &b)| {
                bad |= t[0].bad(a) | t[1].bad(b);
                let mut v = base;
                (v[0], v[1]) = (a, b);
                g(&v)
            })),
            3 => out.extend(s(0).iter().zip(s(1)).zip(s(2)).map(|((&a, &b), &c)| {
                bad |= t[0].bad(a) | t[1].bad(b) | t[2].bad(c);
                let mut v = base;
                (v[0], v[1], v[2]) = (a, b, c);
                g(&v)
            })),
            _ => out.extend(s(0).iter().zip(s(1)).zip(s(2)).zip(s(3)).map(|(((&a, &b), &c), &d)| {
                bad |= t[0].bad(a) | t[1].bad(b) | t[2].bad(c) | t[3].bad(d);
                let mut v = base;
                (v[0], v[1], v[2], v[3]) = (a, b, c, d);
                g(&v)
            })),
        }
        bad == 0
    };
    let n = slices[0].len();
    let mut out: Vec<U> = Vec::new();
    if out.try_reserve_exact(n).is_err() {
        return Ok(None); // the general path sizes its request and says why it cannot
    }
    let mut start = 0;
    while start < n {
        let end = (start + CHUNK_ELEMENTS).min(n);
        let ok = if n > DETACH_ABOVE { py.detach(|| run(start..end, &mut out)) } else { run(start..end, &mut out) };
        py.check_signals()?;
        if !ok {
            return Ok(None); // the general path names the bad value
        }
        start = end;
    }
    Ok(Some(out))
}

/// A float for all-scalar calls, else the array. Results must be finite: valid but extreme
/// inputs (g' = 1e-320 against z0 = 1, say) can overflow float64, and that is reported as a
/// NumericalError naming the element, never handed back as inf or NaN. `allow_inf` admits +inf
/// (`time_to_fall`'s "never").
pub fn out_f64(py: Python<'_>, what: &str, a: ArrayD<f64>, scalar: bool, allow_inf: bool) -> PyResult<Py<PyAny>> {
    out_f64_checked(py, what, a, scalar, allow_inf, true)
}

/// `out_f64`, with the check of the results skipped when `check` is false (a bounded kernel on
/// moderate inputs: `Mapped::moderate`).
pub fn out_f64_checked(
    py: Python<'_>,
    what: &str,
    a: ArrayD<f64>,
    scalar: bool,
    allow_inf: bool,
    check: bool,
) -> PyResult<Py<PyAny>> {
    let ok = |v: f64| v.is_finite() || (allow_inf && v == f64::INFINITY);
    let all_ok = !check
        || match a.as_slice_memory_order() {
            Some(s) => s.iter().fold(true, |acc, &v| acc & ok(v)),
            None => a.iter().all(|&v| ok(v)),
        };
    if !all_ok {
        let (at, v) = a.indexed_iter().find(|(_, v)| !ok(**v)).map(|(i, v)| (i, *v)).expect("a bad value");
        let idx = if a.ndim() == 0 {
            String::new()
        } else {
            format!(" at index [{}]", at.slice().iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", "))
        };
        return Err(to_py(HarpyError::Numerical(format!(
            "{what}: the result{idx} is {v} — the inputs there are too extreme for float64 (a huge ω′t, or g_eff tiny against z0)"
        ))));
    }
    if scalar {
        return Ok(a.iter().next().copied().unwrap_or(f64::NAN).into_pyobject(py)?.into_any().unbind());
    }
    Ok(PyArrayDyn::from_owned_array(py, a).into_any().unbind())
}

/// A bool for all-scalar calls, else the array.
pub fn out_bool(py: Python<'_>, a: ArrayD<bool>, scalar: bool) -> PyResult<Py<PyAny>> {
    if scalar {
        return Ok(PyBool::new(py, a.iter().next().copied().unwrap_or(false)).to_owned().into_any().unbind());
    }
    Ok(a.to_pyarray(py).into_any().unbind())
}

/// An int for all-scalar calls, else the array.
pub fn out_i64(py: Python<'_>, a: ArrayD<i64>, scalar: bool) -> PyResult<Py<PyAny>> {
    if scalar {
        return Ok(a.iter().next().copied().unwrap_or(0).into_pyobject(py)?.into_any().unbind());
    }
    Ok(PyArrayDyn::from_owned_array(py, a).into_any().unbind())
}
