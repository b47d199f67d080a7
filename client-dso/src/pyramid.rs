//! A texture's [`Layout`] with its per-level sizes computed once: filters ask
//! for them on every lookup, and recomputing them there dominated the cost.
//! Everything else forwards to the layout (the contract's arithmetic).

use vtex_proto::tiling::{Layout, LevelSize, TexelRect, TileSpan, WrapMode};

#[derive(Clone, Copy, Debug)]
struct Level {
    size: LevelSize,
    tiles: (u64, u64),
    scale: [f64; 2],
    /// See [`Pyramid::transparent_beyond`].
    transparent_beyond: [[f64; 2]; 2],
}

#[derive(Clone, Debug)]
pub struct Pyramid {
    layout: Layout,
    levels: Box<[Level]>,
}

impl Pyramid {
    pub fn new(layout: Layout) -> Pyramid {
        let levels = (0..=layout.max_level())
            .map(|level| {
                let size = layout.level_size(level);
                let scale = [size.width as f64, size.height as f64];
                Level {
                    size,
                    tiles: layout.level_tiles(level),
                    scale,
                    transparent_beyond: transparent_beyond(layout.wrap(), scale),
                }
            })
            .collect();
        Pyramid { layout, levels }
    }

    /// Per axis, `[low, high]` in texture units: a point, bilinear or
    /// trilinear lookup that reads `level` (and the next, finer one) and is
    /// centred below `low` or above `high` on either axis reads transparent
    /// black at every tap (that axis is black, and its taps lie past the
    /// edge), so its value is (0, 0, 0, 0) and no tile is read for it.
    #[inline]
    pub fn transparent_beyond(&self, level: u32) -> [[f64; 2]; 2] {
        self.level(level).transparent_beyond
    }

    /// The texels a read of `rect` (of `level`) takes, where on each axis it
    /// lies inside the level or crosses a clamped or black edge: `rect` cut to
    /// the level on those axes (beyond a clamped edge the edge texels, beyond
    /// a black one none). A periodic axis is left as it is (its tiles hold
    /// it shifted by whole periods). `None` when it reads no texel.
    #[inline]
    pub fn texels_read(&self, level: u32, rect: TexelRect) -> Option<TexelRect> {
        let size = self.level_size(level);
        let [wrap_u, wrap_v] = self.wrap();
        let (x0, x1) = wrap_u.texels_read(rect.x0, rect.x1, size.width)?;
        let (y0, y1) = wrap_v.texels_read(rect.y0, rect.y1, size.height)?;
        Some(TexelRect { x0, y0, x1, y1 })
    }

