//! `hct._core`: the PyO3 face of hct-core. It converts types and maps errors, and
//! releases the GIL around real work; all logic lives in the core crate.

use hct_core as core;
use num_bigint::BigUint;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};
use std::hash::{DefaultHasher, Hash, Hasher};
use std::sync::Arc;

create_exception!(hct, CodeDecodeError, PyValueError, "A serialised HCT code could not be decoded.");

/// The one place where core errors become Python exceptions.
fn to_py(e: core::HctError) -> PyErr {
    match e {
        core::HctError::Decode(_) => CodeDecodeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// An immutable, hashable HCT code: one cyclic bit string per hull layer, outermost
/// first. Equality and hash use the bits only (not the keypoint indices).
///
/// >>> c = hct.Code.from_bits(["0110000011010110100010", "0101"])
/// >>> c.lengths, c.ranks, len(bytes(c))
/// ((22, 4), (9, 2), 9)
/// >>> hct.Code.from_bytes(bytes(c)) == c
/// True
#[pyclass(frozen, module = "hct", name = "Code")]
struct PyCode {
    code: core::Code,
    /// Input index of each layer's keypoints, when the code came from `encode`.
    indices: Option<Arc<Vec<Vec<usize>>>>,
}

impl PyCode {
    fn plain(code: core::Code) -> PyCode {
        PyCode { code, indices: None }
    }
}

fn codes_of(items: &Bound<'_, PyAny>) -> PyResult<Vec<core::Code>> {
    let mut out = Vec::new();
    for item in items.try_iter()? {
        let item = item?;
        match item.cast::<PyCode>() {
            Ok(c) => out.push(c.get().code.clone()),
            Err(_) => {
                let name = item.get_type().name()?;
                return Err(PyTypeError::new_err(format!("expected hct.Code, got {name}")));
            }
        }
    }
    Ok(out)
}

#[pymethods]
impl PyCode {
    /// Build a code from one '0'/'1' string per layer, outermost first.
    #[staticmethod]
    fn from_bits(layers: Vec<String>) -> PyResult<PyCode> {
        core::Code::from_strs(&layers).map(PyCode::plain).map_err(to_py)
    }

    /// Decode the binary form written by `bytes(code)`.
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<PyCode> {
        core::Code::from_bytes(data).map(PyCode::plain).map_err(to_py)
    }

    fn __bytes__<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.code.to_bytes())
    }

    /// Per layer, the bits as a string of '0' and '1'.
    #[getter]
    fn bits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.code.layers().iter().map(|l| l.to_string01()))
    }

    /// Number of bits (hull sites) per layer.
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.code.lengths())
    }

    /// Number of ones per layer (the rank transform, Eq. 5).
    #[getter]
    fn ranks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.code.ranks())
    }

    #[getter]
    fn num_layers(&self) -> usize {
        self.code.num_layers()
    }

    #[getter]
    fn total_bits(&self) -> usize {
        self.code.total_bits()
    }

    /// Per layer, the keypoint index of each bit (in code order), or None for codes not
    /// made by `encode`.
    #[getter]
    fn indices<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyTuple>>> {
        match &self.indices {
            None => Ok(None),
            Some(idx) => {
                let arrays = idx.iter().map(|l| {
                    let a = PyArray1::from_iter(py, l.iter().map(|&i| i as i64));
                    a.readwrite().make_nonwriteable();
                    a
                });
                Ok(Some(PyTuple::new(py, arrays)?))
            }
        }
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyCode>().is_ok_and(|o| o.get().code == self.code)
    }

    fn __hash__(&self) -> u64 {
        let mut h = DefaultHasher::new();
        self.code.hash(&mut h);
        h.finish()
    }

    fn __repr__(&self) -> String {
        let bits: Vec<String> = self.code.layers().iter().map(|l| format!("'{}'", l.to_string01())).collect();
        format!("hct.Code([{}])", bits.join(", "))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let ctor = slf.get_type().getattr("from_bytes")?;
        Ok((ctor, (slf.get().__bytes__(slf.py()),)))
    }
}

