//! One batch (a shading grid's lookups): footprints → the tiles their filter
//! touches → what the L1 holds → ONE request for the rest → filtering. Tiles
//! are resolved once per batch; the per-lookup path only searches the
//! batch's few tiles.

use std::collections::HashMap;
use std::sync::Arc;

use vtex_proto::tiling::{TileKey, WrapMode};

use crate::cache::{MixHash, Tile, TileCache};
use crate::client::Texture;
use crate::colour;
use crate::error::{Error, Result};
use crate::filter::area;
use crate::filter::gaussian::Ellipses;
use crate::filter::integral::RowIntegrals;
use crate::filter::{Filter, Prepared, Scratch, Settings};
use crate::footprint::{self, Footprint, Quad};
use crate::pyramid::Pyramid;
use crate::source::{self, Plan, PlanBounds, Planner, TileSource};

mod hot;
use hot::{Hot, HotTexels};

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

/// Working memory of a batch, kept per thread so a batch allocates nothing
/// once warm.
#[derive(Default)]
struct Buffers {
    /// Lookups waiting for tiles the L1 lacked: (index, lookup).
    pending: Vec<(usize, Prepared)>,
    tiles: BatchTiles,
    /// The tiles kept for the last other textures this thread read, newest
    /// last: a shader reads a few textures per grid (colour, bump,
    /// specular), and each keeps its own.
    other_textures: Vec<BatchTiles>,
    missing: Vec<TileKey>,
    scratch: Scratch,
    lanes: Lanes,
    /// For the lookups of an incoherent batch: the tiles each reads (and the
    /// byte of its first texel there), resolved ahead.
    ahead: Vec<Ahead>,
    /// For the box lookups of an incoherent batch: each one's quad at its
    /// level and the tile it is planned onto, resolved ahead.
    boxes_ahead: Vec<Option<(Hot, area::InTile)>>,
}

thread_local! {
    /// Boxed: taking and putting back moves a pointer, where the buffers
    /// themselves took about 400 instructions of copying a batch.
    static BUFFERS: std::cell::RefCell<Option<Box<Buffers>>> = std::cell::RefCell::default();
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
    // Taken, not borrowed: a fetch that re-enters on this thread (or a
    // panic) costs fresh buffers, never a double borrow.
    let mut buffers = BUFFERS.with(|b| b.borrow_mut().take()).unwrap_or_default();
    buffers.keep_tiles_for(cache, texture.id);
    buffers.tiles.begin(cache, texture.id);
    let outcome = run_with(&mut buffers, texture, settings, quads, out, cache, fetch);
    buffers.tiles.end(cache, outcome.is_ok());
    buffers.pending.clear();
    buffers.missing.clear();
    buffers.ahead.clear();
    buffers.boxes_ahead.clear();
    BUFFERS.with(|b| *b.borrow_mut() = Some(buffers));
    outcome
}

/// Textures besides the current one whose tiles a thread keeps.
const OTHER_TEXTURES: usize = 3;

impl Buffers {
    /// Makes `tiles` the ones kept for `texture` (or an empty set) and puts
    /// the current ones aside, keeping those of the last [`OTHER_TEXTURES`]
    /// other textures. Sets aside that the L1 has evicted since are let go
    /// here, so that, as for the current set, a tile the L1 evicts is held
    /// no longer than the thread's next batch.
    fn keep_tiles_for(&mut self, cache: &TileCache, texture: u64) {
        self.other_textures.retain(|t| t.still_valid(cache));
        if self.tiles.kept_texture() == Some(texture) {
            return;
        }
        let wanted = self
            .other_textures
            .iter()
            .position(|t| t.kept_texture() == Some(texture));
        let next = match wanted {
            Some(at) => self.other_textures.remove(at),
            None if self.other_textures.len() >= OTHER_TEXTURES => {
                // The oldest makes room; its buffers are reused.
                let mut oldest = self.other_textures.remove(0);
                oldest.clear();
                oldest
            }
            None => BatchTiles::default(),
        };
        let current = std::mem::replace(&mut self.tiles, next);
        if current.still_valid(cache) {
            self.other_textures.push(current);
        }
    }
}

