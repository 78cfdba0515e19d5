//! Opening, watching and cleaning up the iceoryx2 side of a process.
//!
//! Every run is its own iceoryx2 *domain*: all files iceoryx2 creates for run `R` (shared memory
//! in `/dev/shm`, node and service records under `/tmp/iceoryx2`) start with the prefix
//! [`prefix`]`(R)` = `zr_<R>_`, so a run's leftovers can be found and removed without touching
//! any other iceoryx2 user on the host, and two rigs on one host never see each other.
//
// `release_domain` holds this module's one `unsafe` block (iceoryx2's removal of a domain's
// persistent node counter); its SAFETY comment says why no other process can be using it.

use core::sync::atomic::{AtomicBool, Ordering};
use core::time::Duration;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use std::path::{Path as StdPath, PathBuf};
use std::sync::{Arc, OnceLock};

pub use zonoreach_contract::ipc::prefix;

use iceoryx2::node::{NodeCreationFailure, NodeListFailure};
use iceoryx2::port::ReceiveError;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::service_name::ServiceNameError;

/// Why a process's side of the run's iceoryx2 domain (its configuration, node, services and
/// description ports) could not be opened. iceoryx2's errors are kept as they are.
#[derive(Debug, thiserror::Error)]
pub enum EndpointError {
    /// The run id cannot name the run's services.
    #[error(transparent)]
    RunId(#[from] zonoreach_contract::ipc::InvalidRunId),
    /// iceoryx2 refused the run's file prefix.
    #[error("iceoryx2 prefix {prefix}: {source:?}")]
    Prefix {
        /// The prefix.
        prefix: String,
        /// iceoryx2's error.
        #[source]
        source: SemanticStringError,
    },
    /// iceoryx2 refused the node name.
    #[error("node name {name}: {source:?}")]
    NodeName {
        /// The node name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: SemanticStringError,
    },
    /// iceoryx2 could not create the node.
    #[error("cannot create the iceoryx2 node: {0:?}")]
    CreateNode(#[source] NodeCreationFailure),
    /// iceoryx2 refused the service name.
    #[error("service name {name}: {source:?}")]
    ServiceName {
        /// The service name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: ServiceNameError,
    },
    /// iceoryx2 could not open (or create) a contract service; the message says what an
    /// incompatible existing service means and what to do.
    #[error("cannot open service {name}: {source:?}{}", open_hint(.source))]
    OpenService {
        /// The service name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: PublishSubscribeOpenOrCreateError,
    },
    /// The opened service has a setting other than the contract's: set every service setting
    /// as the contract lists it, remove the run's files and start again.
    #[error(
        "service {service} was created with {setting} = {got}; the contract's is {contract} \
         (shared/IPC-CONTRACT.md, \"Services\"): set every service setting as the contract \
         lists it, remove the run's files and start again"
    )]
    ServiceSetting {
        /// The service name.
        service: String,
        /// The setting ([`ServiceSettings`]'s field).
        setting: &'static str,
        /// The service's value.
        got: String,
        /// The contract's value.
        contract: String,
    },
    /// The opened service's payload alignment or user header size is not the contract's.
    #[error(
        "service {service} was created with payload alignment {alignment} and user header size \
         {user_header_size}; the contract's are 8 and 0 (a `repr(C)` struct with u64 and f64 \
         fields, user header `()`)"
    )]
    PayloadLayout {
        /// The service name.
        service: String,
        /// The service's payload alignment.
        alignment: usize,
        /// The service's user header size.
        user_header_size: usize,
    },
    /// iceoryx2 could not create the run-description publisher.
    #[error("cannot create the run-description publisher: {0:?}")]
    DescriptionPublisher(#[source] PublisherCreateError),
    /// iceoryx2 could not create the run-description subscriber.
    #[error("cannot create the run-description subscriber: {0:?}")]
    DescriptionSubscriber(#[source] SubscriberCreateError),
    /// iceoryx2 could not list the run's nodes.
    #[error("cannot list the nodes of run '{run_id}': {source:?}")]
    ListNodes {
        /// The run id.
        run_id: String,
        /// iceoryx2's error.
        #[source]
        source: NodeListFailure,
    },
    /// A live process of the same role and run exists on this host: choose another
    /// `--run-id` or stop the other rig.
    #[error(
        "run id '{run_id}' is in use: a live {role} of that run exists on this host; choose \
         another --run-id or stop the other rig"
    )]
    RunIdInUse {
        /// The run id.
        run_id: String,
        /// The role (`plant`, `controller`).
        role: String,
    },
}

