//! `quadmpc serve --foxglove-port`: a Foxglove client (the Foxglove WebSocket
//! protocol, as the app speaks it) follows a live flight of the loop's
//! iceoryx2 topics, and sees what the flight's recording holds: the same
//! channels, schemas and encoding, at sim time. Beyond loopback the
//! endpoint is refused, as that protocol has no authentication.

mod common;

use common::*;
use foxglove::Decode as _;
use foxglove::messages::FrameTransform;
use quadmpc::recording::writer::nanos;
use quadmpc::recording::{Proto, schema};
use serde_json::Value;
use shared_types::TrueState;
use std::collections::BTreeMap;
use std::time::Duration;
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;

const SUBPROTOCOL: &str = "foxglove.sdk.v1";

/// The port of the `ws://127.0.0.1:PORT` line serve printed.
fn foxglove_port(server: &ServeProcess) -> u16 {
    let log = server.log.lock().unwrap();
    log.iter()
        .find_map(|l| {
            let (_, rest) = l.split_once("ws://127.0.0.1:")?;
            rest.split_whitespace().next()?.parse().ok()
        })
        .unwrap_or_else(|| panic!("no Foxglove address in the log:\n{}", log.join("\n")))
}

fn connect(port: u16) -> tungstenite::WebSocket<std::net::TcpStream> {
    let stream = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let mut request = format!("ws://127.0.0.1:{port}/")
        .into_client_request()
        .unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", SUBPROTOCOL.parse().unwrap());
    let (ws, response) = tungstenite::client(request, stream).expect("a Foxglove handshake");
    assert_eq!(
        response.headers().get("Sec-WebSocket-Protocol").unwrap(),
        SUBPROTOCOL
    );
    ws
}

/// An advertised channel, as the protocol's `advertise` lists it.
#[derive(Debug)]
struct Channel {
    id: u64,
    encoding: String,
    schema_name: String,
    schema_encoding: String,
    schema: String,
}

