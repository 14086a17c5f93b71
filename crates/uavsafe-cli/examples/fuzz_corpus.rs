//! Writes the seed corpus of the fuzz targets in `fuzz/` (one folder per target) from the real
//! files of `../shared/data` and a short simulated recording, each seed cut to at most
//! `--max-bytes`: small, valid inputs from which libFuzzer's mutations reach deep into each parser.
//!
//! `cargo run --release -p uavsafe-cli --example fuzz_corpus -- OUT [--shared DIR] [--max-bytes N]`
//!
//! It lives in this crate, the top of the workspace, because it needs every parser's writer side:
//! the simulator, the AEDAT and TI UART writers, and tract's ONNX protobuf types.

use std::error::Error;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use prost::Message;
use tract_onnx::pb::{
    AttributeProto, GraphProto, ModelProto, NodeProto, OperatorSetIdProto, TensorProto,
    TensorShapeProto, TypeProto, ValueInfoProto, attribute_proto, tensor_proto, tensor_shape_proto,
    type_proto,
};
use uavsafe_sensors::Frame;
use uavsafe_sensors::aedat::{
    AedatReader, AedatWriter, Compression, Packet, StreamKind, StreamSpec,
};
use uavsafe_sensors::ti_uart::{V1Object, V3Point, write_frame_v1, write_frame_v3};
use uavsafe_sim::{SimOptions, simulate_dataset};

/// The separator of multi-file inputs (`fuzz/common/mod.rs`).
const SEP: &[u8] = b"\n--8<--\n";

struct Corpus {
    out: PathBuf,
    max: usize,
    written: usize,
}

