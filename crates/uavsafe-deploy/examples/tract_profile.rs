//! Where tract spends its time on the detector: every node of the optimised plan timed over a
//! number of runs at batch 1, summed per operator, largest first.
//!
//! `cargo run --release -p uavsafe-deploy --example tract_profile [-- [--int8] HEIGHT WIDTH RUNS]`
//!
//! `--int8` profiles the int8 QDQ file of `uavsafe export --int8` instead (ranges calibrated on
//! eight frames of the same synthetic pattern as the timed input: for speed, not accuracy);
//! `--onnx FILE` profiles that file (one input of `1 × C × HEIGHT × WIDTH`, C read from it).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use tract_linalg::multithread::{Executor, multithread_tract_scope};
use tract_onnx::prelude::*;
use uavsafe_deploy::bench::bench_model;
use uavsafe_deploy::export::export_model;
use uavsafe_deploy::onnx_io::write_model;
use uavsafe_deploy::quantize::{QuantizeConfig, quantize_model};

/// A deterministic input pattern in [0, 1); `k` varies it between calibration frames.
fn pattern(c: usize, y: usize, x: usize, k: usize) -> f32 {
    ((c * 31 + y * 7 + x * 3 + k * 5) % 17) as f32 / 17.0
}

fn main() -> TractResult<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let int8 = args.first().is_some_and(|a| a == "--int8");
    if int8 {
        args.remove(0);
    }
    let file = match args.first().map(String::as_str) {
        Some("--onnx") if args.len() > 1 => {
            args.remove(0);
            Some(std::path::PathBuf::from(args.remove(0)))
        }
        _ => None,
    };
    let args: Vec<usize> = args
        .iter()
        .map(|a| a.parse().expect("[--int8] HEIGHT WIDTH RUNS"))
        .collect();
    let (h, w, runs) = match args[..] {
        [h, w, r] => (h, w, r),
        _ => (260, 346, 20),
    };
    let dir = tempfile::tempdir()?;
    let path = file
        .clone()
        .unwrap_or_else(|| dir.path().join("model.onnx"));
    let float = if file.is_some() {
        uavsafe_deploy::onnx_io::read_model(&path)?
    } else {
        export_model(&bench_model(h, w, 0)?)?.model
    };
    let channels = float
        .graph
        .as_ref()
        .and_then(|g| g.input.first())
        .and_then(|i| i.r#type.as_ref())
        .and_then(|t| match &t.value {
            Some(tract_onnx::pb::type_proto::Value::TensorType(t)) => t.shape.as_ref(),
            _ => None,
        })
        .and_then(|s| s.dim.get(1))
        .and_then(|d| match d.value {
            Some(tract_onnx::pb::tensor_shape_proto::dimension::Value::DimValue(v)) => {
                Some(v as usize)
            }
            _ => None,
        })
        .unwrap_or(6);
    // A file of the user's is read as it is; the seeded model is written (int8 or float) first.
    if file.is_none() && int8 {
        let calib: Vec<Vec<f32>> = (0..8)
            .map(|k| {
                (0..6 * h * w)
                    .map(|i| pattern(i / (h * w), i / w % h, i % w, k))
                    .collect()
            })
            .collect();
        let cfg = QuantizeConfig::default();
        let (q, _) = quantize_model(&float, &path, &calib, &cfg, &mut |_, _| {})?;
        write_model(&q, &path)?;
    } else if file.is_none() {
        write_model(&float, &path)?;
    }
    let exec = Executor::multithread(2);
    let plan = multithread_tract_scope(exec.clone(), || {
        tract_onnx::onnx()
            .model_for_path(&path)?
            .with_input_fact(0, f32::fact([1, channels, h, w]).into())?
            .into_optimized()?
            .into_runnable()
    })?;
    let input: Tensor =
        tract_ndarray::Array4::from_shape_fn((1, channels, h, w), |(_, c, y, x)| {
            pattern(c, y, x, 0)
        })
        .into();
    let mut per_op: BTreeMap<String, (Duration, usize)> = BTreeMap::new();
    let mut total = Duration::ZERO;
    multithread_tract_scope(exec, || -> TractResult<()> {
        for _ in 0..3 {
            plan.run(tvec!(input.clone().into()))?;
        }
        for _ in 0..runs {
            let mut state = plan.spawn()?;
            let t0 = Instant::now();
            state.run_plan_with_eval(tvec!(input.clone().into()), |ctx, st, node, inputs| {
                let t = Instant::now();
                let r = tract_onnx::tract_core::plan::eval(ctx, st, node, inputs);
                let e = per_op.entry(node.op().name().to_string()).or_default();
                e.0 += t.elapsed();
                e.1 += 1;
                r
            })?;
            total += t0.elapsed();
        }
        Ok(())
    })?;
    let mut rows: Vec<_> = per_op.into_iter().collect();
    rows.sort_by_key(|r| std::cmp::Reverse(r.1.0));
    let ms = |d: Duration| d.as_secs_f64() * 1e3 / runs as f64;
    let kind = match (&file, int8) {
        (Some(f), _) => f.display().to_string(),
        (None, true) => "int8 QDQ".into(),
        (None, false) => "float".into(),
    };
    println!(
        "{kind} {h}x{w}, batch 1, 2 threads: {:.2} ms per run",
        ms(total)
    );
    for (op, (d, n)) in rows {
        println!("{:>8.3} ms  {:>4} calls/run  {op}", ms(d), n / runs);
    }
    Ok(())
}
