//! The `Stat::Structure` cell sums in one pass per image row: gray rows in integers,
//! derivatives in integers, the per-pixel f64 terms compiled for the running CPU, and
//! the run sums of several cells interleaved. Every f64 is the same operation on the
//! same values, and every cell's f64 sum is taken in the same pixel order, as the
//! first implementation (`rust/core/tests/reference/layout_v1.rs`), so the codes are
//! bit-identical to it (`tests/census_same.rs`).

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
        Ok(self.structure_pass(pixels, channels, stride, false, None)?.0)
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
        self.structure_pass(pixels, channels, stride, true, None)
    }

    /// `structure_colour` summed in at most `bands` bands of image rows on rayon's
    /// threads (1: in this thread); the same bits for any `bands`. For tests and benches:
    /// `structure` and `structure_colour` choose the bands themselves.
    pub fn structure_colour_in_bands<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
        bands: usize,
    ) -> Result<(StructureSums, Vec<i64>)> {
        self.structure_pass(pixels, channels, stride, true, Some(bands))
    }

    /// The checked pass; `bands: None` takes as many bands as threads, each of at
    /// least `MIN_BAND_PIXELS` covered pixels.
    fn structure_pass<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
        colour: bool,
        bands: Option<usize>,
    ) -> Result<(StructureSums, Vec<i64>)> {
        self.check_pixels(pixels, channels, stride)?;
        let bands = bands.unwrap_or_else(|| {
            let covered: u64 = self.counts.iter().sum();
            rayon::current_num_threads().min((covered / MIN_BAND_PIXELS) as usize)
        });
        Ok(self.banded(pixels, channels, stride, colour, bands))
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
        bands: usize,
    ) -> (StructureSums, Vec<i64>) {
        let edges = self.band_edges(bands);
        let band = |k: usize| self.dispatch(pixels, channels, stride, colour, edges[k]..edges[k + 1]);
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
        rows: Range<usize>,
    ) -> (StructureSums, Vec<i64>) {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx2() {
            // SAFETY: the CPU supports AVX2.
            return unsafe { self.pass_avx2(pixels, channels, stride, colour, rows) };
        }
        self.pass(pixels, channels, stride, colour, rows)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn pass_avx2<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
        colour: bool,
        rows: Range<usize>,
    ) -> (StructureSums, Vec<i64>) {
        self.pass(pixels, channels, stride, colour, rows)
    }

    /// The pass over checked pixels: per image row, the derivatives, the per-pixel
    /// terms and their run sums; the exact integer sums (gray, colour) are kept per
    /// column while rows have the same runs, and added to their cells when that
    /// changes (integer sums do not depend on the order).
    #[inline(always)]
    fn pass<P: Pixel>(
        &self,
        pixels: &[P],
        channels: usize,
        stride: usize,
        colour: bool,
        band: Range<usize>,
    ) -> (StructureSums, Vec<i64>) {
        let (w, h) = (self.width, self.height);
        let n = self.rows * self.cols;
        let (want_colour, colour) = (colour, colour && channels > 1);
        let mut out = StructureSums { gray: vec![0; n], grad: vec![0.0; n], orient: vec![0.0; 2 * n] };
        // Gray below 2^30 (16-bit pixels times 2^14), so gray, its differences and
        // twice them fit i32 exactly; their f64 values are those of the f64 first version.
        let c3 = if colour { 3 * w } else { 0 };
        let mut rows = GrayRows { w, have: [usize::MAX; 3], buf: vec![0; 3 * w], rg: vec![0; c3], by: vec![0; c3] };
        let (mut gx, mut gy) = (vec![0i32; w], vec![0i32; w]);
        let mut terms = Terms { mag: vec![0.0; w], cos2: vec![0.0; w], sin2: vec![0.0; w] };
        let mut cols = Columns::new(w, colour);
        let mut col_sums = vec![0i64; if colour { 2 * n } else { 0 }];
        let mut pending: &[Run] = &[];
        for y in band {
            let runs = &self.runs[self.row_start[y] as usize..self.row_start[y + 1] as usize];
            if runs.is_empty() {
                continue;
            }
            let (lo, hi, k) = match (h, y) {
                (1, _) => (0, 0, 0),
                (_, 0) => (0, 1, 2),
                (_, y) if y == h - 1 => (h - 2, h - 1, 2),
                (_, y) => (y - 1, y + 1, 1),
            };
            for r in [lo, y, hi] {
                rows.load(r, pixels, channels, stride);
            }
            row_dx(rows.get(y), self.wrap_x, &mut gx);
            for ((o, &p), &q) in gy.iter_mut().zip(rows.get(hi)).zip(rows.get(lo)) {
                *o = k * (p - q);
            }
            // only the covered columns need the f64 terms
            let xa = runs.iter().map(|r| r.x0).min().unwrap_or(0) as usize;
            let xb = runs.iter().map(|r| r.x1).max().unwrap_or(0) as usize;
            terms.compute(&gx[xa..xb], &gy[xa..xb], xa);
            for group in runs.chunks(4) {
                terms.add_runs(group, &mut out, n);
            }
            if !same_runs(pending, runs) {
                cols.flush(pending, &mut out.gray, &mut col_sums, n);
                pending = runs;
            }
            cols.add(&rows, y, xa, xb);
        }
        cols.flush(pending, &mut out.gray, &mut col_sums, n);
        if want_colour && !colour {
            col_sums = vec![0; 2 * n]; // a gray image has no colour
        }
        (out, col_sums)
    }
}

