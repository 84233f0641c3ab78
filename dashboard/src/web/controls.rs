//! The host controls above the view: run (or sweep) and page pickers, the time slider,
//! and, for a live run, follow-live and the swap button.

use super::app::page_flights;
use super::net::download;
use super::{App, Source};
use crate::model::{FlightKind, Page};
use crate::view;

impl App {
    pub(super) fn controls(&mut self, ui: &mut egui::Ui, pages: &[Page], end_s: f64) {
        ui.horizontal_wrapped(|ui| {
            self.run_picker(ui);
            if !pages.is_empty() {
                ui.separator();
                self.page_picker(ui, pages);
            }
            if end_s > 0.0 {
                ui.separator();
                self.time_slider(ui, end_s);
            }
            if let Some(kind) = self.time_plots_kind(pages) {
                ui.separator();
                self.plot_picker(ui, kind);
            }
            if matches!(self.source, Some(Source::Run(_))) && !pages.is_empty() {
                ui.separator();
                self.overlay_picker(ui);
            }
            let csv = self.csv_links();
            if !csv.is_empty() {
                ui.separator();
                csv_buttons(ui, &csv);
            }
            if self.source == Some(Source::Live) {
                ui.separator();
                self.live_controls(ui);
            }
            ui.separator();
            ui.label(&self.message);
        });
    }

    /// The live run, every finished run and every sweep, and a button to list them again.
    fn run_picker(&mut self, ui: &mut egui::Ui) {
        let current = match &self.source {
            Some(Source::Run(id)) => id.clone(),
            Some(Source::Sweep(id)) => format!("sweep {id}"),
            Some(Source::Live) => "● live run".to_string(),
            None => "(none)".to_string(),
        };
        let mut pick: Option<Source> = None;
        egui::ComboBox::from_label("run")
            .selected_text(current)
            .show_ui(ui, |ui| {
                if self.runs.iter().any(|r| r.live)
                    && ui
                        .selectable_label(self.source == Some(Source::Live), "● live run")
                        .clicked()
                {
                    pick = Some(Source::Live);
                }
                for r in &self.runs {
                    let text = format!(
                        "{} — {}{}",
                        r.id,
                        r.scenario,
                        if r.complete { "" } else { " (incomplete)" }
                    );
                    if ui
                        .selectable_label(self.source == Some(Source::Run(r.id.clone())), text)
                        .clicked()
                    {
                        pick = Some(Source::Run(r.id.clone()));
                    }
                }
                for s in &self.sweeps {
                    let text = format!(
                        "sweep {} — {} ({} of {} samples)",
                        s.id, s.scenario, s.samples_flown, s.samples
                    );
                    let source = Source::Sweep(s.id.clone());
                    if ui
                        .selectable_label(self.source.as_ref() == Some(&source), text)
                        .clicked()
                    {
                        pick = Some(source);
                    }
                }
            });
        if ui
            .button("⟳")
            .on_hover_text("reload the list of runs and sweeps")
            .clicked()
        {
            self.fetch_runs();
        }
        match pick {
            Some(Source::Live) => self.connect_live(),
            Some(Source::Run(id)) => self.load_run(id),
            Some(Source::Sweep(id)) => self.load_sweep(id),
            None => {}
        }
    }

    /// The kind of flight of the page's time plots, if it has any.
    fn time_plots_kind(&self, pages: &[Page]) -> Option<FlightKind> {
        let (model, page) = (self.model.as_ref()?, pages.get(self.page)?);
        match page {
            Page::Overview { .. } => page_flights(model, page).first().map(|f| f.kind),
            Page::Comparison { .. } => None,
        }
    }

    /// A check box per time plot: which ones the page draws.
    fn plot_picker(&mut self, ui: &mut egui::Ui, kind: FlightKind) {
        ui.menu_button("plots", |ui| {
            for title in view::plot_titles(kind) {
                let mut shown = !self.state.hidden_plots.contains(&title);
                if ui.checkbox(&mut shown, &title).changed() {
                    if shown {
                        self.state.hidden_plots.remove(&title);
                    } else {
                        self.state.hidden_plots.insert(title);
                    }
                }
            }
        });
    }

    /// Another finished run to draw over the time plots.
    fn overlay_picker(&mut self, ui: &mut egui::Ui) {
        let mut pick = self.overlay_run.clone();
        let shown = match &self.source {
            Some(Source::Run(id)) => Some(id.clone()),
            _ => None,
        };
        egui::ComboBox::from_label("overlay")
            .selected_text(pick.clone().unwrap_or_else(|| "(none)".to_string()))
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut pick, None, "(none)");
                for r in self
                    .runs
                    .iter()
                    .filter(|r| !r.live && Some(&r.id) != shown.as_ref())
                {
                    ui.selectable_value(&mut pick, Some(r.id.clone()), &r.id);
                }
            });
        if pick != self.overlay_run {
            self.load_overlay(pick);
        }
    }

    fn page_picker(&mut self, ui: &mut egui::Ui, pages: &[Page]) {
        if ui.button("◀").clicked() {
            self.page = (self.page + pages.len() - 1) % pages.len();
        }
        egui::ComboBox::from_label("page")
            .selected_text(page_label(&pages[self.page]))
            .show_ui(ui, |ui| {
                for (i, p) in pages.iter().enumerate() {
                    ui.selectable_value(&mut self.page, i, page_label(p));
                }
            });
        if ui.button("▶").clicked() {
            self.page = (self.page + 1) % pages.len();
        }
    }

    /// Moving the slider cuts the run at its time and leaves follow-live mode.
    fn time_slider(&mut self, ui: &mut egui::Ui, end_s: f64) {
        let mut t = self.time_s.unwrap_or(end_s).min(end_s);
        let slider = ui.add(
            // No clamping: it would round the value and report a change
            // nobody made, leaving follow-live mode on its own.
            egui::Slider::new(&mut t, 0.0..=end_s)
                .text("t [s]")
                .max_decimals(2)
                .clamping(egui::SliderClamping::Never),
        );
        if slider.changed() {
            self.time_s = (t < end_s).then_some(t);
            self.follow_live = false;
        }
    }

    fn live_controls(&mut self, ui: &mut egui::Ui) {
        if ui.checkbox(&mut self.follow_live, "follow live").changed() && self.follow_live {
            self.time_s = None;
        }
        egui::ComboBox::from_id_salt("swap-to")
            .selected_text(self.swap_to.clone())
            .show_ui(ui, |ui| {
                for k in shared_types::ControllerKind::MPC {
                    ui.selectable_value(&mut self.swap_to, k.name().to_string(), k.label());
                }
            });
        if ui
            .button("swap MPC")
            .on_hover_text("ask the live run to hand control to this controller")
            .clicked()
        {
            self.swap();
        }
        if !self.swap_reply.is_empty() {
            ui.label(&self.swap_reply);
        }
        ui.label(format!(
            "{} ticks received, {} dropped",
            self.live_rows, self.live_dropped
        ));
    }
}

/// One download button per flight of the page.
fn csv_buttons(ui: &mut egui::Ui, links: &[(String, String)]) {
    ui.label("CSV:");
    for (flight, url) in links {
        if ui
            .button(format!("⬇ {flight}"))
            .on_hover_text(format!("download this flight's telemetry ({url})"))
            .clicked()
        {
            download(url, &format!("{}.csv", flight.replace('/', "_")));
        }
    }
}

fn page_label(page: &Page) -> String {
    match page {
        Page::Overview { group } => group.clone(),
        Page::Comparison { experiment } => format!("{experiment} (comparison)"),
    }
}
