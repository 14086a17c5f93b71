//! Backend selection. Model code is backend-free (burn 0.22 tensors take their backend from the
//! `Device`); this picks the device: `flex` (pure-Rust CPU, always built), `wgpu` (Vulkan, cargo
//! feature `wgpu`), `cuda` (cargo feature `cuda`, needs the CUDA toolkit; not built in CI) or
//! `tch` (cargo feature `tch`: burn's LibTorch backend on the libtorch of a pip-installed PyTorch,
//! the default of the README's setup).

use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::error::{NnError, Result};

/// Which burn backend runs the model.
/// The default is the fastest CPU backend compiled in: `tch` in a build with that feature (it
/// trains this network about twice as fast as flex, measured in README.md), `flex` otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BackendKind {
    /// burn's flex CPU backend (rayon threads; `RAYON_NUM_THREADS` caps them).
    Flex,
    /// burn's wgpu backend on Vulkan.
    Wgpu,
    /// burn's CUDA backend.
    Cuda,
    /// burn's LibTorch backend on the CPU (deprecated upstream in burn 0.22, still shipped).
    Tch,
}

/// Backend options of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BackendConfig {
    /// The backend.
    pub kind: BackendKind,
    /// GPU index for `cuda` and `wgpu` (the first one when `data_parallel` > 1).
    pub gpu: usize,
    /// Data-parallel training over this many devices of `kind`: GPUs `gpu`, `gpu + 1`, …
    /// (see [`crate::data_parallel`]). 1 (the default) trains on one device. On `flex` every
    /// replica is the same CPU, which only exercises the mechanism.
    pub data_parallel: usize,
}

/// [`BackendKind::default`]'s name, for command-line defaults.
pub const DEFAULT_BACKEND: &str = BackendKind::DEFAULT.name();

impl Default for BackendKind {
    fn default() -> Self {
        BackendKind::DEFAULT
    }
}

impl Default for BackendConfig {
    fn default() -> Self {
        BackendConfig {
            kind: BackendKind::default(),
            gpu: 0,
            data_parallel: 1,
        }
    }
}

impl BackendConfig {
    /// The (plain, non-autodiff) device; an error if the backend is not compiled in.
    pub fn device(&self) -> Result<Device> {
        self.device_at(self.gpu)
    }

    /// Checks the options (`data_parallel` ≥ 1).
    pub fn validate(&self) -> Result<()> {
        if self.data_parallel == 0 {
            return Err(NnError::Config(
                "backend.data_parallel must be at least 1".into(),
            ));
        }
        Ok(())
    }

    /// The devices of a data-parallel run, main device first: `data_parallel` of them
    /// (an error if that is 0).
    pub fn devices(&self) -> Result<Vec<Device>> {
        self.validate()?;
        (self.gpu..self.gpu + self.data_parallel)
            .map(|i| self.device_at(i))
            .collect()
    }

    fn device_at(&self, #[allow(unused_variables)] index: usize) -> Result<Device> {
        match self.kind {
            BackendKind::Flex => Ok(Device::flex()),
            #[cfg(feature = "wgpu")]
            BackendKind::Wgpu => Ok(if index == 0 && self.data_parallel == 1 {
                Device::vulkan(Default::default())
            } else {
                Device::vulkan(burn::tensor::DeviceKind::DiscreteGpu(index))
            }),
            #[cfg(feature = "cuda")]
            BackendKind::Cuda => Ok(Device::cuda(index)),
            #[cfg(feature = "tch")]
            #[allow(deprecated)]
            BackendKind::Tch => Ok(Device::libtorch()),
            #[allow(unreachable_patterns)]
            other => Err(NnError::Backend(other.name().into())),
        }
    }
}

/// Sets how many threads libtorch uses for the operations the calling thread runs: its OpenMP
/// thread count belongs to the calling thread, so each training thread sets its own. Does nothing
/// in a build without the `tch` feature (flex takes its threads from the rayon pool it runs in).
pub fn set_libtorch_threads(threads: usize) {
    #[cfg(feature = "tch")]
    tch::set_num_threads(threads.clamp(1, i32::MAX as usize) as i32);
    #[cfg(not(feature = "tch"))]
    let _ = threads;
}

impl BackendKind {
    /// [`BackendKind::default`].
    pub const DEFAULT: BackendKind = if cfg!(feature = "tch") {
        BackendKind::Tch
    } else {
        BackendKind::Flex
    };

    /// Lower-case name, as in the config file.
    pub const fn name(self) -> &'static str {
        match self {
            BackendKind::Flex => "flex",
            BackendKind::Wgpu => "wgpu",
            BackendKind::Cuda => "cuda",
            BackendKind::Tch => "tch",
        }
    }
}