/// One pass over the lookups: each is prepared, its tiles resolved (the
/// batch's own set first, the L1 once per distinct tile) and, when all are
/// there, filtered at once. Lookups missing a tile wait; the tiles they lack
/// are fetched in one request and they are filtered after.
fn run_with(
    buffers: &mut Buffers,
    texture: &Texture,
    settings: &Settings,
    quads: &[Quad],
    out: &mut [[f32; 4]],
    cache: &TileCache,
    fetch: impl FnOnce(&[TileKey]) -> Result<Vec<Arc<Tile>>>,
) -> Result<Outcome> {
    debug_assert_eq!(quads.len(), out.len());
    let layout = &texture.pyramid;
    let Buffers {
        pending,
        tiles,
        missing,
        scratch,
        lanes,
        ahead,
        boxes_ahead,
        other_textures: _,
    } = buffers;
    let area = settings.filter.covers_area();
    let kind = match settings.filter {
        Filter::Point => Some(hot::POINT),
        Filter::Bilinear => Some(hot::BILINEAR),
        Filter::Trilinear => Some(hot::TRILINEAR),
        Filter::Gaussian => Some(hot::GAUSSIAN),
        Filter::Box => Some(hot::BOX),
        Filter::Reference => None,
    };
    let isotropic = matches!(
        settings.filter,
        Filter::Point | Filter::Bilinear | Filter::Trilinear
    );
    if kind.is_some() {
        // The footprints first, side by side (see `Lanes`).
        crate::wide::vectorized(
            #[inline(always)]
            || lanes.compute(quads, texture, settings),
        );
    }
    let mut hot: [Option<Hot>; hot::SLOTS] = [None; hot::SLOTS];
    // For box lookups, what the plan that made each hot tile hot holds (they
    // read a tile only when they are planned onto it).
    let mut plans: [Option<PlanBounds>; hot::SLOTS] = [None; hot::SLOTS];
    let mut planner = Planner::default();
    // Point, bilinear and trilinear lookups for linear output, and gaussian
    // lookups (which weigh in linear light for either output), read a tile's
    // decoded texels once it has them; they are made once it has been read
    // often enough to pay for them.
    let decodes = (isotropic && settings.output == colour::Output::Linear)
        || settings.filter == Filter::Gaussian;
    let mut nonfinite = 0;
    let mut general = 0;
    let mut index = 0;
    let mut ahead_from: Option<usize> = None;
    let mut tiles_made_hot = 0;
    // The first lookup's tiles, where the batch or the L1 holds them, made
    // hot before anything reads them (the thread's batches on one texture
    // keep their tiles): the lookup then goes the hot way with the rest.
    // (Through the general path's plan and filter, the lookup bench's point
    // batches took 440 instructions more, bilinear 560, trilinear 1,360.)
    if index < quads.len()
        && let Some(kind) = kind.filter(|&k| k != hot::BOX)
    {
        let first = match kind {
            hot::POINT => hot_at_hand::<{ hot::POINT }>,
            hot::BILINEAR => hot_at_hand::<{ hot::BILINEAR }>,
            hot::TRILINEAR => hot_at_hand::<{ hot::TRILINEAR }>,
            _ => hot_at_hand::<{ hot::GAUSSIAN }>,
        };
        for h in first(texture, settings, quads, lanes, index, tiles, cache)
            .into_iter()
            .flatten()
            .flatten()
        {
            hot[hot::slot(h.level)] = Some(h);
        }
    }
    while index < quads.len() {
        if let Some(from) = ahead_from
            && let Some(kind) = kind
        {
            // An incoherent batch: each lookup reads the tiles resolved for
            // it ahead (see `resolve_ahead`), or takes the general path.
            let step = if kind == hot::BOX {
                box_ahead_one(&boxes_ahead[index - from], tiles, settings)
            } else {
                let (q, resolved) = (&quads[index], &ahead[index - from]);
                ahead_one(kind, resolved, tiles, texture, settings, q, lanes, index)
            };
            match step {
                hot::Step::Value(value) => {
                    out[index] = value;
                    index += 1;
                    continue;
                }
                hot::Step::NonFinite => {
                    nonfinite += 1;
                    out[index] = [0.0; 4];
                    index += 1;
                    continue;
                }
                hot::Step::Elsewhere => {}
            }
        } else if let Some(kind) = kind
            && hot.iter().any(Option::is_some)
        {
            // Lookups whose texels lie in tiles the last ones read skip the
            // plan, the search and the dispatch below.
            let held = hot.map(|h| h.and_then(|h| tiles.hot(h, layout)));
            let mut planned: hot::Planned<'_> = [None; hot::SLOTS];
            if kind == hot::BOX {
                for (p, (h, bounds)) in planned.iter_mut().zip(hot.iter().zip(plans)) {
                    *p = h
                        .zip(bounds)
                        .and_then(|(h, bounds)| Some((bounds, tiles.integrals_of(h)?)));
                }
            }
            let run = match kind {
                hot::POINT => hot::run::<{ hot::POINT }>,
                hot::BILINEAR => hot::run::<{ hot::BILINEAR }>,
                hot::TRILINEAR => hot::run::<{ hot::TRILINEAR }>,
                hot::GAUSSIAN => hot::run::<{ hot::GAUSSIAN }>,
                _ => hot::run::<{ hot::BOX }>,
            };
            let (done, skipped) = run(&held, &planned, texture, settings, quads, out, lanes, index);
            if decodes && done > 0 {
                // Each hot tile may have been read (trilinear lookups read
                // two levels, a grid across a border two tiles).
                for (k, h) in hot.iter().enumerate() {
                    if let Some(h) = h
                        && !hot[..k].iter().flatten().any(|o| o.entry == h.entry)
                    {
                        tiles.serve(h.entry, done, cache);
                    }
                }
            }
            index += done;
            nonfinite += skipped;
            if index == quads.len() {
                break;
            }
        }
        let transparent = if isotropic {
            lanes.common[index] && hot::transparent(texture, lanes.center(index), lanes.lod[index])
        } else {
            kind == Some(hot::GAUSSIAN)
                && lanes
                    .ellipses
                    .get(index)
                    .is_some_and(|e| hot::ellipse_transparent(texture, &e))
        };
        if transparent {
            out[index] = colour::finish([0.0; 4], settings.output);
            index += 1;
            continue;
        }
        // An incoherent batch (a ray tracer's) rarely reads the tile the
        // last lookup read: the rest of it is resolved ahead. (Box lookups
        // count the tiles they made hot, not their lookups on the general
        // path: those past a clamped or black edge take it in any batch.)
        general += 1;
        let misses = if kind == Some(hot::BOX) {
            tiles_made_hot
        } else {
            general
        };
        if let Some(k) = kind
            && ahead_from.is_none()
            && misses > INCOHERENT_AFTER
            && misses * 4 > index
        {
            if k == hot::BOX {
                resolve_box_ahead(
                    texture,
                    quads.len(),
                    lanes,
                    index,
                    tiles,
                    cache,
                    boxes_ahead,
                );
            } else {
                let resolve = match k {
                    hot::POINT => resolve_ahead::<{ hot::POINT }>,
                    hot::BILINEAR => resolve_ahead::<{ hot::BILINEAR }>,
                    hot::TRILINEAR => resolve_ahead::<{ hot::TRILINEAR }>,
                    _ => resolve_ahead::<{ hot::GAUSSIAN }>,
                };
                resolve(texture, settings, quads, lanes, index, tiles, cache, ahead);
            }
            ahead_from = Some(index);
            continue;
        }
        let (q, out) = (&quads[index], &mut out[index]);
        let fp = if isotropic && lanes.common[index] {
            Some(Footprint::isotropic(lanes.center(index), lanes.lod[index]))
        } else if kind == Some(hot::BOX) && lanes.common[index] {
            Some(lanes.boxes[index])
        } else {
            footprint::footprint_for(
                q,
                texture.level0,
                layout.max_level(),
                settings.max_anisotropy,
                settings.width,
                area,
            )
        };
        let Some(fp) = fp else {
            nonfinite += 1;
            *out = [0.0; 4];
            index += 1;
            continue;
        };
        let lookup = settings.filter.prepare_with(&fp, layout, &mut planner);
        let mut ready = true;
        // The batch makes the row integrals before it filters (below).
        lookup.touch_integrating(layout, &mut |level, x, y| {
            ready &= tiles.resolve((level, x, y), texture.id, cache, missing);
        });
        if ready {
            lookup.integrated_tiles(layout, &mut |level, x, y| {
                tiles.integrate((level, x, y), cache);
            });
            if kind.is_some() {
                for (level, plan) in lookup.reads(layout).into_iter().flatten() {
                    if let Plan::One { x, y, shift } = plan
                        && let Some(entry) = tiles.find((level, x, y))
                    {
                        let (ox, oy) = layout.tile_origin(x, y);
                        let at = hot::slot(level);
                        if !hot[at..at + 2].iter().flatten().any(|h| h.entry == entry) {
                            tiles_made_hot += 1;
                        }
                        if hot[at].is_some_and(|h| h.entry != entry) {
                            hot[at + 1] = hot[at];
                            plans[at + 1] = plans[at];
                        }
                        let origin = (ox - shift.0, oy - shift.1);
                        hot[at] = Some(Hot {
                            level,
                            ox: origin.0,
                            oy: origin.1,
                            entry,
                        });
                        // (The planner found them when it made the plan.)
                        plans[at] = if kind == Some(hot::BOX) {
                            planner.bounds(level, plan)
                        } else {
                            None
                        };
                    }
                }
            }
            *out = colour::finish(lookup.eval(layout, &*tiles, scratch), settings.output);
        } else {
            pending.push((index, lookup));
        }
        index += 1;
    }
    let fetched = missing.len();
    if !missing.is_empty() {
        for tile in fetch(missing)? {
            if !missing.contains(&tile.key) {
                return Err(Error::Protocol(format!("unexpected tile {:?}", tile.key)));
            }
            cache.insert(Arc::clone(&tile));
            tiles.fill(tile);
        }
        for (index, lookup) in pending.iter() {
            lookup.integrated_tiles(layout, &mut |level, x, y| {
                tiles.integrate((level, x, y), cache);
            });
            out[*index] = colour::finish(lookup.eval(layout, &*tiles, scratch), settings.output);
        }
    }
    Ok(Outcome {
        tiles: tiles.used_this_batch(),
        fetched,
        nonfinite,
    })
}

