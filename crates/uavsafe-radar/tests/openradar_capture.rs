//! The range and Doppler FFTs on a real TI ADC capture (OpenRadar's sample cube, DESIGN.md §9),
//! compared with the map the OpenRadar package (`mmwave.dsp`) computes from the same cube.

use std::path::PathBuf;
use std::process::Command;

use uavsafe_radar::npy::read_openradar_cube;
use uavsafe_radar::{
    Complex32, Detector, DetectorConfig, RadarParams, RangeDopplerProcessor, Window,
};

fn capture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/radar/openradar_adc_128chirp_8ant_128samp.npy")
}

#[test]
fn capture_decodes_to_its_int16_samples() {
    let cube = read_openradar_cube(capture()).unwrap();
    assert_eq!((cube.chirps, cube.antennas, cube.samples), (128, 8, 128));
    // numpy reads element [0, 0, 0:2] as 24+65433j, 53+65398j: int16 parts 24−103j, 53−138j.
    assert_eq!(cube.at(0, 0, 0), Complex32::new(24.0, -103.0));
    assert_eq!(cube.at(0, 0, 1), Complex32::new(53.0, -138.0));
    assert!(
        cube.data
            .iter()
            .all(|z| z.re.abs() <= 32768.0 && z.im.abs() <= 32768.0)
    );
    RadarParams::openradar_capture().validate().unwrap();
    cube.check_against(&RadarParams::openradar_capture())
        .unwrap();
}

#[test]
fn detection_chain_runs_on_real_samples() {
    let p = RadarParams::openradar_capture();
    let cube = read_openradar_cube(capture()).unwrap();
    let mut det = Detector::new(&p, &DetectorConfig::paper()).unwrap();
    let dets = det.detect(&cube, 0, 0).unwrap();
    assert!(!dets.is_empty() && dets.len() <= 100);
    for d in &dets {
        assert!(d.range_m >= 0.0 && (d.range_m as f64) <= p.max_range_m());
        assert!((d.doppler_mps.abs() as f64) >= 0.36 - 1e-6);
        assert!(d.azimuth_rad.abs() <= std::f32::consts::FRAC_PI_2 && d.snr_db >= 10.0);
    }
}

/// Pearson correlation of two equally long series.
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len())
        .max_by(|&i, &j| v[i].total_cmp(&v[j]))
        .unwrap_or(0)
}

#[test]
fn range_doppler_map_matches_openradar() {
    let Ok(python) = std::env::var("UAVSAFE_PYTHON") else {
        println!("skipped: UAVSAFE_PYTHON not set");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("peer.bin");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/openradar_rd_map.py");
    let status = Command::new(&python)
        .arg(&script)
        .arg(capture())
        .arg(&out)
        .status()
        .expect("run UAVSAFE_PYTHON");
    assert!(status.success(), "{} failed", script.display());
    let bytes = std::fs::read(&out).unwrap();
    let peer: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect();
    let cube = read_openradar_cube(capture()).unwrap();
    let cells = cube.samples * cube.chirps;
    assert_eq!(peer.len(), 2 * cells);
    for (k, window) in [Window::Rectangular, Window::Hann].into_iter().enumerate() {
        let mut proc = RangeDopplerProcessor::new(cube.chirps, cube.samples, window, window);
        let ours: Vec<f64> = proc
            .process(&cube)
            .unwrap()
            .log2_magnitude_sum()
            .iter()
            .map(|&x| x as f64)
            .collect();
        let theirs = &peer[k * cells..(k + 1) * cells];
        let r = correlation(&ours, theirs);
        let max_diff = ours
            .iter()
            .zip(theirs)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!("{window:?}: correlation {r:.8}, max |difference| {max_diff:.2e} (log2 units)");
        assert!(r > 0.9999, "{window:?}: correlation {r}");
        assert_eq!(argmax(&ours), argmax(theirs), "{window:?}: peak cell");
        // Strongest moving cell (zero-Doppler column masked) must agree too.
        let mask = |v: &[f64]| -> Vec<f64> {
            v.iter()
                .enumerate()
                .map(|(i, &x)| {
                    if i % cube.chirps == cube.chirps / 2 {
                        f64::MIN
                    } else {
                        x
                    }
                })
                .collect()
        };
        assert_eq!(
            argmax(&mask(&ours)),
            argmax(&mask(theirs)),
            "{window:?}: moving peak"
        );
        // f32 vs f64 FFTs of int16 data: far below one dB (1 log2 unit = 6 dB), summed over 8 antennas.
        assert!(max_diff < 0.05, "{window:?}: {max_diff}");
    }
}
