//! The GPU context: instance, adapter, device and queue, made once and shared by
//! reference (it is `Send + Sync`, so several episodes may render from several threads).
//!
//! Adapter choice follows `--adapter auto|gpu|software` and wgpu's own environment
//! variables: `WGPU_BACKEND` (default: Vulkan only), `WGPU_ADAPTER_NAME` (a substring of the
//! adapter's name) and `WGPU_POWER_PREF` (`low`, `high` or `none`, which GPU to prefer),
//! read strictly: a value wgpu does not know is refused, naming the ones it does, and so is
//! the OpenGL backend, which cannot render the views' 32-bit float targets.

pub(crate) mod readback;

use std::sync::{Arc, Mutex};

/// Which kind of adapter to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AdapterChoice {
    /// A real GPU if there is one, else the software adapter.
    #[default]
    Auto,
    /// A real GPU (discrete, integrated or virtual) only.
    Gpu,
    /// A software (`DeviceType::Cpu`) adapter only, such as Mesa lavapipe.
    Software,
}

impl AdapterChoice {
    fn describe(self) -> &'static str {
        match self {
            AdapterChoice::Auto => "any adapter (a GPU, else a software one)",
            AdapterChoice::Gpu => "a GPU adapter (discrete, integrated or virtual)",
            AdapterChoice::Software => "a software adapter (DeviceType::Cpu, such as lavapipe)",
        }
    }
}

/// Errors of the GPU stage.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter of the kind asked for.
    #[error(
        "no GPU adapter found: looked for {wanted} on backends {backends}{}; found {}.\n{advice}",
        name_filter.as_ref().map(|n| format!(" named like {n:?} (WGPU_ADAPTER_NAME)")).unwrap_or_default(),
        if found.is_empty() { "none".to_string() } else { found.join(", ") }
    )]
    NoAdapter {
        /// What was looked for.
        wanted: &'static str,
        /// The backends searched.
        backends: String,
        /// `WGPU_ADAPTER_NAME`, when set.
        name_filter: Option<String>,
        /// The adapters that exist but did not match.
        found: Vec<String>,
        /// What to do about it, for what was asked and what was found.
        advice: String,
    },
    /// A wgpu environment variable with a value wgpu does not know.
    #[error("{var}={value:?} is not one wgpu knows: use {valid}, or unset it")]
    Environment {
        /// The variable.
        var: &'static str,
        /// Its value.
        value: String,
        /// The values that are.
        valid: &'static str,
    },
    /// A backend asked for that cannot draw what the renderer draws.
    #[error("WGPU_BACKEND={value:?} asks for the OpenGL backend, which cannot render the 32-bit float depth-in-metres target every view has (wgpu's OpenGL backend reports R32Float as not renderable); use vulkan (Mesa lavapipe where there is no GPU: apt-get install mesa-vulkan-drivers)")]
    UnsupportedBackend {
        /// The value of `WGPU_BACKEND`.
        value: String,
    },
    /// The adapter refused to give a device.
    #[error("could not open a device on adapter {adapter}")]
    RequestDevice {
        /// Adapter name.
        adapter: String,
        /// The cause.
        #[source]
        source: wgpu::RequestDeviceError,
    },
    /// A validation, out-of-memory or internal error caught by an error scope.
    #[error("GPU error while {context}: {message}")]
    Scope {
        /// What was being done.
        context: &'static str,
        /// wgpu's description.
        message: String,
    },
    /// Mapping a readback buffer failed.
    #[error("reading back from the GPU failed")]
    Readback(#[from] wgpu::BufferAsyncError),
    /// Waiting for the GPU failed (device lost, timeout).
    #[error("waiting for the GPU failed")]
    Poll(#[from] wgpu::PollError),
    /// The readback channel closed before the map finished.
    #[error("the GPU readback was abandoned before it finished")]
    ReadbackAbandoned,
    /// A render size outside what the renderer supports.
    #[error("image size {0} px is out of range: sizes from 32 to 1024 pixels are supported")]
    BadSize(u32),
    /// Cameras that do not fit the renderer they were given to.
    #[error("cameras do not fit the renderer: {0}")]
    Cameras(String),
}

/// What identifies the adapter in use, for logs and bug reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct AdapterSummary {
    /// Adapter name, such as "llvmpipe (LLVM 15.0.6, 256 bits)".
    pub name: String,
    /// Driver name.
    pub driver: String,
    /// Driver details (version).
    pub driver_info: String,
    /// Backend (Vulkan, ...).
    pub backend: String,
    /// Device type (Cpu, DiscreteGpu, ...).
    pub device_type: String,
    /// PCI vendor id.
    pub vendor: u32,
    /// PCI device id.
    pub device: u32,
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({}, {}, driver {} {})",
            self.name, self.device_type, self.backend, self.driver, self.driver_info
        )
    }
}

