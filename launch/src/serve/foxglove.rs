//! `quadmpc serve --foxglove-port`: the live flight in Foxglove ("Open
//! connection → Foxglove WebSocket"), beside the dashboard. The live reader
//! hands every message it drains to a [`FlightChannels`], which logs it on
//! the channel, with the schema and encoding, the flight's recording gives
//! it, at its sim time.
//!
//! The Foxglove protocol has no authentication, so the server listens on
//! 127.0.0.1 only and offers clients no capability: they can subscribe,
//! never publish, call services or set parameters.

use crate::recording::writer::{POSE, Sink, body_transform, encode_foxglove, nanos};
use crate::recording::{Recorded, schema};
use anyhow::Result;
use foxglove::websocket::Capability;
use foxglove::{Context, Encode as _, PartialMetadata, RawChannel, Schema, WebSocketServer};
use shared_types::TrueState;
use std::collections::BTreeMap;
use std::collections::btree_map::Entry;
use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;

/// Where the Foxglove server listens, on any loopback `--bind` (beyond
/// loopback `serve` refuses it).
pub const HOST: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);

/// The running Foxglove WebSocket server.
pub struct Server {
    context: Arc<Context>,
    handle: foxglove::WebSocketServerHandle,
}

impl Server {
    /// Listens on [`HOST`]:`port` (0: any free port), in the current runtime.
    pub async fn start(port: u16) -> Result<Self> {
        let context = Context::new();
        let handle = WebSocketServer::new()
            .name("quadmpc")
            .bind(HOST.to_string(), port)
            .capabilities(std::iter::empty::<Capability>())
            .context(&context)
            .start()
            .await
            .map_err(|e| {
                anyhow::anyhow!("cannot start the Foxglove server on {HOST}:{port}: {e}")
            })?;
        Ok(Self { context, handle })
    }

    pub fn port(&self) -> u16 {
        self.handle.port()
    }

    /// What the live reader logs to.
    pub fn feed(&self) -> Feed {
        Feed(self.context.clone())
    }

    /// Closes every client's connection.
    pub async fn stop(self) {
        self.handle.stop().wait().await;
    }
}

/// The server's side the live reader holds.
#[derive(Clone)]
pub struct Feed(Arc<Context>);

impl Feed {
    /// What the live reader logs one flight to.
    pub fn flight(&self) -> FlightChannels {
        FlightChannels {
            context: self.0.clone(),
            ours: schema::file_descriptor_set(),
            channels: BTreeMap::new(),
        }
    }
}

/// One flight's channels: each made when its first message comes, all
/// withdrawn from the clients when the flight is over (dropped).
pub struct FlightChannels {
    context: Arc<Context>,
    /// The schema data of each of our channels.
    ours: Vec<u8>,
    channels: BTreeMap<&'static str, Arc<RawChannel>>,
}

impl FlightChannels {
    /// Logs `data` on `topic` at `log_ns`, encoded only if a client
    /// subscribes to it.
    fn log(
        &mut self,
        topic: &'static str,
        schema: impl FnOnce(&[u8]) -> Schema,
        log_ns: u64,
        data: impl FnOnce() -> Result<Vec<u8>>,
    ) -> Result<()> {
        let channel = match self.channels.entry(topic) {
            Entry::Occupied(e) => e.into_mut(),
            Entry::Vacant(e) => e.insert(
                self.context
                    .channel_builder(topic)
                    .message_encoding("protobuf")
                    .schema(schema(&self.ours))
                    .build_raw()
                    .map_err(|e| {
                        anyhow::anyhow!("cannot make the Foxglove channel {topic}: {e}")
                    })?,
            ),
        };
        if channel.has_sinks() {
            channel.log_with_meta(&data()?, PartialMetadata::with_log_time(log_ns));
        }
        Ok(())
    }
}

impl Sink for FlightChannels {
    fn ticked<M: Recorded>(&mut self, m: &M, sim_time_s: f64, _sent_ns: u64) -> Result<()> {
        let schema = |ours: &[u8]| Schema::new(M::full_name(), "protobuf", ours.to_vec());
        self.log(M::TOPIC, schema, nanos(sim_time_s), || Ok(m.encode()))
    }

    fn true_state(&mut self, m: &TrueState, sent_ns: u64) -> Result<()> {
        self.ticked(m, m.stamp.sim_time_s, sent_ns)?;
        let schema =
            |_: &[u8]| foxglove::messages::FrameTransform::get_schema().expect("a Foxglove schema");
        self.log(POSE, schema, nanos(m.stamp.sim_time_s), || {
            encode_foxglove(&body_transform(m))
        })
    }
}

impl Drop for FlightChannels {
    fn drop(&mut self) {
        for channel in self.channels.values() {
            channel.close();
        }
    }
}