fn same_runs(a: &[Run], b: &[Run]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| (p.x0, p.x1, p.cell) == (q.x0, q.x1, q.cell))
}

/// Exact per-column sums of gray and of the colour channels (red minus green,
/// `2 B - R - G`) over the rows since the last flush.
struct Columns {
    gray: Vec<i64>,
    rg: Vec<i64>,
    by: Vec<i64>,
    colour: bool,
}

impl Columns {
    fn new(w: usize, colour: bool) -> Columns {
        let c = if colour { w } else { 0 };
        Columns { gray: vec![0; w], rg: vec![0; c], by: vec![0; c], colour }
    }

    #[inline(always)]
    fn add(&mut self, rows: &GrayRows, y: usize, xa: usize, xb: usize) {
        for (s, &g) in self.gray[xa..xb].iter_mut().zip(&rows.get(y)[xa..xb]) {
            *s += g as i64;
        }
        if self.colour {
            let (rg, by) = rows.colour(y);
            for (s, &v) in self.rg[xa..xb].iter_mut().zip(&rg[xa..xb]) {
                *s += v as i64;
            }
            for (s, &v) in self.by[xa..xb].iter_mut().zip(&by[xa..xb]) {
                *s += v as i64;
            }
        }
    }

    /// Adds the columns of `runs` to their cells (gray into `gray`, colour into
    /// `colour`: red minus green cells, then `2 B - R - G`) and clears them.
    fn flush(&mut self, runs: &[Run], gray: &mut [i64], colour: &mut [i64], n: usize) {
        for run in runs {
            let (c, span) = (run.cell as usize, run.x0 as usize..run.x1 as usize);
            gray[c] += self.gray[span.clone()].iter().sum::<i64>();
            if self.colour {
                colour[c] += self.rg[span.clone()].iter().sum::<i64>();
                colour[n + c] += self.by[span].iter().sum::<i64>();
            }
        }
        // clear every column the rows added to (a ring's rows have a hole between runs)
        let xa = runs.iter().map(|r| r.x0).min().unwrap_or(0) as usize;
        let xb = runs.iter().map(|r| r.x1).max().unwrap_or(0) as usize;
        self.gray[xa..xb].fill(0);
        if self.colour {
            self.rg[xa..xb].fill(0);
            self.by[xa..xb].fill(0);
        }
    }
}

/// The per-pixel f64 terms of one row's covered columns, indexed by image column.
struct Terms {
    mag: Vec<f64>,
    cos2: Vec<f64>,
    sin2: Vec<f64>,
}

impl Terms {
    #[inline(always)]
    fn compute(&mut self, gx: &[i32], gy: &[i32], x0: usize) {
        let n = gx.len();
        let (m, c, s) = (&mut self.mag[x0..x0 + n], &mut self.cos2[x0..x0 + n], &mut self.sin2[x0..x0 + n]);
        pixel_terms(gx, gy, m, c, s)
    }