/// The shared GPU context.
pub struct GpuContext {
    /// The wgpu instance.
    pub instance: wgpu::Instance,
    /// The adapter chosen.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Errors no scope caught (kept rather than letting wgpu panic); see
    /// [`GpuContext::take_uncaptured_errors`].
    uncaptured: Arc<Mutex<Vec<String>>>,
}

fn is_gpu(t: wgpu::DeviceType) -> bool {
    matches!(
        t,
        wgpu::DeviceType::DiscreteGpu
            | wgpu::DeviceType::IntegratedGpu
            | wgpu::DeviceType::VirtualGpu
    )
}

/// The names `WGPU_BACKEND` takes, as wgpu parses them.
const BACKEND_NAMES: [(&str, wgpu::Backends); 11] = [
    ("vulkan", wgpu::Backends::VULKAN),
    ("vk", wgpu::Backends::VULKAN),
    ("dx12", wgpu::Backends::DX12),
    ("d3d12", wgpu::Backends::DX12),
    ("metal", wgpu::Backends::METAL),
    ("mtl", wgpu::Backends::METAL),
    ("opengl", wgpu::Backends::GL),
    ("gles", wgpu::Backends::GL),
    ("gl", wgpu::Backends::GL),
    ("webgpu", wgpu::Backends::BROWSER_WEBGPU),
    ("noop", wgpu::Backends::NOOP),
];

/// The backends to search: `WGPU_BACKEND` if set (comma-separated names, as wgpu reads
/// them), else Vulkan only. An unknown name is refused (wgpu itself would skip it and
/// search nothing), and so is OpenGL, which cannot render the renderer's targets.
pub fn backends_from_env() -> Result<wgpu::Backends, GpuError> {
    let Some(value) = std::env::var("WGPU_BACKEND")
        .ok()
        .filter(|v| !v.trim().is_empty())
    else {
        return Ok(wgpu::Backends::VULKAN);
    };
    let mut backends = wgpu::Backends::empty();
    for name in value.to_lowercase().split(',') {
        let found = BACKEND_NAMES.iter().find(|(n, _)| *n == name.trim());
        let Some((_, b)) = found else {
            return Err(GpuError::Environment {
                var: "WGPU_BACKEND",
                value,
                valid: "vulkan (vk), dx12 (d3d12), metal (mtl), webgpu or noop, comma-separated",
            });
        };
        backends |= *b;
    }
    if backends.contains(wgpu::Backends::GL) {
        return Err(GpuError::UnsupportedBackend { value });
    }
    Ok(backends)
}

/// `WGPU_POWER_PREF` as wgpu names it (`low`, `high`, `none`), or nothing when unset; an
/// unknown value is refused (wgpu would ignore it).
pub(crate) fn power_preference_from_env() -> Result<Option<wgpu::PowerPreference>, GpuError> {
    let Some(value) = std::env::var("WGPU_POWER_PREF")
        .ok()
        .filter(|v| !v.trim().is_empty())
    else {
        return Ok(None);
    };
    match value.trim().to_lowercase().as_str() {
        "low" => Ok(Some(wgpu::PowerPreference::LowPower)),
        "high" => Ok(Some(wgpu::PowerPreference::HighPerformance)),
        "none" => Ok(Some(wgpu::PowerPreference::None)),
        _ => Err(GpuError::Environment {
            var: "WGPU_POWER_PREF",
            value,
            valid: "low, high or none",
        }),
    }
}

