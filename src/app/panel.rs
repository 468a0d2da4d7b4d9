//! The egui panel: live switches and frame statistics, and the VPL overlay.

use super::controls::{Controls, EXPOSURE_EV};
use super::worker::Done;
use crate::gpu::projection;
use crate::render::Settings;
use crate::vpl::SamplerKind;
use glam::Vec4Swizzles;

/// What the panel shows besides the controls.
pub struct Readout<'a> {
    pub device: &'a str,
    pub scene: &'a str,
    pub duration: f32,
    pub display_fps: f64,
    pub render_fps: f64,
    pub frame: Option<&'a Done>,
    pub status: &'a str,
    /// The lights in use but the sun, one line each.
    pub lights: &'a [String],
    /// The radiosity solve's progress line, and whether it has ended.
    pub radiosity: Option<&'a (String, bool)>,
}

/// Draws the panel; edits `c` in place. Returns true if "screenshot" was clicked.
pub fn show(ctx: &egui::Context, c: &mut Controls, r: &Readout) -> bool {
    let mut shot = false;
    if !c.panel {
        return false;
    }
    egui::Window::new("bounce")
        .default_pos([8.0, 8.0])
        .default_width(270.0)
        .resizable(false)
        .show(ctx, |ui| {
            ui.label(format!("{} on {}", r.scene, r.device));
            ui.label(format!(
                "{:.1} fps display, {:.2} fps render",
                r.display_fps, r.render_fps
            ));
            ui.separator();
            for l in r.lights {
                ui.label(l);
            }
            if let Some(sun) = &mut c.sun {
                ui.label(sun.to_string());
                ui.add(egui::Slider::new(&mut sun.azimuth, -180.0..=180.0).text("sun azimuth °"))
                    .on_hover_text("Degrees from +Z towards +X; a moving light, as the sampler sees it");
                ui.add(egui::Slider::new(&mut sun.elevation, -10.0..=90.0).text("sun elevation °"));
            }
            ui.separator();
            match &mut c.radiosity {
                Some(on) => {
                    ui.checkbox(on, "radiosity solution")
                        .on_hover_text("On: the classical radiosity solution, solved since the window opened and shown as it converges (Gouraud-shaded mesh, view-independent, drawn in one pass). Off: live instant radiosity");
                    if let Some((line, _)) = r.radiosity {
                        ui.label(line);
                    }
                    ui.horizontal(|ui| {
                        use crate::radiosity::Solver;
                        egui::ComboBox::from_id_salt("solver")
                            .selected_text(format!("{:?}", c.solver).to_lowercase())
                            .show_ui(ui, |ui| {
                                for s in [Solver::Shoot, Solver::Jacobi, Solver::Hierarchical, Solver::Stochastic] {
                                    ui.selectable_value(&mut c.solver, s, format!("{s:?}").to_lowercase());
                                }
                            })
                            .response
                            .on_hover_text("The solver of \"solve again\" (the other solve flags as given): shoot (progressive refinement, hemicubes on the GPU), jacobi (every row held, small scenes), hierarchical (links between quadtree nodes, from clusters above 2000 triangles), stochastic (random walks, no form factors)");
                        egui::ComboBox::from_id_salt("mesh")
                            .selected_text(format!("{:?}", c.mesh).to_lowercase())
                            .show_ui(ui, |ui| {
                                use crate::radiosity::MeshKind;
                                for m in [MeshKind::Uniform, MeshKind::Adaptive, MeshKind::Discontinuity] {
                                    ui.selectable_value(&mut c.mesh, m, format!("{m:?}").to_lowercase());
                                }
                            })
                            .response
                            .on_hover_text("The mesh of \"solve again\": uniform (midpoint subdivision), adaptive (re-meshed where the solution is steep, solved again), discontinuity (cut along the shadow boundaries and contacts of direct light; not with hierarchical)");
                        if ui
                            .button("solve again")
                            .on_hover_text("Stop the solve in progress, if any, and solve the scene again with this solver, shown as it converges")
                            .clicked()
                        {
                            c.resolve = true;
                        }
                    });
                }
                None => {
                    ui.add_enabled(false, egui::Checkbox::new(&mut false, "radiosity solution"))
                        .on_disabled_hover_text("Open the window with --radiosity to solve the scene at start-up");
                }
            }
            ui.horizontal(|ui| {
                ui.label("sampler");
                ui.radio_value(&mut c.settings.sampler, SamplerKind::Mh, "MH");
                ui.radio_value(&mut c.settings.sampler, SamplerKind::Cdf, "CDF");
                ui.radio_value(
                    &mut c.settings.sampler,
                    SamplerKind::Stratified,
                    "stratified",
                );
            });
            ui.add(
                egui::Slider::new(&mut c.settings.vpls, Settings::VPLS)
                    .logarithmic(true)
                    .text("VPLs"),
            );
            ui.horizontal(|ui| {
                ui.label("interleave K")
                    .on_hover_text("Each pixel of a KxK tile gathers 1/K² of the VPLs; a geometry-aware filter over the tile rebuilds the sum. 1: every pixel gathers every VPL");
                for k in Settings::INTERLEAVE {
                    ui.radio_value(&mut c.settings.interleave, k, k.to_string());
                }
            });
            ui.horizontal(|ui| {
                ui.checkbox(&mut c.clamp_on, "clamp");
                ui.add_enabled(
                    c.clamp_on,
                    egui::Slider::new(&mut c.settings.clamp, 1.0..=10000.0).logarithmic(true),
                );
            });
            ui.add(egui::Slider::new(&mut c.exposure, EXPOSURE_EV).text("exposure (EV)"));
            egui::CollapsingHeader::new("renderer").show(ui, |ui| renderer(ui, &mut c.settings));
            if r.duration > 0.0 {
                ui.horizontal(|ui| {
                    let label = if c.playing { "pause" } else { "play" };
                    if ui.button(label).clicked() {
                        c.playing = !c.playing;
                    }
                    ui.add(egui::Slider::new(&mut c.time, 0.0..=r.duration).text("s"));
                });
            } else {
                ui.label("no animation");
            }
            ui.horizontal(|ui| {
                ui.checkbox(&mut c.overlay, "show VPLs");
                if ui.button("screenshot").clicked() {
                    shot = true;
                }
            });
            ui.separator();
            if let Some(f) = r.frame {
                let s = &f.stats;
                ui.label(format!(
                    "{} VPLs of {} candidates from {} light paths, {} frame(s) averaged",
                    s.vpls, s.candidates, s.paths, f.accumulated
                ));
                let k = crate::render::settings::effective_interleave(
                    c.settings.interleave,
                    s.vpls,
                );
                if k > 1 {
                    ui.label(format!(
                        "interleaved {k}x{k}: about {} VPLs per pixel, filtered over the tile",
                        s.vpls.div_ceil((k * k) as usize)
                    ));
                }
                if f.accumulated > 1 {
                    ui.label("still: averaging frames, fresh VPLs each frame");
                } else if c.settings.sampler == SamplerKind::Mh {
                    ui.label(format!(
                        "MH acceptance {:.1} %, kept {:.1} %",
                        100.0 * s.acceptance,
                        100.0 * s.kept
                    ));
                } else {
                    ui.label(format!("kept {:.1} %", 100.0 * s.kept));
                }
                ui.label(format!(
                    "shadows: {} ({})",
                    s.shadows, s.sources
                ));
                ui.label(format!("frame {:.1} ms on the render thread", f.wall_ms));
                egui::Grid::new("stages").striped(true).show(ui, |ui| {
                    for (k, v) in &s.cpu_ms {
                        ui.label(format!("cpu {k}"));
                        ui.label(format!("{v:.2} ms"));
                        ui.end_row();
                    }
                    for (k, v) in &s.gpu_ms {
                        ui.label(format!("gpu {k}"));
                        ui.label(format!("{v:.2} ms"));
                        ui.end_row();
                    }
                });
                if s.gpu_ms.is_empty() {
                    ui.label("no GPU timestamp queries on this device");
                }
                ui.label(format!(
                    "CPU stages {:.0} % of the frame",
                    100.0 * s.cpu_share()
                ));
            } else {
                ui.label("rendering the first frame…");
            }
            if !r.status.is_empty() {
                ui.separator();
                ui.label(r.status);
            }
            ui.separator();
            ui.small(super::input::KEYS_HELP);
        });
    shot
}

