//! Onion peeling: the convex layers of a point set (Eq. 1-2), exact and
//! independent of input order. Policy in docs/design.md.

use crate::error::{HctError, Result};
use robust::{Coord, orient2d};

/// Keypoints at one exact position.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    pub pos: [f64; 2],
    /// Indices of the input points at this position, ascending.
    pub members: Vec<usize>,
}

/// How many layers to peel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Depth {
    Layers(usize),
    All,
}

impl Depth {
    fn allows(self, n: usize) -> bool {
        match self {
            Depth::Layers(max) => n < max,
            Depth::All => true,
        }
    }
}

/// The sites and, per layer (outermost first), the site ids in clockwise order as
/// seen in the image (y down), starting at the topmost site.
#[derive(Debug, Clone)]
pub struct Peeling {
    pub sites: Vec<Site>,
    pub layers: Vec<Vec<usize>>,
}

#[inline]
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    orient2d(Coord { x: a[0], y: a[1] }, Coord { x: b[0], y: b[1] }, Coord { x: c[0], y: c[1] })
}

/// Merge coincident points into sites, sorted lexicographically by (x, y).
pub fn sites(points: &[[f64; 2]]) -> Result<Vec<Site>> {
    if let Some(index) = points.iter().position(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return Err(HctError::NonFinitePosition { index });
    }
    // `+ 0.0` turns -0.0 into 0.0: the same position must be one site.
    let norm: Vec<[f64; 2]> = points.iter().map(|p| [p[0] + 0.0, p[1] + 0.0]).collect();
    let mut order: Vec<usize> = (0..points.len()).collect();
    // Finite values: partial_cmp is total. Index as last key keeps members ascending.
    order.sort_unstable_by(|&i, &j| {
        norm[i][0]
            .partial_cmp(&norm[j][0])
            .unwrap()
            .then(norm[i][1].partial_cmp(&norm[j][1]).unwrap())
            .then(i.cmp(&j))
    });
    let mut out: Vec<Site> = Vec::new();
    for i in order {
        match out.last_mut() {
            Some(site) if site.pos == norm[i] => site.members.push(i),
            _ => out.push(Site { pos: norm[i], members: vec![i] }),
        }
    }
    Ok(out)
}

/// Peel `depth` layers off `points`.
pub fn peel(points: &[[f64; 2]], depth: Depth) -> Result<Peeling> {
    let sites = sites(points)?;
    let pos = predicate_frame(&sites);
    let mut alive: Vec<usize> = (0..sites.len()).collect();
    let mut layers = Vec::new();
    while depth.allows(layers.len()) && !is_degenerate(&pos, &alive) {
        let layer = boundary(&pos, &alive);
        let mut on_layer = vec![false; pos.len()];
        for &s in &layer {
            on_layer[s] = true;
        }
        alive.retain(|&s| !on_layer[s]);
        layers.push(start_at_top(&pos, layer));
    }
    Ok(Peeling { sites, layers })
}

/// Site positions scaled by a power of two (exact, orientation-preserving) so that
/// products inside the predicates neither overflow nor underflow for coordinates
/// within 2^+-500 of the largest one.
fn predicate_frame(sites: &[Site]) -> Vec<[f64; 2]> {
    let max = sites.iter().flat_map(|s| s.pos).fold(0.0f64, |m, v| m.max(v.abs()));
    let exp = if max > 0.0 { max.log2().floor() as i32 } else { 0 };
    let scale = if exp.abs() > 500 { 2f64.powi(-exp) } else { 1.0 };
    sites.iter().map(|s| [s.pos[0] * scale, s.pos[1] * scale]).collect()
}

/// Fewer than 3 sites, or all on one line: no interior, no layer.
fn is_degenerate(pos: &[[f64; 2]], alive: &[usize]) -> bool {
    if alive.len() < 3 {
        return true;
    }
    let (a, b) = (pos[alive[0]], pos[alive[alive.len() - 1]]);
    alive.iter().all(|&s| orient(a, b, pos[s]) == 0.0)
}

/// Every site on the hull boundary (corners and sites on edges), in positive
/// orientation of raw pixel coordinates, i.e. clockwise on screen. `alive` is sorted
/// by (x, y) and not degenerate. Monotone chain that pops only on a strict wrong turn,
/// so collinear boundary sites stay.
fn boundary(pos: &[[f64; 2]], alive: &[usize]) -> Vec<usize> {
    let mut chain: Vec<usize> = Vec::with_capacity(alive.len() / 2 + 2);
    let half = |iter: &mut dyn Iterator<Item = usize>, chain: &mut Vec<usize>, floor: usize| {
        for s in iter {
            while chain.len() >= floor + 2
                && orient(pos[chain[chain.len() - 2]], pos[chain[chain.len() - 1]], pos[s]) < 0.0
            {
                chain.pop();
            }
            chain.push(s);
        }
    };
    half(&mut alive.iter().copied(), &mut chain, 0);
    chain.pop();
    let floor = chain.len();
    half(&mut alive.iter().rev().copied(), &mut chain, floor);
    chain.pop();
    chain
}

fn start_at_top(pos: &[[f64; 2]], mut layer: Vec<usize>) -> Vec<usize> {
    let top = (0..layer.len())
        .min_by(|&i, &j| {
            let (a, b) = (pos[layer[i]], pos[layer[j]]);
            a[1].partial_cmp(&b[1]).unwrap().then(a[0].partial_cmp(&b[0]).unwrap())
        })
        .unwrap_or(0);
    layer.rotate_left(top);
    layer
}
