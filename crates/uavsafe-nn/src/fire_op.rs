//! The Fire module as one operation of burn's flex backend, forward and backward
//! ([`crate::fire_kernel`]), through burn's backend-extension mechanism: `Flex` runs the forward
//! kernel, `Autodiff<Flex>` records one graph node whose backward pass gives all seven gradients.
//! Other backends keep the composition of burn ops ([`crate::fire::Fire::forward`] chooses).

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Flex, backend_extension};
use burn::tensor::Tensor;

use crate::fire_kernel::{self, FireForward, FireShape, FireWeights};
use crate::flex_tensor::{tensor, values};

/// Backends with a Fire operation: `x` `[n, c, h, w]`, the squeeze 1×1 weight and bias, the 1×1
/// expand weight and bias, the 3×3 (padding 1) expand weight and bias, all `f32`.
#[backend_extension(Flex, Autodiff)]
pub trait FireBackend: Backend {
    /// The Fire module's output `[n, e1 + e3, h, w]`.
    #[allow(clippy::too_many_arguments)]
    fn fire(
        x: FloatTensor<Self>,
        ws: FloatTensor<Self>,
        bs: FloatTensor<Self>,
        we1: FloatTensor<Self>,
        be1: FloatTensor<Self>,
        we3: FloatTensor<Self>,
        be3: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// The operands of one call, contiguous, and their sizes.
#[derive(Debug, Clone)]
struct Operands {
    shape: FireShape,
    /// x, ws, bs, we1, be1, we3, be3.
    t: [FlexTensor; 7],
}

impl Operands {
    fn new(t: [FlexTensor; 7]) -> Self {
        let t = t.map(|t| values(&t));
        let dims = |i: usize| t[i].layout().shape().to_vec();
        let (x, ws, we1, we3) = (dims(0), dims(1), dims(3), dims(5));
        assert!(
            x.len() == 4 && ws.len() == 4 && we1.len() == 4 && we3.len() == 4,
            "Fire op: 4-d input and weights"
        );
        let shape = FireShape {
            n: x[0],
            c: x[1],
            h: x[2],
            w: x[3],
            s: ws[0],
            e1: we1[0],
            e3: we3[0],
        };
        assert!(
            ws[1..] == [shape.c, 1, 1]
                && we1[1..] == [shape.s, 1, 1]
                && we3[1..] == [shape.s, 3, 3],
            "Fire op: weight shapes {ws:?} {we1:?} {we3:?} for input {x:?}"
        );
        Operands { shape, t }
    }

    fn weights(&self) -> FireWeights<'_> {
        let s = |i: usize| self.t[i].storage::<f32>();
        FireWeights {
            ws: s(1),
            bs: s(2),
            we1: s(3),
            be1: s(4),
            we3: s(5),
            be3: s(6),
        }
    }

    fn forward(&self) -> FireForward {
        fire_kernel::forward(&self.shape, self.t[0].storage::<f32>(), &self.weights())
    }

    fn out_dims(&self) -> [usize; 4] {
        let s = &self.shape;
        [s.n, s.out_channels(), s.h, s.w]
    }
}

impl FireBackend for Flex {
    fn fire(
        x: FlexTensor,
        ws: FlexTensor,
        bs: FlexTensor,
        we1: FlexTensor,
        be1: FlexTensor,
        we3: FlexTensor,
        be3: FlexTensor,
    ) -> FlexTensor {
        let op = Operands::new([x, ws, bs, we1, be1, we3, be3]);
        tensor(op.forward().out, op.out_dims())
    }
}

/// The graph node of one Fire call: its operands and the forward pass's output and squeeze
/// activation, which the backward pass reads.
#[derive(Debug)]
struct FireNode;

impl Backward<Flex, 7> for FireNode {
    type State = (Operands, FlexTensor, FlexTensor);

