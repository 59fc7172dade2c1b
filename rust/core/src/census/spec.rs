//! What makes two census codes comparable: kind, cell grid, bit planes, statistic.

use crate::error::{HctError, Result};

/// Upper bound on the bits of one census code (2 KiB; it bounds every loop and buffer).
pub const MAX_BITS: usize = 1 << 14;

/// Upper bound on cell columns: a query's rotations take `cols x words` words.
pub const MAX_COLS: u16 = 1024;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Mirror-ring image unwrapped into sectors (columns) x bands (rows): cyclic columns.
    Polar = 1,
    /// 360-degree panorama: the full width is one turn, so columns are cyclic.
    Panorama = 2,
    /// Ordinary camera: a plain grid, no shift.
    Grid = 3,
}

impl Kind {
    pub fn from_u8(v: u8) -> Option<Kind> {
        match v {
            1 => Some(Kind::Polar),
            2 => Some(Kind::Panorama),
            3 => Some(Kind::Grid),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Kind::Polar => "polar",
            Kind::Panorama => "panorama",
            Kind::Grid => "grid",
        }
    }

    /// Whether the columns wrap around (a change of heading is a column shift).
    pub fn cyclic(self) -> bool {
        !matches!(self, Kind::Grid)
    }
}

/// What is averaged over a cell before the cells are compared; each channel of the
/// statistic gets every plane's bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stat {
    /// Mean gray level (OpenCV's BGR to gray weights).
    Mean = 0,
    /// Mean gray level, and mean red minus green (an opponent colour channel that
    /// separates surfaces of equal brightness; 0 everywhere in a gray image).
    MeanRg = 1,
    /// Mean gray, red minus green, and blue minus yellow (`2 B - R - G`): the
    /// opponent colour channels.
    Opponent = 2,
    /// Structure of the gray image (issue 10, the panorama default): per cell the mean
    /// gray and the mean gradient magnitude (two channels that get every plane's bits,
    /// the comparisons across bands on band-normalised values: each band divided by
    /// its mean), then two orientation bits per cell, the signs of the cell sums of
    /// `(gx^2 - gy^2) / |g|` and `2 gx gy / |g|` (`2 * rows` extra bit rows of
    /// `cols` bits, so one shift moves them too). Gradients are central differences
    /// of gray, wrapping across the seam for a panorama layout; not for rings (the
    /// orientation is in image axes, which turn with a mirror).
    Structure = 3,
    /// `Structure` with colour (issue 16, the grid default): gray and gradient
    /// magnitude as for `Structure`, then red minus green and `2 B - R - G` (as for
    /// `Opponent`, compared plainly: they are signed), each getting every plane's
    /// bits; then the two orientation bit sets.
    StructureColour = 4,
    /// `StructureColour` at two scales (issue 16, round 4c; grid kind only, even rows
    /// and columns, at least 4 of each): the `StructureColour` bits of the spec's grid
    /// and planes with the gradient channels (`|g|` and orientation) taken from the
    /// gray image smoothed by the 3 x 3 binomial filter (gray and colour raw), then a
    /// coarse part of `cols/2 x rows/2` cells, each the union of 2 x 2 cells, whose
    /// gray and `|g|` are compared with the cell below and the cell to the right
    /// (band-normalised across bands), whatever the spec's planes.
    TwoScale = 5,
}

impl Stat {
    pub fn from_u8(v: u8) -> Option<Stat> {
        match v {
            0 => Some(Stat::Mean),
            1 => Some(Stat::MeanRg),
            2 => Some(Stat::Opponent),
            3 => Some(Stat::Structure),
            4 => Some(Stat::StructureColour),
            5 => Some(Stat::TwoScale),
            _ => None,
        }
    }

    pub fn from_name(name: &str) -> Option<Stat> {
        match name {
            "mean" => Some(Stat::Mean),
            "mean+rg" => Some(Stat::MeanRg),
            "opponent" => Some(Stat::Opponent),
            "structure" => Some(Stat::Structure),
            "structure+colour" => Some(Stat::StructureColour),
            "two-scale" => Some(Stat::TwoScale),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Stat::Mean => "mean",
            Stat::MeanRg => "mean+rg",
            Stat::Opponent => "opponent",
            Stat::Structure => "structure",
            Stat::StructureColour => "structure+colour",
            Stat::TwoScale => "two-scale",
        }
    }