/// Encode positions (N, 2) with strengths (N,); `layers=None` peels all layers.
/// Returns the code and the flat layers. Use `hct.encode`, which validates and warns.
#[pyfunction]
#[pyo3(signature = (positions, strengths, layers))]
fn encode_arrays(
    py: Python<'_>,
    positions: PyReadonlyArray2<'_, f64>,
    strengths: PyReadonlyArray1<'_, f64>,
    layers: Option<usize>,
) -> PyResult<(PyCode, Vec<usize>)> {
    let pos = positions.as_array();
    if pos.ncols() != 2 {
        return Err(PyValueError::new_err(format!("positions must have shape (N, 2), got (N, {})", pos.ncols())));
    }
    let points: Vec<[f64; 2]> = pos.rows().into_iter().map(|r| [r[0], r[1]]).collect();
    let s: Vec<f64> = strengths.as_array().iter().copied().collect();
    let depth = match layers {
        Some(0) => return Err(PyValueError::new_err("layers must be at least 1 (or 'all')")),
        Some(n) => core::Depth::Layers(n),
        None => core::Depth::All,
    };
    let encoded = py.detach(|| core::encode(&points, &s, depth)).map_err(to_py)?;
    let code = PyCode { code: encoded.code, indices: Some(Arc::new(encoded.indices)) };
    Ok((code, encoded.flat_layers))
}

/// Rotation-minimised Hamming distance, summed over layers (docs/design.md). Layers of
/// unequal length are compared on the best arc; surplus bits count as mismatches.
///
/// >>> hct.distance(hct.Code.from_bits(["0011"]), hct.Code.from_bits(["1001"]))
/// 0
/// >>> hct.distance(hct.Code.from_bits(["0110100"]), hct.Code.from_bits(["01101100"]))
/// 1
#[pyfunction]
fn distance(a: &PyCode, b: &PyCode) -> usize {
    core::distance(&a.code, &b.code)
}

/// Per layer: (distance, shift of a, shift of b); `a` read from `shift_a` is compared
/// with `b` read from `shift_b`.
///
/// >>> hct.align(hct.Code.from_bits(["0011"]), hct.Code.from_bits(["1001"]))
/// [(0, 0, 1)]
#[pyfunction]
fn align(a: &PyCode, b: &PyCode) -> Vec<(usize, usize, usize)> {
    core::align(&a.code, &b.code).into_iter().map(|x| (x.distance, x.shift_a, x.shift_b)).collect()
}

/// `1 - distance / sum of the longer layer lengths`, in [0, 1]; 1 for two empty codes.
///
/// >>> hct.similarity(hct.Code.from_bits(["0000"]), hct.Code.from_bits(["0001"]))
/// 0.75
#[pyfunction]
fn similarity(a: &PyCode, b: &PyCode) -> f64 {
    core::similarity(&a.code, &b.code)
}

/// Eq. 6: product over layers of rank / length (0 for a code without layers).
///
/// >>> hct.rank_product(hct.Code.from_bits(["0110", "1"]))
/// 0.5
#[pyfunction]
fn rank_product(code: &PyCode) -> f64 {
    core::rank_product(&code.code)
}

/// Eq. 7 with an absolute value: `sqrt(|phi_cur^2 - phi_prev^2|)`.
///
/// >>> hct.omega(hct.Code.from_bits(["0000"]), hct.Code.from_bits(["1111"]))
/// 1.0
#[pyfunction]
fn omega(prev: &PyCode, cur: &PyCode) -> f64 {
    core::omega(&prev.code, &cur.code)
}

/// Eq. 8 after rotation alignment, as an exact integer (docs/design.md).
///
/// >>> hct.psi(hct.Code.from_bits(["0011"]), hct.Code.from_bits(["0111"]))
/// 1
#[pyfunction]
fn psi(a: &PyCode, b: &PyCode) -> BigUint {
    core::psi(&a.code, &b.code)
}

/// Eq. 9: `Psi / sum_l (2^len_a + 2^len_b)`, correctly rounded (not bounded by 1).
///
/// >>> hct.phi(hct.Code.from_bits(["0011"]), hct.Code.from_bits(["0111"]))
/// 0.03125
#[pyfunction]
fn phi(a: &PyCode, b: &PyCode) -> f64 {
    core::phi(&a.code, &b.code)
}

/// Eq. 10: `omega(prev, cur) >= eta1 and phi(prev, cur) >= eta2`.
///
/// >>> hct.is_scene_change(hct.Code.from_bits(["0000"]), hct.Code.from_bits(["1111"]))
/// True
#[pyfunction]
#[pyo3(signature = (prev, cur, eta1 = 0.75, eta2 = 0.25))]
fn is_scene_change(prev: &PyCode, cur: &PyCode, eta1: f64, eta2: f64) -> bool {
    core::is_scene_change(&prev.code, &cur.code, eta1, eta2)
}

