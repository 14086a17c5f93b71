//! A minimal reader for NumPy `.npy` files (format 1.0–3.0, little-endian, C order), the decoding
//! of the OpenRadar ADC capture (DESIGN.md §9) into an [`AdcCube`], and the writing of a cube as
//! complex64 `.npy` for the NumPy and OpenRadar peers.

use std::path::{Path, PathBuf};

use num_complex::{Complex32, Complex64};

use crate::cube::AdcCube;
use crate::error::RadarError;

/// An n-dimensional array read from a `.npy` file, converted to complex f64.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// Shape, C (row-major) order.
    pub shape: Vec<usize>,
    /// The `descr` of the file, e.g. `<c16`.
    pub descr: String,
    /// Elements in C order; real types get a zero imaginary part.
    pub data: Vec<Complex64>,
}

fn err(path: &Path, offset: usize, expected: impl Into<String>) -> RadarError {
    RadarError::Npy {
        path: path.to_path_buf(),
        offset: offset as u64,
        expected: expected.into(),
    }
}

/// `cube` as the bytes of a format-1.0 `.npy` file of dtype `<c8`, shape (chirps, antennas,
/// samples), the layout `np.load` gives NumPy and OpenRadar.
pub fn cube_npy_bytes(cube: &AdcCube) -> Vec<u8> {
    let mut h = format!(
        "{{'descr': '<c8', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
        cube.chirps, cube.antennas, cube.samples
    );
    // The header (magic, version, length, dict, newline) is padded to a multiple of 64 bytes.
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut out = Vec::with_capacity(10 + h.len() + 8 * cube.data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(h.len() as u16).to_le_bytes());
    out.extend_from_slice(h.as_bytes());
    for z in &cube.data {
        out.extend_from_slice(&z.re.to_le_bytes());
        out.extend_from_slice(&z.im.to_le_bytes());
    }
    out
}

/// Reads a `.npy` file of dtype `<c16`, `<c8`, `<f8`, `<f4`, `<i2` or `<u2`.
pub fn read_npy(path: impl AsRef<Path>) -> Result<NpyArray, RadarError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| RadarError::Io {
        path: PathBuf::from(path),
        source,
    })?;
    parse_npy(&bytes, path)
}

/// Parses the bytes of a `.npy` file; `path` is only used in error messages.
pub fn parse_npy(bytes: &[u8], path: &Path) -> Result<NpyArray, RadarError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(err(path, 0, "the magic string \\x93NUMPY"));
    }
    let major = bytes[6];
    let (header_len, header_start) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10usize),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(err(path, 8, "a 4-byte header length"));
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        v => return Err(err(path, 6, format!("format version 1, 2 or 3, found {v}"))),
    };
    let data_start = header_start
        .checked_add(header_len)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(|| {
            err(
                path,
                header_start,
                format!("a header of {header_len} bytes inside the file"),
            )
        })?;
    let header = std::str::from_utf8(&bytes[header_start..data_start])
        .map_err(|_| err(path, header_start, "an ASCII/UTF-8 header dictionary"))?;
    let descr = dict_value(header, "descr")
        .and_then(|v| v.strip_prefix('\'').and_then(|v| v.split('\'').next()))
        .ok_or_else(|| err(path, header_start, "a 'descr' entry in the header"))?
        .to_string();
    let fortran = dict_value(header, "fortran_order")
        .ok_or_else(|| err(path, header_start, "a 'fortran_order' entry in the header"))?;
    if !fortran.starts_with("False") {
        return Err(err(path, header_start, "fortran_order False (C order)"));
    }
    let shape_text = dict_value(header, "shape")
        .and_then(|v| v.strip_prefix('('))
        .and_then(|v| v.split(')').next())
        .ok_or_else(|| err(path, header_start, "a 'shape' tuple in the header"))?;
    let mut shape = Vec::new();
    for part in shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
    {
        shape.push(part.parse::<usize>().map_err(|_| {
            err(
                path,
                header_start,
                format!("an integer shape entry, found {part:?}"),
            )
        })?);
    }
    let item = match descr.as_str() {
        "<c16" => 16,
        "<c8" | "<f8" => 8,
        "<f4" => 4,
        "<i2" | "<u2" => 2,
        d => {
            return Err(err(
                path,
                header_start,
                format!("dtype <c16, <c8, <f8, <f4, <i2 or <u2, found {d}"),
            ));
        }
    };
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| {
            err(
                path,
                header_start,
                "a shape whose element count fits in memory",
            )
        })?;
    let payload = &bytes[data_start..];
    if count.checked_mul(item) != Some(payload.len()) {
        return Err(err(
            path,
            data_start,
            format!(
                "{count} elements of {item} bytes ({} bytes) of data, found {} bytes",
                count.saturating_mul(item),
                payload.len()
            ),
        ));
    }
    let f8 = |b: &[u8]| f64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
    let f4 = |b: &[u8]| f32::from_le_bytes(b.try_into().unwrap_or([0; 4])) as f64;
    let data = payload
        .chunks_exact(item)
        .map(|b| match descr.as_str() {
            "<c16" => Complex64::new(f8(&b[..8]), f8(&b[8..])),
            "<c8" => Complex64::new(f4(&b[..4]), f4(&b[4..])),
            "<f8" => Complex64::new(f8(b), 0.0),
            "<f4" => Complex64::new(f4(b), 0.0),
            "<i2" => Complex64::new(i16::from_le_bytes([b[0], b[1]]) as f64, 0.0),
            _ => Complex64::new(u16::from_le_bytes([b[0], b[1]]) as f64, 0.0),
        })
        .collect();
    Ok(NpyArray { shape, descr, data })
}

