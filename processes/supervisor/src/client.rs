//! Reaching a running supervisor: `pico status`, `pico stop`, `pico restart`.

use crate::supervise::supervisor_alive;
use iceoryx2::prelude::*;
use pico_harness::Instance;
use pico_ipc_types::{CONTROL_SERVICE, ControlKind, ControlReply, ControlRequest};
use std::time::Duration;

/// Why a control request failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// No supervisor runs.
    #[error("no running pico set found{0}")]
    NoneRunning(String),
    /// The instance belongs to another user.
    #[error(
        "instance `{0}` belongs to uid {1}: permission denied (a set can be reached only by the user who started it)"
    )]
    Foreign(String, u32),
    /// More than one runs and none was named.
    #[error("several pico sets run ({0}); name one with --instance")]
    Ambiguous(String),
    /// The instance name is invalid.
    #[error(transparent)]
    Instance(#[from] pico_harness::InstanceError),
    /// Talking to the supervisor failed.
    #[error("cannot reach the supervisor of `{0}`: {1}")]
    Unreachable(String, String),
    /// The supervisor refused.
    #[error("{0}")]
    Refused(String),
}

/// The instances under which a supervisor is alive.
pub fn running_instances() -> Vec<String> {
    let mut names = Instance::list();
    names.retain(|n| Instance::new(n).is_ok_and(|i| supervisor_alive(&i)));
    names
}

/// The instance to talk to: the one named, or the only one running.
pub fn pick_instance(named: Option<&str>) -> Result<Instance, ClientError> {
    if let Some(n) = named {
        let i = Instance::new(n)?;
        if supervisor_alive(&i) {
            return Ok(i);
        }
        if let Some((_, uid)) = Instance::foreign().into_iter().find(|(f, _)| f == n) {
            return Err(ClientError::Foreign(n.to_owned(), uid));
        }
        return Err(ClientError::NoneRunning(format!(" in instance `{n}`")));
    }
    let running = running_instances();
    match running.as_slice() {
        [] => Err(ClientError::NoneRunning(others_hint())),
        [one] => Ok(Instance::new(one)?),
        many => Err(ClientError::Ambiguous(many.join(", "))),
    }
}

/// What to add when no set of this user runs but other users' sets do.
fn others_hint() -> String {
    let foreign = Instance::foreign();
    if foreign.is_empty() {
        return String::new();
    }
    let list: Vec<String> = foreign
        .iter()
        .map(|(n, uid)| format!("`{n}` of uid {uid}"))
        .collect();
    format!(
        " of yours; other users run {} (permission denied: a set can be reached only by the user who started it)",
        list.join(", ")
    )
}

/// Sends one request and waits (at most 3 s) for the reply.
pub fn request(instance: &Instance, req: ControlRequest) -> Result<ControlReply, ClientError> {
    request_within(instance, req, Duration::from_secs(3))
}

/// Sends one request and waits at most `wait` for the reply.
pub fn request_within(
    instance: &Instance,
    req: ControlRequest,
    wait: Duration,
) -> Result<ControlReply, ClientError> {
    let fail = |e: String| ClientError::Unreachable(instance.name().to_owned(), e);
    pico_harness::logging::quiet_iceoryx2();
    let node = NodeBuilder::new()
        .name(&NodeName::new("pico-client").map_err(|e| fail(format!("{e:?}")))?)
        .config(instance.config())
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| fail(format!("{e:?}")))?;
    let name = ServiceName::new(CONTROL_SERVICE).map_err(|e| fail(format!("{e:?}")))?;
    let service = node
        .service_builder(&name)
        .request_response::<ControlRequest, ControlReply>()
        .open()
        .map_err(|e| fail(format!("{e:?}")))?;
    let client = service
        .client_builder()
        .create()
        .map_err(|e| fail(format!("{e:?}")))?;
    let pending = client.send_copy(req).map_err(|e| fail(format!("{e:?}")))?;
    let rounds = (wait.as_millis() / 10).max(1);
    for _ in 0..rounds {
        if let Some(reply) = pending.receive().map_err(|e| fail(format!("{e:?}")))? {
            let reply = *reply.payload();
            return if reply.ok == 1 {
                Ok(reply)
            } else {
                Err(ClientError::Refused(reply.text.as_str().to_owned()))
            };
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Err(fail(format!("no reply within {} s", wait.as_secs())))
}

/// `pico swap WORKER VARIANT`: waits until the swap is done or rolled back.
pub fn swap(named: Option<&str>, worker: &str, variant: &str) -> Result<String, ClientError> {
    let instance = pick_instance(named)?;
    let wait = crate::swap::SWAP_DEADLINE + Duration::from_secs(5);
    let reply = request_within(
        &instance,
        ControlRequest::new(ControlKind::Swap, worker, variant),
        wait,
    )?;
    Ok(reply.text.as_str().to_owned())
}

/// `pico status` / `pico stop` / `pico restart NAME`: the reply's text.
pub fn control(
    named: Option<&str>,
    kind: ControlKind,
    worker: &str,
) -> Result<String, ClientError> {
    let instance = pick_instance(named)?;
    let reply = request(&instance, ControlRequest::new(kind, worker, ""))?;
    Ok(reply.text.as_str().to_owned())
}