/// Why the plant's side of the handshake ([`Descriptions::answer`]) ended.
#[derive(Debug, thiserror::Error)]
pub enum AnswerError {
    /// iceoryx2 could not receive a run description.
    #[error("iceoryx2 could not receive a run description: {0:?}")]
    Receive(#[source] ReceiveError),
    /// The answer could not be published.
    #[error(transparent)]
    Publish(#[from] PublishError),
    /// The descriptions differ, or the controller's breaks the contract.
    #[error(transparent)]
    Handshake(#[from] zonoreach_contract::ipc::HandshakeError),
    /// A description could not be recorded.
    #[error(transparent)]
    Record(#[from] crate::recorder::RecordingError),
}

/// The iceoryx2 configuration of run `run_id`: the library defaults with the run's prefix.
///
/// # Errors
/// [`EndpointError::RunId`] if the run id is not valid (see [`zonoreach_contract::ipc::service_names`]), or
/// [`EndpointError::Prefix`].
pub fn config(run_id: &str) -> Result<Config, EndpointError> {
    zonoreach_contract::ipc::service_names(run_id)?;
    let mut cfg = Config::global_config().clone();
    let p = prefix(run_id);
    cfg.global.prefix = FileName::new(p.as_bytes())
        .map_err(|source| EndpointError::Prefix { prefix: p, source })?;
    Ok(cfg)
}

/// What the node list says about a peer node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Peer {
    /// No node of that name exists in the run's domain.
    Absent,
    /// Its process is running.
    Alive,
    /// Its process died without cleaning up (killed); its resources are stale.
    Dead,
}

/// The state of the node called `name` in the domain of `cfg` (the first one found). This
/// lists the domain's nodes, which allocates: call it when a peer has been silent, not in
/// the steady-state cycle.
///
/// # Errors
/// iceoryx2's [`NodeListFailure`](iceoryx2::node::NodeListFailure): the list could not be
/// read, which says nothing about the peer.
pub fn peer(cfg: &Config, name: &str) -> Result<Peer, iceoryx2::node::NodeListFailure> {
    let mut found = Peer::Absent;
    Node::<ipc::Service>::list(cfg, |state| {
        let (view_name, state_is) = match &state {
            NodeState::Alive(v) => (v.details().as_ref().map(|d| d.name().clone()), Peer::Alive),
            NodeState::Dead(v) => (v.details().as_ref().map(|d| d.name().clone()), Peer::Dead),
            _ => (None, Peer::Absent),
        };
        if view_name.is_some_and(|n| n.as_str() == name) {
            found = state_is;
            if found == Peer::Alive {
                return CallbackProgression::Stop;
            }
        }
        CallbackProgression::Continue
    })?;
    Ok(found)
}

/// Removes the resources of the run's iceoryx2 nodes whose processes died (a killed process
/// leaves its shared memory behind otherwise). Returns how many were cleaned.
pub fn cleanup_dead_nodes(cfg: &Config) -> usize {
    let mut cleaned = 0;
    let _ = Node::<ipc::Service>::list(cfg, |state| {
        if let NodeState::Dead(view) = state
            && view.try_remove_stale_resources().is_ok()
        {
            cleaned += 1;
        }
        CallbackProgression::Continue
    });
    cleaned
}

/// Number of live nodes in the run's domain.
#[must_use]
pub fn alive_nodes(cfg: &Config) -> usize {
    let mut alive = 0;
    let _ = Node::<ipc::Service>::list(cfg, |state| {
        if matches!(state, NodeState::Alive(_)) {
            alive += 1;
        }
        CallbackProgression::Continue
    });
    alive
}

/// Called by a process after it dropped its node: cleans up dead nodes of the run and, if
/// no node of the run is alive any more, removes the domain's last file (iceoryx2's
/// persistent node counter, `<prefix>…node….global_mgmt` in `/dev/shm`). Returns whether
/// the domain is now empty.
pub fn release_domain(cfg: &Config) -> bool {
    cleanup_dead_nodes(cfg);
    if alive_nodes(cfg) > 0 {
        return false;
    }
    // SAFETY: iceoryx2 requires that no other process uses the domain; the domain is this
    // run's alone (its prefix is derived from the run id) and no node of it is alive. A
    // process of the run starting at this very instant would get a fresh counter, which
    // only matters for node ids already in use, of which there are none.
    let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(cfg) };
    leftover_files(cfg).is_empty()
}

/// Files of the run's domain still present in `/dev/shm` and under iceoryx2's root
/// directory (`/tmp/iceoryx2`). Empty after a clean end.
#[must_use]
pub fn leftover_files(cfg: &Config) -> Vec<PathBuf> {
    let p = cfg.global.prefix.to_string();
    let mut out = Vec::new();
    let root = PathBuf::from(cfg.global.root_path().to_string());
    for dir in [StdPath::new("/dev/shm"), root.as_path()] {
        collect(dir, &p, &mut out, 0);
    }
    out
}

/// Whether `name` is a file of the domain of `prefix` (`zr_<id>_`): iceoryx2 names every file
/// of a domain by the prefix and then a hash of at least 20 hex digits (a service's, or a
/// node's id), up to a `.` or `_`. A run id may hold `_`, so `zr_a_` also begins the files of
/// run `a_b`; those continue with `b_`, not with such a hash, and are not run `a`'s.
fn is_run_file(name: &str, prefix: &str) -> bool {
    let Some(rest) = name.strip_prefix(prefix) else {
        return false;
    };
    let hash = rest.bytes().take_while(|b| b.is_ascii_hexdigit()).count();
    hash >= 20 && matches!(rest.as_bytes().get(hash), Some(b'.' | b'_'))
}

/// Whether any node of the run's domain is not dead (alive, being created, or one this
/// process cannot read); an error if the node list cannot be read.
///
/// # Errors
/// iceoryx2's error listing the nodes.
pub fn any_node(cfg: &Config) -> Result<bool, iceoryx2::node::NodeListFailure> {
    let mut any = false;
    Node::<ipc::Service>::list(cfg, |state| {
        if !matches!(state, NodeState::Dead(_)) {
            any = true;
        }
        CallbackProgression::Continue
    })?;
    Ok(any)
}

fn collect(dir: &StdPath, prefix: &str, out: &mut Vec<PathBuf>, depth: usize) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let path = e.path();
        if is_run_file(&e.file_name().to_string_lossy(), prefix) {
            out.push(path);
        } else if depth < 4 && path.is_dir() && dir != StdPath::new("/dev/shm") {
            collect(&path, prefix, out, depth + 1);
        }
    }
}

