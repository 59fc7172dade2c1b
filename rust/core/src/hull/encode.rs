//! From keypoints to a code: peel, then one bit per site (Eq. 3-4).

use crate::hull::code::{Code, Layer};
use crate::error::{HctError, Result};
use crate::hull::peel::{Depth, peel};

/// Relative spread below which a layer's strengths count as all equal.
pub const FLAT_TOLERANCE: f64 = 1e-6;

#[derive(Debug, Clone)]
pub struct Encoded {
    pub code: Code,
    /// Per layer, the input index of each site's strongest keypoint, in code order.
    pub indices: Vec<Vec<usize>>,
    /// Layers (0-based) with at least 3 sites whose strengths are (nearly) all equal,
    /// so their bits carry no information.
    pub flat_layers: Vec<usize>,
}

/// Encode keypoints at `points` with strengths `strengths`.
pub fn encode(points: &[[f64; 2]], strengths: &[f64], depth: Depth) -> Result<Encoded> {
    if strengths.len() != points.len() {
        return Err(HctError::LengthMismatch { what: "strengths", expected: points.len(), got: strengths.len() });
    }
    if let Some(index) = strengths.iter().position(|s| s.is_nan()) {
        return Err(HctError::NanStrength { index });
    }
    let peeling = peel(points, depth)?;
    // Strongest member represents a site; ties go to the lowest index (members ascend).
    let rep: Vec<usize> = (0..peeling.num_sites())
        .map(|s| {
            peeling
                .members(s)
                .iter()
                .copied()
                .reduce(|best, i| if strengths[i] > strengths[best] { i } else { best })
                .expect("a site has at least one member")
        })
        .collect();
    let mut layers = Vec::with_capacity(peeling.layers.len());
    let mut indices = Vec::with_capacity(peeling.layers.len());
    let mut flat_layers = Vec::new();
    for (l, layer) in peeling.layers.iter().enumerate() {
        let idx: Vec<usize> = layer.iter().map(|&s| rep[s]).collect();
        let s: Vec<f64> = idx.iter().map(|&i| strengths[i]).collect();
        layers.push(Layer::from_bools(&census_bits(&s)));
        if is_flat(&s) {
            flat_layers.push(l);
        }
        indices.push(idx);
    }
    Ok(Encoded { code: Code::new(layers)?, indices, flat_layers })
}

/// Eq. 3, cyclic: 0 where a strength is below its predecessor's, else 1.
// "Not below" is Eq. 3's wording; it stays 1 on ties.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn census_bits(s: &[f64]) -> Vec<bool> {
    let k = s.len();
    (0..k).map(|p| !(s[p] < s[(p + k - 1) % k])).collect()
}

fn is_flat(s: &[f64]) -> bool {
    if s.len() < 3 {
        return false;
    }
    let (lo, hi) = s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let scale = lo.abs().max(hi.abs());
    hi - lo <= FLAT_TOLERANCE * scale
}
