//! The `Stat::Structure` cell sums in one pass over blocks of rows: gray rows in
//! integers, derivatives in integers, the per-pixel f64 terms compiled for the running
//! CPU with the rows of a block side by side in a vector, and the run sums in the same
//! loop. Every f64 is the same operation on the same values, and every cell's f64 sum
//! is taken in the same pixel order, as the first implementation
//! (`rust/core/tests/reference/layout_v1.rs`), so the codes are bit-identical to it
//! (`tests/census_same.rs`).

use super::{GRAY_BGR, GRAY_ONE, Layout, Pixel, Run, StructureSums};
use crate::error::Result;
use std::ops::Range;

/// Covered pixels per band below which a band is not worth a thread (docs/design.md,
/// "Encode speed, third pass").
const MIN_BAND_PIXELS: u64 = 1 << 16;

impl Layout {
    /// The sums of `Stat::Structure` of every cell. Gray per pixel is exact (integer
    /// weights); `gx` is `I[y][x+1] - I[y][x-1]` (columns wrap for a panorama layout,
    /// else one-sided `2 (I[y][1] - I[y][0])` at the image's first and last columns),
    /// `gy` likewise over rows, using the image rows above and below the field where
    /// they exist and one-sided at the image's top and bottom rows. The derivatives
    /// are exact integers; the magnitude and orientation terms are f64, computed
    /// per pixel by the same operations wherever that pixel lands, and summed per
    /// cell in pixel order, so a roll by whole sectors gives bit-identical cell sums.
    pub fn structure<P: Pixel>(&self, pixels: &[P], channels: usize, stride: usize) -> Result<StructureSums> {
        Ok(self.structure_pass(pixels, channels, stride, false, false, None)?.0)
    }

