//! Frame codecs: RVL for 16-bit depth, QOI for RGB8 colour, both lossless.
//!
//! RVL (Wilson, "Fast lossless depth image compression", ISS 2017) was designed for Kinect depth:
//! the image is read as alternating runs of zeros (no return) and of valid pixels; each valid
//! pixel is stored as the zigzag-coded difference to the previous valid one; run lengths and
//! differences are written in variable-length 4-bit groups (3 data bits, 1 continuation bit). On
//! smooth depth most differences fit one nibble. It is written here rather than taken from a crate
//! because no maintained Rust crate implements it and the whole codec is the two loops below;
//! nibbles are packed two a byte, high nibble first. Colour uses the `qoi` crate (the "Quite OK
//! Image" format): lossless and several times faster than PNG.

/// Why a payload could not be decoded.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CodecError {
    #[error("RVL data ends after {decoded} of {expected} pixels")]
    RvlShort { decoded: usize, expected: usize },
    #[error("RVL run of {run} pixels at pixel {at} overruns the {expected}-pixel image")]
    RvlOverrun {
        at: usize,
        run: usize,
        expected: usize,
    },
    #[error("RVL value at pixel {at} is out of range")]
    RvlValue { at: usize },
    #[error("QOI: {0}")]
    Qoi(String),
    #[error("QOI image is {found_w}×{found_h}×{channels}, the stream's is {width}×{height}×3")]
    QoiSize {
        found_w: u32,
        found_h: u32,
        channels: u8,
        width: u32,
        height: u32,
    },
}

#[derive(Default)]
struct NibbleWriter {
    bytes: Vec<u8>,
    half: bool,
}

impl NibbleWriter {
    fn nibble(&mut self, nibble: u8) {
        if self.half {
            if let Some(last) = self.bytes.last_mut() {
                *last |= nibble;
            }
        } else {
            self.bytes.push(nibble << 4);
        }
        self.half = !self.half;
    }

    fn value(&mut self, mut value: u32) {
        loop {
            let low = (value & 7) as u8;
            value >>= 3;
            if value == 0 {
                self.nibble(low);
                return;
            }
            self.nibble(low | 8);
        }
    }
}

struct NibbleReader<'a> {
    bytes: &'a [u8],
    position: usize,
}

impl NibbleReader<'_> {
    fn nibble(&mut self) -> Option<u8> {
        let byte = *self.bytes.get(self.position / 2)?;
        let nibble = if self.position.is_multiple_of(2) {
            byte >> 4
        } else {
            byte & 15
        };
        self.position += 1;
        Some(nibble)
    }

    /// One variable-length value; `None` at the end of data or past 32 bits.
    fn value(&mut self) -> Option<Option<u32>> {
        let mut value: u64 = 0;
        let mut shift = 0;
        loop {
            let nibble = self.nibble()?;
            value |= u64::from(nibble & 7) << shift;
            if nibble & 8 == 0 {
                return Some(u32::try_from(value).ok());
            }
            shift += 3;
            if shift > 33 {
                return Some(None);
            }
        }
    }
}

/// RVL-compresses a depth image.
pub fn rvl_encode(depth_mm: &[u16]) -> Vec<u8> {
    let mut out = NibbleWriter {
        bytes: Vec::with_capacity(depth_mm.len() / 2),
        half: false,
    };
    let mut previous = 0_i32;
    let mut i = 0;
    while i < depth_mm.len() {
        let zeros = depth_mm[i..].iter().take_while(|&&d| d == 0).count();
        i += zeros;
        let valid = depth_mm[i..].iter().take_while(|&&d| d != 0).count();
        out.value(zeros as u32);
        out.value(valid as u32);
        for &d in &depth_mm[i..i + valid] {
            let delta = i32::from(d) - previous;
            out.value(((delta << 1) ^ (delta >> 31)) as u32);
            previous = i32::from(d);
        }
        i += valid;
    }
    out.bytes
}

