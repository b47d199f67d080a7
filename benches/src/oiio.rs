//! OpenImageIO's TextureSystem on the same lookups, where it is installed
//! (`benches/scripts/install-oiio.sh`: Debian's `libopenimageio-dev`), so
//! that the filter study times it in the same run as vtex. Nothing here is
//! required: without OpenImageIO [`Oiio::find`] says why, and the study
//! quotes earlier figures instead.
//!
//! The program `benches/oiio/oiio_lookup.cpp` is compiled on first use (with
//! `c++` and `pkg-config OpenImageIO`) and run once per texture and mode;
//! lookups and results go through files.

use std::path::{Path, PathBuf};
use std::process::Command;

use vtex_client::Quad;
use vtex_client::bitmap::Image;
use vtex_client::colour::srgb_to_linear;
use vtex_client::tiling::WrapMode;

/// OpenImageIO's filtering modes, as `oiio_lookup` names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Nearest texel of one level.
    Closest,
    /// Bilinear on one level.
    Bilinear,
    /// Bilinear on two levels, blended.
    Trilinear,
    /// Anisotropic: bilinear probes along the major axis.
    Aniso,
    /// Its default: anisotropic with smart-bicubic probes.
    AnisoBicubic,
}

impl Mode {
    pub const ALL: [Mode; 5] = [
        Mode::Closest,
        Mode::Bilinear,
        Mode::Trilinear,
        Mode::Aniso,
        Mode::AnisoBicubic,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Mode::Closest => "closest",
            Mode::Bilinear => "bilinear",
            Mode::Trilinear => "trilinear",
            Mode::Aniso => "aniso",
            Mode::AnisoBicubic => "aniso-bicubic",
        }
    }
}

/// The compiled program.
#[derive(Debug)]
pub struct Oiio {
    exe: PathBuf,
    work: PathBuf,
}

/// One mode's run over a set of lookups.
#[derive(Debug)]
pub struct Timed {
    /// Median ns per lookup (9 runs of at least 30 ms, one thread, warm).
    pub ns: f64,
    /// Premultiplied linear RGBA per lookup, as vtex returns (OpenImageIO
    /// filters the file's stored, sRGB-encoded values; they are decoded
    /// here so that both are held to the same reference).
    pub linear: Vec<[f32; 4]>,
}

impl Oiio {
    /// Compiles `oiio_lookup` into `work` (when its source is newer than the
    /// program); an error says why OpenImageIO cannot be used.
    pub fn find(work: &Path) -> Result<Oiio, String> {
        let flags = Command::new("pkg-config")
            .args(["--cflags", "--libs", "OpenImageIO"])
            .output()
            .map_err(|e| format!("pkg-config: {e}"))?;
        if !flags.status.success() {
            return Err("pkg-config finds no OpenImageIO (libopenimageio-dev)".into());
        }
        let flags = String::from_utf8_lossy(&flags.stdout).into_owned();
        std::fs::create_dir_all(work).map_err(|e| format!("{}: {e}", work.display()))?;
        let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("oiio/oiio_lookup.cpp");
        let exe = work.join("oiio_lookup");
        let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
        if modified(&exe) < modified(&source) || modified(&exe).is_none() {
            let compiler = std::env::var("CXX").unwrap_or_else(|_| "c++".into());
            let out = Command::new(&compiler)
                .args(["-O2", "-std=c++17"])
                .arg(&source)
                .args(flags.split_whitespace())
                .arg("-o")
                .arg(&exe)
                .output()
                .map_err(|e| format!("{compiler}: {e}"))?;
            if !out.status.success() {
                return Err(format!(
                    "compiling {}: {}",
                    source.display(),
                    String::from_utf8_lossy(&out.stderr)
                ));
            }
        }
        Ok(Oiio {
            exe,
            work: work.to_owned(),
        })
    }

    /// The library's version, as its headers give it.
    pub fn version() -> String {
        Command::new("pkg-config")
            .args(["--modversion", "OpenImageIO"])
            .output()
            .ok()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
            .filter(|v| !v.is_empty())
            .unwrap_or_else(|| "unknown".into())
    }

