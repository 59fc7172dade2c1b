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

/// The layers found: per layer (outermost first), its sites (distinct positions) in
/// clockwise order as seen in the image (y down), starting at the topmost site. Sites
/// are numbered in that order, layer after layer; sites on no layer are not listed.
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
    if points.len() > u32::MAX as usize {
        return Err(HctError::InvalidArgument(format!("{} points: at most 2^32 - 1 are supported", points.len())));
    }
    let mut out = Peeling { positions: Vec::new(), members: Vec::new(), starts: vec![0], layers: Vec::new() };
    match predicate_frame(points) {
        Some(pos) => Peeler::new(&pos, orient).run(depth, points, &mut out),
        None => Peeler::new(points, orient_exact).run(depth, points, &mut out),
    }
    Ok(out)
}

/// (x, y) order as one integer; `+ 0.0` turns -0.0 into 0.0: one position, one site.
#[inline]
fn xy_key(p: [f64; 2]) -> u128 {
    ((order_key(p[0] + 0.0) as u128) << 64) | order_key(p[1] + 0.0) as u128
}

/// The state between layers: the points not yet on a layer.
struct Peeler<'a, O> {
    pos: &'a [[f64; 2]],
    orient: O,
    alive: Vec<u32>,
    /// `alive` is in (x, y) order. It starts in input order: while the filter leaves
    /// few points, sorting those few per layer is cheaper than sorting everything.
    sorted: bool,
    kept: Vec<u32>,
    /// The candidates of this layer with their keys, in (x, y, index) order.
    near: Vec<(u128, u32)>,
    on_layer: Vec<bool>,
}

impl<'a, O: Fn([f64; 2], [f64; 2], [f64; 2]) -> f64 + Copy> Peeler<'a, O> {
    fn new(pos: &'a [[f64; 2]], orient: O) -> Self {
        Peeler {
            pos,
            orient,
            alive: (0..pos.len() as u32).collect(),
            sorted: false,
            kept: Vec::new(),
            near: Vec::new(),
            on_layer: vec![false; pos.len()],
        }
    }

    fn run(mut self, depth: Depth, points: &[[f64; 2]], out: &mut Peeling) {
        // Sites of the candidates: (first, end) in `near`, in (x, y) order.
        let mut sites: Vec<(u32, u32)> = Vec::new();
        while depth.allows(out.layers.len()) && self.alive.len() >= 3 {
            self.candidates();
            sites.clear();
            let near = &self.near;
            let mut j = 0;
            while j < near.len() {
                let mut end = j + 1;
                while end < near.len() && near[end].0 == near[j].0 {
                    end += 1;
                }
                sites.push((j as u32, end as u32));
                j = end;
            }
            let at = |site: &(u32, u32)| self.pos[near[site.0 as usize].1 as usize];
            if is_degenerate(&sites, at, self.orient) {
                break;
            }
            let layer = start_at_top(boundary(&sites, at, self.orient), |i| at(&sites[i]));
            let base = out.positions.len();
            for &i in &layer {
                let (a, b) = sites[i];
                let group = &near[a as usize..b as usize];
                let p = points[group[0].1 as usize];
                out.positions.push([p[0] + 0.0, p[1] + 0.0]);
                for &(_, m) in group {
                    self.on_layer[m as usize] = true;
                    out.members.push(m as usize);
                }
                out.starts.push(out.members.len());
            }
            out.layers.push((base..base + layer.len()).collect());
            let on_layer = &self.on_layer;
            self.alive.retain(|&m| !on_layer[m as usize]);
        }
    }

    /// Fills `near` with the alive points that may be on this layer.
    fn candidates(&mut self) {
        if self.alive.len() >= THROW_AWAY_MIN {
            throw_away(self.pos, &self.alive, &mut self.kept);
        } else {
            self.kept.clone_from(&self.alive);
        }
        if !self.sorted && self.kept.len() * 2 > self.alive.len() {
            let mut all: Vec<(u128, u32)> = self.alive.iter().map(|&m| (xy_key(self.pos[m as usize]), m)).collect();
            all.sort_unstable();
            self.alive = all.into_iter().map(|(_, m)| m).collect();
            self.sorted = true;
            self.kept.clone_from(&self.alive);
        }
        let pos = self.pos;
        self.near.clear();
        self.near.extend(self.kept.iter().map(|&m| (xy_key(pos[m as usize]), m)));
        if !self.sorted {
            self.near.sort_unstable();
        }
    }
}

