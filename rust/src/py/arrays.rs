//! Array conversions at the boundary: any array-like in, float64 checked for shape and
//! finiteness with errors that name the field; row-major buffers out, moved into numpy.

use super::errors::{input_err, to_py};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

pub fn shape_str(shape: &[usize]) -> String {
    match shape.len() {
        0 => "() (a single number)".into(),
        1 => format!("({},)", shape[0]),
        _ => format!("({})", shape.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// numpy.ndarray itself (not a subclass such as a masked array).
static NDARRAY: pyo3::sync::PyOnceLock<Py<pyo3::types::PyType>> = pyo3::sync::PyOnceLock::new();

/// Whether `obj` is a plain ndarray (its subclasses take the checked path: a masked array's mask
/// must not be dropped silently).
pub fn plain_ndarray(obj: &Bound<'_, PyAny>) -> bool {
    let py = obj.py();
    NDARRAY
        .get_or_try_init(py, || -> PyResult<_> {
            Ok(py.import("numpy")?.getattr("ndarray")?.cast_into::<pyo3::types::PyType>()?.unbind())
        })
        .is_ok_and(|t| obj.get_type().is(t.bind(py)))
}

/// A float64 view of any array-like, its shape kept (a 0-d value stays 0-d); rejects complex,
/// bool, object and string data, and masked arrays with masked values.
pub fn as_f64<'py>(obj: &Bound<'py, PyAny>, field: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    if plain_ndarray(obj)
        && let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'py, f64>>()
    {
        return Ok(a);
    }
    let py = obj.py();
    let np = py.import("numpy")?;
    let ma = np.getattr("ma")?;
    if ma.call_method1("isMaskedArray", (obj,))?.is_truthy()?
        && ma.call_method1("getmaskarray", (obj,))?.call_method0("any")?.is_truthy()?
    {
        return Err(input_err(field, "values (a masked array with none masked)", "masked values"));
    }
    let arr = np.call_method1("asarray", (obj,)).map_err(|_| {
        let t = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
        input_err(field, "a real numeric array", format!("an object of type {t}"))
    })?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u" | "f") {
        let dt: String = arr.getattr("dtype")?.str()?.extract()?;
        return Err(input_err(field, "a real numeric array (float64)", format!("dtype {dt}")));
    }
    // asarray, not ascontiguousarray: that one makes a 0-d value 1-d.
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    kwargs.set_item("order", "C")?;
    let arr = np.call_method("asarray", (arr,), Some(&kwargs))?;
    arr.extract::<PyReadonlyArrayDyn<'py, f64>>()
}

/// The values in row-major (logical) order. `as_slice` is the memory order, which is only the
/// logical one for C-contiguous data (a Fortran-ordered stack would be read transposed).
/// The copy is sized first: a broadcast view (stride 0) of a few bytes can stand for terabytes.
/// Other layouts are copied row by row of the first axis, with a Ctrl-C check every
/// `POLL_ROWS` rows (a strided copy of a large stack takes seconds).
fn values(a: &PyReadonlyArrayDyn<'_, f64>, field: &str) -> PyResult<Vec<f64>> {
    const POLL_ROWS: usize = 1 << 14;
    let mut out = crate::memory::vec_for(field, a.len()).map_err(to_py)?;
    match a.as_slice() {
        Ok(s) if a.is_c_contiguous() => out.extend_from_slice(s),
        _ if a.ndim() == 0 => out.extend(a.as_array().iter().copied()),
        _ => {
            for (i, row) in a.as_array().outer_iter().enumerate() {
                if i % POLL_ROWS == POLL_ROWS - 1 {
                    a.py().check_signals()?;
                }
                out.extend(row.iter().copied());
            }
        }
    }
    Ok(out)
}

/// Every value finite, else an error naming the first bad one by its multi-index.
pub(super) fn check_finite(field: &str, shape: &[usize], data: &[f64]) -> PyResult<()> {
    // One vectorised pass; the element is located only when one is bad.
    if data.iter().fold(true, |ok, v| ok & v.is_finite()) {
        return Ok(());
    }
    let i = data.iter().position(|v| !v.is_finite()).expect("a non-finite value");
    let mut idx = vec![0; shape.len()];
    let mut rem = i;
    for d in (0..shape.len()).rev() {
        idx[d] = rem % shape[d].max(1);
        rem /= shape[d].max(1);
    }
    let at = idx.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", ");
    Err(input_err(format!("{field}[{at}]"), "a finite number", data[i]))
}

