//! `Image` (RGBA8) and its PNG encoding, decoding and validation.

use super::{TextureError, MAX_SIZE};
use std::path::Path;

/// The most bytes [`Image::load`] reads from a file (a PNG of the largest
/// accepted size compresses to far less).
pub const MAX_PNG_BYTES: u64 = 512 << 20;

/// An RGBA image, 8 bits a channel, rows top first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// `width * height` pixels, row-major, the top row first.
    pub pixels: Vec<[u8; 4]>,
}

impl Image {
    /// A `width x height` image filled with `fill`.
    pub fn new(width: u32, height: u32, fill: [u8; 4]) -> Image {
        Image {
            width,
            height,
            pixels: vec![fill; width as usize * height as usize],
        }
    }

    /// The pixel at column `x`, row `y`.
    pub fn get(&self, x: u32, y: u32) -> [u8; 4] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Copies `other` into this image with its top-left corner at (`x`, `y`),
    /// clipped to this image.
    pub fn paste(&mut self, other: &Image, x: u32, y: u32) {
        let w = other.width.min(self.width.saturating_sub(x)) as usize;
        for row in 0..other.height.min(self.height.saturating_sub(y)) {
            let from = (row * other.width) as usize;
            let to = ((y + row) * self.width + x) as usize;
            self.pixels[to..to + w].copy_from_slice(&other.pixels[from..from + w]);
        }
    }

