//! `pacc-snapshots`: renders the snapshots a `pacc-sim --snapshots FILE` run recorded into one
//! numbered strip (like the paper's Fig. 4), offscreen ([`pacc_sim::render`]).
use anyhow::{Context, Result};
use clap::Parser;
use pacc_sim::render::{read_states, Frames, TEAM_VIEW};
use std::path::PathBuf;

/// Render a run's snapshots into a numbered strip.
#[derive(Parser, Debug)]
#[command(name = "pacc-snapshots", version)]
struct Cli {
    /// The snapshots file written by `pacc-sim --snapshots`.
    input: PathBuf,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    /// Width of one frame.
    #[arg(long, default_value_t = 480)]
    width: u32,
    /// Height of one frame.
    #[arg(long, default_value_t = 360)]
    height: u32,
}

/// 5 × 7 bitmaps of the digits, one row per byte (low 5 bits, leftmost pixel = bit 4).
const DIGITS: [[u8; 7]; 10] = [
    [0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e],
    [0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e],
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f],
    [0x1f, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0e],
    [0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02],
    [0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e],
    [0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e],
    [0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
    [0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e],
    [0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c],
];

/// Draws `n` at (x, y) in the RGB image, scaled ×`s`, white on a black box.
fn draw_number(img: &mut [u8], stride: usize, x: usize, y: usize, n: usize, s: usize) {
    let text = n.to_string();
    let (w, h) = (text.len() * 6 * s + 2 * s, 9 * s);
    for yy in y..y + h {
        for xx in x..x + w {
            let i = (yy * stride + xx) * 3;
            if i + 2 < img.len() {
                img[i..i + 3].copy_from_slice(&[0, 0, 0]);
            }
        }
    }
    for (k, ch) in text.bytes().enumerate() {
        let glyph = DIGITS[(ch - b'0') as usize];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..5 {
                if bits & (0x10 >> col) != 0 {
                    for dy in 0..s {
                        for dx in 0..s {
                            let px = x + s + (k * 6 + col) * s + dx;
                            let py = y + s + row * s + dy;
                            let i = (py * stride + px) * 3;
                            if i + 2 < img.len() {
                                img[i..i + 3].copy_from_slice(&[255, 255, 255]);
                            }
                        }
                    }
                }
            }
        }
    }
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let (file, model) = read_states(&cli.input, 1)?;
    let mut frames = Frames::new(&model, cli.width, cli.height)?;
    let (w, h) = frames.size;
    let n = file.snapshots.len();
    let stride = w * n;
    let mut strip = vec![255u8; stride * h * 3];
    for (i, s) in file.snapshots.iter().enumerate() {
        let centre = frames.set_state(s);
        let rgb = frames.render([centre[0], centre[1], 0.2], TEAM_VIEW)?;
        for row in 0..h {
            let src = &rgb[row * w * 3..(row + 1) * w * 3];
            let dst = (row * stride + i * w) * 3;
            strip[dst..dst + w * 3].copy_from_slice(src);
        }
        draw_number(&mut strip, stride, i * w + 8, 8, i + 1, 3);
    }
    let f = std::io::BufWriter::new(
        std::fs::File::create(&cli.out)
            .with_context(|| format!("creating {}", cli.out.display()))?,
    );
    let mut enc = png::Encoder::new(f, stride as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()?.write_image_data(&strip)?;
    println!("{} snapshots -> {}", n, cli.out.display());
    Ok(())
}