/// A node named `name` in the domain of `cfg`, with the process's termination flag
/// registered ([`wait`]): SIGINT, SIGTERM and SIGHUP end the process's waits, so it can
/// write its report and drop its ports and node before it exits.
///
/// # Errors
/// iceoryx2's error ([`EndpointError::NodeName`], [`EndpointError::CreateNode`]).
pub fn node(name: &str, cfg: &Config) -> Result<Node<ipc::Service>, EndpointError> {
    let name: NodeName = name.try_into().map_err(|source| EndpointError::NodeName {
        name: name.to_string(),
        source,
    })?;
    let node = NodeBuilder::new()
        .name(&name)
        .config(cfg)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(EndpointError::CreateNode)?;
    // After the node, whose handlers (iceoryx2 catches SIGINT and SIGTERM, and also
    // SIGCONT, SIGURG, SIGTSTP, SIGUSR1, ... only to interrupt its sleep) are then chained
    // behind ours.
    termination_flag();
    Ok(node)
}

/// The process's termination flag, set by SIGINT, SIGTERM or SIGHUP and by nothing else
/// (registered on first use).
fn termination_flag() -> &'static AtomicBool {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [
            signal_hook::consts::SIGINT,
            signal_hook::consts::SIGTERM,
            signal_hook::consts::SIGHUP,
        ] {
            if let Err(e) = signal_hook::flag::register(sig, Arc::clone(&flag)) {
                eprintln!("warning: cannot handle signal {sig}: {e}");
            }
        }
        flag
    })
}

