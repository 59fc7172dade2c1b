//! Which pixels make which cell. A layout is built once per image size and geometry
//! and stored as horizontal runs of pixels, so that summing a frame's cells is one
//! pass over the covered pixels with no per-pixel geometry.

use super::spec::Stat;
use crate::error::{HctError, Result};

mod structure;

/// A pixel value of 8 or 16 bits (a gray value, 2^14 times a pixel value, then fits
/// i32, which the structure pass relies on; `Sync` for its bands on threads).
pub trait Pixel: Copy + Into<u16> + Sync {}
impl<T: Copy + Into<u16> + Sync> Pixel for T {}

#[derive(Debug, Clone, Copy)]
struct Run {
    x0: u32,
    x1: u32,
    cell: u32,
}

/// The cells of one image size: runs of pixels per image row, and pixels per cell.
#[derive(Debug, Clone)]
pub struct Layout {
    width: usize,
    height: usize,
    rows: usize,
    cols: usize,
    /// Runs of image row `y` are `runs[row_start[y]..row_start[y + 1]]`.
    row_start: Vec<u32>,
    runs: Vec<Run>,
    counts: Vec<u64>,
    /// Whether image column `width - 1` is next to column 0 (a panorama's seam), for
    /// the gradients of `Stat::Structure`.
    wrap_x: bool,
    /// Image rows where a band of rows may start, and the covered pixels above each:
    /// no cell has pixels both above and below such a row, so bands summed apart
    /// (`structure.rs`) own disjoint cells.
    cuts: Vec<Cut>,
}

#[derive(Debug, Clone, Copy)]
struct Cut {
    row: u32,
    above: u64,
}

/// Per-cell sums of `Stat::Structure` (row-major cells), in units where the gray is
/// in 2^-14 of a pixel value and a derivative is the difference of the two
/// neighbours (twice the central difference).
#[derive(Debug, Clone, PartialEq)]
pub struct StructureSums {
    /// Gray sums, exact.
    pub gray: Vec<i64>,
    /// Sums of the gradient magnitude `|g| = sqrt(gx^2 + gy^2)`.
    pub grad: Vec<f64>,
    /// Sums of `(gx^2 - gy^2) / |g|`, then of `2 gx gy / |g|` (pixels with `|g| = 0`
    /// add 0): `2 x cells` values.
    pub orient: Vec<f64>,
}

/// OpenCV's fixed-point BGR to gray weights (`cv2.COLOR_BGR2GRAY`: 0.114, 0.587,
/// 0.299 in units of 2^-14). Integer weights keep every cell sum exact, so that the
/// census comparisons are exact and a gain change cannot flip a near-tie.
pub const GRAY_BGR: [u64; 3] = [1868, 9617, 4899];
pub const GRAY_ONE: u64 = 1 << 14;

impl Layout {
    /// Cells of a mirror ring: `sectors` equal angles (clockwise as seen in the image,
    /// from the +x axis) by `bands` equal radii between `inner` and `outer`, innermost
    /// band first. A pixel belongs to the cell its centre (integer coordinates, as
    /// OpenCV's keypoints) falls in.
    pub fn polar(
        width: usize,
        height: usize,
        center: [f64; 2],
        inner: f64,
        outer: f64,
        bands: usize,
        sectors: usize,
    ) -> Result<Layout> {
        let [cx, cy] = center;
        if !(cx.is_finite() && cy.is_finite() && inner.is_finite() && outer.is_finite()) {
            return Err(HctError::InvalidArgument("ring centre and radii must be finite".into()));
        }
        if !(inner >= 0.0 && outer > inner) {
            return Err(HctError::InvalidArgument(format!(
                "ring radii must satisfy 0 <= inner < outer, got inner {inner}, outer {outer}"
            )));
        }
        check_grid(width, height, bands, sectors)?;
        let (r2_in, r2_out) = (inner * inner, outer * outer);
        let band_w = (outer - inner) / bands as f64;
        let turn = std::f64::consts::TAU;
        let mut b = Builder::new(width, height, bands, sectors);
        for y in 0..height {
            let dy = y as f64 - cy;
            if dy.abs() < outer {
                let half = (r2_out - dy * dy).sqrt();
                let xa = (cx - half).floor().max(0.0) as usize;
                let xb = ((cx + half).ceil() + 1.0).clamp(0.0, width as f64) as usize;
                for x in xa..xb {
                    let dx = x as f64 - cx;
                    let r2 = dx * dx + dy * dy;
                    if r2 < r2_in || r2 >= r2_out {
                        continue;
                    }
                    let band = (((r2.sqrt() - inner) / band_w) as usize).min(bands - 1);
                    let theta = dy.atan2(dx).rem_euclid(turn);
                    let sector = ((theta / turn * sectors as f64) as usize).min(sectors - 1);
                    b.pixel(x, band * sectors + sector);
                }
            }
            b.end_row();
        }
        b.finish()
    }