#[test]
fn a_foxglove_client_follows_the_live_flight_as_its_recording_holds_it() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("runs");
    let run_dir = runs.join("live-fox");
    std::fs::create_dir_all(&run_dir).unwrap();
    let ns = fresh_namespace("fox");
    // Declared before the server: dropped after it, so the server leaves
    // the namespace before the fake graph removes it.
    let _flight = FakeFlight::start(&ns, Duration::from_millis(5), false);
    write_live_record(&run_dir, &ns, "tracking/circle/nmpc");
    let web = tmp.path().join("no-web");
    let server = ServeProcess::start(
        &runs,
        &["--foxglove-port", "0", "--web", &web.to_string_lossy()],
        &[],
    )
    .expect("serve starts");
    let mut ws = connect(foxglove_port(&server));

    // The channels come as the flight's messages do: read until the six the
    // fake graph feeds the server's recorder (it publishes no parameters).
    let wanted = [
        "quadmpc/true-state",
        "quadmpc/setpoint",
        "quadmpc/attitude-command",
        "quadmpc/actuator-command",
        "quadmpc/estimate",
        "tf",
    ];
    let mut server_info = None;
    let mut channels: BTreeMap<String, Channel> = BTreeMap::new();
    while server_info.is_none() || !wanted.iter().all(|t| channels.contains_key(*t)) {
        let Message::Text(text) = ws.read().expect("the stream goes on") else {
            continue;
        };
        let m: Value = serde_json::from_str(&text).unwrap();
        match m["op"].as_str().unwrap() {
            "serverInfo" => server_info = Some(m),
            "advertise" => {
                for c in m["channels"].as_array().unwrap() {
                    let s = |k: &str| c[k].as_str().unwrap_or_default().to_string();
                    channels.insert(
                        s("topic"),
                        Channel {
                            id: c["id"].as_u64().unwrap(),
                            encoding: s("encoding"),
                            schema_name: s("schemaName"),
                            schema_encoding: s("schemaEncoding"),
                            schema: s("schema"),
                        },
                    );
                }
            }
            _ => {}
        }
    }
    let info = server_info.unwrap();
    assert_eq!(
        info["capabilities"].as_array().map(Vec::len),
        Some(0),
        "read-only: no publishing, services, parameters: {info}"
    );
    assert!(
        !channels.contains_key("quadmpc/tick") && !channels.contains_key("quadmpc/sensor"),
        "the reader has no ports for the loop's own topics: {channels:?}"
    );
    let truth = &channels["quadmpc/true-state"];
    assert_eq!(
        (
            truth.encoding.as_str(),
            truth.schema_name.as_str(),
            truth.schema_encoding.as_str()
        ),
        ("protobuf", "quadmpc.TrueState", "protobuf"),
        "{truth:?}"
    );
    use base64::Engine as _;
    assert_eq!(
        base64::engine::general_purpose::STANDARD
            .decode(&truth.schema)
            .unwrap(),
        schema::file_descriptor_set(),
        "the recording's schema"
    );
    let tf = &channels["tf"];
    assert_eq!(
        (tf.encoding.as_str(), tf.schema_name.as_str()),
        ("protobuf", "foxglove.FrameTransform"),
        "{tf:?}"
    );

    let subscribe = serde_json::json!({
        "op": "subscribe",
        "subscriptions": [
            {"id": 1, "channelId": truth.id},
            {"id": 2, "channelId": tf.id},
        ],
    });
    ws.send(Message::Text(subscribe.to_string().into()))
        .unwrap();
    let (mut states, mut poses) = (0, 0);
    while states < 3 || poses < 3 {
        let Message::Binary(frame) = ws.read().expect("the stream goes on") else {
            continue;
        };
        // MessageData: opcode 1, subscription id (u32), log time (u64, ns), payload.
        assert_eq!(frame[0], 1, "a MessageData frame");
        let subscription = u32::from_le_bytes(frame[1..5].try_into().unwrap());
        let log_ns = u64::from_le_bytes(frame[5..13].try_into().unwrap());
        let payload = &frame[13..];
        match subscription {
            1 => {
                let m = TrueState::decode(payload).expect("a TrueState");
                assert_eq!(log_ns, nanos(m.stamp.sim_time_s), "log time is sim time");
                let expected = circle_row(m.stamp.tick, "nmpc", 0.3);
                assert!(
                    (m.stamp.sim_time_s - expected.t_s).abs() < 1e-12
                        && m.state.position == [expected.x_m, expected.y_m, expected.z_m],
                    "tick {} as the graph sent it: {m:?}",
                    m.stamp.tick
                );
                states += 1;
            }
            2 => {
                let m = FrameTransform::decode(payload).expect("a FrameTransform");
                assert_eq!(
                    (m.parent_frame_id.as_str(), m.child_frame_id.as_str()),
                    ("world", "body")
                );
                let tick = (log_ns as f64 / 1e9 / TS_S).round() as u64;
                let expected = circle_row(tick, "nmpc", 0.3);
                let t = m.translation.expect("a translation");
                assert_eq!(
                    [t.x, t.y, t.z],
                    [expected.x_m, expected.y_m, expected.z_m],
                    "tick {tick}"
                );
                poses += 1;
            }
            other => panic!("a subscription never made: {other}"),
        }
    }
    drop(ws);
    drop(server);
}

#[test]
fn the_foxglove_endpoint_is_refused_beyond_loopback_with_or_without_a_token() {
    let tmp = tempfile::tempdir().unwrap();
    let token = "k7Qw2mZp9Lx4Vn8Rt3Hs6Jd1Fb5Gc0Ye";
    for env in [None, Some(token)] {
        let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_quadmpc"));
        command
            .arg("serve")
            .arg(tmp.path())
            .args(["--port", "0", "--bind", "0.0.0.0", "--foxglove-port", "0"])
            .env_remove("QUADMPC_SERVE_TOKEN");
        if let Some(t) = env {
            command.env("QUADMPC_SERVE_TOKEN", t);
        }
        let out = command.output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{env:?}: {stderr}");
        assert!(
            stderr.contains("no authentication") && stderr.contains("SSH tunnel"),
            "says why and how to reach it: {stderr}"
        );
        assert!(
            !stderr.contains(" on http://"),
            "refused before listening: {stderr}"
        );
    }
}
