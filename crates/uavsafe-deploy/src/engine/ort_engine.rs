//! The onnxruntime engine: the `ort` crate loading the `libonnxruntime.so` that the `onnxruntime`
//! pip package ships, at run time (feature `load-dynamic`), so nothing is downloaded at build time.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use ort::value::TensorRef;

use super::{
    BOX_OUTPUT, Engine, EngineOutput, INPUT_NAME, PRESENCE_OUTPUT, check_input, output_from_flat,
};
use crate::error::DeployError;
use crate::onnx_io::input_hw;

/// An ONNX file run by onnxruntime.
pub struct OrtEngine {
    session: Session,
    dims: (usize, usize),
}

fn ort_err(e: impl std::fmt::Display) -> DeployError {
    DeployError::OnnxRuntime(e.to_string())
}

/// A Python that the caller chose (`uavsafe bench all --python`), asked after `$UAVSAFE_PYTHON`.
static PYTHON: OnceLock<PathBuf> = OnceLock::new();

/// Makes [`onnxruntime_library`] ask `python` for the onnxruntime package when neither
/// `$ORT_DYLIB_PATH` nor `$UAVSAFE_PYTHON` is set. Only the first call counts, and only before the
/// first engine opens (the library is loaded once per process).
pub fn use_python_for_onnxruntime(python: &Path) {
    let _ = PYTHON.set(python.to_path_buf());
}

/// The onnxruntime shared library to load: `$ORT_DYLIB_PATH` if set, else the one inside the
/// `onnxruntime` package of `$UAVSAFE_PYTHON` (or the Python given to
/// [`use_python_for_onnxruntime`], or `python3`). An error that says what was tried.
pub fn onnxruntime_library() -> Result<PathBuf, DeployError> {
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH").filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(DeployError::OnnxRuntime(format!(
                "ORT_DYLIB_PATH={} is not a file",
                p.display()
            )))
        };
    }
    let python = std::env::var_os("UAVSAFE_PYTHON")
        .filter(|p| !p.is_empty())
        .or_else(|| PYTHON.get().map(|p| p.as_os_str().to_owned()))
        .unwrap_or_else(|| "python3".into());
    let script = "import onnxruntime, os; print(os.path.join(os.path.dirname(onnxruntime.__file__), 'capi'))";
    let out = Command::new(&python)
        .args(["-c", script])
        .output()
        .map_err(|e| {
            DeployError::OnnxRuntime(format!(
                "ORT_DYLIB_PATH is unset and {} could not be run ({e}); set ORT_DYLIB_PATH to libonnxruntime.so or UAVSAFE_PYTHON to a Python with the onnxruntime package",
                python.to_string_lossy()
            ))
        })?;
    if !out.status.success() {
        return Err(DeployError::OnnxRuntime(format!(
            "ORT_DYLIB_PATH is unset and {} has no onnxruntime package ({}); set ORT_DYLIB_PATH to libonnxruntime.so or UAVSAFE_PYTHON to a Python with onnxruntime",
            python.to_string_lossy(),
            String::from_utf8_lossy(&out.stderr)
                .trim()
                .lines()
                .last()
                .unwrap_or("")
        )));
    }
    let dir = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    let mut libs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| DeployError::io(&dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("libonnxruntime.so"))
        })
        .collect();
    // The versioned file (libonnxruntime.so.1.32.0) is the library itself.
    libs.sort_by_key(|p| std::cmp::Reverse(p.as_os_str().len()));
    libs.into_iter().next().ok_or_else(|| {
        DeployError::OnnxRuntime(format!("no libonnxruntime.so* in {}", dir.display()))
    })
}

/// The process-wide onnxruntime environment (the library can be loaded once per process).
fn environment() -> Result<ort::environment::Environment, DeployError> {
    static ENV: OnceLock<Result<ort::environment::Environment, String>> = OnceLock::new();
    ENV.get_or_init(|| {
        let lib = onnxruntime_library().map_err(|e| e.to_string())?;
        ort::init_from(&lib)
            .map_err(|e| format!("{}: {e}", lib.display()))?
            .with_name("uavsafe")
            .build()
            .map_err(|e| format!("{}: {e}", lib.display()))
    })
    .clone()
    .map_err(DeployError::OnnxRuntime)
}

impl OrtEngine {
    /// Opens the ONNX file at `path` with `threads` intra-op threads (all graph optimisations on).
    pub fn open(path: &Path, threads: usize) -> Result<Self, DeployError> {
        let dims = input_hw(path)?;
        let env = environment()?;
        let session = Session::builder(&env)
            .map_err(ort_err)?
            .with_optimization_level(GraphOptimizationLevel::All)
            .map_err(ort_err)?
            .with_intra_threads(threads.max(1))
            .map_err(ort_err)?
            .with_inter_threads(1)
            .map_err(ort_err)?
            .commit_from_file(path)
            .map_err(|e| DeployError::OnnxRuntime(format!("{}: {e}", path.display())))?;
        Ok(OrtEngine { session, dims })
    }
}

impl Engine for OrtEngine {
    fn name(&self) -> &'static str {
        "onnxruntime"
    }

    fn input_dims(&self) -> (usize, usize) {
        self.dims
    }

    fn infer(&mut self, input: &[f32], batch: usize) -> Result<EngineOutput, DeployError> {
        let (h, w) = self.dims;
        check_input(input, batch, (h, w))?;
        let x =
            TensorRef::from_array_view(([batch, uavsafe_nn::model::INPUT_CHANNELS, h, w], input))
                .map_err(ort_err)?;
        let out = self
            .session
            .run(ort::inputs![INPUT_NAME => x])
            .map_err(ort_err)?;
        let get = |name: &str| {
            out.get(name)
                .ok_or_else(|| {
                    DeployError::OnnxRuntime(format!("the model has no output {name:?}"))
                })?
                .try_extract_tensor::<f32>()
                .map(|(_, v)| v)
                .map_err(ort_err)
        };
        let b = get(BOX_OUTPUT)?;
        let p = get(PRESENCE_OUTPUT)?;
        output_from_flat(b, p, batch)
    }
}