/// The renderer options besides sampler, VPL count and clamp, each over
/// its range in [`Settings`].
fn renderer(ui: &mut egui::Ui, s: &mut Settings) {
    use crate::render::settings::Visibility;
    ui.horizontal(|ui| {
        ui.label("shadows").on_hover_text(
            "Exact: auto (kept hemicubes and rays, by a cost model), exact (hemicubes from every triangle), rays (a shadow ray per pixel and VPL). Approximate: ism (imperfect maps from points; leaks near thin occluders), hybrid (exact for the most important VPLs, ism for the rest)",
        );
        for v in [
            Visibility::Auto,
            Visibility::Exact,
            Visibility::Rays,
            Visibility::Ism,
            Visibility::Hybrid,
        ] {
            ui.radio_value(&mut s.visibility, v, v.name());
        }
    });
    ui.horizontal(|ui| {
        use crate::render::settings::RayQueries;
        ui.label("ray queries").on_hover_text(
            "How shadow rays are traced: auto (the adapter's ray queries on a GPU, the software BVH on a CPU adapter), on (ray queries wherever the adapter has them), off (the software BVH). Alpha-tested scenes always take the BVH",
        );
        for q in [RayQueries::Auto, RayQueries::On, RayQueries::Off] {
            ui.radio_value(&mut s.ray_queries, q, q.name());
        }
    });
    ui.horizontal(|ui| {
        use crate::render::settings::EmitterLight;
        ui.label("emitters").on_hover_text(
            "The direct light of emissive surfaces: rays (exact shadow rays from each pixel to points on the emitters), vpls (the VPLs on the emitters, clamped and compensated), auto (rays while the view accumulates, vpls while it moves)",
        );
        for e in [EmitterLight::Auto, EmitterLight::Rays, EmitterLight::Vpls] {
            ui.radio_value(&mut s.emitters, e, e.name());
        }
    });
    ui.checkbox(&mut s.keep_maps, "keep shadow maps across frames")
        .on_hover_text("Draw a VPL's hemicube only when it is new, moved, or moved geometry may show in it; off: every map every frame (the same image)");
    ui.add(
        egui::Slider::new(&mut s.ism_points, Settings::ISM_POINTS)
            .logarithmic(true)
            .text("ISM points per VPL"),
    );
    let mh = s.sampler == SamplerKind::Mh;
    ui.add_enabled(
        mh,
        // Logarithmic: the default is 0.02, and 0 (chains move only when the
        // view or the scene changes) stays reachable.
        egui::Slider::new(&mut s.mh_rate, 0.0..=1.0)
            .logarithmic(true)
            .smallest_positive(1e-3)
            .text("MH proposal rate"),
    );
    ui.add_enabled(
        mh,
        egui::Slider::new(&mut s.mh_history, 1..=crate::vpl::mh::MAX_HISTORY)
            .text("MH frames gathered"),
    );
    ui.add(
        egui::Slider::new(&mut s.vpl_shadow_res, Settings::SHADOW_RES)
            .logarithmic(true)
            .text("VPL shadow res"),
    );
    ui.add(
        egui::Slider::new(&mut s.sky_shadow_res, Settings::SHADOW_RES)
            .logarithmic(true)
            .text("sky shadow res"),
    );
    ui.add(
        egui::Slider::new(&mut s.normal_offset, Settings::NORMAL_OFFSET)
            .logarithmic(true)
            .text("normal offset (texels)"),
    );
    ui.checkbox(&mut s.exact_edges, "exact shadow rays at edges")
        .on_hover_text("Trace a ray where a VPL's shadow map cannot decide (thin walls' seams, contact); off: the map alone, faster");
    ui.checkbox(&mut s.compensate, "bias compensation")
        .on_hover_text("Put back the light the clamp removes with short rays from each receiver (corners, small bright lights); off: the clamp's light is lost. Nothing to do with the clamp off");
    ui.add(
        egui::Slider::new(&mut s.view_points, Settings::VIEW_POINTS)
            .logarithmic(true)
            .text("view points"),
    );
}

/// Draws the frame's VPLs as points over the image (`size`: the window in
/// egui points).
pub fn overlay(ctx: &egui::Context, f: &Done, size: egui::Vec2) {
    let (w, h) = f.image.size();
    let (w, h) = (w as f32, h as f32);
    let cam = &f.camera;
    let znear = cam.znear.max(1e-6);
    let proj = projection::perspective(cam.yfov, w / h, znear, cam.zfar.filter(|&z| z > znear));
    let m = proj * projection::look_to(cam.position, cam.forward, cam.up);
    let painter = ctx.layer_painter(egui::LayerId::background());
    for p in &f.vpls {
        let clip = m * p.extend(1.0);
        if clip.w.is_nan() || clip.w <= 0.0 {
            continue;
        }
        let ndc = clip.xyz() / clip.w;
        if ndc.x.abs() > 1.0 || ndc.y.abs() > 1.0 {
            continue;
        }
        let at = egui::pos2((ndc.x + 1.0) * 0.5 * size.x, (1.0 - ndc.y) * 0.5 * size.y);
        painter.circle(
            at,
            2.5,
            egui::Color32::from_rgb(255, 210, 40),
            egui::Stroke::new(1.0, egui::Color32::BLACK),
        );
    }
}
