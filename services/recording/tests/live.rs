//! The live view speaks the Foxglove WebSocket protocol: a plain client connects, sees every
//! channel advertised with its schema, subscribes to one and gets the messages written to
//! it, with their log times; a non-loopback address is refused.
#![cfg(feature = "live")]

use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use graspline_recording::{RecordingError, RecordingWriter, topic};
use serde_json::Value;
use shared_types::messages::{GraspPose, Pose3, PoseStatus, StageStamps};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

fn connect(url: &str) -> WebSocket<TcpStream> {
    let mut req = url.into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let addr = url.trim_start_matches("ws://").to_string();
    let stream = TcpStream::connect(&addr).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let (ws, _) = tungstenite::client(req, stream).unwrap();
    ws
}

/// The next text message whose `op` is `op`.
fn next_op(ws: &mut WebSocket<TcpStream>, op: &str) -> Value {
    loop {
        if let Message::Text(t) = ws.read().expect("a message before the timeout") {
            let v: Value = serde_json::from_str(&t).unwrap();
            if v["op"] == op {
                return v;
            }
        }
    }
}

#[test]
fn a_foxglove_client_sees_every_channel_and_gets_what_it_subscribes_to() {
    let addr: SocketAddr = "127.0.0.1:0".parse().unwrap();
    let mut w = RecordingWriter::live(addr, 1_000, Pose3::IDENTITY).unwrap();
    let url = w.path().display().to_string();
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let mut ws = connect(&url);
    next_op(&mut ws, "serverInfo");
    // Channels may be advertised over several messages.
    let mut channels = Vec::new();
    while channels.len() < 11 {
        let adv = next_op(&mut ws, "advertise");
        channels.extend(adv["channels"].as_array().unwrap().iter().cloned());
    }
    let find = |t: &str| {
        channels
            .iter()
            .find(|c| c["topic"] == t)
            .unwrap_or_else(|| panic!("{t} not advertised: {channels:?}"))
            .clone()
    };
    assert_eq!(find(topic::COLOR)["schemaName"], "foxglove.RawImage");
    assert_eq!(find(topic::GRASP)["schemaName"], "foxglove.PoseInFrame");
    let pose = find(topic::POSE);
    assert_eq!(pose["encoding"], "json");
    let sub = serde_json::json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": pose["id"]}]});
    ws.send(Message::Text(sub.to_string().into())).unwrap();
    // The subscription reaches the server's sinks asynchronously: write until it arrives.
    let stamps = StageStamps {
        capture_ns: 5_000,
        ..StageStamps::default()
    };
    let p = GraspPose::failed(42, PoseStatus::NO_DETECTION, "no_detection", stamps);
    let data = 'got: loop {
        w.pose(&p, 6_000).unwrap();
        ws.get_mut()
            .set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        loop {
            match ws.read() {
                Ok(Message::Binary(b)) => break 'got b,
                Ok(_) => continue,
                Err(_) => break,
            }
        }
    };
    // opcode 1 (message data), subscription id, log time, then the JSON record.
    assert_eq!(data[0], 1);
    assert_eq!(u32::from_le_bytes(data[1..5].try_into().unwrap()), 7);
    assert_eq!(
        u64::from_le_bytes(data[5..13].try_into().unwrap()),
        5_000 + 1_000,
        "log time: capture time on the wall clock"
    );
    let rec: Value = serde_json::from_slice(&data[13..]).unwrap();
    assert_eq!(rec["frame_id"], 42);
    assert_eq!(rec["reason"], "no_detection");
    w.finish().unwrap();

    let open: SocketAddr = "0.0.0.0:0".parse().unwrap();
    match RecordingWriter::live(open, 0, Pose3::IDENTITY) {
        Err(RecordingError::Live(m)) => assert!(m.contains("loopback"), "{m}"),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("served on 0.0.0.0"),
    }
}
