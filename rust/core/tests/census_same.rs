//! The fast structure pass against the implementation it replaced (kept in
//! `reference/layout_v1.rs`): the same cell sums, to the last bit of every f64, and
//! the same codes, on random images of every pixel type, channel count, field,
//! panorama roll and stride.

#[path = "reference/layout_v1.rs"]
mod layout_v1;

use hct_core::census::{CensusCode, Kind, Layout, Pixel, Plane, Spec, Stat, StructureSums};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Pixels of one of four textures: noise, a smooth ramp with noise, flat areas with
/// steps (many zero gradients), or extremes only (the largest derivatives).
fn image(r: &mut Rng, w: usize, h: usize, ch: usize, stride: usize, max: u64) -> Vec<u64> {
    let style = r.below(4);
    let mut px = vec![0u64; (h - 1) * stride + w * ch];
    for y in 0..h {
        for x in 0..w {
            for c in 0..ch {
                px[y * stride + x * ch + c] = match style {
                    0 => r.next() % (max + 1),
                    1 => ((x * 7 + y * 3 + c * 11) as u64 * (max / 64 + 1) + r.next() % 9) % (max + 1),
                    2 => [0, max / 3, max][(x / 5 + y / 4 + c) % 3],
                    _ => [0, max][r.below(2)],
                };
            }
        }
    }
    px
}

fn same_sums(a: &StructureSums, b: &layout_v1::RefStructureSums, what: &str) {
    assert_eq!(a.gray, b.gray, "{what}: gray sums");
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.grad), bits(&b.grad), "{what}: gradient sums");
    assert_eq!(bits(&a.orient), bits(&b.orient), "{what}: orientation sums");
}

/// Compares the new layout with the reference on one image, for both structured
/// statistics and a few plane sets.
fn check<P: Pixel + Into<u64>>(
    new: &Layout,
    old: &layout_v1::Layout,
    kind: Kind,
    px: &[P],
    ch: usize,
    stride: usize,
    what: &str,
) {
    let sums = new.structure(px, ch, stride).unwrap();
    let want = old.structure(px, ch, stride).unwrap();
    same_sums(&sums, &want, what);
    same_in_bands(new, old, px, ch, stride, what);
    let (rows, cols) = new.cells();
    assert_eq!(new.counts(), old.counts(), "{what}: counts");
    for stat in [Stat::Structure, Stat::StructureColour, Stat::Opponent, Stat::Mean] {
        let a = new.means(px, ch, stride, stat).unwrap();
        let b = old.means(px, ch, stride, stat).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b), "{what}: means of {stat:?}");
    }
    let mut plane_sets = vec![vec![Plane { dr: 0, dc: 1 }]];
    if rows > 1 {
        plane_sets.push(vec![Plane { dr: 1, dc: 0 }]);
        plane_sets.push(vec![Plane { dr: 1, dc: 0 }, Plane { dr: 0, dc: 1 }]);
    }
    for stat in [Stat::Structure, Stat::StructureColour] {
        for planes in &plane_sets {
            let Ok(spec) = Spec::new(kind, rows as u16, cols as u16, planes.clone(), stat) else { continue };
            let code = CensusCode::from_image(spec.clone(), new, px, ch, stride).unwrap();
            let colour = if stat == Stat::StructureColour {
                old.sums(px, ch, stride, Stat::Opponent).unwrap().split_off(rows * cols)
            } else {
                Vec::new()
            };
            let want = StructureSums { gray: want.gray.clone(), grad: want.grad.clone(), orient: want.orient.clone() };
            let reference = CensusCode::from_structure(spec, &want, &colour, old.counts()).unwrap();
            assert_eq!(code, reference, "{what}: code of {stat:?} {planes:?}");
        }
    }
}

/// The pass split into bands of rows on threads gives the same sums as one pass.
fn same_in_bands<P: Pixel + Into<u64>>(
    new: &Layout,
    old: &layout_v1::Layout,
    px: &[P],
    ch: usize,
    stride: usize,
    what: &str,
) {
    let want = old.structure(px, ch, stride).unwrap();
    let colour = old.sums(px, ch, stride, Stat::Opponent).unwrap().split_off(new.counts().len());
    for bands in [1, 2, 3, 7] {
        let (sums, c) = new.structure_colour_in_bands(px, ch, stride, false, bands).unwrap();
        same_sums(&sums, &want, &format!("{what}, {bands} bands"));
        assert_eq!(c, colour, "{what}, {bands} bands: colour sums");
    }
}

