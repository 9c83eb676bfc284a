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
    /// What a simulator says is in the frame. Only [`crate::OracleDetector`] reads it; a real
    /// camera's frame is [`SimulatorTruth::Unknown`].
    pub truth: SimulatorTruth,
}

/// The simulator's ground truth of a frame, as far as detection goes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SimulatorTruth {
    /// Not a simulated frame (or the simulator said nothing).
    #[default]
    Unknown,
    /// No drill in view.
    NoDrill,
    /// The box of the drill's visible part, `[x0, y0, x1, y1]`, pixel centres at integers.
    Drill([f32; 4]),
}

impl<'a> RgbView<'a> {
    /// A tightly packed frame (`stride_bytes = 3 * width`).
    pub fn packed(data: &'a [u8], width: u32, height: u32) -> Self {
        Self {
            data,
            width,
            height,
            stride_bytes: 3 * width as usize,
            truth: SimulatorTruth::Unknown,
        }
    }

    /// The same view with the simulator's ground truth attached.
    pub fn with_truth(self, truth: SimulatorTruth) -> Self {
        Self { truth, ..self }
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
