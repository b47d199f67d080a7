//! Where filters read texels from: a [`TileSource`] (tiles of one texture, by
//! level and index, in the contract's layout) and the rule that decides which
//! tile a rectangle of texels is read from. Both the batch (to know which
//! tiles to fetch) and the filters (to read them) use [`plan`], so they agree.
//!
//! Nothing here is specific to the daemon: a bitmap pyramid cut into tiles
//! with gutters is a `TileSource` as well.

use crate::filter::integral::RowIntegrals;
use crate::pyramid::Pyramid;
use vtex_proto::tiling::{self, TexelRect};

/// Tiles of one texture: `side × side` RGBA8 texels (`side` =
/// `vtex_proto::tiling::Layout::tile_side`), rows top to bottom, premultiplied alpha.
pub trait TileSource {
    /// The texels of tile `(x, y)` of `level`, or `None` when the source does
    /// not have it (filters then read transparent black).
    fn tile(&self, level: u32, x: u64, y: u64) -> Option<&[u8]>;

    /// The row integrals of that tile (see [`crate::filter::integral`]), if
    /// the source has made them: box lookups over tiles that have them cost
    /// per row the quad spans, the others per texel.
    fn integrals(&self, _level: u32, _x: u64, _y: u64) -> Option<&RowIntegrals> {
        None
    }
}

/// How a rectangle of texels is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plan {
    /// From one tile: texel `(i, j)` of the rectangle is the tile's pixel
    /// `(i + shift.0 - origin.0, j + shift.1 - origin.1)`, where `origin` is
    /// the tile's [`Layout::tile_origin`](vtex_proto::tiling::Layout::tile_origin) and `shift` moves a periodic axis
    /// by whole periods.
    One { x: u64, y: u64, shift: (i64, i64) },
    /// Texel by texel, each wrapped and read from the tile whose interior
    /// holds it (the tiles of [`Layout::tiles_covering`](vtex_proto::tiling::Layout::tiles_covering)).
    Scattered,
}

/// Decides how `rect` (texel indices of `level`, possibly outside the level)
/// is read. Nearly every filter rectangle fits one tile's gutter-extended
/// pixels; only rectangles wider than about twice the gutter, or far outside
/// a clamped or black edge, are scattered.
#[inline]
pub fn plan(layout: &Pyramid, level: u32, rect: TexelRect) -> Plan {
    let size = layout.level_size(level);
    let (tiles_x, tiles_y) = layout.level_tiles(level);
    let [wrap_u, wrap_v] = layout.wrap();
    let t = layout.tile_size() as i64;
    let g = layout.gutter() as i64;
    let x = tiling::tile_holding(rect.x0, rect.x1, size.width, tiles_x, t, g, wrap_u);
    let y = tiling::tile_holding(rect.y0, rect.y1, size.height, tiles_y, t, g, wrap_v);
    match (x, y) {
        (Some((x, sx)), Some((y, sy))) => Plan::One {
            x,
            y,
            shift: (sx, sy),
        },
        _ => Plan::Scattered,
    }
}

/// [`plan`] with a memory: lookups in a run mostly fall in the tile the last
/// one was planned onto, and any rectangle inside that tile's pixels (gutters
/// included, in the same period) can be read from it, so the planning — two
/// searches along the axes — is skipped for them.
#[derive(Clone, Copy, Debug, Default)]
pub struct Planner {
    /// Per level parity (trilinear lookups alternate two levels): the level,
    /// the rectangles the last plan holds, and the plan.
    last: [Option<(u32, PlanBounds, Plan)>; 2],
}

impl Planner {
    #[inline]
    pub fn plan(&mut self, layout: &Pyramid, level: u32, rect: TexelRect) -> Plan {
        let slot = &mut self.last[(level & 1) as usize];
        if let Some((l, bounds, plan)) = *slot
            && l == level
            && bounds.holds(rect)
        {
            return plan;
        }
        let made = plan(layout, level, rect);
        if let Plan::One { x, y, shift } = made {
            let (tx, ty) = layout.tile_origin(x, y);
            let origin = (tx - shift.0, ty - shift.1);
            *slot =
                PlanBounds::new(layout, level, made, origin).map(|bounds| (level, bounds, made));
        }
        made
    }

