//! Tile and level addressing: pure functions over numbers.
//!
//! Texture space is `(u, v)` in `[0,1]²` over the SVG canvas, u to the right,
//! v downward. Level `L` has `T·2^L` texels on the canvas's longer side (`T` =
//! tile size); the shorter side is rounded to whole texels, so the level is an
//! exact grid of texels and wrapping is integer arithmetic. Texel `(i, j)`
//! covers `[i, i+1) × [j, j+1)` in texel coordinates `(u·W, v·H)`.
//!
//! Tile `(x, y)` of a level owns the texels `[x·T, (x+1)·T) × [y·T, (y+1)·T)`
//! (its interior) and carries `g` more on every side (its gutter). Every texel
//! of a tile, gutter included, and also the part of an edge tile that lies
//! beyond the level, holds the texel that the wrap modes give for its position:
//! so adjacent tiles agree on every texel they share.
//!
//! Indices are 64-bit and positions f64: at level 24 a 256-texel tile size
//! gives 2^32 texels across, and the contract allows levels up to
//! [`MAX_LEVEL_LIMIT`] (2^40 texels), well inside f64's exact integers.

use std::ops::Range;

/// Deepest level the contract can address.
pub const MAX_LEVEL_LIMIT: u32 = 32;
/// Largest tile size the contract allows, in texels.
pub const MAX_TILE_SIZE: u32 = 4096;
/// Tile side a daemon uses unless told otherwise.
pub const DEFAULT_TILE_SIZE: u32 = 256;
/// Gutter a daemon uses unless told otherwise: enough for bilinear and
/// bicubic reads next to a tile edge.
pub const DEFAULT_GUTTER: u32 = 4;

/// What a texel index outside a level's extent refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WrapMode {
    /// Texel `i` of an axis `n` texels long is texel `i mod n`.
    Periodic,
    /// Texels beyond an edge repeat the edge texel.
    Clamp,
    /// Texels beyond an edge are transparent black.
    Black,
}

impl WrapMode {
    /// The texel of an axis `n` texels long that index `i` refers to, or `None`
    /// for transparent black.
    #[inline]
    pub fn texel(self, i: i64, n: u64) -> Option<u64> {
        debug_assert!(n > 0);
        let n_signed = n as i64;
        match self {
            WrapMode::Periodic => Some(i.rem_euclid(n_signed) as u64),
            WrapMode::Clamp => Some(i.clamp(0, n_signed - 1) as u64),
            WrapMode::Black => (0..n_signed).contains(&i).then_some(i as u64),
        }
    }

    /// The texels `[a, b)` of an axis `n` texels long that indices
    /// `[i0, i1)` read, cut to the axis on a clamped or black one: past a
    /// clamped edge the edge texel, past a black one none. A periodic axis is
    /// not cut (its indices read texels shifted by whole periods). `None` when
    /// no texel is read: an empty range, or one wholly past a black edge.
    #[inline]
    pub fn texels_read(self, i0: i64, i1: i64, n: u64) -> Option<(i64, i64)> {
        let n = i64::try_from(n).unwrap_or(i64::MAX);
        if i1 <= i0 {
            return None;
        }
        match self {
            WrapMode::Periodic => Some((i0, i1)),
            WrapMode::Clamp => Some((i0.clamp(0, n - 1), i1.clamp(1, n))),
            WrapMode::Black => {
                let (a, b) = (i0.max(0), i1.min(n));
                (a < b).then_some((a, b))
            }
        }
    }

    /// Name as used in option strings and SVG attributes.
    pub fn name(self) -> &'static str {
        match self {
            WrapMode::Periodic => "periodic",
            WrapMode::Clamp => "clamp",
            WrapMode::Black => "black",
        }
    }

    /// Parses `periodic` (also `repeat`), `clamp` (also `edge`) or `black`.
    pub fn parse(name: &str) -> Option<WrapMode> {
        match name.trim().to_ascii_lowercase().as_str() {
            "periodic" | "repeat" => Some(WrapMode::Periodic),
            "clamp" | "edge" => Some(WrapMode::Clamp),
            "black" => Some(WrapMode::Black),
            _ => None,
        }
    }
}

