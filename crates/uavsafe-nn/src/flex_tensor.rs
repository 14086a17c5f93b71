//! `f32` buffers in and out of flex tensors, for the backend operations of this crate
//! ([`crate::fire_op`], [`crate::max_pool`], [`crate::conv_op`], [`crate::im2col`]).

use burn::backend::Flex;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::Ops;
use burn::backend::flex::FlexTensor;
use burn::tensor::{DType, Shape, TensorData};

/// `t` as a flex tensor whose storage is exactly its `f32` values in row-major order: flex's
/// `to_contiguous` copies any view that starts inside its buffer or covers only part of it.
pub(crate) fn values(t: &FlexTensor) -> FlexTensor {
    assert_eq!(t.dtype(), DType::F32, "flex op: f32 tensors only");
    let t = t.to_contiguous();
    debug_assert_eq!(t.storage::<f32>().len(), t.layout().shape().num_elements());
    t
}

/// A contiguous flex tensor of `shape` holding `v`.
pub(crate) fn tensor(v: Vec<f32>, shape: impl Into<Shape>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(v, shape.into()))
}

/// The backward step of a one-input operation: `dx(state, grad)`, given the node's state and the
/// output's gradient as `f32` values, is registered as the input's gradient where the input is
/// tracked.
pub(crate) fn unary_backward<S>(
    ops: Ops<S, 1>,
    grads: &mut Gradients,
    dx: impl FnOnce(&S, &[f32]) -> FlexTensor,
) {
    let grad = values(&grads.consume::<Flex>(&ops.node));
    if let [Some(node)] = ops.parents {
        grads.register::<Flex>(node.id, dx(&ops.state, grad.storage::<f32>()));
    }
}