fn run<P: Pixel + Into<u64> + TryFrom<u64>>(seed: u64, max: u64, cases: usize)
where
    <P as TryFrom<u64>>::Error: std::fmt::Debug,
{
    let mut r = Rng(seed);
    for case in 0..cases {
        let (w, h) = (1 + r.below(70), 1 + r.below(50));
        let ch = [1, 3, 4][r.below(3)];
        let stride = w * ch + [0, 0, 5][r.below(3)];
        let vals = image(&mut r, w, h, ch, stride, max);
        let px: Vec<P> = vals.into_iter().map(|v| P::try_from(v).unwrap()).collect();
        let (rows, cols) = (1 + r.below(h.min(6)), 1 + r.below(w.min(9)));
        let what = format!("case {case}: {w}x{h}x{ch} stride {stride}, {cols}x{rows} cells");
        // a grid over a random field
        let x0 = r.below(w - cols + 1);
        let x1 = x0 + cols + r.below(w - x0 - cols + 1);
        let y0 = r.below(h - rows + 1);
        let y1 = y0 + rows + r.below(h - y0 - rows + 1);
        let field = [x0, y0, x1, y1];
        let new = Layout::grid(w, h, field, rows, cols).unwrap();
        let old = layout_v1::Layout::grid(w, h, field, rows, cols).unwrap();
        check(&new, &old, Kind::Grid, &px, ch, stride, &format!("{what}, grid field {field:?}"));
        // a ring (not a structure code, but its cell means exist)
        let c = [r.below(w) as f64 + 0.5, r.below(h) as f64 - 0.25];
        let outer = 2.0 + r.below(w.max(h)) as f64;
        let inner = r.below(outer as usize) as f64 * 0.5;
        let (bands, sectors) = (1 + r.below(3), 1 + r.below(8));
        if let (Ok(new), Ok(old)) = (
            Layout::polar(w, h, c, inner, outer, bands, sectors),
            layout_v1::Layout::polar(w, h, c, inner, outer, bands, sectors),
        ) {
            for stat in [Stat::Structure, Stat::StructureColour] {
                let (a, b) = (new.means(&px, ch, stride, stat).unwrap(), old.means(&px, ch, stride, stat).unwrap());
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "{what}: ring means of {stat:?}");
            }
            same_sums(&new.structure(&px, ch, stride).unwrap(), &old.structure(&px, ch, stride).unwrap(), &what);
            same_in_bands(&new, &old, &px, ch, stride, &format!("{what}, ring"));
        }
        // a panorama over rows y0..y1, and the same image rolled by whole sectors
        if cols >= 2 {
            let new = Layout::panorama(w, h, y0, y1, rows, cols).unwrap();
            let old = layout_v1::Layout::panorama(w, h, y0, y1, rows, cols).unwrap();
            check(&new, &old, Kind::Panorama, &px, ch, stride, &format!("{what}, panorama {y0}..{y1}"));
            if w % cols == 0 {
                let s = (1 + r.below(cols)) * (w / cols) % w;
                let mut rolled = px.clone();
                for y in 0..h {
                    for x in 0..w {
                        for c in 0..ch {
                            rolled[y * stride + x * ch + c] = px[y * stride + (x + s) % w * ch + c];
                        }
                    }
                }
                check(&new, &old, Kind::Panorama, &rolled, ch, stride, &format!("{what}, panorama rolled {s}"));
            }
        }
    }
}

#[test]
fn structure_pass_matches_the_reference_on_uint8_images() {
    run::<u8>(0x9E37_79B9_7F4A_7C15, 255, 400);
}

#[test]
fn structure_pass_matches_the_reference_on_uint16_images() {
    run::<u16>(0xD1B5_4A32_D192_ED03, 65535, 400);
}

#[test]
fn structure_pass_matches_the_reference_on_a_640x480_frame() {
    let mut r = Rng(5);
    let (w, h) = (640, 480);
    for ch in [1, 3, 4] {
        let px: Vec<u8> = image(&mut r, w, h, ch, w * ch, 255).into_iter().map(|v| v as u8).collect();
        let new = Layout::grid(w, h, [0, 0, w, h], 12, 24).unwrap();
        let old = layout_v1::Layout::grid(w, h, [0, 0, w, h], 12, 24).unwrap();
        check(&new, &old, Kind::Grid, &px, ch, w * ch, &format!("640x480x{ch}"));
        let new = Layout::panorama(w, h, 100, 380, 8, 32).unwrap();
        let old = layout_v1::Layout::panorama(w, h, 100, 380, 8, 32).unwrap();
        check(&new, &old, Kind::Panorama, &px, ch, w * ch, &format!("640x480x{ch} panorama"));
    }
}