/// A single item of shape `inner` or a stack (N, *inner). Returns the values (row-major),
/// and N for a stack.
pub fn item_or_stack(obj: &Bound<'_, PyAny>, field: &str, inner: &[usize]) -> PyResult<(Vec<f64>, Option<usize>)> {
    // The common case, a C-contiguous float64 ndarray, is copied without rust-numpy's borrow
    // registry (a shared hash map that each readonly view enters and leaves: ≈ 10 % of a
    // `Simulator.step` call from Python).
    if let Ok(arr) = obj.cast::<PyArrayDyn<f64>>()
        && arr.is_c_contiguous()
        && plain_ndarray(obj)
    {
        let shape = arr.shape().to_vec();
        let n = stack_len(field, &shape, inner)?;
        // SAFETY: the GIL is held for the whole copy, so no Python code can write to the array
        // meanwhile, and this crate never holds a mutable view of an input array.
        let slice = unsafe { arr.as_slice() }.map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        let mut data = crate::memory::vec_for(field, slice.len()).map_err(to_py)?;
        data.extend_from_slice(slice);
        check_finite(field, &shape, &data)?;
        return Ok((data, n));
    }
    let a = as_f64(obj, field)?;
    let shape = a.shape().to_vec();
    let n = stack_len(field, &shape, inner)?;
    let data = values(&a, field)?;
    check_finite(field, &shape, &data)?;
    Ok((data, n))
}

/// None for an item of shape `inner`, N for a stack (N, *inner); else an error naming both.
pub(super) fn stack_len(field: &str, shape: &[usize], inner: &[usize]) -> PyResult<Option<usize>> {
    if shape == inner {
        Ok(None)
    } else if shape.len() == inner.len() + 1 && shape[1..] == *inner {
        Ok(Some(shape[0]))
    } else {
        let mut stack = vec![0usize; inner.len() + 1];
        stack[1..].copy_from_slice(inner);
        let stack_s = shape_str(&stack).replacen('0', "N", 1);
        Err(input_err(
            field,
            format!("shape {} or {}", shape_str(inner), stack_s),
            format!("shape {}", shape_str(shape)),
        ))
    }
}

/// Exactly shape `inner` (no stack), into a fixed buffer.
pub fn fixed<const N: usize>(obj: &Bound<'_, PyAny>, field: &str, inner: &[usize]) -> PyResult<[f64; N]> {
    let (data, n) = item_or_stack(obj, field, inner)?;
    if let Some(k) = n {
        return Err(input_err(
            field,
            format!("shape {}", shape_str(inner)),
            format!("shape {}", shape_str(&out_shape(Some(k), inner))),
        ));
    }
    let mut out = [0.0; N];
    out.copy_from_slice(&data);
    Ok(out)
}

/// Optional fixed-shape input; None gives zeros.
pub fn fixed_or_zero<const N: usize>(obj: Option<&Bound<'_, PyAny>>, field: &str) -> PyResult<[f64; N]> {
    match obj {
        None => Ok([0.0; N]),
        Some(o) if o.is_none() => Ok([0.0; N]),
        Some(o) => fixed::<N>(o, field, &[N]),
    }
}

pub fn scalar(obj: &Bound<'_, PyAny>, field: &str) -> PyResult<f64> {
    let v: f64 = obj.extract().map_err(|_| {
        let t = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
        input_err(field, "a real number", format!("an object of type {t}"))
    })?;
    if !v.is_finite() {
        return Err(input_err(field, "a finite number", v));
    }
    Ok(v)
}

/// A numpy array of the given shape from row-major values (moved, not copied).
pub fn array<'py>(py: Python<'py>, data: Vec<f64>, shape: &[usize]) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    PyArray1::from_vec(py, data).reshape(shape.to_vec())
}

/// Shape of a result: `inner` for a single item, (N, *inner) for a stack.
pub fn out_shape(n: Option<usize>, inner: &[usize]) -> Vec<usize> {
    match n {
        None => inner.to_vec(),
        Some(n) => {
            let mut s = vec![n];
            s.extend_from_slice(inner);
            s
        }
    }
}

/// Stack length of several arguments: each either single (None) or a stack of the same N.
pub fn common_len(args: &[(&str, Option<usize>)]) -> PyResult<Option<usize>> {
    let mut out: Option<(usize, &str)> = None;
    for (name, n) in args {
        if let Some(n) = n {
            match out {
                None => out = Some((*n, name)),
                Some((m, first)) if m != *n => {
                    return Err(input_err(
                        *name,
                        format!("a stack of {m} (the length of {first})"),
                        format!("a stack of {n}"),
                    ));
                }
                _ => {}
            }
        }
    }
    Ok(out.map(|(n, _)| n))
}

/// A count or index from Python: an int (or anything with `__index__`, such as a numpy integer;
/// not a bool or a float) in [min, max], else an error naming `field` and the range.
pub fn integer(obj: &Bound<'_, PyAny>, field: &str, min: u64, max: u64) -> PyResult<u64> {
    use pyo3::types::{PyBool, PyInt};
    let want = || {
        if max == u64::MAX { format!("an integer >= {min}") } else { format!("an integer in {min}..={max}") }
    };
    let shown = || obj.repr().map(|r| r.to_string()).unwrap_or_default();
    if obj.is_instance_of::<PyBool>() || !(obj.is_instance_of::<PyInt>() || obj.hasattr("__index__").unwrap_or(false)) {
        return Err(input_err(field, want(), format!("{} of type {}", shown(), super::errors::type_name(obj))));
    }
    match obj.extract::<i128>() {
        Ok(v) if v >= min as i128 && v <= max as i128 => Ok(v as u64),
        _ => Err(input_err(field, want(), shown())),
    }
}
