//! The real xWR16xx SDK 3.x capture decodes to the values another program printed for it
//! (xwr16xx_sdk3_uart.expected.csv): every frame, every object, within the printed precision.

use std::collections::BTreeMap;

use uavsafe_sensors::ti_uart::{self, Sdk, UartItem, UartOptions, UartReader};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/radar");

/// Expected rows per frame: (x, y, z, velocity, snr, noise), plus the numTLVs the comment gives.
fn expected() -> BTreeMap<u32, (usize, Vec<[f64; 6]>)> {
    let text = std::fs::read_to_string(format!("{DIR}/xwr16xx_sdk3_uart.expected.csv")).unwrap();
    let mut m: BTreeMap<u32, (usize, Vec<[f64; 6]>)> = BTreeMap::new();
    for line in text.lines().skip(1) {
        if let Some(c) = line.strip_prefix("# Frame ") {
            // "# Frame 316: DetectedObjs=4 : numTLVs=5"
            let (f, rest) = c.split_once(':').unwrap();
            let n_tlv = rest.rsplit_once('=').unwrap().1.trim().parse().unwrap();
            m.entry(f.parse().unwrap()).or_default().0 = n_tlv;
            continue;
        }
        let v: Vec<&str> = line.split(',').collect();
        let mut row = [0f64; 6];
        for (i, r) in row.iter_mut().enumerate() {
            *r = v[2 + i].trim().parse().unwrap();
        }
        m.entry(v[0].parse().unwrap()).or_default().1.push(row);
    }
    m
}

#[test]
fn real_capture_matches_expected_csv() {
    let exp = expected();
    assert_eq!(exp.len(), 101);
    let path = format!("{DIR}/xwr16xx_sdk3_uart.dat");
    let mut seen = 0;
    for item in UartReader::open(&path, UartOptions::default()).unwrap() {
        let f = match item.unwrap() {
            UartItem::Frame(f) => f,
            UartItem::Issue(i) => panic!("the real capture is clean, got {i}"),
        };
        assert_eq!(f.sdk, Sdk::V3);
        let (n_tlv, rows) = &exp[&f.frame_number];
        assert_eq!(f.points.len(), rows.len(), "frame {}", f.frame_number);
        // TLV 1 and 7 are decoded; the rest are kept raw.
        assert_eq!(2 + f.other_tlvs.len(), *n_tlv, "frame {}", f.frame_number);
        for (p, r) in f.points.iter().zip(rows) {
            // Positions are printed with 5 decimals, SNR and noise as integers of 0.1 dB.
            for (got, want) in [
                (p.x, r[0]),
                (p.y, r[1]),
                (p.z, r[2]),
                (p.velocity_mps, r[3]),
            ] {
                assert!(
                    (got as f64 - want).abs() <= 0.5e-5 + 1e-7,
                    "frame {}: {got} vs {want}",
                    f.frame_number
                );
            }
            assert_eq!((p.snr_db.unwrap() as f64 * 10.0).round(), r[4]);
            assert_eq!((p.noise_db.unwrap() as f64 * 10.0).round(), r[5]);
        }
        seen += 1;
    }
    assert_eq!(seen, 101);
    let s = ti_uart::summarize(&path, &UartOptions::default()).unwrap();
    assert_eq!((s.sdk, s.frames, s.issues), (Some(3), 101, 0));
    assert_eq!(
        s.points as usize,
        exp.values().map(|v| v.1.len()).sum::<usize>()
    );
    assert_eq!((s.first_frame, s.last_frame), (Some(316), Some(416)));
}

#[test]
fn real_capture_survives_garbage_and_a_cut() {
    let bytes = std::fs::read(format!("{DIR}/xwr16xx_sdk3_uart.dat")).unwrap();
    // Garbage in front, then the capture with 100 bytes cut out of its third frame.
    let mut s = b"noise on the line".to_vec();
    let frame_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let cut = 2 * frame_len + 50; // inside frame 3 (the first frames all have the same length)
    s.extend_from_slice(&bytes[..cut]);
    s.extend_from_slice(&bytes[cut + 100..]);
    let items: Vec<UartItem> = UartReader::new(&s[..], "cut", UartOptions::default())
        .map(|i| i.unwrap())
        .collect();
    let issues: Vec<_> = items
        .iter()
        .filter_map(|i| match i {
            UartItem::Issue(i) => Some(i.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(issues.len(), 2, "{issues:?}");
    assert_eq!(issues[0].offset, 0);
    assert_eq!(issues[0].kind, ti_uart::IssueKind::Garbage);
    assert_eq!(issues[1].kind, ti_uart::IssueKind::Truncated);
    assert_eq!(issues[1].offset, 17 + 2 * frame_len as u64);
    let frames = items
        .iter()
        .filter(|i| matches!(i, UartItem::Frame(_)))
        .count();
    assert_eq!(frames, 100);
}