/// One tile of one texture: the key of both caches and of the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TileKey {
    /// Content-derived texture id.
    pub texture: u64,
    pub level: u32,
    pub x: u64,
    pub y: u64,
}

/// Width and height of a level in texels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LevelSize {
    pub width: u64,
    pub height: u64,
}

/// A half-open rectangle of texel indices, `[x0, x1) × [y0, y1)`; indices may
/// lie outside the level (they are wrapped when resolved).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TexelRect {
    pub x0: i64,
    pub y0: i64,
    pub x1: i64,
    pub y1: i64,
}

/// A rectangle in texture space `(u, v)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvRect {
    pub u0: f64,
    pub v0: f64,
    pub u1: f64,
    pub v1: f64,
}

/// Why a texture description cannot be addressed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LayoutError {
    #[error("canvas size {0} x {1} is not finite and positive")]
    Size(f64, f64),
    #[error("tile size {0} is outside 1..={MAX_TILE_SIZE}")]
    TileSize(u32),
    #[error("gutter {gutter} is not smaller than the tile size {tile_size}")]
    Gutter { gutter: u32, tile_size: u32 },
    #[error("max level {0} is beyond the contract's limit {MAX_LEVEL_LIMIT}")]
    MaxLevel(u32),
    #[error("wrap mode {0} is not a known mode")]
    Wrap(i32),
}

/// Everything needed to address a texture's tiles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// Canvas size in SVG user units.
    width: f64,
    height: f64,
    tile_size: u32,
    gutter: u32,
    max_level: u32,
    wrap: [WrapMode; 2],
}

impl Layout {
    pub fn new(
        width: f64,
        height: f64,
        tile_size: u32,
        gutter: u32,
        max_level: u32,
        wrap: [WrapMode; 2],
    ) -> Result<Layout, LayoutError> {
        if !(width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0) {
            return Err(LayoutError::Size(width, height));
        }
        if tile_size == 0 || tile_size > MAX_TILE_SIZE {
            return Err(LayoutError::TileSize(tile_size));
        }
        if gutter >= tile_size {
            return Err(LayoutError::Gutter { gutter, tile_size });
        }
        if max_level > MAX_LEVEL_LIMIT {
            return Err(LayoutError::MaxLevel(max_level));
        }
        Ok(Layout {
            width,
            height,
            tile_size,
            gutter,
            max_level,
            wrap,
        })
    }

    pub fn width(&self) -> f64 {
        self.width
    }
    pub fn height(&self) -> f64 {
        self.height
    }
    pub fn tile_size(&self) -> u32 {
        self.tile_size
    }
    pub fn gutter(&self) -> u32 {
        self.gutter
    }
    pub fn max_level(&self) -> u32 {
        self.max_level
    }
    /// Wrap modes of the u and v axes.
    pub fn wrap(&self) -> [WrapMode; 2] {
        self.wrap
    }

    /// Side of a tile in texels, gutter included.
    pub fn tile_side(&self) -> u32 {
        self.tile_size + 2 * self.gutter
    }

    /// Bytes of one RGBA8 tile, gutter included.
    pub fn tile_bytes(&self) -> usize {
        let side = self.tile_side() as usize;
        side * side * 4
    }

    /// Texels across and down at `level` (up to [`MAX_LEVEL_LIMIT`]).
    pub fn level_size(&self, level: u32) -> LevelSize {
        let long = (self.tile_size as u64) << level.min(MAX_LEVEL_LIMIT);
        let short_of = |short: f64, long_units: f64| {
            ((long as f64 * (short / long_units)).round() as u64).clamp(1, long)
        };
        if self.width >= self.height {
            LevelSize {
                width: long,
                height: short_of(self.height, self.width),
            }
        } else {
            LevelSize {
                width: short_of(self.width, self.height),
                height: long,
            }
        }
    }

    /// Tiles across and down at `level`.
    pub fn level_tiles(&self, level: u32) -> (u64, u64) {
        let size = self.level_size(level);
        let t = self.tile_size as u64;
        (size.width.div_ceil(t), size.height.div_ceil(t))
    }