    pub fn channels(self) -> usize {
        match self {
            Stat::Mean => 1,
            Stat::MeanRg => 2,
            Stat::Opponent => 3,
            Stat::Structure => 2,
            Stat::StructureColour | Stat::TwoScale => 4,
        }
    }

    /// Whether cells carry the gradient statistics (and the orientation bits).
    pub fn structured(self) -> bool {
        matches!(self, Stat::Structure | Stat::StructureColour | Stat::TwoScale)
    }

    /// Whether the cells carry the colour channels after gray and `|g|`.
    pub fn coloured(self) -> bool {
        matches!(self, Stat::StructureColour | Stat::TwoScale)
    }

    /// Whether the gradient channels come from the smoothed gray image.
    pub fn smoothed(self) -> bool {
        self == Stat::TwoScale
    }

    /// Values per cell that `CensusCode::from_cells` takes (and `Layout::means`
    /// gives): the channels, plus the two orientation sums for the structured ones.
    pub fn cell_values(self) -> usize {
        if self.structured() { self.channels() + 2 } else { self.channels() }
    }

    /// Per-cell bit rows beyond the planes' (as a multiple of the cell rows).
    pub fn extra_row_sets(self) -> usize {
        match self {
            Stat::Structure | Stat::StructureColour | Stat::TwoScale => 2,
            _ => 0,
        }
    }
}

/// One bit plane: cell `(r, c)` against cell `(r + dr, c + dc)`; the bit is 1 when
/// the first is at least the second (ties give 1, as the paper's Eq. 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Plane {
    pub dr: u8,
    pub dc: u8,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Spec {
    pub kind: Kind,
    /// Cell rows (bands of a ring, rows of a grid).
    pub rows: u16,
    /// Cell columns (sectors of a ring, columns of a grid).
    pub cols: u16,
    pub planes: Vec<Plane>,
    pub stat: Stat,
}

impl Spec {
    pub fn new(kind: Kind, rows: u16, cols: u16, planes: Vec<Plane>, stat: Stat) -> Result<Spec> {
        let spec = Spec { kind, rows, cols, planes, stat };
        spec.validate()?;
        Ok(spec)
    }

    fn validate(&self) -> Result<()> {
        let bad = |msg: String| Err(HctError::InvalidArgument(msg));
        if self.rows == 0 || self.cols == 0 {
            return bad(format!("a census grid needs at least 1 x 1 cells, got {} x {}", self.cols, self.rows));
        }
        if self.cols > MAX_COLS || self.rows > MAX_COLS {
            return bad(format!(
                "a census grid has at most {MAX_COLS} columns and rows, got {} x {}",
                self.cols, self.rows
            ));
        }
        if self.kind.cyclic() && self.cols < 2 {
            return bad(format!("a {} code needs at least 2 columns, got {}", self.kind.name(), self.cols));
        }
        if self.stat.structured() && self.kind == Kind::Polar {
            return bad("the structure statistic is for panoramas and grids: its orientation bits are in image \
                        axes, which turn with a mirror ring (use mean, mean+rg or opponent)"
                .into());
        }
        if self.stat == Stat::TwoScale
            && (self.kind != Kind::Grid || self.rows % 2 == 1 || self.cols % 2 == 1 || self.rows < 4 || self.cols < 4)
        {
            let even = |n: u16| (n + n % 2).max(4);
            return bad(format!(
                "the two-scale statistic is for grid codes of even columns and rows, at least 4 x 4 (its \
                 coarse part joins 2 x 2 cells), got a {} code of {} x {} cells: take even cells (e.g. \
                 {} x {}) or stat structure+colour, which takes any grid",
                self.kind.name(),
                self.cols,
                self.rows,
                even(self.cols),
                even(self.rows)
            ));
        }
        if self.planes.is_empty() {
            return bad("a census code needs at least one bit plane".into());
        }
        for (i, p) in self.planes.iter().enumerate() {
            if p.dr == 0 && p.dc == 0 {
                return bad(format!("plane {i} compares each cell with itself (offset 0, 0)"));
            }
            if p.dr as u16 >= self.rows || p.dc as u16 >= self.cols {
                return bad(format!(
                    "plane {i}: offset ({}, {}) does not fit a grid of {} rows x {} columns",
                    p.dr, p.dc, self.rows, self.cols
                ));
            }
            if self.planes[..i].contains(p) {
                return bad(format!("plane {i} repeats offset ({}, {})", p.dr, p.dc));
            }
        }
        let bits = self.total_bits_unchecked();
        if bits == 0 || bits > MAX_BITS {
            return bad(format!("a census code of {bits} bits is outside 1..={MAX_BITS}"));
        }
        Ok(())
    }

