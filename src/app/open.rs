//! Opening the window: the surface, the render thread and its renderer,
//! the present pass and the radiosity solve `--radiosity` asks for.

use super::*;

impl App {
    /// Makes the window and everything that draws into it.
    pub(super) fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<Win, AppError> {
        let o = &self.opts;
        let attrs = Window::default_attributes()
            .with_title(format!("bounce — {}", self.scene.name))
            .with_inner_size(winit::dpi::PhysicalSize::new(o.size.0, o.size.1));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| AppError::Window(e.to_string()))?,
        );
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle(
            Box::new(event_loop.owned_display_handle()),
        ));
        let (surface, gpu) = SurfaceWrapper::new(window.clone(), instance)?;
        let device_name = gpu.describe();
        eprintln!("device: {device_name}");
        let format = surface.format();
        let present = PresentPass::new(&gpu.device, format);
        let ui = ui::Ui::new(
            &window,
            &gpu.device,
            format,
            gpu.limits().max_texture_dimension_2d as usize,
        );
        let scale = o
            .scale
            .unwrap_or(if gpu.info.device_type == wgpu::DeviceType::Cpu {
                0.5
            } else {
                1.0
            });
        let world = self
            .world
            .take()
            .unwrap_or_else(|| self.scene.world(o.time));
        let home = world.camera(o.camera);
        let lit = world.has_light();
        let fly = FlyCamera::new(home, world.diagonal());
        let mut controls = Controls::new(
            o.settings.clone(),
            o.exposure,
            o.time,
            o.play && self.scene.is_animated(),
        );
        controls.sun = self.scene.sun;
        controls.radiosity = o.radiosity.as_ref().map(|_| true);
        if let Some(r) = &o.radiosity {
            controls.solver = r.solver;
            controls.mesh = r.mesh;
        }
        let (device, queue) = (gpu.device.clone(), gpu.queue.clone());
        let window_gpu = gpu.clone();
        let solve = o.radiosity.map(|r| (r, world.clone()));
        let proxy = self.proxy.clone();
        let worker = Worker::spawn(
            gpu,
            self.scene.clone(),
            (world, o.time),
            o.radiosity.is_some(),
            Limits {
                accumulate_limit: o.accumulate_limit.max(1),
                stop_after: o.frames,
                costs: o.costs,
            },
            move || {
                let _ = proxy.send_event(Wake);
            },
        );
        if let Some((options, world)) = &solve {
            radiosity::spawn(
                window_gpu.clone(),
                world.clone(),
                *options,
                worker.feed(),
                true,
            );
        }
        Ok(Win {
            window,
            surface,
            gpu: window_gpu,
            solve,
            device,
            queue,
            present,
            ui,
            worker,
            device_name,
            scale,
            fly,
            held: Held::default(),
            drag: None,
            cursor: (0.0, 0.0),
            controls,
            frame: None,
            last_tick: Instant::now(),
            display: Rate::default(),
            render: Rate::default(),
            status: if lit {
                String::new()
            } else {
                "the scene has no light (no emissive surface, no punctual light): it renders black"
                    .into()
            },
            minimized: false,
            shots: o.screenshot_dir.clone(),
            times: Default::default(),
            lights: {
                let mut l = self.scene.light_lines();
                if self.scene.sun.is_some() {
                    l.pop();
                }
                l
            },
            wall_ms: 0.0,
            shown: 0,
            drawn: 0,
            opened: Instant::now(),
            first: None,
            cuts: 0,
            repaint_at: None,
        })
    }
}
