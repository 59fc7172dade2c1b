//! `hct._core`: the PyO3 face of hct-core. It converts types and maps errors, and
//! releases the GIL around real work; all logic lives in the core crate.

use hct_core as core;
use hct_core::census::{self, CensusCode, CensusIndex, QueryWeights};
use num_bigint::BigUint;
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyString, PyTuple};
use std::hash::{DefaultHasher, Hash, Hasher};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::sync::{Arc, Mutex, OnceLock, RwLock, TryLockError};
use std::time::Duration;

mod sequence;

create_exception!(hct, CodeDecodeError, PyValueError, "A serialised HCT code could not be decoded.");
create_exception!(
    hct,
    IncompatibleCodesError,
    PyValueError,
    "Two codes of different kinds or parameters were compared (or mixed in one Index)."
);

/// The one place where core errors become Python exceptions.
fn to_py(e: core::HctError) -> PyErr {
    to_py_in("", e)
}

/// `to_py`, with `context` put before the message.
fn to_py_in(context: &str, e: core::HctError) -> PyErr {
    let msg = format!("{context}{e}");
    match e {
        core::HctError::Decode(_) => CodeDecodeError::new_err(msg),
        core::HctError::Incompatible { .. } => IncompatibleCodesError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

/// Runs long work `f` on a worker thread and waits for it in slices of 50 ms with the
/// GIL released, checking for signals in between, so that Ctrl-C raises
/// `KeyboardInterrupt` at once. The worker cannot be stopped from outside; it finishes
/// its (bounded, see docs/reliability.md) work and its result is dropped.
fn interruptible<T: Send + 'static>(py: Python<'_>, f: impl FnOnce() -> T + Send + 'static) -> PyResult<T> {
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    let mut rx = rx;
    loop {
        // The receiver is Send but not Sync: move it into the GIL-free wait and back.
        let (got, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(50)), rx));
        rx = back;
        match got {
            Ok(v) => return Ok(v),
            Err(RecvTimeoutError::Timeout) => py.check_signals()?,
            Err(RecvTimeoutError::Disconnected) => {
                return Err(pyo3::exceptions::PyRuntimeError::new_err("internal error: the worker thread stopped"));
            }
        }
    }
}

/// Work below this many elementary steps runs inline: a thread costs tens of µs.
const INLINE_WORK: usize = 1 << 20;

/// A code to search with, and the weights of its bits when it carries them.
type Query = (AnyCode, Option<Arc<QueryWeights>>);

/// A code of any kind: the paper's hull census, or a census of image cells.
#[derive(Clone, PartialEq, Eq, Hash)]
enum AnyCode {
    Hull(core::Code),
    Census(CensusCode),
}

impl AnyCode {
    fn kind(&self) -> &'static str {
        match self {
            AnyCode::Hull(_) => "hull",
            AnyCode::Census(c) => c.spec().kind.name(),
        }
    }

    fn to_bytes(&self) -> Vec<u8> {
        match self {
            AnyCode::Hull(c) => c.to_bytes(),
            AnyCode::Census(c) => c.to_bytes(),
        }
    }

    fn from_bytes(data: &[u8]) -> core::Result<AnyCode> {
        match data.first() {
            Some(&census::code::MAGIC) => CensusCode::from_bytes(data).map(AnyCode::Census),
            _ => core::Code::from_bytes(data).map(AnyCode::Hull),
        }
    }
}

fn mixed(a: &AnyCode, b: &AnyCode) -> PyErr {
    IncompatibleCodesError::new_err(format!("cannot compare a {} code with a {} code", a.kind(), b.kind()))
}

fn hull_only<'a>(what: &str, code: &'a PyCode) -> PyResult<&'a core::Code> {
    match &code.code {
        AnyCode::Hull(c) => Ok(c),
        other => Err(PyTypeError::new_err(format!(
            "{what} is the paper's statistic of hull codes; this is a {} code",
            other.kind()
        ))),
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
    code: AnyCode,
    /// Input index of each layer's keypoints, when the code came from `encode`.
    indices: Option<Arc<Vec<Vec<usize>>>>,
    /// The query weights of its bits, when a grid code was encoded with them.
    weights: Option<Arc<QueryWeights>>,
}

impl PyCode {
    fn plain(code: AnyCode) -> PyCode {
        PyCode { code, indices: None, weights: None }
    }

    /// The code as a query: its bits and its weights, if any.
    fn query(&self) -> Query {
        (self.code.clone(), self.weights.clone())
    }

    /// Per bit row (census) or per layer (hull): length, ones and bits.
    fn rows(&self) -> (Vec<usize>, Vec<usize>, Vec<String>) {
        match &self.code {
            AnyCode::Hull(c) => (c.lengths(), c.ranks(), c.layers().iter().map(|l| l.to_string01()).collect()),
            AnyCode::Census(c) => {
                let bits = c.bit_rows();
                (bits.iter().map(String::len).collect(), c.ranks(), bits)
            }
        }
    }
}

fn codes_of(items: &Bound<'_, PyAny>) -> PyResult<Vec<AnyCode>> {
    Ok(queries_of(items)?.into_iter().map(|q| q.0).collect())
}