/// What a batch's footprints give its filter, computed first for all its
/// lookups side by side (kept between batches: no allocation once warm).
#[derive(Debug, Default)]
pub(crate) struct Lanes {
    /// Point, bilinear, trilinear: [`footprint::centers_and_lods`], the
    /// centres axis by axis (the blocks that read them are loops over one
    /// axis of several lanes).
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub lod: Vec<f64>,
    /// Whether a lookup's footprint is common (point, bilinear, trilinear
    /// and box).
    pub common: Vec<bool>,
    /// Gaussian: each lookup's ellipse.
    pub ellipses: Ellipses,
    /// Box: each lookup's footprint, which holds where `common` does
    /// ([`footprint::area_footprint_lane`]).
    pub boxes: Vec<Footprint>,
}

impl Lanes {
    /// The centre of lookup `k` (point, bilinear, trilinear).
    #[inline(always)]
    pub fn center(&self, k: usize) -> [f64; 2] {
        [self.u[k], self.v[k]]
    }

    #[inline(always)]
    fn compute(&mut self, quads: &[Quad], texture: &Texture, settings: &Settings) {
        let layout = &texture.pyramid;
        if settings.filter == Filter::Box {
            let cap = footprint::anisotropy_cap(settings.max_anisotropy);
            let (level0, max_level) = (texture.level0, layout.max_level());
            let n = quads.len();
            self.boxes.resize(n, Footprint::isotropic([0.0; 2], 0.0));
            self.common.resize(n, false);
            // Four lanes at a time in AVX2 where the build has it, the rest
            // by the loop, which is the reference.
            let isa = crate::wide::isa();
            let done = if isa.is_wide() {
                let (blocks, _) = quads.as_chunks::<4>();
                let outs = (self.boxes.as_chunks_mut::<4>().0.iter_mut())
                    .zip(self.common.as_chunks_mut::<4>().0);
                for (q, (fps, commons)) in blocks.iter().zip(outs) {
                    (*fps, *commons) = crate::wide::area_footprint_lanes(
                        isa,
                        q,
                        level0,
                        max_level,
                        cap,
                        settings.width,
                    );
                }
                blocks.len() * 4
            } else {
                0
            };
            let lanes = self.boxes[done..].iter_mut().zip(&mut self.common[done..]);
            for (q, (fp, common)) in quads[done..].iter().zip(lanes) {
                (*fp, *common) =
                    footprint::area_footprint_lane(q, level0, max_level, cap, settings.width);
            }
            return;
        }
        if settings.filter == Filter::Gaussian {
            let (level0, max_anisotropy) = (texture.level0, settings.max_anisotropy);
            return self
                .ellipses
                .compute(quads, level0, layout, max_anisotropy, settings.width);
        }
        let n = quads.len();
        self.u.resize(n, 0.0);
        self.v.resize(n, 0.0);
        self.lod.resize(n, 0.0);
        self.common.resize(n, false);
        footprint::centers_and_lods(
            quads,
            texture.level0,
            layout.max_level(),
            settings.width,
            footprint::center_bounds(layout.layout().wrap()),
            (&mut self.u, &mut self.v, &mut self.lod, &mut self.common),
        );
    }
}

