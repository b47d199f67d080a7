//! One batch (a shading grid's lookups): footprints → the tiles their filter
//! touches → what the L1 holds → ONE request for the rest → filtering. Tiles
//! are resolved once per batch; the per-lookup path only searches the
//! batch's few tiles.

use std::sync::Arc;

use vtex_proto::tiling::TileKey;

use crate::cache::{Tile, TileCache};
use crate::client::Texture;
use crate::colour;
use crate::error::{Error, Result};
use crate::filter::{Prepared, Scratch, Settings};
use crate::footprint::{self, Quad};
use crate::source::TileSource;

/// What a batch did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Outcome {
    /// Distinct tiles the batch read.
    pub tiles: usize,
    /// Of those, fetched by the batch's one request.
    pub fetched: usize,
    /// Quads with a non-finite corner.
    pub nonfinite: usize,
}

/// Runs a batch. `fetch` is called at most once, with the keys the cache
/// lacks, and must return exactly those tiles.
pub fn run(
    texture: &Texture,
    settings: &Settings,
    quads: &[Quad],
    out: &mut [[f32; 4]],
    cache: &TileCache,
    fetch: impl FnOnce(&[TileKey]) -> Result<Vec<Arc<Tile>>>,
) -> Result<Outcome> {
    debug_assert_eq!(quads.len(), out.len());
    let layout = &texture.pyramid;
    let lookups: Vec<Option<Prepared>> = quads
        .iter()
        .map(|q| {
            footprint::footprint_scaled(
                q,
                texture.level0,
                layout.max_level(),
                settings.max_anisotropy,
                settings.width,
            )
            .map(|fp| settings.filter.prepare(&fp, layout))
        })
        .collect();

    let mut wanted: Vec<(u32, u64, u64)> = Vec::new();
    for lookup in lookups.iter().flatten() {
        lookup.touch(layout, &mut |level, x, y| {
            // Neighbouring lookups mostly repeat the previous tile.
            if wanted.last() != Some(&(level, x, y)) {
                wanted.push((level, x, y));
            }
        });
    }
    wanted.sort_unstable();
    wanted.dedup();

    let key = |(level, x, y): (u32, u64, u64)| TileKey {
        texture: texture.id,
        level,
        x,
        y,
    };
    let mut tiles = Vec::with_capacity(wanted.len());
    let mut missing = Vec::new();
    for &w in &wanted {
        match cache.get(&key(w)) {
            Some(tile) => tiles.push((w, tile)),
            None => missing.push(key(w)),
        }
    }
    let fetched = missing.len();
    if !missing.is_empty() {
        for tile in fetch(&missing)? {
            if !missing.contains(&tile.key) {
                return Err(Error::Protocol(format!("unexpected tile {:?}", tile.key)));
            }
            cache.insert(Arc::clone(&tile));
            tiles.push(((tile.key.level, tile.key.x, tile.key.y), tile));
        }
        tiles.sort_unstable_by_key(|(w, _)| *w);
    }

    let source = BatchTiles { tiles };
    let mut scratch = Scratch::default();
    let mut nonfinite = 0;
    for (lookup, out) in lookups.iter().zip(out.iter_mut()) {
        *out = match lookup {
            Some(lookup) => {
                colour::finish(lookup.eval(layout, &source, &mut scratch), settings.output)
            }
            None => {
                nonfinite += 1;
                [0.0; 4]
            }
        };
    }
    Ok(Outcome {
        tiles: wanted.len(),
        fetched,
        nonfinite,
    })
}

/// The tiles of one batch, sorted by (level, x, y).
struct BatchTiles {
    tiles: Vec<((u32, u64, u64), Arc<Tile>)>,
}

impl TileSource for BatchTiles {
    #[inline]
    fn tile(&self, level: u32, x: u64, y: u64) -> Option<&[u8]> {
        let want = (level, x, y);
        let found = if self.tiles.len() <= 4 {
            self.tiles.iter().find(|(k, _)| *k == want)
        } else {
            self.tiles
                .binary_search_by(|(k, _)| k.cmp(&want))
                .ok()
                .map(|at| &self.tiles[at])
        };
        found.map(|(_, t)| &t.texels[..])
    }
}