/// Whether a termination request (SIGINT, SIGTERM, SIGHUP) has come. The first call
/// registers the process's termination flag (as [`node`] does): call it at start-up in a
/// process without a node, so those signals no longer kill it outright.
#[must_use]
pub fn termination_requested() -> bool {
    termination_flag().load(Ordering::Relaxed)
}

/// A wait ended by a termination request (SIGINT, SIGTERM, SIGHUP).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Terminated;

/// Sleeps for `d` on `node`; ends early, with [`Terminated`], only for a termination
/// request. Any other signal (SIGCONT after the process was stopped and continued, SIGURG,
/// SIGCHLD, ...) only cuts the sleep short, which then ends normally. (iceoryx2's own
/// `Node::wait` reports every interrupted sleep as an error, and keeps only the last
/// signal, so a SIGCONT right after a SIGTERM would hide it: the flag does not.)
///
/// # Errors
/// [`Terminated`].
pub fn wait(node: &Node<ipc::Service>, d: Duration) -> Result<(), Terminated> {
    let r = node.wait(d);
    let flag = termination_flag().load(Ordering::Relaxed);
    if flag || matches!(r, Err(iceoryx2::node::NodeWaitFailure::TerminationRequest)) {
        return Err(Terminated);
    }
    Ok(())
}

/// An opened publish-subscribe service of the contract.
pub type Service<T> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<
    zonoreach_contract::ipc::Transport,
    T,
    (),
>;

/// A publisher on one of the contract's services.
pub type Publisher<T> =
    iceoryx2::port::publisher::Publisher<zonoreach_contract::ipc::Transport, T, ()>;

/// Why a message could not be published (iceoryx2's own errors, kept as they are).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PublishError {
    /// No sample could be loaned from the publisher's shared memory.
    #[error("iceoryx2 could not loan a sample: {0:?}")]
    Loan(#[source] iceoryx2::port::LoanError),
    /// The sample could not be delivered.
    #[error("iceoryx2 could not send the sample: {0:?}")]
    Send(#[source] iceoryx2::port::SendError),
}

/// Publishes one message: a loan, a copy into shared memory, a send.
///
/// # Errors
/// iceoryx2's loan or send error.
pub fn publish<T: core::fmt::Debug + ZeroCopySend>(
    publisher: &Publisher<T>,
    msg: T,
) -> Result<(), PublishError> {
    let sample = publisher.loan_uninit().map_err(PublishError::Loan)?;
    sample
        .write_payload(msg)
        .send()
        .map_err(PublishError::Send)?;
    Ok(())
}

/// The contract's settings of both services (shared/IPC-CONTRACT.md, "Services"), set
/// explicitly by whichever side creates a service and checked by both after opening it
/// (iceoryx2's own open accepts any service that supports *at least* what is asked).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceSettings {
    /// Samples a late subscriber receives on connecting.
    pub history_size: usize,
    /// Samples a subscriber's queue holds.
    pub subscriber_max_buffer_size: usize,
    /// A full queue drops its oldest sample (the newest state always arrives).
    pub safe_overflow: bool,
    /// Samples a subscriber may hold at once.
    pub subscriber_max_borrowed_samples: usize,
    /// Publishers of the service.
    pub max_publishers: usize,
    /// Subscribers of the service.
    pub max_subscribers: usize,
    /// Nodes that may open the service.
    pub max_nodes: usize,
}

/// The queue of the controller's state subscriber (and of both sides' description
/// subscribers): two samples, the oldest dropped when full, so a controller that drains it
/// answers the newest state (realtime).
pub const PEER_QUEUE: usize = 2;

/// The deepest queue ([`SERVICE_SETTINGS`]'s largest), of a recorder's subscribers and the
/// plant's command subscriber: deep enough that one descheduled for a few milliseconds
/// loses nothing.
pub const RECORDER_QUEUE: usize = 64;