/// Lookups read from a tile while it is hot, per pixel of the tile, after
/// which its texels are decoded, for point, bilinear and trilinear lookups
/// (linear output) to read them with no table look-up per channel. Decoding
/// a tile of 256² pixels costs about what 2 × 256² such lookups save (see
/// the README), so a tile read this often pays at most twice what decoding it
/// at once would, and one read rarely (an incoherent batch's) is not decoded.
pub(crate) const DECODE_AFTER_PER_PIXEL: u64 = 2;

/// Lookups of a batch through the general path after which, if they are
/// more than a quarter of those so far, the rest are resolved ahead.
const INCOHERENT_AFTER: usize = 4;

/// A lookup's tiles resolved ahead, each with the byte of its first texel.
type Ahead = [Option<(Hot, usize)>; 2];

/// The lookup at `index` read from the tiles `resolved` for it ahead.
#[allow(clippy::too_many_arguments)]
#[inline]
fn ahead_one(
    kind: u8,
    resolved: &Ahead,
    tiles: &BatchTiles,
    texture: &Texture,
    settings: &Settings,
    quad: &Quad,
    lanes: &Lanes,
    index: usize,
) -> hot::Step {
    let layout = &texture.pyramid;
    let mut held: hot::Held<'_> = [None; hot::SLOTS];
    for (h, _) in resolved.iter().flatten() {
        held[hot::slot(h.level)] = tiles.hot(*h, layout);
    }
    if held.iter().all(Option::is_none) {
        return hot::Step::Elsewhere;
    }
    let one = match kind {
        hot::POINT => hot::one::<{ hot::POINT }>,
        hot::BILINEAR => hot::one::<{ hot::BILINEAR }>,
        hot::TRILINEAR => hot::one::<{ hot::TRILINEAR }>,
        _ => hot::one::<{ hot::GAUSSIAN }>,
    };
    one(&held, texture, settings, quad, lanes, index)
}

