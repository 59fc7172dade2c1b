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
    // Room for a few layers of a typical frame up front: growing by doubling is
    // most of the cost of a small input.
    let room = points.len().min(256);
    let mut starts = Vec::with_capacity(room + 1);
    starts.push(0);
    let mut out = Peeling {
        positions: Vec::with_capacity(room),
        members: Vec::with_capacity(room),
        starts,
        layers: Vec::with_capacity(4),
    };
    match predicate_frame(points) {
        Some(pos) => Peeler::new(&pos, orient).run(depth, points, &mut out),
        None => Peeler::new(points, orient_exact).run(depth, points, &mut out),
    }
    Ok(out)
}

/// Sorts point ids by (x, y, id). Sorting on x alone is cheaper; equal x are rare.
/// `+ 0.0` turns -0.0 into 0.0: one position, one site.
fn sort_xy(pos: &[[f64; 2]], ids: &mut [u32], scratch: &mut Vec<(u64, u32)>) {
    scratch.clear();
    scratch.extend(ids.iter().map(|&m| (order_key(pos[m as usize][0] + 0.0), m)));
    scratch.sort_unstable_by_key(|&(x, _)| x); // equal x are put in (y, id) order below
    let mut j = 0;
    while j < scratch.len() {
        let mut end = j + 1;
        while end < scratch.len() && scratch[end].0 == scratch[j].0 {
            end += 1;
        }
        if end - j > 1 {
            scratch[j..end].sort_unstable_by_key(|&(_, m)| (order_key(pos[m as usize][1] + 0.0), m));
        }
        j = end;
    }
    for (id, &(_, m)) in ids.iter_mut().zip(scratch.iter()) {
        *id = m;
    }
}

/// The state between layers: the points not yet on a layer, in two parts.
struct Peeler<'a, O> {
    pos: &'a [[f64; 2]],
    orient: O,
    /// Points inside the last box (so on no layer yet), in input order.
    inner: Vec<u32>,
    /// Every other point not on a layer: the candidates, in (x, y, id) order. A point
    /// enters once, when a box first leaves it out, so it is sorted once; a layer
    /// removes its points and keeps the order.
    near: Vec<u32>,
    fresh: Vec<u32>,
    merged: Vec<u32>,
    scratch: Vec<(u64, u32)>,
    on_layer: Vec<bool>,
    /// Four alive points far out in the diagonal directions, for the next box.
    corners: Option<[u32; 4]>,
}

impl<'a, O: Fn([f64; 2], [f64; 2], [f64; 2]) -> f64 + Copy> Peeler<'a, O> {
    fn new(pos: &'a [[f64; 2]], orient: O) -> Self {
        Peeler {
            pos,
            orient,
            inner: (0..pos.len() as u32).collect(),
            near: Vec::with_capacity(pos.len()),
            fresh: Vec::with_capacity(pos.len()),
            merged: Vec::new(),
            scratch: Vec::with_capacity(pos.len()),
            on_layer: vec![false; pos.len()],
            corners: None,
        }
    }

    fn alive(&self) -> usize {
        self.inner.len() + self.near.len()
    }

    fn run(mut self, depth: Depth, points: &[[f64; 2]], out: &mut Peeling) {
        // Sites of the candidates: (position, first, end) in `near`, in (x, y) order;
        // the position beside them saves the chain two dependent loads per test.
        let mut sites: Vec<([f64; 2], u32, u32)> = Vec::with_capacity(self.pos.len());
        while depth.allows(out.layers.len()) {
            self.candidates();
            if self.alive() < 3 {
                break;
            }
            sites.clear();
            let near = &self.near;
            let mut j = 0;
            while j < near.len() {
                let p = self.pos[near[j] as usize];
                let mut end = j + 1;
                while end < near.len() && self.pos[near[end] as usize] == p {
                    end += 1;
                }
                sites.push((p, j as u32, end as u32));
                j = end;
            }
            let at = |site: &([f64; 2], u32, u32)| site.0;
            if is_degenerate(&sites, at, self.orient) {
                break;
            }
            let layer = start_at_top(boundary(&sites, at, self.orient), |i| at(&sites[i]));
            let base = out.positions.len();
            for &i in &layer {
                let (_, a, b) = sites[i];
                let group = &near[a as usize..b as usize];
                let p = points[group[0] as usize];
                out.positions.push([p[0] + 0.0, p[1] + 0.0]);
                for &m in group {
                    self.on_layer[m as usize] = true;
                    out.members.push(m as usize);
                }
                out.starts.push(out.members.len());
            }
            out.layers.push((base..base + layer.len()).collect());
            let on_layer = &self.on_layer;
            self.near.retain(|&m| !on_layer[m as usize]);
            // The next layer's outermost points are among the candidates left over.
            self.corners = if self.alive() >= THROW_AWAY_MIN {
                diagonal_extremes(self.pos, self.near.iter().copied())
            } else {
                None
            };
        }
    }