    /// What `plan`, of `level`, holds, if it is the last plan made there.
    #[inline]
    pub(crate) fn bounds(&self, level: u32, plan: Plan) -> Option<PlanBounds> {
        let (l, bounds, last) = self.last[(level & 1) as usize]?;
        (l == level && last == plan).then_some(bounds)
    }
}

/// The rectangles that [`plan`] plans as a plan of one tile, as bounds on
/// their corners (found once for a tile, so that each rectangle costs a few
/// comparisons): those that end within the tile's pixels and start in its
/// interior, inside the level, in the tile's period, given where the tile's
/// first pixel is in level texels, shifted as the plan shifts them. (A
/// rectangle in a tile's gutter also lies in a neighbour; remembering the
/// tile would make which one is read, and fetched, depend on the lookups
/// before.)
#[derive(Clone, Copy, Debug)]
pub(crate) struct PlanBounds {
    /// Where the first corner may be along each axis: `[lo, hi)`.
    starts: [[i64; 2]; 2],
    /// How far the far corner may reach along each axis (inclusive).
    ends: [i64; 2],
}

impl PlanBounds {
    /// `None` where `plan` is not of one tile (or, past the ends of `i64`,
    /// where the rectangles are left to [`plan`]).
    #[inline]
    pub(crate) fn new(
        layout: &Pyramid,
        level: u32,
        plan: Plan,
        (ox, oy): (i64, i64),
    ) -> Option<PlanBounds> {
        let Plan::One { x, y, shift } = plan else {
            return None;
        };
        let side = layout.tile_side() as i64;
        let t = layout.tile_size() as i64;
        let size = layout.level_size(level);
        // Starts in the tile's interior, inside the level, in its period:
        // `start <= i + shift < end`.
        // (Tiles and levels are far smaller than `i64`; shifts, by whole
        // periods, may not be.)
        let interior = |tile: u64, shift: i64, n: u64| -> Option<[i64; 2]> {
            let start = tile as i64 * t;
            let end = (start + t).min(n as i64);
            Some([start.checked_sub(shift)?, end.checked_sub(shift)?])
        };
        Some(PlanBounds {
            starts: [
                interior(x, shift.0, size.width)?,
                interior(y, shift.1, size.height)?,
            ],
            ends: [ox.checked_add(side)?, oy.checked_add(side)?],
        })
    }

    /// Whether the plan holds `rect`.
    #[inline(always)]
    pub(crate) fn holds(&self, rect: TexelRect) -> bool {
        let [[x_lo, x_hi], [y_lo, y_hi]] = self.starts;
        (rect.x1 <= self.ends[0])
            & (rect.y1 <= self.ends[1])
            & (x_lo <= rect.x0)
            & (rect.x0 < x_hi)
            & (y_lo <= rect.y0)
            & (rect.y0 < y_hi)
    }

    /// Whether the plan holds every rectangle of which `range` is the
    /// range: [`PlanBounds::holds`]' tests are each of one corner
    /// coordinate against one bound, so the extremes stand for them all.
    #[inline(always)]
    pub(crate) fn holds_every(&self, range: RectRange) -> bool {
        let [[x_lo, x_hi], [y_lo, y_hi]] = self.starts;
        (range.x1 <= self.ends[0])
            & (range.y1 <= self.ends[1])
            & (x_lo <= range.x0[0])
            & (range.x0[1] < x_hi)
            & (y_lo <= range.y0[0])
            & (range.y0[1] < y_hi)
    }
}

/// Of some rectangles, the least and the greatest first corner along each
/// axis, and the greatest far corner: what [`PlanBounds::holds_every`]
/// tests of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct RectRange {
    pub x0: [i64; 2],
    pub y0: [i64; 2],
    pub x1: i64,
    pub y1: i64,
}

impl RectRange {
    /// The range of `rects` (the reference of those found otherwise).
    #[cfg(test)]
    pub(crate) fn of(rects: &[TexelRect]) -> Option<RectRange> {
        let extremes = |v: fn(&TexelRect) -> i64| {
            let all = rects.iter().map(v);
            Some([all.clone().min()?, all.max()?])
        };
        Some(RectRange {
            x0: extremes(|r| r.x0)?,
            y0: extremes(|r| r.y0)?,
            x1: extremes(|r| r.x1)?[1],
            y1: extremes(|r| r.y1)?[1],
        })
    }
}