/// What to tell a user for whom no adapter matched.
fn no_adapter_advice(choice: AdapterChoice, found: &[wgpu::AdapterInfo], named: bool) -> String {
    let software = found.iter().any(|i| i.device_type == wgpu::DeviceType::Cpu);
    let gpu = found.iter().any(|i| is_gpu(i.device_type));
    let mesa = "the software Vulkan driver (Mesa lavapipe) comes with `apt-get install mesa-vulkan-drivers` on Debian/Ubuntu";
    let gpu_driver = "for a GPU, install its Vulkan driver (NVIDIA: the proprietary driver's Vulkan ICD, such as libnvidia-gl; AMD and Intel: mesa-vulkan-drivers) and check it with `vulkaninfo --summary`";
    match choice {
        _ if named && !found.is_empty() => {
            "WGPU_ADAPTER_NAME matched none of the adapters found; unset it or use part of one of their names".into()
        }
        AdapterChoice::Gpu if software => format!(
            "only a software adapter is here: --adapter software or auto uses it; {gpu_driver}"
        ),
        AdapterChoice::Gpu => format!("no adapter at all: {gpu_driver}"),
        AdapterChoice::Software if gpu => format!(
            "only GPU adapters are here: --adapter gpu or auto uses them; {mesa}"
        ),
        AdapterChoice::Software | AdapterChoice::Auto => format!("{mesa}; {gpu_driver}"),
    }
}

/// Lists the adapters on `backends`, best first for `choice` (software first for
/// `Software`, GPUs by `WGPU_POWER_PREF` otherwise), filtered by `WGPU_ADAPTER_NAME`.
pub fn select_adapter(
    instance: &wgpu::Instance,
    backends: wgpu::Backends,
    choice: AdapterChoice,
) -> Result<wgpu::Adapter, GpuError> {
    let adapters = pollster::block_on(instance.enumerate_adapters(backends));
    let name_filter = std::env::var("WGPU_ADAPTER_NAME")
        .ok()
        .filter(|s| !s.is_empty());
    let power = power_preference_from_env()?;
    let rank = |t: wgpu::DeviceType| -> u8 {
        match (t, power) {
            (wgpu::DeviceType::IntegratedGpu, Some(wgpu::PowerPreference::LowPower)) => 0,
            (wgpu::DeviceType::DiscreteGpu, _) => 1,
            (wgpu::DeviceType::IntegratedGpu, _) => 2,
            (wgpu::DeviceType::VirtualGpu, _) => 3,
            (wgpu::DeviceType::Cpu, _) => 4,
            _ => 5,
        }
    };
    let mut found = Vec::new();
    let mut infos = Vec::new();
    let mut candidates: Vec<wgpu::Adapter> = Vec::new();
    for a in adapters {
        let info = a.get_info();
        found.push(format!(
            "{} ({:?}, {:?})",
            info.name, info.device_type, info.backend
        ));
        infos.push(info.clone());
        let kind_ok = match choice {
            AdapterChoice::Auto => {
                is_gpu(info.device_type) || info.device_type == wgpu::DeviceType::Cpu
            }
            AdapterChoice::Gpu => is_gpu(info.device_type),
            AdapterChoice::Software => info.device_type == wgpu::DeviceType::Cpu,
        };
        let name_ok = name_filter
            .as_ref()
            .is_none_or(|n| info.name.to_lowercase().contains(&n.to_lowercase()));
        if kind_ok && name_ok {
            candidates.push(a);
        }
    }
    candidates.sort_by_key(|a| rank(a.get_info().device_type));
    let advice = no_adapter_advice(choice, &infos, name_filter.is_some());
    candidates.into_iter().next().ok_or(GpuError::NoAdapter {
        wanted: choice.describe(),
        backends: format!("{backends:?}"),
        name_filter,
        found,
        advice,
    })
}

impl GpuContext {
    /// Finds an adapter and opens a device on it.
    pub fn new(choice: AdapterChoice) -> Result<GpuContext, GpuError> {
        let backends = backends_from_env()?;
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle().with_env();
        desc.backends = backends;
        let instance = wgpu::Instance::new(desc);
        let adapter = select_adapter(&instance, backends, choice)?;
        Self::from_adapter(instance, adapter)
    }

    /// Opens a device on a chosen adapter (what the tests use to get a fresh device on a
    /// shared adapter).
    pub fn from_adapter(
        instance: wgpu::Instance,
        adapter: wgpu::Adapter,
    ) -> Result<GpuContext, GpuError> {
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("isolate device"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|source| GpuError::RequestDevice {
            adapter: adapter.get_info().name,
            source,
        })?;
        let uncaptured = Arc::new(Mutex::new(Vec::new()));
        let sink = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        Ok(GpuContext {
            instance,
            adapter,
            device,
            queue,
            uncaptured,
        })
    }

    /// Summary of the adapter for logs and bug reports.
    pub fn summary(&self) -> AdapterSummary {
        let info = self.adapter.get_info();
        AdapterSummary {
            name: info.name,
            driver: info.driver,
            driver_info: info.driver_info,
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            vendor: info.vendor,
            device: info.device,
        }
    }

