//! The bitmap baseline of a vector texture: one large rasterisation of the
//! SVG (what a texture tool would be given), mip-mapped in linear light and
//! cut into the contract's tiles, all resident in an in-process cache, so
//! the client's own batch and filter code reads it.

use std::sync::Arc;
use std::time::{Duration, Instant};

use vtex_client::Texture;
use vtex_client::bitmap::{self, Image};
use vtex_client::cache::TileCache;
use vtex_client::tiling::Layout;
use vtexd::raster::{Renderer, render_region};

/// A bitmap pyramid ready to be read.
#[derive(Debug)]
pub struct Bitmap {
    pub texture: Texture,
    /// Holds every tile of every level.
    pub cache: TileCache,
    /// Size of the finest level.
    pub size: (u64, u64),
    /// The pyramid's texels, gutters included (what a tiled, uncompressed
    /// texture file holds).
    pub bytes: u64,
    /// Rasterising, mip-mapping and cutting it.
    pub build_time: Duration,
}

/// Largest rasterisation drawn in one window: the whole level at once, as a
/// texture tool would draw it (thin strokes as tiny-skia's hairlines, with
/// no neighbouring tile to agree with). Past it, strips of `STRIP_ROWS`.
const WHOLE_LEVEL_BYTES: u64 = 1 << 30;
const STRIP_ROWS: u64 = 512;

/// `width` × `height` texels of `svg` (with `width` = tile size × 2^k), the
/// whole canvas squeezed into them when their aspect differs from the
/// canvas's (8192 × 8192 of a 2:1 map: twice the texels along v). The SVG is
/// rasterised at the first level holding at least that many texels on each
/// axis and averaged down in linear light.
pub fn bitmap(
    svg: &vtexd::store::Texture,
    id: u64,
    width: u64,
    height: u64,
) -> Result<Bitmap, String> {
    build(svg, id, width, height, false).map(|(bitmap, _)| bitmap)
}

/// [`bitmap`], and the finest level's image it was cut from (to be given to
/// another texture system).
pub fn bitmap_and_image(
    svg: &vtexd::store::Texture,
    id: u64,
    width: u64,
    height: u64,
) -> Result<(Bitmap, Image), String> {
    match build(svg, id, width, height, true)? {
        (bitmap, Some(image)) => Ok((bitmap, image)),
        (_, None) => Err("the image was not kept".into()),
    }
}

fn build(
    svg: &vtexd::store::Texture,
    id: u64,
    width: u64,
    height: u64,
    keep_image: bool,
) -> Result<(Bitmap, Option<Image>), String> {
    let started = Instant::now();
    let layout = svg.layout;
    let tile = layout.tile_size() as u64;
    if width < tile
        || !(width / tile).is_power_of_two()
        || !width.is_multiple_of(tile)
        || height == 0
    {
        return Err(format!(
            "a bitmap is tile size ({tile}) × 2^k wide, not {width}"
        ));
    }
    let finest_level = (width / tile).trailing_zeros();
    let render_level = (0..=layout.max_level())
        .find(|&l| {
            let s = layout.level_size(l);
            s.width >= width && s.height >= height
        })
        .ok_or_else(|| format!("{width} × {height} is finer than the texture's levels"))?;
    let rendered = layout.level_size(render_level);
    let (fx, fy) = (rendered.width / width, rendered.height / height);
    if fx * width != rendered.width || fy * height != rendered.height {
        return Err(format!(
            "{width} × {height} does not divide level {render_level} ({} × {})",
            rendered.width, rendered.height
        ));
    }
    let mut rgba = Vec::with_capacity((width * height * 4) as usize);
    let strip = if rendered.width * rendered.height * 4 <= WHOLE_LEVEL_BYTES {
        rendered.height
    } else {
        STRIP_ROWS.max(fy).min(rendered.height) / fy * fy
    };
    let mut y = 0;
    while y < rendered.height {
        let rows = strip.min(rendered.height - y);
        let pixmap = render_region(
            Renderer::Scene,
            svg,
            render_level,
            (0, y),
            (rendered.width as u32, rows as u32),
        )
        .map_err(|e| e.to_string())?;
        let image = Image {
            width: rendered.width,
            height: rows,
            rgba: pixmap.take(),
        };
        let shrunk = bitmap::shrink(&image, fx, fy).map_err(|e| e.to_string())?;
        rgba.extend_from_slice(&shrunk.rgba);
        y += rows;
    }
    // The bitmap's own canvas: one unit per texel, so its levels are
    // `width` × `height` and halvings of it.
    let own = Layout::new(
        width as f64,
        height as f64,
        layout.tile_size(),
        layout.gutter(),
        finest_level,
        layout.wrap(),
    )
    .map_err(|e| e.to_string())?;
    let image = Image {
        width,
        height,
        rgba,
    };
    let kept = keep_image.then(|| image.clone());
    let tiles = bitmap::pyramid_tiles(&own, id, image).map_err(|e| e.to_string())?;
    let bytes = tiles.iter().map(|t| t.texels.len() as u64).sum();
    let cache = TileCache::new(u64::MAX / 2);
    for t in tiles {
        cache.insert(Arc::clone(&t));
    }
    let bitmap = Bitmap {
        texture: Texture::new(id, format!("bitmap {width}x{height}"), own),
        cache,
        size: (width, height),
        bytes,
        build_time: started.elapsed(),
    };
    Ok((bitmap, kept))
}