/// Calls `f` with every tile `plan` would read for `rect`.
pub fn touch(layout: &Pyramid, level: u32, rect: TexelRect, f: &mut impl FnMut(u32, u64, u64)) {
    match plan(layout, level, rect) {
        Plan::One { x, y, .. } => f(level, x, y),
        Plan::Scattered => {
            for (x, y) in layout.tiles_covering(level, rect).iter() {
                f(level, x, y);
            }
        }
    }
}

/// Read access to the texels of one rectangle, resolved once.
pub struct Window<'a, S: ?Sized> {
    kind: WindowKind<'a>,
    layout: &'a Pyramid,
    level: u32,
    source: &'a S,
}

enum WindowKind<'a> {
    /// Pixel of texel `(i, j)` is at `((j - oy) · side + (i - ox)) · 4`.
    Tile {
        texels: &'a [u8],
        side: usize,
        ox: i64,
        oy: i64,
    },
    Missing,
    Scattered,
}

impl<S: ?Sized> std::fmt::Debug for Window<'_, S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = match self.kind {
            WindowKind::Tile { .. } => "tile",
            WindowKind::Missing => "missing",
            WindowKind::Scattered => "scattered",
        };
        f.debug_struct("Window")
            .field("kind", &kind)
            .field("level", &self.level)
            .finish()
    }
}

impl<'a, S: TileSource + ?Sized> Window<'a, S> {
    /// Resolves the tile(s) that hold `rect` (see [`plan`]).
    pub fn new(layout: &'a Pyramid, level: u32, rect: TexelRect, source: &'a S) -> Self {
        Window::planned(layout, level, plan(layout, level, rect), source)
    }

    /// As [`Window::new`], with the rectangle's [`plan`] already made.
    pub fn planned(layout: &'a Pyramid, level: u32, plan: Plan, source: &'a S) -> Self {
        let kind = match plan {
            Plan::One { x, y, shift } => match source.tile(level, x, y) {
                Some(texels) if texels.len() >= layout.tile_bytes() => {
                    let (ox, oy) = layout.tile_origin(x, y);
                    WindowKind::Tile {
                        texels,
                        side: layout.tile_side() as usize,
                        ox: ox - shift.0,
                        oy: oy - shift.1,
                    }
                }
                _ => WindowKind::Missing,
            },
            Plan::Scattered => WindowKind::Scattered,
        };
        Window {
            kind,
            layout,
            level,
            source,
        }
    }

    /// Texels `(i, j)`, `(i+1, j)`, `(i, j+1)`, `(i+1, j+1)`: one range check
    /// for the four on the common path.
    #[inline]
    pub fn quad(&self, i: i64, j: i64) -> [[u8; 4]; 4] {
        if let WindowKind::Tile {
            texels,
            side,
            ox,
            oy,
        } = self.kind
        {
            let (di, dj) = (i.wrapping_sub(ox) as u64, j.wrapping_sub(oy) as u64);
            if di + 1 < side as u64 && dj + 1 < side as u64 {
                let at = (dj as usize * side + di as usize) * 4;
                let below = at + side * 4;
                if let (Some(top), Some(bottom)) =
                    (texels.get(at..at + 8), texels.get(below..below + 8))
                {
                    let px = |s: &[u8], k: usize| [s[k], s[k + 1], s[k + 2], s[k + 3]];
                    return [px(top, 0), px(top, 4), px(bottom, 0), px(bottom, 4)];
                }
            }
        }
        [
            self.texel(i, j),
            self.texel(i + 1, j),
            self.texel(i, j + 1),
            self.texel(i + 1, j + 1),
        ]
    }