    /// `structure`, and in the same pass the colour cell sums of `Stat::StructureColour`:
    /// red minus green, then `2 B - R - G` (as `sums(.., Stat::Opponent)` gives them
    /// after gray; 0 for a gray image).
    pub fn structure_colour<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
    ) -> Result<(StructureSums, Vec<i64>)> {
        self.structure_pass(pixels, channels, stride, true, false, None)
    }

    /// `structure_colour` with the gradient terms (`grad`, `orient`) of the gray image
    /// smoothed by the 3 x 3 binomial filter `[1 2 1] x [1 2 1]` (borders replicated;
    /// 16 times the normalised filter, an exact sum, so the gradient sums are 16 times
    /// those of the smoothed image); gray and colour sums of the
    /// raw image (`Stat::TwoScale`). Not for wrapping layouts: the smoothing does not
    /// wrap.
    pub fn structure_colour_smoothed<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
    ) -> Result<(StructureSums, Vec<i64>)> {
        self.structure_pass(pixels, channels, stride, true, true, None)
    }

    /// `structure_colour` (or with `smooth`, `structure_colour_smoothed`) summed in at most `bands` bands of image rows on rayon's
    /// threads (1: in this thread); the same bits for any `bands`. For tests and benches:
    /// `structure` and `structure_colour` choose the bands themselves.
    pub fn structure_colour_in_bands<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
        smooth: bool,
        bands: usize,
    ) -> Result<(StructureSums, Vec<i64>)> {
        self.structure_pass(pixels, channels, stride, true, smooth, Some(bands))
    }

    /// The checked pass; `bands: None` takes as many bands as threads, each of at
    /// least `MIN_BAND_PIXELS` covered pixels.
    fn structure_pass<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
        colour: bool,
        smooth: bool,
        bands: Option<usize>,
    ) -> Result<(StructureSums, Vec<i64>)> {
        self.check_pixels(pixels, channels, stride)?;
        let bands = bands.unwrap_or_else(|| {
            let covered: u64 = self.counts.iter().sum();
            rayon::current_num_threads().min((covered / MIN_BAND_PIXELS) as usize)
        });
        Ok(self.banded(pixels, channels, stride, colour, smooth, bands))
    }

    /// The pass in bands of rows that own disjoint cells (split at `cuts`), on
    /// rayon's threads. Every cell's f64 sum is then taken by one band in the serial
    /// order; the other bands leave it at +0.0, and `x + 0.0 == x` for every sum
    /// (a sum that starts at +0.0 is never -0.0), so adding the bands is exact.
    fn banded<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
        colour: bool,
        smooth: bool,
        bands: usize,
    ) -> (StructureSums, Vec<i64>) {
        let edges = self.band_edges(bands);
        let band = |k: usize| self.dispatch(pixels, channels, stride, colour, smooth, edges[k]..edges[k + 1]);
        if edges.len() == 2 {
            return band(0);
        }
        use rayon::prelude::*;
        let parts: Vec<_> = (0..edges.len() - 1).into_par_iter().map(band).collect();
        let mut parts = parts.into_iter();
        let (mut out, mut col) = parts.next().expect("one band at least");
        for (s, c) in parts {
            out.gray.iter_mut().zip(&s.gray).for_each(|(a, b)| *a += b);
            out.grad.iter_mut().zip(&s.grad).for_each(|(a, b)| *a += b);
            out.orient.iter_mut().zip(&s.orient).for_each(|(a, b)| *a += b);
            col.iter_mut().zip(&c).for_each(|(a, b)| *a += b);
        }
        (out, col)
    }

    /// Row edges `0 = e0 < e1 < .. = height` of up to `bands` bands, at the cuts
    /// nearest to equal shares of the covered pixels.
    fn band_edges(&self, bands: usize) -> Vec<usize> {
        let total: u64 = self.counts.iter().sum();
        let mut edges = vec![0];
        for k in 1..bands.max(1) as u64 {
            let want = total * k / bands as u64;
            let near = self.cuts.iter().min_by_key(|c| c.above.abs_diff(want));
            if let Some(c) = near
                && c.row as usize > *edges.last().expect("starts with 0")
            {
                edges.push(c.row as usize);
            }
        }
        edges.push(self.height);
        edges
    }

    fn dispatch<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
        colour: bool,
        smooth: bool,
        rows: Range<usize>,
    ) -> (StructureSums, Vec<i64>) {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx2() {
            // SAFETY: the CPU supports AVX2.
            return unsafe { self.pass_avx2(pixels, channels, stride, colour, smooth, rows) };
        }
        self.pass(pixels, channels, stride, colour, smooth, rows)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn pass_avx2<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
        colour: bool,
        smooth: bool,
        rows: Range<usize>,
    ) -> (StructureSums, Vec<i64>) {
        self.pass(pixels, channels, stride, colour, smooth, rows)
    }

    /// The pass over checked pixels, in blocks of up to `LANES` consecutive rows with
    /// the same runs (a grid's cell row): per block the derivatives, then per run the
    /// f64 terms of the block's rows side by side (lane k is row `y + k`, so each
    /// row's run is still summed from 0 in pixel order), added to the cells row by row
    /// in the serial order; the exact integer sums (gray, colour) per column over the
    /// block's rows, then per run.
    #[inline(always)]
    fn pass<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
        colour: bool,
        smooth: bool,
        band: Range<usize>,
    ) -> (StructureSums, Vec<i64>) {
        let (w, h) = (self.width, self.height);
        let n = self.rows * self.cols;
        let (want_colour, colour) = (colour, colour && channels > 1);
        let mut out = StructureSums { gray: vec![0; n], grad: vec![0.0; n], orient: vec![0.0; 2 * n] };
        // Gray below 2^30 (16-bit pixels times 2^14), so gray, its differences and
        // twice them fit i32 exactly; their f64 values are those of the f64 first version.
        // Rows 4 KiB apart (a width of 1024) would share L1 sets, and the run sums read
        // eight rows at one column: rows are padded by a cache line.
        let ws = w.next_multiple_of(16) + 16;
        let c3 = if colour { SLOTS * ws } else { 0 };
        let buf = vec![0; SLOTS * ws];
        let mut rows = GrayRows { w, ws, have: [usize::MAX; SLOTS], buf, rg: vec![0; c3], by: vec![0; c3] };
        // 8-bit pixels: the smoothed gray (16 times the filtered value, an exact sum)
        // and its derivatives fit i32, the raw pass's path; 16-bit ones take f64 (exact too)
        let wide = smooth && std::mem::size_of::<P>() > 1;
        let mut smoothed = SmoothRows::new(w, ws, smooth, wide);
        let (mut gx, mut gy) = (vec![0i32; LANES * ws], vec![0i32; LANES * ws]);
        let fl = if wide { LANES * ws } else { 0 };
        let (mut gxf, mut gyf) = (vec![0f64; fl], vec![0f64; fl]);
        // column sums over a block's rows: gray (>= 0) below 2^32, colour below 2^19
        let (mut cg, mut crg, mut cby) = (vec![0u32; w], vec![0i32; w], vec![0i32; w]);
        let mut sums: Vec<RunSums> = Vec::new();
        let mut col_sums = vec![0i64; if colour { 2 * n } else { 0 }];
        let mut y = band.start;
        while y < band.end {
            let runs = self.row_runs(y);
            let more = (y + 1..band.end.min(y + LANES)).take_while(|&r| same_runs(runs, self.row_runs(r))).count();
            let used = 1 + more;
            if runs.is_empty() {
                y += used;
                continue;
            }
            for k in 0..used {
                let (lo, hi, f) = neighbours(h, y + k);
                for r in [lo, y + k, hi] {
                    rows.load(r, pixels, channels, stride);
                }
                if smooth {
                    // smoothed rows need the raw rows one further out: a block of LANES
                    // rows reaches LANES + 4 = SLOTS raw rows, each in its own slot
                    for r in [lo, y + k, hi] {
                        smoothed.load(r, h, &mut rows, pixels, channels, stride);
                    }
                    rows.load(y + k, pixels, channels, stride);
                }
                if wide {
                    let (gxk, gyk) = (&mut gxf[k * ws..][..w], &mut gyf[k * ws..][..w]);
                    let (mid, above, below) = (smoothed.wide(y + k), smoothed.wide(lo), smoothed.wide(hi));
                    row_dx(mid, self.wrap_x, gxk);
                    for ((o, &p), &q) in gyk.iter_mut().zip(below).zip(above) {
                        *o = f as f64 * (p - q);
                    }
                } else {
                    let (mid, above, below) = if smooth {
                        (smoothed.narrow(y + k), smoothed.narrow(lo), smoothed.narrow(hi))
                    } else {
                        (rows.get(y + k), rows.get(lo), rows.get(hi))
                    };
                    row_dx(mid, self.wrap_x, &mut gx[k * ws..][..w]);
                    let dy = gy[k * ws..][..w].iter_mut();
                    for ((o, &p), &q) in dy.zip(below).zip(above) {
                        *o = f * (p - q);
                    }
                }
            }
            // only the covered columns; lanes past the block's rows repeat its last row
            // and are not added; the exact sums over the block's rows per column
            let xa = runs.iter().map(|r| r.x0).min().unwrap_or(0) as usize;
            let xb = runs.iter().map(|r| r.x1).max().unwrap_or(0) as usize;
            let lane = |k: usize| k.min(used - 1);
            let dx: [&[i32]; LANES] = std::array::from_fn(|k| &gx[lane(k) * ws..][..w]);
            let dy: [&[i32]; LANES] = std::array::from_fn(|k| &gy[lane(k) * ws..][..w]);
            let (fs, fw) = if wide { (ws, w) } else { (0, 0) };
            let dxf: [&[f64]; LANES] = std::array::from_fn(|k| &gxf[lane(k) * fs..][..fw]);
            let dyf: [&[f64]; LANES] = std::array::from_fn(|k| &gyf[lane(k) * fs..][..fw]);
            let (cg, crg, cby) = (&mut cg[xa..xb], &mut crg[xa..xb], &mut cby[xa..xb]);
            for k in 0..used {
                let first = k == 0;
                for (s, &v) in cg.iter_mut().zip(&rows.get(y + k)[xa..xb]) {
                    *s = if first { v as u32 } else { *s + v as u32 };
                }
                if colour {
                    let (rg, by) = rows.colour(y + k);
                    for ((s, t), (&a, &b)) in crg.iter_mut().zip(cby.iter_mut()).zip(rg[xa..xb].iter().zip(&by[xa..xb]))
                    {
                        (*s, *t) = if first { (a, b) } else { (*s + a, *t + b) };
                    }
                }
            }
            // a loop, not `extend`: a closure would be compiled without AVX2
            sums.clear();
            for r in runs {
                let span = r.x0 as usize - xa..r.x1 as usize - xa;
                let xs = r.x0 as usize..r.x1 as usize;
                let f = if wide { sum_run(&dxf, &dyf, xs) } else { sum_run(&dx, &dy, xs) };
                let int = [
                    cg[span.clone()].iter().map(|&v| v as i64).sum(),
                    crg[span.clone()].iter().map(|&v| v as i64).sum(),
                    cby[span].iter().map(|&v| v as i64).sum(),
                ];
                sums.push(RunSums { f, int });
            }
            for k in 0..used {
                for (run, s) in runs.iter().zip(&sums) {
                    let c = run.cell as usize;
                    out.grad[c] += s.f[0][k];
                    out.orient[c] += s.f[1][k];
                    out.orient[n + c] += s.f[2][k];
                }
            }
            for (run, s) in runs.iter().zip(&sums) {
                let c = run.cell as usize;
                let [g, rg, by] = s.int;
                out.gray[c] += g;
                if colour {
                    col_sums[c] += rg;
                    col_sums[n + c] += by;
                }
            }
            y += used;
        }
        if want_colour && !colour {
            col_sums = vec![0; 2 * n]; // a gray image has no colour
        }
        (out, col_sums)
    }

    fn row_runs(&self, y: usize) -> &[Run] {
        &self.runs[self.row_start[y] as usize..self.row_start[y + 1] as usize]
    }
}