/// The contract's service settings. Contract version 1 used iceoryx2 0.10's defaults;
/// version 2 raises the subscribers' largest queue to [`RECORDER_QUEUE`] for recorders,
/// and the peers ask for [`PEER_QUEUE`].
pub const SERVICE_SETTINGS: ServiceSettings = ServiceSettings {
    history_size: 0,
    subscriber_max_buffer_size: RECORDER_QUEUE,
    safe_overflow: true,
    subscriber_max_borrowed_samples: 2,
    max_publishers: 2,
    max_subscribers: 8,
    max_nodes: 20,
};

/// Opens (or creates) the run's two services, `zonoreach/<run-id>/state` and
/// `zonoreach/<run-id>/command`, with the contract's message types and
/// [`SERVICE_SETTINGS`].
///
/// # Errors
/// An [`EndpointError`] naming the service; if it exists with another message type, the peer
/// speaks another contract version, and the message says so; if it exists with other settings
/// or another payload layout, the message names the setting and both values.
pub fn services(
    node: &Node<ipc::Service>,
    run_id: &str,
) -> Result<
    (
        Service<zonoreach_contract::ipc::PlantState>,
        Service<zonoreach_contract::ipc::Command>,
    ),
    EndpointError,
> {
    let (state_name, command_name) = zonoreach_contract::ipc::service_names(run_id)?;
    Ok((
        open_service(node, &state_name)?,
        open_service(node, &command_name)?,
    ))
}

/// Opens or creates the service `name` with payload `T` and [`SERVICE_SETTINGS`], then
/// checks what it got ([`check_service`]).
pub(crate) fn open_service<T: core::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Service<T>, EndpointError> {
    let service_name: ServiceName =
        name.try_into()
            .map_err(|source| EndpointError::ServiceName {
                name: name.to_string(),
                source,
            })?;
    let c = SERVICE_SETTINGS;
    let service = node
        .service_builder(&service_name)
        .publish_subscribe::<T>()
        .history_size(c.history_size)
        .subscriber_max_buffer_size(c.subscriber_max_buffer_size)
        .enable_safe_overflow(c.safe_overflow)
        .subscriber_max_borrowed_samples(c.subscriber_max_borrowed_samples)
        .max_publishers(c.max_publishers)
        .max_subscribers(c.max_subscribers)
        .max_nodes(c.max_nodes)
        .open_or_create()
        .map_err(|source| EndpointError::OpenService {
            name: name.to_string(),
            source,
        })?;
    check_service(name, service.static_config())?;
    Ok(service)
}

/// What an open failure of a contract service means, for its message.
fn open_hint(e: &PublishSubscribeOpenOrCreateError) -> String {
    use iceoryx2::service::builder::publish_subscribe::{
        PublishSubscribeOpenError as O, PublishSubscribeOpenOrCreateError as E,
    };
    let E::PublishSubscribeOpenError(o) = e else {
        return String::new();
    };
    let smaller = |setting: &str, ours: String| {
        format!(
            "; it exists with another {setting} than the contract's {ours} (a peer of \
             contract version 1, or one that does not set the settings of \
             IPC-CONTRACT.md, \"Services\"): stop it, remove the run's files and start \
             again"
        )
    };
    let c = SERVICE_SETTINGS;
    match o {
        O::IncompatibleTypes => format!(
            "; it exists with another message type or layout: the peer speaks another \
             contract version (this is version {}) or registered another type name, size \
             or alignment",
            zonoreach_contract::ipc::CONTRACT_VERSION
        ),
        O::DoesNotSupportRequestedMinBufferSize => smaller(
            "subscriber_max_buffer_size",
            c.subscriber_max_buffer_size.to_string(),
        ),
        O::DoesNotSupportRequestedMinHistorySize => {
            smaller("history_size", c.history_size.to_string())
        }
        O::DoesNotSupportRequestedMinSubscriberBorrowedSamples => smaller(
            "subscriber_max_borrowed_samples",
            c.subscriber_max_borrowed_samples.to_string(),
        ),
        O::DoesNotSupportRequestedAmountOfPublishers => {
            smaller("max_publishers", c.max_publishers.to_string())
        }
        O::DoesNotSupportRequestedAmountOfSubscribers => {
            smaller("max_subscribers", c.max_subscribers.to_string())
        }
        O::DoesNotSupportRequestedAmountOfNodes => smaller("max_nodes", c.max_nodes.to_string()),
        O::IncompatibleOverflowBehavior => {
            smaller("enable_safe_overflow", c.safe_overflow.to_string())
        }
        _ => String::new(),
    }
}