    /// Whether the key names a tile of this layout (the texture id is not checked).
    pub fn contains(&self, key: &TileKey) -> bool {
        if key.level > self.max_level {
            return false;
        }
        let (nx, ny) = self.level_tiles(key.level);
        key.x < nx && key.y < ny
    }

    /// Texel coordinates of a texture-space position at `level`.
    #[inline]
    pub fn uv_to_texel(&self, level: u32, u: f64, v: f64) -> (f64, f64) {
        let size = self.level_size(level);
        (u * size.width as f64, v * size.height as f64)
    }

    /// The texel index that a position falls in, before wrapping. Coordinates
    /// beyond ±2^62 (and NaN) saturate, so the result is always defined.
    #[inline]
    pub fn texel_index(coordinate: f64) -> i64 {
        const LIMIT: f64 = (1u64 << 62) as f64;
        if coordinate.is_nan() {
            return 0;
        }
        // Floor by truncation and a correction: `f64::floor` is a libm call
        // on baseline x86-64, and this runs several times per lookup.
        let c = coordinate.clamp(-LIMIT, LIMIT);
        let t = c as i64;
        if (t as f64) > c { t - 1 } else { t }
    }

    /// The texel of the level that index `(i, j)` refers to under the wrap
    /// modes, or `None` where it is transparent black.
    #[inline]
    pub fn wrap_texel(&self, level: u32, i: i64, j: i64) -> Option<(u64, u64)> {
        let size = self.level_size(level);
        Some((
            self.wrap[0].texel(i, size.width)?,
            self.wrap[1].texel(j, size.height)?,
        ))
    }

    /// The tile whose interior holds texel `(i, j)` of the level (an index
    /// inside the level), and the texel's position within that tile's pixels
    /// (gutter included).
    #[inline]
    pub fn tile_of_texel(&self, i: u64, j: u64) -> ((u64, u64), (u32, u32)) {
        let t = self.tile_size as u64;
        let g = self.gutter;
        ((i / t, j / t), ((i % t) as u32 + g, (j % t) as u32 + g))
    }

    /// Texel index of a tile's first pixel (its top-left gutter texel).
    pub fn tile_origin(&self, x: u64, y: u64) -> (i64, i64) {
        let t = self.tile_size as i64;
        let g = self.gutter as i64;
        (x as i64 * t - g, y as i64 * t - g)
    }

    /// The texel rectangle a tile's pixels cover, gutter included.
    pub fn tile_texels(&self, x: u64, y: u64) -> TexelRect {
        let (x0, y0) = self.tile_origin(x, y);
        let side = self.tile_side() as i64;
        TexelRect {
            x0,
            y0,
            x1: x0 + side,
            y1: y0 + side,
        }
    }

    /// The texture-space rectangle of a tile's interior (it may extend past
    /// 1.0 in an edge tile).
    pub fn tile_uv_rect(&self, level: u32, x: u64, y: u64) -> UvRect {
        let size = self.level_size(level);
        let t = self.tile_size as f64;
        let (w, h) = (size.width as f64, size.height as f64);
        UvRect {
            u0: x as f64 * t / w,
            v0: y as f64 * t / h,
            u1: (x + 1) as f64 * t / w,
            v1: (y + 1) as f64 * t / h,
        }
    }

    /// The tiles whose interiors hold the texels of `rect` after wrapping: a
    /// product of at most two index ranges per axis (a periodic axis splits
    /// where the rectangle crosses the seam).
    pub fn tiles_covering(&self, level: u32, rect: TexelRect) -> TileSpan {
        let size = self.level_size(level);
        let t = self.tile_size as u64;
        TileSpan {
            x: axis_tiles(rect.x0, rect.x1, size.width, t, self.wrap[0]),
            y: axis_tiles(rect.y0, rect.y1, size.height, t, self.wrap[1]),
        }
    }
}

