//! Writers of out-of-box-demo UART frames from the documented layout: SDK 1.x (xWR14xx, Q-format
//! objects; used by tests and the simulator) and SDK 3.x (float points + side info; used by tests).

use super::{HEADER_LEN_V1, HEADER_LEN_V3, MAGIC, UartError};

/// The demo pads every frame to a multiple of this many bytes.
const SEGMENT: usize = 32;
/// The SDK version word written into SDK 1.x headers (1.2.0.5).
pub const VERSION_V1: u32 = 0x0102_0005;
/// The SDK version word written into SDK 3.x headers (3.4.0.3).
pub const VERSION_V3: u32 = 0x0304_0003;
/// Platform word of the xWR14xx.
pub const PLATFORM_XWR14XX: u32 = 0x000A_1443;
/// Platform word of the xWR16xx.
pub const PLATFORM_XWR16XX: u32 = 0x000A_1642;

/// One SDK 1.x detected object; positions in metres are quantised to the frame's Q-format.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V1Object {
    /// Range bin.
    pub range_idx: u16,
    /// Signed Doppler bin (velocity = dopplerIdx × v_res).
    pub doppler_idx: i16,
    /// Peak value of the detection (linear, as the demo reports it).
    pub peak_val: u16,
    /// Position (x, y, z) in metres.
    pub xyz_m: [f32; 3],
}

/// One SDK 3.x point with its side info.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V3Point {
    /// Position (x, y, z) in metres.
    pub xyz_m: [f32; 3],
    /// Radial velocity, m/s.
    pub velocity_mps: f32,
    /// SNR in units of 0.1 dB.
    pub snr_01db: u16,
    /// Noise in units of 0.1 dB.
    pub noise_01db: u16,
}

fn header(out: &mut Vec<u8>, fields: &[u32]) {
    out.extend_from_slice(&MAGIC);
    for f in fields {
        out.extend_from_slice(&f.to_le_bytes());
    }
}

fn tlv(out: &mut Vec<u8>, ty: u32, payload: &[u8]) -> Result<(), UartError> {
    let len = u32::try_from(payload.len())
        .map_err(|_| UartError::Encode(format!("TLV type {ty} of {} bytes", payload.len())))?;
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(payload);
    Ok(())
}

/// Pads the frame that starts at `start` and patches its totalPacketLen.
fn finish(out: &mut Vec<u8>, start: usize) -> Result<(), UartError> {
    let len = (out.len() - start).div_ceil(SEGMENT) * SEGMENT;
    out.resize(start + len, 0);
    let len =
        u32::try_from(len).map_err(|_| UartError::Encode(format!("a frame of {len} bytes")))?;
    out[start + 12..start + 16].copy_from_slice(&len.to_le_bytes());
    Ok(())
}

/// Quantises metres to Q-format `q`, rounding to nearest.
fn to_q(v: f32, q: u16) -> Result<i16, UartError> {
    let s = (v as f64 * (1u32 << q) as f64).round();
    if !(i16::MIN as f64..=i16::MAX as f64).contains(&s) {
        return Err(UartError::Encode(format!(
            "{v} m does not fit int16 in Q{q}"
        )));
    }
    Ok(s as i16)
}

