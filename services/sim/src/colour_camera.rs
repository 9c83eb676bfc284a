//! What a real colour camera does to the light reaching it, for the rich look: exposure and
//! white balance off, a tone curve, vignetting, defocus blur, sensor noise and JPEG
//! compression (many drivers and every recording path compress). The plain look skips it.

use rand::Rng;
use rand_distr::StandardNormal;

/// One frame's camera settings and faults, drawn per scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourCamera {
    /// Overall gain: auto-exposure rarely lands on the renderer's nominal level.
    pub exposure: f32,
    /// Per-channel gains of a white balance that is slightly off.
    pub white_balance: [f32; 3],
    /// Output = input^gamma on 0..1; below 1 lifts shadows as most camera tone curves do.
    pub gamma: f32,
    /// Brightness lost at the image corners, as a fraction.
    pub vignette: f32,
    /// Gaussian blur sigma in pixels (defocus, motion); 0 = sharp.
    pub blur_sigma_px: f32,
    /// Sensor noise sigma in 8-bit units, luminance and per-channel parts.
    pub noise_luma: f32,
    pub noise_chroma: f32,
    /// JPEG quality 1-100, or none for a raw stream.
    pub jpeg_quality: Option<u8>,
}

impl ColourCamera {
    /// A draw of settings covering consumer RGB-D cameras indoors (all ranges chosen here, wide
    /// on purpose: the detector must not learn one camera's rendering).
    pub fn random(rng: &mut impl Rng) -> Self {
        let wb_warmth: f32 = rng.random_range(-0.12..0.12);
        Self {
            exposure: rng.random_range(0.55..1.45),
            white_balance: [
                1.0 + wb_warmth + rng.random_range(-0.04..0.04),
                1.0 + rng.random_range(-0.04..0.04),
                1.0 - wb_warmth + rng.random_range(-0.04..0.04),
            ],
            gamma: rng.random_range(0.7..1.15),
            vignette: rng.random_range(0.0..0.35),
            blur_sigma_px: if rng.random_bool(0.6) {
                rng.random_range(0.3..1.6)
            } else {
                0.0
            },
            noise_luma: rng.random_range(0.5..7.0),
            noise_chroma: rng.random_range(0.0..3.0),
            jpeg_quality: rng.random_bool(0.7).then(|| rng.random_range(35..=95u8)),
        }
    }

    /// Applies the camera to an RGB8 image in place.
    pub fn apply(&self, rgb: &mut [u8], width: usize, rng: &mut impl Rng) {
        let height = rgb.len() / (3 * width);
        let mut img: Vec<f32> = rgb.iter().map(|&c| c as f32 / 255.0).collect();
        let (cx, cy) = ((width as f32 - 1.0) / 2.0, (height as f32 - 1.0) / 2.0);
        let r2_max = cx * cx + cy * cy;
        for v in 0..height {
            for u in 0..width {
                let (du, dv) = (u as f32 - cx, v as f32 - cy);
                let fall = 1.0 - self.vignette * (du * du + dv * dv) / r2_max;
                let i = 3 * (v * width + u);
                for ch in 0..3 {
                    let x = (img[i + ch] * self.exposure * self.white_balance[ch] * fall).max(0.0);
                    img[i + ch] = x.powf(self.gamma);
                }
            }
        }
        if self.blur_sigma_px > 0.0 {
            gaussian_blur(&mut img, width, height, self.blur_sigma_px);
        }
        for (px, out) in img.chunks_exact(3).zip(rgb.chunks_exact_mut(3)) {
            let luma: f32 = self.noise_luma * rng.sample::<f32, _>(StandardNormal);
            for ch in 0..3 {
                let chroma: f32 = self.noise_chroma * rng.sample::<f32, _>(StandardNormal);
                out[ch] = (px[ch] * 255.0 + luma + chroma).round().clamp(0.0, 255.0) as u8;
            }
        }
        if let Some(q) = self.jpeg_quality {
            jpeg_round_trip(rgb, width, height, q);
        }
    }
}

/// Separable Gaussian blur of an interleaved RGB f32 image, edges clamped.
fn gaussian_blur(img: &mut [f32], width: usize, height: usize, sigma: f32) {
    let r = (2.5 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|w| *w /= sum);
    let mut tmp = vec![0.0f32; img.len()];
    let pass = |src: &[f32], dst: &mut [f32], horizontal: bool| {
        for v in 0..height {
            for u in 0..width {
                let mut acc = [0.0f32; 3];
                for (j, w) in k.iter().enumerate() {
                    let o = j as isize - r;
                    let (su, sv) = if horizontal {
                        ((u as isize + o).clamp(0, width as isize - 1) as usize, v)
                    } else {
                        (u, (v as isize + o).clamp(0, height as isize - 1) as usize)
                    };
                    let s = 3 * (sv * width + su);
                    for ch in 0..3 {
                        acc[ch] += w * src[s + ch];
                    }
                }
                let d = 3 * (v * width + u);
                dst[d..d + 3].copy_from_slice(&acc);
            }
        }
    };
    pass(img, &mut tmp, true);
    pass(&tmp, img, false);
}

/// Encodes and decodes the image as JPEG, leaving its blocking and ringing in `rgb`.
fn jpeg_round_trip(rgb: &mut [u8], width: usize, height: usize, quality: u8) {
    let mut encoded = Vec::new();
    let encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut encoded, quality);
    let ok = image::ImageEncoder::write_image(
        encoder,
        rgb,
        width as u32,
        height as u32,
        image::ExtendedColorType::Rgb8,
    )
    .is_ok();
    // An encoder failure on a valid buffer would be a bug in the codec; the frame then stays
    // uncompressed rather than the render failing.
    if !ok {
        return;
    }
    if let Ok(decoded) = image::load_from_memory_with_format(&encoded, image::ImageFormat::Jpeg) {
        let decoded = decoded.to_rgb8();
        if decoded.as_raw().len() == rgb.len() {
            rgb.copy_from_slice(decoded.as_raw());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn gradient(width: usize, height: usize) -> Vec<u8> {
        (0..width * height)
            .flat_map(|i| {
                let u = (i % width) as f32 / width as f32;
                [(u * 200.0) as u8 + 20, 120, (255.0 - u * 200.0) as u8]
            })
            .collect()
    }

    #[test]
    fn neutral_camera_without_noise_keeps_the_image() {
        let cam = ColourCamera {
            exposure: 1.0,
            white_balance: [1.0; 3],
            gamma: 1.0,
            vignette: 0.0,
            blur_sigma_px: 0.0,
            noise_luma: 0.0,
            noise_chroma: 0.0,
            jpeg_quality: None,
        };
        let img = gradient(64, 48);
        let mut out = img.clone();
        cam.apply(&mut out, 64, &mut rand_pcg::Pcg64::seed_from_u64(1));
        assert_eq!(img, out);
    }

    #[test]
    fn jpeg_and_noise_change_the_image_but_keep_its_content() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(2);
        let cam = ColourCamera {
            jpeg_quality: Some(40),
            noise_luma: 3.0,
            blur_sigma_px: 1.0,
            ..ColourCamera::random(&mut rng)
        };
        let img = gradient(64, 48);
        let mut out = img.clone();
        cam.apply(&mut out, 64, &mut rng);
        assert_ne!(img, out);
        // Exposure and gamma move levels, but the red ramp still rises left to right.
        let red_at = |u: usize| out[3 * (24 * 64 + u)] as i32;
        assert!(
            red_at(60) > red_at(4) + 40,
            "{} vs {}",
            red_at(60),
            red_at(4)
        );
    }
}