fn queries_of(items: &Bound<'_, PyAny>) -> PyResult<Vec<Query>> {
    let mut out = Vec::new();
    for item in items.try_iter()? {
        let item = item?;
        match item.cast::<PyCode>() {
            Ok(c) => out.push(c.get().query()),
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
    /// Build a hull code from one '0'/'1' string per layer, outermost first.
    #[staticmethod]
    fn from_bits(layers: Vec<String>) -> PyResult<PyCode> {
        core::Code::from_strs(&layers).map(|c| PyCode::plain(AnyCode::Hull(c))).map_err(to_py)
    }

    /// Decode the binary form written by `bytes(code)` (any kind).
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<PyCode> {
        AnyCode::from_bytes(data).map(PyCode::plain).map_err(to_py)
    }

    /// A code and its query weights (what pickling keeps): `from_bytes(data)` with
    /// `weights` levels 0-15, one per bit (grid codes only).
    #[staticmethod]
    fn _from_parts(data: &[u8], weights: Vec<u8>) -> PyResult<PyCode> {
        let code = AnyCode::from_bytes(data).map_err(to_py)?;
        let AnyCode::Census(c) = &code else {
            return Err(PyValueError::new_err("query weights are for grid codes, not hull codes"));
        };
        let w = QueryWeights::from_levels(c.spec(), &weights).map_err(to_py)?;
        Ok(PyCode { code, indices: None, weights: Some(Arc::new(w)) })
    }

    fn __bytes__<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.code.to_bytes())
    }

    /// The code kind: "hull", "polar", "panorama" or "grid".
    #[getter]
    fn kind(&self) -> &'static str {
        self.code.kind()
    }

    /// The parameters that make codes comparable: {} for hull codes; for census codes
    /// {"cols", "rows", "planes", "stat"} (cell grid, (dr, dc) bit planes, statistic).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if let AnyCode::Census(c) = &self.code {
            let s = c.spec();
            d.set_item("cols", s.cols)?;
            d.set_item("rows", s.rows)?;
            d.set_item("planes", PyTuple::new(py, s.planes.iter().map(|p| (p.dr, p.dc)))?)?;
            d.set_item("stat", s.stat.name())?;
        }
        Ok(d)
    }

    /// Per layer (hull) or bit row (census), the bits as a string of '0' and '1'.
    #[getter]
    fn bits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.rows().2)
    }

    /// Number of bits per layer (hull sites) or per bit row (census).
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.rows().0)
    }

    /// Number of ones per layer (the rank transform, Eq. 5) or per bit row.
    #[getter]
    fn ranks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.rows().1)
    }

    /// Hull layers, or census bit rows.
    #[getter]
    fn num_layers(&self) -> usize {
        self.rows().0.len()
    }

    #[getter]
    fn total_bits(&self) -> usize {
        match &self.code {
            AnyCode::Hull(c) => c.total_bits(),
            AnyCode::Census(c) => c.total_bits(),
        }
    }

    /// Whether the code carries query weights of its bits (a grid code encoded with
    /// ``weights=True``). They are not part of its bytes, equality or hash; searches and
    /// :func:`hct.query_similarity` weigh the query's bits by them.
    #[getter]
    fn weighted(&self) -> bool {
        self.weights.is_some()
    }

    /// The query weights of the bits in fifteenths (0-15, uint8), or None.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<u8>>> {
        self.weights.as_ref().map(|w| {
            let a = PyArray1::from_vec(py, w.levels());
            a.readwrite().make_nonwriteable();
            a
        })
    }

    /// The distance of a query to its complement: the summed weights (in fifteenths)
    /// of a weighted code, else its bits. ``1 - distance / weight_total`` is a similarity.
    #[getter]
    fn weight_total(&self) -> u64 {
        match &self.weights {
            Some(w) => w.total(),
            None => match &self.code {
                AnyCode::Hull(c) => c.total_bits() as u64,
                AnyCode::Census(c) => c.total_bits() as u64,
            },
        }
    }

    /// The same code without query weights (as it is stored).
    fn without_weights(&self) -> PyCode {
        PyCode { code: self.code.clone(), indices: self.indices.clone(), weights: None }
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
        match &self.code {
            AnyCode::Hull(c) => {
                let bits: Vec<String> = c.layers().iter().map(|l| format!("'{}'", l.to_string01())).collect();
                format!("hct.Code([{}])", bits.join(", "))
            }
            AnyCode::Census(c) => format!("<hct.Code {}, {} bits>", c.spec().describe(), c.total_bits()),
        }
    }

    /// Pickled as its bytes, and its query weights when it has them.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, me) = (slf.py(), slf.get());
        let data = me.__bytes__(py);
        match &me.weights {
            None => Ok((slf.get_type().getattr("from_bytes")?, PyTuple::new(py, [data])?)),
            Some(w) => Ok((
                slf.get_type().getattr("_from_parts")?,
                PyTuple::new(py, [data.into_any(), PyBytes::new(py, &w.levels()).into_any()])?,
            )),
        }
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
    encode_points(py, points, s, layers)
}

/// The fast path of `hct.encode`, for the two common inputs: a list of cv2.KeyPoint
/// with strength "response" or "size" (read here, without a NumPy round trip), or a
/// C-contiguous float64 array (N, 2) with a float64 array (N,) of strengths. Anything
/// else returns None, and `hct.encode` validates and converts it in Python.
#[pyfunction]
#[pyo3(signature = (keypoints, strength, layers))]
fn encode_fast(
    py: Python<'_>,
    keypoints: &Bound<'_, PyAny>,
    strength: &Bound<'_, PyAny>,
    layers: Option<usize>,
) -> PyResult<Option<(PyCode, Vec<usize>)>> {
    let items = match (keypoints.cast::<PyList>(), keypoints.cast::<PyTuple>()) {
        (Ok(list), _) => Some(list.as_sequence().clone()),
        (_, Ok(tuple)) => Some(tuple.as_sequence().clone()),
        _ => None,
    };
    let (points, s) = if let Some(list) = items {
        let attr = match strength.cast::<PyString>().ok().map(|v| v.to_cow()) {
            Some(Ok(name)) if name == "response" => intern!(py, "response"),
            Some(Ok(name)) if name == "size" => intern!(py, "size"),
            _ => return Ok(None),
        };
        let pt = intern!(py, "pt");
        let n = list.len()?;
        let mut points = Vec::with_capacity(n);
        let mut s = Vec::with_capacity(n);
        for item in list.try_iter()? {
            let item = item?;
            let Ok(p) = item.getattr(pt) else { return Ok(None) };
            let (Ok((x, y)), Ok(v)) = (p.extract::<(f64, f64)>(), item.getattr(attr).and_then(|v| v.extract::<f64>()))
            else {
                return Ok(None);
            };
            points.push([x, y]);
            s.push(v);
        }
        (points, s)
    } else if let (Ok(p), Ok(st)) = (keypoints.cast::<PyArray2<f64>>(), strength.cast::<PyArray1<f64>>()) {
        if p.shape()[1] != 2 || st.len() != p.shape()[0] {
            return Ok(None);
        }
        // SAFETY: both are read and copied while this thread holds the GIL, so no
        // Python code can write to them in between.
        let (Ok(pv), Ok(sv)) = (unsafe { p.as_slice() }, unsafe { st.as_slice() }) else { return Ok(None) };
        (pv.chunks_exact(2).map(|c| [c[0], c[1]]).collect(), sv.to_vec())
    } else {
        return Ok(None);
    };
    encode_points(py, points, s, layers).map(Some)
}

/// Work below this many points runs with the GIL held: releasing and taking it back
/// costs more than peeling a few hundred points.
const GIL_FREE_POINTS: usize = 512;