impl Corpus {
    /// Writes `bytes` as seed `name` of `target`, unless it is larger than the limit.
    fn put(&mut self, target: &str, name: &str, bytes: &[u8]) -> Result<(), Box<dyn Error>> {
        if bytes.len() > self.max {
            println!(
                "{target}/{name}: {} bytes, over the limit; left out",
                bytes.len()
            );
            return Ok(());
        }
        let dir = self.out.join(target);
        std::fs::create_dir_all(&dir)?;
        std::fs::write(dir.join(name), bytes)?;
        self.written += 1;
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |f: &str| {
        args.iter()
            .position(|a| a == f)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let out = PathBuf::from(
        args.first()
            .ok_or("usage: fuzz_corpus OUT [--shared DIR] [--max-bytes N]")?,
    );
    let shared = flag("--shared")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    let max = flag("--max-bytes")
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(64 << 10);
    let mut c = Corpus {
        out,
        max,
        written: 0,
    };

    // The simulator's output: a hover and a fly acquisition of 0.3 s.
    let sim = tempfile::tempdir()?;
    let opts = SimOptions {
        out: sim.path().to_path_buf(),
        duration_s: 0.3,
        only: Some(vec!["h-aisles-1".into(), "f-aisles-1".into()]),
        threads: 1,
        calibration: false,
        ..SimOptions::default()
    };
    simulate_dataset(&opts, &|_| {})?;
    c.put(
        "dataset_toml",
        "sim",
        &std::fs::read(sim.path().join("dataset.toml"))?,
    )?;
    for name in ["h-aisles-1", "f-aisles-1"] {
        let dir = sim.path().join(name);
        let read = |f: &str| std::fs::read(dir.join(f));
        let meta = read("recording.toml")?;
        let [radar, alt, labels] = ["radar.csv", "altimeter.csv", "labels.csv"]
            .map(|f| read(f).map(|b| head_lines(&b, 40)));
        let (radar, alt, labels) = (radar?, alt?, labels?);
        c.put("recording_toml", name, &[&[0u8][..], &meta].concat())?;
        for (k, csv) in [&radar, &alt, &labels].into_iter().enumerate() {
            c.put(
                "csv_streams",
                &format!("{name}-{k}"),
                &[&[k as u8][..], csv].concat(),
            )?;
        }
        let folder = [&meta[..], SEP, &radar, SEP, &alt, SEP, &labels].concat();
        c.put("recording_folder", name, &folder)?;
        aedat_seeds(&mut c, &dir.join("davis.aedat4"), name)?;
    }

    // The real files.
    let real = |rel: &str| {
        let p = shared.join(rel);
        if p.is_file() {
            return Some(p);
        }
        println!("skipped: {} not found", p.display());
        None
    };
    if let Some(p) = real("dvs/davis346_aedat-crate.aedat4") {
        aedat_seeds(&mut c, &p, "davis346")?;
    }
    if let Some(p) = real("radar/xwr16xx_sdk3_uart.dat") {
        let b = std::fs::read(p)?;
        let cut = &b[..b.len().min(c.max - 1)];
        for mode in 0..3u8 {
            c.put(
                "ti_uart",
                &format!("xwr16xx-{mode}"),
                &[&[mode][..], cut].concat(),
            )?;
        }
    }
    if let Some(p) = real("radar/openradar_adc_128chirp_8ant_128samp.npy") {
        let a = uavsafe_radar::npy::parse_npy(&std::fs::read(&p)?, &p)?;
        // The first chirp of every antenna: the capture's own values in a (1, 8, 128) cube.
        let n = 8 * 128;
        let mut data = Vec::with_capacity(16 * n);
        for z in &a.data[..n] {
            data.extend_from_slice(&z.re.to_le_bytes());
            data.extend_from_slice(&z.im.to_le_bytes());
        }
        c.put(
            "npy",
            "openradar-chirp0",
            &npy("<c16", "(1, 8, 128)", &data),
        )?;
    }

    // Written by this project's writers and by hand: the other formats and dtypes.
    let mut v1 = Vec::new();
    let objects: Vec<V1Object> = (0..4)
        .map(|i| V1Object {
            range_idx: 10 + i,
            doppler_idx: i as i16 - 2,
            peak_val: 500,
            xyz_m: [0.1 * i as f32, 1.0 + i as f32, 0.0],
        })
        .collect();
    for k in 0..3 {
        write_frame_v1(&mut v1, k, 1000 * k, 9, &objects, &[])?;
    }
    let mut v3 = Vec::new();
    let points: Vec<V3Point> = (0..4)
        .map(|i| V3Point {
            xyz_m: [0.1 * i as f32, 1.0 + i as f32, 0.2],
            velocity_mps: 0.5,
            snr_01db: 200,
            noise_01db: 80,
        })
        .collect();
    for k in 0..3 {
        write_frame_v3(&mut v3, k, 1000 * k, 0, &points, &[(7, &[0u8; 8][..])])?;
    }
    c.put("ti_uart", "v1", &[&[1u8][..], &v1].concat())?;
    c.put("ti_uart", "v3", &[&[2u8][..], &v3].concat())?;
    c.put("ti_uart", "v3-detect", &[&[0u8][..], &v3].concat())?;
    c.put(
        "npy",
        "f4",
        &npy(
            "<f4",
            "(2, 3)",
            &[1f32, 2., 3., 4., 5., 6.].map(f32::to_le_bytes).concat(),
        ),
    )?;
    c.put(
        "npy",
        "f8",
        &npy(
            "<f8",
            "(3,)",
            &[1f64, -2., 3.5].map(f64::to_le_bytes).concat(),
        ),
    )?;
    c.put(
        "npy",
        "i2",
        &npy(
            "<i2",
            "(2, 2)",
            &[1i16, -2, 3, -4].map(i16::to_le_bytes).concat(),
        ),
    )?;
    c.put(
        "npy",
        "u2",
        &npy(
            "<u2",
            "(4,)",
            &[1u16, 2, 65535, 0].map(u16::to_le_bytes).concat(),
        ),
    )?;
    c.put(
        "npy",
        "c8",
        &npy(
            "<c8",
            "(1, 1, 2)",
            &[1f32, 0., 65535., 32768.].map(f32::to_le_bytes).concat(),
        ),
    )?;
    c.put(
        "csv_streams",
        "correspondences",
        b"\x03range_m,azimuth_rad,height_m,u_px,v_px,reflector_height_m\n2.0,0.1,1.2,180,200,1.0\n3.5,-0.2,1.2,120,150,1.0\n4.0,0.0,1.5,173,140,1.0\n5.0,0.3,1.5,240,130,1.0\n",
    )?;
    c.put(
        "yolo_labels",
        "frame",
        b"frame_000012\n--8<--\n0 0.5 0.5 0.2 0.4\n2 0.1 0.1 0.05 0.05\n0 0.95 0.9 0.3 0.3\n",
    )?;
    c.put("yolo_labels", "plain", b"1\n--8<--\n0 0.4 0.6 0.1 0.2\n")?;
    c.put(
        "dataset_toml",
        "two",
        b"[[recording]]\nname = \"a-1\"\npath = \"a-1\"\nset = \"a\"\ndifficulty = \"easy\"\nmode = \"fly\"\n\n[[recording]]\nname = \"b-2\"\npath = \"sub/b-2\"\nset = \"b\"\ndifficulty = \"challenging\"\nmode = \"hover\"\n",
    )?;
    c.put(
        "recording_toml",
        "calibration",
        &[
            &[1u8][..],
            include_bytes!("../../../fuzz/seeds/calibration.toml"),
        ]
        .concat(),
    )?;
    c.put("onnx_model", "conv-gemm", &tiny_onnx().encode_to_vec())?;
    println!("{} seeds in {}", c.written, c.out.display());
    Ok(())
}

/// The first `n` lines of a text file.
fn head_lines(b: &[u8], n: usize) -> Vec<u8> {
    let end = b
        .iter()
        .enumerate()
        .filter(|&(_, &c)| c == b'\n')
        .nth(n - 1)
        .map_or(b.len(), |(i, _)| i + 1);
    b[..end].to_vec()
}

/// A version 1.0 `.npy` file.
fn npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(h.len() as u16).to_le_bytes());
    out.extend_from_slice(h.as_bytes());
    out.extend_from_slice(data);
    out
}