    /// Cells of an axis-aligned field `[x0, x1) x [y0, y1)` of the image, split into
    /// `cols` x `rows` cells of (nearly) equal pixel counts: a plain grid, or a
    /// panorama whose full width is one turn.
    pub fn grid(width: usize, height: usize, field: [usize; 4], rows: usize, cols: usize) -> Result<Layout> {
        let [x0, y0, x1, y1] = field;
        if !(x0 < x1 && x1 <= width && y0 < y1 && y1 <= height) {
            return Err(HctError::InvalidArgument(format!(
                "field x {x0}..{x1}, y {y0}..{y1} is empty or outside the {width}x{height} image"
            )));
        }
        check_grid(width, height, rows, cols)?;
        let (fw, fh) = (x1 - x0, y1 - y0);
        let mut b = Builder::new(width, height, rows, cols);
        for y in 0..height {
            if (y0..y1).contains(&y) {
                let r = (y - y0) * rows / fh;
                for x in x0..x1 {
                    b.pixel(x, r * cols + (x - x0) * cols / fw);
                }
            }
            b.end_row();
        }
        b.finish()
    }

    /// Cells of a 360-degree panorama: the full width is one turn, rows `[y0, y1)`
    /// are the vertical field, `cols` sectors x `rows` bands. As `grid` over the full
    /// width, and the columns wrap for gradients (column `width - 1` is next to 0), so
    /// a roll of the image by whole sectors rolls every cell statistic exactly.
    pub fn panorama(width: usize, height: usize, y0: usize, y1: usize, rows: usize, cols: usize) -> Result<Layout> {
        let mut l = Layout::grid(width, height, [0, y0, width, y1], rows, cols)?;
        l.wrap_x = true;
        Ok(l)
    }

    /// Whether columns wrap (a panorama layout).
    pub fn wraps(&self) -> bool {
        self.wrap_x
    }