fn encode_points(
    py: Python<'_>,
    points: Vec<[f64; 2]>,
    s: Vec<f64>,
    layers: Option<usize>,
) -> PyResult<(PyCode, Vec<usize>)> {
    let depth = match layers {
        Some(0) => return Err(PyValueError::new_err("layers must be at least 1 (or 'all')")),
        Some(n) => core::Depth::Layers(n),
        None => core::Depth::All,
    };
    // Peeling costs about points x layers; all layers of many points take long.
    let work = points.len() * if matches!(depth, core::Depth::All) { 64 } else { 1 };
    let encoded = if points.len() < GIL_FREE_POINTS && work < INLINE_WORK {
        core::encode(&points, &s, depth)
    } else if work < INLINE_WORK {
        py.detach(|| core::encode(&points, &s, depth))
    } else {
        interruptible(py, move || core::encode(&points, &s, depth))?
    }
    .map_err(to_py)?;
    let code = PyCode { code: AnyCode::Hull(encoded.code), indices: Some(Arc::new(encoded.indices)), weights: None };
    Ok((code, encoded.flat_layers))
}

/// Rotation-minimised Hamming distance, summed over layers (docs/design.md). Layers of
/// unequal length are compared on the best arc; surplus bits count as mismatches.
///
/// >>> hct.distance(hct.Code.from_bits(["0011"]), hct.Code.from_bits(["1001"]))
/// 0
/// >>> hct.distance(hct.Code.from_bits(["0110100"]), hct.Code.from_bits(["01101100"]))
/// 1
///
/// Census codes (polar, panorama, grid) are compared by Hamming distance minimised
/// over one joint cyclic shift of all rows (none for grid codes). Codes of different
/// kinds or parameters raise `hct.IncompatibleCodesError`.
#[pyfunction]
fn distance(py: Python<'_>, a: &PyCode, b: &PyCode) -> PyResult<usize> {
    match (&a.code, &b.code) {
        (AnyCode::Hull(x), AnyCode::Hull(y)) => {
            if x.total_bits() * y.total_bits() < INLINE_WORK {
                Ok(py.detach(|| core::distance(x, y)))
            } else {
                let (x, y) = (x.clone(), y.clone());
                interruptible(py, move || core::distance(&x, &y))
            }
        }
        (AnyCode::Census(x), AnyCode::Census(y)) => py.detach(|| census::distance(x, y)).map_err(to_py),
        (x, y) => Err(mixed(x, y)),
    }
}

/// Per layer: (distance, shift of a, shift of b); `a` read from `shift_a` is compared
/// with `b` read from `shift_b`.
///
/// >>> hct.align(hct.Code.from_bits(["0011"]), hct.Code.from_bits(["1001"]))
/// [(0, 0, 1)]
///
/// For census codes, one entry `(distance, 0, s)`: `a` matches `b` read from column
/// `s`, i.e. the heading changed by `s` sectors (clockwise as seen in the image).
#[pyfunction]
fn align(a: &PyCode, b: &PyCode) -> PyResult<Vec<(usize, usize, usize)>> {
    match (&a.code, &b.code) {
        (AnyCode::Hull(x), AnyCode::Hull(y)) => {
            Ok(core::align(x, y).into_iter().map(|x| (x.distance, x.shift_a, x.shift_b)).collect())
        }
        (AnyCode::Census(x), AnyCode::Census(y)) => census::align(x, y).map(|(d, s)| vec![(d, 0, s)]).map_err(to_py),
        (x, y) => Err(mixed(x, y)),
    }
}

/// `1 - distance / sum of the longer layer lengths`, in [0, 1]; 1 for two empty codes.
///
/// >>> hct.similarity(hct.Code.from_bits(["0000"]), hct.Code.from_bits(["0001"]))
/// 0.75
///
/// For census codes, `1 - distance / bits`.
#[pyfunction]
fn similarity(py: Python<'_>, a: &PyCode, b: &PyCode) -> PyResult<f64> {
    match (&a.code, &b.code) {
        (AnyCode::Hull(x), AnyCode::Hull(y)) => Ok(py.detach(|| core::similarity(x, y))),
        (AnyCode::Census(x), AnyCode::Census(y)) => py.detach(|| census::similarity(x, y)).map_err(to_py),
        (x, y) => Err(mixed(x, y)),
    }
}

/// The distance of a query to a stored code, weighted by the query's weights when it
/// carries them (in fifteenths of a bit), else :func:`hct.distance`.
#[pyfunction]
fn query_distance(py: Python<'_>, query: &PyCode, code: &PyCode) -> PyResult<u64> {
    match (&query.code, &code.code, &query.weights) {
        (AnyCode::Census(x), AnyCode::Census(y), Some(w)) => {
            x.spec().check_same(y.spec()).map_err(to_py)?;
            Ok(w.distance(x.words(), y.words()))
        }
        _ => distance(py, query, code).map(|d| d as u64),
    }
}

/// ``1 - query_distance(query, code) / query.weight_total`` for a weighted query (1.0
/// when it has no weight at all), else :func:`hct.similarity`.
#[pyfunction]
fn query_similarity(py: Python<'_>, query: &PyCode, code: &PyCode) -> PyResult<f64> {
    match &query.weights {
        Some(w) => {
            let d = query_distance(py, query, code)?;
            Ok(if w.total() == 0 { 1.0 } else { 1.0 - d as f64 / w.total() as f64 })
        }
        None => similarity(py, query, code),
    }
}

/// Eq. 6: product over layers of rank / length (0 for a code without layers).
///
/// >>> hct.rank_product(hct.Code.from_bits(["0110", "1"]))
/// 0.5
#[pyfunction]
fn rank_product(code: &PyCode) -> PyResult<f64> {
    Ok(core::rank_product(hull_only("rank_product", code)?))
}

/// Eq. 7 with an absolute value: `sqrt(|phi_cur^2 - phi_prev^2|)`.
///
/// >>> hct.omega(hct.Code.from_bits(["0000"]), hct.Code.from_bits(["1111"]))
/// 1.0
#[pyfunction]
fn omega(prev: &PyCode, cur: &PyCode) -> PyResult<f64> {
    Ok(core::omega(hull_only("omega", prev)?, hull_only("omega", cur)?))
}

