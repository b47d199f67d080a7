//! The elliptical weighted average (Heckbert's EWA, the RenderMan default):
//! the quad's two half-axes `J = [a/2, b/2]` give the ellipse
//! `dᵀ Σ⁻¹ d ≤ 1` with `Σ = J Jᵀ`, whose smaller eigenvalue is raised to
//! `λ₁ / max_anisotropy²` (the cap widens, it never adds texels without
//! bound), and both eigenvalues are raised to at least one texel² (the
//! reconstruction: a magnified texture is interpolated smoothly over the
//! texels around the centre, not shown as blocks, as Heckbert's EWA does by
//! adding 1). Each texel centre inside weighs `exp(−2 r²) − exp(−2)`, which
//! falls to zero at the rim.
//!
//! Work is bounded by the ellipse's area plus its rows, at the level where
//! its widened minor axis spans one to two texels.

use super::texels;
use crate::colour::decode;
use crate::footprint::Footprint;
use crate::pyramid::Pyramid;
use crate::source::{self, Plan, TileSource, Window};
use vtex_proto::tiling::{Layout, TexelRect};

/// Smallest variance (texel²) along any axis: the reconstruction's radius.
const RECONSTRUCTION: f64 = 1.0;
/// Falloff: a weight of `exp(−ALPHA r²)`.
const ALPHA: f64 = 2.0;

/// An ellipse in texels of one level.
#[derive(Clone, Copy, Debug)]
pub struct Ellipse {
    level: u32,
    center: [f64; 2],
    /// `r² = a dx² + b dx dy + c dy²`.
    conic: [f64; 3],
    /// The texels whose centres may lie inside.
    rect: TexelRect,
}

pub(super) fn ellipse(fp: &Footprint, layout: &Pyramid) -> Ellipse {
    let level = fp.level;
    let center = texels(layout, level, fp.center);
    let a = texels(layout, level, fp.major);
    let b = texels(layout, level, fp.minor);
    // Σ = J Jᵀ with half-axes.
    let mut p = 0.25 * (a[0] * a[0] + b[0] * b[0]);
    let mut q = 0.25 * (a[0] * a[1] + b[0] * b[1]);
    let mut r = 0.25 * (a[1] * a[1] + b[1] * b[1]);
    let mean = 0.5 * (p + r);
    let spread = (0.25 * (p - r) * (p - r) + q * q).sqrt();
    let (big, small) = (mean + spread, (mean - spread).max(0.0));
    let floor = big / (fp.max_anisotropy * fp.max_anisotropy);
    if small < floor && big > small {
        // Raise the small eigenvalue along its eigenvector: Σ += k (λ₁I − Σ).
        let k = (floor - small) / (big - small);
        p += k * (big - p);
        q -= k * q;
        r += k * (big - r);
    }
    // Raise the eigenvalues to the reconstruction's: all of Σ when the
    // larger is below it, else the smaller along its eigenvector.
    let (big, small) = {
        let mean = 0.5 * (p + r);
        let spread = (0.25 * (p - r) * (p - r) + q * q).sqrt();
        (mean + spread, (mean - spread).max(0.0))
    };
    if !(big >= RECONSTRUCTION) {
        (p, q, r) = (RECONSTRUCTION, 0.0, RECONSTRUCTION);
    } else if small < RECONSTRUCTION && big > small {
        let k = (RECONSTRUCTION - small) / (big - small);
        p += k * (big - p);
        q -= k * q;
        r += k * (big - r);
    }
    let det = p * r - q * q;
    let conic = if det.is_finite() && det > 0.0 {
        [r / det, -2.0 * q / det, p / det]
    } else {
        // Not reachable for a finite footprint (det ≈ λ₁λ₂ ≥ RECONSTRUCTION²); a
        // unit disc keeps the result defined regardless.
        [1.0, 0.0, 1.0]
    };
    // Texel centres (i + ½) within the bounding box ±(√Σxx, √Σyy).
    let (hx, hy) = (p.sqrt(), r.sqrt());
    let rect = TexelRect {
        x0: Layout::texel_index(center[0] - hx - 0.5),
        y0: Layout::texel_index(center[1] - hy - 0.5),
        x1: Layout::texel_index(center[0] + hx - 0.5).saturating_add(2),
        y1: Layout::texel_index(center[1] + hy - 0.5).saturating_add(2),
    };
    Ellipse {
        level,
        center,
        conic,
        rect,
    }
}

