/// What went wrong in the iceoryx2 wiring. Each variant names the service (or node) and
/// carries iceoryx2's own error text.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransportError {
    /// The `[transport]` settings cannot be used.
    #[error("transport config: {0}")]
    Config(String),
    /// The iceoryx2 node could not be created (permissions on the root directory, ...).
    #[error("creating iceoryx2 node {node:?}: {reason}")]
    Node { node: String, reason: String },
    /// A service could not be opened or created: most often another process created it
    /// with another message layout (`IncompatibleTypes`, attribute mismatch), or with
    /// smaller limits than this process asks for.
    #[error("opening service {service:?}: {reason}")]
    Service { service: String, reason: String },
    /// A publisher, subscriber, notifier or listener could not be created (the service's
    /// port limit is reached, or shared memory is short).
    #[error("creating the {port} of {service:?}: {reason}")]
    Port {
        service: String,
        port: &'static str,
        reason: String,
    },
    /// The stream already has its writer: every service admits exactly one publisher, so a
    /// second process writing the same stream (a second camera on one instance) is refused.
    #[error(
        "{service:?} already has its writer on instance {instance:?}: another process publishes it (a second camera-ingest or detector?); stop it or use another instance"
    )]
    SecondWriter { service: String, instance: String },
    /// A frame stream already has every reader it admits. On the driver service (one reader,
    /// camera-ingest) that means a second camera-ingest on the instance.
    #[error(
        "{service:?} on instance {instance:?} already has its {max} reader(s): another process of this pipeline runs (a second camera-ingest?); stop it or use another instance"
    )]
    SubscriberLimit {
        service: String,
        instance: String,
        max: usize,
    },
    /// No sample could be loaned: all loans are out, or the frame exceeds the size the
    /// publisher was created for.
    #[error("loaning a sample on {service:?}: {reason}")]
    Loan { service: String, reason: String },
    /// The frame is larger than the publisher's samples.
    #[error(
        "{service:?}: a {needed}-byte payload exceeds the {max} bytes the publisher was sized for"
    )]
    TooLarge {
        service: String,
        needed: usize,
        max: usize,
    },
    #[error("sending on {service:?}: {reason}")]
    Send { service: String, reason: String },
    #[error("receiving on {service:?}: {reason}")]
    Receive { service: String, reason: String },
    #[error("notifying on {service:?}: {reason}")]
    Notify { service: String, reason: String },
    /// The WaitSet could not be created or waited on.
    #[error("waitset: {0}")]
    WaitSet(String),
}