/// Seeds of the three AEDAT targets from `src`: its first packets (event packets cut to 64
/// events) rewritten, with a data table, in each compression; as many packets as fit the limit.
fn aedat_seeds(c: &mut Corpus, src: &Path, name: &str) -> Result<(), Box<dyn Error>> {
    let reader = AedatReader::open(src)?;
    let streams: Vec<_> = reader
        .streams()
        .iter()
        .filter(|s| s.kind != StreamKind::Other)
        .cloned()
        .collect();
    let specs: Vec<StreamSpec> = streams
        .iter()
        .map(|s| StreamSpec::new(s.name.clone(), s.kind, s.size))
        .collect();
    let packets: Vec<Packet> = reader.take(40).collect::<Result<_, _>>()?;
    for comp in [Compression::None, Compression::Lz4, Compression::Zstd] {
        let mut n = packets.len();
        while n > 0 {
            let bytes = rewrite(&streams, &specs, &packets[..n], comp)?;
            if bytes.len() <= c.max {
                let seed = format!("{name}-{}", comp.dv_name().to_lowercase());
                for target in ["aedat_file", "aedat_data_table", "packet_index"] {
                    c.put(target, &seed, &bytes)?;
                }
                break;
            }
            n /= 2;
        }
    }
    Ok(())
}

