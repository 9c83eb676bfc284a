use std::fmt::Debug;
use std::marker::PhantomData;
use std::mem::MaybeUninit;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::sample_mut_uninit::SampleMutUninit;
use iceoryx2::waitset::{WaitSetGuard, WaitSetRunResult};
use shared_types::messages::{FrameLayout, LAYOUT_ATTRIBUTE, LAYOUT_VERSION, RgbdFrame};

use crate::{Ipc, TransportConfig, TransportError, clock, service};

/// A received frame: header and planes stay in shared memory while it is held.
pub type FrameSample = Sample<Ipc, [u8], RgbdFrame>;
/// A received small message.
pub type MsgSample<T> = Sample<Ipc, T, ()>;

/// A WaitSet that returns `WaitSetRunResult::TerminationRequest` on SIGINT / SIGTERM, so
/// every stage stops cleanly on either. Use [`stop_requested`] on its results.
pub fn waitset() -> Result<WaitSet<Ipc>, TransportError> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<Ipc>()
        .map_err(|e| TransportError::WaitSet(e.to_string()))
}

/// Whether a WaitSet's result means "stop": SIGINT or SIGTERM only.
///
/// `Interrupt` is not a stop: iceoryx2 returns it whenever the wait was interrupted (EINTR),
/// which SIGCONT after SIGSTOP, a debugger or strace attaching, or any handled signal causes.
/// A SIGINT that arrived during the wait is seen by the next wait, which returns
/// `TerminationRequest` at once.
pub fn stop_requested(r: WaitSetRunResult) -> bool {
    r == WaitSetRunResult::TerminationRequest
}

/// Consumes a listener's pending events; returns how many there were. Must be called after
/// each wake-up, or the WaitSet wakes again at once.
pub fn drain(listener: &Listener<Ipc>) -> u64 {
    listener.try_wait(|_| {}).unwrap_or(0)
}

/// What one wait on a WaitSet with an interval attached gave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tick {
    /// The interval elapsed.
    Due,
    /// Something else woke the WaitSet.
    Other,
    /// SIGINT / SIGTERM: stop.
    Stop,
}

/// Waits for the next wake-up of a WaitSet driven by the interval `tick`.
pub fn wait_tick(
    ws: &WaitSet<Ipc>,
    tick: &WaitSetGuard<'_, '_, Ipc>,
) -> Result<Tick, TransportError> {
    let mut due = false;
    let r = ws
        .wait_and_process_once(|id| {
            due |= id.has_event_from(tick);
            CallbackProgression::Continue
        })
        .map_err(|e| TransportError::WaitSet(e.to_string()))?;
    Ok(match r {
        r if stop_requested(r) => Tick::Stop,
        _ if due => Tick::Due,
        _ => Tick::Other,
    })
}

/// Event id a notifier emits when it is created (data events use id 0).
const NOTIFIER_CREATED_EVENT: usize = 1;

/// Sizing of a frame service.
struct FrameQos {
    subscribers: usize,
    borrowed: usize,
    /// Samples a subscriber's queue keeps before the oldest is overwritten.
    buffer: usize,
}

/// Frames a stage's queue keeps: 2, so that a stage busy for one frame period (the estimator
/// estimating while the camera runs faster) still sees the frame the detector took.
pub const FRAME_BUFFER: usize = 2;

/// Makes the instance's iceoryx2 files owner-only. iceoryx2 0.10 creates its global
/// management segment world-writable (`enable_global_access`), and any local user who
/// overwrote it could stop a restarted stage from creating its node; its record directories
/// are group-readable. Every node creation narrows them again, so a file iceoryx2 created
/// since is covered too.
fn restrict_to_owner(cfg: &TransportConfig) -> Result<(), TransportError> {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    // SAFETY: geteuid has no preconditions.
    let me = unsafe { libc::geteuid() };
    let dir = std::path::PathBuf::from(cfg.instance_dir());
    // A record directory another user made (the default root is a predictable path under
    // /tmp) would let that user see and change this instance: refuse it.
    for d in [
        dir.parent().map(std::path::Path::to_path_buf),
        Some(dir.clone()),
    ]
    .into_iter()
    .flatten()
    {
        if let Ok(m) = std::fs::metadata(&d)
            && m.uid() != me
        {
            return Err(TransportError::Config(format!(
                "{} belongs to uid {}, not to this process (uid {me}): use a root_dir of your own",
                d.display(),
                m.uid()
            )));
        }
    }
    let set = |path: &std::path::Path, mode: u32| {
        if let Err(e) = std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)) {
            tracing::warn!(path = %path.display(), "cannot restrict permissions: {e}");
        }
    };
    for f in cfg.management_files() {
        set(&f, 0o600);
    }
    for d in [dir.join("nodes"), dir.join("services"), dir] {
        if d.is_dir() {
            set(&d, 0o700);
        }
    }
    Ok(())
}