/// Below this many points the chain alone is cheaper than the filter.
const THROW_AWAY_MIN: usize = 32;

/// Keeps in `near` (in `alive`'s order) the points not strictly inside an axis-aligned
/// box that lies inside the hull of `alive`: those inside are strictly inside the
/// hull, so on no layer boundary. Four compares per point, exact, and no branch to
/// mispredict, instead of the chain's orientation tests.
///
/// The box comes from the points extreme in the four diagonal directions, NE, NW, SW
/// and SE (names for y up). With x1 = max(NW.x, SW.x), x2 = min(NE.x, SE.x),
/// y1 = max(SW.y, SE.y), y2 = min(NE.y, NW.y), the vertical line at any x in [x1, x2]
/// meets segment NW-NE at a height >= y2 and segment SW-SE at a height <= y1, so the
/// box lies in the hull of those four points. This holds for any four points, so
/// rounding in the diagonal sums only makes the box smaller, never wrong.
fn throw_away(pos: &[[f64; 2]], alive: &[u32], near: &mut Vec<u32>) {
    let mut best = [f64::NEG_INFINITY; 4];
    let mut ext = [alive[0]; 4];
    for &m in alive {
        let [x, y] = pos[m as usize];
        let v = [x + y, y - x, -x - y, x - y];
        for d in 0..4 {
            let gt = v[d] > best[d];
            best[d] = if gt { v[d] } else { best[d] };
            ext[d] = if gt { m } else { ext[d] };
        }
    }
    let [ne, nw, sw, se] = ext.map(|m| pos[m as usize]);
    let (x1, x2) = (nw[0].max(sw[0]), ne[0].min(se[0]));
    let (y1, y2) = (sw[1].max(se[1]), ne[1].min(nw[1]));
    near.clear();
    if !(x1 < x2 && y1 < y2) {
        near.extend_from_slice(alive);
        return;
    }
    near.resize(alive.len(), 0);
    let mut n = 0;
    for &m in alive {
        let [x, y] = pos[m as usize];
        near[n] = m;
        n += !(x1 < x && x < x2 && y1 < y && y < y2) as usize;
    }
    near.truncate(n);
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

/// Fewer than 3 sites, or all on one line: no interior, no layer. `sites` is in
/// (x, y) order, so its first and last are two distinct points of the line if any.
fn is_degenerate<S>(
    sites: &[S],
    at: impl Fn(&S) -> [f64; 2],
    orient: impl Fn([f64; 2], [f64; 2], [f64; 2]) -> f64,
) -> bool {
    if sites.len() < 3 {
        return true;
    }
    let (a, b) = (at(&sites[0]), at(&sites[sites.len() - 1]));
    sites.iter().all(|s| orient(a, b, at(s)) == 0.0)
}

/// Every site on the hull boundary (corners and sites on edges), as positions in
/// `sites`, in positive orientation of raw pixel coordinates, i.e. clockwise on screen.
/// `sites` is sorted by (x, y) and not degenerate. Monotone chain that pops only on a
/// strict wrong turn, so collinear boundary sites stay.
fn boundary<S>(
    sites: &[S],
    at: impl Fn(&S) -> [f64; 2],
    orient: impl Fn([f64; 2], [f64; 2], [f64; 2]) -> f64,
) -> Vec<usize> {
    // The chain keeps each site's position beside its id: one load less per test.
    let mut chain: Vec<(usize, [f64; 2])> = Vec::with_capacity(64);
    let push = |chain: &mut Vec<(usize, [f64; 2])>, i: usize, floor: usize| {
        let p = at(&sites[i]);
        while chain.len() >= floor + 2 && orient(chain[chain.len() - 2].1, chain[chain.len() - 1].1, p) < 0.0 {
            chain.pop();
        }
        chain.push((i, p));
    };
    for i in 0..sites.len() {
        push(&mut chain, i, 0);
    }
    chain.pop();
    let floor = chain.len();
    for i in (0..sites.len()).rev() {
        push(&mut chain, i, floor);
    }
    chain.pop();
    chain.into_iter().map(|(i, _)| i).collect()
}

fn start_at_top(mut layer: Vec<usize>, at: impl Fn(usize) -> [f64; 2]) -> Vec<usize> {
    let key = |i: usize| (order_key(at(i)[1]), order_key(at(i)[0]));
    let top = (0..layer.len()).min_by_key(|&j| key(layer[j])).unwrap_or(0);
    layer.rotate_left(top);
    layer
}