    /// Errors that happened outside any error scope since the last call.
    pub fn take_uncaptured_errors(&self) -> Vec<String> {
        self.uncaptured
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default()
    }

    /// Runs `f` inside validation, out-of-memory and internal error scopes and turns any
    /// error they catch into `Err` (as rerun's `WgpuErrorScope` does).
    pub(crate) fn scoped<T>(
        &self,
        context: &'static str,
        f: impl FnOnce() -> T,
    ) -> Result<T, GpuError> {
        let internal = self.device.push_error_scope(wgpu::ErrorFilter::Internal);
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let value = f();
        let errors = [
            pollster::block_on(validation.pop()),
            pollster::block_on(oom.pop()),
            pollster::block_on(internal.pop()),
        ];
        match errors.into_iter().flatten().next() {
            Some(e) => Err(GpuError::Scope {
                context,
                message: e.to_string(),
            }),
            None => Ok(value),
        }
    }
}

/// A buffer entry of a bind group layout: the one shape every pipeline here uses.
pub(crate) fn buffer_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    ty: wgpu::BufferBindingType,
    has_dynamic_offset: bool,
    min_binding_bytes: u64,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset,
            min_binding_size: wgpu::BufferSize::new(min_binding_bytes),
        },
        count: None,
    }
}

/// A bind group layout entry for a 2D float texture read with `textureLoad` (not
/// filtered), at `binding`, seen by `visibility`.
pub(crate) fn loaded_texture_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// Gives the Vulkan loader a private runtime folder when `XDG_RUNTIME_DIR` is unset, so
/// that it does not print "XDG_RUNTIME_DIR is invalid or not set" on the user's stderr.
///
/// Call it at the start of `main`, before any thread exists: it sets an environment
/// variable.
pub fn quiet_vulkan_loader() {
    let valid = std::env::var_os("XDG_RUNTIME_DIR")
        .map(std::path::PathBuf::from)
        .is_some_and(|p| p.is_dir());
    if valid {
        return;
    }
    let dir = std::env::temp_dir().join(format!("isolate-runtime-{}", whoami_uid()));
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        std::env::set_var("XDG_RUNTIME_DIR", dir);
    }
}

/// Keeps freed heap memory in the process rather than handing it back to the kernel.
///
/// lavapipe allocates its vertex and binning buffers afresh for every draw and frees them
/// after; glibc trimmed those pages back to the kernel each frame (a `madvise` a frame) and
/// the next frame faulted them in again: about 460 page faults and 0.4-0.8 ms of a
/// 3.4-3.8 ms four-view set, on the driver's thread that everything waits for. With the trim and
/// mmap thresholds raised the process keeps its high-water mark instead. Call it once at
/// start, before other threads. On other C libraries it does nothing.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        use std::ffi::c_int;
        extern "C" {
            fn mallopt(param: c_int, value: c_int) -> c_int;
        }
        // From glibc's malloc.h.
        const M_TRIM_THRESHOLD: c_int = -1;
        const M_MMAP_THRESHOLD: c_int = -3;
        // SAFETY: mallopt only changes the allocator's parameters, takes the allocator's
        // own locks, and both values are in the ranges glibc documents (the mmap threshold
        // at most 32 MiB on 64-bit).
        unsafe {
            mallopt(M_TRIM_THRESHOLD, 512 << 20);
            mallopt(M_MMAP_THRESHOLD, 32 << 20);
        }
    }
}

fn whoami_uid() -> String {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let Ok(m) = std::fs::metadata("/proc/self") {
            return m.uid().to_string();
        }
    }
    "user".to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_send_sync<T: Send + Sync>() {}

    #[test]
    fn context_is_send_and_sync() {
        assert_send_sync::<GpuContext>();
    }

    #[test]
    #[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
    fn gpu_validation_errors_become_err_values() {
        let ctx = GpuContext::new(AdapterChoice::Auto).expect(
            "a GPU adapter (build the tests with ISOLATE_GPU_TESTS=skip to ignore the GPU tests)",
        );
        let r = ctx.scoped("making an impossible buffer", || {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("bad"),
                size: 16,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::MAP_WRITE,
                mapped_at_creation: false,
            })
        });
        let err = r.expect_err("a validation error");
        assert!(err.to_string().contains("impossible buffer"), "{err}");
        assert!(ctx.take_uncaptured_errors().is_empty());
    }
}