/// Image rows per block of the pass: four f64 lanes fill an AVX2 vector.
const LANES: usize = 4;
/// Gray rows kept: a block's rows and the rows above and below it fall in different
/// slots (`y % SLOTS`).
const SLOTS: usize = 8;

/// The rows `gy` is taken from for row `y` of `h`, and its factor (2 where one-sided).
fn neighbours(h: usize, y: usize) -> (usize, usize, i32) {
    match (h, y) {
        (1, _) => (0, 0, 0),
        (_, 0) => (0, 1, 2),
        (_, y) if y == h - 1 => (h - 2, h - 1, 2),
        (_, y) => (y - 1, y + 1, 1),
    }
}

fn same_runs(a: &[Run], b: &[Run]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| (p.x0, p.x1, p.cell) == (q.x0, q.x1, q.cell))
}

/// A run's sums over a block: per lane (row) `|g|`, `cos2`, `sin2`, and over all its
/// rows the exact gray, red minus green and `2 B - R - G`.
struct RunSums {
    f: [[f64; LANES]; 3],
    int: [i64; 3],
}

/// A derivative: exact integers of the raw gray, or f64 of the smoothed one.
trait Deriv: Copy {
    fn f64(self) -> f64;
}

impl Deriv for i32 {
    #[inline(always)]
    fn f64(self) -> f64 {
        self as f64
    }
}

