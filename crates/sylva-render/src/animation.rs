//! Image files: still PNG, and animations as GIF or APNG written frame by
//! frame (a long animation never sits whole in memory).

use crate::RenderError;
use image::RgbaImage;
use std::io::Write;
use std::path::Path;

fn enc<E: std::fmt::Display>(e: E) -> RenderError {
    RenderError::Encode(e.to_string())
}

fn rgb(img: &RgbaImage) -> Vec<u8> {
    img.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect()
}

/// Writes `img` as an RGB PNG.
pub fn write_png<W: Write>(w: W, img: &RgbaImage) -> Result<(), RenderError> {
    let mut e = png::Encoder::new(w, img.width(), img.height());
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    e.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut writer = e.write_header().map_err(enc)?;
    writer.write_image_data(&rgb(img)).map_err(enc)?;
    writer.finish().map_err(enc)
}

/// An animation file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AnimationFormat {
    /// GIF (256 colours per frame, quantised).
    Gif,
    /// Animated PNG (lossless).
    Apng,
}

impl AnimationFormat {
    /// The format a path's extension names (`.gif`, `.png`/`.apng`), if any.
    pub fn from_path(path: &Path) -> Option<AnimationFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "gif" => Some(AnimationFormat::Gif),
            "png" | "apng" => Some(AnimationFormat::Apng),
            _ => None,
        }
    }
}

enum Inner<W: Write> {
    Gif(image::codecs::gif::GifEncoder<W>),
    Apng(png::Writer<W>),
}

/// Writes an animation of a known number of frames, one frame at a time.
pub struct AnimationEncoder<W: Write> {
    inner: Inner<W>,
    width: u32,
    height: u32,
    frames: u32,
    written: u32,
    fps: u32,
}

/// The fastest GIF: delays are in hundredths of a second, and browsers play
/// a delay under 2/100 s as 1/10 s.
pub const MAX_GIF_FPS: u32 = 50;

impl<W: Write> AnimationEncoder<W> {
    /// Starts an animation of `frames` frames of `width` x `height` at `fps`, looping forever.
    pub fn new(
        w: W,
        format: AnimationFormat,
        width: u32,
        height: u32,
        frames: u32,
        fps: u32,
    ) -> Result<Self, RenderError> {
        if frames == 0 || fps == 0 || fps > 1000 {
            return Err(RenderError::Encode(format!(
                "an animation needs at least one frame and 1..=1000 fps (got {frames} frames at {fps} fps)"
            )));
        }
        if format == AnimationFormat::Gif && fps > MAX_GIF_FPS {
            return Err(RenderError::Encode(format!(
                "{fps} fps: a GIF's frame delays are whole hundredths of a second and players \
                 slow shorter ones to 1/10 s, so a GIF plays at most {MAX_GIF_FPS} fps (use .png for APNG)"
            )));
        }
        let inner = match format {
            AnimationFormat::Gif => {
                let mut g = image::codecs::gif::GifEncoder::new_with_speed(w, 10);
                g.set_repeat(image::codecs::gif::Repeat::Infinite)
                    .map_err(enc)?;
                Inner::Gif(g)
            }
            AnimationFormat::Apng => {
                let mut e = png::Encoder::new(w, width, height);
                e.set_color(png::ColorType::Rgb);
                e.set_depth(png::BitDepth::Eight);
                e.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
                e.set_animated(frames, 0).map_err(enc)?;
                e.set_frame_delay(1, fps.min(u16::MAX as u32) as u16)
                    .map_err(enc)?;
                Inner::Apng(e.write_header().map_err(enc)?)
            }
        };
        Ok(AnimationEncoder {
            inner,
            width,
            height,
            frames,
            written: 0,
            fps,
        })
    }

