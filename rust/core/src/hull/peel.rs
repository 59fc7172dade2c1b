//! Onion peeling: the convex layers of a point set (Eq. 1-2), exact and
//! independent of input order. Policy in docs/design.md.

use crate::error::{HctError, Result};
use robust::{Coord, orient2d};
use std::borrow::Cow;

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

/// Sites (distinct positions, sorted by (x, y)) and, per layer (outermost first),
/// the site ids in clockwise order as seen in the image (y down), starting at the
/// topmost site.
#[derive(Debug, Clone)]
pub struct Peeling {
    /// Position of each site.
    pub positions: Vec<[f64; 2]>,
    /// Input indices grouped by site; site `s` owns `members[starts[s]..starts[s + 1]]`.
    members: Vec<usize>,
    starts: Vec<usize>,
    pub layers: Vec<Vec<usize>>,
}

impl Peeling {
    /// Input indices of the points at site `s`, ascending.
    pub fn members(&self, s: usize) -> &[usize] {
        &self.members[self.starts[s]..self.starts[s + 1]]
    }

    pub fn num_sites(&self) -> usize {
        self.positions.len()
    }
}

#[inline]
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    orient2d(Coord { x: a[0], y: a[1] }, Coord { x: b[0], y: b[1] }, Coord { x: c[0], y: c[1] })
}

/// An integer whose order is the order of the finite float `v` (-0.0 must not occur).
#[inline]
fn order_key(v: f64) -> u64 {
    let b = v.to_bits();
    if b >> 63 == 1 { !b } else { b | (1 << 63) }
}

/// Peel `depth` layers off `points`.
pub fn peel(points: &[[f64; 2]], depth: Depth) -> Result<Peeling> {
    if let Some(index) = points.iter().position(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return Err(HctError::NonFinitePosition { index });
    }
    // `+ 0.0` turns -0.0 into 0.0: one position must be one site.
    if points.len() > u32::MAX as usize {
        return Err(HctError::InvalidArgument(format!("{} points: at most 2^32 - 1 are supported", points.len())));
    }
    // One u128 key per point (x then y), with the index alongside: integer compares
    // make the sort cheap. Indices within a site are put in ascending order after.
    let mut keyed: Vec<(u128, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| (((order_key(p[0] + 0.0) as u128) << 64) | order_key(p[1] + 0.0) as u128, i as u32))
        .collect();
    keyed.sort_unstable_by_key(|k| k.0);
    let mut positions = Vec::with_capacity(points.len());
    let mut starts = Vec::with_capacity(points.len() + 1);
    let mut members: Vec<usize> = keyed.iter().map(|k| k.1 as usize).collect();
    for j in 0..keyed.len() {
        if j == 0 || keyed[j].0 != keyed[j - 1].0 {
            starts.push(j);
            let p = points[keyed[j].1 as usize];
            positions.push([p[0] + 0.0, p[1] + 0.0]);
        }
    }
    for w in starts.windows(2) {
        if w[1] - w[0] > 1 {
            members[w[0]..w[1]].sort_unstable();
        }
    }
    if let Some(&last) = starts.last() {
        members[last..].sort_unstable();
    }
    starts.push(members.len());

    // Site ids are already in (x, y) order, which the monotone chain needs.
    let layers = match predicate_frame(&positions) {
        Some(pos) => peel_sites(&pos, depth, orient),
        None => peel_sites(&positions, depth, orient_exact),
    };
    Ok(Peeling { positions, members, starts, layers })
}

fn peel_sites<O: Fn([f64; 2], [f64; 2], [f64; 2]) -> f64 + Copy>(
    pos: &[[f64; 2]],
    depth: Depth,
    orient: O,
) -> Vec<Vec<usize>> {
    let mut alive: Vec<usize> = (0..pos.len()).collect();
    let mut on_layer = vec![false; pos.len()];
    let mut layers = Vec::new();
    while depth.allows(layers.len()) && !is_degenerate(pos, &alive, orient) {
        let layer = boundary(pos, &alive, orient);
        for &s in &layer {
            on_layer[s] = true;
        }
        alive.retain(|&s| !on_layer[s]);
        layers.push(start_at_top(pos, layer));
    }
    layers
}