    /// The image as an 8-bit RGBA PNG.
    pub fn to_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgba);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Fast);
            // Writing into a Vec fails only on a size the type rules out.
            let mut w = enc
                .write_header()
                .expect("a PNG header of a valid size writes into memory");
            w.write_image_data(bytemuck::cast_slice(&self.pixels))
                .expect("the pixels match the header's size");
        }
        out
    }

    /// Decodes a PNG (8- or 16-bit grey, grey-alpha, RGB, RGBA or palette)
    /// into RGBA8; `what` names the source in errors (a file path).
    pub fn from_png(bytes: &[u8], what: &str) -> Result<Image, TextureError> {
        let bad = |reason: String| TextureError::Png {
            what: what.to_string(),
            reason,
        };
        if !bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
            return Err(bad("not a PNG file (no PNG signature)".into()));
        }
        // The header chunk comes first: its sizes are checked before the
        // decoder sees them.
        if bytes.len() >= 24 && &bytes[12..16] == b"IHDR" {
            let be =
                |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
            let (w, h) = (be(16), be(20));
            if w == 0 || h == 0 || w > MAX_SIZE || h > MAX_SIZE {
                return Err(TextureError::PngSize {
                    what: what.to_string(),
                    width: w,
                    height: h,
                });
            }
        }
        let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
        dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let (w, h) = {
            let info = dec.read_header_info().map_err(|e| bad(e.to_string()))?;
            (info.width, info.height)
        };
        if w == 0 || h == 0 || w > MAX_SIZE || h > MAX_SIZE {
            return Err(TextureError::PngSize {
                what: what.to_string(),
                width: w,
                height: h,
            });
        }
        let mut reader = dec.read_info().map_err(|e| bad(e.to_string()))?;
        let (color, depth) = reader.output_color_type();
        if depth != png::BitDepth::Eight {
            return Err(bad(format!("unsupported bit depth {depth:?}")));
        }
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| bad("image too large".into()))?;
        let mut buf = vec![0u8; size];
        let frame = reader
            .next_frame(&mut buf)
            .map_err(|e| bad(format!("truncated or corrupt image data: {e}")))?;
        let line = frame.line_size;
        let channels = color.samples();
        let mut pixels = Vec::with_capacity(w as usize * h as usize);
        for row in buf.chunks_exact(line).take(h as usize) {
            for p in row[..w as usize * channels].chunks_exact(channels) {
                pixels.push(match *p {
                    [g] => [g, g, g, 255],
                    [g, a] => [g, g, g, a],
                    [r, g, b] => [r, g, b, 255],
                    [r, g, b, a] => [r, g, b, a],
                    _ => unreachable!("PNG samples per pixel are 1 to 4"),
                });
            }
        }
        Ok(Image {
            width: w,
            height: h,
            pixels,
        })
    }

    /// Reads and decodes a PNG file of at most [`MAX_PNG_BYTES`]; errors
    /// name the file.
    pub fn load(path: &Path) -> Result<Image, TextureError> {
        let bytes = crate::output::read_limited(path, MAX_PNG_BYTES, "texture file")?;
        Image::from_png(&bytes, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn encode(w: u32, h: u32, color: png::ColorType, depth: png::BitDepth, data: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(color);
            enc.set_depth(depth);
            if color == png::ColorType::Indexed {
                enc.set_palette(vec![10, 20, 30, 200, 100, 50]);
                enc.set_trns(vec![128]);
            }
            enc.write_header().unwrap().write_image_data(data).unwrap();
        }
        out
    }

    /// The PNG chunk checksum (CRC-32, ISO 3309).
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = !0u32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xedb8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }

    #[test]
    fn round_trip_is_exact() {
        let mut img = Image::new(5, 3, [0, 0, 0, 0]);
        for (i, p) in img.pixels.iter_mut().enumerate() {
            *p = [i as u8 * 17, 255 - i as u8, (i * i) as u8, (i * 40) as u8];
        }
        assert_eq!(Image::from_png(&img.to_png(), "mem").unwrap(), img);
    }

    #[test]
    fn other_formats_become_rgba8() {
        use png::{BitDepth::*, ColorType::*};
        let grey = Image::from_png(&encode(2, 1, Grayscale, Eight, &[7, 250]), "g").unwrap();
        assert_eq!(grey.pixels, [[7, 7, 7, 255], [250, 250, 250, 255]]);
        let rgb = Image::from_png(&encode(1, 1, Rgb, Eight, &[1, 2, 3]), "rgb").unwrap();
        assert_eq!(rgb.pixels, [[1, 2, 3, 255]]);
        let ga = Image::from_png(&encode(1, 1, GrayscaleAlpha, Eight, &[9, 99]), "ga").unwrap();
        assert_eq!(ga.pixels, [[9, 9, 9, 99]]);
        let pal = Image::from_png(&encode(2, 1, Indexed, Eight, &[0, 1]), "p").unwrap();
        assert_eq!(pal.pixels, [[10, 20, 30, 128], [200, 100, 50, 255]]);
        // 16 bits: the high byte is kept.
        let wide = Image::from_png(
            &encode(
                1,
                1,
                Rgba,
                Sixteen,
                &[0x12, 0x34, 0xab, 0xcd, 0xff, 0, 0x80, 1],
            ),
            "16",
        )
        .unwrap();
        assert_eq!(wide.pixels, [[0x12, 0xab, 0xff, 0x80]]);
    }

    #[test]
    fn bad_inputs_name_the_source() {
        let e = Image::from_png(b"GIF89a....", "bark.gif")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bark.gif") && e.contains("not a PNG"), "{e}");
        let png = Image::new(64, 64, [1, 2, 3, 4]).to_png();
        for cut in [8, 20, 40, png.len() / 2, png.len() - 13] {
            let e = Image::from_png(&png[..cut], "cut.png")
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("cut.png: "), "{cut}: {e}");
        }
        // 0 x 0 (the header patched, its checksum redone) and 16384 wide.
        let mut empty = png.clone();
        empty[16..24].fill(0);
        let crc = crc32(&empty[12..29]);
        empty[29..33].copy_from_slice(&crc.to_be_bytes());
        let wide = encode(
            16384,
            1,
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            &[0; 16384],
        );
        for (bad, size) in [(empty, "0 x 0"), (wide, "16384 x 1")] {
            let e = Image::from_png(&bad, "big.png").unwrap_err().to_string();
            assert!(e.starts_with("big.png: ") && e.contains(size), "{e}");
        }
    }

    #[test]
    fn load_names_the_file() {
        let dir = std::env::temp_dir().join(format!("sylva-texture-load-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.png");
        let img = Image::new(3, 2, [9, 8, 7, 6]);
        std::fs::write(&good, img.to_png()).unwrap();
        assert_eq!(Image::load(&good).unwrap(), img);
        let junk = dir.join("junk.png");
        std::fs::write(&junk, b"not an image").unwrap();
        let e = Image::load(&junk).unwrap_err().to_string();
        assert!(e.contains("junk.png") && e.contains("not a PNG"), "{e}");
        let e = Image::load(&dir.join("missing.png"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing.png"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
