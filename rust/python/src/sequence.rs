//! `hct._core.SequenceFilter`: type conversion around `hct_core::sequence`.

use crate::to_py;
use hct_core::sequence::{SequenceFilter, SequenceGraph};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

#[pyclass(module = "hct._core", name = "SequenceFilter")]
pub struct PySequenceFilter {
    inner: SequenceFilter,
}

#[pymethods]
impl PySequenceFilter {
    #[new]
    #[pyo3(signature = (nodes, sessions, edges, n_nodes, *, length, max_step, speed_prior = true))]
    fn new(
        py: Python<'_>,
        nodes: Vec<u32>,
        sessions: Vec<u32>,
        edges: Vec<(u32, u32)>,
        n_nodes: usize,
        length: usize,
        max_step: usize,
        speed_prior: bool,
    ) -> PyResult<PySequenceFilter> {
        let inner = py
            .detach(|| {
                SequenceGraph::new(&nodes, &sessions, &edges, n_nodes)
                    .and_then(|g| SequenceFilter::new(g, length, max_step, speed_prior))
            })
            .map_err(to_py)?;
        Ok(PySequenceFilter { inner })
    }

    /// Fold in one query frame's distances to every mapping frame; `gap` query frames elapsed.
    fn push(&mut self, py: Python<'_>, distances: PyReadonlyArray1<'_, f64>, gap: usize) -> PyResult<()> {
        let d = distances.as_array().to_vec();
        let inner = &mut self.inner;
        py.detach(move || inner.push(&d, gap)).map_err(to_py)
    }

    /// Cost of the best path ending at each mapping frame (of the best prior line while
    /// the speed prior answers; infinite where none ends).
    fn costs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.costs())
    }

    /// The speed prior's estimate (mapping frames per query frame) when it answered the
    /// last push, else None.
    #[getter]
    fn speed(&self) -> Option<f64> {
        self.inner.speed()
    }

    #[getter]
    fn rows(&self) -> usize {
        self.inner.rows()
    }

    fn reset(&mut self) {
        self.inner.reset();
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }
}