impl Deriv for f64 {
    #[inline(always)]
    fn f64(self) -> f64 {
        self
    }
}

/// Per lane (row), the sums of `|g|`, `cos2` and `sin2` over columns `xs`, each from 0
/// in pixel order.
#[inline(always)]
fn sum_run<T: Deriv>(gx: &[&[T]; LANES], gy: &[&[T]; LANES], xs: Range<usize>) -> [[f64; LANES]; 3] {
    let gx: [&[T]; LANES] = std::array::from_fn(|k| &gx[k][xs.clone()]);
    let gy: [&[T]; LANES] = std::array::from_fn(|k| &gy[k][xs.clone()]);
    let (mut m, mut c, mut s) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
    for x in 0..xs.len() {
        let a: [f64; LANES] = std::array::from_fn(|k| gx[k][x].f64());
        let b: [f64; LANES] = std::array::from_fn(|k| gy[k][x].f64());
        let t = terms(a, b);
        for k in 0..LANES {
            m[k] += t[0][k];
            c[k] += t[1][k];
            s[k] += t[2][k];
        }
    }
    [m, c, s]
}

/// `|g|`, `(gx^2 - gy^2) / |g|` and `2 gx gy / |g|` per lane (0 where `|g| = 0`),
/// one operation over all lanes at a time and branch-free, so that it vectorises.
/// No fused multiply-add: Rust does not contract `a * a + b * b`, so the AVX2 build
/// rounds exactly as the generic one.
#[inline(always)]
fn terms(a: [f64; LANES], b: [f64; LANES]) -> [[f64; LANES]; 3] {
    let lanes = |f: &dyn Fn(usize) -> f64| -> [f64; LANES] { std::array::from_fn(f) };
    let (aa, bb) = (lanes(&|k| a[k] * a[k]), lanes(&|k| b[k] * b[k]));
    let m = lanes(&|k| (aa[k] + bb[k]).sqrt());
    let (c, s) = (lanes(&|k| aa[k] - bb[k]), lanes(&|k| 2.0 * a[k] * b[k]));
    let (c, s) = (lanes(&|k| c[k] / m[k]), lanes(&|k| s[k] / m[k]));
    let live = |v: [f64; LANES]| lanes(&|k| if m[k] > 0.0 { v[k] } else { 0.0 });
    [m, live(c), live(s)]
}