/// Resolves the tiles of every lookup from `from` on into `ahead`, in two
/// passes: the first finds each lookup's tiles in the batch or the L1 (whose
/// locks and reference counts are locked instructions, which wait for every
/// load before them), the second prefetches the texels they will read, so
/// that those loads overlap instead of each waiting for the last. A lookup
/// whose texels no tile at hand holds whole gets `[None; 2]` and takes the
/// general path.
#[allow(clippy::too_many_arguments)]
fn resolve_ahead<const KIND: u8>(
    texture: &Texture,
    settings: &Settings,
    quads: &[Quad],
    lanes: &Lanes,
    from: usize,
    tiles: &mut BatchTiles,
    cache: &TileCache,
    ahead: &mut Vec<Ahead>,
) {
    let layout = &texture.pyramid;
    let side = layout.tile_side() as i64;
    ahead.clear();
    for (index, quad) in quads.iter().enumerate().skip(from) {
        let mut found: Ahead = [None; 2];
        if let Some(reads) = hot::reads::<KIND>(texture, settings, quad, lanes, index) {
            for (slot, (level, rect)) in found.iter_mut().zip(reads.into_iter().flatten()) {
                let Some(hot) = tile_at_hand(layout, level, rect, texture.id, tiles, cache) else {
                    found = [None; 2];
                    break;
                };
                let first = ((rect.y0 - hot.oy) * side + (rect.x0 - hot.ox)) as usize * 4;
                *slot = Some((hot, first));
            }
        }
        ahead.push(found);
    }
    let row = side as usize * 4;
    for (hot, first) in ahead.iter().flatten().flatten() {
        if let Some(Some(tile)) = tiles.entries.get(hot.entry).map(|e| e.1.as_ref()) {
            // A prefetch, not a load: it does not hold the pass up, and it
            // never faults wherever it points.
            prefetch_index::prefetch_index(&tile.texels[..], *first);
            prefetch_index::prefetch_index(&tile.texels[..], *first + row);
        }
    }
}

/// The tiles at hand that hold the texels lookup `index` reads (see
/// [`tile_at_hand`]), when there are such tiles for all of them.
#[allow(clippy::too_many_arguments)]
fn hot_at_hand<const KIND: u8>(
    texture: &Texture,
    settings: &Settings,
    quads: &[Quad],
    lanes: &Lanes,
    index: usize,
    tiles: &mut BatchTiles,
    cache: &TileCache,
) -> Option<[Option<Hot>; 2]> {
    let reads = hot::reads::<KIND>(texture, settings, quads.get(index)?, lanes, index)?;
    let mut found = [None; 2];
    for (slot, (level, rect)) in found.iter_mut().zip(reads.into_iter().flatten()) {
        *slot = Some(tile_at_hand(
            &texture.pyramid,
            level,
            rect,
            texture.id,
            tiles,
            cache,
        )?);
    }
    Some(found)
}

