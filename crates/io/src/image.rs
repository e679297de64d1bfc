//! Decoding of map images: PGM (P5 binary and P2 ASCII, 8-bit) and PNG (grey, grey+alpha, RGB,
//! RGBA, palette; 16-bit PNG samples are reduced to 8 bits).

use std::io::Cursor;

use person_search_core::grid::MAX_GRID_SIDE;

/// A decoded image: one 8-bit sample per channel, rows from the top.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Colour channels per pixel (1 grey, 3 RGB), not counting alpha.
    pub colour_channels: usize,
    /// Whether each pixel carries an alpha sample after its colour samples.
    pub has_alpha: bool,
    /// The largest sample value (255 for 8-bit images; PGM files may declare less).
    pub max_value: u16,
    /// Samples, row-major from the top row, `colour_channels + has_alpha` per pixel.
    pub samples: Vec<u8>,
}

impl Image {
    /// Samples per pixel.
    pub fn stride(&self) -> usize {
        self.colour_channels + usize::from(self.has_alpha)
    }
}

/// Decodes a PGM or PNG image, recognised by its first bytes.
///
/// # Errors
/// A human-readable reason (the caller adds the file name).
pub fn decode(bytes: &[u8]) -> Result<Image, String> {
    if bytes.starts_with(b"\x89PNG") {
        decode_png(bytes)
    } else if bytes.starts_with(b"P5") || bytes.starts_with(b"P2") {
        // The magic number is a whole token: `P55` or `P2x` is not a PGM.
        if !bytes
            .get(2)
            .is_some_and(|b| b.is_ascii_whitespace() || *b == b'#')
        {
            let magic: String = String::from_utf8_lossy(&bytes[..bytes.len().min(8)])
                .chars()
                .take_while(|c| !c.is_whitespace())
                .collect();
            return Err(format!(
                "PGM magic number {magic:?} is invalid (expected P5 or P2 followed by whitespace)"
            ));
        }
        decode_pgm(bytes)
    } else if bytes.is_empty() {
        Err("the file is empty".into())
    } else {
        Err("not a PGM (P5/P2) or PNG image (unrecognised first bytes)".into())
    }
}

/// The pixel budget of a map image: at most 2^28 pixels (268 million, e.g. 16384 × 16384),
/// checked from the header before any pixel is decoded. Together with the side limit
/// [`MAX_GRID_SIDE`] it bounds the decoder's memory (at most 1 GiB for RGBA).
pub const MAX_IMAGE_PIXELS: usize = 1 << 28;

fn check_size(width: usize, height: usize) -> Result<(), String> {
    if width == 0 || height == 0 {
        return Err(format!("image size {width} x {height} is empty"));
    }
    if width > MAX_GRID_SIDE || height > MAX_GRID_SIDE {
        return Err(format!(
            "image size {width} x {height} is too large (at most {MAX_GRID_SIDE} pixels a side)"
        ));
    }
    if width * height > MAX_IMAGE_PIXELS {
        return Err(format!(
            "image size {width} x {height} is too large ({} pixels, over the budget of \
             {MAX_IMAGE_PIXELS} = 2^28 pixels)",
            width * height
        ));
    }
    Ok(())
}

/// Splits the PGM header into tokens, skipping `#` comments; returns the tokens and the offset
/// just after the single whitespace byte that ends the header.
fn pgm_header(bytes: &[u8], count: usize) -> Result<(Vec<String>, usize), String> {
    let mut tokens = Vec::new();
    let mut k = 0;
    while tokens.len() < count {
        // Skip whitespace and comments.
        loop {
            match bytes.get(k) {
                Some(b) if b.is_ascii_whitespace() => k += 1,
                Some(b'#') => {
                    while let Some(&b) = bytes.get(k) {
                        k += 1;
                        if b == b'\n' || b == b'\r' {
                            break;
                        }
                    }
                }
                Some(_) => break,
                None => return Err("PGM header is truncated".into()),
            }
        }
        let start = k;
        while bytes
            .get(k)
            .is_some_and(|b| !b.is_ascii_whitespace() && *b != b'#')
        {
            k += 1;
        }
        tokens.push(String::from_utf8_lossy(&bytes[start..k]).into_owned());
    }
    match bytes.get(k) {
        Some(b) if b.is_ascii_whitespace() => Ok((tokens, k + 1)),
        Some(_) => Err("PGM header must end with one whitespace byte".into()),
        None => Ok((tokens, k)),
    }
}

fn parse_uint(token: &str, what: &str) -> Result<usize, String> {
    token
        .parse::<usize>()
        .map_err(|_| format!("PGM header: {what} {token:?} is not a whole number"))
}

