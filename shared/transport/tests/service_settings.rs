//! The run's services carry the contract's settings, and a service created with other settings
//! (by a foreign plant, say) is refused with the setting and both values named.

use iceoryx2::prelude::*;
use zonoreach_contract::ipc::{self, PlantState};
use zonoreach_transport::endpoint;

/// A run id no other test uses (this process's pid and a tag).
fn run_id(tag: &str) -> String {
    format!("svc-{tag}-{}", std::process::id())
}

#[test]
fn services_are_created_with_the_contract_settings() {
    set_log_level(LogLevel::Error);
    let run = run_id("ok");
    // An iceoryx2 config whose defaults are not the contract's (a plant writer's config file,
    // say): the services still get the contract's settings, since they are set explicitly.
    let mut cfg = endpoint::config(&run).unwrap();
    let d = &mut cfg.defaults.publish_subscribe;
    d.max_publishers = 5;
    d.max_subscribers = 3;
    d.max_nodes = 7;
    d.subscriber_max_buffer_size = 6;
    d.subscriber_max_borrowed_samples = 4;
    d.publisher_history_size = 3;
    d.enable_safe_overflow = false;
    let node = endpoint::node(&format!("plant-{run}"), &cfg).unwrap();
    let (state, command) = endpoint::services(&node, &run).unwrap();
    let c = endpoint::SERVICE_SETTINGS;
    for ps in [state.static_config(), command.static_config()] {
        assert_eq!(ps.history_size(), c.history_size);
        assert_eq!(
            ps.subscriber_max_buffer_size(),
            c.subscriber_max_buffer_size
        );
        assert_eq!(ps.has_safe_overflow(), c.safe_overflow);
        assert_eq!(
            ps.subscriber_max_borrowed_samples(),
            c.subscriber_max_borrowed_samples
        );
        assert_eq!(ps.max_publishers(), c.max_publishers);
        assert_eq!(ps.max_subscribers(), c.max_subscribers);
        assert_eq!(ps.max_nodes(), c.max_nodes);
    }
    // The second side opens what the first created.
    assert!(endpoint::services(&node, &run).is_ok());
    drop((state, command, node));
    assert!(
        endpoint::release_domain(&cfg),
        "{:?}",
        endpoint::leftover_files(&cfg)
    );
}

#[test]
fn a_service_created_with_other_settings_is_refused_naming_the_setting() {
    set_log_level(LogLevel::Error);
    let run = run_id("other");
    let cfg = endpoint::config(&run).unwrap();
    let node = endpoint::node(&format!("plant-{run}"), &cfg).unwrap();
    let (state_name, _) = ipc::service_names(&run).unwrap();
    let name: ServiceName = state_name.as_str().try_into().unwrap();
    // A peer that creates the state service with three publishers: iceoryx2 alone would let
    // the contract's side open it (it supports at least the two asked for).
    let foreign = node
        .service_builder(&name)
        .publish_subscribe::<PlantState>()
        .subscriber_max_buffer_size(endpoint::SERVICE_SETTINGS.subscriber_max_buffer_size)
        .max_publishers(3)
        .create()
        .unwrap();
    let Err(err) = endpoint::services(&node, &run) else {
        panic!("a service with three publishers was accepted");
    };
    let err = err.to_string();
    assert!(
        err.contains("max_publishers = 3") && err.contains("is 2"),
        "{err}"
    );
    drop(foreign);
    // A service of contract version 1's settings (iceoryx2's defaults: subscriber queues of at
    // most 2) cannot give a recorder its queue: iceoryx2 refuses to open it, and the message
    // says what to do.
    let v1 = node
        .service_builder(&name)
        .publish_subscribe::<PlantState>()
        .create()
        .unwrap();
    let Err(err) = endpoint::services(&node, &run) else {
        panic!("a service with queues of 2 was accepted");
    };
    let err = err.to_string();
    println!("{err}");
    assert!(err.contains("subscriber_max_buffer_size"), "{err}");
    drop((v1, node));
    assert!(
        endpoint::release_domain(&cfg),
        "{:?}",
        endpoint::leftover_files(&cfg)
    );
}