    /// Moves the inner points that the next box leaves out (all of them when there
    /// is no box) into `near`.
    fn candidates(&mut self) {
        let pos = self.pos;
        let bx = if self.inner.is_empty() || self.alive() < THROW_AWAY_MIN {
            None
        } else {
            let corners = self.corners.or_else(|| diagonal_extremes(pos, self.inner.iter().chain(&self.near).copied()));
            corners.and_then(|c| inner_box(c.map(|m| pos[m as usize])))
        };
        self.fresh.clear();
        match bx {
            None => self.fresh.append(&mut self.inner),
            Some((x1, x2, y1, y2)) => {
                // One branch-free pass: keep the points inside, move the rest out.
                self.fresh.resize(self.inner.len(), 0);
                let (mut w, mut k) = (0, 0);
                for r in 0..self.inner.len() {
                    let m = self.inner[r];
                    let [x, y] = pos[m as usize];
                    let inside = (x1 < x) & (x < x2) & (y1 < y) & (y < y2);
                    self.inner[w] = m;
                    self.fresh[k] = m;
                    w += inside as usize;
                    k += !inside as usize;
                }
                self.inner.truncate(w);
                self.fresh.truncate(k);
            }
        }
        if self.fresh.is_empty() {
            return;
        }
        sort_xy(pos, &mut self.fresh, &mut self.scratch);
        if self.near.is_empty() {
            std::mem::swap(&mut self.near, &mut self.fresh);
            return;
        }
        let key = |m: u32| {
            let [x, y] = pos[m as usize];
            (order_key(x + 0.0), order_key(y + 0.0), m)
        };
        self.merged.clear();
        self.merged.reserve(self.near.len() + self.fresh.len());
        let (mut i, mut j) = (0, 0);
        while i < self.near.len() && j < self.fresh.len() {
            if key(self.near[i]) < key(self.fresh[j]) {
                self.merged.push(self.near[i]);
                i += 1;
            } else {
                self.merged.push(self.fresh[j]);
                j += 1;
            }
        }
        self.merged.extend_from_slice(&self.near[i..]);
        self.merged.extend_from_slice(&self.fresh[j..]);
        std::mem::swap(&mut self.near, &mut self.merged);
    }
}

/// Below this many points the chain alone is cheaper than the filter.
const THROW_AWAY_MIN: usize = 64;

/// The points of `points` with the largest x + y, y - x, -x - y and x - y (NE, NW, SW
/// and SE for y up), or None when there are none.
fn diagonal_extremes(pos: &[[f64; 2]], points: impl Iterator<Item = u32>) -> Option<[u32; 4]> {
    let mut best = [f64::NEG_INFINITY; 4];
    let mut ext: Option<[u32; 4]> = None;
    for m in points {
        let [x, y] = pos[m as usize];
        let v = [x + y, y - x, -x - y, x - y];
        let e = ext.get_or_insert([m; 4]);
        for d in 0..4 {
            let gt = v[d] > best[d];
            best[d] = if gt { v[d] } else { best[d] };
            e[d] = if gt { m } else { e[d] };
        }
    }
    ext
}

/// An open axis-aligned box (x1, x2, y1, y2) inside the hull of the four points NE,
/// NW, SW, SE, or None when it is empty. Points strictly inside it are strictly inside
/// the hull of the alive points, so on no layer boundary: four exact compares per
/// point throw them away before the chain's orientation tests.
///
/// With x1 = max(NW.x, SW.x), x2 = min(NE.x, SE.x), y1 = max(SW.y, SE.y),
/// y2 = min(NE.y, NW.y), the vertical line at any x in [x1, x2] meets segment NW-NE at
/// a height >= y2 and segment SW-SE at a height <= y1. That holds for any four points:
/// points that are not quite extreme (rounded sums, or the last layer's leftovers)
/// only make the box smaller, never wrong.
fn inner_box([ne, nw, sw, se]: [[f64; 2]; 4]) -> Option<(f64, f64, f64, f64)> {
    let (x1, x2) = (nw[0].max(sw[0]), ne[0].min(se[0]));
    let (y1, y2) = (sw[1].max(se[1]), ne[1].min(nw[1]));
    (x1 < x2 && y1 < y2).then_some((x1, x2, y1, y2))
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
    // A site strictly left of the line from the first site to the last is never on the
    // first (right-hand) chain, nor one strictly right of it on the second: each pass
    // gets only its side. A site on the line is on the boundary only when one side is
    // empty, so it goes to both passes; the non-empty side's pass drops it.
    let n = sites.len();
    let (a, b) = (at(&sites[0]), at(&sites[n - 1]));
    let mut left = Vec::with_capacity(n);
    push(&mut chain, 0, 0);
    for i in 1..n - 1 {
        let side = orient(a, b, at(&sites[i]));
        if side >= 0.0 {
            left.push(i);
        }
        if side <= 0.0 {
            push(&mut chain, i, 0);
        }
    }
    push(&mut chain, n - 1, 0);
    // The second pass may pop back to, but not past, the last site.
    let floor = chain.len() - 1;
    for &i in left.iter().rev() {
        push(&mut chain, i, floor);
    }
    push(&mut chain, 0, floor);
    chain.pop();
    chain.into_iter().map(|(i, _)| i).collect()
}

fn start_at_top(mut layer: Vec<usize>, at: impl Fn(usize) -> [f64; 2]) -> Vec<usize> {
    let key = |i: usize| (order_key(at(i)[1]), order_key(at(i)[0]));
    let top = (0..layer.len()).min_by_key(|&j| key(layer[j])).unwrap_or(0);
    layer.rotate_left(top);
    layer
}
