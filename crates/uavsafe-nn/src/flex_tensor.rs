//! `f32` buffers in and out of flex tensors, for the backend operations of this crate
//! ([`crate::fire_op`], [`crate::max_pool`], [`crate::conv_op`], [`crate::im2col`]).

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