/// Appends one SDK 1.x (xWR14xx) frame: 36-byte header, TLV 1 (objects in Q-format `q_format`,
/// 0..=15), then `extra_tlvs` as given, padded to 32 bytes.
pub fn write_frame_v1(
    out: &mut Vec<u8>,
    frame_number: u32,
    time_cpu_cycles: u32,
    q_format: u16,
    objects: &[V1Object],
    extra_tlvs: &[(u32, &[u8])],
) -> Result<(), UartError> {
    if q_format > 15 {
        return Err(UartError::Encode(format!("xyzQFormat {q_format} (0..=15)")));
    }
    let n = u16::try_from(objects.len())
        .map_err(|_| UartError::Encode(format!("{} objects (at most 65535)", objects.len())))?;
    let start = out.len();
    let num_tlvs = 1 + extra_tlvs.len() as u32;
    header(
        out,
        &[
            VERSION_V1,
            0,
            PLATFORM_XWR14XX,
            frame_number,
            time_cpu_cycles,
            n as u32,
            num_tlvs,
        ],
    );
    debug_assert_eq!(out.len() - start, HEADER_LEN_V1);
    let mut p = Vec::with_capacity(4 + 12 * objects.len());
    p.extend_from_slice(&n.to_le_bytes());
    p.extend_from_slice(&q_format.to_le_bytes());
    for o in objects {
        p.extend_from_slice(&o.range_idx.to_le_bytes());
        p.extend_from_slice(&o.doppler_idx.to_le_bytes());
        p.extend_from_slice(&o.peak_val.to_le_bytes());
        for v in o.xyz_m {
            p.extend_from_slice(&to_q(v, q_format)?.to_le_bytes());
        }
    }
    tlv(out, 1, &p)?;
    for (ty, payload) in extra_tlvs {
        tlv(out, *ty, payload)?;
    }
    finish(out, start)
}