/// Many codes, searchable by rotation-minimised distance: exact k nearest, ties to the
/// smaller id, multi-threaded, GIL released.
///
/// >>> index = hct.Index([hct.Code.from_bits(["0011"]), hct.Code.from_bits(["0111"])])
/// >>> ids, dists = index.search(hct.Code.from_bits(["1110"]), k=2)
/// >>> ids.tolist(), dists.tolist()
/// ([1, 0], [0, 1])
#[pyclass(module = "hct", name = "Index")]
struct PyIndex {
    index: core::Index,
}

fn count(k: i64) -> PyResult<usize> {
    usize::try_from(k).map_err(|_| PyValueError::new_err(format!("k must be at least 0, got {k}")))
}

type Hits<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>);
type HitRows<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<i64>>);

#[pymethods]
impl PyIndex {
    #[new]
    #[pyo3(signature = (codes = None))]
    fn new(codes: Option<&Bound<'_, PyAny>>) -> PyResult<PyIndex> {
        let codes = match codes {
            Some(c) => codes_of(c)?,
            None => Vec::new(),
        };
        Ok(PyIndex { index: core::Index::from_codes(&codes) })
    }

    fn __len__(&self) -> usize {
        self.index.len()
    }

    /// Append a code; its id is the previous length.
    fn add(&mut self, code: &PyCode) -> usize {
        self.index.push(&code.code);
        self.index.len() - 1
    }

    /// Append many codes.
    fn extend(&mut self, codes: &Bound<'_, PyAny>) -> PyResult<()> {
        for c in codes_of(codes)? {
            self.index.push(&c);
        }
        Ok(())
    }

    fn __getitem__(&self, id: isize) -> PyResult<PyCode> {
        let n = self.index.len() as isize;
        let i = if id < 0 { id + n } else { id };
        if i < 0 || i >= n {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!("index {id} out of range for {n} codes")));
        }
        Ok(PyCode::plain(self.index.get(i as usize).expect("checked range")))
    }

    /// The ids and distances of the k nearest codes, by (distance, id).
    #[pyo3(signature = (query, k = 1))]
    fn search<'py>(&self, py: Python<'py>, query: &PyCode, k: i64) -> PyResult<Hits<'py>> {
        let k = count(k)?;
        let hits = py.detach(|| self.index.search(&query.code, k));
        Ok((
            PyArray1::from_iter(py, hits.iter().map(|h| h.id as i64)),
            PyArray1::from_iter(py, hits.iter().map(|h| h.distance as i64)),
        ))
    }

    /// Arrays (Q, min(k, len)) of ids and distances, one row per query.
    #[pyo3(signature = (queries, k = 1))]
    fn search_batch<'py>(&self, py: Python<'py>, queries: &Bound<'py, PyAny>, k: i64) -> PyResult<HitRows<'py>> {
        let k = count(k)?;
        let qs = codes_of(queries)?;
        let rows = py.detach(|| self.index.search_batch(&qs, k));
        let width = k.min(self.index.len());
        let ids: Vec<Vec<i64>> = rows.iter().map(|r| r.iter().map(|h| h.id as i64).collect()).collect();
        let ds: Vec<Vec<i64>> = rows.iter().map(|r| r.iter().map(|h| h.distance as i64).collect()).collect();
        let shape = |v: Vec<Vec<i64>>| -> PyResult<Bound<'py, PyArray2<i64>>> {
            let flat: Vec<i64> = v.into_iter().flatten().collect();
            PyArray1::from_vec(py, flat).reshape([qs.len(), width])
        };
        Ok((shape(ids)?, shape(ds)?))
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCode>()?;
    m.add_class::<PyIndex>()?;
    m.add("CodeDecodeError", m.py().get_type::<CodeDecodeError>())?;
    m.add("FLAT_TOLERANCE", core::hull::encode::FLAT_TOLERANCE)?;
    m.add_function(wrap_pyfunction!(encode_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(distance, m)?)?;
    m.add_function(wrap_pyfunction!(align, m)?)?;
    m.add_function(wrap_pyfunction!(similarity, m)?)?;
    m.add_function(wrap_pyfunction!(rank_product, m)?)?;
    m.add_function(wrap_pyfunction!(omega, m)?)?;
    m.add_function(wrap_pyfunction!(psi, m)?)?;
    m.add_function(wrap_pyfunction!(phi, m)?)?;
    m.add_function(wrap_pyfunction!(is_scene_change, m)?)?;
    Ok(())
}