    /// Cell rows and columns.
    pub fn cells(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// Pixels per cell, row-major (`rows x cols`).
    pub fn counts(&self) -> &[u64] {
        &self.counts
    }

    /// The statistic's sums of every cell of an image of this layout's size,
    /// channel-major: gray in units of 2^-14 of a pixel value (see `GRAY_BGR`), then
    /// red minus green, then `2 B - R - G`, as the statistic asks (0 for a gray image).
    /// `pixels` is row-major with `channels` interleaved values per pixel (1: gray,
    /// 3: BGR, 4: BGRA, alpha ignored) and `stride` values per image row.
    pub fn sums<P: Pixel>(&self, pixels: &[P], channels: usize, stride: usize, stat: Stat) -> Result<Vec<i64>> {
        if stat.structured() {
            return Ok(self.structure(pixels, channels, stride)?.gray);
        }
        let raw = self.channel_sums(pixels, channels, stride)?;
        let gray = raw.iter().map(|s| {
            if channels == 1 {
                (s[0] * GRAY_ONE) as i64
            } else {
                (GRAY_BGR[0] * s[0] + GRAY_BGR[1] * s[1] + GRAY_BGR[2] * s[2]) as i64
            }
        });
        let mut out: Vec<i64> = gray.collect();
        let colour = |f: fn(&[u64; 3]) -> i64| raw.iter().map(move |s| if channels == 1 { 0 } else { f(s) });
        if matches!(stat, Stat::MeanRg | Stat::Opponent) {
            out.extend(colour(|s| s[2] as i64 - s[1] as i64));
        }
        if stat == Stat::Opponent {
            out.extend(colour(|s| 2 * s[0] as i64 - s[1] as i64 - s[2] as i64));
        }
        Ok(out)
    }

    fn check_pixels<P>(&self, pixels: &[P], channels: usize, stride: usize) -> Result<()> {
        if !matches!(channels, 1 | 3 | 4) {
            return Err(HctError::InvalidArgument(format!("images need 1, 3 or 4 channels, got {channels}")));
        }
        let need = if self.height == 0 { 0 } else { (self.height - 1) * stride + self.width * channels };
        if stride < self.width * channels || pixels.len() < need {
            return Err(HctError::InvalidArgument(format!(
                "pixel buffer of {} values does not hold a {}x{} image of {channels} channels",
                pixels.len(),
                self.width,
                self.height
            )));
        }
        Ok(())
    }

    /// Per cell, the sums of the first three channels (B, G, R; gray in the first).
    fn channel_sums<P: Pixel>(&self, pixels: &[P], channels: usize, stride: usize) -> Result<Vec<[u64; 3]>> {
        self.check_pixels(pixels, channels, stride)?;
        let n = self.rows * self.cols;
        let mut sums = vec![[0u64; 3]; n];
        for y in 0..self.height {
            let row = &pixels[y * stride..];
            for run in &self.runs[self.row_start[y] as usize..self.row_start[y + 1] as usize] {
                let span = &row[run.x0 as usize * channels..run.x1 as usize * channels];
                let s = &mut sums[run.cell as usize];
                match channels {
                    1 => add_span::<P, 1, 8>(span, s),
                    3 => add_span::<P, 3, 24>(span, s),
                    _ => add_span::<P, 4, 32>(span, s),
                }
            }
        }
        Ok(sums)
    }

    /// The statistic's mean of every cell (channel-major, row-major), for display.
    /// For `Structure`: gray, gradient magnitude, and the two orientation sums, each
    /// per pixel, with derivatives in pixel values per pixel (central differences);
    /// for `TwoScale` the cells of its fine grid (the coarse part is made of them).
    pub fn means<P: Pixel>(&self, pixels: &[P], channels: usize, stride: usize, stat: Stat) -> Result<Vec<f64>> {
        if stat.structured() {
            let s = if stat.smoothed() {
                self.structure_colour_smoothed(pixels, channels, stride)?.0
            } else {
                self.structure(pixels, channels, stride)?
            };
            let n = self.counts.len();
            let unit = GRAY_ONE as f64;
            let mut out: Vec<f64> =
                s.gray.iter().zip(&self.counts).map(|(&g, &c)| g as f64 / unit / c as f64).collect();
            // central differences count twice the step; the smoothed gray is 16 times its value
            let d = if stat.smoothed() { 32.0 * unit } else { 2.0 * unit };
            out.extend(s.grad.iter().zip(&self.counts).map(|(&g, &c)| g / d / c as f64));
            if stat.coloured() {
                let colour = self.sums(pixels, channels, stride, Stat::Opponent)?;
                out.extend(colour[n..].iter().enumerate().map(|(i, &v)| v as f64 / self.counts[i % n] as f64));
            }
            out.extend(s.orient.iter().enumerate().map(|(i, &g)| g / d / self.counts[i % n] as f64));
            return Ok(out);
        }
        let sums = self.sums(pixels, channels, stride, stat)?;
        let n = self.counts.len();
        Ok(sums
            .iter()
            .enumerate()
            .map(|(i, &s)| {
                let unit = if i < n { GRAY_ONE as f64 } else { 1.0 };
                s as f64 / unit / self.counts[i % n] as f64
            })
            .collect())
    }
}

/// Adds the channel sums of `span` (interleaved, `C` channels) to `out`, in u32
/// (a run is one image row at most, so it cannot overflow for rows under 2^16 pixels
/// of 16 bits; longer runs are cut into such pieces).
#[inline(always)]
fn add_span<P: Pixel, const C: usize, const L: usize>(span: &[P], out: &mut [u64; 3]) {
    for piece in span.chunks(C << 16) {
        let mut s = [0u32; 3];
        for px in piece.chunks_exact(C) {
            for k in 0..C.min(3) {
                s[k] += Into::<u16>::into(px[k]) as u32;
            }
        }
        for k in 0..3 {
            out[k] += s[k] as u64;
        }
    }
}

fn check_grid(width: usize, height: usize, rows: usize, cols: usize) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(HctError::InvalidArgument(format!("empty image ({width}x{height})")));
    }
    if width > u32::MAX as usize / 2 || height > u32::MAX as usize / 2 {
        return Err(HctError::InvalidArgument(format!("image of {width}x{height} pixels is too large")));
    }
    if rows == 0 || cols == 0 || rows * cols > u32::MAX as usize {
        return Err(HctError::InvalidArgument(format!("bad cell grid {cols}x{rows}")));
    }
    Ok(())
}