/// A box lookup of an incoherent batch summed from the tile it was planned
/// onto, resolved ahead (see [`resolve_box_ahead`]).
#[inline]
fn box_ahead_one(
    resolved: &Option<(Hot, area::InTile)>,
    tiles: &BatchTiles,
    settings: &Settings,
) -> hot::Step {
    match resolved {
        Some((h, quad)) => match tiles.integrals_of(*h) {
            Some(table) => hot::box_in(settings, quad, table, *h),
            None => hot::Step::Elsewhere,
        },
        None => hot::Step::Elsewhere,
    }
}

/// [`resolve_ahead`] for box lookups: each one's planned tile, the only one
/// it reads (a neighbour whose gutter holds its texels has row integrals
/// that differ in rounding), where the batch or the L1 has it, with the
/// tile's row integrals made (as the general path makes them for it), and
/// its quad at its level, kept for the sum. A lookup without gets `None`
/// and takes the general path. (Prefetching the running sums each will
/// read, here, made no difference in time.)
fn resolve_box_ahead(
    texture: &Texture,
    lookups: usize,
    lanes: &Lanes,
    from: usize,
    tiles: &mut BatchTiles,
    cache: &TileCache,
    ahead: &mut Vec<Option<(Hot, area::InTile)>>,
) {
    let layout = &texture.pyramid;
    ahead.clear();
    for index in from..lookups {
        let mut found = None;
        if lanes.common[index]
            && let Some(quad) = area::InTile::new(&lanes.boxes[index], layout)
        {
            let (level, rect) = quad.reads();
            if let Plan::One { x, y, shift } = source::plan(layout, level, rect)
                && let Some(hot) =
                    planned_at_hand(layout, level, (x, y), shift, texture.id, tiles, cache)
            {
                tiles.integrate((level, x, y), cache);
                found = Some((hot, quad));
            }
        }
        ahead.push(found);
    }
}

/// A tile holding all of `rect` (of `level`) that the batch or the L1 has:
/// the planned one, else a neighbour whose gutter holds it too (an earlier
/// batch may have fetched either for these texels: the planner remembers
/// the last tile it planned onto). `None` leaves the lookup to the general
/// path, which alone decides what to fetch.
fn tile_at_hand(
    layout: &Pyramid,
    level: u32,
    rect: vtex_proto::tiling::TexelRect,
    texture: u64,
    tiles: &mut BatchTiles,
    cache: &TileCache,
) -> Option<Hot> {
    let Plan::One { x, y, shift } = source::plan(layout, level, rect) else {
        return None;
    };
    let side = layout.tile_side() as i64;
    // The planned tile first: it holds the rectangle.
    if let Some(hot) = planned_at_hand(layout, level, (x, y), shift, texture, tiles, cache) {
        return Some(hot);
    }
    let (tiles_x, tiles_y) = layout.level_tiles(level);
    let size = layout.level_size(level);
    let [wrap_u, wrap_v] = layout.wrap();
    let along_x = neighbours(x, shift.0, tiles_x, size.width, wrap_u);
    let along_y = neighbours(y, shift.1, tiles_y, size.height, wrap_v);
    for (x, sx) in along_x.into_iter().flatten() {
        for (y, sy) in along_y.into_iter().flatten() {
            let (ox, oy) = layout.tile_origin(x, y);
            let (ox, oy) = (ox - sx, oy - sy);
            let holds =
                rect.x0 >= ox && rect.y0 >= oy && rect.x1 <= ox + side && rect.y1 <= oy + side;
            if holds && let Some(entry) = tiles.present((level, x, y), texture, cache) {
                return Some(Hot {
                    level,
                    ox,
                    oy,
                    entry,
                });
            }
        }
    }
    None
}

/// Tile `(x, y)` of `level`, planned with `shift` (see [`Plan::One`]), as a
/// hot tile, where the batch or the L1 has it.
#[inline]
fn planned_at_hand(
    layout: &Pyramid,
    level: u32,
    (x, y): (u64, u64),
    shift: (i64, i64),
    texture: u64,
    tiles: &mut BatchTiles,
    cache: &TileCache,
) -> Option<Hot> {
    let entry = tiles.present((level, x, y), texture, cache)?;
    let (ox, oy) = layout.tile_origin(x, y);
    Some(Hot {
        level,
        ox: ox - shift.0,
        oy: oy - shift.1,
        entry,
    })
}

