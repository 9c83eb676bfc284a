//! PNG encoding and strict decoding of the two image kinds.

use std::fs::File;
use std::io::{BufReader, Read, Seek};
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
    let mut file = File::open(path).map_err(FrameDirError::io(path))?;
    check_file_format(&mut file, path, color, color_name)?;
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

/// Checks the file's own bit depth and colour type (IHDR, the first chunk: bytes 24 and 25).
/// The decoder's colour type is that of its output, and it expands indexed colour to RGB, so
/// it alone would take a palette image for 8-bit RGB (and png 0.18 panics on a palette whose
/// length is no multiple of 3). A file too short or without IHDR first is left to the
/// decoder, which refuses it.
fn check_file_format(
    file: &mut File,
    path: &Path,
    color: ColorType,
    color_name: &'static str,
) -> Result<(), FrameDirError> {
    let expected = match color {
        ColorType::Rgb8 => (8, 2),
        ColorType::L16 => (16, 0),
        _ => unreachable!("frame directories hold only RGB8 and L16 images"),
    };
    let mut head = [0u8; 26];
    let read = file.read_exact(&mut head);
    file.rewind().map_err(FrameDirError::io(path))?;
    if read.is_err() || &head[12..16] != b"IHDR" {
        return Ok(());
    }
    let (bit_depth, color_type) = (head[24], head[25]);
    if (bit_depth, color_type) == expected {
        return Ok(());
    }
    let found = match (color_type, bit_depth) {
        (0, 8) => "8-bit grayscale",
        (0, 16) => "16-bit grayscale",
        (2, 8) => "8-bit RGB",
        (2, 16) => "16-bit RGB",
        (3, _) => "indexed colour",
        (4, 8) => "8-bit grayscale with alpha",
        (4, 16) => "16-bit grayscale with alpha",
        (6, 8) => "8-bit RGBA",
        (6, 16) => "16-bit RGBA",
        _ => "another pixel format",
    };
    Err(FrameDirError::WrongPixelFormat {
        path: path.to_owned(),
        expected: color_name,
        found,
    })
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

    /// `png` with its IHDR bit depth and colour type replaced (CRC fixed up) and `chunk`
    /// inserted after IHDR.
    fn patched(mut png: Vec<u8>, bit_depth: u8, color_type: u8, chunk: &[u8]) -> Vec<u8> {
        png[24] = bit_depth;
        png[25] = color_type;
        let crc = crc32(&png[12..29]);
        png[29..33].copy_from_slice(&crc.to_be_bytes());
        png.splice(33..33, chunk.iter().copied());
        png
    }

    fn plte(len: usize) -> Vec<u8> {
        let mut c = (len as u32).to_be_bytes().to_vec();
        c.extend_from_slice(b"PLTE");
        c.extend(std::iter::repeat_n(0u8, len));
        let crc = crc32(&c[4..]);
        c.extend_from_slice(&crc.to_be_bytes());
        c
    }

    #[test]
    fn palette_images_are_refused_before_decoding() {
        // Found by tests/fuzz_framedir.rs: the decoder expands indexed colour to RGB8, so a
        // palette PNG passed for RGB; with a PLTE of 37 bytes (no multiple of 3), png 0.18
        // panicked expanding it.
        let mut png = Vec::new();
        encode_rgb(&mut png, &[7; 4 * 7 * 3], 4, 7).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("indexed.png");
        for len in [37, 36] {
            std::fs::write(&path, patched(png.clone(), 8, 3, &plte(len))).unwrap();
            let err = decode_rgb(&path, 4, 7).unwrap_err();
            assert!(
                matches!(
                    err,
                    FrameDirError::WrongPixelFormat {
                        found: "indexed colour",
                        ..
                    }
                ),
                "{err:?}"
            );
        }
        // The same check refuses a 16-bit RGB file for depth before decoding it.
        std::fs::write(&path, patched(png, 16, 2, &[])).unwrap();
        let err = decode_depth(&path, 4, 7).unwrap_err();
        assert!(
            matches!(
                err,
                FrameDirError::WrongPixelFormat {
                    found: "16-bit RGB",
                    ..
                }
            ),
            "{err:?}"
        );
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