    /// The texel index `i` along `axis` of `level` reads, on a clamped or
    /// black axis (`None`: transparent black), as [`WrapMode::texel`] gives
    /// it; a periodic axis's is left as it is (see [`Pyramid::texels_read`]).
    #[inline(always)]
    pub fn edge_texel(&self, level: u32, axis: usize, i: i64) -> Option<i64> {
        let size = self.level_size(level);
        match self.layout.wrap()[axis & 1] {
            WrapMode::Periodic => Some(i),
            // A level has a texel or more, and fewer than 2^63.
            wrap => wrap
                .texel(i, [size.width, size.height][axis & 1])
                .map(|t| t as i64),
        }
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    #[inline]
    fn level(&self, level: u32) -> &Level {
        // Filters only ask for levels up to max_level; clamp rather than panic.
        &self.levels[(level as usize).min(self.levels.len() - 1)]
    }

    #[inline]
    pub fn level_size(&self, level: u32) -> LevelSize {
        self.level(level).size
    }

    #[inline]
    pub fn level_tiles(&self, level: u32) -> (u64, u64) {
        self.level(level).tiles
    }

    /// Texels per unit of `u` and `v` at `level`: what [`Pyramid::uv_to_texel`]
    /// multiplies by.
    #[inline]
    pub fn scale(&self, level: u32) -> [f64; 2] {
        self.level(level).scale
    }

    /// Texel coordinates at `level` of a texture-space point or vector
    /// (as [`Layout::uv_to_texel`]).
    #[inline]
    pub fn uv_to_texel(&self, level: u32, u: f64, v: f64) -> (f64, f64) {
        let s = self.level(level).scale;
        (u * s[0], v * s[1])
    }

    pub fn max_level(&self) -> u32 {
        self.layout.max_level()
    }
    pub fn tile_size(&self) -> u32 {
        self.layout.tile_size()
    }
    pub fn gutter(&self) -> u32 {
        self.layout.gutter()
    }
    pub fn wrap(&self) -> [WrapMode; 2] {
        self.layout.wrap()
    }
    pub fn tile_side(&self) -> u32 {
        self.layout.tile_side()
    }
    pub fn tile_bytes(&self) -> usize {
        self.layout.tile_bytes()
    }
    #[inline]
    pub fn tile_origin(&self, x: u64, y: u64) -> (i64, i64) {
        self.layout.tile_origin(x, y)
    }
    #[inline]
    pub fn wrap_texel(&self, level: u32, i: i64, j: i64) -> Option<(u64, u64)> {
        self.layout.wrap_texel(level, i, j)
    }
    #[inline]
    pub fn tile_of_texel(&self, i: u64, j: u64) -> ((u64, u64), (u32, u32)) {
        self.layout.tile_of_texel(i, j)
    }
    pub fn tiles_covering(&self, level: u32, rect: TexelRect) -> TileSpan {
        self.layout.tiles_covering(level, rect)
    }
}

/// [`Pyramid::transparent_beyond`] of a level `scale` texels across: past a
/// black edge by one texel of the level, a point or bilinear tap of it or of
/// the next level (twice as fine) lies past the edge, the nearest a whole
/// texel or more out.
fn transparent_beyond(wrap: [WrapMode; 2], scale: [f64; 2]) -> [[f64; 2]; 2] {
    [0, 1].map(|axis| match wrap[axis] {
        WrapMode::Black => [-1.0 / scale[axis], 1.0 + 1.0 / scale[axis]],
        WrapMode::Clamp | WrapMode::Periodic => [f64::NEG_INFINITY, f64::INFINITY],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cached_sizes_equal_the_layout() {
        let layout = Layout::new(100.0, 300.0, 64, 2, 20, [WrapMode::Clamp; 2]).unwrap();
        let p = Pyramid::new(layout);
        for level in 0..=20 {
            assert_eq!(p.level_size(level), layout.level_size(level));
            assert_eq!(p.level_tiles(level), layout.level_tiles(level));
            assert_eq!(
                p.uv_to_texel(level, 0.3, 0.7),
                layout.uv_to_texel(level, 0.3, 0.7)
            );
        }
    }

    #[test]
    fn texels_read_past_an_edge() {
        let rect = |x0, y0, x1, y1| TexelRect { x0, y0, x1, y1 };
        let wraps = [WrapMode::Clamp, WrapMode::Black];
        let p = Pyramid::new(Layout::new(64.0, 32.0, 16, 2, 3, wraps).unwrap());
        let size = p.level_size(2);
        let (w, h) = (size.width as i64, size.height as i64);
        assert_eq!((w, h), (64, 32));
        // Inside: itself.
        assert_eq!(p.texels_read(2, rect(3, 4, 9, 8)), Some(rect(3, 4, 9, 8)));
        // Past the clamped edge on u: its edge column; straddling, cut.
        assert_eq!(p.texels_read(2, rect(-9, 4, -2, 8)), Some(rect(0, 4, 1, 8)));
        assert_eq!(
            p.texels_read(2, rect(w + 3, 4, w + 9, 8)),
            Some(rect(w - 1, 4, w, 8))
        );
        assert_eq!(p.texels_read(2, rect(-3, 4, 5, 8)), Some(rect(0, 4, 5, 8)));
        // Past the black edge on v: cut, or nothing read.
        assert_eq!(p.texels_read(2, rect(3, -4, 9, 2)), Some(rect(3, 0, 9, 2)));
        assert_eq!(p.texels_read(2, rect(3, h, 9, h + 5)), None);
        assert_eq!(p.edge_texel(2, 0, -5), Some(0));
        assert_eq!(p.edge_texel(2, 0, w + 5), Some(w - 1));
        assert_eq!(p.edge_texel(2, 1, -1), None);
        assert_eq!(p.edge_texel(2, 1, h - 1), Some(h - 1));
        // A periodic axis is left alone.
        let periodic =
            Pyramid::new(Layout::new(64.0, 32.0, 16, 2, 3, [WrapMode::Periodic; 2]).unwrap());
        assert_eq!(
            periodic.texels_read(2, rect(-9, 40, -2, 45)),
            Some(rect(-9, 40, -2, 45))
        );
        assert_eq!(periodic.edge_texel(2, 0, -9), Some(-9));
    }
}