    /// Bits of one plane: (rows, bits per row). Cyclic kinds compare across the wrap.
    pub fn plane_shape(&self, p: Plane) -> (usize, usize) {
        let (r, c) = (self.rows as usize, self.cols as usize);
        if self.kind.cyclic() { (r - p.dr as usize, c) } else { (r - p.dr as usize, c - p.dc as usize) }
    }

    fn total_bits_unchecked(&self) -> usize {
        self.stat.channels() * self.planes.iter().map(|&p| self.plane_shape(p)).map(|(r, c)| r * c).sum::<usize>()
            + self.stat.extra_row_sets() * self.rows as usize * self.cols as usize
            + self.coarse().map_or(0, |c| 2 * c.planes.iter().map(|&p| c.plane_shape(p)).map(|(r, c)| r * c).sum::<usize>())
    }

    /// The fine part of a `TwoScale` code (its `StructureColour` bits); the spec
    /// itself for other statistics.
    pub fn fine(&self) -> Spec {
        let stat = if self.stat == Stat::TwoScale { Stat::StructureColour } else { self.stat };
        Spec { stat, ..self.clone() }
    }

    /// The coarse part of a `TwoScale` code as a spec of its own: `cols/2 x rows/2`
    /// cells, planes V and H, gray and `|g|` (`Stat::Structure` without its
    /// orientation bits).
    pub fn coarse(&self) -> Option<Spec> {
        (self.stat == Stat::TwoScale && self.rows >= 4 && self.cols >= 4).then(|| Spec {
            kind: Kind::Grid,
            rows: self.rows / 2,
            cols: self.cols / 2,
            planes: vec![Plane { dr: 1, dc: 0 }, Plane { dr: 0, dc: 1 }],
            stat: Stat::Structure,
        })
    }

    /// Rows of bits as stored. A cyclic code keeps one row per channel and plane row,
    /// all `cols` long, so that one shift moves every row; a grid is one flat row.
    pub fn bit_rows(&self) -> usize {
        if self.kind.cyclic() {
            self.stat.channels() * self.planes.iter().map(|&p| self.plane_shape(p).0).sum::<usize>()
                + self.stat.extra_row_sets() * self.rows as usize
        } else {
            1
        }
    }

    pub fn row_bits(&self) -> usize {
        if self.kind.cyclic() { self.cols as usize } else { self.total_bits_unchecked() }
    }

    pub fn total_bits(&self) -> usize {
        self.bit_rows() * self.row_bits()
    }

    pub fn words_per_row(&self) -> usize {
        self.row_bits().div_ceil(64)
    }

    pub fn words(&self) -> usize {
        self.bit_rows() * self.words_per_row()
    }

    /// Number of shifts the distance minimises over.
    pub fn shifts(&self) -> usize {
        if self.kind.cyclic() { self.cols as usize } else { 1 }
    }

    /// A short description for error messages, e.g. `polar 64x6 [(0,1), (1,0)] mean`.
    pub fn describe(&self) -> String {
        let planes: Vec<String> = self.planes.iter().map(|p| format!("({},{})", p.dr, p.dc)).collect();
        format!("{} {}x{} [{}] {}", self.kind.name(), self.cols, self.rows, planes.join(", "), self.stat.name())
    }

    /// Refuse to compare codes of different kinds or parameters.
    pub fn check_same(&self, other: &Spec) -> Result<()> {
        if self == other { Ok(()) } else { Err(HctError::Incompatible { a: self.describe(), b: other.describe() }) }
    }
}