    /// Adds the terms of up to four runs to their cells, each run summed from 0 in
    /// pixel order and then added to its cell (as the first version did); the runs
    /// advance together so that their additions do not wait on each other.
    #[inline(always)]
    fn add_runs(&self, group: &[Run], out: &mut StructureSums, n: usize) {
        let mut acc = [[0f64; 3]; 4];
        let len = group.iter().map(|r| (r.x1 - r.x0) as usize).min().unwrap_or(0);
        if group.len() == 4 {
            let s: [usize; 4] = std::array::from_fn(|k| group[k].x0 as usize);
            fn view(v: &[f64], at: usize, len: usize) -> &[f64] {
                &v[at..at + len]
            }
            let (m, c, z) = (&self.mag, &self.cos2, &self.sin2);
            let (m0, m1, m2, m3) = (view(m, s[0], len), view(m, s[1], len), view(m, s[2], len), view(m, s[3], len));
            let (c0, c1, c2, c3) = (view(c, s[0], len), view(c, s[1], len), view(c, s[2], len), view(c, s[3], len));
            let (z0, z1, z2, z3) = (view(z, s[0], len), view(z, s[1], len), view(z, s[2], len), view(z, s[3], len));
            for i in 0..len {
                acc[0][0] += m0[i];
                acc[1][0] += m1[i];
                acc[2][0] += m2[i];
                acc[3][0] += m3[i];
                acc[0][1] += c0[i];
                acc[1][1] += c1[i];
                acc[2][1] += c2[i];
                acc[3][1] += c3[i];
                acc[0][2] += z0[i];
                acc[1][2] += z1[i];
                acc[2][2] += z2[i];
                acc[3][2] += z3[i];
            }
        }
        let done = if group.len() == 4 { len } else { 0 };
        for (run, a) in group.iter().zip(&mut acc) {
            for x in run.x0 as usize + done..run.x1 as usize {
                a[0] += self.mag[x];
                a[1] += self.cos2[x];
                a[2] += self.sin2[x];
            }
            let cell = run.cell as usize;
            out.grad[cell] += a[0];
            out.orient[cell] += a[1];
            out.orient[n + cell] += a[2];
        }
    }
}

/// `|g|`, `(gx^2 - gy^2) / |g|` and `2 gx gy / |g|` per pixel (0 where `|g| = 0`),
/// branch-free so that it vectorises. No fused multiply-add: Rust does not contract
/// `a * a + b * b`, so the AVX2 build rounds exactly as the generic one.
#[inline(always)]
fn pixel_terms(gx: &[i32], gy: &[i32], mag: &mut [f64], cos2: &mut [f64], sin2: &mut [f64]) {
    let n = gx.len();
    let (gy, mag, cos2, sin2) = (&gy[..n], &mut mag[..n], &mut cos2[..n], &mut sin2[..n]);
    for x in 0..n {
        let (a, b) = (gx[x] as f64, gy[x] as f64);
        let m = (a * a + b * b).sqrt();
        let live = m > 0.0;
        mag[x] = m;
        cos2[x] = if live { (a * a - b * b) / m } else { 0.0 };
        sin2[x] = if live { 2.0 * a * b / m } else { 0.0 };
    }
}

/// The horizontal derivative of a row: `I[x+1] - I[x-1]`, wrapping when `wrap`, else
/// one-sided `2 (I[1] - I[0])` and `2 (I[w-1] - I[w-2])` at the ends.
#[inline(always)]
fn row_dx(row: &[i32], wrap: bool, out: &mut [i32]) {
    let w = row.len();
    if w == 1 {
        out[0] = 0;
        return;
    }
    for ((o, &a), &b) in out[1..w - 1].iter_mut().zip(&row[2..]).zip(&row[..w - 2]) {
        *o = a - b;
    }
    if wrap {
        out[0] = row[1] - row[w - 1];
        out[w - 1] = row[0] - row[w - 2];
    } else {
        out[0] = 2 * (row[1] - row[0]);
        out[w - 1] = 2 * (row[w - 1] - row[w - 2]);
    }
}

/// Gray image rows (OpenCV's fixed-point weights, below 2^30), and with colour
/// red minus green and `2 B - R - G` (a colour pass has `rg`, `by` of 3 rows, else
/// empty), three rows kept at a time: rows `y - 1`, `y`, `y + 1` fall in different
/// slots. One pass over the interleaved pixels makes all three.
struct GrayRows {
    w: usize,
    have: [usize; 3],
    buf: Vec<i32>,
    rg: Vec<i32>,
    by: Vec<i32>,
}

impl GrayRows {
    #[inline(always)]
    fn load<P: Pixel>(&mut self, y: usize, pixels: &[P], channels: usize, stride: usize) {
        let slot = y % 3;
        if self.have[slot] == y {
            return;
        }
        self.have[slot] = y;
        let w = self.w;
        let out = &mut self.buf[slot * w..(slot + 1) * w];
        let row = &pixels[y * stride..];
        let v = |p: P| Into::<u16>::into(p) as i32;
        let [b, g, r] = GRAY_BGR.map(|c| c as i32);
        let bgr = |px: &[P]| b * v(px[0]) + g * v(px[1]) + r * v(px[2]);
        if channels > 1 && !self.rg.is_empty() {
            let (rg, by) = (&mut self.rg[slot * w..(slot + 1) * w], &mut self.by[slot * w..(slot + 1) * w]);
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
        debug_assert_eq!(self.have[y % 3], y);
        &self.buf[(y % 3) * self.w..(y % 3 + 1) * self.w]
    }

    /// Red minus green and `2 B - R - G` of row `y` (a colour pass).
    fn colour(&self, y: usize) -> (&[i32], &[i32]) {
        let s = (y % 3) * self.w..(y % 3 + 1) * self.w;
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
