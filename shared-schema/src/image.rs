//! Borrowed image views: decoding a frame points into the receive buffer, never copies.

use crate::geometry::Pose;
use crate::limits::{MAX_DEPTH_PIXELS, MAX_RGB_PIXELS};
use serde::{Deserialize, Serialize};

/// Why an image view was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageError {
    /// Width or height is zero.
    Empty,
    /// More pixels than the compile-time maximum.
    TooLarge,
    /// The byte count does not match width x height x bytes per pixel.
    SizeMismatch,
    /// The size differs from the one required (e.g. the model's input size).
    WrongSize,
}

/// An RGB image, 3 bytes per pixel, row 0 at the top, rows contiguous.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
pub struct RgbView<'a> {
    /// Width in pixels.
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
    /// `width * height * 3` bytes.
    pub data: &'a [u8],
}

impl RgbView<'_> {
    /// Checks the size against the data and the compile-time maximum.
    pub fn validate(&self) -> Result<(), ImageError> {
        let pixels = check_pixels(self.width, self.height, MAX_RGB_PIXELS)?;
        if self.data.len() != pixels * 3 {
            return Err(ImageError::SizeMismatch);
        }
        Ok(())
    }

    /// Validates and also requires a given size.
    pub fn validate_size(&self, width: u16, height: u16) -> Result<(), ImageError> {
        self.validate()?;
        if (self.width, self.height) != (width, height) {
            return Err(ImageError::WrongSize);
        }
        Ok(())
    }
}

/// Unit and encoding of depth pixels (little-endian).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthUnit {
    /// `f32` metres along the optical axis; non-finite = no reading.
    Metres,
    /// `u16` millimetres along the optical axis; 0 = no reading.
    Millimetres,
}

impl DepthUnit {
    /// Bytes per pixel.
    pub fn bytes(self) -> usize {
        match self {
            DepthUnit::Metres => 4,
            DepthUnit::Millimetres => 2,
        }
    }
}

/// A depth image, row 0 at the top, z-depth along the optical axis.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
pub struct DepthView<'a> {
    /// Width in pixels.
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
    /// Encoding of `data`.
    pub unit: DepthUnit,
    /// `width * height * unit.bytes()` bytes.
    pub data: &'a [u8],
}

impl DepthView<'_> {
    /// Checks the size against the data and the compile-time maximum.
    pub fn validate(&self) -> Result<(), ImageError> {
        let pixels = check_pixels(self.width, self.height, MAX_DEPTH_PIXELS)?;
        if self.data.len() != pixels * self.unit.bytes() {
            return Err(ImageError::SizeMismatch);
        }
        Ok(())
    }

    /// Depth of pixel `(col, row)` in metres; `None` for no reading or out of range.
    // Inlined across crates: the localiser calls it for every pixel (docs/BENCHMARKS.md,
    // "Control step").
    #[inline]
    pub fn metres(&self, col: usize, row: usize) -> Option<f32> {
        if col >= self.width as usize || row >= self.height as usize {
            return None;
        }
        let i = row * self.width as usize + col;
        let d = match self.unit {
            DepthUnit::Metres => {
                let b = self.data.get(i * 4..i * 4 + 4)?;
                f32::from_le_bytes([b[0], b[1], b[2], b[3]])
            }
            DepthUnit::Millimetres => {
                let b = self.data.get(i * 2..i * 2 + 2)?;
                match u16::from_le_bytes([b[0], b[1]]) {
                    0 => return None,
                    mm => mm as f32 / 1000.0,
                }
            }
        };
        (d.is_finite() && d > 0.0).then_some(d)
    }
}

/// An eye-in-hand depth image with the camera pose at capture time.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct DepthObservation<'a> {
    /// The depth pixels.
    #[serde(borrow)]
    pub depth: DepthView<'a>,
    /// Eye-in-hand camera pose (camera to robot frame) when the image was taken.
    pub pose: Pose,
}

fn check_pixels(width: u16, height: u16, max: usize) -> Result<usize, ImageError> {
    let pixels = width as usize * height as usize;
    if pixels == 0 {
        return Err(ImageError::Empty);
    }
    if pixels > max {
        return Err(ImageError::TooLarge);
    }
    Ok(pixels)
}