/// One process's iceoryx2 node, with the pipeline's settings.
pub struct Node {
    node: iceoryx2::node::Node<Ipc>,
    cfg: TransportConfig,
}

impl Node {
    /// Creates the node `name` (e.g. `camera-ingest`) in the instance of `cfg`. Dead nodes
    /// of the instance are cleaned up on the way.
    pub fn new(cfg: &TransportConfig, name: &str) -> Result<Self, TransportError> {
        let config = cfg.iceoryx_config()?;
        let err = |reason: String| TransportError::Node {
            node: name.into(),
            reason,
        };
        let node_name = NodeName::new(name).map_err(|e| err(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<Ipc>()
            .map_err(|e| err(e.to_string()))?;
        restrict_to_owner(cfg)?;
        Ok(Self {
            node,
            cfg: cfg.clone(),
        })
    }

    pub fn inner(&self) -> &iceoryx2::node::Node<Ipc> {
        &self.node
    }

    /// Sleeps up to `wait` (0: only looks); whether SIGINT or SIGTERM asked this process
    /// to stop. Other interruptions (SIGCONT, a debugger attaching) are not a stop.
    pub fn termination_requested(&self, wait: std::time::Duration) -> bool {
        matches!(
            self.node.wait(wait),
            Err(iceoryx2::node::NodeWaitFailure::TerminationRequest)
        )
    }

    pub fn config(&self) -> &TransportConfig {
        &self.cfg
    }

    /// Removes what killed processes of this instance left behind; returns (cleaned, failed).
    pub fn cleanup_dead_nodes(&self) -> (u64, u64) {
        let s = self.node.try_cleanup_dead_nodes();
        (s.cleanups, s.failed_cleanups)
    }

    fn name(service: &str) -> Result<ServiceName, TransportError> {
        ServiceName::new(service).map_err(|e| TransportError::Service {
            service: service.into(),
            reason: format!("{e:?}"),
        })
    }

    fn layout_verifier(service: &str) -> Result<AttributeVerifier, TransportError> {
        let err = |e: &dyn Debug| TransportError::Service {
            service: service.into(),
            reason: format!("attribute: {e:?}"),
        };
        let key = LAYOUT_ATTRIBUTE.try_into().map_err(|e| err(&e))?;
        let value = LAYOUT_VERSION.to_string();
        let value = value.as_str().try_into().map_err(|e| err(&e))?;
        AttributeVerifier::new()
            .require(&key, &value)
            .map_err(|e| err(&e))
    }

    fn frame_qos(&self, service: &str) -> FrameQos {
        if service == service::DRIVER_FRAMES {
            // Only camera-ingest reads the driver's frames, and copies each one at once.
            FrameQos {
                subscribers: 1,
                borrowed: 1,
                buffer: 1,
            }
        } else {
            FrameQos {
                subscribers: self.cfg.frame_subscribers,
                borrowed: self.cfg.frame_max_borrowed,
                buffer: FRAME_BUFFER,
            }
        }
    }

    fn publisher_error(
        &self,
        service: &str,
        e: iceoryx2::port::publisher::PublisherCreateError,
    ) -> TransportError {
        use iceoryx2::port::publisher::PublisherCreateError as E;
        match e {
            E::ExceedsMaxSupportedPublishers => TransportError::SecondWriter {
                service: service.into(),
                instance: self.cfg.instance.clone(),
            },
            e => port_error(service, "publisher")(e),
        }
    }

    fn frame_service(
        &self,
        service: &str,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [u8], RgbdFrame>,
        TransportError,
    > {
        let qos = self.frame_qos(service);
        self.node
            .service_builder(&Self::name(service)?)
            .publish_subscribe::<[u8]>()
            .user_header::<RgbdFrame>()
            .payload_alignment(Alignment::new(64).expect("64 is a power of two"))
            .enable_safe_overflow(true)
            .history_size(0)
            .subscriber_max_buffer_size(qos.buffer)
            .subscriber_max_borrowed_samples(qos.borrowed)
            // One writer per stream (see TransportError::SecondWriter).
            .max_publishers(1)
            .max_subscribers(qos.subscribers)
            .max_nodes(qos.subscribers + 4)
            .open_or_create_with_attributes(&Self::layout_verifier(service)?)
            .map_err(service_error(service))
    }

    fn event_service(
        &self,
        service: &str,
        listeners: usize,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, TransportError> {
        self.node
            .service_builder(&Self::name(service)?)
            .event()
            // A new notifier (created right after its publisher) wakes the listeners, so a
            // subscriber that started first connects to the new publisher at once instead
            // of missing its first sample.
            .notifier_created_event(EventId::new(NOTIFIER_CREATED_EVENT))
            .max_notifiers(2)
            .max_listeners(listeners)
            .max_nodes(listeners + 4)
            .open_or_create()
            .map_err(|e| TransportError::Service {
                service: format!("{service} (event)"),
                reason: e.to_string(),
            })
    }

    fn notifier(&self, service: &str, listeners: usize) -> Result<Notifier<Ipc>, TransportError> {
        self.event_service(service, listeners)?
            .notifier_builder()
            .create()
            .map_err(port_error(service, "notifier"))
    }

    fn listener(&self, service: &str, listeners: usize) -> Result<Listener<Ipc>, TransportError> {
        self.event_service(service, listeners)?
            .listener_builder()
            .create()
            .map_err(port_error(service, "listener"))
    }

    /// A frame publisher whose samples fit frames of `width` x `height`.
    pub fn frame_publisher(
        &self,
        service: &str,
        width: u32,
        height: u32,
    ) -> Result<FramePublisher, TransportError> {
        let layout = FrameLayout::for_size(width, height);
        let qos = self.frame_qos(service);
        let factory = self.frame_service(service)?;
        let publisher = factory
            .publisher_builder()
            .initial_max_slice_len(layout.total_bytes)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(self.cfg.frame_loans)
            .create()
            .map_err(|e| self.publisher_error(service, e))?;
        let notifier = self.notifier(service, qos.subscribers)?;
        tracing::debug!(
            service,
            frame_bytes = layout.total_bytes,
            segment_bytes = layout.total_bytes
                * (qos.subscribers * (qos.buffer + qos.borrowed) + self.cfg.frame_loans),
            "frame publisher ready"
        );
        Ok(FramePublisher {
            factory,
            publisher,
            notifier,
            service: service.into(),
            max_bytes: layout.total_bytes,
        })
    }

    pub fn frame_subscriber(&self, service: &str) -> Result<FrameSubscriber, TransportError> {
        let qos = self.frame_qos(service);
        let subscriber = self
            .frame_service(service)?
            .subscriber_builder()
            .buffer_size(qos.buffer)
            .create()
            .map_err(|e| {
                use iceoryx2::port::subscriber::SubscriberCreateError as E;
                match e {
                    E::ExceedsMaxSupportedSubscribers => TransportError::SubscriberLimit {
                        service: service.into(),
                        instance: self.cfg.instance.clone(),
                        max: qos.subscribers,
                    },
                    e => port_error(service, "subscriber")(e),
                }
            })?;
        let listener = self.listener(service, qos.subscribers)?;
        let s = FrameSubscriber {
            subscriber,
            listener,
            service: service.into(),
        };
        // A subscriber connects to the publisher on its first receive: do it now, so the
        // first frame is not sent to nobody.
        drop(s.receive()?);
        Ok(s)
    }

    fn msg_service<T: Debug + ZeroCopySend + 'static>(
        &self,
        service: &str,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>,
        TransportError,
    > {
        self.node
            .service_builder(&Self::name(service)?)
            .publish_subscribe::<T>()
            .enable_safe_overflow(true)
            .history_size(0)
            .subscriber_max_buffer_size(self.cfg.message_buffer)
            .subscriber_max_borrowed_samples(1)
            .max_publishers(1)
            .max_subscribers(4)
            .max_nodes(8)
            .open_or_create_with_attributes(&Self::layout_verifier(service)?)
            .map_err(service_error(service))
    }

    pub fn publisher<T: Debug + Copy + ZeroCopySend + 'static>(
        &self,
        service: &str,
    ) -> Result<MsgPublisher<T>, TransportError> {
        let publisher = self
            .msg_service::<T>(service)?
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(|e| self.publisher_error(service, e))?;
        let notifier = self.notifier(service, 4)?;
        Ok(MsgPublisher {
            publisher,
            notifier,
            service: service.into(),
        })
    }

    pub fn subscriber<T: Debug + Copy + ZeroCopySend + 'static>(
        &self,
        service: &str,
    ) -> Result<MsgSubscriber<T>, TransportError> {
        let subscriber = self
            .msg_service::<T>(service)?
            .subscriber_builder()
            .buffer_size(self.cfg.message_buffer)
            .create()
            .map_err(port_error(service, "subscriber"))?;
        let listener = self.listener(service, 4)?;
        let s = MsgSubscriber {
            subscriber,
            listener,
            service: service.into(),
            _t: PhantomData,
        };
        while s.receive()?.is_some() {}
        Ok(s)
    }
}

/// Publishes frames: loan a sample, write the planes once, send, notify.
pub struct FramePublisher {
    factory: iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [u8], RgbdFrame>,
    publisher: Publisher<Ipc, [u8], RgbdFrame>,
    notifier: Notifier<Ipc>,
    service: String,
    max_bytes: usize,
}

/// A loaned frame sample being written in place.
pub struct FrameLoan {
    sample: SampleMutUninit<Ipc, [MaybeUninit<u8>], RgbdFrame>,
    layout: FrameLayout,
    written: bool,
}

impl FramePublisher {
    /// Subscribers registered on the service (connected or about to connect).
    pub fn subscriber_count(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// The largest payload a loan can hold.
    pub fn max_bytes(&self) -> usize {
        self.max_bytes
    }

    /// Loans a sample for a frame with `header`'s size; the header is stored, the planes are
    /// still to be written.
    pub fn loan(&self, header: &RgbdFrame) -> Result<FrameLoan, TransportError> {
        let layout = header
            .validate(FrameLayout::for_size(header.width(), header.height()).total_bytes)
            .map_err(|e| TransportError::Loan {
                service: self.service.clone(),
                reason: e.to_string(),
            })?;
        if layout.total_bytes > self.max_bytes {
            return Err(TransportError::TooLarge {
                service: self.service.clone(),
                needed: layout.total_bytes,
                max: self.max_bytes,
            });
        }
        let mut sample = self
            .publisher
            .loan_slice_uninit(layout.total_bytes)
            .map_err(|e| TransportError::Loan {
                service: self.service.clone(),
                reason: e.to_string(),
            })?;
        *sample.user_header_mut() = *header;
        Ok(FrameLoan {
            sample,
            layout,
            written: false,
        })
    }

    /// Sends the written frame and wakes the subscribers. Stamps `publish_time_ns`.
    /// Returns how many subscribers it reached (0: nobody is connected yet).
    pub fn send(&self, mut loan: FrameLoan) -> Result<usize, TransportError> {
        if !loan.written {
            return Err(TransportError::Send {
                service: self.service.clone(),
                reason: "the frame's planes were not written".into(),
            });
        }
        loan.sample.user_header_mut().publish_time_ns = clock::monotonic_ns();
        // SAFETY: `written` is only set once every payload byte (both planes and the padding
        // between them) has been written.
        let sample = unsafe { loan.sample.assume_init() };
        let delivered = sample.send().map_err(|e| TransportError::Send {
            service: self.service.clone(),
            reason: e.to_string(),
        })?;
        self.notifier.notify().map_err(|e| TransportError::Notify {
            service: self.service.clone(),
            reason: e.to_string(),
        })?;
        Ok(delivered)
    }
}

impl FrameLoan {
    pub fn header_mut(&mut self) -> &mut RgbdFrame {
        self.sample.user_header_mut()
    }

    pub fn header(&self) -> &RgbdFrame {
        self.sample.user_header()
    }

    pub fn layout(&self) -> &FrameLayout {
        &self.layout
    }

    /// Writes both planes into the sample: the one copy of the frame on its way.
    ///
    /// # Panics
    /// If `rgb` or `depth` does not have the length of the header's image size.
    pub fn write_planes(&mut self, rgb: &[u8], depth: &[u16]) {
        let l = self.layout;
        assert_eq!(rgb.len(), l.rgb_len_bytes, "rgb plane length");
        assert_eq!(depth.len() * 2, l.depth_len_bytes, "depth plane length");
        let payload = self.sample.payload_mut();
        write_bytes(&mut payload[l.rgb_offset_bytes..][..l.rgb_len_bytes], rgb);
        let pad_start = l.rgb_offset_bytes + l.rgb_len_bytes;
        for b in &mut payload[pad_start..l.depth_offset_bytes] {
            b.write(0);
        }
        // SAFETY: u16 has no padding; viewing it as bytes is always valid.
        let depth_bytes =
            unsafe { std::slice::from_raw_parts(depth.as_ptr().cast::<u8>(), depth.len() * 2) };
        write_bytes(
            &mut payload[l.depth_offset_bytes..][..l.depth_len_bytes],
            depth_bytes,
        );
        self.written = true;
    }

    /// Copies a whole payload laid out as the header says (e.g. a driver's sample).
    ///
    /// # Panics
    /// If `payload` is not exactly the layout's length.
    pub fn write_payload(&mut self, payload: &[u8]) {
        assert_eq!(payload.len(), self.layout.total_bytes, "payload length");
        write_bytes(self.sample.payload_mut(), payload);
        self.written = true;
    }
}

fn write_bytes(dst: &mut [MaybeUninit<u8>], src: &[u8]) {
    assert_eq!(dst.len(), src.len());
    // SAFETY: same length, `MaybeUninit<u8>` has the layout of `u8`, and a loaned sample
    // never overlaps a caller's buffer.
    unsafe {
        std::ptr::copy_nonoverlapping(src.as_ptr(), dst.as_mut_ptr().cast::<u8>(), src.len());
    }
}

/// Receives frames; at most one is buffered (newest wins).
pub struct FrameSubscriber {
    subscriber: Subscriber<Ipc, [u8], RgbdFrame>,
    listener: Listener<Ipc>,
    service: String,
}

impl FrameSubscriber {
    /// The listener to attach to a WaitSet; [`drain`] it after each wake-up.
    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }

    pub fn receive(&self) -> Result<Option<FrameSample>, TransportError> {
        self.subscriber
            .receive()
            .map_err(|e| TransportError::Receive {
                service: self.service.clone(),
                reason: e.to_string(),
            })
    }

    /// The newest buffered frame, dropping any older one; with the count dropped here.
    ///
    /// The older sample is released *before* the next is received: on a service that allows
    /// one borrowed sample (the driver protocol's), holding it while receiving the next one
    /// fails with `ExceedsMaxBorrows` whenever the publisher sent again in between.
    pub fn receive_newest(&self) -> Result<Option<(FrameSample, u64)>, TransportError> {
        let Some(mut newest) = self.receive()? else {
            return Ok(None);
        };
        let mut dropped = 0;
        while self.has_samples()? {
            drop(newest);
            match self.receive()? {
                Some(s) => newest = s,
                // Only this port takes from its queue, so a sample it saw is still there.
                None => return Ok(None),
            }
            dropped += 1;
        }
        Ok(Some((newest, dropped)))
    }

    fn has_samples(&self) -> Result<bool, TransportError> {
        self.subscriber
            .has_samples()
            .map_err(|e| TransportError::Receive {
                service: self.service.clone(),
                reason: e.to_string(),
            })
    }
}

/// Publishes a small fixed-size message and wakes the subscribers.
pub struct MsgPublisher<T: Debug + Copy + ZeroCopySend + 'static> {
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
    service: String,
}

impl<T: Debug + Copy + ZeroCopySend + 'static> MsgPublisher<T> {
    /// Loans, writes `msg` into the sample, sends, notifies; returns the subscribers reached.
    pub fn send(&self, msg: &T) -> Result<usize, TransportError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| TransportError::Loan {
                service: self.service.clone(),
                reason: e.to_string(),
            })?;
        let delivered = sample
            .write_payload(*msg)
            .send()
            .map_err(|e| TransportError::Send {
                service: self.service.clone(),
                reason: e.to_string(),
            })?;
        self.notifier.notify().map_err(|e| TransportError::Notify {
            service: self.service.clone(),
            reason: e.to_string(),
        })?;
        Ok(delivered)
    }
}

