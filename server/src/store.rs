//! The texture store: SVG files under one root, parsed once, named by content.
//!
//! A texture is opened by a name relative to the root. The name may not leave
//! the root: no absolute paths, no `..`, and no symlink whose target lies
//! outside. The file is parsed once per version on disk (its size, mtime,
//! ctime and inode); its id hashes the file's bytes together with everything
//! else that changes its pixels, so a changed file gets a new id and the tiles
//! of the old one are never served for it.

use std::collections::HashMap;
use std::io::Read;
use std::path::{Component, Path, PathBuf};
use std::sync::{Arc, Mutex};

use vtex_proto::tiling::{Layout, LayoutError, WrapMode};

use crate::config::Config;
use crate::raster::RASTER_VERSION;
use crate::scene::Scene;
use crate::source::{self, SourcePaths};

/// The root attribute naming a texture's default wrap modes, u then v
/// (`data-vtex-wrap="periodic clamp"`); without it both axes clamp.
pub const WRAP_ATTRIBUTE: &str = "data-vtex-wrap";

/// Why a texture cannot be opened.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("texture name {0:?} must be a relative path without '..' inside the texture root")]
    BadName(String),
    #[error("texture {0:?} resolves outside the texture root")]
    OutsideRoot(String),
    #[error("texture {0:?} is not an .svg or .svgz file")]
    NotSvg(String),
    #[error("texture {0:?} not found under the texture root")]
    NotFound(String),
    #[error("texture {name:?} is {bytes} bytes, more than the limit of {limit}")]
    TooLarge {
        name: String,
        bytes: u64,
        limit: u64,
    },
    #[error("texture {name:?} could not be read: {source}")]
    Io {
        name: String,
        source: std::io::Error,
    },
    #[error("texture {name:?} is not valid SVG: {reason}")]
    Malformed { name: String, reason: String },
    #[error("texture {name:?} cannot be tiled: {source}")]
    Layout { name: String, source: LayoutError },
    #[error("no open texture has id {0:016x}; open it (again) by name")]
    UnknownId(u64),
}

/// Render settings every texture of a daemon shares.
#[derive(Clone, Copy, Debug)]
pub struct TileSettings {
    pub tile_size: u32,
    pub gutter: u32,
    pub max_level: u32,
    pub supersample: u32,
}

/// One version of one file on disk, parsed.
#[derive(Debug)]
struct ParsedFile {
    stamp: FileStamp,
    content: blake3::Hash,
    tree: Arc<usvg::Tree>,
    scene: Arc<Scene>,
    default_wrap: [WrapMode; 2],
    file_bytes: u64,
}

/// What identifies a version of a file on disk without reading it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct FileStamp {
    len: u64,
    mtime: (i64, i64),
    ctime: (i64, i64),
    inode: u64,
}

/// An opened texture: a parsed SVG with its addressing.
#[derive(Debug)]
pub struct Texture {
    pub id: u64,
    pub name: String,
    pub layout: Layout,
    pub tree: Arc<usvg::Tree>,
    pub scene: Arc<Scene>,
    /// Size of the file as stored.
    pub file_bytes: u64,
    /// Tiles are rasterised this many levels finer and averaged down.
    pub supersample: u32,
    /// The file version this texture was made from; textures of a replaced
    /// version are dropped from the store.
    file: Arc<ParsedFile>,
}

/// All textures the daemon has opened.
#[derive(Debug)]
pub struct TextureStore {
    root: PathBuf,
    settings: TileSettings,
    max_file_bytes: u64,
    /// Per canonical path, the latest parsed version; the async mutex makes
    /// concurrent opens of one changed file parse it once.
    files: Mutex<HashMap<PathBuf, FileSlot>>,
    by_id: dashmap::DashMap<u64, Arc<Texture>>,
}

/// A file's latest parse, behind the lock its opens take.
type FileSlot = Arc<tokio::sync::Mutex<Option<Arc<ParsedFile>>>>;

