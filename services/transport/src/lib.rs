//! The iceoryx2 wiring every graspline process shares: service names, the explicit
//! iceoryx2 `Config`, service sizing, and typed publishers / subscribers that pair each
//! data service with an event service for WaitSet wake-ups.
//!
//! ```text
//! driver (sim-camera) ─[driver/frames]─▶ camera-ingest ─[frames]─┬─▶ detector ─[detections]─┐
//!                                                                └─▶ grasp-estimator ◀───────┘
//!                                                                         └─[poses]─▶ arm-controller
//! ```
//!
//! Design choices:
//! - **Frames are `[u8]` slices with an [`RgbdFrame`] user header**, loaned at the size of the
//!   source's images, so a VGA camera maps VGA-sized shared memory (1.5 MB per sample) while
//!   the message still allows 1280x720. Small messages are fixed-size structs.
//! - **Newest wins.** Frame subscribers have a buffer of one sample and safe overflow: a
//!   stage that is busy finds only the newest frame when it looks, and counts the ids it
//!   missed with [`SeqTracker`]. Nothing queues without bound.
//! - **Wake-ups are events.** Every data service has an event service of the same name; a
//!   publisher notifies after each send, and a subscriber's [`Listener`] is attached to a
//!   [`WaitSet`]. A waiting stage costs no CPU.
//! - **Every process passes an explicit `Config`** ([`TransportConfig::iceoryx_config`]) whose
//!   root directory and file prefix carry the instance name, so pipelines (and parallel
//!   tests) on one machine never see each other.
//! - **Layout check on connect.** Every service is opened with the attribute
//!   `graspline.layout = LAYOUT_VERSION`; a process built with another message layout
//!   fails to open it instead of misreading it.

pub mod clock;
mod config;
mod error;
mod ports;
mod seq;

pub use config::{TransportConfig, service};
pub use error::TransportError;
pub use ports::{
    FRAME_BUFFER, FrameLoan, FramePublisher, FrameSample, FrameSubscriber, MsgPublisher, MsgSample,
    MsgSubscriber, Node, Tick, drain, stop_requested, wait_tick, waitset,
};
pub use seq::{FRAME_SEQ_BITS, FrameIds, SeqTracker, frame_epoch, frame_seq, is_restart};

pub use iceoryx2;
pub use iceoryx2::port::listener::Listener;
pub use iceoryx2::prelude::{CallbackProgression, WaitSet, WaitSetAttachmentId};
pub use iceoryx2::waitset::WaitSetRunResult;
pub use shared_types::messages::RgbdFrame;

/// The iceoryx2 service variant used throughout (inter-process).
pub type Ipc = iceoryx2::service::ipc::Service;
