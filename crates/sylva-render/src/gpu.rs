//! The GPU context: instance, adapter, device and queue, on any adapter
//! (including Mesa's llvmpipe), with a clear error when there is none.

use crate::RenderError;

/// What a renderer needs from wgpu: an adapter with its device and queue.
pub struct Gpu {
    /// The wgpu instance.
    pub instance: wgpu::Instance,
    /// The adapter in use.
    pub adapter: wgpu::Adapter,
    /// Its logical device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

/// What the install hint says when no adapter is found.
pub const NO_ADAPTER_HINT: &str = "no GPU adapter found (wgpu tried Vulkan, GL and the other native backends). \
On a machine without a GPU install Mesa's software driver, e.g. on Debian/Ubuntu: \
apt-get install -y --no-install-recommends mesa-vulkan-drivers libvulkan1 libegl1 libegl-mesa0 libgl1-mesa-dri";

impl Gpu {
    /// Opens the best adapter of any kind: a real GPU if there is one, else a software one.
    /// `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` pick one explicitly.
    pub fn new() -> Result<Gpu, RenderError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Gpu, RenderError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = match wgpu::util::initialize_adapter_from_env(&instance, None).await {
            Ok(a) => a,
            Err(_) => instance
                .request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::HighPerformance,
                    force_fallback_adapter: false,
                    compatible_surface: None,
                    ..Default::default()
                })
                .await
                .map_err(|e| RenderError::NoAdapter(format!("{NO_ADAPTER_HINT} ({e})")))?,
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("sylva"),
                required_features: wgpu::Features::empty(),
                required_limits: {
                    let have = adapter.limits();
                    let mut l = wgpu::Limits::downlevel_defaults()
                        .using_resolution(have.clone())
                        .using_alignment(have.clone());
                    // Big trees: as large buffers as the adapter allows.
                    l.max_buffer_size = have.max_buffer_size;
                    l.max_storage_buffer_binding_size = have.max_storage_buffer_binding_size;
                    l
                },
                ..Default::default()
            })
            .await
            .map_err(|e| RenderError::Device(e.to_string()))?;
        Ok(Gpu {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// The adapter in words: name, kind and backend (e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Cpu, Vulkan)`).
    pub fn adapter_description(&self) -> String {
        describe(&self.adapter.get_info())
    }
}

/// An adapter's name, device type and backend.
pub fn describe(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {:?})", info.name, info.device_type, info.backend)
}