    fn backward(
        self,
        ops: Ops<Self::State, 7>,
        grads: &mut Gradients,
        _checkpointer: &mut Checkpointer,
    ) {
        let grad = values(&grads.consume::<Flex>(&ops.node));
        let (op, out, squeezed) = ops.state;
        let g = fire_kernel::backward(
            &op.shape,
            op.t[0].storage::<f32>(),
            &op.weights(),
            (out.storage::<f32>(), squeezed.storage::<f32>()),
            grad.storage::<f32>(),
        );
        let shapes = op.t.each_ref().map(|t| t.layout().shape().clone());
        let values = [g.x, g.ws, g.bs, g.we1, g.be1, g.we3, g.be3];
        for ((parent, v), shape) in ops.parents.into_iter().zip(values).zip(shapes) {
            if let Some(node) = parent {
                grads.register::<Flex>(node.id, tensor(v, shape));
            }
        }
    }
}

impl<C: CheckpointStrategy> FireBackend for Autodiff<Flex, C> {
    fn fire(
        x: FloatTensor<Self>,
        ws: FloatTensor<Self>,
        bs: FloatTensor<Self>,
        we1: FloatTensor<Self>,
        be1: FloatTensor<Self>,
        we3: FloatTensor<Self>,
        be3: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let all = [&x, &ws, &bs, &we1, &be1, &we3, &be3];
        let primitives = all.map(|t| t.primitive().clone());
        match FireNode
            .prepare::<C>(all.map(|t| t.node()))
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let op = Operands::new(primitives);
                let fwd = op.forward();
                let s = op.shape;
                let out = tensor(fwd.out, op.out_dims());
                let squeezed = tensor(fwd.squeezed, [s.n, s.s, s.h, s.w]);
                prep.finish((op, out.clone(), squeezed), out)
            }
            OpsKind::UnTracked(prep) => {
                let [x, ws, bs, we1, be1, we3, be3] = primitives;
                prep.finish(Flex::fire(x, ws, bs, we1, be1, we3, be3))
            }
        }
    }
}

/// The Fire operation on burn tensors (see [`FireBackend`]); only for flex devices.
pub fn fire(
    x: Tensor<4>,
    squeeze: (Tensor<4>, Tensor<1>),
    expand1x1: (Tensor<4>, Tensor<1>),
    expand3x3: (Tensor<4>, Tensor<1>),
) -> Tensor<4> {
    let out = <burn::backend::Dispatch as FireBackend>::fire(
        x.into_dispatch(),
        squeeze.0.into_dispatch(),
        squeeze.1.into_dispatch(),
        expand1x1.0.into_dispatch(),
        expand1x1.1.into_dispatch(),
        expand3x3.0.into_dispatch(),
        expand3x3.1.into_dispatch(),
    );
    Tensor::from_dispatch(out)
}

#[cfg(test)]
mod tests {
    use burn::nn::PaddingConfig2d;
    use burn::tensor::{Device, Tensor, Tolerance};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use crate::fire::{Fire, FireSpec};

    /// A Fire module with random weights and biases (not zero: the bias gradients and the ReLU
    /// masks are then tested too).
    fn module(spec: FireSpec, device: &Device) -> Fire {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut f = Fire::new(spec, &mut rng, device);
        for c in [&mut f.squeeze, &mut f.expand1x1, &mut f.expand3x3] {
            let n = c.weight.val().dims()[0];
            c.bias = Some(crate::init::uniform(&mut rng, [n], 0.3, device));
        }
        f
    }

    /// Seeded inputs, uniform in (−1, 1): the same test data on every run.
    fn draw(rng: &mut ChaCha8Rng, shape: [usize; 4], device: &Device) -> Tensor<4> {
        crate::init::uniform(rng, shape, 1.0, device).val()
    }

    type Grads = Vec<Vec<f32>>;

    /// Output and the gradients of `sum(out · r)` for x and the six parameters.
    fn run(
        fire: &Fire,
        x: &burn::tensor::Tensor<4>,
        r: &burn::tensor::Tensor<4>,
        op: bool,
    ) -> (Vec<f32>, Grads) {
        let x = x.clone().require_grad();
        let out = if op {
            assert!(fire.takes_fire_op(&x));
            fire.forward(x.clone())
        } else {
            fire.forward_composed(x.clone())
        };
        let g = (out.clone() * r.clone()).sum().backward();
        let v = |t: burn::tensor::Tensor<4>| {
            t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
        };
        let v1 = |t: burn::tensor::Tensor<1>| {
            t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
        };
        let mut grads = vec![v(x.grad(&g).expect("x grad"))];
        for c in [&fire.squeeze, &fire.expand1x1, &fire.expand3x3] {
            grads.push(v(c.weight.grad(&g).expect("weight grad")));
            let b = c.bias.as_ref().unwrap();
            grads.push(v1(b.grad(&g).expect("bias grad")));
        }
        (v(out.inner()), grads)
    }