/// The settings and the payload layout of an opened service against the contract's.
fn check_service(
    name: &str,
    ps: &iceoryx2::service::static_config::publish_subscribe::StaticConfig,
) -> Result<(), EndpointError> {
    let c = SERVICE_SETTINGS;
    let got = ServiceSettings {
        history_size: ps.history_size(),
        subscriber_max_buffer_size: ps.subscriber_max_buffer_size(),
        safe_overflow: ps.has_safe_overflow(),
        subscriber_max_borrowed_samples: ps.subscriber_max_borrowed_samples(),
        max_publishers: ps.max_publishers(),
        max_subscribers: ps.max_subscribers(),
        max_nodes: ps.max_nodes(),
    };
    // Each setting against the contract's, the first that differs named with both values.
    macro_rules! same {
        ($($field:ident),*) => {$(
            if got.$field != c.$field {
                return Err(EndpointError::ServiceSetting {
                    service: name.to_string(),
                    setting: stringify!($field),
                    got: got.$field.to_string(),
                    contract: c.$field.to_string(),
                });
            }
        )*};
    }
    same!(
        history_size,
        subscriber_max_buffer_size,
        safe_overflow,
        subscriber_max_borrowed_samples,
        max_publishers,
        max_subscribers,
        max_nodes
    );
    let payload = ps.message_type_details().payload;
    let user_header = ps.message_type_details().user_header;
    if payload.alignment() != 8 || user_header.size() != 0 {
        return Err(EndpointError::PayloadLayout {
            service: name.to_string(),
            alignment: payload.alignment(),
            user_header_size: user_header.size(),
        });
    }
    Ok(())
}

/// One side's ports of the handshake (shared/IPC-CONTRACT.md, "Handshake"): a publisher of
/// its own description on its service and a subscriber to the peer's.
pub struct Descriptions {
    mine: zonoreach_contract::ipc::RunDescription,
    publisher: Publisher<zonoreach_contract::ipc::RunDescription>,
    subscriber: iceoryx2::port::subscriber::Subscriber<
        zonoreach_contract::ipc::Transport,
        zonoreach_contract::ipc::RunDescription,
        (),
    >,
    peer_service: Service<zonoreach_contract::ipc::RunDescription>,
}

impl Descriptions {
    /// Opens (or creates) both description services of run `run_id` with
    /// [`SERVICE_SETTINGS`] and makes this side's ports; `mine.role` says which side this
    /// is. A controller opens them before its command publisher, so a plant that sees a
    /// command publisher and no controller-description publisher knows it faces a
    /// version-1 controller.
    ///
    /// # Errors
    /// An [`EndpointError`] naming the service or port.
    pub fn open(
        node: &Node<ipc::Service>,
        run_id: &str,
        mine: zonoreach_contract::ipc::RunDescription,
    ) -> Result<Self, EndpointError> {
        let (plant_name, controller_name) =
            zonoreach_contract::ipc::description_service_names(run_id)?;
        let plant_svc = open_service::<zonoreach_contract::ipc::RunDescription>(node, &plant_name)?;
        let controller_svc =
            open_service::<zonoreach_contract::ipc::RunDescription>(node, &controller_name)?;
        let (own, peer) = if mine.role == zonoreach_contract::ipc::Role::Plant as u32 {
            (plant_svc, controller_svc)
        } else {
            (controller_svc, plant_svc)
        };
        let publisher = own
            .publisher_builder()
            .create()
            .map_err(EndpointError::DescriptionPublisher)?;
        let subscriber = peer
            .subscriber_builder()
            .buffer_size(PEER_QUEUE)
            .create()
            .map_err(EndpointError::DescriptionSubscriber)?;
        Ok(Self {
            mine,
            publisher,
            subscriber,
            peer_service: peer,
        })
    }