/// Eq. 8 after rotation alignment, as an exact integer (docs/design.md).
///
/// >>> hct.psi(hct.Code.from_bits(["0011"]), hct.Code.from_bits(["0111"]))
/// 1
#[pyfunction]
fn psi(py: Python<'_>, a: &PyCode, b: &PyCode) -> PyResult<BigUint> {
    let (a, b) = (hull_only("psi", a)?, hull_only("psi", b)?);
    if a.total_bits() * b.total_bits() < INLINE_WORK / 16 {
        return Ok(py.detach(|| core::psi(a, b)));
    }
    let (a, b) = (a.clone(), b.clone());
    interruptible(py, move || core::psi(&a, &b))
}

/// Eq. 9: `Psi / sum_l (2^len_a + 2^len_b)`, correctly rounded (not bounded by 1).
///
/// >>> hct.phi(hct.Code.from_bits(["0011"]), hct.Code.from_bits(["0111"]))
/// 0.03125
#[pyfunction]
fn phi(py: Python<'_>, a: &PyCode, b: &PyCode) -> PyResult<f64> {
    let (a, b) = (hull_only("phi", a)?, hull_only("phi", b)?);
    Ok(py.detach(|| core::phi(a, b)))
}

/// Eq. 10: `omega(prev, cur) >= eta1 and phi(prev, cur) >= eta2`.
///
/// >>> hct.is_scene_change(hct.Code.from_bits(["0000"]), hct.Code.from_bits(["1111"]))
/// True
#[pyfunction]
#[pyo3(signature = (prev, cur, eta1 = 0.75, eta2 = 0.25))]
fn is_scene_change(py: Python<'_>, prev: &PyCode, cur: &PyCode, eta1: f64, eta2: f64) -> PyResult<bool> {
    let (a, b) = (hull_only("is_scene_change", prev)?, hull_only("is_scene_change", cur)?);
    Ok(py.detach(|| core::is_scene_change(a, b, eta1, eta2)))
}

/// Many codes, searchable by rotation-minimised distance (for a weighted grid query,
/// its weighted distance; see `search`): exact k nearest, ties to the smaller id,
/// multi-threaded, GIL released.
///
/// >>> index = hct.Index([hct.Code.from_bits(["0011"]), hct.Code.from_bits(["0111"])])
/// >>> ids, dists = index.search(hct.Code.from_bits(["1110"]), k=2)
/// >>> ids.tolist(), dists.tolist()
/// ([1, 0], [0, 1])
#[pyclass(frozen, module = "hct", name = "Index")]
struct PyIndex {
    /// Searches share the lock; `add`/`extend` wait for running searches to finish,
    /// so an index can be grown from one thread while others search it.
    inner: Arc<RwLock<Backend>>,
    /// Held by a writer from before it waits for `inner` until it is done, so that new
    /// readers queue behind it (writer preference) while every wait polls, with the
    /// GIL released and Ctrl-C let through.
    gate: Arc<Mutex<()>>,
    /// Length, kind and scan cost, published by writers, so that `len()`, `kind` and
    /// the work estimate never wait for a long search.
    len: AtomicUsize,
    work: AtomicUsize,
    kind: OnceLock<&'static str>,
}

/// The first code added fixes the kind (and, for census codes, the parameters).
enum Backend {
    Empty,
    Hull(core::Index),
    Census(CensusIndex),
}

impl Backend {
    fn len(&self) -> usize {
        match self {
            Backend::Empty => 0,
            Backend::Hull(i) => i.len(),
            Backend::Census(i) => i.len(),
        }
    }

    /// Rough cost of one scan: stored codes times their words.
    fn work(&self) -> usize {
        match self {
            Backend::Empty => 0,
            Backend::Hull(i) => i.work(),
            Backend::Census(i) => i.len() * i.spec().map_or(1, |s| s.words() * s.shifts()),
        }
    }

    fn kind(&self) -> Option<&'static str> {
        match self {
            Backend::Empty => None,
            Backend::Hull(_) => Some("hull"),
            Backend::Census(i) => i.spec().map(|s| s.kind.name()),
        }
    }

    fn push(&mut self, code: &AnyCode) -> core::Result<()> {
        if let Backend::Empty = self {
            *self = match code {
                AnyCode::Hull(_) => Backend::Hull(core::Index::new()),
                AnyCode::Census(_) => Backend::Census(CensusIndex::new()),
            };
        }
        match (self, code) {
            (Backend::Hull(i), AnyCode::Hull(c)) => {
                i.push(c);
                Ok(())
            }
            (Backend::Census(i), AnyCode::Census(c)) => i.push(c),
            (b, c) => Err(core::HctError::Incompatible {
                a: format!("an index of {} codes", b.kind().unwrap_or("no")),
                b: format!("a {} code", c.kind()),
            }),
        }
    }

    fn distances(&self, (q, w): &Query) -> core::Result<Vec<usize>> {
        match (self, q) {
            (Backend::Empty, _) => Ok(Vec::new()),
            (Backend::Census(i), AnyCode::Census(c)) => match w {
                Some(w) => Ok(i.query_distances(c, w)?.into_iter().map(|d| d as usize).collect()),
                None => i.distances(c),
            },
            (Backend::Hull(i), AnyCode::Hull(c)) => {
                let mut d = vec![0; i.len()];
                for h in i.search(c, i.len()) {
                    d[h.id] = h.distance;
                }
                Ok(d)
            }
            (b, c) => Err(self.mismatch(b, c)),
        }
    }

    fn search(&self, (q, w): &Query, k: usize) -> core::Result<Vec<core::Hit>> {
        match (self, q) {
            (Backend::Empty, _) => Ok(Vec::new()),
            (Backend::Hull(i), AnyCode::Hull(c)) => Ok(i.search(c, k)),
            (Backend::Census(i), AnyCode::Census(c)) => match w {
                Some(w) => i.search_weighted(c, w, k),
                None => i.search(c, k),
            },
            (b, c) => Err(self.mismatch(b, c)),
        }
    }

    fn search_batch(&self, queries: &[Query], k: usize) -> core::Result<Vec<Vec<core::Hit>>> {
        if queries.iter().any(|q| q.1.is_some()) {
            // weighted queries: one scan each
            return queries.iter().map(|q| self.search(q, k)).collect();
        }
        let qs: Vec<AnyCode> = queries.iter().map(|q| q.0.clone()).collect();
        match self {
            Backend::Empty => Ok(vec![Vec::new(); qs.len()]),
            Backend::Hull(i) => {
                let hull: core::Result<Vec<core::Code>> = qs
                    .iter()
                    .map(|q| match q {
                        AnyCode::Hull(c) => Ok(c.clone()),
                        c => Err(self.mismatch(self, c)),
                    })
                    .collect();
                Ok(i.search_batch(&hull?, k))
            }
            Backend::Census(i) => {
                let census: core::Result<Vec<CensusCode>> = qs
                    .iter()
                    .map(|q| match q {
                        AnyCode::Census(c) => Ok(c.clone()),
                        c => Err(self.mismatch(self, c)),
                    })
                    .collect();
                i.search_batch(&census?, k)
            }
        }
    }

    fn mismatch(&self, b: &Backend, c: &AnyCode) -> core::HctError {
        core::HctError::Incompatible {
            a: format!("an index of {} codes", b.kind().unwrap_or("no")),
            b: format!("a {} query", c.kind()),
        }
    }

    fn get(&self, id: usize) -> Option<AnyCode> {
        match self {
            Backend::Empty => None,
            Backend::Hull(i) => i.get(id).map(AnyCode::Hull),
            Backend::Census(i) => i.get(id).map(AnyCode::Census),
        }
    }
}

