//! Output files: SVG with a scaled-back `viewBox`, and supersampled PNG.

use std::path::Path;

use anyhow::{anyhow, Context, Result};
use plotters::backend::{BitMapBackend, DrawingBackend, RGBPixel, SVGBackend};
use plotters::drawing::{DrawingAreaErrorKind, IntoDrawingArea};

use super::font::ensure_font;
use super::render::render;
use super::scene::Scene;

/// Internal resolution of SVG output relative to its nominal size.
const SVG_SCALE: u32 = 4;
/// Largest PNG supersampling factor (per axis).
const MAX_SUPERSAMPLE: u32 = 3;
/// Budget for the supersampled PNG buffer, in bytes.
const SUPERSAMPLE_BUDGET: u64 = 96 << 20;

/// The kind of backend a scene is rendered to; text placement differs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Output {
    Svg,
    Bitmap,
}

pub(super) fn write_scene(scene: &Scene, dir: &Path, stem: &str, png: bool) -> Result<()> {
    ensure_font()?;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("creating figure directory {}", dir.display()))?;
    let svg_path = dir.join(format!("{stem}.svg"));
    write_svg(scene, &svg_path).with_context(|| format!("writing {}", svg_path.display()))?;
    if png {
        let png_path = dir.join(format!("{stem}.png"));
        write_png(scene, &png_path).with_context(|| format!("writing {}", png_path.display()))?;
    }
    Ok(())
}

fn write_svg(scene: &Scene, path: &Path) -> Result<()> {
    let (w, h) = scene.size;
    let k = SVG_SCALE;
    let mut svg = String::new();
    {
        let area = SVGBackend::with_string(&mut svg, (w * k, h * k)).into_drawing_area();
        render(scene, &area, Output::Svg, f64::from(k))?;
        area.present().map_err(drawing_error)?;
    }
    // plotters writes integer coordinates; the drawing is made on a canvas
    // `SVG_SCALE` times larger and the nominal size set back via the
    // viewBox, which gives sub-pixel precision for smooth curves.
    let big = format!("<svg width=\"{}\" height=\"{}\" viewBox=", w * k, h * k);
    let nominal = format!("<svg width=\"{w}\" height=\"{h}\" viewBox=");
    let svg = match svg.strip_prefix(big.as_str()) {
        Some(rest) => format!("{nominal}{rest}"),
        None => svg,
    };
    std::fs::write(path, svg.as_bytes()).map_err(anyhow::Error::from)
}

fn write_png(scene: &Scene, path: &Path) -> Result<()> {
    let (w, h) = scene.size;
    let k = supersample_factor(w, h);
    let (bw, bh) = (w * k, h * k);
    let mut big = vec![0xffu8; 3 * bw as usize * bh as usize];
    {
        let backend = BitMapBackend::<RGBPixel>::with_buffer_and_format(&mut big, (bw, bh))
            .map_err(|e| anyhow!("creating the raster canvas: {e}"))?;
        let area = backend.into_drawing_area();
        render(scene, &area, Output::Bitmap, f64::from(k))?;
        area.present().map_err(drawing_error)?;
    }
    let small = downsample(&big, bw as usize, bh as usize, k as usize);
    let mut backend = BitMapBackend::new(path, (w, h));
    backend
        .blit_bitmap((0, 0), (w, h), &small)
        .map_err(|e| anyhow!("{e}"))?;
    backend.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

fn supersample_factor(w: u32, h: u32) -> u32 {
    let mut k = MAX_SUPERSAMPLE;
    while k > 1 && 3 * u64::from(w * k) * u64::from(h * k) > SUPERSAMPLE_BUDGET {
        k -= 1;
    }
    k
}

/// Box-filters an RGB image of `w × h` pixels down by `k` in each direction.
fn downsample(src: &[u8], w: usize, h: usize, k: usize) -> Vec<u8> {
    if k <= 1 {
        return src.to_vec();
    }
    let (sw, sh) = (w / k, h / k);
    let mut out = vec![0u8; 3 * sw * sh];
    let n = (k * k) as u32;
    for y in 0..sh {
        for x in 0..sw {
            let mut acc = [0u32; 3];
            for dy in 0..k {
                let row = (y * k + dy) * w;
                for dx in 0..k {
                    let i = 3 * (row + x * k + dx);
                    acc[0] += u32::from(src[i]);
                    acc[1] += u32::from(src[i + 1]);
                    acc[2] += u32::from(src[i + 2]);
                }
            }
            let o = 3 * (y * sw + x);
            for c in 0..3 {
                out[o + c] = ((acc[c] + n / 2) / n) as u8;
            }
        }
    }
    out
}

pub(super) fn drawing_error<E: std::error::Error + Send + Sync>(
    e: DrawingAreaErrorKind<E>,
) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}
