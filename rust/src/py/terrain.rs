//! `Terrain`: the ground's shape, a value (pickled and compared by its fields).

use super::errors::IntoPyResult;
use crate::model::terrain::Terrain;
use pyo3::prelude::*;

#[pyclass(name = "Terrain", module = "harpy_rs", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyTerrain {
    pub inner: Terrain,
}

#[pymethods]
impl PyTerrain {
    /// Horizontal ground z = height (the default, height 0).
    #[staticmethod]
    #[pyo3(signature = (height = 0.0))]
    fn flat(height: f64) -> PyResult<Self> {
        let t = Terrain::Flat { height };
        t.validate().py()?;
        Ok(PyTerrain { inner: t })
    }

    /// Plane z = height + slope_x·x + slope_y·y.
    #[staticmethod]
    #[pyo3(signature = (slope_x = 0.0, slope_y = 0.0, height = 0.0))]
    fn slope(slope_x: f64, slope_y: f64, height: f64) -> PyResult<Self> {
        let t = Terrain::Slope { height, slope_x, slope_y };
        t.validate().py()?;
        Ok(PyTerrain { inner: t })
    }

    /// Ground height at (x, y), m (finite coordinates).
    fn height(&self, x: f64, y: f64) -> PyResult<f64> {
        crate::error::check_finite("x", &[x]).py()?;
        crate::error::check_finite("y", &[y]).py()?;
        Ok(self.inner.height(x, y))
    }

    /// Pickled as the constructor call that makes it (`Terrain.slope(...)`).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, pyo3::types::PyTuple>)> {
        let py = slf.py();
        let ty = slf.get_type();
        match slf.get().inner {
            Terrain::Flat { height } => Ok((ty.getattr("flat")?, (height,).into_pyobject(py)?)),
            Terrain::Slope { height, slope_x, slope_y } => {
                Ok((ty.getattr("slope")?, (slope_x, slope_y, height).into_pyobject(py)?))
            }
        }
    }

    fn __repr__(&self) -> String {
        match self.inner {
            Terrain::Flat { height } => format!("Terrain.flat(height={height})"),
            Terrain::Slope { height, slope_x, slope_y } => {
                format!("Terrain.slope(slope_x={slope_x}, slope_y={slope_y}, height={height})")
            }
        }
    }
}