/// The text after `'key':` in a header dictionary.
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!("'{key}':");
    let i = header.find(&pat)?;
    Some(header[i + pat.len()..].trim_start())
}

/// Decodes one part of the OpenRadar capture: an int16 stored as its unsigned bit pattern.
fn unsigned_to_i16(v: f64) -> Option<f32> {
    if v.fract() != 0.0 || !(0.0..65536.0).contains(&v) {
        return None;
    }
    Some(if v >= 32768.0 {
        (v - 65536.0) as f32
    } else {
        v as f32
    })
}

/// Reads the OpenRadar ADC capture (`openradar_adc_128chirp_8ant_128samp.npy`, DESIGN.md §9): a 3-D
/// complex128 array `chirps × virtual antennas × samples` whose real and imaginary parts each hold
/// an int16 stored unsigned (a part ≥ 32768 stands for part − 65536).
pub fn read_openradar_cube(path: impl AsRef<Path>) -> Result<AdcCube, RadarError> {
    let path = path.as_ref();
    let arr = read_npy(path)?;
    if arr.shape.len() != 3 || !arr.descr.starts_with("<c") {
        return Err(err(
            path,
            0,
            format!(
                "a 3-D complex array (chirps, antennas, samples), found {} {:?}",
                arr.descr, arr.shape
            ),
        ));
    }
    let mut data = Vec::with_capacity(arr.data.len());
    for (i, z) in arr.data.iter().enumerate() {
        match (unsigned_to_i16(z.re), unsigned_to_i16(z.im)) {
            (Some(re), Some(im)) => data.push(Complex32::new(re, im)),
            _ => {
                return Err(err(
                    path,
                    0,
                    format!(
                        "element {i}: integer parts in 0..65536 (int16 stored unsigned), found {z}"
                    ),
                ));
            }
        }
    }
    AdcCube::new(arr.shape[0], arr.shape[1], arr.shape[2], data)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(descr: &str, shape: &str, payload: &[u8]) -> Vec<u8> {
        let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
        while (10 + h.len() + 1) % 64 != 0 {
            h.push(' ');
        }
        h.push('\n');
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend((h.len() as u16).to_le_bytes());
        b.extend(h.as_bytes());
        b.extend(payload);
        b
    }

    #[test]
    fn a_written_cube_reads_back_as_numpy_lays_it_out() {
        let mut cube = AdcCube::zeros(3, 2, 5);
        for (i, z) in cube.data.iter_mut().enumerate() {
            *z = Complex32::new(i as f32, -(i as f32) / 4.0);
        }
        let bytes = cube_npy_bytes(&cube);
        // The 1.0 format's header is padded so that the data starts 64-byte aligned.
        assert_eq!((bytes.len() - 8 * 30) % 64, 0);
        let a = parse_npy(&bytes, Path::new("cube.npy")).unwrap();
        assert_eq!((a.descr.as_str(), &a.shape[..]), ("<c8", &[3, 2, 5][..]));
        // C order: the element [chirp 2][antenna 1][sample 4] is the last one.
        assert_eq!(a.data[2 * 10 + 5 + 4], Complex64::new(29.0, -7.25));
    }

    #[test]
    fn reads_a_small_complex_array() {
        let mut payload = Vec::new();
        for v in [1.0f64, 2.0, 65535.0, 32768.0] {
            payload.extend(v.to_le_bytes());
        }
        let a = parse_npy(&npy("<c16", "(2,)", &payload), Path::new("x.npy")).unwrap();
        assert_eq!(a.shape, vec![2]);
        assert_eq!(a.data[0], Complex64::new(1.0, 2.0));
        assert_eq!(unsigned_to_i16(a.data[1].re), Some(-1.0));
        assert_eq!(unsigned_to_i16(a.data[1].im), Some(-32768.0));
    }

    #[test]
    fn truncated_data_names_file_and_offset() {
        let payload = [0u8; 24];
        let file = npy("<c16", "(2,)", &payload);
        let data_offset = file.len() - payload.len();
        let e = parse_npy(&file, Path::new("cube.npy")).unwrap_err();
        let s = e.to_string();
        let at = format!("byte {data_offset}:");
        assert!(
            s.contains("cube.npy") && s.contains(&at) && s.contains("32 bytes"),
            "{s}"
        );
    }

    #[test]
    fn huge_shape_is_rejected_before_allocating() {
        let e = parse_npy(
            &npy("<c16", "(4294967296, 4294967296, 16)", &[]),
            Path::new("h.npy"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("fits in memory"), "{e}");
    }

    #[test]
    fn bad_magic_and_dtype() {
        assert!(parse_npy(b"not a numpy file", Path::new("a")).is_err());
        let e = parse_npy(&npy("|b1", "(1,)", &[0]), Path::new("b")).unwrap_err();
        assert!(e.to_string().contains("found |b1"), "{e}");
    }
}