impl TextureStore {
    /// A store over `config.texture_root`, which must exist.
    pub fn new(config: &Config) -> std::io::Result<TextureStore> {
        let root = config.texture_root.canonicalize().map_err(|e| {
            std::io::Error::new(
                e.kind(),
                format!("texture root {}: {e}", config.texture_root.display()),
            )
        })?;
        Ok(TextureStore {
            root,
            settings: TileSettings {
                tile_size: config.tile_size,
                gutter: config.gutter,
                max_level: config.max_level,
                supersample: config.supersample.min(crate::raster::MAX_SUPERSAMPLE_LOG2),
            },
            max_file_bytes: config.max_file_bytes,
            files: Mutex::default(),
            by_id: dashmap::DashMap::new(),
        })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Textures currently open.
    pub fn len(&self) -> usize {
        self.by_id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.by_id.is_empty()
    }

    /// The open texture with this id.
    pub fn get(&self, id: u64) -> Result<Arc<Texture>, StoreError> {
        self.by_id
            .get(&id)
            .map(|t| t.clone())
            .ok_or(StoreError::UnknownId(id))
    }

    /// Opens a texture by name, parsing it if it is new or changed on disk.
    /// `wrap` overrides the file's default wrap modes per axis.
    pub async fn open(
        &self,
        name: &str,
        wrap: [Option<WrapMode>; 2],
    ) -> Result<Arc<Texture>, StoreError> {
        let path = self.resolve(name)?;
        let slot = {
            let mut files = self.files.lock().unwrap_or_else(|p| p.into_inner());
            files.entry(path.clone()).or_default().clone()
        };
        let mut latest = slot.lock().await;
        let stamp = stamp_of(name, &path)?;
        let file = match latest.as_ref() {
            Some(file) if file.stamp == stamp => file.clone(),
            previous => {
                let max_bytes = self.max_file_bytes;
                let (owned_name, owned_path) = (name.to_owned(), path.clone());
                let parsed = tokio::task::spawn_blocking(move || {
                    parse_file(&owned_name, &owned_path, stamp, max_bytes)
                })
                .await
                .map_err(|e| StoreError::Malformed {
                    name: name.to_owned(),
                    reason: format!("parser failed: {e}"),
                })??;
                let parsed = Arc::new(parsed);
                if let Some(old) = previous {
                    let old = old.clone();
                    self.by_id
                        .retain(|_, texture| !Arc::ptr_eq(&texture.file, &old));
                    tracing::info!(name, "texture changed on disk; dropped its old ids");
                }
                *latest = Some(parsed.clone());
                parsed
            }
        };
        drop(latest);
        let wrap = [
            wrap[0].unwrap_or(file.default_wrap[0]),
            wrap[1].unwrap_or(file.default_wrap[1]),
        ];
        let id = texture_id(&file.content, &self.settings, wrap);
        if let Some(texture) = self.by_id.get(&id) {
            return Ok(texture.clone());
        }
        let size = file.tree.size();
        let layout = Layout::new(
            size.width() as f64,
            size.height() as f64,
            self.settings.tile_size,
            self.settings.gutter,
            self.settings.max_level,
            wrap,
        )
        .map_err(|source| StoreError::Layout {
            name: name.to_owned(),
            source,
        })?;
        let texture = Arc::new(Texture {
            id,
            name: name.to_owned(),
            layout,
            tree: file.tree.clone(),
            scene: file.scene.clone(),
            file_bytes: file.file_bytes,
            supersample: self.settings.supersample,
            file: file.clone(),
        });
        tracing::info!(
            name,
            id = format_args!("{id:016x}"),
            ?wrap,
            "texture opened"
        );
        Ok(self.by_id.entry(id).or_insert(texture).clone())
    }

    /// The canonical path of a texture name, refused if it could leave the root.
    fn resolve(&self, name: &str) -> Result<PathBuf, StoreError> {
        let relative = Path::new(name);
        let plain = !name.is_empty()
            && !name.contains('\0')
            && !name.contains('\\')
            && relative
                .components()
                .all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
        if !plain {
            return Err(StoreError::BadName(name.to_owned()));
        }
        let extension = relative
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if !matches!(extension.as_deref(), Some("svg" | "svgz")) {
            return Err(StoreError::NotSvg(name.to_owned()));
        }
        let path = self
            .root
            .join(relative)
            .canonicalize()
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::NotFound => StoreError::NotFound(name.to_owned()),
                _ => StoreError::Io {
                    name: name.to_owned(),
                    source: e,
                },
            })?;
        if !path.starts_with(&self.root) {
            return Err(StoreError::OutsideRoot(name.to_owned()));
        }
        Ok(path)
    }
}