/// The horizontal derivative of a row: `I[x+1] - I[x-1]`, wrapping when `wrap`, else
/// one-sided `2 (I[1] - I[0])` and `2 (I[w-1] - I[w-2])` at the ends.
#[inline(always)]
fn row_dx<T: Copy + Default + std::ops::Sub<Output = T> + std::ops::Mul<Output = T> + From<i8>>(
    row: &[T],
    wrap: bool,
    out: &mut [T],
) {
    let w = row.len();
    if w == 1 {
        out[0] = T::default();
        return;
    }
    for ((o, &a), &b) in out[1..w - 1].iter_mut().zip(&row[2..]).zip(&row[..w - 2]) {
        *o = a - b;
    }
    if wrap {
        out[0] = row[1] - row[w - 1];
        out[w - 1] = row[0] - row[w - 2];
    } else {
        out[0] = T::from(2) * (row[1] - row[0]);
        out[w - 1] = T::from(2) * (row[w - 1] - row[w - 2]);
    }
}

/// Rows of the gray image smoothed by `[1 2 1] x [1 2 1]` (16 times the binomial
/// filter's value: an exact integer sum), borders replicated (`Stat::TwoScale`'s
/// gradients), `SLOTS` rows kept at a time: in i32 for 8-bit pixels (below 2^26), in
/// f64 for 16-bit ones (`wide`; below 2^34, exact). A gain of the image scales them
/// exactly, as it does the raw gray.
struct SmoothRows {
    w: usize,
    ws: usize,
    have: [usize; SLOTS],
    narrow: Vec<i32>,
    wide: Vec<f64>,
    /// The vertical pass of one row (8-bit pixels).
    column: Vec<i32>,
}

impl SmoothRows {
    fn new(w: usize, ws: usize, smooth: bool, wide: bool) -> SmoothRows {
        let n = |on: bool| if on { SLOTS * ws } else { 0 };
        let narrow = smooth && !wide;
        SmoothRows {
            w,
            ws,
            have: [usize::MAX; SLOTS],
            narrow: vec![0; n(narrow)],
            wide: vec![0.0; n(wide)],
            column: vec![0; if narrow { w } else { 0 }],
        }
    }

    #[inline(always)]
    fn load<P: Pixel>(&mut self, y: usize, h: usize, rows: &mut GrayRows, pixels: &[P], channels: usize, stride: usize) {
        let slot = y % SLOTS;
        if self.have[slot] == y {
            return;
        }
        self.have[slot] = y;
        let (a, c) = (y.saturating_sub(1), (y + 1).min(h - 1));
        for r in [a, y, c] {
            rows.load(r, pixels, channels, stride);
        }
        let (ra, rb, rc) = (rows.get(a), rows.get(y), rows.get(c));
        let w = self.w;
        let at = slot * self.ws;
        if self.wide.is_empty() {
            // the vertical pass, then the horizontal one with replicated ends (both vectorise)
            let v = &mut self.column[..w];
            for (((o, &p), &q), &r) in v.iter_mut().zip(ra).zip(rb).zip(rc) {
                *o = p + 2 * q + r;
            }
            let out = &mut self.narrow[at..at + w];
            if w == 1 {
                out[0] = 4 * v[0];
                return;
            }
            for (((o, &l), &m), &r) in out[1..w - 1].iter_mut().zip(&v[..w - 2]).zip(&v[1..w - 1]).zip(&v[2..]) {
                *o = l + 2 * m + r;
            }
            out[0] = 3 * v[0] + v[1];
            out[w - 1] = v[w - 2] + 3 * v[w - 1];
            return;
        }
        let v = |i: usize| ra[i] as i64 + 2 * rb[i] as i64 + rc[i] as i64;
        let out = &mut self.wide[at..at + w];
        let (mut left, mut mid) = (v(0), v(0));
        for (x, o) in out.iter_mut().enumerate() {
            let right = v((x + 1).min(w - 1));
            *o = (left + 2 * mid + right) as f64;
            (left, mid) = (mid, right);
        }
    }

    fn narrow(&self, y: usize) -> &[i32] {
        debug_assert_eq!(self.have[y % SLOTS], y);
        &self.narrow[(y % SLOTS) * self.ws..][..self.w]
    }