/// Decodes an RVL image of exactly `pixels` pixels.
pub fn rvl_decode(bytes: &[u8], pixels: usize) -> Result<Vec<u16>, CodecError> {
    let mut input = NibbleReader { bytes, position: 0 };
    let mut depth_mm = Vec::with_capacity(pixels);
    let mut previous = 0_i32;
    let short = |decoded| CodecError::RvlShort {
        decoded,
        expected: pixels,
    };
    while depth_mm.len() < pixels {
        let at = depth_mm.len();
        let overrun = |run| CodecError::RvlOverrun {
            at,
            run,
            expected: pixels,
        };
        let zeros = input
            .value()
            .ok_or(short(at))?
            .ok_or(CodecError::RvlValue { at })? as usize;
        if zeros > pixels - at {
            return Err(overrun(zeros));
        }
        depth_mm.resize(at + zeros, 0);
        let at = depth_mm.len();
        let valid = input
            .value()
            .ok_or(short(at))?
            .ok_or(CodecError::RvlValue { at })? as usize;
        if valid > pixels - at {
            return Err(CodecError::RvlOverrun {
                at,
                run: valid,
                expected: pixels,
            });
        }
        if zeros == 0 && valid == 0 {
            return Err(short(at));
        }
        for _ in 0..valid {
            let at = depth_mm.len();
            let zigzag = input
                .value()
                .ok_or(short(at))?
                .ok_or(CodecError::RvlValue { at })?;
            let delta = ((zigzag >> 1) as i32) ^ -((zigzag & 1) as i32);
            let value = previous + delta;
            let depth =
                u16::try_from(value).map_err(|_out_of_range| CodecError::RvlValue { at })?;
            depth_mm.push(depth);
            previous = value;
        }
    }
    Ok(depth_mm)
}

/// QOI-compresses an RGB8 image.
pub fn qoi_encode(rgb: &[u8], width_px: u32, height_px: u32) -> Result<Vec<u8>, CodecError> {
    qoi::encode_to_vec(rgb, width_px, height_px).map_err(|e| CodecError::Qoi(e.to_string()))
}

/// Decodes a QOI image that must be `width_px`×`height_px` RGB.
pub fn qoi_decode(bytes: &[u8], width_px: u32, height_px: u32) -> Result<Vec<u8>, CodecError> {
    let (header, rgb) = qoi::decode_to_vec(bytes).map_err(|e| CodecError::Qoi(e.to_string()))?;
    let channels = header.channels.as_u8();
    if header.width != width_px || header.height != height_px || channels != 3 {
        return Err(CodecError::QoiSize {
            found_w: header.width,
            found_h: header.height,
            channels,
            width: width_px,
            height: height_px,
        });
    }
    Ok(rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rvl_round_trips_depth_with_holes_and_edges() {
        let mut depth = vec![0_u16; 512 * 424];
        for (i, d) in depth.iter_mut().enumerate() {
            let (x, y) = (i % 512, i / 512);
            *d = match (x, y) {
                (0..=20, _) => 0,
                (200..=300, 100..=300) => 2500 + (x as u16 % 7),
                _ if (x * 7 + y * 13) % 97 == 0 => 0,
                _ => 4000 + y as u16,
            };
        }
        depth[512 * 424 - 1] = u16::MAX;
        let encoded = rvl_encode(&depth);
        assert!(
            encoded.len() < depth.len(),
            "{} bytes for {} pixels",
            encoded.len(),
            depth.len()
        );
        assert_eq!(rvl_decode(&encoded, depth.len()).unwrap(), depth);
        // All zeros, and no pixels.
        assert_eq!(rvl_decode(&rvl_encode(&[0; 10]), 10).unwrap(), vec![0; 10]);
        assert_eq!(rvl_decode(&rvl_encode(&[]), 0).unwrap(), Vec::<u16>::new());
    }

    #[test]
    fn rvl_refuses_short_and_oversized_data() {
        let depth: Vec<u16> = (1..=100).collect();
        let encoded = rvl_encode(&depth);
        let err = rvl_decode(&encoded[..encoded.len() / 2], 100).unwrap_err();
        assert!(matches!(err, CodecError::RvlShort { .. }), "{err}");
        let err = rvl_decode(&encoded, 50).unwrap_err();
        assert!(matches!(err, CodecError::RvlOverrun { .. }), "{err}");
    }

    #[test]
    fn qoi_round_trips_and_checks_the_size() {
        let rgb: Vec<u8> = (0..64 * 48 * 3).map(|i| (i * 31 % 251) as u8).collect();
        let encoded = qoi_encode(&rgb, 64, 48).unwrap();
        assert_eq!(qoi_decode(&encoded, 64, 48).unwrap(), rgb);
        assert!(matches!(
            qoi_decode(&encoded, 48, 64),
            Err(CodecError::QoiSize { .. })
        ));
    }
}