/// Along one axis of `n` texels in `tiles` tiles: the planned tile `x` (with
/// its shift), then the tiles either side, across the seam of a periodic
/// axis (one period over).
fn neighbours(x: u64, shift: i64, tiles: u64, n: u64, wrap: WrapMode) -> [Option<(u64, i64)>; 3] {
    let step = |d: i64| {
        let to = x as i64 + d;
        if (0..tiles as i64).contains(&to) {
            Some((to as u64, shift))
        } else if wrap == WrapMode::Periodic {
            // Below the first tile is the last, one period down; above the
            // last, the first, one period up.
            let n = i64::try_from(n).ok()?;
            if to < 0 {
                Some((tiles - 1, shift.checked_add(n)?))
            } else {
                Some((0, shift.checked_sub(n)?))
            }
        } else {
            None
        }
    };
    [Some((x, shift)), step(-1), step(1)]
}

type Where = (u32, u64, u64);

/// The tiles one batch has resolved (present, or known missing from the L1),
/// with the last one found first: neighbouring lookups share tiles.
///
/// Kept for the thread's next batch on the same texture and cache (see
/// [`Buffers::keep_tiles_for`]) while the cache evicts nothing (so every
/// tile kept is still in it): a tile is then
/// taken from the L1 — a lock and a reference count, locked instructions —
/// once per thread rather than once per batch. A tile the L1 evicts is held
/// no longer than the thread's next batch, and counts against the L1's
/// budget until then.
#[derive(Default)]
struct BatchTiles {
    entries: Vec<(Where, Option<Arc<Tile>>)>,
    /// Per entry, the batch that last used it.
    seen: Vec<u32>,
    /// This batch, counted per thread.
    batch: u32,
    /// The cache, texture and eviction count the entries were resolved for.
    kept_for: Option<(u64, u64, u64)>,
    /// Entries from an earlier batch this one used: hits on the L1.
    reused: u64,
    /// Entries this batch used.
    used: usize,
    /// Whether an entry records a miss.
    missed: bool,
    last: std::cell::Cell<usize>,
    /// Positions in `entries`, kept once there are more than `LINEAR` (an
    /// incoherent batch, e.g. a ray tracer's, touches hundreds of tiles).
    index: HashMap<Where, usize, MixHash>,
}

/// Entries searched linearly before the index is used.
const LINEAR: usize = 16;

/// Entries kept between batches at most.
const KEEP_AT_MOST: usize = 4096;

impl BatchTiles {
    fn clear(&mut self) {
        self.entries.clear();
        self.seen.clear();
        self.index.clear();
        self.last.set(0);
        self.kept_for = None;
        self.missed = false;
    }

    /// The texture the entries were resolved for, if any.
    fn kept_texture(&self) -> Option<u64> {
        self.kept_for.map(|(_, texture, _)| texture)
    }

    /// Whether the entries are still those of tiles in `cache` (it has
    /// evicted nothing since they were resolved).
    fn still_valid(&self, cache: &TileCache) -> bool {
        self.kept_for
            .is_some_and(|(id, _, evictions)| id == cache.id() && evictions == cache.evictions())
    }

    /// Starts a batch: the entries of the last are kept when they were
    /// resolved for this cache and texture and the cache has evicted nothing
    /// since.
    fn begin(&mut self, cache: &TileCache, texture: u64) {
        let now = (cache.id(), texture, cache.evictions());
        if self.kept_for != Some(now) || self.entries.len() > KEEP_AT_MOST {
            self.clear();
            self.kept_for = Some(now);
        }
        self.batch = self.batch.wrapping_add(1);
        self.reused = 0;
        self.used = 0;
    }

    /// Ends a batch: its hits on kept tiles are counted, and entries are
    /// kept only when every one holds its tile (a failed batch may leave
    /// misses behind).
    fn end(&mut self, cache: &TileCache, ok: bool) {
        cache.count_hits(self.reused);
        if !ok || (self.missed && self.entries.iter().any(|e| e.1.is_none())) {
            self.clear();
        }
    }

    /// Notes that the batch uses entry `at` (a hit when an earlier one
    /// resolved it).
    #[inline]
    fn used(&mut self, at: usize) {
        if let Some(seen) = self.seen.get_mut(at)
            && *seen != self.batch
        {
            *seen = self.batch;
            self.reused += 1;
            self.used += 1;
        }
    }

    fn push(&mut self, want: Where, tile: Option<Arc<Tile>>) {
        self.missed |= tile.is_none();
        self.entries.push((want, tile));
        self.seen.push(self.batch);
        self.used += 1;
        let at = self.entries.len() - 1;
        if self.entries.len() > LINEAR {
            if self.index.is_empty() {
                for (k, (w, _)) in self.entries.iter().enumerate() {
                    self.index.insert(*w, k);
                }
            } else {
                self.index.insert(want, at);
            }
        }
        self.last.set(at);
    }