    fn wide(&self, y: usize) -> &[f64] {
        debug_assert_eq!(self.have[y % SLOTS], y);
        &self.wide[(y % SLOTS) * self.ws..][..self.w]
    }
}

/// Gray image rows (OpenCV's fixed-point weights, below 2^30), and with colour
/// red minus green and `2 B - R - G` (a colour pass has `rg`, `by` of `SLOTS` rows,
/// else empty), `SLOTS` rows kept at a time. One pass over the interleaved pixels
/// makes all three.
struct GrayRows {
    w: usize,
    /// Values from one row to the next in `buf`, `rg`, `by`.
    ws: usize,
    have: [usize; SLOTS],
    buf: Vec<i32>,
    rg: Vec<i32>,
    by: Vec<i32>,
}

impl GrayRows {
    #[inline(always)]
    fn load<P: Pixel>(&mut self, y: usize, pixels: &[P], channels: usize, stride: usize) {
        let slot = y % SLOTS;
        if self.have[slot] == y {
            return;
        }
        self.have[slot] = y;
        let (w, at) = (self.w, slot * self.ws);
        let out = &mut self.buf[at..at + w];
        let row = &pixels[y * stride..];
        let v = |p: P| Into::<u16>::into(p) as i32;
        let [b, g, r] = GRAY_BGR.map(|c| c as i32);
        let bgr = |px: &[P]| b * v(px[0]) + g * v(px[1]) + r * v(px[2]);
        if channels > 1 && !self.rg.is_empty() {
            let (rg, by) = (&mut self.rg[at..at + w], &mut self.by[at..at + w]);
            let it = out.iter_mut().zip(rg.iter_mut()).zip(by.iter_mut());
            let put = |((o, a), c): ((&mut i32, &mut i32), &mut i32), px: &[P]| {
                let (pb, pg, pr) = (v(px[0]), v(px[1]), v(px[2]));
                *o = b * pb + g * pg + r * pr;
                *a = pr - pg;
                *c = 2 * pb - pr - pg;
            };
            match channels {
                3 => it.zip(row.chunks_exact(3)).for_each(|(o, px)| put(o, px)),
                _ => it.zip(row.chunks_exact(4)).for_each(|(o, px)| put(o, px)),
            }
            return;
        }
        match channels {
            1 => out.iter_mut().zip(row).for_each(|(o, &p)| *o = v(p) * GRAY_ONE as i32),
            3 => out.iter_mut().zip(row.chunks_exact(3)).for_each(|(o, px)| *o = bgr(px)),
            _ => out.iter_mut().zip(row.chunks_exact(4)).for_each(|(o, px)| *o = bgr(px)),
        }
    }

    fn get(&self, y: usize) -> &[i32] {
        debug_assert_eq!(self.have[y % SLOTS], y);
        &self.buf[(y % SLOTS) * self.ws..][..self.w]
    }

    /// Red minus green and `2 B - R - G` of row `y` (a colour pass).
    fn colour(&self, y: usize) -> (&[i32], &[i32]) {
        let s = (y % SLOTS) * self.ws..(y % SLOTS) * self.ws + self.w;
        (&self.rg[s.clone()], &self.by[s])
    }
}

#[cfg(test)]
mod tests {
    use super::Layout;

    #[test]
    fn bands_split_at_cell_rows_with_equal_pixels() {
        let grid = Layout::grid(640, 480, [0, 0, 640, 480], 12, 24).unwrap();
        assert_eq!(grid.band_edges(1), [0, 480]);
        assert_eq!(grid.band_edges(2), [0, 240, 480]);
        assert_eq!(grid.band_edges(3), [0, 160, 320, 480]);
        // 5 cell rows of 8, 8, 8, 8, 8 image rows from row 10: cuts at 18, 26, 34, 42
        let field = Layout::grid(64, 60, [0, 10, 64, 50], 5, 4).unwrap();
        assert_eq!(field.band_edges(2), [0, 26, 60]);
        // more bands than cell rows: one band per cell row
        assert_eq!(field.band_edges(9).len(), 6);
        // a ring's sectors at 0 and 180 degrees share the centre row, one reaching
        // down and one up: no cut, one band
        let ring = Layout::polar(64, 64, [32.0, 32.0], 4.0, 30.0, 2, 8).unwrap();
        assert_eq!(ring.band_edges(4), [0, 64]);
    }
}