    fn close(a: &[f32], b: &[f32], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}");
        let scale = b.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= 2e-5 * scale.max(1.0) + 1e-5,
                "{what}[{i}]: {x} vs {y}"
            );
        }
    }

    #[test]
    fn the_fire_op_gives_the_values_and_gradients_of_burns_convolutions() {
        let device = Device::flex().autodiff();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut zeros, mut positive) = (0, 0);
        // A batch not a multiple of the weight-gradient groups, maps of one row and one pixel,
        // single frames cut into bands of rows (the last one shorter).
        for (n, c, h, w, s, e1, e3) in [
            (5, 6, 7, 9, 4, 3, 5),
            (1, 6, 23, 50, 4, 3, 5),
            (1, 3, 65, 9, 2, 2, 3),
            (2, 3, 1, 6, 2, 4, 2),
            (1, 4, 1, 1, 3, 2, 3),
            (9, 16, 4, 5, 8, 12, 10),
        ] {
            let spec = FireSpec {
                inplanes: c,
                squeeze: s,
                expand1x1: e1,
                expand3x3: e3,
            };
            let fire = module(spec, &device);
            let x = draw(&mut rng, [n, c, h, w], &device);
            let r = draw(&mut rng, [n, e1 + e3, h, w], &device);
            let (out, grads) = run(&fire, &x, &r, true);
            let (out_ref, grads_ref) = run(&fire, &x, &r, false);
            let shape = format!("{n}x{c}x{h}x{w} s{s} e{e1}+{e3}");
            close(&out, &out_ref, &format!("{shape} output"));
            zeros += out.iter().filter(|&&v| v == 0.0).count();
            positive += out.iter().filter(|&&v| v > 0.0).count();
            for (i, (g, gr)) in grads.iter().zip(&grads_ref).enumerate() {
                close(g, gr, &format!("{shape} gradient {i}"));
            }
        }
        // The outputs went through both sides of the ReLUs.
        assert!(
            zeros > 50 && positive > 50,
            "{zeros} zeros, {positive} positive"
        );
    }

    #[test]
    fn without_autodiff_the_fire_op_is_the_forward_kernel() {
        let device = Device::flex();
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let spec = FireSpec {
            inplanes: 5,
            squeeze: 3,
            expand1x1: 4,
            expand3x3: 6,
        };
        let fire = module(spec, &device);
        for dims in [[3, 5, 6, 7], [1, 5, 40, 70]] {
            let x = draw(&mut rng, dims, &device);
            assert!(fire.takes_fire_op(&x));
            fire.forward(x.clone()).into_data().assert_approx_eq::<f32>(
                &fire.forward_composed(x).into_data(),
                Tolerance::absolute(1e-5),
            );
        }
    }

    #[test]
    fn fire_op_gradients_do_not_depend_on_the_thread_count() {
        let device = Device::flex().autodiff();
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let spec = FireSpec {
            inplanes: 8,
            squeeze: 4,
            expand1x1: 6,
            expand3x3: 6,
        };
        let fire = module(spec, &device);
        for n in [1, 9] {
            let x = draw(&mut rng, [n, 8, 5, 6], &device);
            let r = draw(&mut rng, [n, 12, 5, 6], &device);
            let in_pool = |threads: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| run(&fire, &x, &r, true))
            };
            let one = in_pool(1);
            for threads in [2, 3] {
                assert!(
                    in_pool(threads) == one,
                    "batch {n}: {threads} threads differ from one"
                );
            }
        }
    }

    #[test]
    fn only_the_layers_the_op_computes_take_it() {
        let device = Device::flex();
        let spec = FireSpec {
            inplanes: 4,
            squeeze: 2,
            expand1x1: 3,
            expand3x3: 3,
        };
        let x = burn::tensor::Tensor::<4>::zeros([1, 4, 5, 5], &device);
        let mut fire = module(spec, &device);
        assert!(fire.takes_fire_op(&x));
        fire.expand3x3.padding = PaddingConfig2d::Same;
        assert!(!fire.takes_fire_op(&x));
        let mut fire = module(spec, &device);
        fire.squeeze.bias = None;
        assert!(!fire.takes_fire_op(&x));
    }
}
