//! Shared by the Foxglove tests: a client connection to a run's live server.

use pacc_tests::Proc;
use std::time::{Duration, Instant};
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

/// A WebSocket stream to the Foxglove server.
pub type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// Connects to the Foxglove server of `run` on loopback `port` with Foxglove's subprotocol,
/// retrying while the run starts; panics with the run's log if it never answers.
pub async fn connect(port: u16, run: &mut Proc) -> Ws {
    let url = format!("ws://127.0.0.1:{port}");
    let mut request = url.clone().into_client_request().unwrap();
    request
        .headers_mut()
        .insert("sec-websocket-protocol", "foxglove.sdk.v1".parse().unwrap());
    let deadline = Instant::now() + pacc_tests::wait::HANG;
    loop {
        match tokio_tungstenite::connect_async(request.clone()).await {
            Ok((ws, _)) => return ws,
            Err(_) if Instant::now() < deadline && run.running() => {
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
            Err(e) => panic!("no Foxglove server on {url}: {e}; log {}", run.log_text()),
        }
    }
}