/// The content-derived id: the file's hash and every setting that changes pixels.
fn texture_id(content: &blake3::Hash, settings: &TileSettings, wrap: [WrapMode; 2]) -> u64 {
    let mut hasher = blake3::Hasher::new();
    hasher.update(b"vtex texture id v1\0");
    hasher.update(&RASTER_VERSION.to_le_bytes());
    hasher.update(content.as_bytes());
    hasher.update(&settings.tile_size.to_le_bytes());
    hasher.update(&settings.gutter.to_le_bytes());
    hasher.update(wrap[0].name().as_bytes());
    hasher.update(b"/");
    hasher.update(wrap[1].name().as_bytes());
    if settings.supersample > 0 {
        // Other pixels; ids of plain tiles stay as they were.
        hasher.update(b"/supersample");
        hasher.update(&settings.supersample.to_le_bytes());
    }
    let digest = hasher.finalize();
    let mut id = [0u8; 8];
    id.copy_from_slice(&digest.as_bytes()[..8]);
    u64::from_le_bytes(id)
}

fn stamp_of(name: &str, path: &Path) -> Result<FileStamp, StoreError> {
    use std::os::unix::fs::MetadataExt;
    let meta = std::fs::metadata(path).map_err(|source| StoreError::Io {
        name: name.to_owned(),
        source,
    })?;
    if !meta.is_file() {
        return Err(StoreError::NotSvg(name.to_owned()));
    }
    Ok(FileStamp {
        len: meta.len(),
        mtime: (meta.mtime(), meta.mtime_nsec()),
        ctime: (meta.ctime(), meta.ctime_nsec()),
        inode: meta.ino(),
    })
}

/// Reads, decompresses and parses one file: blocking work.
fn parse_file(
    name: &str,
    path: &Path,
    stamp: FileStamp,
    max_bytes: u64,
) -> Result<ParsedFile, StoreError> {
    let io = |source| StoreError::Io {
        name: name.to_owned(),
        source,
    };
    let too_large = |bytes| StoreError::TooLarge {
        name: name.to_owned(),
        bytes,
        limit: max_bytes,
    };
    let malformed = |reason: String| StoreError::Malformed {
        name: name.to_owned(),
        reason,
    };
    if stamp.len > max_bytes {
        return Err(too_large(stamp.len));
    }
    let mut raw = Vec::with_capacity(stamp.len as usize);
    std::fs::File::open(path)
        .map_err(io)?
        .take(max_bytes + 1)
        .read_to_end(&mut raw)
        .map_err(io)?;
    if raw.len() as u64 > max_bytes {
        return Err(too_large(raw.len() as u64));
    }
    let content = blake3::hash(&raw);
    let file_bytes = raw.len() as u64;
    let xml = if raw.starts_with(&[0x1f, 0x8b]) {
        // Bounded: a small .svgz may claim gigabytes.
        let mut out = Vec::new();
        flate2::read::GzDecoder::new(raw.as_slice())
            .take(max_bytes + 1)
            .read_to_end(&mut out)
            .map_err(|e| malformed(format!("bad gzip data: {e}")))?;
        if out.len() as u64 > max_bytes {
            return Err(too_large(out.len() as u64));
        }
        out
    } else {
        raw
    };
    let text = std::str::from_utf8(&xml).map_err(|e| malformed(format!("not UTF-8: {e}")))?;
    let parse = |text| {
        let options = roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        };
        roxmltree::Document::parse_with_options(text, options).map_err(|e| malformed(e.to_string()))
    };
    let first = parse(text)?;
    // Paths f32 cannot hold are rewritten around an anchor, then parsed again.
    let recentred = source::recentre(text, &first);
    let doc = match &recentred {
        Some(text) => parse(text)?,
        None => first,
    };
    let default_wrap = match doc.root_element().attribute(WRAP_ATTRIBUTE) {
        None => [WrapMode::Clamp; 2],
        Some(value) => parse_wrap_attribute(value).ok_or_else(|| {
            malformed(format!(
                "{WRAP_ATTRIBUTE}={value:?}: expected two of periodic, clamp, black"
            ))
        })?,
    };
    let tree =
        usvg::Tree::from_xmltree(&doc, &parse_options()).map_err(|e| malformed(e.to_string()))?;
    let scene = Scene::build(&tree, &SourcePaths::read(&doc));
    let size = tree.size();
    tracing::debug!(
        name,
        width = size.width(),
        height = size.height(),
        items = scene.items.len(),
        precise_paths = scene.precise_paths,
        "parsed"
    );
    if scene.fallbacks > 0 {
        tracing::info!(
            name,
            fallbacks = scene.fallbacks,
            "parts drawn by resvg (exact at moderate levels only)"
        );
    }
    Ok(ParsedFile {
        stamp,
        content,
        tree: Arc::new(tree),
        scene: Arc::new(scene),
        default_wrap,
        file_bytes,
    })
}