    /// Appends the next frame (same size as the animation).
    pub fn push(&mut self, img: &RgbaImage) -> Result<(), RenderError> {
        if img.dimensions() != (self.width, self.height) {
            return Err(RenderError::Encode(format!(
                "frame of {}x{} in an animation of {}x{}",
                img.width(),
                img.height(),
                self.width,
                self.height
            )));
        }
        if self.written == self.frames {
            return Err(RenderError::Encode(format!(
                "more than the {} frames announced",
                self.frames
            )));
        }
        match &mut self.inner {
            Inner::Gif(g) => {
                // Delays are whole hundredths of a second: spread them so
                // that frame k starts at k / fps to the nearest 1/100 s
                // (30 fps: 3, 4, 3, ...; one delay of 1000/30 ms truncated
                // to 3/100 s played 11 % fast).
                let fps = self.fps as u64;
                let cs = |k: u32| (k as u64 * 100 + fps / 2) / fps;
                let delay_cs = cs(self.written + 1) - cs(self.written);
                let delay = image::Delay::from_numer_denom_ms(delay_cs as u32 * 10, 1);
                g.encode_frame(image::Frame::from_parts(img.clone(), 0, 0, delay))
                    .map_err(enc)?;
            }
            Inner::Apng(p) => p.write_image_data(&rgb(img)).map_err(enc)?,
        }
        self.written += 1;
        Ok(())
    }

    /// Ends the file; every announced frame must have been pushed.
    pub fn finish(self) -> Result<(), RenderError> {
        if self.written != self.frames {
            return Err(RenderError::Encode(format!(
                "{} of {} frames written",
                self.written, self.frames
            )));
        }
        match self.inner {
            Inner::Gif(g) => drop(g),
            Inner::Apng(p) => p.finish().map_err(enc)?,
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(v: u8) -> RgbaImage {
        RgbaImage::from_pixel(8, 4, image::Rgba([v, 255 - v, 7, 255]))
    }

    #[test]
    fn png_round_trips() {
        let mut out = Vec::new();
        write_png(&mut out, &frame(40)).unwrap();
        let back = image::load_from_memory(&out).unwrap().to_rgba8();
        assert_eq!(back, frame(40));
        let r = png::Decoder::new(std::io::Cursor::new(&out))
            .read_info()
            .unwrap();
        assert!(r.info().srgb.is_some(), "marked as sRGB");
    }

    #[test]
    fn apng_and_gif_hold_every_frame() {
        for format in [AnimationFormat::Apng, AnimationFormat::Gif] {
            let mut out = Vec::new();
            let mut a = AnimationEncoder::new(&mut out, format, 8, 4, 3, 30).unwrap();
            for v in [0, 100, 200] {
                a.push(&frame(v)).unwrap();
            }
            assert!(a.push(&frame(1)).is_err());
            a.finish().unwrap();
            if format == AnimationFormat::Apng {
                let d = png::Decoder::new(std::io::Cursor::new(&out));
                let r = d.read_info().unwrap();
                let anim = r.info().animation_control.unwrap();
                assert_eq!(anim.num_frames, 3);
            } else {
                use image::AnimationDecoder;
                let d = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(&out)).unwrap();
                let frames = d.into_frames().collect_frames().unwrap();
                assert_eq!(frames.len(), 3);
                assert_eq!(frames[2].buffer().get_pixel(0, 0)[0] / 10, 20);
                // Three frames at 30 fps last 1/10 s exactly (3 + 4 + 3 hundredths).
                let ms: Vec<u32> = frames
                    .iter()
                    .map(|f| f.delay().numer_denom_ms().0 / f.delay().numer_denom_ms().1)
                    .collect();
                assert_eq!(ms, [30, 40, 30]);
            }
        }
    }

    #[test]
    fn wrong_sizes_and_counts_are_errors() {
        let mut out = Vec::new();
        let mut a = AnimationEncoder::new(&mut out, AnimationFormat::Apng, 8, 4, 2, 30).unwrap();
        assert!(a.push(&RgbaImage::new(4, 4)).is_err());
        a.push(&frame(0)).unwrap();
        assert!(a.finish().is_err());
        assert!(AnimationEncoder::new(Vec::new(), AnimationFormat::Gif, 8, 4, 0, 30).is_err());
        assert!(AnimationEncoder::new(Vec::new(), AnimationFormat::Gif, 8, 4, 2, 50).is_ok());
        let e = AnimationEncoder::new(Vec::new(), AnimationFormat::Gif, 8, 4, 2, 60)
            .err()
            .unwrap();
        assert!(e.to_string().contains("at most 50 fps"), "{e}");
        assert!(AnimationEncoder::new(Vec::new(), AnimationFormat::Apng, 8, 4, 2, 60).is_ok());
        assert_eq!(
            AnimationFormat::from_path(Path::new("a/b.GIF")),
            Some(AnimationFormat::Gif)
        );
        assert_eq!(AnimationFormat::from_path(Path::new("x.jpg")), None);
    }
}