/// Collects pixels row by row into runs of one cell: a layout under construction.
struct Builder(Layout);

impl Builder {
    fn new(width: usize, height: usize, rows: usize, cols: usize) -> Builder {
        Builder(Layout {
            width,
            height,
            rows,
            cols,
            row_start: vec![0],
            runs: Vec::new(),
            counts: vec![0; rows * cols],
            wrap_x: false,
            cuts: Vec::new(),
        })
    }

    #[inline]
    fn pixel(&mut self, x: usize, cell: usize) {
        let l = &mut self.0;
        let row_begin = *l.row_start.last().expect("starts with 0") as usize;
        l.counts[cell] += 1;
        if let Some(last) = l.runs[row_begin..].last_mut()
            && last.cell as usize == cell
            && last.x1 as usize == x
        {
            last.x1 += 1;
            return;
        }
        l.runs.push(Run { x0: x as u32, x1: x as u32 + 1, cell: cell as u32 });
    }

    fn end_row(&mut self) {
        self.0.row_start.push(self.0.runs.len() as u32);
    }

    fn finish(self) -> Result<Layout> {
        let mut l = self.0;
        if let Some(empty) = l.counts.iter().position(|&c| c == 0) {
            return Err(HctError::InvalidArgument(format!(
                "cell (row {}, column {}) of the {}x{} cells covers no pixel of the {}x{} image: \
                 the image or the ring is too small for this grid, or lies outside the image",
                empty / l.cols,
                empty % l.cols,
                l.cols,
                l.rows,
                l.width,
                l.height
            )));
        }
        l.cuts = cuts(&l);
        Ok(l)
    }
}

/// The rows between the first and the last covered row above which every cell
/// that has started has also ended.
fn cuts(l: &Layout) -> Vec<Cut> {
    let row_runs = |y: usize| &l.runs[l.row_start[y] as usize..l.row_start[y + 1] as usize];
    let mut last = vec![0usize; l.counts.len()];
    for y in 0..l.height {
        for run in row_runs(y) {
            last[run.cell as usize] = y;
        }
    }
    let total: u64 = l.counts.iter().sum();
    let (mut out, mut above, mut open_until) = (Vec::new(), 0u64, 0usize);
    for y in 0..l.height {
        if above > 0 && above < total && open_until < y {
            out.push(Cut { row: y as u32, above });
        }
        for run in row_runs(y) {
            above += (run.x1 - run.x0) as u64;
            open_until = open_until.max(last[run.cell as usize]);
        }
    }
    out
}