fn rewrite(
    streams: &[uavsafe_sensors::aedat::StreamInfo],
    specs: &[StreamSpec],
    packets: &[Packet],
    comp: Compression,
) -> Result<Vec<u8>, Box<dyn Error>> {
    let mut w = AedatWriter::new(Cursor::new(Vec::new()), specs, comp)?;
    let id = |s: i32| streams.iter().position(|x| x.id == s).map(|i| i as i32);
    for p in packets {
        let Some(k) = id(p.stream()) else { continue };
        match p {
            Packet::Events { events, .. } => w.write_events(k, &events[..events.len().min(64)])?,
            Packet::Frame { frame, .. } => w.write_frame(k, &crop(frame, 32, 24))?,
            Packet::Imu { samples, .. } => w.write_imu(k, samples)?,
            Packet::Triggers { triggers, .. } => w.write_triggers(k, triggers)?,
            Packet::Other { .. } => {}
        }
    }
    Ok(w.finish()?.into_inner())
}

/// The top-left `w` × `h` pixels of `f` (real pixels, in a packet small enough for a seed).
fn crop(f: &Frame, w: u16, h: u16) -> Frame {
    let (w, h) = (w.min(f.width), h.min(f.height));
    let ch = f.format.channels();
    let row = f.width as usize * ch;
    let pixels = (0..h as usize)
        .flat_map(|y| f.pixels[y * row..y * row + w as usize * ch].iter().copied())
        .collect();
    Frame {
        width: w,
        height: h,
        pixels,
        ..f.clone()
    }
}

/// A detector-shaped ONNX file at 6x4x4: Conv (4 channels, bias) → Relu → GlobalAveragePool →
/// Flatten → Gemm into `box` [1, 4] and `presence` [1, 2].
fn tiny_onnx() -> ModelProto {
    let dim = |v| tensor_shape_proto::Dimension {
        value: Some(tensor_shape_proto::dimension::Value::DimValue(v)),
        ..Default::default()
    };
    let value = |name: &str, dims: &[i64]| ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            value: Some(type_proto::Value::TensorType(type_proto::Tensor {
                elem_type: tensor_proto::DataType::Float as i32,
                shape: Some(TensorShapeProto {
                    dim: dims.iter().map(|&d| dim(d)).collect(),
                }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    };
    let tensor = |name: &str, dims: &[i64]| {
        let n: i64 = dims.iter().product();
        TensorProto {
            name: name.into(),
            dims: dims.to_vec(),
            data_type: tensor_proto::DataType::Float as i32,
            raw_data: (0..n)
                .flat_map(|i| ((i % 7) as f32 * 0.1 - 0.3).to_le_bytes())
                .collect(),
            ..Default::default()
        }
    };
    let node = |op: &str, inputs: &[&str], output: &str, attrs: Vec<AttributeProto>| NodeProto {
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.into()],
        name: format!("{op}_{output}"),
        op_type: op.into(),
        attribute: attrs,
        ..Default::default()
    };
    let int = |name: &str, i| AttributeProto {
        name: name.into(),
        r#type: attribute_proto::AttributeType::Int as i32,
        i,
        ..Default::default()
    };
    ModelProto {
        ir_version: 8,
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: 17,
        }],
        graph: Some(GraphProto {
            name: "tiny".into(),
            input: vec![value("input", &[1, 6, 4, 4])],
            output: vec![value("box", &[1, 4]), value("presence", &[1, 2])],
            initializer: vec![
                tensor("conv_w", &[4, 6, 3, 3]),
                tensor("conv_b", &[4]),
                tensor("box_w", &[4, 4]),
                tensor("presence_w", &[2, 4]),
            ],
            node: vec![
                node("Conv", &["input", "conv_w", "conv_b"], "c", vec![]),
                node("Relu", &["c"], "r", vec![]),
                node("GlobalAveragePool", &["r"], "g", vec![]),
                node("Flatten", &["g"], "f", vec![]),
                node("Gemm", &["f", "box_w"], "box", vec![]),
                node(
                    "Gemm",
                    &["f", "presence_w"],
                    "presence",
                    vec![int("transB", 1)],
                ),
            ],
            ..Default::default()
        }),
        ..Default::default()
    }
}