    fn used_this_batch(&self) -> usize {
        self.used
    }

    #[inline]
    fn find(&self, want: Where) -> Option<usize> {
        let last = self.last.get();
        if self.entries.get(last).is_some_and(|(k, _)| *k == want) {
            return Some(last);
        }
        let found = if self.entries.len() > LINEAR {
            *self.index.get(&want)?
        } else {
            self.entries.iter().position(|(k, _)| *k == want)?
        };
        self.last.set(found);
        Some(found)
    }

    /// Whether the tile is present, asking the L1 the first time (a miss is
    /// remembered and its key added to `missing`).
    #[inline]
    fn resolve(
        &mut self,
        want: Where,
        texture: u64,
        cache: &TileCache,
        missing: &mut Vec<TileKey>,
    ) -> bool {
        if let Some(at) = self.find(want) {
            self.used(at);
            return self.entries[at].1.is_some();
        }
        let key = TileKey {
            texture,
            level: want.0,
            x: want.1,
            y: want.2,
        };
        let tile = cache.get(&key);
        if tile.is_none() {
            missing.push(key);
        }
        let present = tile.is_some();
        self.push(want, tile);
        present
    }

    /// The entry of the tile when the batch or the L1 has it. Unlike
    /// [`BatchTiles::resolve`] an absence is neither remembered nor counted
    /// as a miss: the lookup then takes the general path, which alone
    /// decides what to fetch.
    #[inline]
    fn present(&mut self, want: Where, texture: u64, cache: &TileCache) -> Option<usize> {
        if let Some(at) = self.find(want) {
            self.used(at);
            return self.entries[at].1.is_some().then_some(at);
        }
        let key = TileKey {
            texture,
            level: want.0,
            x: want.1,
            y: want.2,
        };
        let tile = cache.get_present(&key)?;
        self.push(want, Some(tile));
        Some(self.entries.len() - 1)
    }

    /// The texels of a hot tile (one the batch holds whole).
    #[inline]
    fn hot(&self, hot: Hot, layout: &Pyramid) -> Option<HotTexels<'_>> {
        let tile = self.entries.get(hot.entry)?.1.as_ref()?;
        (tile.texels.len() >= layout.tile_bytes()).then(|| HotTexels {
            level: hot.level,
            ox: hot.ox,
            oy: hot.oy,
            scale: layout.scale(hot.level),
            origin: [hot.ox as f64, hot.oy as f64],
            side: layout.tile_side() as usize,
            side_f64: layout.tile_side() as f64,
            texels: &tile.texels[..],
            decoded: tile.decoded(),
            opaque: tile.opaque(),
        })
    }

    /// The row integrals of a hot tile, when made.
    #[inline]
    fn integrals_of(&self, hot: Hot) -> Option<&RowIntegrals> {
        self.entries.get(hot.entry)?.1.as_ref()?.integrals()
    }

    /// Makes the row integrals of a tile the batch holds, if it lacks them.
    fn integrate(&self, want: Where, cache: &TileCache) {
        if let Some(at) = self.find(want)
            && let Some(tile) = &self.entries[at].1
        {
            cache.integrate(tile);
        }
    }

    /// Counts `lookups` read from entry `at`'s tile while it was hot, and
    /// decodes its texels once they reach [`DECODE_AFTER_PER_PIXEL`] a pixel.
    fn serve(&self, at: usize, lookups: usize, cache: &TileCache) {
        if let Some((_, Some(tile))) = self.entries.get(at)
            && tile.serve(
                lookups as u64,
                DECODE_AFTER_PER_PIXEL * tile.texels.len() as u64 / 4,
            )
        {
            cache.decode(tile);
        }
    }

    /// A fetched tile takes the place of its miss.
    fn fill(&mut self, tile: Arc<Tile>) {
        let want = (tile.key.level, tile.key.x, tile.key.y);
        match self.find(want) {
            Some(at) => self.entries[at].1 = Some(tile),
            None => self.push(want, Some(tile)),
        }
    }
}

impl TileSource for BatchTiles {
    #[inline]
    fn tile(&self, level: u32, x: u64, y: u64) -> Option<&[u8]> {
        let at = self.find((level, x, y))?;
        self.entries[at].1.as_ref().map(|t| &t.texels[..])
    }

    #[inline]
    fn integrals(&self, level: u32, x: u64, y: u64) -> Option<&RowIntegrals> {
        let at = self.find((level, x, y))?;
        self.entries[at].1.as_ref()?.integrals()
    }
}