/// `k` of a search: any int >= 0; one beyond int64 asks for every code.
struct Count(usize);

impl<'a, 'py> FromPyObject<'a, 'py> for Count {
    type Error = PyErr;

    fn extract(k: Borrowed<'a, 'py, PyAny>) -> PyResult<Count> {
        match k.extract::<i64>() {
            Ok(v) => usize::try_from(v)
                .map(Count)
                .map_err(|_| PyValueError::new_err(format!("k must be at least 0, got {v}"))),
            Err(e) if e.is_instance_of::<PyOverflowError>(k.py()) => {
                if k.lt(0)? {
                    Err(PyValueError::new_err(format!("k must be at least 0, got {}", &*k)))
                } else {
                    Ok(Count(usize::MAX))
                }
            }
            Err(e) => Err(e),
        }
    }
}

/// Polls `try_lock` until it succeeds, sleeping with the GIL released and checking for
/// signals in between: a lock wait never stalls other Python threads, and Ctrl-C
/// raises `KeyboardInterrupt`.
fn wait_for<G>(py: Python<'_>, mut try_lock: impl FnMut() -> Option<G>) -> PyResult<G> {
    let mut pause = Duration::from_micros(50);
    loop {
        if let Some(g) = try_lock() {
            return Ok(g);
        }
        py.detach(|| std::thread::sleep(pause));
        py.check_signals()?;
        pause = (pause * 2).min(Duration::from_millis(10));
    }
}

/// The lock's guard, poisoned or not (a panic mid-search leaves the codes intact).
fn acquired<G>(r: Result<G, TryLockError<G>>) -> Option<G> {
    match r {
        Ok(g) => Some(g),
        Err(TryLockError::Poisoned(e)) => Some(e.into_inner()),
        Err(TryLockError::WouldBlock) => None,
    }
}

type Hits<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>);
type HitRows<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<i64>>);

impl PyIndex {
    fn with(backend: Backend) -> PyIndex {
        let index = PyIndex {
            inner: Arc::new(RwLock::new(Backend::Empty)),
            gate: Arc::new(Mutex::new(())),
            len: AtomicUsize::new(0),
            work: AtomicUsize::new(0),
            kind: OnceLock::new(),
        };
        index.publish(&backend);
        *index.inner.write().unwrap_or_else(|e| e.into_inner()) = backend;
        index
    }

    fn publish(&self, b: &Backend) {
        self.len.store(b.len(), Ordering::Release);
        self.work.store(b.work(), Ordering::Release);
        if let Some(k) = b.kind() {
            let _ = self.kind.set(k);
        }
    }

    /// A read guard, taken behind any queued writer; the wait polls (see `wait_for`).
    fn read(&self, py: Python<'_>) -> PyResult<std::sync::RwLockReadGuard<'_, Backend>> {
        wait_for(py, || {
            drop(acquired(self.gate.try_lock())?);
            acquired(self.inner.try_read())
        })
    }

    /// Runs `f` on the stored codes, interruptibly when the scan is long.
    fn with_backend<T: Send + 'static>(
        &self,
        py: Python<'_>,
        queries: usize,
        f: impl FnOnce(&Backend) -> core::Result<T> + Send + 'static,
    ) -> PyResult<T> {
        let work = self.work.load(Ordering::Acquire).saturating_mul(queries.max(1));
        if work < INLINE_WORK {
            let g = self.read(py)?;
            return py.detach(|| f(&g)).map_err(to_py);
        }
        // The worker may block on the locks: it holds no GIL, and the caller's wait
        // in `interruptible` lets Ctrl-C through.
        let (inner, gate) = (Arc::clone(&self.inner), Arc::clone(&self.gate));
        let run = move || {
            drop(gate.lock().unwrap_or_else(|e| e.into_inner()));
            f(&inner.read().unwrap_or_else(|e| e.into_inner()))
        };
        interruptible(py, run)?.map_err(to_py)
    }

    /// Appends `codes` (all or nothing) and returns the new length.
    fn add_all(&self, py: Python<'_>, codes: &[AnyCode]) -> PyResult<usize> {
        let _turn = wait_for(py, || acquired(self.gate.try_lock()))?;
        let mut guard = wait_for(py, || acquired(self.inner.try_write()))?;
        let g: &mut Backend = &mut guard;
        py.detach(|| {
            // All or nothing: check every code before storing any.
            let mut probe = Backend::Empty;
            if let Some(first) = g.get(0) {
                probe.push(&first)?;
            }
            for c in codes {
                probe.push(c)?;
            }
            for c in codes {
                g.push(c)?;
            }
            Ok(())
        })
        .map_err(to_py)?;
        self.publish(g);
        Ok(g.len())
    }
}

#[pymethods]
impl PyIndex {
    #[new]
    #[pyo3(signature = (codes = None))]
    fn new(py: Python<'_>, codes: Option<&Bound<'_, PyAny>>) -> PyResult<PyIndex> {
        let index = PyIndex::with(Backend::Empty);
        if let Some(c) = codes {
            index.add_all(py, &codes_of(c)?)?;
        }
        Ok(index)
    }