    /// The pixels of texels `i..i + n` of row `j` when the window is one tile
    /// that holds them all (`4 n` bytes), else `None` (read them one by one
    /// with [`Window::texel`]).
    #[inline]
    pub fn row(&self, i: i64, j: i64, n: usize) -> Option<&'a [u8]> {
        let WindowKind::Tile {
            texels,
            side,
            ox,
            oy,
        } = self.kind
        else {
            return None;
        };
        let (di, dj) = (i.wrapping_sub(ox) as u64, j.wrapping_sub(oy) as u64);
        if dj >= side as u64 || di > side as u64 || n as u64 > side as u64 - di {
            return None;
        }
        let at = (dj as usize * side + di as usize) * 4;
        texels.get(at..at + n * 4)
    }

    /// Texel `(i, j)`, which must lie inside the rectangle the window was made
    /// for (outside it the answer is some texel of the level, or black).
    #[inline]
    pub fn texel(&self, i: i64, j: i64) -> [u8; 4] {
        match self.kind {
            WindowKind::Tile {
                texels,
                side,
                ox,
                oy,
            } => {
                let (di, dj) = (i.wrapping_sub(ox) as u64, j.wrapping_sub(oy) as u64);
                if di >= side as u64 || dj >= side as u64 {
                    return [0; 4];
                }
                let at = (dj as usize * side + di as usize) * 4;
                match texels.get(at..at + 4) {
                    Some(p) => [p[0], p[1], p[2], p[3]],
                    None => [0; 4],
                }
            }
            WindowKind::Missing => [0; 4],
            WindowKind::Scattered => self.scattered(i, j),
        }
    }

    #[cold]
    fn scattered(&self, i: i64, j: i64) -> [u8; 4] {
        let Some((i, j)) = self.layout.wrap_texel(self.level, i, j) else {
            return [0; 4];
        };
        let ((x, y), (px, py)) = self.layout.tile_of_texel(i, j);
        let side = self.layout.tile_side() as usize;
        let at = (py as usize * side + px as usize) * 4;
        match self
            .source
            .tile(self.level, x, y)
            .and_then(|t| t.get(at..at + 4))
        {
            Some(p) => [p[0], p[1], p[2], p[3]],
            None => [0; 4],
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::HashMap;
    use vtex_proto::tiling::{Layout, WrapMode};

    type Texels = &'static [u8];
    type Integrals = &'static RowIntegrals;
    /// What a synthetic source has made, by tile.
    type Made<T> = std::cell::RefCell<HashMap<(u32, u64, u64), T>>;

    /// A texture defined texel by texel, cut into tiles exactly as the
    /// contract says (gutters and beyond-the-edge pixels wrapped).
    pub struct Synthetic<F> {
        pub layout: Layout,
        pub texel: F,
        tiles: std::cell::RefCell<HashMap<(u32, u64, u64), Texels>>,
        /// Row integrals, made with the tiles when asked for.
        integrals: Option<Made<Integrals>>,
    }

    impl<F: Fn(u32, u64, u64) -> [u8; 4]> Synthetic<F> {
        pub fn new(layout: Layout, texel: F) -> Self {
            Synthetic {
                layout,
                texel,
                tiles: Default::default(),
                integrals: None,
            }
        }

        /// A source that also has every tile's row integrals.
        pub fn integrated(layout: Layout, texel: F) -> Self {
            Synthetic {
                integrals: Some(Default::default()),
                ..Synthetic::new(layout, texel)
            }
        }

        /// The wrapped texel at index `(i, j)` of `level`.
        pub fn at(&self, level: u32, i: i64, j: i64) -> [u8; 4] {
            match self.layout.wrap_texel(level, i, j) {
                Some((i, j)) => (self.texel)(level, i, j),
                None => [0; 4],
            }
        }

        fn make(&self, level: u32, x: u64, y: u64) -> Vec<u8> {
            let r = self.layout.tile_texels(x, y);
            let mut out = Vec::with_capacity(self.layout.tile_bytes());
            for j in r.y0..r.y1 {
                for i in r.x0..r.x1 {
                    out.extend_from_slice(&self.at(level, i, j));
                }
            }
            out
        }
    }

    impl<F: Fn(u32, u64, u64) -> [u8; 4]> TileSource for Synthetic<F> {
        fn tile(&self, level: u32, x: u64, y: u64) -> Option<&[u8]> {
            if !self.layout.contains(&vtex_proto::tiling::TileKey {
                texture: 0,
                level,
                x,
                y,
            }) {
                return None;
            }
            let mut tiles = self.tiles.borrow_mut();
            let tile = tiles
                .entry((level, x, y))
                .or_insert_with(|| Vec::leak(self.make(level, x, y)));
            Some(*tile)
        }

        fn integrals(&self, level: u32, x: u64, y: u64) -> Option<&RowIntegrals> {
            let texels = self.tile(level, x, y)?;
            let side = self.layout.tile_side() as usize;
            let mut made = self.integrals.as_ref()?.borrow_mut();
            let table = made
                .entry((level, x, y))
                .or_insert_with(|| Box::leak(Box::new(RowIntegrals::new(texels, side))));
            Some(*table)
        }
    }

    pub fn hashed_texel(level: u32, i: u64, j: u64) -> [u8; 4] {
        let h = (i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ j.wrapping_mul(0xC2B2_AE3D_27D4_EB4F))
            .wrapping_add(level as u64)
            .rotate_left(29);
        let b = h.to_le_bytes();
        let a = b[3] | 1;
        [b[0].min(a), b[1].min(a), b[2].min(a), a]
    }

    /// [`hashed_texel`] made opaque, but for about one texel in 128, as a
    /// map's texels are: the paths for opaque texels run (a block of 8
    /// bilinear lookups reads 32 texels, all opaque in 4 blocks of 5), and
    /// beside them the ones for translucent texels.
    pub fn mostly_opaque_texel(level: u32, i: u64, j: u64) -> [u8; 4] {
        let t = hashed_texel(level, i, j);
        match t[3] & 0xfe {
            0 => t,
            _ => [t[0], t[1], t[2], 255],
        }
    }

    /// [`hashed_texel`] with every texel opaque, as most of a map's tiles
    /// are whole (their lookups take the paths for opaque tiles).
    pub fn opaque_texel(level: u32, i: u64, j: u64) -> [u8; 4] {
        let t = hashed_texel(level, i, j);
        [t[0], t[1], t[2], 255]
    }

    const WRAPS: [WrapMode; 3] = [WrapMode::Periodic, WrapMode::Clamp, WrapMode::Black];

    proptest! {
        /// Reading through a window equals wrapping texel by texel.
        #[test]
        fn window_reads_the_wrapped_texel(
            t in 4u32..40, g in 0u32..4, wu in 0usize..3, wv in 0usize..3, level in 0u32..3,
            x0 in -80i64..200, y0 in -80i64..200, w in 1i64..12, h in 1i64..12,
        ) {
            let layout = Layout::new(200.0, 100.0, t.max(g + 1), g, 4, [WRAPS[wu], WRAPS[wv]]).unwrap();
            let source = Synthetic::new(layout, hashed_texel);
            let rect = TexelRect { x0, y0, x1: x0 + w, y1: y0 + h };
            let pyramid = Pyramid::new(layout);
            let window = Window::new(&pyramid, level, rect, &source);
            let mut touched = Vec::new();
            touch(&pyramid, level, rect, &mut |l, x, y| touched.push((l, x, y)));
            for j in rect.y0..rect.y1 {
                for i in rect.x0..rect.x1 {
                    prop_assert_eq!(window.texel(i, j), source.at(level, i, j), "texel {},{}", i, j);
                }
            }
            // What `touch` lists is all a source needs to have.
            let only: HashMap<_, _> = touched.iter().map(|&(l, x, y)| ((l, x, y), source.tile(l, x, y).unwrap())).collect();
            struct Only<'a>(HashMap<(u32, u64, u64), &'a [u8]>);
            impl TileSource for Only<'_> {
                fn tile(&self, level: u32, x: u64, y: u64) -> Option<&[u8]> { self.0.get(&(level, x, y)).copied() }
            }
            let only = Only(only);
            let window = Window::new(&pyramid, level, rect, &only);
            for j in rect.y0..rect.y1 {
                for i in rect.x0..rect.x1 {
                    prop_assert_eq!(window.texel(i, j), source.at(level, i, j));
                }
            }
        }
    }

    proptest! {
        /// A plan's bounds hold the rectangle it was made for (when it
        /// starts inside the level and the tile's interior), and any
        /// rectangle they hold is planned the same (so a lookup's tile never
        /// depends on the lookups before it), near tile borders, gutters,
        /// seams and the level's edges.
        #[test]
        fn plan_bounds_hold_what_plan_plans_the_same(
            t in 4u32..40, g in 1u32..4, wu in 0usize..3, wv in 0usize..3, level in 0u32..3,
            x0 in -20i64..120, y0 in -20i64..120, w in 1i64..6, h in 1i64..6,
            dx in -8i64..8, dy in -8i64..8, dw in -2i64..3, dh in -2i64..3,
        ) {
            let layout = Layout::new(200.0, 100.0, t.max(g + 1), g, 4, [WRAPS[wu], WRAPS[wv]]).unwrap();
            let pyramid = Pyramid::new(layout);
            let rect = TexelRect { x0, y0, x1: x0 + w, y1: y0 + h };
            let made = plan(&pyramid, level, rect);
            let Plan::One { x, y, shift } = made else {
                prop_assume!(false);
                unreachable!()
            };
            let (tx, ty) = pyramid.tile_origin(x, y);
            let origin = (tx - shift.0, ty - shift.1);
            let bounds = PlanBounds::new(&pyramid, level, made, origin).expect("a plan of one tile");
            // A rectangle starting inside the level, away from the tile's
            // interior's ends, is held.
            let size = pyramid.level_size(level);
            let (tile, tx0, ty0) = (i64::from(layout.tile_size()), tx + i64::from(g), ty + i64::from(g));
            let away = |v: i64, start: i64, n: u64| v > start && v < (start + tile - 1).min(n as i64 - 1);
            if away(x0 + shift.0, tx0, size.width) && away(y0 + shift.1, ty0, size.height) {
                prop_assert!(bounds.holds(rect), "{:?} of {:?}", rect, made);
            }
            let (x0, y0) = (x0 + dx, y0 + dy);
            let near = TexelRect { x0, y0, x1: x0 + (w + dw).max(1), y1: y0 + (h + dh).max(1) };
            if bounds.holds(near) {
                prop_assert_eq!(plan(&pyramid, level, near), made, "{:?}", near);
            }
        }
    }

    proptest! {
        // (Cheap cases, and each wrong test of the bounds fails only on
        // some of them: 4,096 catch each in every run seen.)
        #![proptest_config(ProptestConfig::with_cases(4096))]

        /// The bounds hold every one of some rectangles exactly when they
        /// hold each, near the bounds' ends.
        #[test]
        fn bounds_hold_every_rectangle_when_they_hold_each(
            lo in prop::array::uniform2(-2i64..2),
            width in prop::array::uniform2(1i64..4),
            reach in prop::array::uniform2(-1i64..4),
            // Each rectangle's start, from just before the bounds' to just
            // past them, and its size.
            rects in prop::collection::vec((0.0..1.0, 0.0..1.0, 1i64..4, 1i64..4), 1..5),
        ) {
            let starts = [[lo[0], lo[0] + width[0]], [lo[1], lo[1] + width[1]]];
            let bounds = PlanBounds {
                starts,
                ends: [starts[0][1] + reach[0], starts[1][1] + reach[1]],
            };
            let near = |t: f64, [lo, hi]: [i64; 2]| lo - 1 + (t * (hi - lo + 2) as f64) as i64;
            let rects: Vec<TexelRect> = rects
                .iter()
                .map(|&(tx, ty, w, h)| {
                    let (x0, y0) = (near(tx, starts[0]), near(ty, starts[1]));
                    TexelRect { x0, y0, x1: x0 + w, y1: y0 + h }
                })
                .collect();
            let range = RectRange::of(&rects).unwrap();
            prop_assert_eq!(bounds.holds_every(range), rects.iter().all(|&r| bounds.holds(r)), "{:?}", rects);
        }
    }

    #[test]
    fn small_rectangles_read_one_tile() {
        let layout = Layout::new(
            4096.0,
            2048.0,
            256,
            4,
            24,
            [WrapMode::Periodic, WrapMode::Clamp],
        )
        .unwrap();
        // Anywhere on level 3, including across the u seam and up to the
        // gutter beyond the clamped v edges, a 5 x 5 rectangle fits one tile.
        for (x0, y0) in [
            (0, 0),
            (254, 254),
            (2043, 1019),
            (-4, -4),
            (2047, 1023),
            (1000, -3),
        ] {
            let rect = TexelRect {
                x0,
                y0,
                x1: x0 + 5,
                y1: y0 + 5,
            };
            assert!(
                matches!(plan(&Pyramid::new(layout), 3, rect), Plan::One { .. }),
                "{rect:?}"
            );
        }
    }
}