/// The tile along one axis of `n` texels (`tiles` tiles of `t`, gutter `g`)
/// whose pixels `[x·t − g, (x+1)·t + g)` hold all of texels `[i0, i1)`, with
/// the shift (a multiple of `n`) that moves a periodic axis's indices into the
/// level first; `None` when no single tile holds them. Takes the level's sizes
/// as numbers so a caller on a hot path can keep them.
#[inline(always)]
pub fn tile_holding(
    i0: i64,
    i1: i64,
    n: u64,
    tiles: u64,
    t: i64,
    g: i64,
    wrap: WrapMode,
) -> Option<(u64, i64)> {
    if t.count_ones() == 1 && (0..n as i64).contains(&i0) {
        // The common case, first (inlined): a rectangle starting inside the
        // level, in the tile of its first texel (what the search finds first).
        let x = i0 >> t.trailing_zeros();
        if i1 <= (x + 1) * t + g {
            return Some((x as u64, 0));
        }
    }
    tile_holding_searched(i0, i1, n, tiles, t, g, wrap)
}

/// [`tile_holding`] past its common case.
#[inline(never)]
fn tile_holding_searched(
    i0: i64,
    i1: i64,
    n: u64,
    tiles: u64,
    t: i64,
    g: i64,
    wrap: WrapMode,
) -> Option<(u64, i64)> {
    let n = n as i64;
    let shift = match wrap {
        WrapMode::Periodic if !(0..n).contains(&i0) => i0.checked_rem_euclid(n)?.checked_sub(i0)?,
        WrapMode::Periodic | WrapMode::Clamp | WrapMode::Black => 0,
    };
    let a = i0.checked_add(shift)?;
    let b = i1.checked_add(shift)?;
    let last = tiles as i64 - 1;
    let first = if t.count_ones() == 1 {
        a >> t.trailing_zeros()
    } else {
        a.div_euclid(t)
    };
    let first = first.clamp(0, last);
    (first..=(first + 1).min(last))
        .find(|&x| x * t - g <= a && b <= (x + 1) * t + g)
        .map(|x| (x as u64, shift))
}

/// Up to two ranges of tile indices along one axis.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct AxisTiles {
    ranges: [Range<u64>; 2],
}

impl AxisTiles {
    fn one(range: Range<u64>) -> Self {
        AxisTiles {
            ranges: [range, 0..0],
        }
    }

    pub fn len(&self) -> u64 {
        self.ranges.iter().map(|r| r.end - r.start).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn iter(&self) -> impl Iterator<Item = u64> + '_ {
        self.ranges.iter().flat_map(|r| r.clone())
    }
}

/// The tiles of a level that a texel rectangle touches.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TileSpan {
    pub x: AxisTiles,
    pub y: AxisTiles,
}