    /// An index over codes packed back to back in one buffer, the layout of an Arrow
    /// binary column: code `i` is `data[offsets[i]:offsets[i + 1]]` (each the bytes of
    /// `bytes(code)`). No Python object is made per code.
    ///
    /// >>> codes = [hct.Code.from_bits(["0011"]), hct.Code.from_bits(["0111"])]
    /// >>> data = np.frombuffer(b"".join(map(bytes, codes)), np.uint8)
    /// >>> offsets = np.cumsum([0] + [len(bytes(c)) for c in codes])
    /// >>> len(hct.Index.from_packed(data, offsets))
    /// 2
    #[staticmethod]
    fn from_packed(py: Python<'_>, data: PyReadonlyArray1<'_, u8>, offsets: &Bound<'_, PyAny>) -> PyResult<PyIndex> {
        let offsets: Vec<i64> = if let Ok(a) = offsets.extract::<PyReadonlyArray1<'_, i64>>() {
            a.as_array().to_vec()
        } else if let Ok(a) = offsets.extract::<PyReadonlyArray1<'_, i32>>() {
            a.as_array().iter().map(|&o| o as i64).collect()
        } else {
            return Err(PyTypeError::new_err("offsets must be a 1-D int64 or int32 array"));
        };
        let data = data.as_slice().map_err(|_| PyValueError::new_err("data must be a contiguous uint8 array"))?;
        if offsets.is_empty() {
            return Err(PyValueError::new_err("offsets must have one entry more than there are codes"));
        }
        for (i, w) in offsets.windows(2).enumerate() {
            if w[0] < 0 || w[1] < w[0] || w[1] as u64 > data.len() as u64 {
                return Err(PyValueError::new_err(format!(
                    "offsets[{i}:{}] = {}..{} is not a range within the {} bytes of data",
                    i + 2,
                    w[0],
                    w[1],
                    data.len()
                )));
            }
        }
        let backend = py.detach(|| {
            let mut b = Backend::Empty;
            for (i, w) in offsets.windows(2).enumerate() {
                let code = AnyCode::from_bytes(&data[w[0] as usize..w[1] as usize]).map_err(|e| (i, e))?;
                b.push(&code).map_err(|e| (i, e))?;
                if let (0, Backend::Census(ix)) = (i, &mut b) {
                    // Sized once, no spare capacity; but never beyond what the bytes
                    // left can hold, since codes of one spec have one length (a crafted
                    // offsets array of 14 M empty codes once reserved 28 GB).
                    let room = (data.len() - w[1] as usize) / (w[1] - w[0]).max(1) as usize;
                    ix.reserve((offsets.len() - 2).min(room));
                }
            }
            Ok(b)
        });
        let backend = backend.map_err(|(i, e)| to_py_in(&format!("code {i} of the packed buffer: "), e))?;
        Ok(PyIndex::with(backend))
    }

    fn __len__(&self) -> usize {
        self.len.load(Ordering::Acquire)
    }

    /// The kind of the stored codes, or None while the index is empty.
    #[getter]
    fn kind(&self) -> Option<&'static str> {
        self.kind.get().copied()
    }

    /// Append a code; its id is the previous length. Every code of an index has one
    /// kind and parameters (`hct.IncompatibleCodesError` otherwise).
    fn add(&self, py: Python<'_>, code: &PyCode) -> PyResult<usize> {
        Ok(self.add_all(py, std::slice::from_ref(&code.code))? - 1)
    }

    /// Append many codes (all or none).
    fn extend(&self, py: Python<'_>, codes: &Bound<'_, PyAny>) -> PyResult<()> {
        self.add_all(py, &codes_of(codes)?).map(drop)
    }

    fn __getitem__(&self, py: Python<'_>, id: isize) -> PyResult<PyCode> {
        let g = self.read(py)?;
        let n = g.len() as isize;
        let i = if id < 0 { id + n } else { id };
        if i < 0 || i >= n {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!("index {id} out of range for {n} codes")));
        }
        Ok(PyCode::plain(g.get(i as usize).expect("checked range")))
    }

    /// The ids and distances of the k nearest codes, by (distance, id); at most
    /// `len(index)` of them. A weighted query (`query.weighted`: a grid code made
    /// from an image) ranks by its weighted distance, `hct.query_distance`: each
    /// differing bit counts its level 0-15, so the numbers run up to 15 times a plain
    /// bit count; `query.without_weights()` gives plain Hamming distances.
    #[pyo3(signature = (query, k = Count(1)))]
    fn search<'py>(&self, py: Python<'py>, query: &PyCode, k: Count) -> PyResult<Hits<'py>> {
        let k = k.0;
        let q = query.query();
        let hits = self.with_backend(py, 1, move |b| b.search(&q, k))?;
        Ok((
            PyArray1::from_iter(py, hits.iter().map(|h| h.id as i64)),
            PyArray1::from_iter(py, hits.iter().map(|h| h.distance as i64)),
        ))
    }

    /// The distance of `query` to every code, by id: ``search(query, len(index))``
    /// scattered back to id order, without ranking (faster for census codes).
    ///
    /// >>> index = hct.Index([hct.Code.from_bits(["0011"]), hct.Code.from_bits(["0111"])])
    /// >>> index.distances(hct.Code.from_bits(["0111"])).tolist()
    /// [1, 0]
    fn distances<'py>(&self, py: Python<'py>, query: &PyCode) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let q = query.query();
        let d = self.with_backend(py, 1, move |b| b.distances(&q))?;
        Ok(PyArray1::from_iter(py, d.iter().map(|&x| x as i64)))
    }

    /// Arrays (Q, min(k, len)) of ids and distances, one row per query (each ranked
    /// as `search` ranks it: weighted queries by their weighted distance).
    #[pyo3(signature = (queries, k = Count(1)))]
    fn search_batch<'py>(&self, py: Python<'py>, queries: &Bound<'py, PyAny>, k: Count) -> PyResult<HitRows<'py>> {
        let k = k.0;
        let qs = queries_of(queries)?;
        let n = qs.len();
        let (rows, len) = self.with_backend(py, n, move |b| b.search_batch(&qs, k).map(|r| (r, b.len())))?;
        let width = k.min(len);
        let ids: Vec<i64> = rows.iter().flat_map(|r| r.iter().map(|h| h.id as i64)).collect();
        let ds: Vec<i64> = rows.iter().flat_map(|r| r.iter().map(|h| h.distance as i64)).collect();
        Ok((PyArray1::from_vec(py, ids).reshape([n, width])?, PyArray1::from_vec(py, ds).reshape([n, width])?))
    }
}

