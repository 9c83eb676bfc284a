use std::fmt;

use crate::FrameDirError;

/// One registered RGB-D frame in memory, row-major from the top-left pixel.
#[derive(Clone, PartialEq, Eq)]
pub struct RgbdImage {
    pub width: u32,
    pub height: u32,
    /// `width * height * 3` bytes, R G B per pixel.
    pub rgb: Vec<u8>,
    /// `width * height` raw depth units (multiply by `depth_scale_m` for metres; 0 = invalid).
    pub depth: Vec<u16>,
}

impl RgbdImage {
    /// Checks that the buffers fit `width` × `height`.
    pub fn new(
        width: u32,
        height: u32,
        rgb: Vec<u8>,
        depth: Vec<u16>,
    ) -> Result<Self, FrameDirError> {
        let image = Self {
            width,
            height,
            rgb,
            depth,
        };
        image.check_lengths()?;
        Ok(image)
    }

    /// The fields are public, so writers re-check before handing buffers to the encoder
    /// (which panics on a wrong length).
    pub(crate) fn check_lengths(&self) -> Result<(), FrameDirError> {
        let pixels = (self.width as usize).checked_mul(self.height as usize);
        let rgb_len = pixels.and_then(|n| n.checked_mul(3));
        let mismatch = |buffer, expected: Option<usize>, found| FrameDirError::BufferLength {
            width: self.width,
            height: self.height,
            buffer,
            expected: expected.unwrap_or(usize::MAX),
            found,
        };
        if rgb_len != Some(self.rgb.len()) {
            return Err(mismatch("rgb", rgb_len, self.rgb.len()));
        }
        if pixels != Some(self.depth.len()) {
            return Err(mismatch("depth", pixels, self.depth.len()));
        }
        Ok(())
    }
}

// Printing megabytes of pixels helps nobody, e.g. in a failed assert_eq!.
impl fmt::Debug for RgbdImage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RgbdImage")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("rgb_len", &self.rgb.len())
            .field("depth_len", &self.depth.len())
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_checks_buffer_lengths() {
        assert!(RgbdImage::new(2, 3, vec![0; 18], vec![0; 6]).is_ok());
        let err = RgbdImage::new(2, 3, vec![0; 17], vec![0; 6]).unwrap_err();
        assert!(
            err.to_string().contains("rgb has 17 elements, expected 18"),
            "{err}"
        );
        let err = RgbdImage::new(2, 3, vec![0; 18], vec![0; 7]).unwrap_err();
        assert!(err.to_string().contains("depth has 7"), "{err}");
        assert!(RgbdImage::new(0, 0, vec![], vec![]).is_ok());
    }
}