    /// A tiled, mip-mapped texture of `image` named `name` (as maketx makes
    /// one: 64 × 64 tiles, box-filtered levels of the stored values, 8 bits).
    pub fn make_texture(&self, image: &Image, name: &str) -> Result<PathBuf, String> {
        let raw = self.work.join(format!("{name}.rgba"));
        let tx = self.work.join(format!("{name}.tx"));
        std::fs::write(&raw, &image.rgba).map_err(|e| format!("{}: {e}", raw.display()))?;
        let result = self.run(&[
            "make".as_ref(),
            raw.as_os_str(),
            image.width.to_string().as_ref(),
            image.height.to_string().as_ref(),
            tx.as_os_str(),
        ]);
        let _ = std::fs::remove_file(&raw);
        result.map(|_| tx)
    }

    /// Times `mode` on `batches` (each a 16 × 16 grid or a shuffled 256):
    /// each quad becomes its centre and the derivatives along its two edges
    /// from the first corner.
    pub fn time(
        &self,
        tx: &Path,
        mode: Mode,
        wrap: [WrapMode; 2],
        batches: &[Vec<Quad>],
    ) -> Result<Timed, String> {
        let mut records = Vec::new();
        for q in batches.iter().flatten() {
            let center = [0, 1].map(|k| 0.25 * (q[0][k] + q[1][k] + q[2][k] + q[3][k]));
            let dx = [q[1][0] - q[0][0], q[1][1] - q[0][1]];
            let dy = [q[3][0] - q[0][0], q[3][1] - q[0][1]];
            for v in [center[0], center[1], dx[0], dx[1], dy[0], dy[1]] {
                records.extend_from_slice(&(v as f32).to_le_bytes());
            }
        }
        let lookups = self.work.join("lookups.f32");
        let results = self.work.join("results.f32");
        std::fs::write(&lookups, &records).map_err(|e| format!("{}: {e}", lookups.display()))?;
        let wrap_name = |w: WrapMode| match w {
            WrapMode::Periodic => "periodic",
            WrapMode::Clamp => "clamp",
            WrapMode::Black => "black",
        };
        let stdout = self.run(&[
            "time".as_ref(),
            tx.as_os_str(),
            mode.name().as_ref(),
            wrap_name(wrap[0]).as_ref(),
            wrap_name(wrap[1]).as_ref(),
            lookups.as_os_str(),
            results.as_os_str(),
        ])?;
        let ns = stdout
            .lines()
            .find_map(|l| l.strip_prefix("ns_per_lookup "))
            .and_then(|v| v.trim().parse::<f64>().ok())
            .ok_or_else(|| format!("oiio_lookup printed no time: {stdout:?}"))?;
        let bytes = std::fs::read(&results).map_err(|e| format!("{}: {e}", results.display()))?;
        let floats: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let linear: Vec<[f32; 4]> = floats
            .chunks_exact(4)
            .map(|c| encoded_to_linear([c[0], c[1], c[2], c[3]]))
            .collect();
        if linear.len() != records.len() / 24 {
            return Err(format!(
                "{} results for {} lookups",
                linear.len(),
                records.len() / 24
            ));
        }
        Ok(Timed { ns, linear })
    }

    fn run(&self, args: &[&std::ffi::OsStr]) -> Result<String, String> {
        let out = Command::new(&self.exe)
            .args(args)
            .output()
            .map_err(|e| format!("{}: {e}", self.exe.display()))?;
        if !out.status.success() {
            return Err(format!(
                "oiio_lookup {:?}: {}",
                args.first(),
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    }
}

/// Premultiplied sRGB-encoded RGBA to premultiplied linear (the colour is
/// divided by alpha to decode it, as vtex's own decode does).
fn encoded_to_linear(p: [f32; 4]) -> [f32; 4] {
    let a = p[3].clamp(0.0, 1.0);
    if a.is_nan() || a <= 0.0 {
        return [0.0; 4];
    }
    let c = |v: f32| (srgb_to_linear((v / a).clamp(0.0, 1.0) as f64) as f32) * a;
    [c(p[0]), c(p[1]), c(p[2]), a]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoded_values_decode_as_vtex_decodes_texels() {
        for p in [
            [255u8, 128, 0, 255],
            [10, 20, 30, 40],
            [0, 0, 0, 0],
            [7, 7, 7, 7],
        ] {
            let want = vtex_client::colour::decode(p);
            let got = encoded_to_linear(p.map(|v| v as f32 / 255.0));
            for k in 0..4 {
                assert!(
                    (got[k] - want[k]).abs() < 2e-3,
                    "{p:?}: {got:?} vs {want:?}"
                );
            }
        }
    }
}