impl TileSpan {
    /// Number of tiles.
    pub fn len(&self) -> u64 {
        self.x.len().saturating_mul(self.y.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Tiles in row-major order.
    pub fn iter(&self) -> impl Iterator<Item = (u64, u64)> + '_ {
        self.y
            .iter()
            .flat_map(move |y| self.x.iter().map(move |x| (x, y)))
    }
}

/// Tiles along one axis of `n` texels whose interiors hold texels `[i0, i1)`.
fn axis_tiles(i0: i64, i1: i64, n: u64, t: u64, wrap: WrapMode) -> AxisTiles {
    let tiles = n.div_ceil(t);
    if i1 <= i0 {
        return AxisTiles::default();
    }
    let n_signed = n as i64;
    let tiles_of = |a: u64, b: u64| (a / t)..(b - 1) / t + 1; // texels [a, b), b > a
    match wrap {
        WrapMode::Periodic => {
            // i1 - i0 may overflow for extreme inputs; such a span covers everything.
            match i1.checked_sub(i0) {
                Some(len) if (len as u64) < n => {
                    let a = i0.rem_euclid(n_signed) as u64;
                    let b = a + len as u64;
                    if b <= n {
                        AxisTiles::one(tiles_of(a, b))
                    } else {
                        let first = tiles_of(a, n);
                        let second = tiles_of(0, b - n);
                        if second.end >= first.start {
                            AxisTiles::one(0..tiles)
                        } else {
                            AxisTiles {
                                ranges: [second, first],
                            }
                        }
                    }
                }
                _ => AxisTiles::one(0..tiles),
            }
        }
        WrapMode::Clamp | WrapMode::Black => match wrap.texels_read(i0, i1, n) {
            Some((a, b)) => AxisTiles::one(tiles_of(a as u64, b as u64)),
            None => AxisTiles::default(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::BTreeSet;

    const WRAPS: [WrapMode; 3] = [WrapMode::Periodic, WrapMode::Clamp, WrapMode::Black];

    fn world(wrap: [WrapMode; 2]) -> Layout {
        Layout::new(4096.0, 2048.0, 256, 4, 24, wrap).unwrap()
    }

    #[test]
    fn level_sizes_of_the_world_map() {
        let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
        assert_eq!(
            layout.level_size(0),
            LevelSize {
                width: 256,
                height: 128
            }
        );
        assert_eq!(layout.level_tiles(0), (1, 1));
        assert_eq!(
            layout.level_size(12),
            LevelSize {
                width: 1 << 20,
                height: 1 << 19
            }
        );
        assert_eq!(layout.level_tiles(12), (1 << 12, 1 << 11));
        assert_eq!(
            layout.level_size(24),
            LevelSize {
                width: 1 << 32,
                height: 1 << 31
            }
        );
        assert_eq!(layout.level_tiles(24), (1 << 24, 1 << 23));
    }

    #[test]
    fn tall_and_odd_aspects_round_the_short_side() {
        let tall = Layout::new(100.0, 300.0, 256, 2, 8, [WrapMode::Clamp; 2]).unwrap();
        assert_eq!(
            tall.level_size(0),
            LevelSize {
                width: 85,
                height: 256
            }
        );
        assert_eq!(
            tall.level_size(1),
            LevelSize {
                width: 171,
                height: 512
            }
        );
        let sliver = Layout::new(1e6, 1.0, 256, 2, 8, [WrapMode::Clamp; 2]).unwrap();
        assert_eq!(sliver.level_size(0).height, 1, "a level is never empty");
    }

    #[test]
    fn invalid_layouts_are_refused() {
        let w = [WrapMode::Clamp; 2];
        assert!(matches!(
            Layout::new(f64::NAN, 1.0, 256, 2, 8, w),
            Err(LayoutError::Size(..))
        ));
        assert!(matches!(
            Layout::new(1.0, 0.0, 256, 2, 8, w),
            Err(LayoutError::Size(..))
        ));
        assert!(matches!(
            Layout::new(1.0, 1.0, 0, 0, 8, w),
            Err(LayoutError::TileSize(0))
        ));
        assert!(matches!(
            Layout::new(1.0, 1.0, 4, 4, 8, w),
            Err(LayoutError::Gutter { .. })
        ));
        assert!(matches!(
            Layout::new(1.0, 1.0, 256, 2, 33, w),
            Err(LayoutError::MaxLevel(33))
        ));
    }

    #[test]
    fn u_of_one_wraps_or_clamps() {
        for level in [0, 12, 24] {
            let periodic = world([WrapMode::Periodic, WrapMode::Clamp]);
            let (x, y) = periodic.uv_to_texel(level, 1.0, 1.0);
            let (i, j) = (Layout::texel_index(x), Layout::texel_index(y));
            let size = periodic.level_size(level);
            assert_eq!(periodic.wrap_texel(level, i, j), Some((0, size.height - 1)));
            let black = world([WrapMode::Black; 2]);
            assert_eq!(black.wrap_texel(level, i, j), None);
            // The largest float below one stays on the last texel.
            let below = 1.0f64.next_down();
            let (x, _) = periodic.uv_to_texel(level, below, 0.0);
            assert_eq!(
                periodic.wrap_texel(level, Layout::texel_index(x), 0),
                Some((size.width - 1, 0))
            );
        }
    }

    #[test]
    fn negative_u_wraps_periodically() {
        let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
        for level in [0, 12, 24] {
            let size = layout.level_size(level);
            let (x, _) = layout.uv_to_texel(level, -0.25, 0.5);
            let i = Layout::texel_index(x);
            assert_eq!(
                layout.wrap_texel(level, i, 0),
                Some((size.width / 4 * 3, 0))
            );
            // -0.0 is texel 0, not the last one.
            let (x, _) = layout.uv_to_texel(level, -0.0, 0.5);
            assert_eq!(
                layout.wrap_texel(level, Layout::texel_index(x), 0),
                Some((0, 0))
            );
        }
    }

    #[test]
    fn texel_index_is_the_floor() {
        for x in [
            -2.5,
            -1.0,
            -0.5,
            -0.0,
            0.0,
            0.25,
            1.0,
            1.5,
            4503599627370495.5,
            -4503599627370495.5,
            1e18,
            -1e18,
        ] {
            assert_eq!(Layout::texel_index(x), x.floor() as i64, "{x}");
        }
    }

    #[test]
    fn texel_index_saturates() {
        assert_eq!(Layout::texel_index(f64::NAN), 0);
        assert_eq!(Layout::texel_index(f64::INFINITY), 1 << 62);
        assert_eq!(Layout::texel_index(f64::NEG_INFINITY), -(1 << 62));
        assert_eq!(Layout::texel_index(-0.5), -1);
    }

    #[test]
    fn level_24_addresses_exactly() {
        let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
        // The last texel of level 24 is in the last tile, at the interior's end.
        let last = (1u64 << 32) - 1;
        let ((tx, ty), (px, py)) = layout.tile_of_texel(last, (1 << 31) - 1);
        assert_eq!((tx, ty), ((1 << 24) - 1, (1 << 23) - 1));
        assert_eq!((px, py), (255 + 4, 255 + 4));
        assert_eq!(
            layout.tile_origin(tx, ty),
            ((last - 255) as i64 - 4, (1i64 << 31) - 256 - 4)
        );
        let rect = layout.tile_uv_rect(24, tx, ty);
        assert_eq!((rect.u1, rect.v1), (1.0, 1.0));
        assert_eq!(rect.u0, 1.0 - 256.0 / (1u64 << 32) as f64);
        // A 1e-9 step in u is 4 texels at level 24, and is resolved.
        let (x0, _) = layout.uv_to_texel(24, 0.5, 0.0);
        let (x1, _) = layout.uv_to_texel(24, 0.5 + 1e-9, 0.0);
        assert_eq!(Layout::texel_index(x1) - Layout::texel_index(x0), 4);
    }

    #[test]
    fn seam_splits_the_periodic_axis() {
        let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
        let span = layout.tiles_covering(
            2,
            TexelRect {
                x0: -10,
                y0: -10,
                x1: 10,
                y1: 10,
            },
        );
        let tiles: Vec<_> = span.iter().collect();
        assert_eq!(tiles, vec![(0, 0), (3, 0)]);
    }

    /// Naive reference: wrap every texel of the rectangle, collect its tile.
    fn naive_covering(layout: &Layout, level: u32, rect: TexelRect) -> BTreeSet<(u64, u64)> {
        let mut set = BTreeSet::new();
        for j in rect.y0..rect.y1 {
            for i in rect.x0..rect.x1 {
                if let Some((x, y)) = layout.wrap_texel(level, i, j) {
                    set.insert(layout.tile_of_texel(x, y).0);
                }
            }
        }
        set
    }

    fn layouts() -> impl Strategy<Value = Layout> {
        (1u32..=64, 0u32..4, 1.0f64..8.0, 0usize..3, 0usize..3).prop_map(
            |(t, g, aspect, wu, wv)| {
                Layout::new(
                    aspect * 100.0,
                    100.0,
                    t.max(g + 1),
                    g,
                    6,
                    [WRAPS[wu], WRAPS[wv]],
                )
                .unwrap()
            },
        )
    }

    proptest! {
        #[test]
        fn texels_read_are_the_texels_the_indices_wrap_to(
            wrap in 1usize..3, n in 1u64..40, i0 in -100i64..100, len in 0i64..100,
        ) {
            let wrap = WRAPS[wrap];
            let i1 = i0 + len;
            let naive: BTreeSet<u64> = (i0..i1).filter_map(|i| wrap.texel(i, n)).collect();
            let fast: BTreeSet<u64> = wrap
                .texels_read(i0, i1, n)
                .map_or(0..0, |(a, b)| a as u64..b as u64)
                .collect();
            prop_assert_eq!(fast, naive);
        }

        #[test]
        fn covering_matches_naive(
            layout in layouts(),
            level in 0u32..4,
            x0 in -600i64..600, y0 in -600i64..600, w in 0i64..300, h in 0i64..300,
        ) {
            let rect = TexelRect { x0, y0, x1: x0 + w, y1: y0 + h };
            let span = layout.tiles_covering(level, rect);
            let fast: BTreeSet<_> = span.iter().collect();
            prop_assert_eq!(fast.len() as u64, span.len(), "no tile listed twice");
            prop_assert_eq!(fast, naive_covering(&layout, level, rect));
        }

        #[test]
        fn covering_is_exact_at_deep_levels(
            level in prop::sample::select(vec![12u32, 24]),
            u in 0.0f64..1.0, v in 0.0f64..1.0, w in 0i64..600, h in 0i64..600,
            wu in 0usize..3, wv in 0usize..3,
        ) {
            let layout = world([WRAPS[wu], WRAPS[wv]]);
            let (x, y) = layout.uv_to_texel(level, u, v);
            let (x0, y0) = (Layout::texel_index(x), Layout::texel_index(y));
            let rect = TexelRect { x0, y0, x1: x0 + w, y1: y0 + h };
            let fast: BTreeSet<_> = layout.tiles_covering(level, rect).iter().collect();
            prop_assert_eq!(fast, naive_covering(&layout, level, rect));
        }

        #[test]
        fn texel_tile_round_trip(
            level in prop::sample::select(vec![0u32, 12, 24]),
            u in 0.0f64..1.0, v in 0.0f64..1.0,
        ) {
            let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
            let (x, y) = layout.uv_to_texel(level, u, v);
            let (i, j) = layout.wrap_texel(level, Layout::texel_index(x), Layout::texel_index(y)).unwrap();
            let ((tx, ty), (px, py)) = layout.tile_of_texel(i, j);
            let key = TileKey { texture: 0, level, x: tx, y: ty };
            prop_assert!(layout.contains(&key));
            let (ox, oy) = layout.tile_origin(tx, ty);
            prop_assert_eq!((ox + px as i64, oy + py as i64), (i as i64, j as i64));
            let r = layout.tile_texels(tx, ty);
            let g = layout.gutter() as i64;
            prop_assert!(r.x0 + g <= i as i64 && (i as i64) < r.x1 - g);
            let uv = layout.tile_uv_rect(level, tx, ty);
            prop_assert!(uv.u0 <= u && u < uv.u1 && uv.v0 <= v && v < uv.v1);
        }

        #[test]
        fn tile_holding_matches_naive(
            i0 in -3000i64..3000, len in 1i64..20, t_log in 3u32..9, g in 0i64..6,
            n in 1u64..3000, w in 0usize..3,
        ) {
            let t = 1i64 << t_log;
            let tiles = n.div_ceil(t as u64);
            let i1 = i0 + len;
            let got = tile_holding(i0, i1, n, tiles, t, g, WRAPS[w]);
            // Naive: is there any tile at all whose pixels hold the range?
            let shift = if WRAPS[w] == WrapMode::Periodic && !(0..n as i64).contains(&i0) {
                i0.rem_euclid(n as i64) - i0
            } else {
                0
            };
            let holds = |x: i64| x * t - g <= i0 + shift && i1 + shift <= (x + 1) * t + g;
            let any = (0..tiles as i64).any(holds);
            prop_assert_eq!(got.is_some(), any);
            // The same tile as the search alone picks (the tile a lookup
            // reads must not depend on the path that found it).
            let a = i0 + shift;
            let first = a.div_euclid(t).clamp(0, tiles as i64 - 1);
            let searched = (first..=(first + 1).min(tiles as i64 - 1)).find(|&x| holds(x));
            prop_assert_eq!(got.map(|(x, _)| x as i64), searched);
            if let Some((x, s)) = got {
                prop_assert_eq!(s, shift);
                prop_assert!(holds(x as i64) && x < tiles);
            }
        }

        #[test]
        fn wrap_lands_inside(i in any::<i64>(), n in 1u64..(1 << 40), w in 0usize..3) {
            if let Some(k) = WRAPS[w].texel(i, n) {
                prop_assert!(k < n);
            }
        }
    }
}
