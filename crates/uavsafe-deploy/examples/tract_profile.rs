//! Where tract spends its time on the detector: every node of the optimised plan timed over a
//! number of runs at batch 1, summed per operator, largest first.
//!
//! `cargo run --release -p uavsafe-deploy --example tract_profile [-- HEIGHT WIDTH RUNS]`

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use tract_linalg::multithread::{Executor, multithread_tract_scope};
use tract_onnx::prelude::*;
use uavsafe_deploy::bench::bench_model;
use uavsafe_deploy::export::export_model;
use uavsafe_deploy::onnx_io::write_model;

fn main() -> TractResult<()> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("HEIGHT WIDTH RUNS"))
        .collect();
    let (h, w, runs) = match args[..] {
        [h, w, r] => (h, w, r),
        _ => (260, 346, 20),
    };
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("model.onnx");
    let model = bench_model(h, w, 0)?;
    write_model(&export_model(&model)?.model, &path)?;
    let exec = Executor::multithread(2);
    let plan = multithread_tract_scope(exec.clone(), || {
        tract_onnx::onnx()
            .model_for_path(&path)?
            .with_input_fact(0, f32::fact([1, 6, h, w]).into())?
            .into_optimized()?
            .into_runnable()
    })?;
    let input: Tensor = tract_ndarray::Array4::from_shape_fn((1, 6, h, w), |(_, c, y, x)| {
        ((c * 31 + y * 7 + x * 3) % 17) as f32 / 17.0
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
    println!("{h}x{w}, batch 1, 2 threads: {:.2} ms per run", ms(total));
    for (op, (d, n)) in rows {
        println!("{:>8.3} ms  {:>4} calls/run  {op}", ms(d), n / runs);
    }
    Ok(())
}
