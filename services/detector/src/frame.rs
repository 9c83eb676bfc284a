//! A borrowed RGB8 frame, as it comes from the camera or the simulator.

use crate::error::DetectError;

/// `height` rows of `width` RGB8 pixels, `stride_bytes` apart (≥ `3 * width`, so padded rows
/// from a camera driver are read in place).
#[derive(Debug, Clone, Copy)]
pub struct RgbView<'a> {
    pub data: &'a [u8],
    pub width: u32,
    pub height: u32,
    pub stride_bytes: usize,
}

impl<'a> RgbView<'a> {
    /// A tightly packed frame (`stride_bytes = 3 * width`).
    pub fn packed(data: &'a [u8], width: u32, height: u32) -> Self {
        Self {
            data,
            width,
            height,
            stride_bytes: 3 * width as usize,
        }
    }

    /// Checks that the buffer holds every row the view claims.
    pub fn validate(&self) -> Result<(), DetectError> {
        let row = 3 * self.width as usize;
        let needed = match self.height as usize {
            0 => 0,
            h => (h - 1) * self.stride_bytes + row,
        };
        if self.width == 0
            || self.height == 0
            || self.stride_bytes < row
            || self.data.len() < needed
        {
            return Err(DetectError::BadFrame {
                width: self.width,
                height: self.height,
                stride_bytes: self.stride_bytes,
                len: self.data.len(),
            });
        }
        Ok(())
    }

    /// The RGB bytes of row `y` (without the stride padding).
    #[inline]
    pub fn row(&self, y: usize) -> &'a [u8] {
        let start = y * self.stride_bytes;
        &self.data[start..start + 3 * self.width as usize]
    }
}