    /// This side's description.
    #[must_use]
    pub fn mine(&self) -> &zonoreach_contract::ipc::RunDescription {
        &self.mine
    }

    /// Publishes this side's description.
    ///
    /// # Errors
    /// iceoryx2's loan or send error.
    pub fn publish(&self) -> Result<(), PublishError> {
        publish(&self.publisher, self.mine)
    }

    /// The peer's next description, if one is waiting.
    ///
    /// # Errors
    /// iceoryx2's receive error.
    pub fn receive(
        &self,
    ) -> Result<Option<zonoreach_contract::ipc::RunDescription>, iceoryx2::port::ReceiveError> {
        Ok(self.subscriber.receive()?.map(|s| *s))
    }

    /// Publishers on the peer's description service (a version-1 peer has none).
    #[must_use]
    pub fn peer_publishers(&self) -> usize {
        self.peer_service.dynamic_config().number_of_publishers()
    }

    /// The plant's side of the exchange: answers every controller description waiting with
    /// its own and judges each ([`zonoreach_contract::handshake::judge`]). Returns how many it answered.
    ///
    /// # Errors
    /// The first [`zonoreach_contract::ipc::HandshakeError`] of a description it answered
    /// ([`AnswerError::Handshake`]), or iceoryx2's failure.
    pub fn answer(&self) -> Result<usize, AnswerError> {
        self.answer_with(&mut |_| Ok(()))
    }

    /// [`Descriptions::answer`], with every description received and published passed to
    /// `seen` (the recorder) as it goes.
    ///
    /// # Errors
    /// As [`Descriptions::answer`], and `seen`'s error ([`AnswerError::Record`]).
    pub fn answer_with(
        &self,
        seen: &mut dyn FnMut(
            &zonoreach_contract::ipc::RunDescription,
        ) -> Result<(), crate::recorder::RecordingError>,
    ) -> Result<usize, AnswerError> {
        let mut answered = 0;
        while let Some(theirs) = self.receive().map_err(AnswerError::Receive)? {
            seen(&theirs)?;
            // The answer goes out whatever the verdict: the controller names the same
            // difference from it.
            self.publish()?;
            seen(&self.mine)?;
            answered += 1;
            zonoreach_contract::handshake::judge(&self.mine, &theirs)?;
        }
        Ok(answered)
    }
}

/// Opens this process's node `role-<run_id>` after cleaning up dead nodes of the run; fails
/// if a live node of the same name exists (the run id is in use by another rig).
///
/// # Errors
/// An [`EndpointError`] naming the cause.
pub fn open(role: &str, run_id: &str) -> Result<(Config, Node<ipc::Service>), EndpointError> {
    let cfg = config(run_id)?;
    cleanup_dead_nodes(&cfg);
    let name = format!("{role}-{run_id}");
    let state = peer(&cfg, &name).map_err(|source| EndpointError::ListNodes {
        run_id: run_id.to_string(),
        source,
    })?;
    if state == Peer::Alive {
        return Err(EndpointError::RunIdInUse {
            run_id: run_id.to_string(),
            role: role.to_string(),
        });
    }
    let node = node(&name, &cfg)?;
    Ok((cfg, node))
}

#[cfg(test)]
mod run_file_tests {
    use super::is_run_file;

    #[test]
    fn a_runs_files_are_its_own_and_not_those_of_a_longer_id() {
        let hash = "9204dd183d1c4d8e1ff592a30766ffa6765aa8b5";
        for name in [
            format!("zr_a_{hash}_node.0_10_0.global_mgmt"),
            format!("zr_a_{hash}.service_tag"),
            "zr_a_79228400110579816797822787034.node_monitor".to_string(),
        ] {
            assert!(is_run_file(&name, "zr_a_"), "{name}");
            // Run `a_b`'s files start with `zr_a_` too.
            let other = name.replacen("zr_a_", "zr_a_b_", 1);
            assert!(!is_run_file(&other, "zr_a_"), "{other}");
            assert!(is_run_file(&other, "zr_a_b_"), "{other}");
        }
        assert!(!is_run_file("zr_a_short.node", "zr_a_"));
    }
}
