//! The harness's error type.

use crate::InstanceError;

/// What can go wrong in the harness. Details from iceoryx2 are kept as text,
/// with the service they concern.
#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    /// The instance name is not valid.
    #[error(transparent)]
    Instance(#[from] InstanceError),
    /// The iceoryx2 node could not be created.
    #[error("cannot create the node `{node}`: {detail}")]
    Node {
        /// The node name.
        node: String,
        /// What iceoryx2 said.
        detail: String,
    },
    /// A service could not be opened or created.
    #[error("cannot open service `{service}`: {detail}")]
    Service {
        /// The service name.
        service: String,
        /// What iceoryx2 said.
        detail: String,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    #[error("cannot create a port on `{service}`: {detail}")]
    Port {
        /// The service name.
        service: String,
        /// What iceoryx2 said.
        detail: String,
    },
    /// Publishing failed.
    #[error("cannot publish on `{service}`: {detail}")]
    Send {
        /// The service name.
        service: String,
        /// What iceoryx2 said.
        detail: String,
    },
    /// Receiving failed.
    #[error("cannot receive on `{service}`: {detail}")]
    Receive {
        /// The service name.
        service: String,
        /// What iceoryx2 said.
        detail: String,
    },
    /// Waiting for inputs failed.
    #[error("cannot wait for inputs: {0}")]
    Wait(String),
    /// `--check`: the inputs were loaded and are valid; the process joins
    /// nothing and exits 0.
    #[error("the configuration and inputs are valid (--check)")]
    Checked,
    /// A process reads or writes a service its role does not declare in
    /// the ring ([`pico_ipc_types::ring`]), or reads one another way.
    #[error(
        "{role_name} {what} `{service}`, which the ring (pico_ipc_types::ring) does not declare for it"
    )]
    Undeclared {
        /// The process's role name.
        role_name: String,
        /// What it did (`reads`, `writes`, `reads as latest`).
        what: String,
        /// The service.
        service: String,
    },
    /// Installing the signal handlers failed.
    #[error("cannot install signal handlers: {0}")]
    Signals(#[source] std::io::Error),
}
