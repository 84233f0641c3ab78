//! The browser's side of `quadmpc serve`: fetches of runs and sweeps, the swap request,
//! the `/ws/live` socket, and the page's query string.

use super::{Inbox, Incoming};
use crate::model::sweep::{SweepData, SweepListing};
use crate::model::{DashboardModel, SweepModel};
use shared_types::api::{self, LiveMessage};
use shared_types::outputs::RunMetrics;
use std::collections::HashMap;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

pub(super) fn query_value(query: &str, key: &str) -> Option<String> {
    query.trim_start_matches('?').split('&').find_map(|kv| {
        let (k, v) = kv.split_once('=')?;
        (k == key && !v.is_empty()).then(|| {
            js_sys::decode_uri_component(v)
                .ok()
                .map(String::from)
                .unwrap_or_else(|| v.to_string())
        })
    })
}

pub(super) fn query_has(query: &str, key: &str) -> bool {
    query
        .trim_start_matches('?')
        .split('&')
        .any(|kv| kv == key || kv.starts_with(&format!("{key}=")))
}

/// metrics.json and every flight's telemetry of a run, as one model.
pub(super) async fn fetch_run(id: &str) -> Result<DashboardModel, String> {
    let metrics_json = fetch_text(&api::run_url(id)).await?;
    let metrics: RunMetrics =
        serde_json::from_str(&metrics_json).map_err(|e| format!("metrics.json: {e}"))?;
    let names = metrics
        .tracking
        .iter()
        .map(|m| &m.flight)
        .chain(metrics.attitude.iter().map(|m| &m.flight));
    let mut files = HashMap::new();
    for name in names {
        let text = fetch_text(&api::telemetry_url(id, name)).await?;
        files.insert(shared_types::outputs::telemetry_file(name), text);
    }
    DashboardModel::from_sources(&format!("run {id}"), &metrics_json, |file| {
        Ok(files.remove(file))
    })
    .map_err(|e| e.to_string())
}

/// The sweeps the server lists; none from a server without the route.
pub(super) async fn fetch_sweeps() -> Vec<SweepListing> {
    let listed = async {
        let text = fetch_text("api/sweeps").await?;
        serde_json::from_str(&text).map_err(|e| format!("api/sweeps: {e}"))
    }
    .await;
    listed.unwrap_or_else(|e: String| {
        web_sys::console::warn_1(&format!("no sweeps listed: {e}").into());
        Vec::new()
    })
}

/// A sweep's summary and rows, as its model.
pub(super) async fn fetch_sweep(id: &str) -> Result<SweepModel, String> {
    let url = format!("api/sweeps/{id}");
    let text = fetch_text(&url).await?;
    let data: SweepData = serde_json::from_str(&text).map_err(|e| format!("{url}: {e}"))?;
    SweepModel::from_parts(data.summary, data.rows).map_err(|e| e.to_string())
}

pub(super) async fn fetch_text(url: &str) -> Result<String, String> {
    let init = web_sys::RequestInit::new();
    init.set_method("GET");
    request(url, &init).await
}

pub(super) async fn post_json(url: &str, body: &str) -> Result<String, String> {
    let init = web_sys::RequestInit::new();
    init.set_method("POST");
    init.set_body(&JsValue::from_str(body));
    let headers = web_sys::Headers::new().map_err(js_error)?;
    headers
        .set("content-type", "application/json")
        .map_err(js_error)?;
    // A server that listens beyond loopback wants its token on a POST: the
    // page was opened with it (`?token=...`) and passes it on.
    let query = web_sys::window()
        .and_then(|w| w.location().search().ok())
        .unwrap_or_default();
    if let Some(token) = query_value(&query, "token") {
        headers
            .set("authorization", &format!("Bearer {token}"))
            .map_err(js_error)?;
    }
    init.set_headers(&headers);
    request(url, &init).await
}

/// The response body; an HTTP error becomes `Err` with its status and body.
async fn request(url: &str, init: &web_sys::RequestInit) -> Result<String, String> {
    let window = web_sys::window().ok_or("no window")?;
    let response: web_sys::Response = JsFuture::from(window.fetch_with_str_and_init(url, init))
        .await
        .map_err(js_error)?
        .dyn_into()
        .map_err(js_error)?;
    let text = JsFuture::from(response.text().map_err(js_error)?)
        .await
        .map_err(js_error)?
        .as_string()
        .unwrap_or_default();
    if response.ok() {
        Ok(text)
    } else {
        Err(format!("{url}: HTTP {} {}", response.status(), text.trim()))
    }
}

/// Saves the file at `url` under the name `file`, as a click on a
/// download link would.
pub(super) fn download(url: &str, file: &str) {
    let Some(link) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.create_element("a").ok())
    else {
        return;
    };
    let _ = link.set_attribute("href", url);
    let _ = link.set_attribute("download", file);
    if let Ok(link) = link.dyn_into::<web_sys::HtmlElement>() {
        link.click();
    }
}

fn js_error(e: JsValue) -> String {
    e.as_string().unwrap_or_else(|| format!("{e:?}"))
}

/// The `/ws/live` connection and the callbacks that must live as long as it.
pub(super) struct LiveSocket {
    socket: web_sys::WebSocket,
    _on_message: Closure<dyn FnMut(web_sys::MessageEvent)>,
    _on_close: Closure<dyn FnMut(web_sys::CloseEvent)>,
}

impl LiveSocket {
    pub(super) fn open(inbox: Inbox) -> Result<Self, String> {
        let location = web_sys::window().ok_or("no window")?.location();
        let scheme = if location.protocol().map_err(js_error)? == "https:" {
            "wss"
        } else {
            "ws"
        };
        let url = format!("{scheme}://{}/ws/live", location.host().map_err(js_error)?);
        let socket = web_sys::WebSocket::new(&url).map_err(js_error)?;
        let messages = inbox.clone();
        let on_message =
            Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
                if let Some(text) = e.data().as_string() {
                    match serde_json::from_str::<LiveMessage>(&text) {
                        Ok(m) => messages.push(Incoming::Live(m)),
                        Err(err) => web_sys::console::warn_1(
                            &format!("unreadable /ws/live frame: {err}").into(),
                        ),
                    }
                }
            });
        let on_close = Closure::<dyn FnMut(web_sys::CloseEvent)>::new(move |_| {
            inbox.push(Incoming::LiveClosed)
        });
        socket.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        socket.set_onclose(Some(on_close.as_ref().unchecked_ref()));
        Ok(Self {
            socket,
            _on_message: on_message,
            _on_close: on_close,
        })
    }

    pub(super) fn close(self) {
        self.socket.set_onmessage(None);
        self.socket.set_onclose(None);
        let _ = self.socket.close();
    }
}