/// Which pixels of an image of one size make which census cell; build it once per
/// geometry with `polar_layout` or `grid_layout`, then encode many frames.
#[pyclass(frozen, module = "hct._core", name = "CensusLayout")]
struct PyLayout {
    layout: census::Layout,
    rows: u16,
    cols: u16,
}

#[pymethods]
impl PyLayout {
    #[getter]
    fn width(&self) -> usize {
        self.layout.width()
    }

    #[getter]
    fn height(&self) -> usize {
        self.layout.height()
    }

    /// Pixels per cell, shape (rows, cols).
    fn counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u64>>> {
        PyArray1::from_slice(py, self.layout.counts()).reshape([self.rows as usize, self.cols as usize])
    }
}

fn cell_count(name: &str, v: usize) -> PyResult<u16> {
    u16::try_from(v)
        .ok()
        .filter(|&n| (1..=census::spec::MAX_COLS).contains(&n))
        .ok_or_else(|| PyValueError::new_err(format!("{name} must be in 1..={}, got {v}", census::spec::MAX_COLS)))
}

/// Cells of a mirror ring in an image of `width x height`: `sectors` angles x `bands`
/// radii between `inner` and `outer` around `center` (x, y).
#[pyfunction]
#[pyo3(signature = (width, height, center, inner, outer, bands, sectors))]
#[allow(clippy::too_many_arguments)] // one per geometric quantity, as Python passes them
fn polar_layout(
    py: Python<'_>,
    width: usize,
    height: usize,
    center: (f64, f64),
    inner: f64,
    outer: f64,
    bands: usize,
    sectors: usize,
) -> PyResult<PyLayout> {
    let (rows, cols) = (cell_count("bands", bands)?, cell_count("sectors", sectors)?);
    let build = move || census::Layout::polar(width, height, [center.0, center.1], inner, outer, bands, sectors);
    let layout = long_or_inline(py, width.saturating_mul(height), build)?.map_err(to_py)?;
    Ok(PyLayout { layout, rows, cols })
}

/// Cells of the field `(x0, y0, x1, y1)` of an image of `width x height`, split into
/// `cols x rows` cells. `wrap=True`: a 360-degree panorama, the field spans the full
/// width and column `width - 1` is next to column 0 (for the structure statistic's
/// gradients).
#[pyfunction]
#[pyo3(signature = (width, height, field, rows, cols, wrap = false))]
fn grid_layout(
    py: Python<'_>,
    width: usize,
    height: usize,
    field: (usize, usize, usize, usize),
    rows: usize,
    cols: usize,
    wrap: bool,
) -> PyResult<PyLayout> {
    let (r, c) = (cell_count("rows", rows)?, cell_count("cols", cols)?);
    if wrap && (field.0 != 0 || field.2 != width) {
        return Err(PyValueError::new_err(format!(
            "a wrapping (panorama) layout spans the full width 0..{width}, got x {}..{}",
            field.0, field.2
        )));
    }
    let build = move || {
        if wrap {
            census::Layout::panorama(width, height, field.1, field.3, rows, cols)
        } else {
            census::Layout::grid(width, height, [field.0, field.1, field.2, field.3], rows, cols)
        }
    };
    let layout = long_or_inline(py, width.saturating_mul(height), build)?.map_err(to_py)?;
    Ok(PyLayout { layout, rows: r, cols: c })
}

/// `f` with the GIL released: inline when `work` is small, else interruptibly (a
/// 14000 x 14000 ring layout takes seconds; Ctrl-C must not wait for it).
fn long_or_inline<T: Send + 'static>(
    py: Python<'_>,
    work: usize,
    f: impl FnOnce() -> T + Send + 'static,
) -> PyResult<T> {
    if work < INLINE_WORK { Ok(py.detach(f)) } else { interruptible(py, f) }
}

/// Checks census parameters, the bit limit included, before any layout is built.
#[pyfunction]
fn census_check(kind: &str, rows: usize, cols: usize, planes: Vec<(u8, u8)>, stat: &str) -> PyResult<()> {
    spec_of(kind, cell_count("rows", rows)?, cell_count("cols", cols)?, &planes, stat).map(drop)
}

fn stat_of(stat: &str) -> PyResult<census::Stat> {
    census::Stat::from_name(stat).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown cell statistic {stat:?}; choose 'mean', 'mean+rg', 'opponent', 'structure' or 'structure+colour'"
        ))
    })
}

fn spec_of(kind: &str, rows: u16, cols: u16, planes: &[(u8, u8)], stat: &str) -> PyResult<census::Spec> {
    let kind = match kind {
        "polar" => census::Kind::Polar,
        "panorama" => census::Kind::Panorama,
        "grid" => census::Kind::Grid,
        other => return Err(PyValueError::new_err(format!("unknown census kind {other:?}"))),
    };
    let stat = stat_of(stat)?;
    let planes = planes.iter().map(|&(dr, dc)| census::Plane { dr, dc }).collect();
    census::Spec::new(kind, rows, cols, planes, stat).map_err(to_py)
}

/// Mean of every cell, shape (channels * rows, cols) (gray, then red minus green for
/// `stat="mean+rg"` and `"opponent"`, then `2 B - R - G` for `"opponent"`; for
/// `"structure"` gray, gradient magnitude and the two orientation sums; for
/// `"structure+colour"` gray, gradient magnitude, red minus green, `2 B - R - G` and the
/// two orientation sums), of a C-contiguous uint8 or uint16 image (H, W), (H, W, 3) BGR
/// or (H, W, 4) BGRA of the layout's size.
#[pyfunction]
#[pyo3(signature = (layout, image, stat = "mean"))]
fn census_cells<'py>(
    py: Python<'py>,
    layout: &PyLayout,
    image: &Bound<'py, PyUntypedArray>,
    stat: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let stat = stat_of(stat)?;
    let means = with_pixels(py, layout, image, |l, px, ch| px.means(l, ch, l.width(), stat))?;
    PyArray1::from_vec(py, means).reshape([layout.rows as usize * stat.cell_values(), layout.cols as usize])
}

