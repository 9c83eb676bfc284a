//! PNG encoding and strict decoding of the two image kinds.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use image::codecs::png::{CompressionType, FilterType, PngDecoder, PngEncoder};
use image::{
    ColorType, DynamicImage, EncodableLayout, ExtendedColorType, ImageDecoder, ImageEncoder,
    ImageError, Limits,
};

use crate::FrameDirError;

/// Appends the PNG of `pixels` (native-endian samples, as `image` wants) to `out`.
fn encode(
    out: &mut Vec<u8>,
    pixels: &[u8],
    width: u32,
    height: u32,
    color: ExtendedColorType,
) -> Result<(), ImageError> {
    // Fast deflate because thousands of frames get written. Sub rather than Adaptive
    // filtering: on rendered RGB-D frames it is ~20% faster for ~1% larger files.
    PngEncoder::new_with_quality(out, CompressionType::Fast, FilterType::Sub)
        .write_image(pixels, width, height, color)
}

/// `rgb` must hold `width * height * 3` bytes.
pub(crate) fn encode_rgb(
    out: &mut Vec<u8>,
    rgb: &[u8],
    width: u32,
    height: u32,
) -> Result<(), ImageError> {
    encode(out, rgb, width, height, ExtendedColorType::Rgb8)
}

/// `depth` must hold `width * height` samples.
pub(crate) fn encode_depth(
    out: &mut Vec<u8>,
    depth: &[u16],
    width: u32,
    height: u32,
) -> Result<(), ImageError> {
    encode(out, depth.as_bytes(), width, height, ExtendedColorType::L16)
}

pub(crate) fn decode_rgb(path: &Path, width: u32, height: u32) -> Result<Vec<u8>, FrameDirError> {
    match decode(path, width, height, ColorType::Rgb8, "8-bit RGB")? {
        DynamicImage::ImageRgb8(image) => Ok(image.into_raw()),
        other => wrong_format(path, "8-bit RGB", other.color()),
    }
}

pub(crate) fn decode_depth(
    path: &Path,
    width: u32,
    height: u32,
) -> Result<Vec<u16>, FrameDirError> {
    match decode(path, width, height, ColorType::L16, "16-bit grayscale")? {
        DynamicImage::ImageLuma16(image) => Ok(image.into_raw()),
        other => wrong_format(path, "16-bit grayscale", other.color()),
    }
}

/// Decodes only after the header shows the expected size and pixel format, so a wrong file
/// fails fast and a huge one is never allocated.
fn decode(
    path: &Path,
    width: u32,
    height: u32,
    color: ColorType,
    color_name: &'static str,
) -> Result<DynamicImage, FrameDirError> {
    let file = File::open(path).map_err(FrameDirError::io(path))?;
    let decoder = PngDecoder::with_limits(BufReader::new(file), Limits::default())
        .map_err(FrameDirError::png(path))?;
    let found = decoder.color_type();
    if found != color {
        return wrong_format(path, color_name, found);
    }
    let (found_width, found_height) = decoder.dimensions();
    if (found_width, found_height) != (width, height) {
        return Err(FrameDirError::SizeMismatch {
            path: path.to_owned(),
            expected_width: width,
            expected_height: height,
            found_width,
            found_height,
        });
    }
    // `from_decoder` allocates the whole image before it reads a row, and `with_limits` only
    // holds the PNG decoder's own buffers to the limits: hold the image to them too, or a
    // header agreeing with a huge camera.json aborts the process on allocation failure.
    Limits::default()
        .reserve(decoder.total_bytes())
        .map_err(FrameDirError::png(path))?;
    DynamicImage::from_decoder(decoder).map_err(FrameDirError::png(path))
}

// Also the decode_* fallbacks, which `decode`'s colour check makes unreachable: an error
// rather than a panic in case `image` ever maps colour types differently.
fn wrong_format<T>(
    path: &Path,
    expected: &'static str,
    found: ColorType,
) -> Result<T, FrameDirError> {
    Err(FrameDirError::WrongPixelFormat {
        path: path.to_owned(),
        expected,
        found: color_name(found),
    })
}

fn color_name(color: ColorType) -> &'static str {
    match color {
        ColorType::L8 => "8-bit grayscale",
        ColorType::La8 => "8-bit grayscale with alpha",
        ColorType::Rgb8 => "8-bit RGB",
        ColorType::Rgba8 => "8-bit RGBA",
        ColorType::L16 => "16-bit grayscale",
        ColorType::La16 => "16-bit grayscale with alpha",
        ColorType::Rgb16 => "16-bit RGB",
        ColorType::Rgba16 => "16-bit RGBA",
        _ => "another pixel format",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = (crc >> 1) ^ (0xEDB8_8320 & (crc & 1).wrapping_neg());
            }
        }
        !crc
    }

    #[test]
    fn a_huge_declared_size_is_refused_without_allocating_it() {
        // Found by tests/fuzz_framedir.rs: a 2x2 PNG whose IHDR (CRC fixed up) claims
        // 2^20 x 2^14 pixels, read for a camera.json of that size, made `image` allocate the
        // 48 GiB image up front and abort the process.
        let (width, height) = (1u32 << 20, 1u32 << 14);
        let mut png = Vec::new();
        encode_rgb(&mut png, &[7; 12], 2, 2).unwrap();
        assert_eq!(&png[12..16], b"IHDR");
        png[16..20].copy_from_slice(&width.to_be_bytes());
        png[20..24].copy_from_slice(&height.to_be_bytes());
        let crc = crc32(&png[12..29]);
        png[29..33].copy_from_slice(&crc.to_be_bytes());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("huge.png");
        std::fs::write(&path, &png).unwrap();
        let err = decode_rgb(&path, width, height).unwrap_err();
        assert!(matches!(err, FrameDirError::Png { .. }), "{err:?}");
    }
}