/// Receives small messages (buffer `message_buffer`, oldest overwritten when full).
pub struct MsgSubscriber<T: Debug + Copy + ZeroCopySend + 'static> {
    subscriber: Subscriber<Ipc, T, ()>,
    listener: Listener<Ipc>,
    service: String,
    _t: PhantomData<T>,
}

impl<T: Debug + Copy + ZeroCopySend + 'static> MsgSubscriber<T> {
    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }

    /// The next buffered message, copied out (they are small).
    pub fn receive(&self) -> Result<Option<T>, TransportError> {
        Ok(self
            .subscriber
            .receive()
            .map_err(|e| TransportError::Receive {
                service: self.service.clone(),
                reason: e.to_string(),
            })?
            .map(|s| *s.payload()))
    }
}

/// `map_err` for a port of `service` that could not be made.
fn port_error<'a, E: std::fmt::Display>(
    service: &'a str,
    port: &'static str,
) -> impl FnOnce(E) -> TransportError + 'a {
    move |e| TransportError::Port {
        service: service.into(),
        port,
        reason: e.to_string(),
    }
}

/// `map_err` for a service that could not be opened or created.
fn service_error<E: std::fmt::Display>(service: &str) -> impl FnOnce(E) -> TransportError + '_ {
    move |e| TransportError::Service {
        service: service.into(),
        reason: e.to_string(),
    }
}