/// Appends one SDK 3.x frame: 40-byte header, TLV 1 (points), TLV 7 (side info), then
/// `extra_tlvs`, padded to 32 bytes.
pub fn write_frame_v3(
    out: &mut Vec<u8>,
    frame_number: u32,
    time_cpu_cycles: u32,
    sub_frame_number: u32,
    points: &[V3Point],
    extra_tlvs: &[(u32, &[u8])],
) -> Result<(), UartError> {
    let n = u32::try_from(points.len())
        .map_err(|_| UartError::Encode(format!("{} points", points.len())))?;
    let start = out.len();
    let num_tlvs = 2 + extra_tlvs.len() as u32;
    header(
        out,
        &[
            VERSION_V3,
            0,
            PLATFORM_XWR16XX,
            frame_number,
            time_cpu_cycles,
            n,
            num_tlvs,
            sub_frame_number,
        ],
    );
    debug_assert_eq!(out.len() - start, HEADER_LEN_V3);
    let mut p = Vec::with_capacity(16 * points.len());
    let mut s = Vec::with_capacity(4 * points.len());
    for pt in points {
        for v in pt.xyz_m {
            p.extend_from_slice(&v.to_le_bytes());
        }
        p.extend_from_slice(&pt.velocity_mps.to_le_bytes());
        s.extend_from_slice(&pt.snr_01db.to_le_bytes());
        s.extend_from_slice(&pt.noise_01db.to_le_bytes());
    }
    tlv(out, 1, &p)?;
    tlv(out, 7, &s)?;
    for (ty, payload) in extra_tlvs {
        tlv(out, *ty, payload)?;
    }
    finish(out, start)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ti_uart::{Sdk, UartItem, UartOptions, UartReader};

    fn obj(range_idx: u16, doppler_idx: i16, xyz_m: [f32; 3]) -> V1Object {
        V1Object {
            range_idx,
            doppler_idx,
            peak_val: 1234,
            xyz_m,
        }
    }

    #[test]
    fn v1_layout_and_q_format_match_hand_computed_bytes() {
        let mut out = Vec::new();
        // Q9: 0.3 m -> round(0.3 * 512) = 154; -1.25 m -> -640; 2.0 m -> 1024.
        write_frame_v1(&mut out, 42, 7, 9, &[obj(5, -3, [0.3, 2.0, -1.25])], &[]).unwrap();
        assert_eq!(&out[..8], &MAGIC);
        // 36 header + 8 TLV header + 4 descriptor + 12 object = 60, padded to 64.
        assert_eq!(out.len(), 64);
        assert_eq!(u32::from_le_bytes(out[12..16].try_into().unwrap()), 64);
        assert_eq!(u32::from_le_bytes(out[20..24].try_into().unwrap()), 42);
        assert_eq!(u32::from_le_bytes(out[28..32].try_into().unwrap()), 1); // numDetectedObj
        assert_eq!(u32::from_le_bytes(out[36..40].try_into().unwrap()), 1); // TLV type
        assert_eq!(u32::from_le_bytes(out[40..44].try_into().unwrap()), 16); // TLV length
        assert_eq!(u16::from_le_bytes(out[44..46].try_into().unwrap()), 1); // numObj
        assert_eq!(u16::from_le_bytes(out[46..48].try_into().unwrap()), 9); // Q
        let i16_at = |i: usize| i16::from_le_bytes(out[i..i + 2].try_into().unwrap());
        assert_eq!(
            (i16_at(48), i16_at(50), i16_at(54), i16_at(56), i16_at(58)),
            (5, -3, 154, 1024, -640)
        );

        let opts = UartOptions {
            v_res_mps: 0.12,
            ..UartOptions::default()
        };
        let items: Vec<_> = UartReader::new(&out[..], "v1", opts)
            .map(|i| i.unwrap())
            .collect();
        let [UartItem::Frame(f)] = &items[..] else {
            panic!("{items:?}")
        };
        assert_eq!((f.sdk, f.frame_number, f.time_cpu_cycles), (Sdk::V1, 42, 7));
        let p = f.points[0];
        assert_eq!((p.x, p.y, p.z), (154.0 / 512.0, 2.0, -1.25));
        // velocity = dopplerIdx x v_res = -3 x 0.12 m/s.
        assert!((p.velocity_mps + 0.36).abs() < 1e-6);
        assert_eq!((p.range_idx, p.doppler_idx), (Some(5), Some(-3)));
    }

    #[test]
    fn v1_values_round_trip_within_half_a_q_step() {
        let q = 10;
        let r = 0.178f32;
        // Point targets at range bins 6..44 and azimuths -60..60 degrees, on the floor 1 m down.
        let objs: Vec<V1Object> = (0..20)
            .map(|k| {
                let bin = 6 + 2 * k as u16;
                let az = (-60.0 + 6.0 * k as f32).to_radians();
                let range = bin as f32 * r;
                let ground = (range * range - 1.0).sqrt();
                obj(
                    bin,
                    k as i16 - 10,
                    [ground * az.sin(), ground * az.cos(), -1.0],
                )
            })
            .collect();
        let mut out = Vec::new();
        write_frame_v1(&mut out, 1, 0, q, &objs, &[(2, &[1, 2, 3, 4])]).unwrap();
        assert_eq!(out.len() % 32, 0);
        let items: Vec<_> = UartReader::new(&out[..], "v1", UartOptions::default())
            .map(|i| i.unwrap())
            .collect();
        let [UartItem::Frame(f)] = &items[..] else {
            panic!("{items:?}")
        };
        assert_eq!(f.other_tlvs, vec![(2, vec![1, 2, 3, 4])]);
        let step = 1.0 / (1 << q) as f32;
        for (o, p) in objs.iter().zip(&f.points) {
            for (a, b) in o.xyz_m.iter().zip([p.x, p.y, p.z]) {
                assert!((a - b).abs() <= step / 2.0, "{a} vs {b}");
            }
            // The decoded point lies in its range bin: |xyz| = rangeIdx x range resolution.
            let d = p.to_detection(0, 1);
            assert!((d.range_m - o.range_idx as f32 * r).abs() < 2.0 * step);
        }
    }

    #[test]
    fn unencodable_values_are_errors() {
        let mut out = Vec::new();
        // Q15 holds at most 32767 / 32768 m.
        assert!(write_frame_v1(&mut out, 0, 0, 15, &[obj(0, 0, [1.5, 0.0, 0.0])], &[]).is_err());
        assert!(write_frame_v1(&mut out, 0, 0, 16, &[], &[]).is_err());
    }
}