fn decode_pgm(bytes: &[u8]) -> Result<Image, String> {
    let (tokens, data_start) = pgm_header(bytes, 4)?;
    let width = parse_uint(&tokens[1], "width")?;
    let height = parse_uint(&tokens[2], "height")?;
    let max = parse_uint(&tokens[3], "maximum value")?;
    check_size(width, height)?;
    if max == 0 {
        return Err("PGM maximum value is 0 (expected 1 to 255)".into());
    }
    if max > 255 {
        return Err(format!(
            "16-bit PGM (maximum value {max}) is not supported: convert the image to 8-bit \
             (maximum value 255)"
        ));
    }
    let n = width * height;
    let samples = if tokens[0] == "P5" {
        let data = &bytes[data_start.min(bytes.len())..];
        if data.len() < n {
            return Err(format!(
                "image data is truncated: expected {n} bytes for {width} x {height} pixels, \
                 found {}",
                data.len()
            ));
        }
        if data.len() > n {
            return Err(format!(
                "image data has {} bytes more than the {width} x {height} pixels the header \
                 declares",
                data.len() - n
            ));
        }
        data.to_vec()
    } else {
        let text = &bytes[data_start.min(bytes.len())..];
        let mut out = Vec::with_capacity(n);
        for tok in text
            .split(u8::is_ascii_whitespace)
            .filter(|t| !t.is_empty())
        {
            if out.len() == n {
                return Err(format!(
                    "image data has more values than the {width} x {height} pixels the header \
                     declares"
                ));
            }
            let s = String::from_utf8_lossy(tok);
            let v: usize = s
                .parse()
                .map_err(|_| format!("PGM pixel value {s:?} is not a whole number"))?;
            if v > max {
                return Err(format!(
                    "PGM pixel value {v} exceeds the declared maximum {max}"
                ));
            }
            out.push(v as u8);
        }
        if out.len() < n {
            return Err(format!(
                "image data is truncated: expected {n} values for {width} x {height} pixels, \
                 found {}",
                out.len()
            ));
        }
        out
    };
    if tokens[0] == "P5"
        && let Some(v) = samples.iter().find(|&&v| usize::from(v) > max)
    {
        return Err(format!(
            "PGM pixel value {v} exceeds the declared maximum {max}"
        ));
    }
    Ok(Image {
        width,
        height,
        colour_channels: 1,
        has_alpha: false,
        max_value: max as u16,
        samples,
    })
}

fn decode_png(bytes: &[u8]) -> Result<Image, String> {
    // The size from the IHDR chunk (always first: length, "IHDR", width, height) is checked
    // before the decoder reads anything else.
    if bytes.len() >= 24 && &bytes[12..16] == b"IHDR" {
        let be =
            |k: usize| u32::from_be_bytes([bytes[k], bytes[k + 1], bytes[k + 2], bytes[k + 3]]);
        check_size(be(16) as usize, be(20) as usize)?;
    }
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder
        .read_info()
        .map_err(|e| format!("PNG cannot be decoded: {e}"))?;
    let (width, height) = {
        let info = reader.info();
        (info.width as usize, info.height as usize)
    };
    check_size(width, height)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| "PNG is too large to decode".to_string())?;
    let mut buf = vec![0u8; size];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("PNG cannot be decoded (truncated or corrupt data): {e}"))?;
    buf.truncate(frame.buffer_size());
    let (colour_channels, has_alpha) = match frame.color_type {
        png::ColorType::Grayscale => (1, false),
        png::ColorType::GrayscaleAlpha => (1, true),
        png::ColorType::Rgb => (3, false),
        png::ColorType::Rgba => (3, true),
        png::ColorType::Indexed => {
            return Err("PNG palette could not be expanded".into());
        }
    };
    let stride = colour_channels + usize::from(has_alpha);
    // Drop any row padding (8-bit output has none, but be exact).
    let line = frame.line_size;
    let samples = if line == width * stride {
        buf
    } else {
        let mut out = Vec::with_capacity(width * height * stride);
        for r in 0..height {
            out.extend_from_slice(&buf[r * line..r * line + width * stride]);
        }
        out
    };
    Ok(Image {
        width,
        height,
        colour_channels,
        has_alpha,
        max_value: 255,
        samples,
    })
}

/// Encodes grey samples (rows from the top) as a binary PGM (P5, maximum 255).
pub fn encode_pgm(width: usize, height: usize, grey: &[u8]) -> Vec<u8> {
    assert_eq!(
        grey.len(),
        width * height,
        "sample count must be width × height"
    );
    let mut out = format!("P5\n# CREATOR: person-search\n{width} {height}\n255\n").into_bytes();
    out.extend_from_slice(grey);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p5_and_p2_agree() {
        let p5 = encode_pgm(3, 2, &[0, 205, 254, 255, 10, 100]);
        let p2 = b"P2\n# comment\n3 2\n255\n0 205 254\n255 10 100\n";
        let a = decode(&p5).unwrap();
        let b = decode(p2).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.samples, vec![0, 205, 254, 255, 10, 100]);
    }

    #[test]
    fn pgm_errors() {
        assert!(
            decode(b"P5\n3 2\n255\n\x00\x01")
                .unwrap_err()
                .contains("truncated")
        );
        assert!(decode(b"P5\n3 2\n65535\n").unwrap_err().contains("16-bit"));
        assert!(
            decode(b"P2\n2 1\n255\n1")
                .unwrap_err()
                .contains("truncated")
        );
        assert!(
            decode(b"P2\n2 1\n255\n1 300")
                .unwrap_err()
                .contains("exceeds")
        );
        assert!(decode(b"P5\n0 2\n255\n").unwrap_err().contains("empty"));
        assert!(decode(b"P5\nx 2\n255\n").unwrap_err().contains("width"));
        assert!(decode(b"GIF89a").unwrap_err().contains("unrecognised"));
        assert!(decode(b"").unwrap_err().contains("empty"));
        assert!(
            decode(b"\x89PNG\r\n\x1a\n\0\0")
                .unwrap_err()
                .contains("PNG")
        );
    }
}