/// Runs `f` on the image's pixels (uint8 or uint16, C-contiguous, of the layout's
/// size) with its channel count, GIL released.
fn with_pixels<T: Send>(
    py: Python<'_>,
    layout: &PyLayout,
    image: &Bound<'_, PyUntypedArray>,
    f: impl Fn(&census::Layout, Pixels<'_>, usize) -> core::Result<T> + Send + Sync,
) -> PyResult<T> {
    let shape = image.shape().to_vec();
    let (h, w, ch) = match shape[..] {
        [h, w] => (h, w, 1),
        [h, w, c] => (h, w, c),
        _ => return Err(PyValueError::new_err(format!("an image must be (H, W) or (H, W, C), got shape {shape:?}"))),
    };
    if (w, h) != (layout.layout.width(), layout.layout.height()) {
        return Err(PyValueError::new_err(format!(
            "image is {w}x{h}, the layout is for {}x{}",
            layout.layout.width(),
            layout.layout.height()
        )));
    }
    let contiguous = || PyValueError::new_err("the image must be C-contiguous");
    if let Ok(a) = image.cast::<numpy::PyArrayDyn<u8>>() {
        let a = a.try_readonly()?;
        let px = a.as_slice().map_err(|_| contiguous())?;
        return py.detach(|| f(&layout.layout, Pixels::U8(px), ch)).map_err(to_py);
    }
    if let Ok(a) = image.cast::<numpy::PyArrayDyn<u16>>() {
        let a = a.try_readonly()?;
        let px = a.as_slice().map_err(|_| contiguous())?;
        return py.detach(|| f(&layout.layout, Pixels::U16(px), ch)).map_err(to_py);
    }
    Err(PyTypeError::new_err(format!("images must be uint8 or uint16, got dtype {}", image.dtype())))
}

enum Pixels<'a> {
    U8(&'a [u8]),
    U16(&'a [u16]),
}

impl Pixels<'_> {
    fn means(&self, l: &census::Layout, ch: usize, w: usize, stat: census::Stat) -> core::Result<Vec<f64>> {
        match self {
            Pixels::U8(p) => l.means(p, ch, w * ch, stat),
            Pixels::U16(p) => l.means(p, ch, w * ch, stat),
        }
    }
}

/// The census code of an image through `layout` (cells -> ordinal bits), GIL released.
/// With `weights`, the code carries its query weights (structured grid codes only).
#[pyfunction]
#[pyo3(signature = (layout, image, kind, planes, stat = "mean", weights = false))]
fn census_encode(
    py: Python<'_>,
    layout: &PyLayout,
    image: &Bound<'_, PyUntypedArray>,
    kind: &str,
    planes: Vec<(u8, u8)>,
    stat: &str,
    weights: bool,
) -> PyResult<PyCode> {
    let spec = spec_of(kind, layout.rows, layout.cols, &planes, stat)?;
    if weights {
        let (code, w) = with_pixels(py, layout, image, |l, px, ch| match px {
            Pixels::U8(p) => CensusCode::from_image_weighted(spec.clone(), l, p, ch, l.width() * ch),
            Pixels::U16(p) => CensusCode::from_image_weighted(spec.clone(), l, p, ch, l.width() * ch),
        })?;
        return Ok(PyCode { code: AnyCode::Census(code), indices: None, weights: Some(Arc::new(w)) });
    }
    let code = with_pixels(py, layout, image, |l, px, ch| match px {
        Pixels::U8(p) => CensusCode::from_image(spec.clone(), l, p, ch, l.width() * ch),
        Pixels::U16(p) => CensusCode::from_image(spec.clone(), l, p, ch, l.width() * ch),
    })?;
    Ok(PyCode::plain(AnyCode::Census(code)))
}

/// The census code of a grid of cell values (channels * rows, cols) that you computed
/// yourself (as `census_cells` gives them).
#[pyfunction]
#[pyo3(signature = (cells, kind, planes, stat = "mean"))]
fn census_from_cells(
    cells: PyReadonlyArray2<'_, f64>,
    kind: &str,
    planes: Vec<(u8, u8)>,
    stat: &str,
) -> PyResult<PyCode> {
    let a = cells.as_array();
    let ch = stat_of(stat)?.cell_values();
    if a.nrows() % ch != 0 {
        return Err(PyValueError::new_err(format!("{stat} cells need a multiple of {ch} rows, got {}", a.nrows())));
    }
    let (rows, cols) = (cell_count("rows", a.nrows() / ch)?, cell_count("cols", a.ncols())?);
    let spec = spec_of(kind, rows, cols, &planes, stat)?;
    let values: Vec<f64> = a.iter().copied().collect();
    CensusCode::from_cells(spec, &values).map(|c| PyCode::plain(AnyCode::Census(c))).map_err(to_py)
}

/// Census code rows from '0'/'1' strings (as `code.bits` gives them).
#[pyfunction]
#[pyo3(signature = (bits, kind, rows, cols, planes, stat = "mean"))]
fn census_from_bits(
    bits: Vec<String>,
    kind: &str,
    rows: usize,
    cols: usize,
    planes: Vec<(u8, u8)>,
    stat: &str,
) -> PyResult<PyCode> {
    let spec = spec_of(kind, cell_count("rows", rows)?, cell_count("cols", cols)?, &planes, stat)?;
    CensusCode::from_strs(spec, &bits).map(|c| PyCode::plain(AnyCode::Census(c))).map_err(to_py)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCode>()?;
    m.add_class::<PyIndex>()?;
    m.add_function(wrap_pyfunction!(census_check, m)?)?;
    m.add_class::<PyLayout>()?;
    m.add_class::<sequence::PySequenceFilter>()?;
    m.add("CodeDecodeError", m.py().get_type::<CodeDecodeError>())?;
    m.add("IncompatibleCodesError", m.py().get_type::<IncompatibleCodesError>())?;
    m.add("MAX_CENSUS_BITS", census::spec::MAX_BITS)?;
    m.add("MAX_LAYER_BITS", core::hull::code::MAX_LAYER_BITS)?;
    m.add_function(wrap_pyfunction!(polar_layout, m)?)?;
    m.add_function(wrap_pyfunction!(grid_layout, m)?)?;
    m.add_function(wrap_pyfunction!(census_cells, m)?)?;
    m.add_function(wrap_pyfunction!(census_encode, m)?)?;
    m.add_function(wrap_pyfunction!(query_distance, m)?)?;
    m.add_function(wrap_pyfunction!(query_similarity, m)?)?;
    m.add_function(wrap_pyfunction!(census_from_cells, m)?)?;
    m.add_function(wrap_pyfunction!(census_from_bits, m)?)?;
    m.add("FLAT_TOLERANCE", core::hull::encode::FLAT_TOLERANCE)?;
    m.add_function(wrap_pyfunction!(encode_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(encode_fast, m)?)?;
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