impl Ellipse {
    /// Level, centre, conic and bounding texels (for tests).
    #[cfg(test)]
    pub(super) fn parts(&self) -> (u32, [f64; 2], [f64; 3], TexelRect) {
        (self.level, self.center, self.conic, self.rect)
    }

    /// Calls `f(j, i0, i1)` for each row `j` whose texel centres `i0..i1`
    /// may lie inside (a superset by at most the rounding at each end).
    fn spans(&self, mut f: impl FnMut(i64, i64, i64)) {
        let [ca, cb, cc] = self.conic;
        for j in self.rect.y0..self.rect.y1 {
            let dy = j as f64 + 0.5 - self.center[1];
            // Solve ca dx² + cb dy dx + (cc dy² − 1) < 0 for the row's span.
            let (lin, cst) = (cb * dy, cc * dy * dy - 1.0);
            let disc = lin * lin - 4.0 * ca * cst;
            if disc <= 0.0 {
                continue;
            }
            let root = disc.sqrt();
            let lo = (-lin - root) / (2.0 * ca) + self.center[0] - 0.5;
            let hi = (-lin + root) / (2.0 * ca) + self.center[0] - 0.5;
            let i0 = Layout::texel_index(lo).saturating_add(1).max(self.rect.x0);
            let i1 = Layout::texel_index(hi).saturating_add(1).min(self.rect.x1);
            if i0 < i1 {
                f(j, i0, i1);
            }
        }
    }

    /// One tile when the bounding box fits one (as [`Window::new`] reads
    /// it); otherwise the tiles holding each row's span, read texel by texel.
    pub(super) fn touch(&self, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        if let Plan::One { x, y, .. } = source::plan(layout, self.level, self.rect) {
            return f(self.level, x, y);
        }
        self.spans(|j, i0, i1| {
            let row = TexelRect {
                x0: i0,
                y0: j,
                x1: i1,
                y1: j + 1,
            };
            for (x, y) in layout.tiles_covering(self.level, row).iter() {
                f(self.level, x, y);
            }
        });
        let (i, j) = self.nearest();
        let unit = TexelRect {
            x0: i,
            y0: j,
            x1: i.saturating_add(1),
            y1: j.saturating_add(1),
        };
        for (x, y) in layout.tiles_covering(self.level, unit).iter() {
            f(self.level, x, y);
        }
    }

    /// The texel under the centre: the answer when no texel centre lies
    /// inside (a point lookup between four centres, at the deepest level).
    fn nearest(&self) -> (i64, i64) {
        (
            Layout::texel_index(self.center[0]),
            Layout::texel_index(self.center[1]),
        )
    }

    pub(super) fn eval<S: TileSource + ?Sized>(&self, layout: &Pyramid, src: &S) -> [f32; 4] {
        let window = Window::new(layout, self.level, self.rect, src);
        let [ca, cb, cc] = self.conic;
        let rim = (-ALPHA).exp();
        let mut sum = [0.0f64; 4];
        let mut total = 0.0f64;
        self.spans(|j, i0, i1| {
            let dy = j as f64 + 0.5 - self.center[1];
            let (lin, quad) = (cb * dy, cc * dy * dy);
            for i in i0..i1 {
                let dx = i as f64 + 0.5 - self.center[0];
                let r2 = ca * dx * dx + lin * dx + quad;
                if r2 >= 1.0 {
                    continue;
                }
                let w = (-ALPHA * r2).exp() - rim;
                let p = decode(window.texel(i, j));
                for k in 0..4 {
                    sum[k] += w * p[k] as f64;
                }
                total += w;
            }
        });
        if !(total > 0.0 && total.is_finite()) {
            let (i, j) = self.nearest();
            return decode(window.texel(i, j));
        }
        sum.map(|s| (s / total) as f32)
    }
}
