//! Animated GIF from RGB frames, small enough to sit in the repository: one palette for the
//! whole animation (the 255 most frequent colours; the rest, mostly anti-aliased edges, map to
//! the nearest of them) and, after the first frame, only the rectangle that changed, with the
//! pixels that did not change left transparent so that the compressor sees long runs.

use std::borrow::Cow;
use std::io::Write;

/// The palette index that means "unchanged from the previous frame".
const TRANSPARENT: u8 = 255;
const COLOURS: usize = 255;

fn key(px: &[u8]) -> usize {
    (usize::from(px[0]) << 16) | (usize::from(px[1]) << 8) | usize::from(px[2])
}

/// The shared palette and the index of every colour that occurs.
struct Palette {
    rgb: Vec<u8>,
    /// Indexed by 24-bit colour.
    index: Vec<u8>,
}

fn palette(frames: &[Vec<u8>]) -> Palette {
    // A dense table over all 2^24 colours: much faster than hashing ~10^8 pixels.
    let mut count = vec![0u32; 1 << 24];
    for f in frames {
        for px in f.chunks_exact(3) {
            let c = &mut count[key(px)];
            *c = c.saturating_add(1);
        }
    }
    let mut seen: Vec<(u32, usize)> = count
        .iter()
        .enumerate()
        .filter(|(_, n)| **n > 0)
        .map(|(c, n)| (*n, c))
        .collect();
    seen.sort_unstable_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    let chosen: Vec<usize> = seen.iter().take(COLOURS).map(|(_, c)| *c).collect();
    let split = |c: usize| {
        [
            (c >> 16) as i32,
            ((c >> 8) & 0xff) as i32,
            (c & 0xff) as i32,
        ]
    };
    let mut index = vec![0u8; 1 << 24];
    for (i, c) in chosen.iter().enumerate() {
        index[*c] = i as u8;
    }
    for (_, c) in seen.iter().skip(COLOURS) {
        let [r, g, b] = split(*c);
        let nearest = chosen
            .iter()
            .enumerate()
            .min_by_key(|(_, k)| {
                let [kr, kg, kb] = split(**k);
                (r - kr).pow(2) + (g - kg).pow(2) + (b - kb).pow(2)
            })
            .map_or(0, |(i, _)| i);
        index[*c] = nearest as u8;
    }
    let mut rgb: Vec<u8> = chosen
        .iter()
        .flat_map(|c| split(*c).map(|v| v as u8))
        .collect();
    // Index 255 is the transparent one; a palette has a power-of-two size.
    rgb.resize(256 * 3, 0);
    Palette { rgb, index }
}

/// Writes `frames` (each `width * height * 3` bytes of RGB) as a looping GIF, frame `i` shown
/// for `delays[i]` hundredths of a second.
pub fn encode(
    out: &mut dyn Write,
    width: u32,
    height: u32,
    frames: &[Vec<u8>],
    delays: &[u16],
) -> Result<(), String> {
    let (w, h) = (
        u16::try_from(width).map_err(|_| "frame too wide for a GIF")?,
        u16::try_from(height).map_err(|_| "frame too tall for a GIF")?,
    );
    let pixels = usize::from(w) * usize::from(h);
    if frames.iter().any(|f| f.len() != pixels * 3) || frames.len() != delays.len() {
        return Err("frames of different sizes".into());
    }
    let palette = palette(frames);
    let mut encoder = gif::Encoder::new(out, w, h, &palette.rgb).map_err(|e| e.to_string())?;
    encoder
        .set_repeat(gif::Repeat::Infinite)
        .map_err(|e| e.to_string())?;
    let mut previous: Option<Vec<u8>> = None;
    for (f, delay) in frames.iter().zip(delays) {
        let indexed: Vec<u8> = f.chunks_exact(3).map(|px| palette.index[key(px)]).collect();
        let mut frame = gif::Frame {
            delay: *delay,
            dispose: gif::DisposalMethod::Keep,
            ..gif::Frame::default()
        };
        match &previous {
            None => {
                frame.width = w;
                frame.height = h;
                frame.buffer = Cow::Borrowed(&indexed);
                encoder.write_frame(&frame).map_err(|e| e.to_string())?;
            }
            Some(prev) => {
                let stride = usize::from(w);
                let (mut x0, mut y0, mut x1, mut y1) = (stride, usize::from(h), 0, 0);
                for (i, (a, b)) in indexed.iter().zip(prev).enumerate() {
                    if a != b {
                        let (x, y) = (i % stride, i / stride);
                        x0 = x0.min(x);
                        x1 = x1.max(x);
                        y0 = y0.min(y);
                        y1 = y1.max(y);
                    }
                }
                // Nothing changed: one transparent pixel carries the delay.
                if x0 > x1 {
                    (x0, y0, x1, y1) = (0, 0, 0, 0);
                }
                let mut patch = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        let i = y * stride + x;
                        patch.push(if indexed[i] == prev[i] {
                            TRANSPARENT
                        } else {
                            indexed[i]
                        });
                    }
                }
                frame.left = x0 as u16;
                frame.top = y0 as u16;
                frame.width = (x1 - x0 + 1) as u16;
                frame.height = (y1 - y0 + 1) as u16;
                frame.transparent = Some(TRANSPARENT);
                frame.buffer = Cow::Owned(patch);
                encoder.write_frame(&frame).map_err(|e| e.to_string())?;
            }
        }
        previous = Some(indexed);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_few_colours_come_back_exactly() {
        let (w, h) = (4u32, 2u32);
        let red = [255u8, 0, 0];
        let blue = [0u8, 0, 255];
        let a: Vec<u8> = (0..8)
            .flat_map(|i| if i < 4 { red } else { blue })
            .collect();
        // The same but pixel 5 (x 1, y 1) turned red.
        let mut b = a.clone();
        b[15..18].copy_from_slice(&red);
        let mut out = Vec::new();
        encode(&mut out, w, h, &[a.clone(), b.clone()], &[10, 10]).unwrap();
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options.read_info(out.as_slice()).unwrap();
        let first = decoder.read_next_frame().unwrap().unwrap().clone();
        assert_eq!((first.width, first.height), (4, 2));
        let rgb: Vec<u8> = first
            .buffer
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        assert_eq!(rgb, a);
        // The second frame is the one changed pixel only.
        let second = decoder.read_next_frame().unwrap().unwrap();
        assert_eq!(
            (second.left, second.top, second.width, second.height),
            (1, 1, 1, 1)
        );
    }

    #[test]
    fn frames_of_the_wrong_size_are_refused() {
        let mut out = Vec::new();
        assert!(encode(&mut out, 2, 2, &[vec![0; 5]], &[1]).is_err());
    }
}