/// Positions scaled by one power of two (exact, orientation-preserving) so that the
/// largest magnitude is near 1, when every nonzero coordinate is then at least 2^-400:
/// in that range the adaptive predicate's products and error terms neither overflow
/// nor underflow, so it is exact. `None` asks for the big-integer predicate.
fn predicate_frame(positions: &[[f64; 2]]) -> Option<Cow<'_, [[f64; 2]]>> {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in positions.iter().flatten().map(|v| v.abs()).filter(|&v| v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi == 0.0 {
        return Some(Cow::Borrowed(positions));
    }
    let exp = exponent(hi);
    if exp - exponent(lo) > 400 {
        return None;
    }
    if (-400..=400).contains(&exp) {
        return Some(Cow::Borrowed(positions));
    }
    // Two steps, so that 2^-exp itself cannot overflow (subnormal inputs).
    let (s1, s2) = (pow2(-exp / 2), pow2(-exp - (-exp / 2)));
    Some(positions.iter().map(|p| [p[0] * s1 * s2, p[1] * s1 * s2]).collect())
}

/// floor(log2(v)) for finite v > 0, subnormals included.
fn exponent(v: f64) -> i32 {
    let (m, e) = decompose(v);
    e + (63 - m.leading_zeros() as i32)
}

fn pow2(e: i32) -> f64 {
    debug_assert!((-1022..=1023).contains(&e));
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// |v| = m * 2^e exactly, with m an integer.
fn decompose(v: f64) -> (u64, i32) {
    let bits = v.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    if biased == 0 { (frac, -1074) } else { (frac | (1u64 << 52), biased - 1075) }
}

/// Exact orientation sign for any finite doubles, with big integers. Slow; used only
/// when coordinates span more than 2^400 (see `predicate_frame`).
fn orient_exact(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    use num_bigint::BigInt;
    let vals = [a[0], a[1], b[0], b[1], c[0], c[1]];
    let floor = vals.iter().filter(|v| **v != 0.0).map(|v| decompose(v.abs()).1).min().unwrap_or(0);
    let int = |v: f64| {
        let (m, e) = decompose(v.abs());
        let x = BigInt::from(m) << (e - floor) as usize;
        if v < 0.0 { -x } else { x }
    };
    let [ax, ay, bx, by, cx, cy] = vals.map(int);
    let det = (&ax - &cx) * (&by - &cy) - (&ay - &cy) * (&bx - &cx);
    match det.sign() {
        num_bigint::Sign::Plus => 1.0,
        num_bigint::Sign::Minus => -1.0,
        num_bigint::Sign::NoSign => 0.0,
    }
}

/// Fewer than 3 sites, or all on one line: no interior, no layer.
fn is_degenerate(pos: &[[f64; 2]], alive: &[usize], orient: impl Fn([f64; 2], [f64; 2], [f64; 2]) -> f64) -> bool {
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
fn boundary(pos: &[[f64; 2]], alive: &[usize], orient: impl Fn([f64; 2], [f64; 2], [f64; 2]) -> f64) -> Vec<usize> {
    // The chain keeps each site's position beside its id: one load less per test.
    let mut chain: Vec<(usize, [f64; 2])> = Vec::with_capacity(64);
    let push = |chain: &mut Vec<(usize, [f64; 2])>, s: usize, floor: usize| {
        let p = pos[s];
        while chain.len() >= floor + 2 && orient(chain[chain.len() - 2].1, chain[chain.len() - 1].1, p) < 0.0 {
            chain.pop();
        }
        chain.push((s, p));
    };
    for &s in alive {
        push(&mut chain, s, 0);
    }
    chain.pop();
    let floor = chain.len();
    for &s in alive.iter().rev() {
        push(&mut chain, s, floor);
    }
    chain.pop();
    chain.into_iter().map(|(s, _)| s).collect()
}

fn start_at_top(pos: &[[f64; 2]], mut layer: Vec<usize>) -> Vec<usize> {
    let key = |s: usize| (order_key(pos[s][1]), order_key(pos[s][0]));
    let top = (0..layer.len()).min_by_key(|&i| key(layer[i])).unwrap_or(0);
    layer.rotate_left(top);
    layer
}
