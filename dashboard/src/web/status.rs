//! The page's `#status` element, which tells tests what the app did (see the
//! module documentation of `web`).

use super::{App, Source};

impl App {
    /// `painted_all`: this frame showed every 3D view the page has.
    pub(super) fn report_status(&self, painted_all: bool) {
        let state = if self.failed {
            "error"
        } else if self.sweep.is_some() || (self.model.is_some() && painted_all) {
            "drawn"
        } else {
            "loading"
        };
        let (run, sweep) = match &self.source {
            Some(Source::Run(id)) => (id.clone(), String::new()),
            Some(Source::Sweep(id)) => (String::new(), id.clone()),
            Some(Source::Live) => (self.live_run.clone().unwrap_or_default(), String::new()),
            None => (String::new(), String::new()),
        };
        set_status(
            state,
            &self.message,
            &[
                ("run", run),
                ("sweep", sweep),
                ("scenes", self.state.scenes.len().to_string()),
                ("live-rows", self.live_rows.to_string()),
                (
                    "follow",
                    (self.source == Some(Source::Live) && self.follow_live).to_string(),
                ),
                ("swap-reply", self.swap_reply.clone()),
                (
                    "csv",
                    self.csv_links()
                        .into_iter()
                        .map(|(_, url)| url)
                        .collect::<Vec<_>>()
                        .join(" "),
                ),
                (
                    "overlay",
                    self.state
                        .overlay
                        .as_ref()
                        .and(self.overlay_run.clone())
                        .unwrap_or_default(),
                ),
                ("overlaid", self.state.overlaid.join(" ")),
                (
                    "hidden",
                    self.state
                        .hidden_plots
                        .iter()
                        .cloned()
                        .collect::<Vec<_>>()
                        .join(";"),
                ),
                (
                    "cursor",
                    self.state
                        .cursor_s
                        .map_or(String::new(), |t| format!("{t:.3}")),
                ),
                (
                    "readout",
                    serde_json::to_string(&self.state.readouts).expect("plain structs"),
                ),
                (
                    "time",
                    self.shown_until()
                        .map_or(String::new(), |t| format!("{t:.3}")),
                ),
            ],
        );
    }
}

/// Writes what the app is doing into the page's `#status` element.
pub(super) fn set_status(state: &str, text: &str, data: &[(&str, String)]) {
    let Some(element) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("status"))
    else {
        return;
    };
    if element.get_attribute("data-state").as_deref() != Some(state) {
        let _ = element.set_attribute("data-state", state);
    }
    if element.text_content().as_deref() != Some(text) {
        element.set_text_content(Some(text));
    }
    for (key, value) in data {
        let name = format!("data-{key}");
        if element.get_attribute(&name).as_deref() != Some(value.as_str()) {
            let _ = element.set_attribute(&name, value);
        }
    }
}