fn parse_wrap_attribute(value: &str) -> Option<[WrapMode; 2]> {
    let mut modes = value.split_whitespace().map(WrapMode::parse);
    match (modes.next(), modes.next(), modes.next()) {
        (Some(Some(u)), None, None) => Some([u, u]),
        (Some(Some(u)), Some(Some(v)), None) => Some([u, v]),
        _ => None,
    }
}

/// The font every texture's text is set in: bundled, so a machine without
/// fonts renders text the same (DejaVu Sans; licence in `server/fonts`).
const FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
pub const FONT_FAMILY: &str = "DejaVu Sans";

fn fonts() -> Arc<usvg::fontdb::Database> {
    static FONTS: std::sync::OnceLock<Arc<usvg::fontdb::Database>> = std::sync::OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut db = usvg::fontdb::Database::new();
            db.load_font_data(FONT.to_vec());
            db.set_serif_family(FONT_FAMILY);
            db.set_sans_serif_family(FONT_FAMILY);
            db.set_cursive_family(FONT_FAMILY);
            db.set_fantasy_family(FONT_FAMILY);
            db.set_monospace_family(FONT_FAMILY);
            Arc::new(db)
        })
        .clone()
}

/// Parsing options: text is set in the bundled font whatever family it asks
/// for; a texture may embed images as data URLs, but may not make the daemon
/// read files by reference (they could lie outside the root).
fn parse_options() -> usvg::Options<'static> {
    usvg::Options {
        resources_dir: None,
        font_family: FONT_FAMILY.to_owned(),
        fontdb: fonts(),
        image_href_resolver: usvg::ImageHrefResolver {
            resolve_data: usvg::ImageHrefResolver::default_data_resolver(),
            resolve_string: Box::new(|href, _| {
                tracing::warn!(href, "external image reference ignored");
                None
            }),
        },
        ..usvg::Options::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_attribute() {
        assert_eq!(
            parse_wrap_attribute("periodic clamp"),
            Some([WrapMode::Periodic, WrapMode::Clamp])
        );
        assert_eq!(parse_wrap_attribute(" black "), Some([WrapMode::Black; 2]));
        assert_eq!(parse_wrap_attribute("periodic clamp black"), None);
        assert_eq!(parse_wrap_attribute("mirror"), None);
        assert_eq!(parse_wrap_attribute(""), None);
    }

    #[test]
    fn ids_depend_on_settings_and_wrap() {
        let content = blake3::hash(b"<svg/>");
        let s = TileSettings {
            tile_size: 256,
            gutter: 4,
            max_level: 24,
            supersample: 0,
        };
        let a = texture_id(&content, &s, [WrapMode::Periodic, WrapMode::Clamp]);
        assert_eq!(
            a,
            texture_id(&content, &s, [WrapMode::Periodic, WrapMode::Clamp])
        );
        assert_ne!(
            a,
            texture_id(&content, &s, [WrapMode::Clamp, WrapMode::Clamp])
        );
        assert_ne!(
            a,
            texture_id(
                &content,
                &TileSettings { gutter: 2, ..s },
                [WrapMode::Periodic, WrapMode::Clamp]
            )
        );
        assert_ne!(
            a,
            texture_id(
                &blake3::hash(b"<svg />"),
                &s,
                [WrapMode::Periodic, WrapMode::Clamp]
            )
        );
        assert_ne!(
            a,
            texture_id(
                &content,
                &TileSettings {
                    supersample: 2,
                    ..s
                },
                [WrapMode::Periodic, WrapMode::Clamp]
            )
        );
        // max_level changes what is served, not pixels.
        assert_eq!(
            a,
            texture_id(
                &content,
                &TileSettings { max_level: 3, ..s },
                [WrapMode::Periodic, WrapMode::Clamp]
            )
        );
    }
}
